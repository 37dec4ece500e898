"""The planner's decisions (issue 9): the target, the closed form for spectral transport, the choices
it makes on scenes whose answer is known, and its command line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from brdfkit.errors import UserError
from brdfkit.plan.decide import DEFAULT_TARGET, parse_target


@pytest.mark.parametrize("text, want", [
    ("flip=0.02", ("flip_ldr", 0.02)),
    ("FLIP = 0.05", ("flip_ldr", 0.05)),
    ("de=1.5", ("delta_e2000", 1.5)),
    ("relmse=1e-3", ("relmse", 1e-3)),
])
def test_a_target_is_a_metric_and_a_positive_number(text, want):
    assert parse_target(text) == want


@pytest.mark.parametrize("text", ["ssim=0.9", "flip", "flip=", "flip=-0.02", "flip=0", "flip=nan", "flip=inf",
                                  "=0.02", "flip=0.02x"])
def test_a_bad_target_is_named(text):
    with pytest.raises(UserError, match="--target"):
        parse_target(text)


def test_the_default_target_is_stated():
    # LDR-FLIP 0.02: the help text gives the reason; the value must lie above the references' noise.
    assert DEFAULT_TARGET == ("flip_ldr", 0.02)


def _colorchecker(illuminant):
    from brdfkit.scene import load_scene
    from brdfkit.spectra import colorchecker_names, spectrum_from_spec

    light = load_scene(f"colorchecker-{illuminant.lower()}").lights[0].irradiance
    patches = [spectrum_from_spec("r", {"type": "colorchecker", "name": n}, kind="reflectance")
               for n in colorchecker_names()]
    return light, patches


@pytest.mark.parametrize("illuminant", ["A", "F2"])
def test_the_closed_form_is_colour_sciences_integral(illuminant):
    """One bounce of the chart's light off each patch: ∫E ρ x̄ dλ / ∫ȳ dλ → linear sRGB, written here
    with colour-science's own CIE 1931 observer and RGB colourspace, against the planner's closed form."""
    import colour

    from brdfkit.plan.spectral import bounce_colours

    light, patches = _colorchecker(illuminant)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    lam = cmfs.wavelengths
    xbar = cmfs.values
    srgb = colour.RGB_COLOURSPACES["sRGB"]
    for rho in patches:
        xyz = (light.at(lam) * rho.at(lam)) @ xbar / xbar[:, 1].sum()
        want = np.asarray(srgb.matrix_XYZ_to_RGB) @ xyz  # no chromatic adaptation: a film records light
        got, product = bounce_colours(light, [rho])
        np.testing.assert_allclose(got, want, rtol=2e-3, atol=1e-6)
        np.testing.assert_allclose(product, np.asarray(light.rgb()) * np.asarray(rho.rgb()), rtol=1e-9)


def _delta_e(light, patches):
    """ΔE2000 between each patch's spectral colour and its RGB product, normalised to the light's Y."""
    import colour

    from brdfkit.plan.spectral import bounce_colours

    y = max(float(np.asarray(light.rgb()) @ (0.2126, 0.7152, 0.0722)), 1e-12)
    des = []
    for rho in patches:
        lab = [colour.XYZ_to_Lab(colour.sRGB_to_XYZ(np.clip(c, 0, None) / y, apply_cctf_decoding=False))
               for c in bounce_colours(light, [rho])]
        des.append(float(colour.delta_E(*lab, method="CIE 2000")))
    return np.asarray(des)


def test_rgb_transport_is_wrong_under_a_and_f2_but_not_under_d65():
    # The scenes the lecture cares about: a non-flat light on coloured surfaces.  Under D65 the
    # upsampled-RGB product is nearly exact (Mitsuba's emission upsampling is D65-referenced).
    from brdfkit.spectra import spectrum_from_spec

    a = _delta_e(*_colorchecker("A"))
    f2 = _delta_e(*_colorchecker("F2"))
    d65 = spectrum_from_spec("irradiance", {"type": "illuminant", "name": "D65"}, kind="emission")
    white = _delta_e(d65, _colorchecker("A")[1])
    assert a.mean() > 1.0 and a.max() > 3.0, (a.mean(), a.max())
    assert f2.mean() > 1.0, f2.mean()
    assert white.mean() < 0.5, white.mean()


def _small(name, factor=4):
    from brdfkit.scene import load_scene

    scene = load_scene(name)
    scene.camera.width = max(scene.camera.width // factor, 8)
    scene.camera.height = max(scene.camera.height // factor, 8)
    return scene


@pytest.mark.slow
def test_the_planner_renders_the_colorchecker_spectrally_and_a_grey_sphere_in_rgb():
    from brdfkit.plan.decide import make_plan

    chart = make_plan(_small("colorchecker-a"))
    spectral = next(d for d in chart.decisions if d.prediction.effect == "spectral")
    assert spectral.prediction.evidence == "closed form"
    assert spectral.prediction.value["flip_ldr"] > DEFAULT_TARGET[1]
    assert chart.reference["spectral"] and spectral.kept

    sphere = make_plan(_small("sphere-point"))
    spectral = next(d for d in sphere.decisions if d.prediction.effect == "spectral")
    assert spectral.prediction.evidence == "proof" and not sphere.reference["spectral"]
    # One convex object under a point light: no shadow rays, no bounces, by proof.
    assert sphere.reference["max_depth"] == 2
    assert not sphere.local["shadows"]
    assert all(d.prediction.evidence == "proof" for d in sphere.decisions
               if d.prediction.effect.startswith("bounces beyond"))


def test_what_a_proof_leaves_out_changes_no_pixel_of_the_reference(mi):
    """sphere-point's plan stops paths at depth 2 by proof: Mitsuba's depth-2 and depth-∞ renders
    with the same seed are the same image (no path can leave a lone convex sphere and return)."""
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene, render_mitsuba

    scene = _small("sphere-point")
    a = render_mitsuba(build_mitsuba_scene(scene, max_depth=2, spp=16), spp=16, seed=3)
    b = render_mitsuba(build_mitsuba_scene(scene, max_depth=-1, spp=16), spp=16, seed=3)
    assert a[..., :3].max() > 0.05
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)


@pytest.mark.slow  # ~1.5 s CPU (--cost-report): the planner's pilot renders
def test_plan_json_on_a_scene_file(tiny_scene_file, capsys):
    from brdfkit.cli import main

    assert main(["plan", str(tiny_scene_file), "--target", "flip=0.05", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["target"] == {"metric": "flip_ldr", "value": 0.05}
    effects = {e["effect"]: e for e in out["effects"]}
    assert {"shadows", "ambient", "specular", "spectral"} <= set(effects)
    for e in out["effects"]:
        assert e["evidence"] in ("proof", "closed form", "local render pair", "pilot")
        assert all(math.isfinite(v) and v >= 0 for v in e["value"].values())
    # the tiny scene is one Lambertian sphere under a point light: no bounces beyond the first
    assert out["reference"]["max_depth"] == 2 and not out["reference"]["spectral"]
    # The noise model is stated with its uncertainty and its evidence: pilots at 16, 32 and 64 spp.
    noise = out["noise"]["rgb"]
    for key in ("a", "beta", "sigma_log_a", "sigma_beta", "textbook_beta"):
        assert set(noise[key]) == {"flip_ldr", "delta_e2000", "relmse"}, key
    assert noise["evidence"]["pilot_spp"] == [16, 32, 64] and len(noise["evidence"]["seeds"]) == 8
    assert [len(v) for v in noise["evidence"]["measured"]["flip_ldr"].values()] == [4, 2, 1]
    assert 0 < noise["beta"]["flip_ldr"] < 1.5 and noise["sigma_beta"]["flip_ldr"] >= 0
    # ... and the configuration it would render for the target: the cheaper of local and reference that fits.
    assert out["choice"]["renderer"] in ("local", "mitsuba") and out["choice"]["bound"] <= 0.05
    assert out["unplanned"]["max_depth"] == -1
    assert out["seconds"]["pilots"] <= out["seconds"]["planner"]


@pytest.mark.slow  # ~1.5 s CPU (--cost-report): the planner's pilots and the planned render
def test_render_plan_says_what_it_chose(tiny_scene_file, tmp_path, capsys):
    from brdfkit.cli import main

    out = tmp_path / "x.exr"
    assert main(["render", str(tiny_scene_file), "--renderer", "mitsuba", "--plan", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "as planned for flip_ldr ≤ 0.02" in text and out.exists()


@pytest.mark.slow  # the planner's pilots on the tiny scene
def test_plan_says_when_no_configuration_meets_the_target(tiny_scene_file, capsys):
    # A choice whose bound exceeds the target (the reference's spp cap reached, as on material-row) is not
    # "the cheapest to meet the target": the line says that none meets it and names the closest.
    from dataclasses import replace

    from brdfkit.cli.plan import print_plan
    from brdfkit.plan.decide import make_plan
    from brdfkit.scene import load_scene

    p = make_plan(load_scene(tiny_scene_file), target=("flip_ldr", 0.05))
    print_plan(p)
    assert "cheapest to meet the target: " in capsys.readouterr().out
    print_plan(replace(p, choice=dict(p.choice, bound=0.0224, predicted=0.0202, target=0.02)))
    out = capsys.readouterr().out
    assert "cheapest to meet the target" not in out
    assert "no configuration meets the target within the spp cap (bounds above 0.02); closest: " in out
