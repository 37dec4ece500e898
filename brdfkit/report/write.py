"""Turn suite results into ``metrics.csv``, ``report.md`` and a self-contained ``index.html``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from brdfkit.colour import REC709_LUMINANCE
from brdfkit.compare.metrics import METRICS, heading
from brdfkit.io import atomic_write, make_dirs, write_text
from brdfkit.render.references import converged
from brdfkit.render.timing import MAX_TIMINGS, MIN_RELATIVE_SPREAD, REPEAT_BELOW_S, REPEAT_UNTIL_S

from . import html as H
from .markdown import escape as md_escape
from .markdown import table as md_table
from .cost import FLIP_TARGETS, knee, to_match
from .figures import CHART_DPI, accuracy_vs_time, cost_grid, questions_chart
from .objects import MIN_OBJECT_PIXELS
from .overview import method_ladders, summary_rows
from .pareto import time_to_reach
from .sections import report_sections, section_links
from .questions import CORRECTNESS_SPP, MAX_SIGNIFICANT
from .suite import (ADAPTIVE_ABOVE_SPP, AUTO_EXPOSURE_MEDIAN, BASE_METHOD, BASE_SPP, CHAIN_FROM_SPP, LOCAL_VARIANT_SPP,
                    REPORT_METRICS, SLOW_METRICS, SceneResult)

#: Quality targets of the "time to reach" table: metric → the value to reach (at most for an error metric,
#: at least for a similarity; the direction from the metric registry).
QUALITY_TARGETS = {"flip_ldr": 0.05, "ssim": 0.95}
#: The metric columns the tables show (headings from the metric registry).
SHOWN = ("flip_ldr", "ssim", "delta_e2000", "psnr", "relmse")
#: Signed-difference images are scaled to this percentile of |difference| (so one hot pixel does not wash them out).
DIFF_PERCENTILE = 99.0


def metrics_table(results: list[SceneResult]) -> pd.DataFrame:
    """One row per comparison over every covered pixel: settings, times, work, every metric with its
    noise floor and whether it is below it."""
    from brdfkit.compare.noise import is_below_noise

    rows = []
    for r in results:
        for c in r.candidates:
            row = {"scene": r.scene.name, "method": c.method, "label": c.label, "renderer": c.renderer,
                   "spp": c.spp, "max_depth": c.max_depth,
                   "shading": c.settings.get("shading", "phong") if c.renderer == "local" else None,
                   "shadows": c.settings.get("shadows", True) if c.renderer == "local" else True,
                   "ambient": c.settings.get("ambient", True),
                   "area_samples": c.settings.get("area_samples") if c.renderer == "local" else None,
                   "seconds": c.seconds, "seconds_low": c.seconds_spread[0], "seconds_high": c.seconds_spread[1],
                   "timings": c.timings, "compile_seconds": c.compile_seconds}
            for m in REPORT_METRICS + SLOW_METRICS:
                row[m] = c.metrics[m]
                row[f"{m}_floor"] = r.floors[m]
                row[f"{m}_below_noise"] = (is_below_noise(m, c.metrics[m], r.floors[m])
                                           if c.metrics[m] == c.metrics[m] else None)
            row["significant_fraction"] = c.significant_fraction
            row["verdict"] = c.verdict  # noise_verdict with both renders' own variances; None without one
            row["reference_spp"] = r.reference.meta.get("spp")
            row["reference_converged"] = converged(r.reference.meta)
            row.update(_work_columns(c.work))
            rows.append(row)
    return pd.DataFrame(rows)


def _work_columns(work) -> dict:
    if work is None:
        return {"work_camera_samples": None, "work_rays": None, "work_shadow_rays": None,
                "work_brdf_evaluations": None, "work_path_vertices": None, "work_total_rays": None, "work_how": None}
    return work.as_dict()


def region_table(results: list[SceneResult]) -> pd.DataFrame:
    """One row per comparison per region (each model group and each object large enough to score):
    the per-model and per-object metrics (``objects.csv``)."""
    rows = []
    for r in results:
        names = {f"object:{o.index}": (o.name, o.model, o.pixels) for o in r.objects}
        names.update({g.key: ("(all " + g.model + " objects)", g.model, g.pixels) for g in r.groups})
        for c in r.candidates:
            for key, vals in c.by_region.items():
                obj, model, pixels = names[key]
                row = {"scene": r.scene.name, "region": "model" if key.startswith("model:") else "object",
                       "object": obj, "model": model, "pixels": pixels, "method": c.method, "spp": c.spp,
                       "max_depth": c.max_depth, "seconds": c.seconds}
                for m, v in vals.items():
                    row[m] = v
                    row[f"{m}_floor"] = r.region_floors.get(key, {}).get(m)
                rows.append(row)
    return pd.DataFrame(rows)


def time_to_reach_table(df: pd.DataFrame) -> pd.DataFrame:
    out = []
    for method, g in df.groupby("method", sort=False):
        row = {"method": method}
        for m, target in QUALITY_TARGETS.items():
            spec, seconds = METRICS[m], g["seconds"].tolist()
            row[f"time to {heading(m)} {'≥' if spec.higher_is_better else '≤'} {target} [s]"] = time_to_reach(
                seconds, [spec.gap(v) for v in g[m]], spec.gap(target))
        for m in QUALITY_TARGETS:
            row[f"best {heading(m)}"] = float(g[m].max() if METRICS[m].higher_is_better else g[m].min())
        out.append(row)
    return pd.DataFrame(out)


def _markdown(df: pd.DataFrame) -> str:
    return md_table(list(df.columns), [[row[c] for c in df.columns] for _, row in df.iterrows()])


def _u8(radiance: np.ndarray, exposure: float) -> np.ndarray:
    from brdfkit.display import display_u8

    return display_u8(radiance, exposure=exposure)


def _signed_difference_u8(reference: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, float]:
    from brdfkit.display import colormap_u8

    d = (test.astype(np.float64) - reference) @ np.array(REC709_LUMINANCE)
    scale = float(np.percentile(np.abs(d), DIFF_PERCENTILE)) or float(np.abs(d).max()) or 1.0
    return colormap_u8(d, vmin=-scale, vmax=scale, cmap="RdBu_r"), scale


def _caption(c, floors) -> list[str]:
    return [c.label,
            f"{heading('flip_ldr')} {H.format_cell(c.metrics['flip_ldr'])} over every covered pixel, silhouettes "
            f"included (floor {H.format_cell(floors['flip_ldr'])}) · "
            f"{heading('ssim')} {H.format_cell(c.metrics['ssim'])}",
            f"{heading('delta_e2000')} {H.format_cell(c.metrics['delta_e2000'])} · {c.seconds * 1e3:.1f} ms "
            f"(+{c.compile_seconds * 1e3:.0f} ms compile)"]


def _slug(text: str) -> str:
    import re

    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-") or "x"


# --- what the page says about its method (one home for the prose) --------------------------------------

def method_notes(ladder: tuple[int, ...]) -> list[str]:
    """The paragraphs that state how every number of the overview was obtained."""
    from .objects import MIN_OBJECT_PIXELS as MIN_PX
    from .cost import FLIP_TARGETS as T

    lo, hi = min(ladder), max(ladder)
    return [
        "Rows are (scene, model): the pixels of every object with that BRDF model, told apart by the shape "
        "index Mitsuba reports for each camera ray (same camera, same box filter); a pixel counts only when "
        f"every sample of it hit that object, so silhouettes count for none. A group or object under {MIN_PX} px "
        "is named but not scored. Model means the BRDF (Lambert, Phong, Blinn-Phong, GGX, Beckmann); shading "
        "means flat, Gouraud or Phong shading (interpolation), a separate setting of the local renderer.",
        f"1 · Correctness: the local renderer (physical form, Phong shading) against Mitsuba's path tracer at "
        f"depth 2 (direct light only) in RGB, both at {CORRECTNESS_SPP} spp with the same seed (the same pixel "
        "sample positions), each with its own per-sample variance; brdfkit's one verdict (noise_verdict: per pixel-channel, Šidák at "
        f"α = 0.01 over the region, variances pooled over 3×3 pixels) decides: the two agree when at most "
        f"{MAX_SIGNIFICANT:.2%} of the pixel-channels are beyond its threshold. Sharing "
        "pixel positions correlates the renders, so the test is conservative. Where ambient light can be "
        "occluded the pair leaves it out (the local ambient term is unoccluded by design).",
        "2 · Approximation: the gap is LDR-FLIP of the local render (the scene's form, Phong shading, "
        f"{BASE_SPP} spp) against the full-transport reference over the group's pixels, beside the noise floor "
        "(the same metric between two independent references). Each effect the local renderer leaves out is "
        "one step of a chain of renders — local (scene's form) → [classic form: normalisation] → local, "
        "physical form → [model: each stand-in against its truth, where the scene's materials name truths] → "
        "local, the truths drawn → [ambient occlusion] → Mitsuba depth 2, RGB → [spectral transport] → Mitsuba depth 2 → "
        "[interreflection] → reference — and its size is the metric between the two renders of its step. "
        "A step the planner proves absent is 0 without a render. FLIP does not add up, so the steps are each "
        "effect's own size; the largest accounts for most of the gap.",
        f"3 · Fair cost: each method (local, Phong shading, over its spp ladder; Mitsuba path at each depth over "
        f"{lo}–{hi} spp) at its knee, the fewest spp whose error is within noise of its own converged error "
        "(error ≤ error at the top of its ladder + the noise floor; within a method work grows with spp, so the "
        f"fewest spp is the cheapest). A Mitsuba rung above {CHAIN_FROM_SPP} spp is the rung below plus more "
        "samples of its own seed (a 1024-spp rung is the 256-spp render and 768 samples more; its time is the "
        f"sum of both), and a rung above {ADAPTIVE_ABOVE_SPP} spp is rendered only while its ladder still "
        "moves: where the step between the two rungs below changed LDR-FLIP by more than the noise floor over "
        "all pixels or any model (an error falling like 1/√spp halves its step with each 4× more samples, so "
        "after a step within noise the rest of the ladder could not move it by more than that again). Path "
        "tracing to match local: the fewest-spp full-transport rung whose "
        "error is at most local's at its knee. The cheapest method for a FLIP target: of each method's "
        f"fewest-spp rung reaching it, the fastest (targets {', '.join(map(str, T))} per scene below); where "
        "another method's time is within the timing noise of the fastest's (their spreads overlap) or it does "
        f"the same work on the same renderer (rays within {MIN_RELATIVE_SPREAD:.0%}), the cell says tie and names each with its "
        "timings' spread, joined by ~, the one of fewest rays first (an order no timing decides, so two runs "
        "that find the same tie write the same cell); summary.csv's cheapest_method is that first one.",
        "Times: wall-clock seconds on this machine with Dr.Jit's kernel compilation excluded (shown apart as "
        "compile time). The local renderer is itself a Mitsuba integrator (a Python SamplingIntegrator run by "
        "mi.render on the very scene the path tracer renders: the same ray tracer, film and sampler), so its "
        "times and path tracing's compare like with like; they include tracing the Python integrator, which "
        "every render does (each local variant is rendered once untimed first, so the albedo tables every "
        f"later render reuses are not charged to one rung). A render whose first timing is under "
        f"{REPEAT_BELOW_S:g} s is timed again, the same render, until its timings add up to {REPEAT_UNTIL_S:g} s or "
        f"number {MAX_TIMINGS}: its time is their median; a render's spread is its timings' range, at least "
        f"±{MIN_RELATIVE_SPREAD:.0%} (a slower render's single timing is within that of its median at the 90th "
        f"percentile, measured; metrics.csv: seconds_low, "
        "seconds_high, timings). Work, which does not depend on the machine: camera "
        "samples (exact), rays, shadow rays, BRDF evaluations and path vertices. Local: counted from its loop "
        "(BRDF evaluations = hits × light samples; shadow rays at most that). Path tracing: measured by a probe "
        "that follows the path integrator's loop (depth limit, Russian roulette from depth 5) at a few spp, "
        "scaled to each rung.",
        "A dash (–) in a table means: a metric not computed for that render (HDR-FLIP costs about a second "
        "per image and is computed only with --all-metrics, into metrics.csv), work not counted (the Gouraud/flat and other local variants, which "
        "light vertices or faces in a pre-pass), a z-test not run (1-spp renders have no variance), or a region too small to "
        "score. \"Not reached\" means no rung of the ladder got there.",
    ]


# --- the overview (first screen) ----------------------------------------------------------------------

def _overview(results, summary: pd.DataFrame, ladder: tuple[int, ...],
              figures: Figures) -> tuple[list[str], list[str]]:
    """(HTML parts, Markdown lines) of the overview: the summary table, the charts, the method notes."""
    from .overview import SUMMARY_HEADERS, stand_in_table, summary_cells
    from .standins import STAND_IN_SPP

    span = (min(ladder), max(ladder))
    cells = [summary_cells(row, span) for row in summary.itertuples(index=False)]
    for k in range(1, len(cells)):  # a scene's later rows: its name in grey
        if cells[k][0][0] == cells[k - 1][0][0]:
            cells[k][0] = (cells[k][0][0], "cont")
    failed = [f"{r.scene} · {r.model}" for r in summary.itertuples(index=False)
              if isinstance(r.correct, (bool, np.bool_)) and not r.correct]
    banner = (f"Correctness check FAILED — the local renderer differs from Mitsuba's direct-only render beyond "
              f"noise for: {', '.join(failed)}." if failed else "")
    html = [f'<p class="fail">{H.escape(banner)}</p>'] if banner else []
    html += [H.table(SUMMARY_HEADERS, [[t for t, _ in row] for row in cells], left=len(SUMMARY_HEADERS),
                    classes=[[c for _, c in row] for row in cells], css="summary")]
    legend = ("Green: within noise, agrees, local is cheapest; light green: gap LDR-FLIP < 0.05; "
              "yellow: < 0.15 or not reached; red: above, or local ≠ Mitsuba direct-only. Gap: over each model's own "
              "pixels (a silhouette pixel counts for none; an image caption's LDR-FLIP is over every covered pixel). "
              "\"reference not converged\": the path-traced truth of that scene ran out of its sample budget before "
              "meeting its convergence criterion, so its own noise is part of the gap (the scene's section gives its "
              "figures). Knee: the cheapest spp within noise of the method's own converged error (spp · seconds · "
              "rays); path ∞ = Mitsuba path tracing, unbounded depth (path 2 where nothing interreflects). Path "
              "tracing to match local: the fewest spp at which it is as close to the truth as local at its knee; "
              "\"not reached ≤ N spp\": no rung of its ladder is (so where local's gap is within noise, as in "
              "white-furnace, local is the better answer at every spp measured). A tie (~): methods whose timing "
              "spreads overlap, or that do the same work on one renderer, each with its spread, fewest rays first.")
    html.append(f'<p class="note">{H.escape(legend)} How each column is measured: <a href="#method">below</a>.</p>')
    md = ["## Summary per model", ""] + ([f"**{md_escape(banner)}**", ""] if banner else []) + [
        md_table(SUMMARY_HEADERS, [[t for t, _ in row] for row in cells]), "", md_escape(legend), ""]
    headers, stand_ins, shared = stand_in_table(results)
    if stand_ins:
        intro = ("Which model, for one material: the stand-ins are what the scene's materials draw for their truths "
                 "(material-row's: brdfkit fit's best Phong, Blinn-Phong and single-scattering GGX with Schlick Fresnel "
                 "for GGX copper with multiple-scattering compensation; the parameters are in its scene section). Each "
                 "stand-in's model step (LDR-FLIP of the stand-in against its "
                 "truth, both drawn by the local renderer on the same samples) · its gap to full transport · the "
                 f"local time of the scene drawn by that model ({STAND_IN_SPP} spp, the median of its timings), "
                 "over each object's own pixels; green: the closest. " + " ".join(shared))
        html += ['<h3 id="stand-ins">Stand-ins against one truth</h3>',
                 H.table(headers, [[t for t, _ in row] for row in stand_ins], left=2,
                         classes=[[c for _, c in row] for row in stand_ins], css="standins"),
                 f'<p class="note">{H.escape(intro)}</p>']
        md += ["### Stand-ins against one truth", "", md_table(headers, [[t for t, _ in row] for row in stand_ins]),
               "", md_escape(intro), ""]

    effects = list(dict.fromkeys(s.effect for r in results for s in r.questions.steps if not s.proof))
    charts = []
    if summary.scored.any():
        charts.append(H.figure(figures.uri(questions_chart, summary, effects, max_significant=MAX_SIGNIFICANT,
                                           dpi=CHART_DPI),
                               ["Per model — 1: red bars flag local ≠ Mitsuba direct-only; 2: the gap (grey bar), "
                                "each effect's own size (markers) and the noise floor (tick)."],
                               alt="correctness and approximation per model", wide=True, id="chart-questions"))
    html.append('<div class="overview">' + "".join(charts) + "</div>")
    panels = []
    for r in results:
        for g in r.groups:
            if not g.scored:
                continue
            floor = r.region_floors[g.key]["flip_ldr"]
            ladders = method_ladders(r.candidates, g.key)
            knees = [k.rung for k in (knee(v, floor) for v in ladders.values()) if k is not None]
            panels.append({"title": f"{r.scene.name} · {g.model}", "floor": floor, "ladders": ladders, "knees": knees})
    if panels:
        html.append(H.figure(figures.uri(cost_grid, panels, dpi=CHART_DPI),
                             ["Question 3, cost, per model: LDR-FLIP against the full-transport reference over run time, "
                              "for the local ladder (squares) and path tracing at each depth (circles); rings: each "
                              "method's knee; dashed: the noise floor."], alt="error against cost per model",
                             wide=True, id="chart-cost"))
    notes = method_notes(ladder)
    html.append('<h2 id="method">How the overview is measured</h2>' + "".join(f"<p class=\"note\">{H.escape(n)}</p>"
                                                                            for n in notes))
    md += ["## How the overview is measured", ""] + [md_escape(n) + "\n" for n in notes]
    return html, md


# --- one scene -----------------------------------------------------------------------------------------

def _objects_rows(r: SceneResult):
    base = next(c for c in r.candidates if c.method == BASE_METHOD and c.spp == BASE_SPP)
    q = r.questions
    rows, classes = [], []
    for o in r.objects:
        key = f"object:{o.index}"
        detail = o.detail + (f"; truth {o.truth}" if o.truth else "")
        if not o.scored:
            rows.append([o.name, o.model, detail, o.pixels, f"not scored (< {MIN_OBJECT_PIXELS} px)", None, None, None])
            classes.append(["", "", "", "", "na", "na", "na", "na"])
            continue
        big = q.largest(key)
        sig = q.check.significant.get(key)
        agrees = q.check.agrees(key)
        rows.append([o.name, o.model, detail, o.pixels, base.by_region[key]["flip_ldr"],
                     base.by_region[key]["delta_e2000"],
                     None if sig is None else f"{'yes' if agrees else 'NO'} ({100 * sig:.2g} % of px-channels)",
                     f"{big.effect} (FLIP {big.value(key):.2g})" if big else "none (0 by proof)"])
        classes.append(["", "", "", "", "", "", "good" if agrees else "bad", ""])
    return rows, classes


OBJECT_HEADERS = ["object", "model", "parameters (and truth, where it names one)", "pixels", f"gap {heading('flip_ldr')}",
                  f"gap {heading('delta_e2000')}",
                  "correct? (px-channels that differ)", "largest effect"]


def _chain_rows(r: SceneResult):
    keys = [(g.key, g.model) for g in r.groups if g.scored]
    headers = ["effect", "how it is measured"] + [f"FLIP · {m}" for _, m in keys] + ["FLIP · all pixels"]
    rows = []
    for s in r.questions.steps:
        rows.append([s.effect, s.method or f"0 by proof: {s.proof}"] + [s.value(k) for k, _ in keys]
                    + [s.value("all")])
    sim = []
    for s in r.questions.simulated:
        sim.append([s.effect, s.method] + [s.value(k) for k, _ in keys] + [s.value("all")])
    return headers, rows, sim


def _cost_rows(r: SceneResult):
    headers = ["model", "method", "knee spp", "knee time", "knee rays", "knee BRDF evals", "knee FLIP",
               "converged FLIP (top rung)"] + [f"spp to FLIP ≤ {t}" for t in FLIP_TARGETS]
    rows = []
    for g in r.groups:
        if not g.scored:
            continue
        floor = r.region_floors[g.key]["flip_ldr"]
        for method, rungs in method_ladders(r.candidates, g.key).items():
            k = knee(rungs, floor)
            if k is None:
                continue
            reach = [to_match(rungs, t) for t in FLIP_TARGETS]
            w = k.rung.work
            rows.append([g.model, method, k.rung.spp, _fmt_s(k.rung.seconds),
                         _fmt_n(w.total_rays) if w else None, _fmt_n(w.brdf_evaluations) if w else None,
                         k.rung.error, k.converged.error]
                        + [x.spp if x is not None else "not reached" for x in reach])
    return headers, rows


def _fmt_s(s):
    from .overview import fmt_seconds

    return fmt_seconds(s)


def _fmt_n(n):
    from .overview import fmt_count

    return fmt_count(n)


def _scene_line(r: SceneResult) -> str:
    """The sentence beside a folded scene's heading: its models and whether local is right on each."""
    from .overview import group_correct

    bits = []
    for g in r.groups:
        if g.scored:
            ok = group_correct(r.questions.check, g)[0]
            bits.append(f"{g.model}: {'correct' if ok else 'NOT correct' if ok is False else 'not checked'}")
    return f"{len(r.groups)} model{'s' if len(r.groups) != 1 else ''}" + (" — " + ", ".join(bits) if bits else "")


