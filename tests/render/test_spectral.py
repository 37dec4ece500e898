"""Spectral transport: the same file renders both ways; where the scene is grey the two agree within
noise; where it has spectra, the spectral render is the colour-science answer (issue 9, section 5)."""

from __future__ import annotations

import numpy as np
import pytest

from brdfkit.colour import WAVELENGTHS, _cmfs, xyz_to_rgb
from brdfkit.compare import z_test
from brdfkit.effects import Effects
from brdfkit.render.references import render_reference
from brdfkit.scene import load_scene, loads
from brdfkit.spectra import colorchecker_names, spectrum_from_spec


def _small(name: str, width: int, height: int):
    scene = load_scene(name)
    scene.camera.width, scene.camera.height = width, height
    return scene


def _both(scene, spp, max_depth=-1):
    return [render_reference(scene, spp=spp, max_depth=max_depth, seed=s, effects=Effects(spectral=sp))
            for s, sp in ((0, False), (1, True))]


def test_a_grey_scene_renders_the_same_spectrally_and_in_rgb():
    # The white furnace is grey: RGB (1, 1, 1) upsamples to a flat spectrum, and D65-referenced
    # light to D65 — the two transports estimate one image.  A z-test with both variances.
    rgb, spectral = _both(_small("white-furnace", 24, 24), 256)
    zt = z_test(rgb.image, spectral.image, reference_variance=rgb.variance, test_variance=spectral.variance)
    assert zt.fraction == 0.0, zt.fraction
    # and the spectral white furnace vanishes: the sphere is the background, radiance 1.
    centre = spectral.image[8:16, 8:16]
    sigma = np.sqrt(spectral.variance[8:16, 8:16].sum(axis=(0, 1))) / 64
    assert np.all(np.abs(centre.mean(axis=(0, 1)) - 1.0) < 4 * sigma + 1e-3), centre.mean(axis=(0, 1))


@pytest.mark.parametrize("illuminant", ["A", "F2"])
def test_colorchecker_patches_are_the_colour_science_answer(illuminant):
    """Each patch's mean pixel in a spectral direct-light render equals ∫ρ(λ)E(λ)x̄(λ)dλ/∫ȳ → sRGB,
    divided by π (a Lambertian patch under normal irradiance E), computed with colour-science — no
    render — within the render's own noise; the RGB render equals the RGB product instead."""
    scene = load_scene(f"colorchecker-{illuminant.lower()}")
    scene.camera.width, scene.camera.height = 66, 44  # 11 × 11 px per patch, as the chart's layout
    rgb, spectral = _both(scene, 64, max_depth=2)
    lam = np.asarray(WAVELENGTHS, float)
    cmfs = _cmfs()
    E = scene.lights[0].irradiance
    for i, name in enumerate(colorchecker_names()):
        rho = spectrum_from_spec("r", {"type": "colorchecker", "name": name}, kind="reflectance")
        # outside the sRGB gamut (orange under A has negative blue) the render's mean is clipped at 0
        want_spectral = np.maximum(xyz_to_rgb((rho.at(lam) * E.at(lam)) @ cmfs / cmfs[:, 1].sum()) / np.pi, 0.0)
        want_rgb = np.asarray(rho.rgb()) * np.asarray(E.rgb()) / np.pi
        row, col = divmod(i, 6)
        sl = (slice(row * 11 + 3, row * 11 + 8), slice(col * 11 + 3, col * 11 + 8))  # inside the patch
        for ref, want in ((spectral, want_spectral), (rgb, want_rgb)):
            got = ref.image[sl].reshape(-1, 3).mean(axis=0)
            sigma = np.sqrt(ref.variance[sl].reshape(-1, 3).sum(axis=0)) / 25
            assert np.all(np.abs(got - want) <= 4 * sigma + 2e-6 * np.abs(want) + 1e-7), (name, got, want, sigma)


