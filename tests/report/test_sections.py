"""The report's suite-wide sections (brdfkit/report/sections.py): the planner's predictions beside the
contributions measured from the report's own renders, the committed proof by ablation, the lecture's
shading artefacts, and the rough spheres' energy with and without multiple-scattering compensation."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from brdfkit.report import sections as S
from scenes import tiny_scene_toml

NAME = "tiny<script>alert(1)</script>|*x*"


# --- the lecture's artefacts ----------------------------------------------------------------------------


def test_artefacts_section_shows_every_committed_artefact_with_figure_sentence_and_number():
    from brdfkit.lecture.artefacts import ARTEFACTS

    folder = S.artefact_folder()
    assert folder is not None, "docs/lecture/artefacts.json is committed"
    items = json.loads((folder / "artefacts.json").read_text())
    assert [a["name"] for a in items] == list(ARTEFACTS), "the committed figures are every artefact, in order"
    sec = S.artefacts_section()
    assert sec.html.count("data:image/png;base64,") == len(items)
    import html

    for a in items:
        assert html.escape(a["explanation"]) in sec.html and S.md_escape(a["explanation"]) in sec.markdown
        assert not S.headline(a["name"], a["numbers"]).startswith("no scalar")
    # The measured figure is the committed number, not a sentence fragment.
    mach = next(a for a in items if a["name"] == "mach-bands")["numbers"]
    assert f"Gouraud {mach['max_abs_jump_gouraud']:.3f}, Phong {mach['max_abs_jump_phong']:.3f}" in sec.html
    assert "brdfkit lecture artefacts -o docs/lecture" in sec.html  # how to regenerate them


def test_artefacts_section_says_when_the_figures_are_absent(tmp_path):
    sec = S.artefacts_section(folder=tmp_path)
    assert "absent" in sec.html and "data:image" not in sec.html and "absent" in sec.markdown


# --- the committed proof by ablation ---------------------------------------------------------------------


def test_committed_ablation_is_consistent_and_says_where_it_comes_from():
    data = S.load_ablation()
    assert data is not None, f"{S.ABLATION_FILE} is committed"
    about, summary, rows = data["about"], data["summary"], data["rows"]
    assert about["command"].startswith("brdfkit bench planner") and about["date"] and about["commit"]
    measured = [r for r in rows if r["evidence"] != "proof"]
    assert summary["effects_measured"] == len(measured)
    assert summary["agreeing"] == sum(r["agrees"] for r in measured)
    assert summary["misses"] == sum(r["miss"] for r in rows)
    html, md = S._ablation_parts()
    text = "\n".join(html)
    assert about["command"] in text and about["date"] in text and "Not computed by this report" in text
    assert "\n".join(md).count("\n|") >= len([r for r in rows if not (r["evidence"] == "proof" and r["measured"] == 0)])


def test_the_page_says_where_committed_plans_differ_from_this_runs():
    from brdfkit.plan.decide import Decision, ScenePlan
    from brdfkit.plan.predict import Prediction

    data = S.load_ablation()
    name, committed = next(iter(data["plans"].items()))
    decisions = [Decision(Prediction(e["effect"], e["renderer"], e["value"], e["sigma"], e["evidence"], e["reason"]),
                          e["kept"], e["why"]) for e in committed["effects"]]
    same = ScenePlan(name, ("flip_ldr", 0.02), decisions, {}, {}, {}, {})
    assert S._same_decisions(committed, same)
    html, _ = S._ablation_parts(current={name: same})
    assert "for 1 of 1 scenes." in html[1]
    decisions[0].kept = not decisions[0].kept
    html, _ = S._ablation_parts(current={name: same})
    assert "for 0 of 1 scenes" in html[1] and f"not for {name}" in html[1]


def test_committed_section_references_are_current():
    """The energy section's committed path-traced renders still match the scene, the BRDF code and the
    Mitsuba conversion (re-render: python -m brdfkit.report.sections references)."""
    from brdfkit.render.references import get_reference
    from brdfkit.scene import load_scene

    folder = S.section_store()
    assert folder is not None
    scene = load_scene(S.MS_SCENE)
    for m, seed in ((S.MS_TRUTH, 0), (S.MS_TRUTH, 1), ("none", 0)):
        ref = get_reference(S.rough_spheres(scene, m), spp=S.MS_REFERENCE_SPP, max_depth=-1, seed=seed, store=folder,
                            render_if_missing=False, progress=False)
        assert ref.path.parent == folder


def test_a_builtin_scene_unchanged_since_the_committed_run_shows_its_plan_and_says_so():
    from dataclasses import replace

    from brdfkit.scene import load_scene

    committed = S.load_ablation()
    scene = load_scene("sphere-point")
    sp, source = S.scene_plan(scene, committed)
    assert source.startswith("planned by the committed run") and committed["about"]["date"] in source
    assert sp.to_json()["effects"] == committed["plans"]["sphere-point"]["effects"]
    # The same name with other content (a smaller image) is planned here, and the page says so.
    smaller = replace(scene, camera=replace(scene.camera, width=32, height=32))
    sp, source = S.scene_plan(smaller, committed)
    assert source.startswith("planned in this run") and sp.scene == "sphere-point"


def test_ablation_part_says_when_the_result_is_absent(tmp_path):
    html, md = S._ablation_parts(tmp_path / "none.json")
    assert "absent" in html[0] and "brdfkit bench planner --json" in md[1]


# --- the planner against the report's own renders (a small suite run) -------------------------------------

SCENE = tiny_scene_toml(name=NAME, width=32, height=24, material='{ model = "lambert", albedo = 0.6 }',
                        ground='{ model = "lambert", albedo = 0.5 }')


@pytest.fixture(scope="module")
def suite_result(tmp_path_factory):
    from brdfkit.report.suite import QUICK_LADDER, SuiteOptions, run_scene
    from brdfkit.scene import load_scene

    root = tmp_path_factory.mktemp("sections")
    (root / "tiny.toml").write_text(SCENE)
    scene = load_scene(root / "tiny.toml")
    return run_scene(scene, SuiteOptions(ladder=QUICK_LADDER, reference_spp=64, store=root / "refs", progress=False))


@pytest.mark.slow
def test_planner_section_puts_measured_beside_predicted(suite_result):
    from brdfkit.compare import compare
    from brdfkit.plan.decide import DEFAULT_TARGET, make_plan

    r = suite_result
    sp = make_plan(r.scene)
    rows = {row[0]: row for row in S.plan_rows(r, sp)}
    metric = DEFAULT_TARGET[0]
    # Shadows: the measured value is the metric between the report's two local renders, recomputed here.
    on = next(c for c in r.candidates if c.method == "local (Phong shading)" and c.spp == 64)
    off = next(c for c in r.candidates if c.method == "local (no shadows)")
    want = compare(on.image, off.image, metrics=[metric], exposure=r.exposure, mask=r.mask)[metric].value
    shadows = rows["shadows"]
    assert shadows[5] == pytest.approx(want, rel=1e-9) and shadows[5] > 0
    assert "local renderer with and without shadow rays" in shadows[6]
    # Interreflection: depth 2 against depth ∞ of the report's own Mitsuba ladder, on the same row as the pilot's.
    bounce = rows["bounces beyond depth 2"]
    assert bounce[3] == "pilot" and bounce[5] is not None and bounce[5] > 0
    full = max((c for c in r.candidates if c.method == "mitsuba depth ∞"), key=lambda c: c.spp)
    cut = next(c for c in r.candidates if c.method == "mitsuba depth 2" and c.spp == full.spp)
    assert bounce[5] == pytest.approx(compare(full.image, cut.image, metrics=[metric], exposure=r.exposure,
                                              mask=r.mask)[metric].value, rel=1e-9)
    # Effects the report has no pair for say so instead of showing a number; proofs are not measured.
    assert rows["bounces beyond depth 4"][3] == "pilot"
    assert rows["bounces beyond depth 4"][5] is None and "no depth 4" in rows["bounces beyond depth 4"][6]
    assert rows["spectral"][3] == "proof" and rows["spectral"][5] is None and "proof" in rows["spectral"][6]

    sec = S.planner_section([r])
    tr = next(t for t in re.findall(r"<tr>.*?</tr>", sec.html) if "<td class=\"l\">shadows</td>" in t)
    cells = re.findall(r"<td[^>]*>(.*?)</td>", tr)
    from brdfkit.report.html import format_cell

    assert sp.decisions[0].prediction.effect == "shadows"
    assert cells[2].startswith(format_cell(sp.decisions[0].prediction.value[metric]) + " ± ")
    assert cells[5] == format_cell(want)
    # Escaping: the scene's name, with HTML and Markdown in it, is text in both.
    assert "<script>" not in sec.html and "&lt;script&gt;alert(1)&lt;/script&gt;" in sec.html
    assert "<script>" not in sec.markdown and S.md_escape(NAME) in sec.markdown


# --- multiple scattering ------------------------------------------------------------------------------


ROUGH = tiny_scene_toml(name="rough", width=32, height=24,
                        material='{ model = "microfacet", distribution = "ggx", alpha = 0.8, fresnel = { type = "one" } }')


@pytest.mark.slow
def test_energy_of_a_rough_sphere_with_and_without_compensation(tmp_path):
    from brdfkit.scene import load_scene

    (tmp_path / "rough.toml").write_text(ROUGH)
    e = S.measure_energy(load_scene(tmp_path / "rough.toml"), store=tmp_path / "refs", reference_spp=256,
                         local_spp=256)
    truth = e.energy[f"path traced, {S.MS_TRUTH} (truth)"][0]
    sigma = e.truth_sigma[0]
    assert e.masks[0].sum() > 50 and sigma > 0
    # With F = 1 at alpha 0.8 single scattering keeps well under 90 % of the light; path tracing does not
    # bring it back (the loss is inside the BRDF), and the local renderer loses the same.
    assert e.energy["path traced, none"][0] < truth - 10 * sigma
    assert e.energy["local, none"][0] < 0.9 * truth
    # One convex sphere under a point light: path tracing is direct light only, so the local renderer with
    # the same compensation estimates the same pixel integrals. At equal spp both means carry about the
    # same pixel-sampling noise (a point light: no other randomness), so their difference's σ is √2·σ.
    assert abs(e.energy["local, kulla-conty"][0] - truth) < 5 * math.sqrt(2) * sigma
    assert e.metrics["local, kulla-conty"]["flip_ldr"] < e.metrics["local, none"]["flip_ldr"]
    html, md = S.energy_parts(e, "rough<b>")
    text = "\n".join(html)
    assert "rough&lt;b&gt;" in text and "<b>" not in text and text.count("data:image/png") == len(e.images)
    for label in e.images:
        assert label in text and S.md_escape(label) in "\n".join(md)


def test_the_artefact_figures_dpi_and_smallest_font_are_what_the_section_assumes():
    """The page check computes each figure's shown text size from ARTEFACT_FONT_PT at ARTEFACT_DPI."""
    import re

    from brdfkit.plot.data import PNG_DPI
    from brdfkit.report.sections import ARTEFACT_DPI, ARTEFACT_FONT_PT

    assert ARTEFACT_DPI == PNG_DPI
    import brdfkit.lecture.artefacts as artefacts

    source = Path(artefacts.__file__).read_text()
    sizes = [float(x) for x in re.findall(r"fontsize=(\d+(?:\.\d+)?)", source)]
    assert sizes and min(sizes) == ARTEFACT_FONT_PT