def _scene_section(r: SceneResult, df: pd.DataFrame, figures: Figures) -> tuple[str, list[str]]:
    from brdfkit.display import colormap_u8

    exposure = r.exposure
    name = r.scene.name
    slug = _slug(name)
    md = [f"## {md_escape(name)}", "", md_escape(r.scene.description), ""]
    parts = [f"<p>{H.escape(r.scene.description)}</p>"]
    # the scene's structure (brdfkit.plan.structure), and spectral transport where it gives spectra
    simulated = r.plan.simulated() + (["spectral transport"] if r.scene.has_spectra() else [])
    parts.append('<p class="note">Effects this scene calls for: ' + H.escape(", ".join(simulated) or "none")
                 + ". Skipped: " + H.escape("; ".join(f"{k} ({v})" for k, v in r.skipped.items()) or "nothing")
                 + f". Display exposure {exposure:+.2f} stops.</p>")
    if r.reference_convergence:
        conv = "Reference convergence — " + "; ".join(r.reference_convergence) + "."
        parts.append(f'<p class="{"note" if all("NOT" not in c for c in r.reference_convergence) else "fail"}">'
                     f"{H.escape(conv)}</p>")
        md += [md_escape(conv), ""]

    rows, classes = _objects_rows(r)
    parts += ["<h3>Objects</h3>", H.table(OBJECT_HEADERS, rows, left=3, classes=classes)]
    md += ["### Objects", "", md_table(OBJECT_HEADERS, rows), ""]
    q = r.questions
    sig_all = q.check.significant.get("all")
    verdict = "agrees within noise" if q.check.agrees("all") else "DIFFERS beyond noise"
    check_text = (f"Correctness over all covered pixels: local {verdict} with Mitsuba direct-only "
                  f"({100 * sig_all:.2g} % of pixel-channels differ; FLIP {q.check.metrics['all']['flip_ldr']:.3g}); "
                  f"{q.check.note}; the pair took {q.check.seconds:.2f} s (untimed in the tables).")
    parts.append(f'<p class="{"note" if q.check.agrees("all") else "fail"}">{H.escape(check_text)}</p>')
    md += [md_escape(check_text), ""]
    headers, chain, sim = _chain_rows(r)
    parts += ["<h3>Approximation: the gap by effect</h3>", H.table(headers, chain, left=2)]
    md += ["### Approximation: the gap by effect", "", md_table(headers, chain), ""]
    if sim:
        parts += ['<p class="note">Effects the local renderer simulates — what leaving each out would cost '
                  "(not part of the gap):</p>", H.table(headers, sim, left=2)]
        md += ["Effects the local renderer simulates (not part of the gap):", "", md_table(headers, sim), ""]
    headers, cost = _cost_rows(r)
    parts += ["<h3>Fair cost: each method at its knee</h3>", H.table(headers, cost, left=2)]
    md += ["### Fair cost: each method at its knee", "", md_table(headers, cost), ""]
    if r.stopped:
        text = ("spp ladders stopped below their top rung (the step to their last rung changed LDR-FLIP by "
                "less than the noise floor over all pixels and every model, so further rungs could not change it "
                "by more than that): " + ", ".join(f"{m} at {spp} spp" for m, spp in r.stopped.items()) + ".")
        parts.append(f'<p class="note">{H.escape(text)}</p>')
        md += [md_escape(text), ""]

    ref_meta = r.reference.meta
    ref_id = f"img-{slug}-reference"
    figs = [H.figure(H.data_uri_png(_u8(r.reference.image, exposure)),
                     [f"reference: Mitsuba path, depth ∞, {ref_meta.get('spp')} spp",
                      f"rendered in {r.reference_seconds:.1f} s (kept in the reference store)"],
                     alt=f"{name} reference", id=ref_id)]
    views = [("reference", ref_id)]
    shown_local = [c for c in r.candidates if c.renderer == "local"
                   and c.spp == (BASE_SPP if c.method == BASE_METHOD else LOCAL_VARIANT_SPP)]
    same_spp = [c for c in r.candidates if c.renderer == "mitsuba" and c.max_depth == 2 and c.spp == LOCAL_VARIANT_SPP]
    for k, c in enumerate(shown_local + same_spp):
        ident = f"img-{slug}-{k}"
        figs.append(H.figure(H.data_uri_png(_u8(c.image, exposure)), _caption(c, r.floors), alt=c.label, id=ident))
        views.append((c.label, ident))
    base = next(c for c in shown_local if c.method == BASE_METHOD)
    if "flip_ldr" in base.maps:
        figs.append(H.figure(H.data_uri_png(colormap_u8(base.maps["flip_ldr"], vmin=0.0, vmax=1.0)),
                             ["LDR-FLIP map of local, Phong shading"], alt=f"{name} FLIP map",
                             extra=H.colour_bar("magma", 0.0, 1.0, unit="FLIP")))
    diff, scale = _signed_difference_u8(r.reference.image, base.image)
    figs.append(H.figure(H.data_uri_png(diff), ["signed difference local − reference (luminance, W/(m²·sr))",
                                                "blue: local darker · red: local brighter"],
                         alt=f"{name} signed difference", extra=H.colour_bar("RdBu_r", -scale, scale)))
    if "significant" in base.maps:
        sig = base.maps["significant"].astype(np.float64)
        figs.append(H.figure(H.data_uri_png(colormap_u8(sig, vmin=0.0, vmax=1.0, cmap="gray")),
                             ["pixels where local differs from the full-transport reference beyond noise",
                              f"(z-test; {100 * base.significant_fraction:.1f} % of covered pixels)"],
                             alt=f"{name} significant pixels", extra=H.colour_bar("gray", 0.0, 1.0)))
    parts.append("<h3>Images</h3>" + H.flip_view(views, title="flip or side by side") +
                 '<div class="grid">' + "".join(figs) + "</div>")

    g = df[df.scene == name]
    chart = figures.uri(accuracy_vs_time, g.reset_index(drop=True),
                        title=f"{name}: error against run time (all covered pixels)", dpi=CHART_DPI, tight="crop")
    parts.append(H.figure(chart,
                          ["Error against run time; the Pareto front in grey; dashed: the noise floor (two "
                           "independent references)."], alt=f"{name} accuracy vs time", wide=True))
    ttr = time_to_reach_table(g)
    parts += ["<h3>Time to reach a quality target (all covered pixels)</h3>",
              H.table(list(ttr.columns), ttr.itertuples(index=False, name=None)),
              '<p class="note">–: no rung of that method reaches the target.</p>']
    md += ["### Time to reach a quality target (all covered pixels)", "", _markdown(ttr), "",
           "–: no rung of that method reaches the target.", ""]
    parts.append("<h3>Every comparison (all covered pixels)</h3>")
    parts.append(_comparison_table(g))
    md += ["### Every comparison (all covered pixels)", "",
           _markdown(g[["method", "spp", "seconds", "compile_seconds"] + list(SHOWN)
                       + [f"{m}_floor" for m in SHOWN[:2]] + ["significant_fraction", "work_total_rays"]]), ""]
    parts.append(_brdf_plots(name, scene_models(r.scene), figures))
    return H.folded(name, name, "\n".join(parts), line=_scene_line(r), cls="scene"), md


