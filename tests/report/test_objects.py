"""Per-object metrics: pooling a full-image map over an object's pixels gives what ``compare`` gives with
that object's mask; names tell the model (BRDF) from the shading mode; small objects are not scored."""

from types import SimpleNamespace

import numpy as np
import pytest

from brdfkit.brdf import from_spec
from brdfkit.compare import compare
from brdfkit.report.objects import (MIN_OBJECT_PIXELS, SceneObject, model_groups, model_name, pool, pool_all,
                                    regions)

METRICS = ("flip_ldr", "ssim", "psnr", "delta_e2000", "rmse", "relmse")


def _pair(seed=0, shape=(40, 48)):
    rng = np.random.default_rng(seed)
    ref = rng.uniform(0.0, 1.0, shape + (3,)).astype(np.float32)
    test = np.clip(ref + rng.normal(0.0, 0.1, ref.shape), 0.0, None).astype(np.float32)
    test[5:20, 10:30] *= 1.5  # a structured error inside the object
    return ref, test


def test_pooling_the_full_map_equals_comparing_with_the_objects_mask():
    ref, test = _pair()
    covered = np.ones(ref.shape[:2], dtype=bool)
    obj = np.zeros_like(covered)
    obj[3:25, 8:34] = True
    full = compare(ref, test, metrics=METRICS, exposure=0.0, mask=covered)
    direct = compare(ref, test, metrics=METRICS, exposure=0.0, mask=obj)
    for name in METRICS:
        got = pool(name, full[name], obj, reference=ref, test=test, exposure=0.0)
        assert got == pytest.approx(direct[name].value, rel=1e-6), name
    # and the object's value differs from the whole image's, so the test can tell them apart
    assert abs(direct["flip_ldr"].value - full["flip_ldr"].value) > 1e-3


def test_pool_all_keys_every_region():
    ref, test = _pair(1)
    full = compare(ref, test, metrics=["flip_ldr", "relmse"], mask=None)
    a = np.zeros(ref.shape[:2], bool)
    a[:20] = True
    out = pool_all(full, {"object:0": a, "object:1": ~a}, reference=ref, test=test, exposure=0.0)
    assert set(out) == {"object:0", "object:1"}
    assert out["object:0"]["relmse"] != out["object:1"]["relmse"]


@pytest.mark.parametrize("spec, name", [
    ({"model": "lambert", "albedo": 0.5}, "Lambert"),
    ({"model": "phong", "kd": 0.4, "ks": 0.4, "exponent": 20}, "Phong"),
    ({"model": "phong", "form": "classic", "kd": 0.4, "ks": 0.2, "exponent": 2}, "Phong (classic form)"),
    ({"model": "blinn-phong", "kd": 0.4, "ks": 0.4, "exponent": 80}, "Blinn-Phong"),
    ({"model": "microfacet", "distribution": "ggx", "alpha": 0.1}, "GGX"),
    ({"model": "microfacet", "distribution": "beckmann", "alpha": 0.1}, "Beckmann"),
])
def test_model_names_are_the_brdf_never_the_shading(spec, name):
    assert model_name(from_spec(spec)) == name


def test_groups_join_objects_of_one_model_and_small_ones_are_not_scored():
    m = np.zeros((20, 20), bool)
    big, small, other = m.copy(), m.copy(), m.copy()
    big[:10] = True  # 200 px
    small[15, :5] = True  # 5 px
    other[10:15] = True  # 100 px
    objs = [SceneObject(0, "a", "Phong", "", big), SceneObject(1, "b", "Phong", "", small),
            SceneObject(2, "c", "GGX", "", other)]
    groups = model_groups(objs)
    assert [g.model for g in groups] == ["Phong", "GGX"]
    assert groups[0].pixels == 205 and groups[1].pixels == MIN_OBJECT_PIXELS
    assert not objs[1].scored and objs[0].scored
    keys = regions(objs, groups)
    assert set(keys) == {"model:Phong", "model:GGX", "object:0", "object:2"}


def test_parameter_column_names_the_fresnel_term():
    # A copper GGX read "alpha 0.16, kd 0" — the same as a grey dielectric GGX of that width.
    from brdfkit.brdf import from_spec
    from brdfkit.report.objects import model_detail

    copper = {"type": "conductor", "eta": [0.200, 0.924, 1.102], "k": [3.912, 2.452, 2.142]}
    cu = model_detail(from_spec({"model": "microfacet", "alpha": 0.16, "fresnel": copper}))
    grey = model_detail(from_spec({"model": "microfacet", "alpha": 0.16}))
    assert cu != grey
    f0 = from_spec({"model": "microfacet", "alpha": 0.16, "fresnel": copper}).fresnel.eval(1.0)
    assert "Fresnel conductor" in cu and f"{f0[0]:.3g}" in cu and f"{f0[2]:.3g}" in cu
    assert "Fresnel dielectric, F0 0.04" in grey
    gold = model_detail(from_spec({"model": "microfacet", "alpha": 0.16, "fresnel": {"type": "conductor", "material": "Au"}}))
    assert "(Au)" in gold
    ms = model_detail(from_spec({"model": "microfacet", "alpha": 0.16, "multiple_scattering": "kulla-conty"}))
    assert ms.endswith("kulla-conty multiple scattering") and "multiple" not in grey
    assert "Fresnel" not in model_detail(from_spec({"model": "phong", "kd": 0.4, "ks": 0.3, "exponent": 20}))
