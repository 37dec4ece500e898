"""Metric against parameter: one figure per (x axis, metric, facet), a line per series, floors dashed.

Which figures: the file's ``[[plots]]`` (``x``, ``metrics``, ``series``, ``logx``, ``logy``), or by
default one per swept parameter with numbers for values and per metric, every other swept
parameter making the lines.  Parameters that vary but are neither ``x`` nor a series make
separate figures (facets).  A metric's noise floor (the same metric between the two references)
is drawn dashed in the line's colour: a point on or beyond its floor is within the reference's
noise.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from brdfkit.compare.metrics import heading

#: Lines drawn in one figure at most (a legend of more is unreadable); the rest are named in the caption.
MAX_SERIES = 10
#: A numeric axis spanning at least this ratio (all values > 0) is drawn on a log scale by default.
LOG_RATIO = 20.0
#: Figure size (inches) and resolution of the PNGs.
FIG_SIZE = (5.6, 3.6)
DPI = 110



def _numeric(values) -> bool:
    vals = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    return bool(vals) and all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
                              for v in vals)


def varying(df: pd.DataFrame, axes: list[str]) -> list[str]:
    """The parameter columns that take more than one value in ``df``."""
    cols = ["scene" if a == "scenes" else a for a in axes]
    return [c for c in cols if c in df.columns and df[c].astype(str).nunique() > 1]


def plot_configs(df: pd.DataFrame, axes: list[str], metrics: list[str], explicit: list[dict]) -> list[dict]:
    """The figures to draw: the file's [[plots]], or one per numeric swept parameter."""
    vary = varying(df, axes)
    if explicit:
        out = []
        for p in explicit:
            x = "scene" if p["x"] == "scenes" else p["x"]
            series = [("scene" if s == "scenes" else s) for s in p["series"]] if p["series"] else \
                [v for v in vary if v != x]
            out.append({**p, "x": x, "series": series})
        return out
    out = []
    for x in vary:
        if _numeric(df[x].tolist()):
            out.append({"x": x, "metrics": list(metrics), "series": [v for v in vary if v != x], "logx": None,
                        "logy": False})
    if not out and vary:  # nothing numeric: draw against the first parameter as categories
        out.append({"x": vary[0], "metrics": list(metrics), "series": vary[1:], "logx": False, "logy": False})
    return out


def _label(cols: list[str], values) -> str:
    values = values if isinstance(values, tuple) else (values,)
    return ", ".join(f"{c} = {v}" for c, v in zip(cols, values))


