"""``brdfkit plot``: BRDF lobes, slices, a lit sphere and albedo, for one model or several.

Examples:

    brdfkit plot blinn-phong --exponent 50 --compare ggx:alpha=0.2 --out lobes.png
    brdfkit plot phong exponent=20 form=classic --kind all --log --out phong.pdf
    brdfkit plot lambert --albedo 0.8,0.5,0.2 --kind albedo --channel R --out albedo.svg

The model's parameters are given as options (``--exponent 50``), as
``key=value`` words after the name, or in the name itself
(``ggx:alpha=0.2``); ``--compare`` takes the last form and may be repeated.
A parameter that is a table is given by dotted keys (``fresnel.type=schlick``)
or as a list of pairs (``--fresnel type=schlick,f0=0.04``).
"""

from __future__ import annotations

import argparse

from ..params import parse_float
from ..errors import UserError
from . import data as D
from . import spec as S

#: The plot options; a model parameter of the same name can only be given as key=value.
_OWN_OPTIONS = {"kind", "theta_in", "log", "cos", "channel", "exposure", "out", "compare",
                "model", "params"}

_PARAM_PREFIX = "param_"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = __doc__.split("\n\n", 1)[1]
    parser.add_argument("model", metavar="MODEL",
                        help=f"model name or alias ({', '.join(S.known_names())}), optionally "
                             f"MODEL:key=value,...")
    parser.add_argument("params", nargs="*", metavar="key=value", help="parameters of MODEL")
    parser.add_argument("--compare", action="append", default=[], metavar="MODEL[:key=value,...]",
                        help="another model to overlay (repeatable), e.g. ggx:alpha=0.2")
    parser.add_argument("--kind", default="polar", choices=("polar", "lobe3d", "slice", "sphere", "albedo", "all"),
                        help="which plot (default: polar)")
    parser.add_argument("--theta-in", type=str, default="45", metavar="DEG",
                        help=f"angle of the fixed direction v from the normal, degrees in [0, {D.MAX_THETA_DEG:g}] "
                             f"(default 45)")
    parser.add_argument("--log", action="store_true", help="logarithmic radius (polar, lobe3d)")
    parser.add_argument("--cos", action="store_true", help="plot f·cosθ_l instead of f (polar, lobe3d)")
    parser.add_argument("--channel", default="luminance", metavar="CH",
                        help=f"{', '.join(D.CHANNELS)} (default luminance, Rec.709 weights)")
    parser.add_argument("--exposure", type=str, default="0", metavar="STOPS",
                        help="exposure of the lit sphere, in stops (default 0)")
    parser.add_argument("-o", "--out", default=None, metavar="FILE",
                        help="output file; .png, .svg or .pdf (default plot-KIND.png)")
    group = parser.add_argument_group("model parameters (each applies to MODEL only)")
    for name, models in S.model_parameters().items():
        if name in _OWN_OPTIONS:
            continue
        group.add_argument(f"--{name.replace('_', '-')}", dest=_PARAM_PREFIX + name, default=None,
                           metavar="VALUE", help=f"of {', '.join(models)}")


def _primary_model(args: argparse.Namespace):
    """MODEL with its parameters from the name, the key=value words and the options, merged."""
    name, inline = S.split_spec(args.model)
    if not name:
        raise UserError(f"MODEL: expected a model name, got {args.model!r}")
    params = S.parse_pairs(inline + list(args.params), where=f"MODEL {name}")
    for dest, value in vars(args).items():
        if not dest.startswith(_PARAM_PREFIX) or value is None:
            continue
        key = dest[len(_PARAM_PREFIX):]
        option = f"--{key.replace('_', '-')}"
        if key in params:
            raise UserError(f"{option}: parameter {key!r} of {name} given twice (also as {key}=...)")
        if not value.strip():
            raise UserError(f"{option}: expected a value, got {value!r}")
        params[key] = S.parse_option_value(value, where=option)
    return S.build_model(name, params, where="MODEL", param_where=name)


def _number(option: str, text: str, lo: float, hi: float) -> float:
    try:
        return parse_float(option, text, lo, hi)
    except ValueError as err:
        raise UserError(str(err)) from None


def run(args: argparse.Namespace) -> int:
    from . import figures as F  # matplotlib only when plotting

    # Every check up front: nothing is computed or written for a bad call.
    out = F.check_out_path(args.out or f"plot-{args.kind}.png", name="-o/--out")
    theta_in = _number("--theta-in", args.theta_in, 0.0, D.MAX_THETA_DEG)
    exposure = 0.0
    if args.kind in ("sphere", "all"):
        from ..display import check_exposure  # the display transform's own range

        exposure = check_exposure(args.exposure, name="--exposure")
    channel = D.check_channel(args.channel, name="--channel")
    models = [_primary_model(args)] + [S.parse_spec(text, where="--compare") for text in args.compare]

    fig = F.plot(models, args.kind, theta_in_deg=theta_in, log=args.log, cos=args.cos, channel=channel,
                 exposure=exposure)
    F.save_figure(fig, out)
    print(out)
    return 0
