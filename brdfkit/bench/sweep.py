"""Benchmark: a 16-point sweep through Dask against the same points in one plain process.

The sweep (:func:`bench_spec`): Blinn-Phong exponent 10…300 × GGX roughness 0.2…0.8 on built-in
scene ``sphere-point`` at ``--size``² pixels — 16 points (local render, 16 spp, compared with its
reference) and 8 references (Mitsuba ``path``, ``max_depth`` 2, ``--spp`` spp, 2 seeds each
for the noise floor).

- candidate: ``brdfkit sweep SPEC`` — a LocalCluster with the default layout (worker processes ×
  Dr.Jit threads, :func:`brdfkit.sweep.default_layout`), tasks, results written as they finish;
- peer: ``brdfkit sweep SPEC --serial`` — the same tasks, in order, in one process, with as many
  Dr.Jit threads as the machine has cores.

Each run is a fresh ``brdfkit`` process writing into a fresh results folder and reference store,
so both pay interpreter start, imports, Dr.Jit kernel loading (from the on-disk kernel cache,
which a warm-up run fills first) and every render.  Runs alternate (candidate, peer, candidate,
…) so that load on a shared machine hits both alike; the figure is the ratio of median wall
times, goal ≤ 1.10 (Dask adds at most 10 %).

``--layouts`` times other LocalCluster layouts the same way (``PxT``: P worker processes with T
Dr.Jit threads each), which is how the default was chosen.  The scaling estimate for N machines
comes from the candidate's own measurements (:mod:`brdfkit.sweep.scaling` states the model).

Usage::

    brdfkit bench sweep [--size 128] [--spp 4096] [--repeat 3] [--layouts 1x2,2x1] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from brdfkit.errors import quote

NAME = "sweep"
HELP = "a 16-point sweep through Dask vs the same points in one process (overhead, layouts, N-machine estimate)"
EXPONENTS = (10, 30, 100, 300)
ROUGHNESS = (0.2, 0.35, 0.5, 0.8)
MACHINES = (1, 2, 4, 8, 16, 32)
#: Each run of the benchmark is one brdfkit process; a run that takes longer than this is a failure.
RUN_TIMEOUT_S = 900


def bench_spec(size: int, ref_spp: int) -> str:
    return f"""name = "bench-sweep"
description = "brdfkit bench sweep: Blinn-Phong exponent against GGX roughness, 16 points"
scenes = ["sphere-point"]

[scene]
"camera.width" = {size}
"camera.height" = {size}

[model]
model = "blinn-phong"
kd = 0.2
ks = 0.8
exponent = 30

[reference_model]
model = "ggx"
kd = 0.2
roughness = 0.3
fresnel = {{ type = "one" }}

[local]
spp = 16

[reference]
spp = {ref_spp}
max_depth = 2
seeds = [0, 1]