def _comparison_table(g: pd.DataFrame) -> str:

    headers = (["method", "spp", "time [s]", "compile [s]"] + [heading(m) for m in SHOWN]
               + ["signif. px", "rays", "BRDF evals"])
    rows, classes = [], []
    for _, row in g.iterrows():
        cells = [row.method, int(row.spp), row.seconds, row.compile_seconds]
        cls = ["", "", "", ""]
        for m in SHOWN:
            cells.append(row[m])
            cls.append("below" if row[f"{m}_below_noise"] else "")
        cells += [row.significant_fraction, _fmt_n(row.work_total_rays) if row.work_total_rays == row.work_total_rays
                  and row.work_total_rays is not None else None,
                  _fmt_n(row.work_brdf_evaluations) if row.work_brdf_evaluations == row.work_brdf_evaluations
                  and row.work_brdf_evaluations is not None else None]
        cls += ["", "", ""]
        rows.append(cells)
        classes.append(cls)
    note = ('<p class="note">Grey values are at or below the metric\'s noise floor (the same metric '
            "between two independent references): there the difference is noise, not model error. "
            "signif. px: share of pixels differing from the reference beyond noise, with both renders' own "
            "variances (–: a 1-spp render, which has none). rays / BRDF evals: – where work is not counted (local variants other than "
            "Phong shading).</p>")
    return H.table(headers, rows, classes=classes) + note


