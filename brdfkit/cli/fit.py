"""``brdfkit fit``: the best parameters of a stand-in model for a truth material (docs/fit.md).

Examples:

    brdfkit fit blinn-phong --to ggx:alpha=0.3,kd=0.2
    brdfkit fit phong:form=classic --to ggx:alpha=0.3,kd=0.2 --json
    brdfkit fit blinn-phong:kd=0.2,ks=0.8 --to ggx:roughness=0.3,kd=0.2,fresnel.type=one --space image
    brdfkit fit blinn-phong --to ggx --table alpha=0.05:1:20 -o reports/fit/bp-ggx

Parameters named in MODEL are held fixed; the others are fitted.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from brdfkit.errors import UserError
from brdfkit.fit.api import SPACES, FitResult
from brdfkit.fit.models import STAND_INS


def configure(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = __doc__.split("\n\n", 1)[1]
    parser.add_argument("model", metavar="MODEL", help=f"the stand-in: {', '.join(STAND_INS)} (MODEL:key=value "
                                                       "fixes a parameter)")
    parser.add_argument("--to", required=True, metavar="SPEC", help="the truth, e.g. ggx:alpha=0.3,kd=0.2")
    parser.add_argument("--space", default="brdf", choices=SPACES,
                        help="brdf (default): f·cos over the hemisphere; image: a scene's local render")
    parser.add_argument("--scene", default=None, metavar="FILE",
                        help="image space: the scene (every material replaced; default sphere-point)")
    parser.add_argument("--metric", default="mse", metavar="NAME",
                        help="image space: the error the search minimises: mse (default) or a compare metric")
    parser.add_argument("--spp", default=None, metavar="N", help="image space: samples per pixel (default 4)")
    parser.add_argument("--views", default=None, metavar="DEG,...",
                        help="brdf space: view angles in degrees, weighted equally (default: a lit sphere's "
                             "pixels, Gauss-Legendre in cosθv weighted by cosθv)")
    parser.add_argument("--lights", default="front", choices=("front", "all"),
                        help="brdf space: the light directions that count: front (default), on the camera's "
                             "side of the surface (l·v > 0); all, the whole hemisphere (backlit rims too)")
    parser.add_argument("--table", default=None, metavar="KEY=FIRST:LAST:COUNT",
                        help="a conversion table: one fit per value of the truth's KEY (CSV and PNG)")
    parser.add_argument("-o", "--out", default=None, metavar="DIR",
                        help="--table: the folder for table.csv and table.png (default reports/fit/NAME)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON on stdout")


def _options(args) -> dict:
    from brdfkit.params import parse_int

    opts: dict = {"space": args.space}
    if args.space == "image":
        if args.views is not None or args.lights != "front":
            raise UserError("--views, --lights: only for --space brdf")
        opts.update(scene=args.scene, metric=args.metric)
        if args.spp is not None:
            try:
                opts["spp"] = parse_int("--spp", args.spp, 1, 4096)
            except ValueError as err:
                raise UserError(str(err)) from None
    else:
        for name in ("scene", "spp"):
            if getattr(args, name) is not None:
                raise UserError(f"--{name}: only for --space image")
        if args.metric != "mse":
            raise UserError("--metric: only for --space image")
        opts["lights"] = args.lights
        if args.views is not None:
            from brdfkit.brdf.text import parse_value

            views = parse_value(args.views)
            opts["views"] = views if isinstance(views, list) else [views]
    return opts


def _fmt(values: dict | None) -> str:
    if values is None:
        return "none"

    def one(v):
        if isinstance(v, list):
            return "(" + ", ".join(f"{c:.4g}" for c in v) + ")"
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    return ", ".join(f"{k} {one(v)}" for k, v in values.items())


def _print(r: FitResult) -> None:
    print(f"{r.model} fitted to {r.truth.get('distribution', r.truth['model'])} ({r.space} space): {_fmt(r.fitted)}")
    print(f"  residual {r.residual:.4g} (relative RMS)" + (f", {r.extra['metric']} {r.extra['score']:.4g}"
                                                          if "score" in r.extra else ""))
    if r.folk_values is None:
        print("  folk rule: none applies")
    else:
        print(f"  folk rule: {_fmt(r.folk_values)}, residual {r.folk_residual:.4g}")
    if "note" in r.extra:
        print(f"  note: {r.extra['note']}")
    print(f"  {r.evaluations} evaluations" + (f", {r.renders} renders" if r.renders else "") + f", {r.seconds:.2f} s")


def run(args) -> int:
    from brdfkit.cli import print_json
    from brdfkit.io import check_output_dir, safe_stem
    from brdfkit.fit.api import fit

    opts = _options(args)
    if args.table is None:
        if args.out is not None:
            raise UserError("-o/--out: only with --table (a single fit prints its result)")
        r = fit(args.model, to=args.to, **opts)
        print_json(r.to_json()) if args.json else _print(r)
        return 0
    from brdfkit.fit.table import conversion_table, parse_table, rows, write_table

    key, _values = parse_table(args.table)
    name = safe_stem(f"{args.model}-to-{args.to}-{key}", fallback="fit")
    folder = Path(args.out) if args.out else Path("reports") / "fit" / name
    check_output_dir(folder, name="-o/--out")
    if folder.exists() and not folder.is_dir():
        raise UserError(f"-o/--out {folder}: is a file; give a folder")
    key, values, fits = conversion_table(args.model, args.to, args.table, **opts)
    table = rows(args.model, key, values, fits)
    paths = write_table(table, folder, model=args.model, truth=args.to, key=key)
    if args.json:
        print_json({"rows": table, "files": [str(p) for p in paths]})
    else:
        for row in table:
            print("  ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items() if v != ""))
        print(f"wrote {paths[0]} and {paths[1]}")
    return 0
