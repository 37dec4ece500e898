"""brdfkit: how far local shading is from physically based light transport, and what accuracy costs.

The ``brdfkit`` command.
Each subcommand lives in the module of the stage it belongs to, which
exposes ``configure(parser)`` and ``run(args) -> int``.  A :class:`UserError`
(bad input) is printed as one line on stderr with exit status 2, no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import UserError

#: subcommand → (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "info": ("brdfkit.backend_cli", "print the Mitsuba variant, the libLLVM in use and why"),
    "validate": ("brdfkit.validate", "run the BRDF checks (quick form) and print/write the table"),
    "scenes": ("brdfkit.scene.cli", "list the built-in scenes, or print one as TOML"),
    "render": ("brdfkit.render.cli", "render a scene with the local renderer or Mitsuba"),
    "compare": ("brdfkit.compare.cli", "compare a test image with a reference: metrics and error maps"),
    "plot": ("brdfkit.plot.cli", "plot BRDF lobes, slices and albedo"),
    "report": ("brdfkit.report.cli", "run the default suite and write the accuracy report"),
    "references": ("brdfkit.render.references_cli", "render or check the built-in suite's committed references"),
    "bench": ("brdfkit.bench.cli", "run a benchmark (candidate and peer timed side by side)"),
}


def add_subcommands(parser: argparse.ArgumentParser, commands: dict[str, tuple[str, str]], *, dest: str,
                    required: bool = False) -> None:
    """One subcommand per entry of ``commands`` (name → (module, help)); each module's
    ``configure(parser)`` adds its options and ``run(args)`` is found again as ``args._module``.
    The one dispatcher: ``brdfkit COMMAND`` and ``brdfkit bench NAME`` both use it."""
    sub = parser.add_subparsers(dest=dest, metavar=dest.upper(), required=required)
    for name, (module, help_) in commands.items():
        p = sub.add_parser(name, help=help_, description=help_)
        importlib.import_module(module).configure(p)
        p.set_defaults(_module=module)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="brdfkit", description=__doc__.splitlines()[0])
    add_subcommands(parser, COMMANDS, dest="command")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        return int(importlib.import_module(args._module).run(args) or 0)
    except UserError as err:
        print(f"brdfkit {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"brdfkit {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
