"""``brdfkit scenes``: list the built-in scenes, or print one as TOML to copy and edit."""

from __future__ import annotations

import argparse
import sys

from .library import builtin_description, builtin_names, builtin_text


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", nargs="?", metavar="NAME",
                        help="print this built-in scene's TOML (omit to list them all)")


def run(args: argparse.Namespace) -> int:
    if args.name is None:
        names = builtin_names()
        width = max(map(len, names), default=0)
        for name in names:
            print(f"{name:<{width}}  {builtin_description(name)}")
        return 0
    sys.stdout.write(builtin_text(args.name))
    return 0
