"""``brdfkit plot``: BRDF lobes, slices, a lit sphere and albedo, for one model or several.

Examples:

    brdfkit plot blinn-phong --exponent 50 --compare ggx:alpha=0.2 --out lobes.png
    brdfkit plot ggx --alpha 0.05 --compare ggx:alpha=0.2 --compare ggx:alpha=0.5 --out sweep.png
    brdfkit plot phong exponent=20 form=classic --kind all --radius log --out phong.pdf
    brdfkit plot lambert --albedo 0.8,0.5,0.2 --kind albedo --channel R --out albedo.svg

The model's parameters are given as options (``--exponent 50``), as
``key=value`` words after the name, or in the name itself
(``ggx:alpha=0.2``); ``--compare`` takes the last form and may be repeated.
A parameter that is a table is given by dotted keys (``fresnel.type=schlick``)
or as a list of pairs (``--fresnel type=schlick,f0=0.04``).

Like with like (--inherit shared, the default):
{rule}

Directions: the polar and 3-D plots fix the viewer v at --theta-view and draw f over the light
direction l; the lit sphere's light is at --theta-light from the view axis.  --theta-in, the older
name of --theta-view, still works and says so.

Radius (polar, lobe3d): auto is linear while the curves' peaks are within {log_ratio:g}x of each
other, log up to {norm_ratio:g}x, normalised (each curve over its own peak, peaks in the legend)
beyond.  A log radius goes down to f_floor = 10^-{decades:g} x the peak, the θh/θd slice's colours
to 10^-{slice_decades:g} x the peak; the slice masks what lies below f_floor (grey) or below the
horizon (white).  The lit sphere's --exposure auto maps the brightest pixel to 1.
"""

from __future__ import annotations

import argparse
import sys
import textwrap

from brdfkit.params import parse_float
from brdfkit.errors import UserError, quote
from brdfkit.plot import data as D
from brdfkit.plot import spec as S

#: The plot options; a model parameter of the same name can only be given as key=value.
_OWN_OPTIONS = {"kind", "theta_in", "theta_view", "theta_light", "phi_light", "phi_d", "radius", "log", "cos", "channel", "exposure",
                "out", "dpi", "compare", "inherit", "model", "params"}

#: Default angles of the fixed directions (plot/data.py, shared with brdfkit explore).
from brdfkit.plot.data import PHI_D_DEG, PHI_LIGHT_DEG, THETA_LIGHT_DEG, THETA_VIEW_DEG  # noqa: E402

_PARAM_PREFIX = "param_"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    rule = (S.INHERIT_RULE + " In the first example the GGX lobe is drawn with kd=0.5 and Fresnel "
            "schlick(f0=0.3), from Blinn-Phong's defaults kd=0.5, ks=0.3. Every parameter is printed on the "
            "plot: what the models share in the title, what differs in the legend.")
    parser.epilog = __doc__.split("\n\n", 1)[1].format(
        rule=textwrap.fill(rule, 96), log_ratio=D.AUTO_LOG_RATIO, norm_ratio=D.AUTO_NORMALISED_RATIO,
        decades=D.LOG_DECADES, slice_decades=D.SLICE_LOG_DECADES)
    parser.add_argument("model", metavar="MODEL",
                        help=f"model name or alias ({', '.join(S.known_names())}), optionally "
                             f"MODEL:key=value,...")
    parser.add_argument("params", nargs="*", metavar="key=value", help="parameters of MODEL")
    parser.add_argument("--compare", action="append", default=[], metavar="MODEL[:key=value,...]",
                        help="another model to overlay (repeatable), e.g. ggx:alpha=0.2; it takes "
                             "MODEL's parameters as --inherit says; fit:STAND-IN (e.g. fit:blinn-phong) is "
                             "that stand-in fitted to MODEL (brdfkit fit)")
    parser.add_argument("--inherit", default="shared", choices=("shared", "none"),
                        help="shared (default): a --compare model takes what it does not set from MODEL "
                             "(all of it for the same model, else the diffuse and specular weights; see "
                             "below); none: its own defaults")
    parser.add_argument("--kind", default="polar", choices=("polar", "lobe3d", "slice", "sphere", "albedo", "all"),
                        help="which plot (default: polar)")
    parser.add_argument("--theta-view", type=str, default=None, metavar="DEG",
                        help=f"polar, lobe3d: angle of the fixed view direction v from the normal, degrees "
                             f"in [0, {D.MAX_THETA_DEG:g}] (default {THETA_VIEW_DEG:g}); f is drawn over l")
    parser.add_argument("--theta-in", type=str, default=None, metavar="DEG",
                        help="deprecated: the older name of --theta-view (it sets the view direction)")
    parser.add_argument("--theta-light", type=str, default=None, metavar="DEG",
                        help=f"sphere: angle of the light from the view axis, degrees in [0, 180] "
                             f"(default {THETA_LIGHT_DEG:g})")
    parser.add_argument("--phi-light", type=str, default=None, metavar="DEG",
                        help=f"sphere: the light's angle about the view axis, degrees in [-360, 360], counter-"
                             f"clockwise from image right (default {PHI_LIGHT_DEG:g}: upper left)")
    parser.add_argument("--phi-d", type=str, default=None, metavar="DEG",
                        help=f"slice: the difference angle φd of the θh/θd slice, degrees in [0, 360] "
                             f"(default {PHI_D_DEG:g}, Burley's)")
    parser.add_argument("--radius", default="auto", metavar="SCALE",
                        help=f"polar, lobe3d: {', '.join(D.RADII)} (default auto: linear, or log or "
                             f"normalised when the peaks differ by more than {D.AUTO_LOG_RATIO:g}x; see below)")
    parser.add_argument("--log", action="store_true", help="the same as --radius log")
    parser.add_argument("--cos", action="store_true", help="plot f·cosθ_l instead of f (polar, lobe3d)")
    parser.add_argument("--channel", default="luminance", metavar="CH",
                        help=f"{', '.join(D.CHANNELS)} (default luminance, Rec.709 weights)")
    parser.add_argument("--exposure", type=str, default="auto", metavar="STOPS",
                        help="exposure of the lit sphere in stops, or auto (default: the brightest pixel "
                             "at 1, so nothing clips); the plot states it and the share of clipped pixels")
    parser.add_argument("--dpi", default=None, metavar="N",
                        help=f"PNG resolution, dots per inch in [{D.MIN_DPI}, {D.MAX_DPI}] (default {D.PNG_DPI}); "
                             f"SVG and PDF are vector")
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
        raise UserError(f"MODEL: expected a model name, got {quote(args.model)}")
    params = S.parse_pairs(inline + list(args.params), where=f"MODEL {name}")
    for dest, value in vars(args).items():
        if not dest.startswith(_PARAM_PREFIX) or value is None:
            continue
        key = dest[len(_PARAM_PREFIX):]
        option = f"--{key.replace('_', '-')}"
        if key in params:
            raise UserError(f"{option}: parameter {quote(key)} of {name} given twice (also as {key}=...)")
        if not value.strip():
            raise UserError(f"{option}: expected a value, got {quote(value)}")
        params[key] = S.parse_option_value(value, where=option)
    return S.build_model(name, params, where="MODEL", param_where=name)


