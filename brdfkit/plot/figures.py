"""BRDF plots as matplotlib figures, for one model or several overlaid with a legend.

Each function takes the models first, then options, draws into a new
:class:`~matplotlib.figure.Figure` (or into ``fig``, a figure or sub-figure
given by the caller, e.g. the report) and returns it.  Figures are built with
the Agg canvas and never through pyplot, so nothing needs a display and no
global figure state is touched.  :func:`save_figure` writes PNG, SVG or PDF
atomically.

The data come from :mod:`brdfkit.plot.data`; see there for the geometry
(``v`` fixed at −θ_in in the x–z plane, the lobe is over ``l``).
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure, SubFigure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from ..brdf import BRDF
from ..errors import UserError
from ..io import atomic_write
from . import data as D

#: Output formats, by the extension of the file name.
FORMATS: tuple[str, ...] = (".png", ".svg", ".pdf")

#: Decades shown below the largest value on a log scale: a floor is needed since log(0) = −∞,
#: and four decades show a Phong lobe's tail without letting round-off noise fill the plot.
LOG_DECADES: float = 4.0

#: Log floor for a model that is 0 everywhere (black): any positive number keeps the log axis valid.
BLACK_LOG_FLOOR: float = 1e-300

#: Room above the largest value, as a factor of it: linear radius, and log radius (half a tick
#: label's worth more, so the curve's tip is not on the frame).
HEADROOM, LOG_HEADROOM = 1.1, 1.65

#: Raster resolution for PNG output, dots per inch.
PNG_DPI: int = 150

#: Characters per line of a model's label in a legend or a panel title.
LABEL_WIDTH: int = 64

#: Characters of a medium-size title per inch of figure width (DejaVu Sans at 10 pt, with margins).
TITLE_CHARS_PER_INCH: float = 10.0

#: Polygon grid of the 3-D lobe surface: fine enough for exponent-100 lobes, light enough for SVG/PDF.
LOBE_N_THETA, LOBE_N_PHI = 31, 61


# --- labels ---------------------------------------------------------------------------------------

def _fmt(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float | int):
        return f"{value:g}"
    if isinstance(value, list | tuple):
        if value and all(x == value[0] for x in value):
            return _fmt(value[0])
        return "(" + ", ".join(_fmt(x) for x in value) + ")"
    if isinstance(value, dict):
        # A typed table (a Fresnel spec) reads as a call: schlick(f0=0.04).
        head = str(value["type"]) if "type" in value else ""
        return head + "(" + ", ".join(f"{k}={_fmt(v)}" for k, v in value.items() if k != "type") + ")"
    return str(value)


def model_label(model: BRDF, *, width: int | None = None) -> str:
    """The model's name and its parameters, e.g. ``blinn-phong (kd=0.5, exponent=50)``;
    wrapped to lines of ``width`` characters if given (legends, panel titles)."""
    params = ", ".join(f"{k}={_fmt(v)}" for k, v in model.params().items())
    label = f"{model.model} ({params})" if params else model.model
    return "\n".join(textwrap.wrap(label, width, subsequent_indent="  ")) if width else label


def _channel_label(channel: str) -> str:
    return "luminance (Rec.709)" if channel == "luminance" else f"channel {channel}"


def _colors(n: int) -> list[str]:
    return [f"C{i % 10}" for i in range(n)]


def _new_figure(fig: Figure | SubFigure | None, size: tuple[float, float]) -> Figure | SubFigure:
    if fig is not None:
        return fig
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _title(fig: Figure | SubFigure, what: str, models: list[BRDF]) -> None:
    """A figure title naming the plot and, for a single model, the model and its parameters."""
    width = max(30, int(fig.bbox.width / fig.dpi * TITLE_CHARS_PER_INCH))  # wrap to the figure's width
    fig.suptitle(what if len(models) > 1 else f"{what}\n{model_label(models[0], width=width)}", fontsize="medium")


def _legend(fig: Figure | SubFigure, models: list[BRDF], handles=None) -> None:
    if len(models) < 2:
        return
    if handles is None:
        handles = [Line2D([], [], color=c) for c in _colors(len(models))]
    fig.legend(handles, [model_label(m, width=LABEL_WIDTH) for m in models], loc="outside lower center",
               fontsize="small")


def _log_floor(peak: float) -> float:
    """The smallest value a log scale shows: :data:`LOG_DECADES` below the peak."""
    return peak * 10.0 ** (-LOG_DECADES) if peak > 0 else BLACK_LOG_FLOOR


# --- polar in-plane slice -------------------------------------------------------------------------

def polar_slice(models, *, theta_in_deg: float = 45.0, log: bool = False, cos: bool = False,
                channel: str = "luminance", fig: Figure | SubFigure | None = None) -> Figure | SubFigure:
    """The in-plane slice of each model as a polar curve: radius f(l, v) in 1/sr (× cosθ_l with
    ``cos``) against the signed angle of ``l``, for the viewer at θ_in (drawn dashed)."""
    models, channel = D.as_models(models), D.check_channel(channel)
    fig = _new_figure(fig, (7.0, 4.6))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)  # +x (positive angles) to the right
    ax.set_thetamin(-90.0)
    ax.set_thetamax(90.0)
    slices = [D.polar_slice_data(m, theta_in_deg=theta_in_deg, cos=cos, channel=channel) for m in models]
    peak = max(float(np.max(s.values)) for s in slices)
    for s, m, c in zip(slices, models, _colors(len(models))):
        values = s.values
        if log:  # log(0) is −∞: leave zeros (below the horizon) out of the curve
            values = np.where(values > 0, values, np.nan)
        ax.plot(s.theta, values, color=c, label=model_label(m))
    top = HEADROOM * peak if peak > 0 else 1.0
    if log:
        ax.set_rscale("log")
        bottom = _log_floor(peak)
        ax.set_rlim(bottom, top * LOG_HEADROOM / HEADROOM)
    else:
        bottom = 0.0
        ax.set_rlim(0.0, top)
    theta_v = -math.radians(theta_in_deg)
    ax.plot([theta_v, theta_v], [bottom, top], color="0.4", ls="--", lw=1.0)
    ax.annotate("v", (theta_v, top), color="0.3", ha="center", va="bottom")
    quantity = "f·cos θ_l" if cos else "f"
    _title(fig, f"In-plane slice, v at θ = {theta_in_deg:g}°; angle: l from the normal (deg)\n"
                f"radius: {quantity} (1/sr), {'log' if log else 'linear'} scale, {_channel_label(channel)}",
           models)
    _legend(fig, models)
    return fig


# --- 3-D lobe -------------------------------------------------------------------------------------

def lobe_radius(radius: np.ndarray, *, log: bool, peak: float) -> np.ndarray:
    """The drawn radius: r itself, or with ``log`` the decades above the floor (≥ 0)."""
    if not log:
        return radius
    floor = _log_floor(peak)
    return np.log10(np.maximum(radius, floor) / floor)


def lobe_3d(models, *, theta_in_deg: float = 45.0, log: bool = False, cos: bool = False,
            channel: str = "luminance", fig: Figure | SubFigure | None = None) -> Figure | SubFigure:
    """The surface r(ω)·ω with r(ω) = f(l=ω, v) in 1/sr (× cosθ_l with ``cos``; with ``log`` the
    radius is log10(r / floor), the decades above a floor :data:`LOG_DECADES` below the peak)."""
    models, channel = D.as_models(models), D.check_channel(channel)
    fig = _new_figure(fig, (7.0, 6.0))
    ax = fig.add_subplot(projection="3d")
    lobes = [D.lobe_3d_data(m, theta_in_deg=theta_in_deg, cos=cos, channel=channel,
                            n_theta=LOBE_N_THETA, n_phi=LOBE_N_PHI) for m in models]
    peak = max(float(np.max(lb.radius)) for lb in lobes)
    extent = 0.0
    for lb, c in zip(lobes, _colors(len(models))):
        p = lb.points(lobe_radius(lb.radius, log=log, peak=peak))
        extent = max(extent, float(np.max(np.abs(p))))
        ax.plot_surface(p[..., 0], p[..., 1], p[..., 2], color=c, alpha=0.45 if len(models) > 1 else 0.8,
                        linewidth=0.2, edgecolor=c, shade=True)
    extent = extent or 1.0
    v = lobes[0].v * extent
    ax.plot([0.0, v[0]], [0.0, v[1]], [0.0, v[2]], color="0.3", ls="--", lw=1.0)
    ax.text(v[0], v[1], v[2], "v", color="0.3")
    ax.plot([0.0, 0.0], [0.0, 0.0], [0.0, extent], color="0.6", lw=0.8)
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_zlim(0.0, extent)
    ax.set_box_aspect((2.0, 2.0, 1.0))
    quantity = "f·cos θ_l" if cos else "f"
    unit = f"log10({quantity} / floor)" if log else f"{quantity} (1/sr)"
    ax.set_xlabel(f"x, {unit}", fontsize="small")
    ax.set_ylabel(f"y, {unit}", fontsize="small")
    ax.set_zlabel(f"z (normal), {unit}", fontsize="small")
    ax.view_init(elev=20.0, azim=-60.0)
    _title(fig, f"3-D lobe r(ω) = {quantity}(l=ω, v), v at θ = {theta_in_deg:g}°, {_channel_label(channel)}",
           models)
    _legend(fig, models, [Line2D([], [], color=c, lw=6, alpha=0.6) for c in _colors(len(models))])
    return fig


# --- θh/θd slice ----------------------------------------------------------------------------------

def half_diff_slice(models, *, phi_d_deg: float = 90.0, channel: str = "luminance",
                    fig: Figure | SubFigure | None = None) -> Figure | SubFigure:
    """Burley's θh/θd image of f (1/sr) for each model side by side, one shared log colour scale."""
    models, channel = D.as_models(models), D.check_channel(channel)
    fig = _new_figure(fig, (3.6 * len(models) + 1.2, 4.2))
    slices = [D.half_diff_slice_data(m, phi_d_deg=phi_d_deg, channel=channel) for m in models]
    peak = max(float(np.max(s.values)) for s in slices)
    norm = LogNorm(vmin=_log_floor(peak), vmax=peak if peak > 0 else 1.0, clip=True)
    axes = fig.subplots(1, len(models), squeeze=False)[0]
    image = None
    for ax, s, m in zip(axes, slices, models):
        # 0 (below the horizon) has no logarithm: mask it, shown as the axes background.
        values = np.ma.masked_less_equal(s.values, 0.0)
        image = ax.imshow(values, origin="lower", extent=(0.0, 90.0, 0.0, 90.0), norm=norm,
                          cmap="magma", interpolation="nearest", aspect="equal")
        ax.set_facecolor("0.85")
        ax.set_xlabel("θh (deg)")
        ax.set_ylabel("θd (deg)")
        ax.set_title(model_label(m, width=LABEL_WIDTH // 2) if len(models) > 1 else "", fontsize="small")
    fig.colorbar(image, ax=list(axes), label=f"f (1/sr), {_channel_label(channel)}", shrink=0.9)
    _title(fig, f"θh/θd slice at φd = {phi_d_deg:g}° (log colour scale)", models)
    return fig


# --- lit sphere -----------------------------------------------------------------------------------

def lit_sphere(models, *, light_theta_deg: float = 45.0, light_phi_deg: float = 135.0, exposure: float = 0.0,
               size: int = 160, fig: Figure | SubFigure | None = None) -> Figure | SubFigure:
    """Each model on a sphere under one directional light (all three channels), shown through
    :func:`brdfkit.display.display` with ``exposure`` in stops."""
    from ..display import check_exposure, display  # the one display transform

    models = D.as_models(models)
    exposure = check_exposure(exposure)
    fig = _new_figure(fig, (3.2 * len(models) + 0.4, 3.9))
    axes = fig.subplots(1, len(models), squeeze=False)[0]
    for ax, m in zip(axes, models):
        sphere = D.lit_sphere_data(m, light_theta_deg=light_theta_deg, light_phi_deg=light_phi_deg, size=size)
        ax.imshow(display(sphere.radiance, exposure=exposure), interpolation="nearest",
                  extent=(-1.0, 1.0, -1.0, 1.0))
        # The outline shows the sphere's shape where it is unlit (as black as the background).
        ax.add_patch(Circle((0.0, 0.0), 1.0, fill=False, color="0.5", lw=0.8))
        ax.set_axis_off()
        ax.set_title(model_label(m, width=LABEL_WIDTH // 2) if len(models) > 1 else "", fontsize="small")
    _title(fig, f"Lit sphere, seen along −z; directional light {D.SPHERE_IRRADIANCE:.4g} W/m²\n"
                f"at θ = {light_theta_deg:g}° from the view axis, φ = {light_phi_deg:g}°; "
                f"exposure {exposure:g} stops", models)
    return fig


# --- directional albedo ---------------------------------------------------------------------------

def albedo_curve(models, *, channel: str = "luminance", theta_deg=None,
                 fig: Figure | SubFigure | None = None) -> Figure | SubFigure:
    """Directional albedo ∫ f cosθ_l dω_l (unitless) against the view angle, with the 1.0 line
    (energy conservation) marked."""
    models, channel = D.as_models(models), D.check_channel(channel)
    fig = _new_figure(fig, (6.5, 4.5))
    ax = fig.add_subplot()
    curves = [D.albedo_curve_data(m, theta_deg=theta_deg, channel=channel) for m in models]
    for cv, m, c in zip(curves, models, _colors(len(models))):
        ax.plot(cv.theta_deg, cv.albedo, color=c, marker=".", label=model_label(m))
    ax.axhline(1.0, color="0.3", ls="--", lw=1.0, label="albedo 1 (energy conservation)")
    top = HEADROOM * max(1.0, max(float(np.max(cv.albedo)) for cv in curves))
    ax.set_xlim(0.0, 90.0)
    ax.set_ylim(0.0, top)
    ax.set_xlabel("θ of v from the normal (deg)")
    ax.set_ylabel(f"directional albedo (unitless), {_channel_label(channel)}")
    ax.set_title("deterministic quadrature about the mirror direction", fontsize="small")
    ax.grid(True, alpha=0.3)
    _title(fig, "Directional albedo", models)
    handles, _ = ax.get_legend_handles_labels()
    labels = [model_label(m, width=LABEL_WIDTH) for m in models] + ["albedo 1 (energy conservation)"]
    fig.legend(handles, labels, loc="outside lower center", fontsize="small")
    return fig


# --- everything at once ---------------------------------------------------------------------------

#: The plot kinds, as ``brdfkit plot --kind`` names them.
KINDS: tuple[str, ...] = ("polar", "lobe3d", "slice", "sphere", "albedo", "all")


def plot(models, kind: str = "polar", *, theta_in_deg: float = 45.0, log: bool = False, cos: bool = False,
         channel: str = "luminance", exposure: float = 0.0,
         fig: Figure | SubFigure | None = None) -> Figure | SubFigure:
    """One plot by its ``kind`` name (see :data:`KINDS`), with the options that apply to it."""
    if kind not in KINDS:
        raise UserError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    if kind == "polar":
        return polar_slice(models, theta_in_deg=theta_in_deg, log=log, cos=cos, channel=channel, fig=fig)
    if kind == "lobe3d":
        return lobe_3d(models, theta_in_deg=theta_in_deg, log=log, cos=cos, channel=channel, fig=fig)
    if kind == "slice":
        return half_diff_slice(models, channel=channel, fig=fig)
    if kind == "sphere":
        return lit_sphere(models, exposure=exposure, fig=fig)
    if kind == "albedo":
        return albedo_curve(models, channel=channel, fig=fig)
    return all_plots(models, theta_in_deg=theta_in_deg, log=log, cos=cos, channel=channel, exposure=exposure, fig=fig)


def all_plots(models, *, theta_in_deg: float = 45.0, log: bool = False, cos: bool = False,
              channel: str = "luminance", exposure: float = 0.0,
              fig: Figure | SubFigure | None = None) -> Figure | SubFigure:
    """Every plot of the models on one page: polar slice, 3-D lobe and albedo above; the θh/θd
    slices and the lit spheres below."""
    models = D.as_models(models)
    fig = _new_figure(fig, (19.0, 12.0))
    top, bottom = fig.subfigures(2, 1, height_ratios=(1.1, 1.0))
    left, middle, right = top.subfigures(1, 3)
    polar_slice(models, theta_in_deg=theta_in_deg, log=log, cos=cos, channel=channel, fig=left)
    lobe_3d(models, theta_in_deg=theta_in_deg, log=log, cos=cos, channel=channel, fig=middle)
    albedo_curve(models, channel=channel, fig=right)
    slices, spheres = bottom.subfigures(1, 2, width_ratios=(1.25, 1.0))
    half_diff_slice(models, channel=channel, fig=slices)
    lit_sphere(models, exposure=exposure, fig=spheres)
    return fig


# --- files ----------------------------------------------------------------------------------------

def check_out_path(path, *, name: str = "out") -> Path:
    """The output file name, whose extension picks the format (see :data:`FORMATS`), in a folder that
    can be written — checked before any plotting."""
    from brdfkit.io import check_output_file

    return check_output_file(path, name=name, suffixes=tuple(FORMATS))


def save_figure(fig: Figure | SubFigure, path, *, dpi: int = PNG_DPI) -> Path:
    """Write ``fig`` as PNG, SVG or PDF (by the extension), atomically; returns the path."""
    p = check_out_path(path)
    fmt = p.suffix.lower().lstrip(".")
    figure = fig.figure if isinstance(fig, SubFigure) else fig
    with atomic_write(p, p.suffix) as tmp:
        figure.savefig(tmp, format=fmt, dpi=dpi)
    return p
