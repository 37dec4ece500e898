"""The accuracy-vs-time plot: error against run time per method, Pareto front marked."""

from __future__ import annotations

import pandas as pd

from brdfkit.compare.metrics import METRICS, heading

from .pareto import pareto_front

#: The metrics of the accuracy-vs-time panels, each drawn as its distance from its ideal value (label and
#: distance from the metric registry: LDR-FLIP itself, 1 − SSIM).
ERROR_AXES = ("flip_ldr", "ssim")
#: A floor for log axes: metrics of identical images are exactly 0.
LOG_FLOOR = 1e-6

#: One colour per method on every chart of the report (the overview's and each scene's): the local
#: renderer's variants in dark and warm tones, path tracing's depths from light to deep blue.
METHOD_COLOURS = {
    "local (Phong shading)": "#111111", "local (Gouraud shading)": "#7f7f7f", "local (flat shading)": "#bcbd22",
    "local (no shadows)": "#d62728", "local (no ambient)": "#e377c2",
    "mitsuba depth 2": "#d4a017", "mitsuba depth 3": "#e07b39", "mitsuba depth 5": "#3b75af",
    "mitsuba depth ∞": "#2a9d8f",
}
#: Colours for methods outside the table (area-light sample counts, other depths), in order of a stable hash.
OTHER_COLOURS = ("#8e44ad", "#8c564b", "#17becf", "#9467bd", "#ff7f0e")


def method_colour(method: str) -> str:
    """The colour of ``method`` on every chart (the same wherever it is drawn)."""
    import zlib

    if method in METHOD_COLOURS:
        return METHOD_COLOURS[method]
    return OTHER_COLOURS[zlib.crc32(method.encode()) % len(OTHER_COLOURS)]


