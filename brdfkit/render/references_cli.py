"""``brdfkit references [--check] [NAME ...]``: the built-in suite's committed references.

Without ``--check``, renders (and stores) every reference of the named built-in scenes (default:
all that have a global-illumination counterpart — not the NPR ones) that is missing or stale; with it, only lists each stored reference as current or STALE
(and why), exiting 1 when any is stale.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from brdfkit.errors import UserError


def configure(parser: argparse.ArgumentParser) -> None:
    from .references import REPO_STORE

    parser.add_argument("names", nargs="*", metavar="NAME", help="built-in scenes (default: all with a GI counterpart)")
    parser.add_argument("--check", action="store_true", help="only report current / stale / missing")
    parser.add_argument("--store", default=str(REPO_STORE), help="the reference store folder (default: %(default)s)")


def run(args: argparse.Namespace) -> int:
    from brdfkit.scene import builtin_names, load_scene, reference_names

    from .references import SUITE_SEEDS, check_store, suite_reference

    names = args.names or reference_names()
    unknown = [n for n in names if n not in builtin_names()]
    if unknown:
        raise UserError(f"{unknown[0]!r}: not a built-in scene; built-ins: {', '.join(builtin_names())}")
    npr = [n for n in names if n not in reference_names()]
    if npr:
        raise UserError(f"{npr[0]!r}: has no global-illumination counterpart (drawn non-photorealistically), so "
                        "no reference; built-ins with references: " + ", ".join(reference_names()))
    store = Path(args.store)
    if args.check:
        state = check_store(store)
        for sidecar, reasons in state.items():
            print(f"{'current' if not reasons else 'STALE'}  {sidecar}  {'; '.join(reasons)}")
        return 0 if not any(state.values()) else 1
    for name in names:
        for seed in SUITE_SEEDS:
            ref = suite_reference(load_scene(name), seed=seed, store=store)
            print(f"{ref.path.name}: {ref.meta['render_time_s']:.1f} s render, {ref.meta['passes']} passes",
                  flush=True)
    return 0