def _number(option: str, text: str, lo: float, hi: float) -> float:
    try:
        return parse_float(option, text, lo, hi)
    except ValueError as err:
        raise UserError(str(err)) from None


def _theta_view(args: argparse.Namespace) -> float:
    """--theta-view, or its deprecated older name --theta-in (with a one-line note); not both."""
    if args.theta_in is not None:
        if args.theta_view is not None:
            raise UserError("--theta-in: deprecated name of --theta-view; give only --theta-view")
        value = _number("--theta-in", args.theta_in, 0.0, D.MAX_THETA_DEG)
        print("brdfkit plot: note: --theta-in is deprecated: it sets the view direction; use --theta-view",
              file=sys.stderr)
        return value
    if args.theta_view is None:
        return THETA_VIEW_DEG
    return _number("--theta-view", args.theta_view, 0.0, D.MAX_THETA_DEG)


def _exposure(text: str):
    """--exposure: ``auto`` or a number of stops in the display transform's range."""
    if text.strip().lower() == "auto":
        return "auto"
    from brdfkit.display import check_exposure  # the display transform's own range

    try:
        return check_exposure(text, name="--exposure")
    except UserError:
        raise UserError(f"--exposure={quote(text)}: expected auto or a number of stops (e.g. 0, -1.5, 2)") from None


def run(args: argparse.Namespace) -> int:
    from brdfkit.plot import figures as F  # matplotlib only when plotting

    # Every check up front: nothing is computed or written for a bad call.
    out = F.check_out_path(args.out or f"plot-{args.kind}.png", name="-o/--out")
    theta_view = _theta_view(args)
    theta_light = (THETA_LIGHT_DEG if args.theta_light is None
                   else _number("--theta-light", args.theta_light, 0.0, 180.0))
    phi_light = PHI_LIGHT_DEG if args.phi_light is None else _number("--phi-light", args.phi_light, -360.0, 360.0)
    phi_d = PHI_D_DEG if args.phi_d is None else _number("--phi-d", args.phi_d, 0.0, 360.0)
    radius = D.check_radius(args.radius, name="--radius")
    if args.log and radius not in ("auto", "log"):
        raise UserError(f"--log: the same as --radius log, but --radius is {quote(args.radius)}; give one of the two")
    radius = "log" if args.log else radius
    exposure = _exposure(args.exposure)
    dpi = D.PNG_DPI if args.dpi is None else _number("--dpi", args.dpi, D.MIN_DPI, D.MAX_DPI)
    channel = D.check_channel(args.channel, name="--channel")
    primary = _primary_model(args)
    like = primary if args.inherit == "shared" else None
    models = [primary] + [S.parse_compare(text, first=primary, like=like) for text in args.compare]

    fig = F.plot(models, args.kind, theta_view_deg=theta_view, radius=radius, cos=args.cos, channel=channel,
                 exposure=exposure, theta_light_deg=theta_light, light_phi_deg=phi_light, phi_d_deg=phi_d)
    F.save_figure(fig, out, dpi=dpi)
    print(out)
    return 0