def test_planner_depth_contribution_is_measured_where_the_ladders_stop_at_different_spp():
    # The report's path-tracing ladders stop where they no longer move (depth 2 at 256 spp, depth ∞ at
    # 1024): the planner section said "the report renders no depth 2" on every scene although it does.
    from types import SimpleNamespace as NS

    rng = np.random.default_rng(1)
    full = {s: rng.uniform(0.2, 0.8, (24, 24, 3)).astype(np.float32) for s in (64, 256, 1024)}
    cut = {s: 0.5 * full[s] for s in (64, 256)}
    cands = ([NS(method="mitsuba depth ∞", spp=s, image=im) for s, im in full.items()]
             + [NS(method="mitsuba depth 2", spp=s, image=im) for s, im in cut.items()])
    r = NS(candidates=cands, mask=np.ones((24, 24), bool), exposure=0.0)
    decision = NS(prediction=NS(effect="bounces beyond depth 2", evidence="pilot", setting={"max_depth": 2}))
    value, how = S.measured_contribution(r, decision, "flip_ldr")
    assert value is not None and value > 0.05 and "256 spp" in how
    assert value == pytest.approx(S._metric("flip_ldr", full[256], cut[256], r.mask, 0.0))
    r.candidates = [c for c in cands if c.method != "mitsuba depth 2"]
    assert S.measured_contribution(r, decision, "flip_ldr") == (None, "the report renders no depth 2")


