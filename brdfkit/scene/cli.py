"""``brdfkit scenes``: list the built-in scenes, or print one as TOML to copy and edit."""

from __future__ import annotations

import argparse
import os
import sys

from .library import builtin_description, builtin_names, builtin_text


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", nargs="?", metavar="NAME",
                        help="print this built-in scene's TOML (omit to list them all)")


def run(args: argparse.Namespace) -> int:
    if args.name is None:
        names = builtin_names()
        width = max(map(len, names), default=0)
        text = "".join(f"{name:<{width}}  {builtin_description(name)}\n" for name in names)
    else:
        text = builtin_text(args.name)  # a UserError listing the names if there is no such scene
    _write(text)
    return 0


def _write(text: str) -> None:
    """Write to stdout; a reader that stops early (``brdfkit scenes | head``) is not an error."""
    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except BrokenPipeError:
        # Point stdout at /dev/null so the interpreter's final flush does not fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
