"""Benchmarks: a candidate and its peer timed side by side in one run.

Each benchmark is a command: a module with ``configure(parser)`` and ``run(args) -> int``; register
it with one line in :data:`BENCHMARKS` and ``brdfkit bench NAME`` runs it.  The benchmarks sit above the
command line (docs/DESIGN.md, "Layers"): they use its option helpers, and ``brdfkit bench`` is this
package's :func:`configure` and :func:`run`.
"""

from __future__ import annotations

import importlib

#: benchmark name → (module, one-line help)
BENCHMARKS: dict[str, tuple[str, str]] = {
    "plugins": ("brdfkit.bench.plugins", "path tracing with brdfkit plugin BSDFs vs Mitsuba's C++ built-ins"),
    "planner": ("brdfkit.bench.planner", "the planner's predictions against ablation, planned vs unplanned time"),
    "spectral": ("brdfkit.bench.spectral", "Mitsuba spectral vs RGB transport: time per render and cost at equal noise"),
    "renderer": ("brdfkit.bench.renderer", "local renderer vs Mitsuba's direct integrator on built-in scene 3"),
    "calibration": ("brdfkit.bench.calibration", "the verdict's false-positive rate on unbiased renders and "
                    "its detection of one bounce too few, per scene and spp"),
    "background": ("brdfkit.bench.background", "the report's timed renders, quiet vs with its niced background "
                   "work busy beside them"),
    "regression": ("brdfkit.bench.regression", "a regression check's false-failure rate on unbiased 2–64 spp "
                   "renders (local and numpy) and its detection of a 1 % bias"),
    "sweep": ("brdfkit.bench.sweep", "a 16-point sweep through Dask vs one plain process; layouts; N-machine estimate"),
    "explore": ("brdfkit.bench.explore", "brdfkit explore in headless Chromium: control change to updated view, "
                "median and p95 per view, against redrawing brdfkit plot's figure"),
}


def add_size_options(parser, *, size: int, spp: int, repeat: int) -> None:
    """The options every benchmark spells the same way: ``--size`` (image side), ``--spp``,
    ``--repeat`` (timed repetitions of each side), ``--json`` (the figures on stdout)."""
    from brdfkit.cli import add_json

    parser.add_argument("--size", default=str(size), help=f"image width and height in pixels (default {size})")
    parser.add_argument("--spp", default=str(spp), help=f"samples per pixel (default {spp})")
    parser.add_argument("--repeat", default=str(repeat), help=f"timed repetitions of each side (default {repeat})")
    add_json(parser)


def positive_ints(args, *names: str) -> dict[str, int]:
    """The named options as integers ≥ 1 (a UserError naming the option otherwise)."""
    from brdfkit.errors import UserError
    from brdfkit.params import parse_int

    out = {}
    for name in names:
        try:
            out[name] = parse_int(f"--{name.replace('_', '-')}", getattr(args, name), 1)
        except ValueError as err:
            raise UserError(str(err)) from None
    return out


def configure(parser) -> None:
    """``brdfkit bench NAME``: one subcommand per registered benchmark."""
    from brdfkit.cli import add_subcommands

    add_subcommands(parser, BENCHMARKS, dest="benchmark", required=True)


def run(args) -> int:
    return int(importlib.import_module(args._module).run(args) or 0)
