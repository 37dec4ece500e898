"""``brdfkit sweep SPEC.toml``: run a sweep (LocalCluster by default, ``--scheduler`` for a cluster).

Exit status: 0 when every point is in the results folder, 1 when some failed or the sweep stopped
(what finished is saved; the same command resumes), 2 for a mistake in the sweep file or options.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from brdfkit.errors import UserError

#: Where results go without --out (generated output, like the report's reports/<name>/).
DEFAULT_OUT = Path("reports") / "sweeps"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", metavar="SPEC.toml", nargs="?",
                        help="the sweep file (docs/sweeps.md), or the name of a built-in example sweep (--list)")
    parser.add_argument("--list", action="store_true", help="list the built-in example sweeps and exit")
    parser.add_argument("--out", metavar="DIR", help="results folder (default: reports/sweeps/<name>); a rerun resumes it")
    parser.add_argument("--store", metavar="DIR", help="reference store (default: <out>/references)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="an existing Dask scheduler (tcp://host:8786); default: a LocalCluster on 127.0.0.1")
    parser.add_argument("--processes", type=int, metavar="N",
                        help="LocalCluster worker processes (default: measured best, see docs/sweeps.md)")
    parser.add_argument("--threads", type=int, metavar="N",
                        help="Dr.Jit threads per worker (default: cores / processes locally; Dr.Jit's own "
                             "default on a --scheduler cluster)")
    parser.add_argument("--serial", action="store_true", help="run every point in this process, without Dask")
    parser.add_argument("--wait-workers", type=float, default=60.0, metavar="S",
                        help="stop when no worker has been connected for S seconds (default 60)")
    parser.add_argument("--check", action="store_true", help="validate the sweep file and print its points; render nothing")
    parser.add_argument("--outputs-only", action="store_true",
                        help="rewrite the table, plots and page from the results folder; render nothing")
    bar = parser.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None, help="always draw the progress bar")
    bar.add_argument("--no-progress", dest="progress", action="store_false", help="never draw it")


def run(args) -> int:
    from brdfkit.sweep import RunOptions, SweepAborted, load_spec, make_plan
    from brdfkit.sweep import execute
    from brdfkit.sweep.summary import write_outputs

    if args.list:
        from brdfkit.sweep.spec import example_description, example_names

        for name in example_names():
            print(f"{name:<24} {example_description(name)}")
        return 0
    if args.spec is None:
        raise UserError("SPEC.toml: give a sweep file or the name of a built-in example sweep (brdfkit sweep --list)")
    for name in ("processes", "threads"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise UserError(f"--{name}: expected an integer >= 1, got {v}")
    if not 0 < args.wait_workers < float("inf"):  # (nan is refused too)
        raise UserError(f"--wait-workers: expected seconds > 0, got {args.wait_workers}")
    if args.serial and args.scheduler:
        raise UserError("--serial and --scheduler: choose one (--serial runs without Dask)")
    spec = load_spec(args.spec)
    plan = make_plan(spec)
    out = Path(args.out) if args.out else DEFAULT_OUT / spec.name
    if args.check:
        print(f"{spec.label}: {len(plan.points)} points ({plan.duplicates} duplicates merged), "
              f"{len(plan.refs)} references; swept: {', '.join(spec.axes) or 'nothing'}")
        for job in plan.points:
            params = ", ".join(f"{a} = {job.point.value(a)}" for a in spec.axes)
            print(f"  {job.key[:12]}  {params or job.info['scene']}")
        return 0
    from brdfkit.io import check_output_dir

    check_output_dir(out, name=f"--out {out}")  # before any point runs
    if args.store:
        check_output_dir(args.store, name=f"--store {args.store}")
    opts = RunOptions(out=out, store=Path(args.store) if args.store else None, scheduler=args.scheduler,
                      processes=args.processes, threads=args.threads, serial=args.serial, progress=args.progress,
                      wait_workers_s=args.wait_workers)
    if args.outputs_only:
        paths = write_outputs(plan, out)
        print(paths["html"])
        return 0
    stats = None
    code = 0
    log = None if args.serial else execute.route_dask_logs(out / execute.DASK_LOG)
    try:
        stats = execute.run(plan, opts)
    except SweepAborted as err:
        print(f"brdfkit sweep: stopped: {err}" + (f" (Dask's log: {log})" if log else ""), file=sys.stderr)
        code = 1
    except KeyboardInterrupt:
        execute.close_now()
        raise
    try:
        paths = write_outputs(plan, out, stats)
    finally:
        execute.wait_closed()
    if stats is not None:
        done = stats.points_done_before + stats.points_computed
        print(f"brdfkit sweep: {done} of {stats.points_total} points in {out} ({stats.points_done_before} from earlier "
              f"runs, {stats.points_computed} computed now, {stats.points_failed} failed; references: "
              f"{stats.references_loaded} from the store, {stats.references_rendered} rendered) in "
              f"{stats.finished_unix - stats.started_unix:.1f} s", file=sys.stderr)
        if stats.errors:
            first = next(iter(stats.errors.items()))
            what = first[0] if first[0].startswith("reference ") else f"point {first[0][:12]}"
            print(f"brdfkit sweep: {len(stats.errors)} failed; first: {what}: {first[1]}; details in "
                  f"{out / 'errors'}; the same command retries them", file=sys.stderr)
            code = 1
    print(paths["html"])
    return code