def accuracy_vs_time(rows: pd.DataFrame, *, title: str):
    """One panel per error axis; one series per method (its spp ladder joined), the front in black."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(ERROR_AXES), figsize=(10.8, 4.6))
    for ax, col in zip(axes, ERROR_AXES):
        label, to_error = METRICS[col].gap_label, METRICS[col].gap
        times = [max(float(t), LOG_FLOOR) for t in rows["seconds"]]
        errors = [max(float(to_error(v)), LOG_FLOOR) for v in rows[col]]
        for method, group in rows.groupby("method", sort=False):
            idx = [rows.index.get_loc(i) for i in group.index]
            ts, es = [times[i] for i in idx], [errors[i] for i in idx]
            marker = "s" if str(method).startswith("local") else "o"
            ax.plot(ts, es, marker=marker, ms=4, lw=1, label=str(method), color=method_colour(str(method)))
        front = pareto_front(times, errors)
        ax.plot([times[i] for i in front], [errors[i] for i in front], color="k", lw=2.2, alpha=0.35,
                drawstyle="steps-post", label="Pareto front")
        floor_col = f"{col}_floor"
        if floor_col in rows and rows[floor_col].notna().any():
            floor = max(float(to_error(rows[floor_col].dropna().iloc[0])), LOG_FLOOR)
            ax.axhline(floor, color="grey", ls="--", lw=1, label="noise floor")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("run time [s] (kernel compilation excluded)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.25)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=LEGEND_COLUMNS, frameon=False)
    fig.suptitle(title)
    # Laid out by fixed margins (inches) rather than tight_layout, which draws the figure once more to
    # measure it (0.7 s a chart): room for the tick labels and axis labels at CHART_FONT_PT, the title
    # above, the legend's rows below.
    w, h = fig.get_size_inches()
    rows = -(-len(labels) // LEGEND_COLUMNS)
    fig.subplots_adjust(left=0.8 / w, right=1 - 0.2 / w, top=1 - 0.45 / h,
                        bottom=(0.62 + LEGEND_ROW_IN * rows) / h, wspace=0.26)
    return fig


#: The accuracy-vs-time chart's legend: columns, and the height of one row (inches, at CHART_FONT_PT).
LEGEND_COLUMNS = 4
LEGEND_ROW_IN = 0.2


#: Font size (points) of the overview charts: at their 100 dpi, 9 pt is 12.5 px on the page (shown at
#: natural size, never shrunk: figure.wide keeps max-width only).
CHART_FONT_PT = 9
CHART_DPI = 100


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": CHART_FONT_PT, "axes.titlesize": CHART_FONT_PT,
                         "legend.fontsize": CHART_FONT_PT - 0.5, "xtick.labelsize": CHART_FONT_PT - 0.5,
                         "ytick.labelsize": CHART_FONT_PT - 0.5})
    return plt


def questions_chart(summary: pd.DataFrame, effects: list[str], *, max_significant: float):
    """The first two questions per (scene, model), one panel each, rows shared:

    1. correctness — the share of pixels where local and Mitsuba's direct-only render differ beyond
       their noise, against the verdict's threshold (red above it);
    2. approximation — the gap to full transport (LDR-FLIP, grey bar), each effect's own size (the
       metric of its step in the chain, one marker per effect) and the noise floor (black tick)."""
    plt = _plt()
    s = summary[summary.scored].reset_index(drop=True)
    labels = [f"{a} · {b}" for a, b in zip(s.scene, s.model)]
    y = list(range(len(s)))[::-1]
    fig, (a1, a2) = plt.subplots(1, 2, sharey=True, figsize=(11.6, 0.155 * len(s) + 1.2),
                                 gridspec_kw={"width_ratios": [1.0, 1.5]})
    vals = [100.0 * v if v == v else 0.0 for v in s.correct_significant_fraction]
    colours = ["#2a9d3a" if v <= 100 * max_significant else "#c0392b" for v in vals]
    a1.barh(y, [max(v, 0.02) for v in vals], color=colours, height=0.75)
    a1.axvline(100 * max_significant, color="k", ls="--", lw=1)
    a1.set_yticks(y, labels)
    a1.set_xscale("log")
    a1.set_xlim(0.01, max(10.0, max(vals + [1.0]) * 1.5))
    a1.set_xlabel(f"pixel-channels where local ≠ Mitsuba direct-only [%]\n(0 drawn at 0.02; dashed: {100 * max_significant:g} % allowed)")
    a1.set_title("1 · Correctness", loc="left")
    a1.grid(True, axis="x", alpha=0.25)

    a2.barh(y, [max(float(v), 1e-4) for v in s.gap_flip], color="#c9c9c9", height=0.75, label="gap to full transport")
    styles = {"interreflection": ("o", "#e07b39"), "ambient occlusion": ("s", "#3b75af"),
              "spectral transport": ("D", "#8e44ad"), "classic form (normalisation)": ("^", "#2a9d8f")}
    for e in effects:
        col = s.get(f"effect_flip[{e}]")
        if col is None:
            continue
        marker, colour = styles.get(e, ("v", "#b5a000"))
        pts = [(float(v), yy) for v, yy in zip(col, y) if v == v and v > 0]
        if pts:
            a2.scatter([p[0] for p in pts], [p[1] for p in pts], marker=marker, s=34, color=colour, zorder=4,
                       label=e)
    a2.scatter(s.flip_floor, y, marker="|", s=140, color="k", zorder=5, label="noise floor")
    a2.set_xscale("log")
    a2.set_xlim(1e-3, 1.0)
    a2.set_xlabel(f"{heading('flip_ldr')} (log): the gap, and each effect's own size")
    a2.set_title("2 · Approximation: gap to full transport, by effect", loc="left")
    a2.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=CHART_FONT_PT - 0.5, frameon=False)
    a2.grid(True, axis="x", alpha=0.25)
    fig.tight_layout()
    return fig


def cost_grid(panels: list[dict], *, cols: int = 5):
    """Small multiples, one per (scene, model): error against run time of the local Phong-shading
    ladder and each path-tracing depth's ladder; knees ringed, noise floor dashed.

    ``panels``: ``{"title", "floor", "ladders": {method: [Rung]}, "knees": [Rung]}``."""
    plt = _plt()
    import math

    from matplotlib.ticker import NullFormatter

    rows = max(1, math.ceil(len(panels) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.36 * cols, 2.05 * rows), squeeze=False)
    for ax, panel in zip(axes.flat, panels):
        for method, rungs in panel["ladders"].items():
            pts = [(r.seconds, r.error) for r in rungs if r.error == r.error]
            if not pts:
                continue
            c = method_colour(method)
            marker = "s" if method.startswith("local") else "o"
            ax.plot([max(t, LOG_FLOOR) for t, _ in pts], [max(e, LOG_FLOOR) for _, e in pts], marker=marker,
                    ms=3, lw=1, color=c, label=method)
        for r in panel["knees"]:
            ax.plot([max(r.seconds, LOG_FLOOR)], [max(r.error, LOG_FLOOR)], marker="o", ms=9, mfc="none",
                    mec=method_colour(r.method), mew=1.5)
        ax.axhline(max(panel["floor"], LOG_FLOOR), color="grey", ls="--", lw=1)
        ax.set_xscale("log")
        ax.set_yscale("log")
        # decade labels only: minor-tick labels (4×10⁻¹, 3×10⁻¹, …) crowd a small panel
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_title(panel["title"], fontsize=CHART_FONT_PT - 0.5)
        ax.grid(True, which="major", alpha=0.25)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel(heading("flip_ldr"))
    for ax in axes[-1, :]:
        ax.set_xlabel("run time [s]")
    handles, labels = [], []
    for ax in axes.flat:
        for hnd, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(hnd)
                labels.append(lab)
    fig.legend(handles, labels, loc="upper center", ncol=min(len(labels), 6), frameon=False,
               bbox_to_anchor=(0.5, 1.0))
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.35 / (2.05 * rows)))
    return fig
