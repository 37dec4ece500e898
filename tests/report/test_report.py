"""``brdfkit report`` end to end on a tiny scene: files, tables, escaping, and the page in Chromium."""

import subprocess
import sys

import pandas as pd
import pytest

from brdfkit.report.browser import check_page
from browsers import need_browser
from scenes import tiny_scene_toml

# A name and description with HTML in them: the report must show them as text.
SCENE = tiny_scene_toml(name="tiny<script>alert(1)</script>", description="a <b>bold</b> & risky description",
                        width=32, height=32, material='{ model = "lambert", albedo = 0.6 }',
                        ground='{ model = "phong", kd = 0.4, ks = 0.2, exponent = 20 }')


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    scene = root / "tiny.toml"
    scene.write_text(SCENE)
    proc = subprocess.run(
        [sys.executable, "-m", "brdfkit.cli", "report", "--scenes", str(scene), "--quick",
         "--reference-spp", "64", "--store", str(root / "refs"), "-o", str(root / "out" / "t"),
         "--no-progress"],
        capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return root / "out" / "t", proc


@pytest.mark.slow
def test_report_writes_html_markdown_and_csv(report):
    out, proc = report
    index = out / "index.html"
    assert proc.stdout.strip().splitlines()[-1] == str(index.resolve())
    df = pd.read_csv(out / "metrics.csv")
    # One row per comparison, with every metric, its floor and the times.
    for col in ("flip_ldr", "flip_ldr_floor", "ssim", "ssim_floor", "delta_e2000", "psnr", "relmse",
                "rmse", "flip_hdr", "seconds", "compile_seconds", "significant_fraction"):
        assert col in df.columns
    methods = set(df.method)
    assert {"local (Phong shading)", "local (no shadows)", "mitsuba depth 2", "mitsuba depth ∞"} <= methods
    assert not any(m in methods for m in ("local phong", "local gouraud", "local flat"))
    assert (df.seconds > 0).all()
    # HDR-FLIP (about a second per image, not on the page) only with --all-metrics (tests/report/test_suite.py)
    assert df.flip_hdr.isna().all() and df.flip_hdr_floor.isna().all()
    # work is counted for the Phong-shading ladder and every path-traced rung, more of it at more spp
    counted = df[(df.method == "local (Phong shading)") | (df.renderer == "mitsuba")]
    assert counted.work_total_rays.notna().all()
    deep = df[df.method == "mitsuba depth ∞"].sort_values("spp")
    assert deep.work_total_rays.is_monotonic_increasing
    md = (out / "report.md").read_text()
    assert "## Summary per model" in md and "Time to reach" in md


@pytest.mark.slow
def test_summary_has_one_row_per_model_and_answers_the_three_questions(report):
    """The tiny scene has a Lambert sphere on a Phong ground: two rows, each with its own gap, its largest
    effect, the correctness check and the knees; the per-object table has both objects."""
    out, _ = report
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary.model) == ["Lambert", "Phong"]
    assert summary.scored.all()
    # the two models are scored on their own pixels: different gaps
    assert summary.gap_flip.nunique() == 2
    # light bounces between sphere and ground, nothing else is left out: interreflection is the largest
    assert set(summary.largest_effect) == {"interreflection"}
    # the local renderer is right: it agrees with Mitsuba's direct-only render within noise
    assert summary.correct.all()
    assert (summary.correct_significant_fraction <= 0.01).all()
    assert summary.local_knee_spp.notna().all() and summary.path_knee_spp.notna().all()
    objects = pd.read_csv(out / "objects.csv")
    assert set(objects.region) == {"model", "object"}
    assert len(set(objects[objects.region == "object"].object)) == 2


