"""``brdfkit lecture NAME``: the lecture's demonstrations (see :data:`LECTURE_COMMANDS`)."""

from __future__ import annotations

import importlib

#: subcommand → (module, one-line help), dispatched by brdfkit.cli.add_subcommands like every command.
LECTURE_COMMANDS: dict[str, tuple[str, str]] = {
    "artefacts": ("brdfkit.cli.lecture_artefacts",
                  "render and measure the shading artefacts the lecture names; one figure each"),
}


def configure(parser) -> None:
    from brdfkit.cli import add_subcommands

    add_subcommands(parser, LECTURE_COMMANDS, dest="demo", required=True)


def run(args) -> int:
    return int(importlib.import_module(args._module).run(args) or 0)
