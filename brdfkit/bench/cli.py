"""``brdfkit bench NAME``: run one registered benchmark (see :data:`brdfkit.bench.BENCHMARKS`)."""

from __future__ import annotations

import importlib

from . import BENCHMARKS


def configure(parser) -> None:
    sub = parser.add_subparsers(dest="benchmark", metavar="BENCHMARK", required=True)
    for name, (module, help_) in BENCHMARKS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        importlib.import_module(module).configure(p)
        p.set_defaults(_bench_module=module)


def run(args) -> int:
    return int(importlib.import_module(args._bench_module).run(args) or 0)
