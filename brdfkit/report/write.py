"""Turn suite results into ``metrics.csv``, ``report.md`` and a self-contained ``index.html``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from brdfkit.colour import REC709_LUMINANCE
from brdfkit.io import atomic_write, write_text

from . import html as H
from .figures import accuracy_vs_time
from .pareto import time_to_reach
from .sections import report_sections, section_links
from .suite import AUTO_EXPOSURE_MEDIAN, BASE_SPP, LOCAL_VARIANT_SPP, REPORT_METRICS, SLOW_METRICS, SceneResult

#: Quality targets of the "time to reach" table.
FLIP_TARGET = 0.05
SSIM_TARGET = 0.95
#: The metric columns the tables show (headings from the metric registry).
SHOWN = ("flip_ldr", "ssim", "delta_e2000", "psnr", "relmse")
#: The summary's verdict: the base local render "agrees within noise" when at most this fraction of
#: covered pixels differ significantly from the reference (per-pixel z-test with both renders'
#: variances, Bonferroni-corrected; a few silhouette pixels may differ by how a sphere is hit).
VERDICT_MAX_SIGNIFICANT = 0.01
#: Signed-difference images are scaled to this percentile of |difference| (so one hot pixel does not wash them out).
DIFF_PERCENTILE = 99.0


def metrics_table(results: list[SceneResult]) -> pd.DataFrame:
    """One row per comparison: settings, times, every metric with its noise floor and verdict."""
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
                   "seconds": c.seconds, "compile_seconds": c.compile_seconds}
            for m in REPORT_METRICS + SLOW_METRICS:
                row[m] = c.metrics[m]
                row[f"{m}_floor"] = r.floors[m]
                row[f"{m}_below_noise"] = (is_below_noise(m, c.metrics[m], r.floors[m])
                                           if c.metrics[m] == c.metrics[m] else None)
            row["significant_fraction"] = c.significant_fraction
            row["verdict"] = c.verdict  # noise_verdict with both renders' own variances; None without one
            row["reference_spp"] = r.reference.meta.get("spp")
            rows.append(row)
    return pd.DataFrame(rows)


def time_to_reach_table(df: pd.DataFrame) -> pd.DataFrame:
    out = []
    for method, g in df.groupby("method", sort=False):
        out.append({"method": method,
                    f"time to FLIP ≤ {FLIP_TARGET} [s]": time_to_reach(g["seconds"].tolist(), g["flip_ldr"].tolist(),
                                                                   FLIP_TARGET),
                    f"time to SSIM ≥ {SSIM_TARGET} [s]": time_to_reach(g["seconds"].tolist(),
                                                                    (1 - g["ssim"]).tolist(), 1 - SSIM_TARGET),
                    "best FLIP": float(g["flip_ldr"].min()), "best SSIM": float(g["ssim"].max())})
    return pd.DataFrame(out)


def summary_table(results: list[SceneResult], df: pd.DataFrame) -> pd.DataFrame:
    """Per scene: the base local render against the reference, and what path tracing needs to match it."""
    rows = []
    for r in results:
        g = df[df.scene == r.scene.name]
        base = g[(g.method == "local phong") & (g.spp == BASE_SPP)].iloc[0]
        pt = g[g.renderer == "mitsuba"]
        deepest = pt[pt.max_depth == -1] if (pt.max_depth == -1).any() else pt[pt.max_depth == pt.max_depth.max()]
        reach = time_to_reach(deepest["seconds"].tolist(), deepest["flip_ldr"].tolist(), float(base.flip_ldr))
        rows.append({"scene": r.scene.name, "local FLIP": base.flip_ldr, "FLIP floor": r.floors["flip_ldr"],
                     "local SSIM": base.ssim, "local ΔE00": base.delta_e2000,
                     "local time [s]": base.seconds,
                     "path tracing time to match local FLIP [s]": reach,
                     "significant pixels (fraction)": base.significant_fraction,
                     "reference spp": r.reference.meta.get("spp"),
                     "verdict": ("agrees within noise" if base.significant_fraction <= VERDICT_MAX_SIGNIFICANT
                                 else "differs from GI")})
    return pd.DataFrame(rows)


def _markdown(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, row in df.iterrows():
        lines.append("| " + " | ".join(H.format_cell(row[c]) for c in cols) + " |")
    return "\n".join(lines)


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
            f"FLIP {H.format_cell(c.metrics['flip_ldr'])} (floor {H.format_cell(floors['flip_ldr'])}) · "
            f"SSIM {H.format_cell(c.metrics['ssim'])}",
            f"ΔE00 {H.format_cell(c.metrics['delta_e2000'])} · {c.seconds * 1e3:.1f} ms "
            f"(+{c.compile_seconds * 1e3:.0f} ms compile)"]


def _scene_section(r: SceneResult, df: pd.DataFrame) -> str:
    from brdfkit.display import colormap_u8

    exposure = r.exposure
    name = r.scene.name
    parts = [f'<h2 id="{H.escape(name)}">{H.escape(name)}</h2>',
             f"<p>{H.escape(r.scene.description)}</p>"]
    simulated = r.plan.simulated()
    parts.append('<p class="note">Effects this scene calls for: ' + H.escape(", ".join(simulated) or "none")
                 + ". Skipped: " + H.escape("; ".join(f"{k} ({v})" for k, v in r.skipped.items()) or "nothing")
                 + f". Display exposure {exposure:+.2f} stops.</p>")
    ref_meta = r.reference.meta
    figs = [H.figure(H.data_uri_png(_u8(r.reference.image, exposure)),
                     [f"reference: Mitsuba path, depth ∞, {ref_meta.get('spp')} spp",
                      f"rendered in {r.reference_seconds:.1f} s (kept in the reference store)"], alt=f"{name} reference")]
    shown_local = [c for c in r.candidates if c.renderer == "local"
                   and c.spp == (BASE_SPP if c.method == "local phong" else LOCAL_VARIANT_SPP)]
    for c in shown_local:
        figs.append(H.figure(H.data_uri_png(_u8(c.image, exposure)), _caption(c, r.floors), alt=c.label))
    same_spp = [c for c in r.candidates if c.renderer == "mitsuba" and c.max_depth == 2 and c.spp == LOCAL_VARIANT_SPP]
    for c in same_spp:
        figs.append(H.figure(H.data_uri_png(_u8(c.image, exposure)), _caption(c, r.floors), alt=c.label))
    base = next(c for c in shown_local if c.method == "local phong")
    if "flip_ldr" in base.maps:
        figs.append(H.figure(H.data_uri_png(colormap_u8(base.maps["flip_ldr"], vmin=0.0, vmax=1.0)),
                             ["LDR-FLIP map of local, Phong shading", "0 (black) … 1 (yellow)"],
                             alt=f"{name} FLIP map"))
    diff, scale = _signed_difference_u8(r.reference.image, base.image)
    figs.append(H.figure(H.data_uri_png(diff), ["signed difference local − reference (luminance)",
                                                f"blue −{scale:.3g} … red +{scale:.3g} W/(m²·sr)"],
                         alt=f"{name} signed difference"))
    if "significant" in base.maps:
        sig = base.maps["significant"].astype(np.float64)
        figs.append(H.figure(H.data_uri_png(colormap_u8(sig, vmin=0.0, vmax=1.0, cmap="gray")),
                             ["pixels that differ beyond the reference's noise",
                              f"(z-test; {100 * base.significant_fraction:.1f} % of covered pixels)"],
                             alt=f"{name} significant pixels"))
    parts.append('<div class="grid">' + "".join(figs) + "</div>")

    g = df[df.scene == name]
    fig = accuracy_vs_time(g.reset_index(drop=True), title=f"{name}: error against run time")
    parts.append(H.figure(H.data_uri_figure(fig), ["Error against run time; the Pareto front in grey; "
                                                   "dashed: the noise floor (two independent references)."],
                          alt=f"{name} accuracy vs time", wide=True))
    parts.append("<h3>Time to reach a quality target</h3>")
    ttr = time_to_reach_table(g)
    parts.append(H.table(list(ttr.columns), ttr.itertuples(index=False, name=None)))
    parts.append("<h3>Every comparison</h3>")
    parts.append(_comparison_table(g))
    models = list({s.material: None for s in r.scene.shapes})
    parts.append(_brdf_plots(name, models))
    return '<section class="scene">' + "\n".join(parts) + "</section>"


def _comparison_table(g: pd.DataFrame) -> str:
    from brdfkit.compare.metrics import heading

    headers = ["method", "spp", "time [s]", "compile [s]"] + [heading(m) for m in SHOWN] + ["signif. px"]
    rows, classes = [], []
    for _, row in g.iterrows():
        cells = [row.method, int(row.spp), row.seconds, row.compile_seconds]
        cls = ["", "", "", ""]
        for m in SHOWN:
            cells.append(row[m])
            cls.append("below" if row[f"{m}_below_noise"] else "")
        cells.append(row.significant_fraction)
        cls.append("")
        rows.append(cells)
        classes.append(cls)
    note = ('<p class="note">Grey values are at or below the metric\'s noise floor (the same metric '
            "between two independent references): there the difference is noise, not model error.</p>")
    return H.table(headers, rows, classes=classes) + note


#: More models than this in one plot crowd out its axes with legend entries: split by model family.
MAX_MODELS_PER_PLOT = 6


def _brdf_plots(name: str, models) -> str:
    from brdfkit.plot import albedo_curve, polar_slice

    if not models:
        return ""
    groups = [models] if len(models) <= MAX_MODELS_PER_PLOT else \
        [[m for m in models if m.model == family] for family in dict.fromkeys(m.model for m in models)]
    figs = []
    for group in groups:
        for k in range(0, len(group), MAX_MODELS_PER_PLOT):
            chunk = group[k:k + MAX_MODELS_PER_PLOT]
            figs += [H.figure(H.data_uri_figure(polar_slice(chunk, theta_in_deg=45.0)),
                              ["in-plane slice, view at 45°"], alt=f"{name} BRDF slice", wide=True),
                     H.figure(H.data_uri_figure(albedo_curve(chunk)), ["directional albedo"],
                              alt=f"{name} albedo", wide=True)]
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
    return (f'<section class="scene"><h2 id="{H.escape(name)}">{H.escape(name)}</h2>'
            f"<p>{H.escape(r.scene.description)}</p>"
            f'<p class="note">No metrics: {H.escape(r.why)}.</p><div class="grid">{fig}</div></section>')


def write_report(results: list[SceneResult], out_dir: Path, *, env: dict, total_seconds: float,
                 local_only=()) -> Path:
    """The report of ``results``; ``local_only`` (:class:`~brdfkit.report.suite.LocalOnlyResult`) are scenes
    with no GI counterpart (NPR), shown after the compared ones without metrics, saying so."""
    from brdfkit.display import DISPLAY_TRANSFORM_TEXT

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    df = metrics_table(results)
    summary = summary_table(results, df)
    extra = report_sections(results)  # planner, lecture artefacts, energy compensation: sections.py

    with atomic_write(out_dir / "metrics.csv") as tmp:
        df.to_csv(tmp, index=False)

    md = ["# brdfkit accuracy report", "",
          f"Local shading against Mitsuba 3 global illumination; {len(results)} scenes, "
          f"{len(df)} comparisons, {total_seconds:.0f} s in all.", "", DISPLAY_TRANSFORM_TEXT, "",
          "## Summary", "", _markdown(summary), ""]
    for r in results:
        g = df[df.scene == r.scene.name]
        md += [f"## {r.scene.name}", "", r.scene.description, "", "### Time to reach a quality target", "",
               _markdown(time_to_reach_table(g)), "", "### Every comparison", "",
               _markdown(g[["method", "spp", "seconds", "compile_seconds"] + list(SHOWN)
                           + [f"{m}_floor" for m in SHOWN[:2]] + ["significant_fraction"]]), ""]
    for r in local_only:
        md += [f"## {r.scene.name}", "", r.scene.description, "", f"No metrics: {r.why}.", ""]
    md += [s.markdown for s in extra]  # sections.py
    md += ["## Environment", "", _markdown(pd.DataFrame([env])), ""]
    write_text(out_dir / "report.md", "\n".join(md))

    body = ["<h1>brdfkit accuracy report</h1>",
            f"<p>How far local shading is from Mitsuba 3 global illumination, and what accuracy costs in "
            f"time: {len(results)} scenes, {len(df)} comparisons, {total_seconds:.0f} s in all. "
            "Metrics are computed over the pixels that see geometry; each is shown with its noise floor. "
            f"The summary's verdict comes from a per-pixel z-test of the local render (Phong shading, "
            f"{BASE_SPP} spp) against the reference, with both renders' own variances: it agrees within "
            f"noise when at most {VERDICT_MAX_SIGNIFICANT:.0%} of the pixels differ significantly.</p>",
            f'<p class="note">{H.escape(DISPLAY_TRANSFORM_TEXT)} FLIP, SSIM, ΔE2000 and PSNR use it; '
            "RMSE, relMSE and HDR-FLIP use linear radiance. The exposure is chosen per scene unless "
            "--exposure is given: 0 stops, or darker where the median covered reference pixel is brighter "
            f"than {AUTO_EXPOSURE_MEDIAN} (so the typical pixel is not clipped). Times exclude kernel "
            "compilation (reported apart).</p>",
            "<h2>Summary</h2>",
            H.table(list(summary.columns), summary.itertuples(index=False, name=None)),
            "<p>Scenes: " + ", ".join(f'<a href="#{H.escape(r.scene.name)}">{H.escape(r.scene.name)}</a>'
                                       for r in results) + ".</p>"]
    if local_only:
        body.append("<p>Without a GI counterpart (non-photorealistic; shown without metrics): "
                    + ", ".join(f'<a href="#{H.escape(r.scene.name)}">{H.escape(r.scene.name)}</a>'
                                for r in local_only) + ".</p>")
    body.append(section_links(extra))  # sections.py
    body += [_scene_section(r, df) for r in results]
    body += [_local_only_section(r) for r in local_only]
    body += [s.html for s in extra]  # sections.py
    body += ['<h2 id="environment">Environment</h2>',
             H.table(["what", "value"], list(env.items()), left=2)]
    index = out_dir / "index.html"
    write_text(index, H.page("brdfkit accuracy report", body))
    return index
