"""``brdfkit compare`` end to end on small EXRs written in a temporary directory."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from brdfkit.cli import main
from brdfkit.compare import METRICS, DISPLAY_TRANSFORM_TEXT

H, W = 24, 32
SIGMA = 0.01


def _strict_json(text):
    """Parse JSON refusing NaN/Infinity, which are not JSON."""
    def no_constants(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=no_constants)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from brdfkit.io import write_exr

    d = tmp_path_factory.mktemp("cmp")
    rng = np.random.default_rng(5)
    y, x = np.mgrid[0:H, 0:W] / W
    truth = 0.3 + 0.5 * x[..., None] * np.array([1.0, 0.8, 0.6]) + 0.05 * np.cos(8 * y)[..., None]
    paths = {name: d / f"{name}.exr" for name in ("ref", "ref_b", "var", "test", "small", "nan", "gray", "rgba")}
    write_exr(paths["ref"], truth + rng.normal(size=truth.shape) * SIGMA)
    write_exr(paths["ref_b"], truth + rng.normal(size=truth.shape) * SIGMA)
    write_exr(paths["var"], np.full(truth.shape, SIGMA ** 2))
    test = truth.copy()
    test[:, W // 2:] *= 1.25
    write_exr(paths["test"], test)
    write_exr(paths["small"], truth[: H // 2])
    with_nan = truth.copy()
    with_nan[2, 3, 0] = np.nan
    write_exr(paths["nan"], with_nan)
    write_exr(paths["gray"], truth[..., :1])
    write_exr(paths["rgba"], np.concatenate([test, np.ones((H, W, 1))], axis=2))
    paths["not_exr"] = d / "not.exr"
    paths["not_exr"].write_text("this is not an image\n")
    paths["dir"] = d
    return {k: str(v) for k, v in paths.items()}


def test_table_output(files, capsys):
    assert main(["compare", files["ref"], files["test"]]) == 0
    out = capsys.readouterr().out
    for spec in METRICS.values():
        assert spec.label in out
    assert DISPLAY_TRANSFORM_TEXT in out


def test_json_with_floor_and_variance(files, capsys):
    rc = main(["compare", files["ref"], files["test"], "--json", "--floor-reference", files["ref_b"],
               "--variance", files["var"]])
    assert rc == 0
    data = _strict_json(capsys.readouterr().out)
    assert set(data["metrics"]) == set(METRICS)
    assert data["width"] == W and data["height"] == H and data["display_transform"] == DISPLAY_TRANSFORM_TEXT
    for row in data["metrics"].values():
        assert {"value", "floor", "below_noise", "label", "unit", "higher_is_better"} <= set(row)
    # the right half is 25 % too bright: far above the noise for the error metrics
    for name in ("flip_ldr", "rmse", "delta_e2000"):
        assert data["metrics"][name]["below_noise"] is False
    z = data["z_test"]
    assert z["correction"] == "sidak" and z["alpha"] == 0.01
    # the brightened half differs by 10–20σ: marked; the other half is noise: (almost) never marked
    assert z["significant_fraction"] == pytest.approx(0.5, abs=0.01)


def test_out_dir_maps(files, tmp_path, capsys):
    import matplotlib.image

    from brdfkit.io import read_exr

    out = tmp_path / "maps"
    assert main(["compare", files["ref"], files["test"], "-o", str(out), "--variance", files["var"],
                 "--json"]) == 0
    printed = _strict_json(capsys.readouterr().out)
    expected = {"reference.png", "test.png", "flip_ldr.png", "flip_ldr.exr", "flip_hdr.png", "flip_hdr.exr",
                "delta_e2000.png", "delta_e2000.exr", "difference.png", "difference.exr", "significant.png"}
    assert set(printed["maps"]) == expected
    assert {p.name for p in out.iterdir()} == expected | {"metrics.json"}  # no temporary files left
    assert _strict_json((out / "metrics.json").read_text()) == printed
    for name in expected:
        if name.endswith(".png"):
            assert matplotlib.image.imread(out / name).shape[:2] == (H, W), name
    diff = read_exr(out / "difference.exr")
    np.testing.assert_allclose(diff, read_exr(files["test"]) - read_exr(files["ref"]), atol=1e-6)
    flip_map = read_exr(out / "flip_ldr.exr")[..., 0]
    assert flip_map.mean() == pytest.approx(printed["metrics"]["flip_ldr"]["value"], rel=1e-5)


def test_identical_images_json_is_strict(files, capsys):
    assert main(["compare", files["ref"], files["ref"], "--json", "--metrics", "psnr,ssim"]) == 0
    data = _strict_json(capsys.readouterr().out)
    assert list(data["metrics"]) == ["psnr", "ssim"]
    assert data["metrics"]["psnr"]["value"] == "inf"
    assert data["metrics"]["ssim"]["value"] == pytest.approx(1.0)


def test_rgba_drops_alpha(files, capsys):
    assert main(["compare", files["ref"], files["rgba"], "--json", "--metrics", "rmse"]) == 0
    rgba = _strict_json(capsys.readouterr().out)["metrics"]["rmse"]["value"]
    assert main(["compare", files["ref"], files["test"], "--json", "--metrics", "rmse"]) == 0
    assert rgba == pytest.approx(_strict_json(capsys.readouterr().out)["metrics"]["rmse"]["value"])


@pytest.mark.parametrize("args,message", [
    (["{ref}", "{dir}/missing.exr"], "missing.exr: no such file"),
    (["{ref}", "{not_exr}"], "not.exr: not an OpenEXR file"),
    (["{ref}", "{small}"], "does not match the reference"),
    (["{ref}", "{nan}"], r"nan.exr: contains NaN or Inf"),
    (["{ref}", "{gray}"], "gray.exr: the test has 1 channel"),
    (["{ref}", "{test}", "--metrics", "ssim,lpips"], "unknown metric 'lpips'"),
    (["{ref}", "{test}", "--exposure", "inf"], "--exposure"),
    (["{ref}", "{test}", "--variance", "{small}"], "small.exr: shape"),
    (["{ref}", "{test}", "--floor-reference", "{ref}"], "identical"),
    (["{ref}", "{test}", "--variance", "{var}", "--alpha", "2"], "--alpha: expected a significance level .*, got 2"),
    (["{ref}", "{test}", "-o", "{ref}"], "exists and is not a folder"),
])
def test_user_errors_exit_2_with_one_line(files, capsys, tmp_path, args, message):
    argv = ["compare"] + [a.format(**files) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("brdfkit compare: error: ") and err.count("\n") == 1, err
    assert re.search(message, err), err


@pytest.mark.slow
def test_no_traceback_from_the_real_command(files, tmp_path):
    out = tmp_path / "never"
    proc = subprocess.run([sys.executable, "-m", "brdfkit.cli", "compare", files["ref"], files["not_exr"],
                           "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
    assert not out.exists()  # nothing written when the input is bad


# --- shell CI: variance layers, --test-variance, --fail-on and the exit status ------------------------


@pytest.fixture(scope="module")
def ci_files(tmp_path_factory):
    """A reference and tests as multi-layer EXRs (radiance + 'variance', as `brdfkit render` writes them)."""
    from brdfkit.io import write_exr, write_exr_layers

    d = tmp_path_factory.mktemp("ci")
    rng = np.random.default_rng(8)
    y, x = np.mgrid[0:H, 0:W] / W
    truth = 0.3 + 0.5 * x[..., None] * np.array([1.0, 0.8, 0.6])
    var = np.full(truth.shape, SIGMA**2)
    paths = {k: d / f"{k}.exr" for k in ("ref", "same", "bright", "plain_same", "var", "bright_small_var")}
    write_exr_layers(paths["ref"], {"radiance": truth + rng.normal(size=truth.shape) * SIGMA, "variance": var})
    write_exr_layers(paths["same"], {"radiance": truth + rng.normal(size=truth.shape) * SIGMA, "variance": var})
    write_exr_layers(paths["bright"], {"radiance": 1.1 * truth + rng.normal(size=truth.shape) * SIGMA,
                                       "variance": var})
    write_exr(paths["plain_same"], truth + rng.normal(size=truth.shape) * SIGMA)
    write_exr(paths["var"], var)
    # A 10 % brightening that the test's own (large) variance hides, but a small one would not.
    write_exr_layers(paths["bright_small_var"], {"radiance": 1.1 * truth, "variance": 100 * var})
    return {k: str(v) for k, v in paths.items()}


def test_variance_layers_are_read_from_both_images(ci_files, capsys):
    assert main(["compare", ci_files["ref"], ci_files["same"], "--json", "--metrics", "rmse"]) == 0
    z = _strict_json(capsys.readouterr().out)["z_test"]
    assert z["variance"].endswith("ref.exr (variance layer)") and z["test_variance"].endswith("same.exr (variance layer)")
    assert z["correction"] == "sidak" and z["significant_channel_fraction"] < 0.0025


def test_fail_on_exit_status(ci_files, capsys):
    rule = ["--fail-on", "significant>0.0025", "--fail-on", "flip>0.1"]
    assert main(["compare", ci_files["ref"], ci_files["same"], *rule]) == 0  # two estimates of one image
    out = capsys.readouterr().out
    assert "pass  significant>0.0025: significant = " in out and "pass  flip>0.1: flip_ldr = " in out
    assert main(["compare", ci_files["ref"], ci_files["bright"], *rule, "--json"]) == 1  # 10 % brighter
    data = _strict_json(capsys.readouterr().out)
    assert data["passed"] is False
    rows = {r["criterion"]: r for r in data["criteria"]}
    assert rows["significant>0.0025"]["failed"] and rows["significant>0.0025"]["value"] > 0.2
    assert rows["flip>0.1"]["failed"] is (rows["flip>0.1"]["value"] > 0.1)
    assert main(["compare", ci_files["ref"], ci_files["bright"], "--fail-on", "psnr<10"]) == 0
    capsys.readouterr()


def test_test_variance_counts(ci_files, capsys):
    """The same 10 % brightening: hidden by the test's own large variance, found without it."""
    rule = ["--fail-on", "significant>0.0025"]
    assert main(["compare", ci_files["ref"], ci_files["bright_small_var"], *rule]) == 0
    capsys.readouterr()
    assert main(["compare", ci_files["ref"], ci_files["bright_small_var"], *rule, "--test-variance",
                 ci_files["var"]]) == 1
    capsys.readouterr()


