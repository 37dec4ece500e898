"""``brdfkit render`` end to end on a tiny scene: exit codes, files written, one-line errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from brdfkit.cli import main
from brdfkit.io import read_exr
from scenes import tiny_scene_toml



@pytest.fixture
def scene_file(tmp_path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(tiny_scene_toml(material='{ model = "lambert", albedo = [0.8, 0.4, 0.2] }'))
    return path


def test_mitsuba_to_exr_writes_image_and_variance(scene_file, tmp_path, capsys):
    from brdfkit.io import read_exr_layers

    out = tmp_path / "out" / "m.exr"  # the folder does not exist yet
    rc = main(["render", str(scene_file), "--renderer", "mitsuba", "--spp", "8", "-o", str(out)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert f"wrote {out} (radiance and variance) (mitsuba, depth ∞ (full light transport)" in printed
    assert " s)" in printed
    layers = read_exr_layers(out)  # one file: whole or absent together
    image, var = layers[""], layers["variance"]
    assert image.shape == var.shape == (12, 20, 3)
    # The sphere's centre is lit by a warm light reflection: R > G > B there, black background.
    assert image[6, 10, 0] > image[6, 10, 1] > image[6, 10, 2] > 0
    assert np.all(image[0, 0] == 0)
    assert np.all(var >= 0)


def test_local_to_png_and_local_matches_direct_mitsuba(scene_file, tmp_path):
    png = tmp_path / "l.png"
    assert main(["render", str(scene_file), "--renderer", "local", "--shading", "gouraud", "--out", str(png)]) == 0
    import matplotlib.image

    img = matplotlib.image.imread(png)
    assert img.shape[:2] == (12, 20) and img[6, 10, 0] > 0.1
    # Same pixels, same light: a local EXR equals Mitsuba's direct-only render up to sampling noise.
    a, b = tmp_path / "l.exr", tmp_path / "m.exr"
    assert main(["render", str(scene_file), "--renderer", "local", "--spp", "16", "--out", str(a)]) == 0
    assert main(["render", str(scene_file), "--renderer", "mitsuba", "--spp", "16", "--max-depth", "2",
                 "--out", str(b)]) == 0
    la, mb = read_exr(a), read_exr(b)
    lit = mb[..., 0] > 0.05
    assert lit.sum() > 20
    # A small render is one Mitsuba pass, so both renderers used the same pixel samples: a point
    # light's direct light then agrees to float rounding (issue 3 §4 asks mean relative error ≤ 1e-3).
    assert np.mean(np.abs(la - mb)[lit] / mb[lit]) < 1e-3


def test_reference_store_is_used_and_reused(scene_file, tmp_path, capsys):
    store = tmp_path / "refs"
    args = ["render", str(scene_file), "--renderer", "mitsuba", "--spp", "8", "--reference", "--store",
            str(store), "--out", str(tmp_path / "r.exr")]
    assert main(args) == 0
    first = capsys.readouterr().out
    [sidecar] = store.glob("tiny-*-spp8-seed0.json")  # named by content key (brdfkit.render.references)
    assert f"wrote reference {sidecar}" in first and sidecar.exists()
    assert (tmp_path / "r.exr").exists()
    stamp = sidecar.stat().st_mtime_ns
    assert main(args[:-2]) == 0  # no --out: the store is the output
    assert f"reused current reference {sidecar}" in capsys.readouterr().out
    assert sidecar.stat().st_mtime_ns == stamp, "a current reference is reused, not rewritten"
    assert main(args + ["--refresh"]) == 0
    assert sidecar.stat().st_mtime_ns != stamp


@pytest.mark.parametrize("argv, message", [
    (["no-such-scene"], "no such scene file or built-in scene"),
    (["{scene}", "--renderer", "raytracer"], "--renderer: expected one of 'local', 'mitsuba', got 'raytracer'"),
    (["{scene}", "--spp", "many"], "--spp: expected an integer in [1, 16777216], got 'many'"),
    (["{scene}", "--renderer", "mitsuba", "--spp", "1"], "--spp: expected an integer ≥ 2 for --renderer mitsuba"),
    (["{scene}", "--renderer", "mitsuba", "--max-depth", "0"], "--max-depth: expected an integer ≥ 1 or -1"),
    (["{scene}", "--renderer", "mitsuba", "--shading", "flat"], "--shading: applies to --renderer local only"),
    (["{scene}", "--max-depth", "3"], "--max-depth: applies to --renderer mitsuba only"),
    (["{scene}", "--shading", "smooth"], "--shading: expected one of 'flat', 'gouraud', 'phong', got 'smooth'"),
    (["{scene}", "--reference"], "--reference: applies to --renderer mitsuba only"),
    (["{scene}", "--renderer", "mitsuba", "--refresh"], "--refresh: only meaningful with --reference"),
    (["{scene}", "--out", "{tmp}/x.jpg"], "expected a file name ending in .exr or .png, got '.jpg'"),
    (["{scene}", "--out", "{scene}/x.exr"], "cannot write in"),
    (["{scene}", "--out", "{tmp}/x.png", "--exposure", "bright"], "--exposure: expected a number of stops"),
    (["{scene}", "--out", "{tmp}/x.exr", "--exposure", "1"], "--exposure: applies to a .png output only"),
    (["{tmp}/broken.toml"], "broken.toml: invalid TOML"),
    (["{scene}", "--spectral"], "--spectral: applies to --renderer mitsuba only (the local renderer transports "
                                "light in RGB"),
    (["{scene}", "--renderer", "mitsuba", "--spectral", "--rgb"], "argument --rgb: not allowed with argument --spectral"),
])
def test_errors_are_one_line_with_exit_2(argv, message, scene_file, tmp_path, capsys):
    (tmp_path / "broken.toml").write_text("[camera\nwidth = ")
    argv = [a.format(scene=scene_file, tmp=tmp_path) for a in argv]
    before = sorted(p.name for p in tmp_path.rglob("*"))
    assert main(["render", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("brdfkit render: error: ") and message in err, err
    assert err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.rglob("*")) == before, "an error must write nothing"


@pytest.mark.slow
def test_command_line_error_has_no_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "brdfkit.cli", "render", str(tmp_path / "missing.toml")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"brdfkit render: error: {tmp_path / 'missing.toml'}: no such scene file"


def test_classic_equation_prints_the_lectures_value(tmp_path, capsys, monkeypatch):
    # The lecture's worked example, by hand in brdfkit/scenes/classic-equation.toml: I = (0.552, 0.460, 0.328)
    # at every pixel. The README says `brdfkit render classic-equation` gives it: it must print it, not
    # only write it.
    monkeypatch.chdir(tmp_path)
    assert main(["render", "classic-equation"]) == 0
    out = capsys.readouterr().out
    assert "every pixel: (0.552, 0.460, 0.328)" in out
    image = read_exr(tmp_path / "classic-equation-local.exr")
    assert np.allclose(image.reshape(-1, 3).mean(axis=0), (0.552, 0.460, 0.328), atol=5e-4)


def test_a_varying_image_prints_its_mean_not_a_uniform_value(scene_file, tmp_path, capsys):
    assert main(["render", str(scene_file), "--renderer", "local", "-o", str(tmp_path / "a.exr"), "--json"]) == 0
    import json

    result = json.loads(capsys.readouterr().out)
    assert result["uniform"] is False and len(result["radiance"]) == 3
    assert main(["render", str(scene_file), "--renderer", "local", "-o", str(tmp_path / "a.exr")]) == 0
    assert "mean radiance: (" in capsys.readouterr().out


def test_a_local_exr_carries_its_variance_and_what_rendered_it(scene_file, tmp_path):
    from brdfkit.io import read_exr_layers, read_render
    from brdfkit.cli.render import local_effects
    from brdfkit.render.local import LocalRenderer
    from brdfkit.scene import load_scene

    out = tmp_path / "l.exr"
    assert main(["render", str(scene_file), "--renderer", "local", "--spp", "8", "--seed", "3", "-o", str(out)]) == 0
    stored = read_render(out)
    assert set(read_exr_layers(out)) == {"", "variance"}
    assert stored.variance.shape == stored.image.shape == (12, 20, 3) and np.all(stored.variance >= 0)
    assert stored.variance.max() > 0, "the sphere's silhouette pixels vary between samples"
    h = stored.header
    assert (h.spp, h.seed, h.renderer, h.spectral, h.pixel_sampling, h.scene) == (8, 3, "local", False, "box", "tiny")
    assert h.variant.endswith("_rgb") and h.max_depth is None
    # The mean is the local renderer's own image at these samples (the moments come from the same passes).
    scene = load_scene(scene_file)
    plain = LocalRenderer(scene, effects=local_effects(scene, {})).render(spp=8, seed=3).image
    np.testing.assert_allclose(stored.image, plain, rtol=1e-5, atol=1e-7)
    # One sample per pixel gives no variance to estimate: no layer, and the header says 1 spp.
    one = tmp_path / "one.exr"
    assert main(["render", str(scene_file), "--renderer", "local", "--spp", "1", "-o", str(one)]) == 0
    assert read_render(one).variance is None and read_render(one).header.spp == 1


@pytest.mark.slow  # four Mitsuba renders, two of them spectral (their kernels compile apart)
def test_spectral_and_rgb_switch_mitsubas_transport_and_the_file_says_which(scene_file, tmp_path, capsys):
    from brdfkit.io import read_render

    spectral_scene = tmp_path / "spectral.toml"
    spectral_scene.write_text(tiny_scene_toml(material='{ model = "lambert", albedo = 0.5 }').replace(
        "intensity = [20, 20, 20]", 'intensity = { type = "spectrum", value = [[400, 10], [550, 30], [700, 20]] }'))
    runs = {}
    for name, scene, flags in (("default", spectral_scene, []), ("rgb", spectral_scene, ["--rgb"]),
                               ("rgb-scene", scene_file, []), ("spectral", scene_file, ["--spectral"])):
        out = tmp_path / f"{name}.exr"
        assert main(["render", str(scene), "--renderer", "mitsuba", "--spp", "4", "--max-depth", "2", *flags,
                     "-o", str(out)]) == 0
        runs[name] = (read_render(out), capsys.readouterr().out)
    # A scene that gives spectra renders spectrally by default, in RGB with --rgb; an RGB scene the other way.
    for name, spectral in (("default", True), ("rgb", False), ("rgb-scene", False), ("spectral", True)):
        header = runs[name][0].header
        assert header.spectral is spectral and header.variant.endswith("_spectral" if spectral else "_rgb"), name
    assert ", spectral," in runs["default"][1] and ", RGB," in runs["rgb"][1]
    assert not np.array_equal(runs["default"][0].image, runs["rgb"][0].image)