#: View angles of the report's albedo curves: every 10° and two toward grazing, where the curves bend
#: (``brdfkit plot`` draws every 5°); each point is a quadrature of about 4 ms per model.
REPORT_ALBEDO_THETAS_DEG = (0, 10, 20, 30, 40, 50, 60, 70, 80, 85, 89)
#: More models than this in one plot crowd out its axes with legend entries: split by model family.
MAX_MODELS_PER_PLOT = 6


def draw_figure(fn, args: tuple, kwargs: dict, dpi: int | None, tight: bool | str = True) -> str:
    """``fn(*args, **kwargs)`` — a function returning a matplotlib figure — as a PNG data URI."""
    fig = fn(*args, **kwargs)
    return H.data_uri_figure(fig, tight=tight) if dpi is None else H.data_uri_figure(fig, dpi=dpi, tight=tight)


class Figures:
    """The page's matplotlib figures, drawn in the background (:class:`~brdfkit.report.background.Background`,
    in parallel and beside the renders) and put where their tokens stand in the page: :meth:`uri` returns
    a token at once, :meth:`resolve` waits for the drawings.  BRDF plots are drawn once per set of models
    (scenes that share materials, such as the two ColorChecker scenes, share them)."""

    def __init__(self, background=None):
        from .background import Background

        self.background = background if background is not None else Background(workers=0)
        self._futures: dict[str, object] = {}
        self._brdf: dict[tuple, tuple[str, str]] = {}

    def uri(self, fn, *args, dpi: int | None = None, tight: bool | str = True, **kwargs) -> str:
        """A token for the figure ``fn(*args, **kwargs)`` (as :func:`draw_figure` draws it)."""
        token = f"brdfkit-figure-{len(self._futures)}-pending"
        self._futures[token] = self.background.submit(draw_figure, fn, args, kwargs, dpi, tight)
        return token

    def brdf_pair(self, chunk) -> tuple[str, str]:
        """(in-plane slice, directional albedo) of the models in ``chunk``."""
        from brdfkit.plot import albedo_curve, polar_slice

        key = tuple((m.model, repr(m.params())) for m in chunk)
        if key not in self._brdf:
            # Both keep what they draw inside the figure (the polar slice is laid out by hand, the albedo
            # curve by constrained layout): cropped by pixels, without drawing them twice.
            self._brdf[key] = (self.uri(polar_slice, list(chunk), theta_in_deg=45.0, tight="crop"),
                               self.uri(albedo_curve, list(chunk), theta_deg=list(REPORT_ALBEDO_THETAS_DEG),
                                        tight="crop"))
        return self._brdf[key]

    def prefetch(self, scenes) -> None:
        """Start the BRDF plots of ``scenes`` now (they need no render)."""
        for scene in scenes:
            for chunk in brdf_chunks(scene_models(scene)):
                self.brdf_pair(chunk)

    def resolve(self, text: str) -> str:
        for token, future in self._futures.items():
            if token in text:
                text = text.replace(token, future.result())
        return text