def test_a_run_of_user_scenes_leaves_out_the_built_in_suites_sections(monkeypatch):
    # `brdfkit report --scenes my.toml` appended the suite's ablation, lecture and energy sections.
    from types import SimpleNamespace as NS

    from brdfkit.scene import load_scene, loads

    builtin = load_scene("sphere-point")
    mine = loads(tiny_scene_toml(name="sphere-point"))  # a user's scene under a built-in name: not the suite's
    assert S.is_builtin(builtin) and not S.is_builtin(mine)

    calls = []
    monkeypatch.setattr(S, "planner_section", lambda results, suite=True: calls.append(("planner", suite)) or "P")
    monkeypatch.setattr(S, "artefacts_section", lambda: calls.append(("artefacts",)) or "A")
    monkeypatch.setattr(S, "multiple_scattering_section", lambda results, store=None: calls.append(("energy",)) or "E")
    user = S.report_sections([NS(scene=mine)])
    assert calls == [("planner", False)] and user[0] == "P"
    assert user[1].id == "suite" and "left out" in user[1].html and "left out" in user[1].markdown
    calls.clear()
    assert S.report_sections([NS(scene=mine), NS(scene=builtin)]) == ["P", "A", "E"]
    assert calls == [("planner", True), ("artefacts",), ("energy",)]
