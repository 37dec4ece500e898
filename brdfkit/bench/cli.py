"""``brdfkit bench NAME``: run one registered benchmark (see :data:`brdfkit.bench.BENCHMARKS`)."""

from __future__ import annotations

import importlib

from . import BENCHMARKS


def configure(parser) -> None:
    from brdfkit.cli import add_subcommands

    add_subcommands(parser, BENCHMARKS, dest="benchmark", required=True)


def run(args) -> int:
    return int(importlib.import_module(args._module).run(args) or 0)
