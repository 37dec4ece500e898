"""``brdfkit lecture artefacts [-o DIR] [--only NAME,...] [--spp N] [--json]``.

Renders and measures each shading artefact of :mod:`brdfkit.lecture.artefacts`, writes its figure as
``DIR/<name>.png`` and all numbers, explanations and commands to ``DIR/artefacts.json``, and prints
one line per artefact: its name and the sentence that explains it, with the measured numbers in it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from brdfkit.errors import UserError, did_you_mean, quote

#: Where the figures go without -o.
DEFAULT_DIR = Path("reports") / "lecture"


def configure(parser: argparse.ArgumentParser) -> None:
    from brdfkit.cli import add_json, add_out

    from brdfkit.lecture.artefacts import ARTEFACTS, DEFAULT_SPP

    add_out(parser, f"the folder for the figures and artefacts.json (default {DEFAULT_DIR})", metavar="DIR")
    parser.add_argument("--only", default=None, help=f"comma-separated artefacts (default all: {', '.join(ARTEFACTS)})")
    parser.add_argument("--spp", default=None, help=f"samples per pixel of every render (default {DEFAULT_SPP})")
    add_json(parser)


def run(args: argparse.Namespace) -> int:
    from brdfkit.cli import print_json
    from brdfkit.io import check_output_folder, make_dirs, write_text
    from brdfkit.params import parse_int
    from brdfkit.plot.figures import save_figure

    from brdfkit.lecture.artefacts import ARTEFACTS, render_artefacts

    names = list(ARTEFACTS)
    if args.only is not None:
        names = [n.strip() for n in args.only.split(",") if n.strip()]
        if not names:
            raise UserError(f"--only: the list is empty; expected names among {', '.join(ARTEFACTS)}")
        for n in names:
            if n not in ARTEFACTS:
                raise UserError(f"--only: {quote(n)} is not an artefact; expected one of {', '.join(ARTEFACTS)}"
                                f"{did_you_mean(n, ARTEFACTS)}")
    options = {}
    if args.spp is not None:
        try:
            options["spp"] = parse_int("--spp", args.spp, 1, 4096)
        except ValueError as err:
            raise UserError(str(err)) from None
    out = Path(args.out) if args.out is not None else DEFAULT_DIR
    check_output_folder(out)
    make_dirs(out)
    results = render_artefacts(names, **options)
    summary = []
    for a in results:
        png = save_figure(a.figure, out / f"{a.name}.png")
        summary.append({**a.summary(), "figure": png.name})
    write_text(out / "artefacts.json", json.dumps(summary, indent=2, ensure_ascii=False) + "\n")
    if args.json:
        print_json(summary)
        return 0
    for s in summary:
        print(f"{s['name']}: {s['explanation']}")
    print(f"wrote {len(summary)} figures and {out / 'artefacts.json'}")
    return 0