def draw(df: pd.DataFrame, cfg: dict, metric: str, higher_is_better: bool, *, title_extra: str = ""):
    """One figure: ``metric`` against ``cfg['x']``, a line per series value; returns (figure, notes)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    x, series = cfg["x"], [s for s in cfg["series"] if s in df.columns]
    numeric = _numeric(df[x].tolist())
    d = df.copy()
    if not numeric:
        order = list(dict.fromkeys(d[x].astype(str)))
        d["_x"] = d[x].astype(str).map({v: i for i, v in enumerate(order)})
    else:
        d["_x"] = d[x].astype(float)
    fig, ax = plt.subplots(figsize=FIG_SIZE)
    groups = list(d.groupby(series, sort=True)) if series else [((), d)]
    notes = []
    if len(groups) > MAX_SERIES:
        notes.append(f"{MAX_SERIES} of {len(groups)} series shown")
        groups = groups[:MAX_SERIES]
    floor_col = f"{metric}_floor"
    for i, (gval, g) in enumerate(groups):
        g = g.sort_values("_x")
        colour = f"C{i % 10}"
        label = _label(series, gval) if series else metric
        ax.plot(g["_x"], g[metric].astype(float), "o-", color=colour, label=label, ms=4, lw=1.5)
        if floor_col in g and g[floor_col].notna().any():
            ax.plot(g["_x"], g[floor_col].astype(float), "--", color=colour, lw=1, alpha=0.7)
    logx = cfg.get("logx")
    if logx is None:
        xs = d["_x"].to_numpy(dtype=float)
        logx = bool(numeric and (xs > 0).all() and xs.max() / xs.min() >= LOG_RATIO)
    if logx and numeric:
        ax.set_xscale("log")
    if cfg.get("logy"):
        ax.set_yscale("log")
    if not numeric:
        ax.set_xticks(range(len(order)))
        ax.set_xticklabels(order, rotation=20, ha="right")
    ax.set_xlabel(x)
    ax.set_ylabel(heading(metric) + (" (higher is better)" if higher_is_better else " (lower is better)"))
    ax.set_title(f"{heading(metric)} against {x}{title_extra}", fontsize=10)
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    if d[floor_col].notna().any() if floor_col in d else False:
        from matplotlib.lines import Line2D

        handles.append(Line2D([], [], ls="--", color="0.4", lw=1))
        labels.append("noise floor (two references)")
    if len(labels) > 1 or series:
        ax.legend(handles, labels, fontsize=7.5, loc="best", framealpha=0.8)
    fig.tight_layout()
    return fig, notes


def facets(df: pd.DataFrame, cfg: dict, axes: list[str]) -> list[tuple[str, pd.DataFrame]]:
    """(title suffix, rows) for every combination of the swept parameters that are neither x nor series."""
    rest = [c for c in varying(df, axes) if c != cfg["x"] and c not in cfg["series"]]
    if not rest:
        return [("", df)]
    out = []
    for vals, g in df.groupby(rest, sort=True):
        out.append((" — " + _label(rest, vals), g))
    return out


def slug(text: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in text).strip("_")[:80] or "plot"


def write_plots(df: pd.DataFrame, axes: list[str], metrics: list[str], explicit: list[dict], folder: Path,
                higher_is_better) -> list[dict]:
    """Write the PNGs into ``folder``; returns [{path, x, metric, facet, notes}] in drawing order."""
    import matplotlib.pyplot as plt

    from brdfkit.io import atomic_write

    folder = Path(folder)
    out = []
    if df.empty:
        return out
    for cfg in plot_configs(df, axes, metrics, explicit):
        for k, (facet, rows) in enumerate(facets(df, cfg, axes)):
            for metric in cfg["metrics"]:
                if metric not in rows:
                    continue
                fig, notes = draw(rows, cfg, metric, higher_is_better(metric), title_extra=facet)
                name = slug(f"{metric}-vs-{cfg['x']}" + (f"-{k}" if facet else "")) + ".png"
                path = folder / name
                with atomic_write(path, ".png") as tmp:
                    fig.savefig(tmp, format="png", dpi=DPI)
                plt.close(fig)
                out.append({"path": path, "x": cfg["x"], "metric": metric, "facet": facet.strip(" —"),
                            "series": cfg["series"], "notes": notes})
    return out


def best_table(df: pd.DataFrame, axes: list[str], metric: str, higher_is_better: bool) -> pd.DataFrame:
    """For each numeric swept parameter x and each combination of the others: the x with the best ``metric``."""
    vary = varying(df, axes)
    rows = []
    for x in vary:
        if not _numeric(df[x].tolist()):
            continue
        others = [v for v in vary if v != x]
        groups = df.groupby(others, sort=True) if others else [((), df)]
        for gval, g in groups:
            g = g.dropna(subset=[metric])
            if g.empty:
                continue
            i = g[metric].astype(float).idxmax() if higher_is_better else g[metric].astype(float).idxmin()
            floor = float(g.loc[i, f"{metric}_floor"]) if f"{metric}_floor" in g else float("nan")
            free_col = f"{metric}_floor_noise_free"
            free = float(g.loc[i, free_col]) if free_col in g else float("nan")
            rows.append({"best over": x, "for": _label(others, gval) if others else "(all)", "best value": g.loc[i, x],
                         metric: float(g.loc[i, metric]), "floor": floor, "floor (noise-free test)": free,
                         "within noise": _within_noise(g, x, metric, free, higher_is_better)})
    return pd.DataFrame(rows)


def _within_noise(g: pd.DataFrame, x: str, metric: str, floor: float, higher_is_better: bool) -> str:
    """"" where the best value stands out; else the values whose metric is within the noise-free floor
    (a test that equals the truth scores about that against the reference): the sweep cannot rank them,
    so its "best" among them is a tie, not an answer."""
    if floor != floor:
        return ""
    vals = g[metric].astype(float)
    within = g[(vals >= floor) if higher_is_better else (vals <= floor)]
    if within.empty:
        return ""
    ties = sorted(within[x].tolist(), key=lambda v: (isinstance(v, str), v))
    return "tie: " + ", ".join(jsonish(v) for v in ties) if len(ties) > 1 else f"only {jsonish(ties[0])} (within noise)"


def jsonish(v) -> str:
    return json.dumps(v) if isinstance(v, (list, dict)) else str(v)