def test_the_same_file_renders_both_ways_and_the_store_tells_them_apart(tmp_path):
    from brdfkit.render.references import get_reference

    scene = _small("conductors", 32, 16)
    refs = [get_reference(scene, spp=16, max_depth=2, store=tmp_path, effects=Effects(spectral=sp))
            for sp in (False, True)]
    assert refs[0].path != refs[1].path and refs[0].meta["key"] != refs[1].meta["key"]
    assert refs[1].meta["effects"]["spectral"] is True and refs[1].meta["variant"].endswith("_spectral")
    # A conductor's Fresnel curve over wavelength is not its RGB reduction: the two images differ.
    lit = refs[0].image.max(axis=2) > 0.05
    assert np.abs(refs[0].image[lit] - refs[1].image[lit]).mean() > 0.01


SPECTRUM_ERRORS = [
    ('intensity = { type = "illuminant", name = "Q7" }', "lights[0].intensity.name: expected a CIE illuminant"),
    ('intensity = { type = "blackbody", temperature = 50 }', "lights[0].intensity.temperature: expected a number in [500"),
    ('intensity = { type = "blackbody" }', "lights[0].intensity.temperature"),
    ('intensity = { type = "spectrum", value = [[500, 1]] }', "lights[0].intensity.value: expected 2 to"),
    ('intensity = { type = "spectrum", value = [[600, 1], [500, 2]] }', "wavelengths must increase"),
    ('intensity = { type = "spectrum", value = [[1000, 1], [1100, 2]] }', "miss the visible range"),
    ('intensity = { type = "spectrum", filename = "nope.spd" }', "lights[0].intensity.filename: no such spectrum file 'nope.spd'"),
    ('intensity = { type = "spectrum", value = [[400, 1], [700, 1]], filename = "x.spd" }', "exactly one of value"),
    ('intensity = { type = "colorchecker", name = "dark skin" }', "a ColorChecker patch is a reflectance"),
    ('intensity = { type = "illuminant", name = "A", scale = -1 }', "lights[0].intensity.scale"),
    ('intensity = { type = "illuminant", name = "A", colour = 1 }', "lights[0].intensity.colour: unknown key"),
    ('intensity = { type = "rainbow" }', "lights[0].intensity.type: expected one of"),
]


@pytest.mark.parametrize("line, message", SPECTRUM_ERRORS, ids=[m for _, m in SPECTRUM_ERRORS])
def test_bad_spectra_are_named(line, message):
    text = f"""
[camera]
[[shapes]]
type = "sphere"
material = {{ model = "lambert", albedo = 0.5 }}
[[lights]]
type = "point"
position = [0, 2, 2]
{line}
"""
    with pytest.raises(Exception) as err:
        loads(text, label="s.toml")
    assert message in str(err.value) and str(err.value).startswith("s.toml: "), str(err.value)


def test_reflectance_spectra_must_lie_in_0_1_and_names_must_exist():
    base = '[camera]\n[[shapes]]\ntype = "sphere"\nmaterial = {{ model = "lambert", albedo = {a} }}\n' \
           '[[lights]]\ntype = "point"\nposition = [0, 2, 2]\nintensity = 1\n'
    for a, msg in (('{ type = "spectrum", value = [[400, 0.5], [700, 1.5]] }', "values must lie in [0, 1]"),
                   ('{ type = "colorchecker", name = "dark skin 2" }', "expected a ColorChecker patch"),
                   ('{ type = "blackbody", temperature = 3000 }', "a blackbody is an emission spectrum")):
        with pytest.raises(Exception, match=msg.replace("[", r"\[").replace("]", r"\]")):
            loads(base.format(a=a), label="s.toml")
    gold = base.format(a="0.5").replace('{ model = "lambert", albedo = 0.5 }',
                                        '{ model = "microfacet", fresnel = { type = "conductor", material = "Au" } }')
    assert loads(gold).shapes[0].material.fresnel.eta.kind == "ior"
    with pytest.raises(Exception, match=r"shapes\[0\].material.fresnel.material: expected one of .*'Au'.*got 'Unobtainium'"):
        loads(gold.replace('"Au"', '"Unobtainium"'), label="s.toml")
    with pytest.raises(Exception, match="give a material name or eta and k, not both"):
        loads(gold.replace('material = "Au"', 'material = "Au", eta = 1.5, k = 1'), label="s.toml")