def scene_models(scene) -> list:
    """The scene's distinct materials, in the order its shapes first use them."""
    return list({s.material: None for s in scene.shapes})


def brdf_chunks(models) -> list[list]:
    """The models split into plots: all in one, or by model family when there are more than
    :data:`MAX_MODELS_PER_PLOT`, and no plot with more than that."""
    if not models:
        return []
    groups = [models] if len(models) <= MAX_MODELS_PER_PLOT else \
        [[m for m in models if m.model == family] for family in dict.fromkeys(m.model for m in models)]
    return [group[k:k + MAX_MODELS_PER_PLOT] for group in groups for k in range(0, len(group), MAX_MODELS_PER_PLOT)]


def _brdf_plots(name: str, models, figures: Figures) -> str:
    figs = []
    for chunk in brdf_chunks(models):
        slice_uri, albedo_uri = figures.brdf_pair(chunk)
        figs += [H.figure(slice_uri, ["in-plane slice, view at 45°"], alt=f"{name} BRDF slice", wide=True),
                 H.figure(albedo_uri, ["directional albedo"], alt=f"{name} albedo", wide=True)]
    if not figs:
        return ""
    return "<h3>The scene's BRDFs</h3><div class=\"grid\">" + "".join(figs) + "</div>"


def _local_only_section(r) -> str:
    """A scene without a GI counterpart (:class:`~brdfkit.report.suite.LocalOnlyResult`): its render and why
    it has no metrics."""
    name = r.scene.name
    fx = r.effects
    how = f"{fx.form} form, {fx.shading} shading" + (", silhouette and crease lines" if fx.lines else "")
    fig = H.figure(H.data_uri_png(_u8(r.image, 0.0)),
                   [f"local, {how}, {BASE_SPP} spp", f"{r.seconds * 1e3:.1f} ms (+{r.compile_seconds * 1e3:.0f} ms compile)"],
                   alt=f"{name} local render")
    return H.folded(name, name, f"<p>{H.escape(r.scene.description)}</p>"
                    f'<p class="note">No metrics: {H.escape(r.why)}.</p><div class="grid">{fig}</div>',
                    line="local render only, no metrics", cls="scene")


