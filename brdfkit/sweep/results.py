"""The results folder: one file per finished point (written as it finishes), the tidy table, the run log.

Layout (``OUT`` = ``--out``, default ``reports/sweeps/<name>``)::

    OUT/spec.toml            the sweep file of the latest run
    OUT/points/<key>.json    one finished point: its parameters, metrics, floors, times, worker
    OUT/errors/<key>.txt     a point that failed in the latest run (it is retried on the next)
    OUT/references/          the reference store (unless --store names another)
    OUT/results.parquet      the tidy table: one row per point of the sweep file that has finished
    OUT/results.csv          the same table as CSV
    OUT/runs.jsonl           one line per run: points done before, computed, failed, times, cluster
    OUT/plots/*.png          metric against parameter
    OUT/index.html           the summary

Every file is written with :func:`brdfkit.io.atomic_write`, so a killed sweep leaves whole files
only.  A point file is the commit of that point: resume reads the keys in ``points/``.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pandas as pd

from brdfkit.io import atomic_write, make_dirs, write_text

from .plan import FORMAT, Plan

#: Settings shown as columns of every row (when not already a swept parameter).
SETTING_COLUMNS = ("local.spp", "local.shading", "reference.spp", "reference.max_depth")


def _jsonable(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return v


class ResultsFolder:
    def __init__(self, out: Path):
        self.out = Path(out)
        self.points = self.out / "points"
        self.errors = self.out / "errors"

    def prepare(self, spec_text: str) -> None:
        make_dirs(self.points)
        if spec_text:
            write_text(self.out / "spec.toml", spec_text)

    # --- points -------------------------------------------------------------------------------------
    def done(self) -> dict[str, dict]:
        """Finished points by key (files that do not parse are ignored: they are recomputed)."""
        out = {}
        if not self.points.is_dir():
            return out
        for p in self.points.glob("*.json"):
            if p.name.startswith("."):
                continue
            try:
                rec = json.loads(p.read_text())
            except (OSError, ValueError):
                continue
            if isinstance(rec, dict) and rec.get("format") == FORMAT and rec.get("key") == p.stem:
                out[p.stem] = rec
        return out

    def write_point(self, job, result: dict, run_id: str) -> None:
        rec = {"format": FORMAT, "key": job.key, "origin": job.point.origin,
               "overrides": job.point.overrides, "info": job.info, "refs": list(job.refs),
               "result": {k: _jsonable(v) for k, v in result.items()}, "run": run_id,
               "written_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        write_text(self.points / f"{job.key}.json", json.dumps(rec, indent=1, default=str) + "\n")
        err = self.errors / f"{job.key}.txt"
        if err.exists():
            err.unlink()

    def write_error(self, job, text: str) -> None:
        write_text(self.errors / f"{job.key}.txt", f"{job.point.origin}\n{text}\n")

    def clear_errors(self) -> None:
        if self.errors.is_dir():
            for p in self.errors.glob("*.txt"):
                p.unlink()

    # --- the table ----------------------------------------------------------------------------------
    def table(self, plan: Plan, done: dict[str, dict] | None = None) -> pd.DataFrame:
        """One row per point of ``plan`` that has finished: parameters first, then metrics and times."""
        done = self.done() if done is None else done
        axes = list(plan.spec.axes)
        rows = []
        for job in plan.points:
            rec = done.get(job.key)
            if rec is None:
                continue
            row = {"scene": job.info["scene"]}
            for a in axes:
                if a == "scenes":
                    continue
                v = job.point.value(a)
                row[a] = json.dumps(v) if isinstance(v, (list, dict)) else v
            row.update({"model": job.info["model"], "reference_model": job.info["reference_model"]})
            for a in SETTING_COLUMNS:
                if a not in row:
                    row[a] = job.point.value(a) if a != "local.shading" else job.local.get("shading", "phong")
            row.update({k: (float(v) if v in ("inf", "-inf") else v) for k, v in rec["result"].items()})
            row.update({k: v for k, v in job.info.items() if k not in row})
            row["key"] = job.key
            row["run"] = rec.get("run")
            rows.append(row)
        return pd.DataFrame(rows)

    def write_table(self, df: pd.DataFrame) -> None:
        with atomic_write(self.out / "results.csv") as tmp:
            df.to_csv(tmp, index=False)
        with atomic_write(self.out / "results.parquet") as tmp:
            _for_parquet(df).to_parquet(tmp, index=False)

    # --- the run log ---------------------------------------------------------------------------------
    def runs(self) -> list[dict]:
        p = self.out / "runs.jsonl"
        if not p.exists():
            return []
        out = []
        for line in p.read_text().splitlines():
            try:
                out.append(json.loads(line))
            except ValueError:
                continue
        return out

    def log_run(self, record: dict) -> None:
        lines = [json.dumps(r, default=str) for r in self.runs()] + [json.dumps(record, default=str)]
        write_text(self.out / "runs.jsonl", "\n".join(lines) + "\n")


def _for_parquet(df: pd.DataFrame) -> pd.DataFrame:
    """Columns of mixed Python types (a parameter that is a number in one point and a string in
    another) as strings, which Parquet can store; numeric and boolean columns stay as they are."""
    out = df.copy()
    for c in out.columns:
        if out[c].dtype == object:
            kinds = {type(v) for v in out[c] if v is not None and not (isinstance(v, float) and math.isnan(v))}
            if len(kinds) > 1 or (kinds and not kinds <= {str, bool}):
                out[c] = out[c].map(lambda v: None if v is None else str(v))
    return out
