"""The sweep's outputs from its results folder: the tidy table, the plots and ``index.html``.

The page uses the report's style (:mod:`brdfkit.report.html`): what was swept, how far each run
got, the figures (metric against parameter, noise floors dashed), the best parameter value per
series, every row of the table, the sweep file, and how the run was executed.
"""

from __future__ import annotations

import base64
import time
from html import escape
from pathlib import Path

import pandas as pd

from brdfkit.io import write_text

from .plan import Plan
from .plots import best_table, write_plots
from .results import ResultsFolder

#: Columns of the page's full table besides the swept parameters (the CSV has all of them).
PAGE_COLUMNS = ("exposure", "local_seconds", "reference_seconds", "task_seconds", "worker")


def write_outputs(plan: Plan, out: Path, stats=None) -> dict:
    """Write ``results.parquet``/``results.csv``, ``plots/*.png`` and ``index.html``; return their paths."""
    results = ResultsFolder(out)
    df = results.table(plan)
    results.write_table(df)
    metrics = plan.points[0].compare["metrics"] if plan.points else []
    plots = write_plots(df, plan.spec.axes, metrics, plan.spec.plots, Path(out) / "plots",
                        higher_is_better)
    page = render_page(plan, df, plots, results.runs(), results)
    write_text(Path(out) / "index.html", page)
    return {"table": Path(out) / "results.parquet", "csv": Path(out) / "results.csv",
            "html": Path(out) / "index.html", "plots": [p["path"] for p in plots]}


def _img(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(Path(path).read_bytes()).decode("ascii")


def render_page(plan: Plan, df: pd.DataFrame, plots: list[dict], runs: list[dict], results: ResultsFolder) -> str:
    from brdfkit.report import html as H
    spec = plan.spec
    metrics = plan.points[0].compare["metrics"] if plan.points else []
    parts = [f"<h1>Sweep {escape(spec.name)}</h1>"]
    if spec.description:
        parts.append(f"<p>{escape(spec.description)}</p>")
    n_done = len(df)
    errors = sorted(results.errors.glob("*.txt")) if results.errors.is_dir() else []
    parts.append(f"<p class=\"note\">{n_done} of {len(plan.points)} points finished"
                 + (f", <span class=\"fail\">{len(errors)} failed in the latest run (a rerun retries them)</span>"
                    if errors else "")
                 + f"; {len(plan.refs)} references ({len(set(r.scene.name for r in plan.refs.values()))} scenes × "
                   f"seeds). Swept: {escape(', '.join(spec.axes) or 'nothing')}. Each point: a local render compared "
                   "with a Mitsuba path-traced reference; every metric beside its noise floor, the same metric "
                   "between two references of different seeds (dashed in the plots) — the floor of a test as noisy "
                   "as a reference. A noise-free test (a local render wherever pixel jitter does not matter) has "
                   "a lower floor, the metric between a reference and the same reference plus one reference's "
                   "noise (column floor_noise_free); a best value whose metric is within it is a tie with every "
                   "other value that is, and the best-value table says so.</p>")
    if plots:
        parts.append("<h2>Metric against parameter</h2><div class=\"grid\">")
        for p in plots:
            caption = [f"{p['metric']} against {p['x']}" + (f" ({p['facet']})" if p["facet"] else "")]
            caption += p["notes"]
            parts.append(H.figure(_img(p["path"]), caption, alt=caption[0], wide=True))
        parts.append("</div>")
    if metrics and not df.empty:
        m = metrics[0]
        best = best_table(df, spec.axes, m, higher_is_better(m))
        if not best.empty:
            parts.append(f"<h2>Best value per series (by {escape(m)})</h2>")
            parts.append(H.table(list(best.columns), best.itertuples(index=False), left=2))
    if not df.empty:
        parts.append("<h2>Every point</h2><p class=\"note\">results.csv and results.parquet hold every column "
                     "(times, work, worker, key).</p>")
        params = [c for c in ["scene", *[a for a in spec.axes if a != "scenes"]] if c in df.columns]
        cols = params + [c for m in metrics for c in (m, f"{m}_floor", f"{m}_floor_noise_free") if c in df.columns]
        cols += [c for c in PAGE_COLUMNS if c in df.columns]
        shown = df[cols].copy()
        for c in shown.columns:
            if shown[c].dtype == object:
                shown[c] = shown[c].map(lambda v: "" if v is None else str(v))
        parts.append(H.table(cols, shown.itertuples(index=False), left=len(params)))
        total = float(df["task_seconds"].sum()) if "task_seconds" in df else float("nan")
        parts.append(f"<p class=\"note\">Point tasks: {total:.1f} s of worker time in all "
                     f"(local renders {df['local_seconds'].sum():.1f} s, comparisons {df['compare_seconds'].sum():.1f} s);"
                     f" references rendered: see runs below.</p>")
    if runs:
        parts.append("<h2>Runs</h2>")
        rows = []
        for r in runs:
            rows.append([time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(r.get("started_unix", 0))), r.get("mode", ""),
                         r.get("workers", ""), r.get("threads", ""), r.get("points_done_before", ""),
                         r.get("points_computed", ""), r.get("points_failed", ""), r.get("references_loaded", ""),
                         r.get("references_rendered", ""), float(r.get("wall_seconds", float("nan"))),
                         r.get("aborted", "") or "finished"])
        parts.append(H.table(["started", "mode", "workers", "Dr.Jit threads", "done before", "computed", "failed",
                              "refs loaded", "refs rendered", "wall s", "end"], rows, left=2))
    if errors:
        parts.append("<h2>Failed points (latest run)</h2><pre>"
                     + escape("\n".join(e.read_text()[:2000] for e in errors[:20])) + "</pre>")
    parts.append("<h2>Sweep file</h2><pre>" + escape(spec.text or "") + "</pre>")
    return H.page(f"Sweep {spec.name}", parts)


def higher_is_better(metric: str) -> bool:
    """Whether a larger value of ``metric`` is better (its registry entry, brdfkit.compare.METRICS)."""
    from brdfkit.compare import METRICS

    return bool(METRICS[metric].higher_is_better)