[grid]
"model.exponent" = {list(EXPONENTS)}
"reference_model.roughness" = {list(ROUGHNESS)}
"""


def _brdfkit(*args: str) -> list[str]:
    return [sys.executable, "-m", "brdfkit.cli", *args]


def _run(cmd: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}:\n{proc.stderr[-3000:]}")
    return wall


def _measured(out: Path, wall: float):
    """Task durations and overheads of one finished run (its results folder)."""
    from brdfkit.sweep.scaling import Measured, Task

    run = json.loads((out / "runs.jsonl").read_text().splitlines()[-1])
    tasks, starts, ends = [], [], []
    ref_bytes = 0.0
    for sidecar in sorted((out / "references").glob("*.json")):
        meta = json.loads(sidecar.read_text())
        t = meta.get("sweep_task")
        if not t:
            continue
        w, h = meta["resolution"]
        ref_bytes = w * h * 3 * 4 * 2  # image + variance, float32
        tasks.append(Task(t["key"], t["finished_unix"] - t["started_unix"]))
        starts.append(t["started_unix"])
        ends.append(t["finished_unix"])
    for p in sorted((out / "points").glob("*.json")):
        rec = json.loads(p.read_text())
        r = rec["result"]
        tasks.append(Task(p.stem, r["finished_unix"] - r["started_unix"], tuple(rec.get("refs", ())), ref_bytes))
        starts.append(r["started_unix"])
        ends.append(r["finished_unix"])
    busy = sum(t.seconds for t in tasks)
    span = max(ends) - min(starts)
    workers = int(run.get("workers") or 1)
    # Gaps between consecutive tasks on the workers: span × workers − busy, spread over the tasks.
    overhead = max(0.0, (span * workers - busy) / max(1, len(tasks)))
    return Measured(tasks=tasks, t_fixed=max(0.0, wall - span), overhead=overhead, workers_per_machine=workers,
                    notes={"busy_s": busy, "span_s": span, "tasks": len(tasks), "workers": workers,
                           "ref_bytes": ref_bytes, "wall_s": wall,
                           "in_process_wall_s": run.get("wall_seconds"), "threads": run.get("threads")})


def side_by_side(size: int, ref_spp: int, repeat: int, layouts: list[tuple[int, int]] | None) -> dict:
    from brdfkit.sweep import default_layout

    cores = os.cpu_count() or 1
    default = default_layout()
    variants = {"dask": ["--processes", str(default[0]), "--threads", str(default[1])],
                "plain": ["--serial", "--threads", str(cores)]}
    for p, t in layouts or []:
        if (p, t) != default:
            variants[f"dask {p}x{t}"] = ["--processes", str(p), "--threads", str(t)]
    env = dict(os.environ, BRDFKIT_PROGRESS="0")
    work = Path(tempfile.mkdtemp(prefix="brdfkit-bench-sweep-"))
    try:
        spec = work / "bench.toml"
        spec.write_text(bench_spec(size, ref_spp))
        # Warm-up: fills Dr.Jit's kernel cache (~/.drjit) and the backend's probe cache for every run.
        _run(_brdfkit("sweep", str(spec), "--out", str(work / "warm"), "--serial"), env)
        walls: dict[str, list[float]] = {k: [] for k in variants}
        measured = {}
        for r in range(repeat):
            for k, extra in variants.items():
                out = work / f"{k.replace(' ', '-')}-{r}"
                walls[k].append(_run(_brdfkit("sweep", str(spec), "--out", str(out), *extra), env))
                # The model takes the least disturbed run (the fastest) of each variant.
                if walls[k][-1] == min(walls[k]):
                    measured[k] = _measured(out, walls[k][-1])
                shutil.rmtree(out, ignore_errors=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    med = {k: statistics.median(v) for k, v in walls.items()}
    best = {k: min(v) for k, v in walls.items()}
    pairs = [a / b for a, b in zip(walls["dask"], walls["plain"])]
    return {"size": size, "ref_spp": ref_spp, "repeat": repeat, "cores": cores, "default_layout": list(default),
            "walls_s": walls, "median_s": med, "min_s": best, "ratio_dask_over_plain": med["dask"] / med["plain"],
            "ratio_min_dask_over_plain": best["dask"] / best["plain"], "pair_ratios": pairs,
            "measured": measured}


def scaling_estimate(m, replicate: int = 1) -> list[dict]:
    from brdfkit.sweep.scaling import estimate

    return estimate(m, list(MACHINES), replicate=replicate)


def _print(res: dict) -> None:
    d = res["default_layout"]
    print(f"16-point sweep (sphere-point {res['size']}², local 16 spp; 8 references {res['ref_spp']} spp, depth 2), "
          f"{res['cores']} cores; median of {res['repeat']} alternating runs, each a fresh process")
    for k, v in res["walls_s"].items():
        label = {"dask": f"dask LocalCluster {d[0]}x{d[1]} (default)", "plain": f"plain process, {res['cores']} threads"}.get(k, k)
        print(f"  {label:38} median {res['median_s'][k]:7.2f} s   runs: {', '.join(f'{x:.2f}' for x in v)}")
    print(f"ratio dask / plain: {res['ratio_dask_over_plain']:.3f} of medians, {res['ratio_min_dask_over_plain']:.3f} of "
          f"the fastest runs, per pair {', '.join(f'{x:.2f}' for x in res['pair_ratios'])}  (goal <= 1.10)")
    for k in res["walls_s"]:
        if k.startswith("dask ") and k != "dask":
            print(f"ratio {k} / dask {d[0]}x{d[1]}: {res['median_s'][k] / res['median_s']['dask']:.3f} of medians, "
                  f"{res['min_s'][k] / res['min_s']['dask']:.3f} of the fastest runs")
    m = res["measured"]["dask"]
    n = m.notes
    print(f"\nmeasured on the default layout (its fastest run): {n['tasks']} tasks, {n['busy_s']:.2f} s busy on {n['workers']} worker(s); "
          f"fixed cost t_fixed = {m.t_fixed:.2f} s (start, imports, cluster, outputs, close); "
          f"per-task overhead o = {m.overhead * 1000:.1f} ms")
    pm = res["measured"]["plain"]
    print(f"plain process: fixed {pm.t_fixed:.2f} s, gaps per task {pm.overhead * 1000:.1f} ms, busy {pm.notes['busy_s']:.2f} s")
    print("\nscaling estimate, T(N) = t_fixed + list-scheduled makespan of the measured tasks on N machines "
          f"(each like this one, {m.workers_per_machine} worker(s) each), + o per task, + reference transfer at 1 Gbit/s:")
    for label, rep in (("this 16-point sweep", 1), ("the same task mix x25 (400 points, 200 references)", 25)):
        rows = res["scaling"][str(rep)]
        print(f"  {label}:")
        print("    " + "  ".join(f"N={r['machines']}: {r['seconds']:.1f} s (x{r['speedup']:.1f})" for r in rows))


def configure(parser: argparse.ArgumentParser) -> None:
    from . import add_size_options

    # The options every benchmark spells the same way; --spp is the references' samples per pixel.
    add_size_options(parser, size=128, spp=4096, repeat=3)
    parser.add_argument("--layouts", default="", metavar="PxT,...",
                        help="also time LocalCluster layouts: P worker processes × T Dr.Jit threads (e.g. 1x2,2x1)")


def _layouts(text: str) -> list[tuple[int, int]]:
    from brdfkit.errors import UserError

    out = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        try:
            p, t = (int(x) for x in part.lower().split("x"))
        except ValueError:
            raise UserError(f"--layouts: expected PxT pairs like 1x2,2x1, got {quote(part)}") from None
        if p < 1 or t < 1:
            raise UserError(f"--layouts: {part}: processes and threads must be >= 1")
        out.append((p, t))
    return out


def run(args) -> int:
    from brdfkit.cli import print_json
    from brdfkit.errors import UserError

    from . import positive_ints

    o = positive_ints(args, "size", "spp", "repeat")
    if o["spp"] < 2:
        raise UserError(f"--spp: expected an integer ≥ 2 (a reference's variance needs two samples), got {o['spp']}")
    res = side_by_side(o["size"], o["spp"], o["repeat"], _layouts(args.layouts))
    m = res["measured"]["dask"]
    res["scaling"] = {"1": scaling_estimate(m, 1), "25": scaling_estimate(m, 25)}
    if args.json:
        out = dict(res)
        out["measured"] = {k: {"t_fixed": v.t_fixed, "overhead": v.overhead, **v.notes}
                           for k, v in res["measured"].items()}
        print_json(out)
        return 0
    _print(res)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m brdfkit.bench.sweep", description=HELP)
    configure(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
