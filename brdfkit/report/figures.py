"""The accuracy-vs-time plot: error against run time per method, Pareto front marked."""

from __future__ import annotations

import pandas as pd

from .pareto import pareto_front

#: (column, axis label, transform to "lower is better")
ERROR_AXES = (("flip_ldr", "LDR-FLIP (mean)", lambda x: x),
              ("ssim", "1 − SSIM", lambda x: 1.0 - x))
#: A floor for log axes: metrics of identical images are exactly 0.
LOG_FLOOR = 1e-6


def accuracy_vs_time(rows: pd.DataFrame, *, title: str):
    """One panel per error axis; one series per method (its spp ladder joined), the front in black."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(ERROR_AXES), figsize=(11, 4.2))
    for ax, (col, label, to_error) in zip(axes, ERROR_AXES):
        times = [max(float(t), LOG_FLOOR) for t in rows["seconds"]]
        errors = [max(float(to_error(v)), LOG_FLOOR) for v in rows[col]]
        for method, group in rows.groupby("method", sort=False):
            idx = [rows.index.get_loc(i) for i in group.index]
            ts, es = [times[i] for i in idx], [errors[i] for i in idx]
            marker = "s" if str(method).startswith("local") else "o"
            ax.plot(ts, es, marker=marker, ms=4, lw=1, label=str(method))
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
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    return fig
