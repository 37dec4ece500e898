"""``brdfkit report``: the main job — the default suite, compared and timed, as HTML, Markdown and CSV."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from brdfkit.errors import UserError

#: Where reports go, and the name of the default one.
REPORTS_DIR = Path("reports")
DEFAULT_NAME = "default"


def default_store() -> Path:
    """The committed references: ``references/`` of this checkout (else of the working directory)."""
    repo = Path(__file__).resolve().parents[2] / "references"
    return repo if repo.is_dir() else Path("references")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--name", default=DEFAULT_NAME, help="report folder name under reports/ (default: %(default)s)")
    parser.add_argument("--out-root", type=Path, default=REPORTS_DIR, help="where report folders go (default: reports/)")
    parser.add_argument("--scenes", default=None,
                        help="comma-separated built-in names or scene files (default: every built-in scene)")
    parser.add_argument("--quick", action="store_true",
                        help="a shorter Mitsuba spp ladder (1…64 instead of 1…1024)")
    parser.add_argument("--references", type=Path, default=None,
                        help="reference store (default: the checkout's references/)")
    parser.add_argument("--reference-spp", type=int, default=None,
                        help="spp of the global-illumination references (default: the suite's, 4096)")
    parser.add_argument("--all-metrics", action="store_true",
                        help="compute HDR-FLIP for the Mitsuba renders too (about 1 s per image)")
    parser.add_argument("--exposure", type=float, default=None,
                        help="display exposure in stops for every scene (default: per scene, 0 unless the "
                             "typical pixel would be clipped)")
    parser.add_argument("--progress", dest="progress", action="store_true", default=None,
                        help="force progress bars on (default: on a terminal)")
    parser.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bars")


def _safe_name(name: str) -> str:
    if not name or any(ch in name for ch in "/\\\0") or name in (".", ".."):
        raise UserError(f"--name: expected a folder name without slashes, got {name!r}")
    return name


def run(args: argparse.Namespace) -> int:
    from brdfkit.display import check_exposure
    from brdfkit.scene import builtin_names, load_scene

    from .environment import environment
    from .suite import FULL_LADDER, QUICK_LADDER, REFERENCE_SPP, SuiteOptions, run_scene
    from .write import write_report

    name = _safe_name(args.name)
    exposure = None if args.exposure is None else check_exposure(args.exposure, name="--exposure")
    wanted = [s.strip() for s in args.scenes.split(",") if s.strip()] if args.scenes else builtin_names()
    if not wanted:
        raise UserError("--scenes: the list is empty; give built-in names (brdfkit scenes) or scene files")
    scenes = [load_scene(s) for s in wanted]  # every scene validated before any rendering
    ref_spp = REFERENCE_SPP if args.reference_spp is None else args.reference_spp
    if isinstance(ref_spp, bool) or ref_spp < 2:
        raise UserError(f"--reference-spp: expected an integer >= 2 (a variance needs two samples), got {ref_spp}")
    opts = SuiteOptions(reference_spp=ref_spp, ladder=QUICK_LADDER if args.quick else FULL_LADDER,
                        store=args.references or default_store(), exposure=exposure, progress=args.progress,
                        all_metrics=args.all_metrics)
    from brdfkit.progress import progress

    t0 = time.perf_counter()
    results = []
    with progress(total=len(scenes), desc="report", unit="scene", enabled=args.progress) as bar:
        for i, scene in enumerate(scenes):
            print(f"[{i + 1}/{len(scenes)}] {scene.name}", flush=True)
            bar.set_postfix_str(scene.name)
            results.append(run_scene(scene, opts))
            bar.update(1)
    index = write_report(results, args.out_root / name, env=environment(),
                         total_seconds=time.perf_counter() - t0)
    print(f"wrote {index.parent / 'report.md'}, {index.parent / 'metrics.csv'}")
    print(index.resolve())
    return 0