def write_report(results: list[SceneResult], out_dir: Path, *, env: dict, total_seconds: float,
                 local_only=(), ladder: tuple[int, ...] | None = None, figures: Figures | None = None) -> Path:
    """The report of ``results``; ``local_only`` (:class:`~brdfkit.report.suite.LocalOnlyResult`) are scenes
    with no GI counterpart (NPR), shown after the compared ones without metrics, saying so.  ``ladder``: the
    Mitsuba spp ladder the suite ran (for the page's wording; read from the results when None).  ``figures``
    draws the charts (:class:`Figures`; default: here, one after another)."""
    from brdfkit.display import DISPLAY_TRANSFORM_TEXT

    figures = figures if figures is not None else Figures()
    out_dir = Path(out_dir)
    make_dirs(out_dir)
    df = metrics_table(results)
    if ladder is None:
        ladder = tuple(sorted({c.spp for r in results for c in r.candidates if c.renderer == "mitsuba"})) or (1,)
    summary = summary_rows(results) if results else pd.DataFrame()
    extra = report_sections(results)  # planner, lecture artefacts, energy compensation: sections.py

    with atomic_write(out_dir / "metrics.csv") as tmp:
        df.to_csv(tmp, index=False)
    with atomic_write(out_dir / "objects.csv") as tmp:
        region_table(results).to_csv(tmp, index=False)
    with atomic_write(out_dir / "summary.csv") as tmp:
        summary.to_csv(tmp, index=False)

    intro = (f"Per model: (1) is the local renderer right, (2) how far is it from full light transport and which "
             f"effect is that, (3) what does each method cost at a fair setting. {len(results)} "
             f"scene{'' if len(results) == 1 else 's'}, "
             f"{len(df)} comparisons, {total_seconds:.0f} s to render and compare (writing this page is not included).")
    md = ["# brdfkit accuracy report", "", md_escape(intro), ""]
    body = ["<h1>brdfkit accuracy report</h1>", f"<p>{H.escape(intro)}</p>"]
    if len(summary):
        over_html, over_md = _overview(results, summary, ladder, figures)
        body += over_html
        md += over_md
    body += [f'<p class="note">{H.escape(DISPLAY_TRANSFORM_TEXT)} FLIP, SSIM, ΔE2000 and PSNR use it; '
             "RMSE, relMSE and HDR-FLIP use linear radiance. The exposure is chosen per scene unless "
             "--exposure is given: 0 stops, or darker where the median covered reference pixel is brighter "
             f"than {AUTO_EXPOSURE_MEDIAN} (so the typical pixel is not clipped).</p>",
             "<p>Scenes: " + ", ".join(f'<a href="#{H.escape(r.scene.name)}">{H.escape(r.scene.name)}</a>'
                                       for r in results) + ".</p>"]
    md += [md_escape(DISPLAY_TRANSFORM_TEXT), ""]
    if local_only:
        body.append("<p>Without a GI counterpart (non-photorealistic; shown without metrics): "
                    + ", ".join(f'<a href="#{H.escape(r.scene.name)}">{H.escape(r.scene.name)}</a>'
                                for r in local_only) + ".</p>")
    body.append(section_links(extra))  # sections.py
    body.append(H.FOLD_BUTTONS)
    for r in results:
        html, scene_md = _scene_section(r, df, figures)
        body.append(html)
        md += scene_md
    body += [_local_only_section(r) for r in local_only]
    body += [s.html for s in extra]  # sections.py
    for r in local_only:
        md += [f"## {md_escape(r.scene.name)}", "", md_escape(r.scene.description), "",
               f"No metrics: {md_escape(r.why)}.", ""]
    md += [s.markdown for s in extra]  # sections.py
    body += ['<h2 id="environment">Environment</h2>',
             H.table(["what", "value"], list(env.items()), left=2)]
    md += ["## Environment", "", _markdown(pd.DataFrame([env])), ""]
    write_text(out_dir / "report.md", "\n".join(md))
    index = out_dir / "index.html"
    write_text(index, figures.resolve(H.page("brdfkit accuracy report", body)))
    return index
