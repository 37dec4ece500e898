"""Adding a light type, a metric and a BRDF model touches one place each (docs/DESIGN.md, "Extending").

Each is registered here from the test alone — nothing else in brdfkit knows about it — and then
goes the whole way: a scene file that uses it loads, dumps and hashes; both renderers render it and
agree; ``compare`` and the noise floor report the metric.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from brdfkit.brdf import BRDF, register_model, unregister_model
from brdfkit.brdf.hemisphere import square_to_cosine_hemisphere
from brdfkit.compare import compare, noise_floor
from brdfkit.compare.metrics import METRICS, MetricSpec, register_metric, unregister_metric
from brdfkit.compare.result import MetricResult, masked_mean
from brdfkit.lights import Key, Light, LocalLight, LocalSample, register_light, unregister_light
from brdfkit.lights.base import check_emission
from brdfkit.params import check_scalar, check_vec3
from brdfkit.render.local import LocalRenderer
from brdfkit.render.mitsuba_scene import build_mitsuba_scene, render_mitsuba
from brdfkit.scene import dumps, loads, scene_hash


@dataclass(frozen=True)
class Beacon(Light):
    """Test-only: an isotropic light given by its total ``power`` (W), intensity = power / 4π."""

    position: tuple
    power: float

    kind = "test-beacon"
    role = "delta"
    KEYS = (Key("position", check_vec3), Key("power", lambda n, v: check_scalar(n, v, 0.0), doc="W"))

    def intensity(self) -> float:
        return self.power / (4 * math.pi)

    def mitsuba(self, effects):
        return {"type": "point", "position": list(self.position),
                "intensity": {"type": "rgb", "value": [self.intensity()] * 3}}

    def local(self, ctx):
        light = self

        class Kernel(LocalLight):
            def samples(self, it, u2d, active):
                pos = ctx.mi.Point3f(*light.position)
                d = pos - it.p
                dist = ctx.dr.norm(d)
                return [LocalSample(d / dist, ctx.mi.Color3f(light.intensity()) / (dist * dist), pos)]

        return Kernel()


class HalfLambert(BRDF):
    """Test-only: a Lambertian reflector of albedo ``a`` in the red channel, a/2 elsewhere."""

    model = "test-half-lambert"
    lobes = ("diffuse",)

    def __init__(self, a: float = 0.6):
        self.a = check_scalar("a", a, 0.0, 1.0)

    def params(self):
        return {"a": self.a}

    def _eval(self, ops, l, v):
        up = (ops.z(l) > 0) & (ops.z(v) > 0)
        return ops.where_rgb(up, ops.color((self.a, self.a / 2, self.a / 2)) * (1 / math.pi), 0.0)

    def _pdf(self, ops, l, v):
        return ops.where((ops.z(l) > 0) & (ops.z(v) > 0), ops.z(l) / math.pi, 0.0)

    def _sample_dir(self, ops, v, u_lobe, u1, u2):
        return square_to_cosine_hemisphere(ops, u1, u2)


def mean_abs(reference, test, *, mask=None) -> MetricResult:
    """Test-only metric: mean |test − reference| of linear radiance."""
    m = np.abs(np.asarray(test, float) - np.asarray(reference, float)).mean(axis=2)
    return MetricResult("test_mean_abs", masked_mean(m, mask), m.astype(np.float32))


@pytest.fixture
def registered():
    register_light(Beacon)
    register_model(HalfLambert)
    register_metric("test_mean_abs", MetricSpec(mean_abs, False, "linear", "radiance", "mean |Δ|"))
    yield
    unregister_light(Beacon.kind)
    unregister_model(HalfLambert.model)
    unregister_metric("test_mean_abs")


SCENE = """
name = "extension"
[camera]
origin = [0, 0, 4]
width = 24
height = 24
[[shapes]]
type = "sphere"
material = { model = "test-half-lambert", a = 0.8 }
[[lights]]
type = "test-beacon"
position = [2, 2, 3]
power = 200
"""


def test_a_registered_light_model_and_metric_go_the_whole_way(registered):
    scene = loads(SCENE, label="ext.toml")
    assert isinstance(scene.lights[0], Beacon) and isinstance(scene.shapes[0].material, HalfLambert)
    again = loads(dumps(scene))
    assert scene_hash(again) == scene_hash(scene)
    with pytest.raises(Exception, match=r"ext.toml: lights\[0\].power: expected a number ≥ 0, got -1"):
        loads(SCENE.replace("power = 200", "power = -1"), label="ext.toml")

    # Both renderers, same pixels: one delta light at depth 2 is deterministic per camera ray.
    local = LocalRenderer(scene).render(spp=4, seed=3).image
    direct = render_mitsuba(build_mitsuba_scene(scene, max_depth=2, spp=4), spp=4, seed=3)
    lit = direct.max(axis=2) > 1e-3
    assert lit.mean() > 0.1
    np.testing.assert_allclose(local[lit], direct[lit], rtol=1e-4)
    assert local[..., 1][lit].mean() == pytest.approx(0.5 * local[..., 0][lit].mean(), rel=1e-5)

    # The metric is run by compare() and by the noise floor, with the registry's metadata.
    results = compare(direct, local, metrics=["test_mean_abs", "flip_ldr"])
    assert results["test_mean_abs"].value == pytest.approx(float(np.abs(local - direct).mean()), rel=1e-6)
    assert METRICS[results["test_mean_abs"].name].higher_is_better is False
    other = render_mitsuba(build_mitsuba_scene(scene, max_depth=2, spp=4), spp=4, seed=4)
    assert noise_floor(direct, other + 1e-3, metrics=["test_mean_abs"])["test_mean_abs"].value > 0


def test_unregistered_again_they_are_unknown():
    with pytest.raises(Exception, match=r"shapes\[0\].material.model: expected one of .*got .test-half-lambert."):
        loads(SCENE, label="ext.toml")