@pytest.mark.parametrize("args,message", [
    (["--fail-on", "flip=0.05"], "expected NAME OP VALUE"),
    (["--fail-on", "lpips>0.1"], "unknown name 'lpips'"),
    (["--fail-on", "flip>x"], "not a finite number"),
    (["--fail-on", "significant>2"], r"in \[0, 1\]"),
])
def test_fail_on_mistakes_exit_2(ci_files, capsys, args, message):
    assert main(["compare", ci_files["ref"], ci_files["same"], *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(message, err), err


def test_significant_needs_a_variance(ci_files, capsys):
    assert main(["compare", ci_files["plain_same"], ci_files["plain_same"], "--fail-on", "significant>0"]) == 2
    assert "needs a variance" in capsys.readouterr().err


def test_png_is_refused_as_radiance(ci_files, tmp_path, capsys):
    from brdfkit.display import display_u8
    from brdfkit.io import read_exr, write_png

    png = tmp_path / "looks.exr"  # an 8-bit PNG, even named .exr
    write_png(tmp_path / "x.png", display_u8(read_exr(ci_files["same"])[..., :3]))
    png.write_bytes((tmp_path / "x.png").read_bytes())
    assert main(["compare", ci_files["ref"], str(png), "--fail-on", "flip>0.05"]) == 2
    assert "is a PNG image (8-bit display values), not OpenEXR radiance" in capsys.readouterr().err


# --- the verdict: the estimator of the report and brdfkit.testing ------------------------------------


def test_verdict_is_noise_verdict_of_both_variances(ci_files, capsys):
    """The CLI's verdict is brdfkit.compare.noise.noise_verdict on the same arrays (one estimator)."""
    from brdfkit.compare.noise import noise_verdict
    from brdfkit.io import read_exr_layers

    for name, expected in (("same", "agrees within noise"), ("bright", "differs")):
        assert main(["compare", ci_files["ref"], ci_files[name], "--json", "--metrics", "rmse",
                     "--reference-spp", "64", "--test-spp", "16"]) == 0
        v = _strict_json(capsys.readouterr().out)["verdict"]
        r, t = read_exr_layers(ci_files["ref"]), read_exr_layers(ci_files[name])
        direct = noise_verdict(r[""], t[""], reference_variance=r["variance"], test_variance=t["variance"],
                               reference_spp=64, test_spp=16)
        assert v["verdict"] == expected == direct.text
        assert v["failed"] == direct.failed and v["min_dof"] == pytest.approx(direct.dof_min)


def test_fail_on_verdict_and_the_test_variance_file(ci_files, capsys):
    """The 10 % brightening: hidden by the test's own large variance layer, caught with the right
    variance given as --test-variance; --fail-on verdict turns that into the exit status."""
    assert main(["compare", ci_files["ref"], ci_files["bright_small_var"], "--fail-on", "verdict"]) == 0
    assert "verdict: agrees within noise" in capsys.readouterr().out
    assert main(["compare", ci_files["ref"], ci_files["bright_small_var"], "--fail-on", "verdict",
                 "--test-variance", ci_files["var"]]) == 1
    out = capsys.readouterr().out
    assert "verdict: differs" in out and "FAIL  verdict: verdict = differs" in out


@pytest.mark.parametrize("which,message", [
    ("missing", r"--test-variance \S*missing.exr: no such file"),
    ("small", r"--test-variance \S*small.exr: shape \(12, 32, 3\) does not match the image shape \(24, 32, 3\)"),
    ("negative", r"--test-variance \S*negative.exr: contains negative variance .* variance must be >= 0"),
    ("nan", r"--test-variance \S*nan.exr: contains NaN or Inf .* variance must be finite"),
])
def test_bad_test_variance_is_one_line(ci_files, tmp_path, capsys, which, message):
    from brdfkit.io import write_exr

    good = np.full((H, W, 3), SIGMA**2)
    bad = {"small": good[: H // 2], "negative": -good, "nan": np.where(np.arange(W)[:, None] == 3, np.nan, good)}
    path = tmp_path / f"{which}.exr"
    if which in bad:
        write_exr(path, bad[which])
    assert main(["compare", ci_files["ref"], ci_files["same"], "--test-variance", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and re.search(message, err), err


@pytest.mark.parametrize("args,message", [
    (["--test-spp", "1"], r"--test-spp: expected an integer ≥ 2, got 1 \(a variance is estimated"),
    (["--reference-spp", "many"], "--reference-spp: expected an integer ≥ 2"),
])
def test_bad_spp_is_one_line(ci_files, capsys, args, message):
    assert main(["compare", ci_files["ref"], ci_files["same"], *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(message, err), err


def test_fail_on_verdict_needs_a_variance(ci_files, capsys):
    assert main(["compare", ci_files["plain_same"], ci_files["plain_same"], "--fail-on", "verdict"]) == 2
    assert "--fail-on verdict: needs a variance" in capsys.readouterr().err


# --- stored references and brdfkit's own renders: the one layout ---------------------------------------


@pytest.mark.slow  # ~1.3 s CPU (--cost-report): a Mitsuba render stored, then compared
def test_compare_on_a_stored_reference_needs_no_variance_option(tmp_path, capsys):
    """A reference of the store, in the one layout or the older two-file one: its variance and spp come with
    it (the variance layer and header, or the -var.exr and sidecar), so no --variance and no --reference-spp."""
    from brdfkit.io import RenderHeader, write_render
    from brdfkit.render import references as R
    from brdfkit.scene import load_scene
    from layouts import to_two_file_layout
    from scenes import tiny_scene_toml

    (tmp_path / "tiny.toml").write_text(tiny_scene_toml(width=24, height=16, radius=0.8, light="area",
                                                        ground='{ model = "lambert", albedo = 0.5 }'))
    scene = load_scene(tmp_path / "tiny.toml")
    ref = R.get_reference(scene, spp=16, max_depth=2, store=tmp_path / "store")
    image = tmp_path / "store" / ref.meta["files"]["image"]["name"]
    test = R.render_reference(scene, spp=32, max_depth=2, seed=9)
    write_render(tmp_path / "test.exr", test.image, test.variance, header=RenderHeader.from_meta(test.meta))
    for layout in ("one file", "two files"):
        if layout == "two files":
            _, variance_file = to_two_file_layout(ref.path)
        assert main(["compare", str(image), str(tmp_path / "test.exr"), "--json", "--metrics", "rmse",
                     "--fail-on", "verdict"]) == 0, layout
        data = _strict_json(capsys.readouterr().out)
        assert data["verdict"]["passed"] and (data["verdict"]["reference_spp"], data["verdict"]["test_spp"]) == (16, 32)
        assert data["z_test"]["variance"] == (f"{image} (variance layer)" if layout == "one file" else str(variance_file))
        assert data["z_test"]["test_variance"] == f"{tmp_path / 'test.exr'} (variance layer)"


@pytest.mark.slow
def test_a_64_spp_local_render_agrees_with_a_256_spp_direct_light_render(tmp_path, capsys):
    """Issue 18's case: a correct local render at 64 spp against Mitsuba's direct light at 256 spp.  Without
    its variance the local image was taken as noise-free and "differed" (its antialiasing noise at the
    sphere's silhouette is real); with the variance layer `brdfkit render` now writes, it agrees."""
    from brdfkit.io import read_render, write_render

    local, direct = tmp_path / "local.exr", tmp_path / "direct.exr"
    assert main(["render", "sphere-point", "--renderer", "local", "--spp", "64", "-o", str(local)]) == 0
    assert main(["render", "sphere-point", "--renderer", "mitsuba", "--spp", "256", "--max-depth", "2",
                 "-o", str(direct)]) == 0
    capsys.readouterr()
    assert main(["compare", str(direct), str(local), "--json", "--metrics", "flip_ldr", "--fail-on", "verdict"]) == 0
    verdict = _strict_json(capsys.readouterr().out)["verdict"]
    assert verdict["passed"] and (verdict["reference_spp"], verdict["test_spp"]) == (256, 64)
    # The same image without its variance layer, as the local EXR used to be: it "differs".
    stripped = tmp_path / "no-variance.exr"
    write_render(stripped, read_render(local).image)
    assert main(["compare", str(direct), str(stripped), "--json", "--metrics", "flip_ldr", "--fail-on", "verdict"]) == 1
    assert not _strict_json(capsys.readouterr().out)["verdict"]["passed"]