@pytest.mark.slow
def test_report_numbers_are_the_metrics_of_the_renders_they_name(report):
    """The CSV's numbers, recomputed from the renders they name: the base local render (Phong shading,
    the top of its spp ladder, seed 7) against the stored reference, and the noise floor between the
    two stored references — with brdfkit.compare directly, not through the report."""
    from brdfkit.compare import compare
    from brdfkit.plan import plan
    from brdfkit.render.local import LocalRenderer
    from brdfkit.render.references import get_reference
    from brdfkit.report.suite import BASE_SPP, COVERAGE_MIN, auto_exposure
    from brdfkit.scene import load_scene

    out, _ = report
    root = out.parent.parent
    scene = load_scene(root / "tiny.toml")
    refs = [get_reference(scene, spp=64, max_depth=-1, seed=s, store=root / "refs", render_if_missing=False)
            for s in (0, 1)]
    local = LocalRenderer(scene, effects=plan(scene).local_effects()).render(spp=BASE_SPP, seed=7)
    mask = local.mask >= COVERAGE_MIN
    exposure = auto_exposure(refs[0].image, mask)
    want = compare(refs[0].image, local.image, metrics=["flip_ldr", "ssim", "relmse"], exposure=exposure, mask=mask)
    floor = compare(refs[0].image, refs[1].image, metrics=["flip_ldr"], exposure=exposure, mask=mask)
    df = pd.read_csv(out / "metrics.csv")
    row = df[(df.method == "local (Phong shading)") & (df.spp == BASE_SPP)].iloc[0]
    for name in ("flip_ldr", "ssim", "relmse"):
        assert row[name] == pytest.approx(want[name].value, rel=1e-6), name
    assert row["flip_ldr_floor"] == pytest.approx(floor["flip_ldr"].value, rel=1e-6)


@pytest.mark.slow
def test_names_from_scene_files_are_escaped(report):
    out, _ = report
    html = (out / "index.html").read_text()
    assert "<script>alert(1)</script>" not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "<b>bold</b>" not in html and "&lt;b&gt;bold&lt;/b&gt; &amp; risky" in html
    # report.md is Markdown: backslash escapes (shown as written by a Markdown renderer), no HTML entities
    md = (out / "report.md").read_text()
    assert "<script>alert(1)</script>" not in md and "<b>bold</b>" not in md
    assert r"\<script\>alert(1)\</script\>" in md and r"\<b\>bold\</b\> & risky" in md
    assert "&#x27;" not in md and "&quot;" not in md and "&amp;" not in md


@pytest.mark.slow
def test_page_loads_every_image_without_console_errors(report):
    need_browser()
    out, _ = report
    check = check_page(out / "index.html")
    # scenes and sections are folded: the first screen, then one line per fold; an anchor opens its fold
    assert check.folds >= 3 and check.folded_height_px < check.open_height_px / 2
    assert check.interactions["anchor_opens"]
    assert check.images >= 8
    assert check.loaded == check.images
    assert check.console_errors == []
    assert check.min_font_px >= 11
    # every chart's and drawn figure's smallest text, at the size it is shown, is at least 11 px
    assert check.min_chart_text_px >= 11
    act = check.interactions
    assert act["zoom_open"] and act["zoom_closed"]
    assert act["zoom_width"] > 2 * act["thumb_width"]
    # the flip view shows one image at a time, steps with its buttons, and all of them side by side
    assert act["flip_views"] >= 3
    assert len(act["shown_first"]) == 1 and len(act["shown_second"]) == 1
    assert act["shown_first"] != act["shown_second"] != act["shown_after_flip"]
    assert act["shown_side"] == act["flip_views"] and act["side_loaded"]


def test_bad_options_are_one_line_errors(tmp_path, capsys):
    # In process (an uncaught exception fails the test as a traceback would); the installed command's
    # exit status and stderr are tests/robustness's subject.
    from brdfkit.cli import main

    (tmp_path / "file").write_text("")
    for args, needle in ((["-o", str(tmp_path / "file")], "-o/--out"), (["--reference-spp", "1"], "--reference-spp"),
                         (["--scenes", "no-such-scene"], "no-such-scene")):
        assert main(["report", "-o", str(tmp_path / "r"), *args]) == 2
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert [p.name for p in tmp_path.iterdir()] == ["file"]
