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
                        help="spp of the global-illumination references (default: the suite's, 4096)")
    parser.add_argument("--all-metrics", action="store_true",
                        help="compute HDR-FLIP too, for every render (about 1 s per image; the page shows LDR-FLIP)")
    parser.add_argument("--exposure", default=None,
                        help="display exposure in stops for every scene (default: per scene, 0 unless the "
                             "typical pixel would be clipped)")
    add_progress(parser)


def run(args: argparse.Namespace) -> int:
    from brdfkit.display import check_exposure
    from brdfkit.scene import builtin_names, load_scene

    from .environment import environment
    from .suite import FULL_LADDER, QUICK_LADDER, REFERENCE_SPP, SuiteOptions, run_local_only, run_scene
    from .write import write_report

    from brdfkit.io import check_output_folder
    from brdfkit.params import parse_int

    out = Path(args.out) if args.out is not None else REPORTS_DIR / DEFAULT_NAME
    check_output_folder(out)
    exposure = None if args.exposure is None else check_exposure(args.exposure, name="--exposure")
    wanted = [s.strip() for s in args.scenes.split(",") if s.strip()] if args.scenes else builtin_names()
    if not wanted:
        raise UserError("--scenes: the list is empty; give built-in names (brdfkit scenes) or scene files")
    try:
        scenes = [load_scene(s) for s in wanted]  # every scene validated before any rendering
    except UserError as err:
        raise UserError(f"--scenes: {err}") from None
    try:
        ref_spp = REFERENCE_SPP if args.reference_spp is None else parse_int("--reference-spp", args.reference_spp, 2)
    except ValueError as err:
        raise UserError(f"{err} (a variance needs two samples)") from None
    store = Path(args.store) if args.store else default_store()
    opts = SuiteOptions(reference_spp=ref_spp, ladder=QUICK_LADDER if args.quick else FULL_LADDER,
                        store=store, exposure=exposure, progress=args.progress, all_metrics=args.all_metrics)
    from brdfkit.progress import progress

    from .background import Background
    from .suite import apply_scores, scores
    from .write import Figures

    t0 = time.perf_counter()
    results, local_only = [], []
    # Scoring and figures run beside the renders, in niced worker processes (background.py).
    with Background(preload=("colour", "brdfkit.compare", "brdfkit.report.write")) as background:
        figures = Figures(background)
        figures.prefetch([s for s in scenes if s.gi_counterpart])
        with progress(total=len(scenes), desc="report", unit="scene", enabled=args.progress) as bar:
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
        results = [apply_scores(r, task.result()) for r, task in results]
        index = write_report(results, out, env=environment(), total_seconds=time.perf_counter() - t0,
                             local_only=local_only, ladder=opts.ladder, figures=figures)
    print("wrote " + ", ".join(str(index.parent / n) for n in ("report.md", "metrics.csv", "objects.csv", "summary.csv")))
    print(index.resolve())
    return 0
