"""``brdfkit report``: the main job — the default suite, compared and timed, as HTML, Markdown and CSV."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from brdfkit.errors import UserError

#: Where reports go, and the name of the default one.
REPORTS_DIR = Path("reports")
DEFAULT_NAME = "default"


def default_store() -> Path | None:
    """None: the default stores of :func:`brdfkit.render.references.default_stores` (the references
    shipped with brdfkit, read; the user's store for anything else, read and written)."""
    return None


def configure(parser: argparse.ArgumentParser) -> None:
    from brdfkit.cli import add_out, add_progress

    add_out(parser, f"the report's folder (default: {REPORTS_DIR / DEFAULT_NAME})", metavar="DIR")
    parser.add_argument("--scenes", default=None,
                        help="comma-separated built-in names or scene files (default: every built-in scene)")
    parser.add_argument("--quick", action="store_true",
                        help="a shorter Mitsuba spp ladder (1…64 instead of 1…1024)")
    parser.add_argument("--store", default=None,
                        help="the reference store folder (default: the references shipped with brdfkit, and "
                             "$BRDFKIT_REFERENCES or the user cache for any other)")
    parser.add_argument("--reference-spp", default=None,
                        help="spp of the global-illumination references (default: the suite's, rendered to their "
                             "convergence criterion: docs/references.md)")
    parser.add_argument("--all-metrics", action="store_true",
                        help="compute HDR-FLIP too, for every render (about 1 s per image; the page shows LDR-FLIP)")
    parser.add_argument("--exposure", default=None,
                        help="display exposure in stops for every scene (default: per scene, 0 unless the "
                             "typical pixel would be clipped)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run each scene as one task on this Dask scheduler (tcp://host:8786): the same metrics, "
                             "each scene timed on the worker that ran it (docs/report.md)")
    add_progress(parser)


def run(args: argparse.Namespace) -> int:
    from brdfkit.display import check_exposure
    from brdfkit.scene import builtin_names, load_scene

    from brdfkit.report.environment import environment
    from brdfkit.report.suite import FULL_LADDER, QUICK_LADDER, SuiteOptions
    from brdfkit.report.write import write_report

    from brdfkit.io import check_output_folder
    from brdfkit.params import parse_int

    out = Path(args.out) if args.out is not None else REPORTS_DIR / DEFAULT_NAME
    check_output_folder(out)
    if args.scheduler:
        from brdfkit.cluster import check_address

        check_address(args.scheduler)  # before any scene loads (connect() below: before anything renders)
    exposure = None if args.exposure is None else check_exposure(args.exposure, name="--exposure")
    wanted = [s.strip() for s in args.scenes.split(",") if s.strip()] if args.scenes else builtin_names()
    if not wanted:
        raise UserError("--scenes: the list is empty; give built-in names (brdfkit scenes) or scene files")
    try:
        scenes = [load_scene(s) for s in wanted]  # every scene validated before any rendering
    except UserError as err:
        raise UserError(f"--scenes: {err}") from None
    try:
        ref_spp = None if args.reference_spp is None else parse_int("--reference-spp", args.reference_spp, 2)
    except ValueError as err:
        raise UserError(f"{err} (a variance needs two samples)") from None
    store = Path(args.store) if args.store else default_store()
    opts = SuiteOptions(reference_spp=ref_spp, ladder=QUICK_LADDER if args.quick else FULL_LADDER,
                        store=store, exposure=exposure, progress=args.progress, all_metrics=args.all_metrics)
    from brdfkit.report.background import Background
    from brdfkit.report.write import Figures

    client, timed_on_line = None, ""
    if args.scheduler:
        from brdfkit import cluster

        log = cluster.route_dask_logs(out / cluster.DASK_LOG)
        client = cluster.connect(args.scheduler)  # before anything renders
    t0 = time.perf_counter()
    # Scoring and figures run beside the renders, in niced worker processes (background.py).
    with Background(preload=("colour", "brdfkit.compare", "brdfkit.report.write")) as background:
        figures = Figures(background)
        figures.prefetch([s for s in scenes if s.gi_counterpart])
        if client is not None:  # each scene one Dask task, scored on its worker (report/dispatch.py)
            from brdfkit.report.dispatch import run_suite, timed_on

            stopped = None
            try:
                results, local_only = run_suite(scenes, opts, client, log=lambda line: print(line, flush=True))
            except cluster.ClusterAborted as err:  # the references that finished are stored
                stopped = err
            finally:
                cluster.close_later(client)
            if stopped is not None:
                import sys

                print(f"brdfkit report: stopped: {stopped} (Dask's log: {log})", file=sys.stderr)
                cluster.wait_closed()
                return 1
            timed_on_line = timed_on(results, local_only, str(client.scheduler.address))
        else:
            results, local_only = _run_here(scenes, opts, background, args.progress)
        env = environment()
        if timed_on_line:
            env["timed on"] = timed_on_line
        index = write_report(results, out, env=env, total_seconds=time.perf_counter() - t0,
                             local_only=local_only, ladder=opts.ladder, figures=figures)
    if client is not None:
        cluster.wait_closed()
    print("wrote " + ", ".join(str(index.parent / n) for n in ("report.md", "metrics.csv", "objects.csv", "summary.csv")))
    print(index.resolve())
    return 0


def _run_here(scenes, opts, background, show_progress) -> tuple[list, list]:
    """Every scene in this process, in order; each scene's scoring in ``background`` beside the next
    scene's renders.  (scene results, local-only results), each in the order of ``scenes``."""
    from brdfkit.progress import progress

    from brdfkit.report.suite import apply_scores, run_local_only, run_scene, scores

    results, local_only = [], []
    with progress(total=len(scenes), desc="report", unit="scene", enabled=show_progress) as bar:
        for i, scene in enumerate(scenes):
            bar.set_postfix_str(scene.name)
            if scene.gi_counterpart:
                print(f"[{i + 1}/{len(scenes)}] {scene.name}", flush=True)
                r = run_scene(scene, opts, score=False)
                results.append((r, background.submit(scores, r, opts.all_metrics)))
            else:  # NPR: nothing in light transport to compare with
                print(f"[{i + 1}/{len(scenes)}] {scene.name} (no GI counterpart: local render only, no metrics)",
                      flush=True)
                local_only.append(run_local_only(scene, opts))
            bar.update(1)
    return [apply_scores(r, task.result()) for r, task in results], local_only
