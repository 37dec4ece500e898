"""``brdfkit scenes``: list the built-in scenes, or print one as TOML to copy and edit."""

from __future__ import annotations

import argparse
import sys

from brdfkit.cli import add_json, print_json

from brdfkit.scene.library import builtin_description, builtin_names, builtin_text


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", nargs="?", metavar="NAME",
                        help="print this built-in scene's TOML (omit to list them all)")
    add_json(parser)


def run(args: argparse.Namespace) -> int:
    if args.name is None:
        names = builtin_names()
        if args.json:
            print_json([{"name": n, "description": builtin_description(n)} for n in names])
            return 0
        width = max(map(len, names), default=0)
        text = "".join(f"{name:<{width}}  {builtin_description(name)}\n" for name in names)
    else:
        text = builtin_text(args.name)  # a UserError listing the names if there is no such scene
        if args.json:
            from brdfkit.scene import load_scene, scene_to_dict

            print_json(scene_to_dict(load_scene(args.name)))
            return 0
    sys.stdout.write(text)
    sys.stdout.flush()
    return 0
