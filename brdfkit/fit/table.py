"""The conversion table: one fit per value of a truth parameter, beside the folk rule, as CSV and a plot."""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError
from .api import FitResult, fit

_TABLE = re.compile(r"^\s*([A-Za-z_][\w.]*)\s*=\s*([^:]+):([^:]+):([^:]+)\s*$")
#: Rows a table may have (each is one fit).
MAX_ROWS = 1000


def parse_table(text: str) -> tuple[str, np.ndarray]:
    """``"alpha=0.05:1:20"`` → ("alpha", 20 values evenly spaced from 0.05 to 1)."""
    m = _TABLE.match(text or "")
    if not m:
        raise UserError(f"--table {text!r}: expected KEY=FIRST:LAST:COUNT, e.g. alpha=0.05:1:20")
    key, first, last, count = m.groups()
    try:
        lo, hi = float(first), float(last)
    except ValueError:
        raise UserError(f"--table {text!r}: FIRST and LAST must be numbers, got {first!r} and {last!r}") from None
    try:
        n = int(count)
    except ValueError:
        raise UserError(f"--table {text!r}: COUNT must be an integer in [2, {MAX_ROWS}], got {count!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi)) or not 2 <= n <= MAX_ROWS:
        raise UserError(f"--table {text!r}: expected finite FIRST and LAST and a COUNT in [2, {MAX_ROWS}]")
    return key, np.linspace(lo, hi, n)


def truths(to: str, key: str, values: np.ndarray) -> list:
    """The truth model of ``to`` with ``key`` set to each value (every one checked before any fit)."""
    from ..brdf.text import parse_spec

    if not isinstance(to, str):
        raise UserError("--to: a table needs the truth as a spec string, e.g. ggx:kd=0.2")
    name, _, rest = to.partition(":")
    if re.search(rf"(^|[,:]){re.escape(key)}\s*=", rest):
        raise UserError(f"--table {key}: {to!r} sets {key} itself; leave it out of --to")
    out = []
    for v in values:
        spec = f"{name}:{key}={v:.10g}" + (f",{rest}" if rest.strip() else "")
        out.append(parse_spec(spec, where=f"--table {key}={v:.6g}"))
    return out


def rows(model: str, key: str, values: np.ndarray, fits: list[FitResult]) -> list[dict[str, Any]]:
    """One row per truth value: the fitted parameters, the residual, the folk rule and its residual."""
    out = []
    for v, r in zip(values, fits):
        row: dict[str, Any] = {f"truth.{key}": float(v)}
        for k, x in r.fitted.items():
            row[f"fit.{k}"] = x if not isinstance(x, list) else ",".join(f"{c:.6g}" for c in x)
        row["fit.residual"] = r.residual
        for k in r.fitted:
            x = (r.folk_values or {}).get(k)
            row[f"folk.{k}"] = "" if x is None else (x if not isinstance(x, list) else ",".join(f"{c:.6g}" for c in x))
        row["folk.residual"] = "" if r.folk_residual is None else r.folk_residual
        row["note"] = r.extra.get("note", "")
        out.append(row)
    return out


def write_table(rows_: list[dict[str, Any]], folder: Path, *, model: str, truth: str, key: str) -> list[Path]:
    """``table.csv`` and ``table.png`` in ``folder``, each written atomically."""
    from ..io import atomic_write, write_text

    folder.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows_[0]), lineterminator="\n")
    w.writeheader()
    for r in rows_:
        w.writerow({k: (f"{v:.8g}" if isinstance(v, float) else v) for k, v in r.items()})
    csv_path, png_path = folder / "table.csv", folder / "table.png"
    write_text(csv_path, buf.getvalue())

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r[f"truth.{key}"] for r in rows_]
    searched = [k[4:] for k in rows_[0] if k.startswith("fit.") and k != "fit.residual"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for k in searched[:1]:
        fit_v = [np.nan if r.get("note") else _first(r[f"fit.{k}"]) for r in rows_]  # undetermined: not drawn
        folk_v = [_first(r[f"folk.{k}"]) for r in rows_]
        axes[0].plot(x, fit_v, "o-", label=f"fit {k}")
        if any(v is not None for v in folk_v):
            axes[0].plot(x, folk_v, "s--", label=f"folk rule {k}")
        axes[0].set_yscale("log")
        axes[0].set_ylabel(k)
    axes[1].plot(x, [r["fit.residual"] for r in rows_], "o-", label="fit")
    folk_r = [r["folk.residual"] for r in rows_]
    if any(v != "" for v in folk_r):
        axes[1].plot(x, [v if v != "" else np.nan for v in folk_r], "s--", label="folk rule")
    axes[1].set_ylabel("residual (relative RMS)")
    for ax in axes:
        ax.set_xlabel(f"truth {key}")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(f"{model} fitted to {truth}, per {key}")
    with atomic_write(png_path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return [csv_path, png_path]


def _first(v):
    if v == "" or v is None:
        return None
    return float(str(v).split(",")[0])


def conversion_table(model: str, to: str, table: str, **options) -> tuple[str, np.ndarray, list[FitResult]]:
    """Parse ``--table``, build every truth, then fit each."""
    key, values = parse_table(table)
    models = truths(to, key, values)
    return key, values, [fit(model, to=t, **options) for t in models]
