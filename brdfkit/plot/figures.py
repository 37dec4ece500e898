"""BRDF plots as matplotlib figures, for one model or several overlaid with a legend.

Each function takes the models first, then options, draws into a new
:class:`~matplotlib.figure.Figure` (or into ``fig``, a figure or sub-figure
given by the caller, e.g. the report) and returns it.  Figures are built with
the Agg canvas and never through pyplot, so nothing needs a display and no
global figure state is touched.  :func:`save_figure` writes PNG, SVG or PDF
atomically.

The data come from :mod:`brdfkit.plot.data`; see there for the geometry
(``v`` fixed at −θ_view in the x–z plane, the lobe is over ``l``; f_floor; the radius rule).
"""

from __future__ import annotations

import functools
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
from ..errors import UserError, did_you_mean, quote
from ..io import atomic_write
from . import data as D

#: Output formats, by the extension of the file name.
FORMATS: tuple[str, ...] = (".png", ".svg", ".pdf")

#: The log floor f_floor and its decades, defined once in :mod:`brdfkit.plot.data` (re-exported here).
LOG_DECADES: float = D.LOG_DECADES
BLACK_LOG_FLOOR: float = D.BLACK_LOG_FLOOR

#: Room above the largest value, as a factor of it: linear radius, and log radius (half a tick
#: label's worth more, so the curve's tip is not on the frame).
HEADROOM, LOG_HEADROOM = 1.1, 1.65

#: Raster resolution for PNG output, dots per inch (defined in :mod:`brdfkit.plot.data`).
PNG_DPI: int = D.PNG_DPI

#: Characters per line of a model's label in a legend or a panel title.
LABEL_WIDTH: int = 64

#: Characters of a medium-size title per inch of figure width (DejaVu Sans at 10 pt, with margins).
TITLE_CHARS_PER_INCH: float = 11.0

#: Characters of a small legend label per inch (DejaVu Sans at 8 pt), and the room of its line sample.
LEGEND_CHARS_PER_INCH, LEGEND_HANDLE_INCHES = 14.0, 0.8

#: Polygon grid of the 3-D lobe surface: fine enough for exponent-100 lobes, light enough for SVG/PDF.
LOBE_N_THETA, LOBE_N_PHI = 31, 61

#: Zoom of the 3-D lobe inside its axes box: matplotlib's default leaves a wide empty margin round it.
LOBE_ZOOM: float = 1.3

#: Height (inches) each plot's axes keep in a figure brdfkit lays out itself, whatever the legend and
#: title take: the figure grows instead (:func:`_keep_axes_height`).
AXES_HEIGHT_IN: dict[str, float] = {"polar": 2.9, "lobe3d": 3.6, "slice": 2.9, "sphere": 2.6, "albedo": 3.2}

#: Colours of the θh/θd slice's masked pixels (stated in its legend).
BELOW_FLOOR_COLOUR, BELOW_HORIZON_COLOUR = "0.72", "white"

#: Margin round the edge of a figure and between its parts, inches (matplotlib's default is 1/24).
FIGURE_PAD_IN: float = 0.1

#: Fewest ticks an axis is thinned to when its tick labels would overlap.
MIN_TICKS: int = 2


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


def _wrap(text: str, width: int | None) -> str:
    """``text`` with each of its lines wrapped to ``width`` characters (continuations indented)."""
    if not width:
        return text
    return "\n".join("\n".join(textwrap.wrap(line, width, subsequent_indent="  ")) for line in text.splitlines())


def model_label(model: BRDF, *, width: int | None = None) -> str:
    """The model's name and its parameters, e.g. ``blinn-phong (kd=0.5, exponent=50)``;
    wrapped to lines of ``width`` characters if given (legends, panel titles)."""
    params = ", ".join(f"{k}={_fmt(v)}" for k, v in model.params().items())
    return _wrap(f"{model.model} ({params})" if params else model.model, width)


def split_labels(models: list[BRDF]) -> tuple[str, list[str]]:
    """What the models share, once, and what tells each apart: ``(shared, labels)``.

    A parameter is shared when every model has it with the same value; the model's name is shared when
    all are the same model.  Among different models, a parameter that every model of one kind (two or
    more of them) has alike is stated once for that kind.  ``shared`` reads as a model label
    (``microfacet (distribution=ggx, ...)``) or, for different models,
    ``shared: kd=0.5; microfacet: fresnel=...`` (empty if nothing is); each label names the model
    (unless shared) and only the parameters left.  One model: its full label is the shared part and its
    own label is empty.  Models that are equal get the same label.
    """
    items = [{k: _fmt(v) for k, v in m.params().items()} for m in models]
    names = [m.model for m in models]

    def alike(group: list[dict]) -> dict:
        return {k: v for k, v in group[0].items() if all(it.get(k) == v for it in group[1:])}

    common = alike(items)
    if len(models) == 1:
        return model_label(models[0]), [""]

    def listed(d: dict) -> str:
        return ", ".join(f"{k}={v}" for k, v in d.items())

    if len(set(names)) == 1:
        shared = f"{names[0]} ({listed(common)})" if common else names[0]
        return shared, [listed({k: v for k, v in it.items() if k not in common}) for it in items]
    kinds: dict[str, dict] = {}
    for name in dict.fromkeys(names):
        group = [it for n, it in zip(names, items) if n == name]
        kinds[name] = ({k: v for k, v in alike(group).items() if k not in common} if len(group) > 1 else {})
    parts = [f"shared: {listed(common)}"] if common else []
    parts += [f"{name}: {listed(d)}" for name, d in kinds.items() if d]
    labels = []
    for name, it in zip(names, items):
        own = listed({k: v for k, v in it.items() if k not in common and k not in kinds[name]})
        labels.append(f"{name} ({own})" if own else name)
    return "; ".join(parts), labels


def _channel_label(channel: str) -> str:
    return "luminance (Rec.709)" if channel == "luminance" else f"channel {channel}"


def _colors(n: int) -> list[str]:
    return [f"C{i % 10}" for i in range(n)]


def _new_figure(fig: Figure | SubFigure | None, size: tuple[float, float]) -> tuple[Figure | SubFigure, bool]:
    """``fig``, or a new constrained-layout figure of ``size``; and whether it is new (ours to resize)."""
    if fig is not None:
        return fig, False
    fig = Figure(figsize=size, layout="constrained")
    fig.get_layout_engine().set(w_pad=FIGURE_PAD_IN, h_pad=FIGURE_PAD_IN)
    FigureCanvasAgg(fig)
    return fig, True


def _title(fig: Figure | SubFigure, what: str, models: list[BRDF], *, name_models: bool = True):
    """A figure title naming the plot and, with ``name_models``, what the models share (all the
    parameters of a single model); what differs goes to the legend or the panel titles."""
    width = max(30, int(fig.bbox.width / fig.dpi * TITLE_CHARS_PER_INCH))  # wrap to the figure's width
    shared = split_labels(models)[0] if name_models else ""
    lines = what.splitlines() + ([shared] if shared else [])
    return fig.suptitle("\n".join(_wrap(line, width) for line in lines), fontsize="medium")


_SUPERSCRIPTS = str.maketrans("-0123456789.", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹·")


def floor_text(decades: float = D.LOG_DECADES) -> str:
    """How f_floor is defined, e.g. ``10⁻⁴ × peak``."""
    return f"10{f'{-decades:g}'.translate(_SUPERSCRIPTS)} × peak"


def _legend(fig: Figure | SubFigure, labels: list[str], handles=None, *, extra=(), grow: bool = False) -> None:
    """A legend below the plot, in as many columns as the figure's width holds; ``extra`` are
    ``(handle, label)`` pairs after the models'.  Nothing for a single model and no extra.  ``grow``
    (a figure brdfkit made) adds the legend's height to the figure."""
    entries = [] if len(labels) < 2 else list(zip(handles or [Line2D([], [], color=c) for c in _colors(len(labels))],
                                                  labels))
    entries += list(extra)
    if not entries:
        return
    width_in = fig.bbox.width / fig.dpi
    longest = max(max(len(line) for line in lab.splitlines() or [""]) for _, lab in entries)
    column_in = longest / LEGEND_CHARS_PER_INCH + LEGEND_HANDLE_INCHES
    ncols = max(1, min(len(entries), int(width_in // column_in)))
    legend = fig.legend([h for h, _ in entries], [lab for _, lab in entries], loc="outside lower center",
                        fontsize="small", ncols=ncols)
    if grow:  # make room for it before the first layout pass, which then rarely has to grow the figure
        extent = legend.get_window_extent(fig.canvas.get_renderer())
        fig.set_figheight(fig.get_figheight() + extent.height / fig.dpi + FIGURE_PAD_IN)


def _keep_axes_height(fig: Figure, axes: list, height_in: float) -> None:
    """Grow ``fig`` (one brdfkit made) so that the smallest of ``axes`` is about ``height_in`` tall as
    laid out, so a long legend or title adds to the figure instead of shrinking the plot.  One layout
    pass to measure and, if the axes are short, one more after growing by the shortfall (constrained
    layout gives the added height to the axes; a fixed aspect may keep some of it for the margins)."""
    fig.draw_without_rendering()
    deficit = height_in - min(ax.get_position().height for ax in axes) * fig.get_figheight()
    if deficit > 0.01 * height_in:
        fig.set_figheight(fig.get_figheight() + 1.05 * deficit)
        fig.draw_without_rendering()


def _shown_tick_labels(axis) -> list:
    """The tick labels of one axis that are drawn: visible, not empty, at a tick inside the view."""
    lo, hi = sorted(axis.get_view_interval())
    eps = 1e-9 * max(abs(lo), abs(hi), 1e-300)
    out = []
    for tick, loc in zip(axis.get_major_ticks(), axis.get_majorticklocs()):
        if not lo - eps <= loc <= hi + eps:
            continue
        for label in (tick.label1, tick.label2):
            if label.get_visible() and label.get_text().strip():
                out.append(label)
    return out


def _axes_axes(ax) -> list:
    return [ax.xaxis, ax.yaxis] + ([ax.zaxis] if hasattr(ax, "zaxis") else [])


def tick_label_overlaps(fig: Figure, ax, renderer=None) -> list[tuple]:
    """The pairs of drawn tick labels of ``ax`` (all its axes together) whose boxes overlap."""
    renderer = renderer or fig.canvas.get_renderer()
    labels = [(axis, t) for axis in _axes_axes(ax) for t in _shown_tick_labels(axis)]
    boxes = [(axis, t, t.get_window_extent(renderer)) for axis, t in labels]
    pairs = []
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            if boxes[i][2].overlaps(boxes[j][2]):
                pairs.append((boxes[i][:2], boxes[j][:2]))
    return pairs


def _thin_overlapping_ticks(fig: Figure | SubFigure, axes: list, *, rounds: int = 6,
                            laid_out: bool = False) -> None:
    """Fewer ticks on any axis whose tick labels overlap (each other or another axis's), down to
    :data:`MIN_TICKS`, until none do.  ``laid_out``: the figure's last layout pass is current, so the
    first check needs none."""
    from matplotlib.ticker import LogLocator, MaxNLocator, NullFormatter

    figure = fig.figure if isinstance(fig, SubFigure) else fig
    for i in range(rounds):
        if i > 0 or not laid_out:
            figure.draw_without_rendering()
        renderer = figure.canvas.get_renderer()
        changed = False
        for ax in axes:
            pairs = tick_label_overlaps(figure, ax, renderer)
            if not pairs:
                continue
            # Thin the axis with the most labels among those that overlap.
            involved = {id(a): a for pair in pairs for a, _ in pair}
            axis = max(involved.values(), key=lambda a: len(_shown_tick_labels(a)))
            n = len(_shown_tick_labels(axis))
            if n <= MIN_TICKS:
                continue
            if axis.get_scale() == "log":
                axis.set_major_locator(LogLocator(base=10.0, numticks=n - 1))
                axis.set_minor_formatter(NullFormatter())
            else:
                axis.set_major_locator(MaxNLocator(nbins=max(MIN_TICKS, n - 2), min_n_ticks=MIN_TICKS))
            changed = True
        if not changed:
            return


# --- radius scale ---------------------------------------------------------------------------------

def _radius_scale(radius: str, log: bool, peaks: list[float]) -> tuple[str, str]:
    """``(requested, scale)``: the radius option as given (``log=True`` is ``radius="log"``, the older
    spelling) and the scale it resolves to for curves with these peaks (:func:`brdfkit.plot.data.choose_radius`)."""
    requested = D.check_radius(radius)
    if log:
        if requested not in ("auto", "log"):
            raise UserError(f"log: log=True asks for a log radius, but radius={quote(radius)}; give one of the two")
        requested = "log"
    return requested, D.choose_radius(peaks, requested)


def _radius_text(requested: str, scale: str, quantity: str, peaks: list[float]) -> str:
    """What the radius is, for the title: the quantity, its unit and scale, f_floor on a log scale."""
    auto = f" (auto: peaks {D.peak_ratio(peaks):.3g}× apart)" if requested == "auto" and len(peaks) > 1 else ""
    if scale == "normalised":
        return f"radius: {quantity} / its own peak (peaks in the legend){auto}"
    if scale == "log":
        floor = D.log_floor(max(peaks))
        return (f"radius: {quantity} (1/sr), log scale down to f_floor = {floor_text()} "
                f"= {floor:.3g} 1/sr{auto}")
    return f"radius: {quantity} (1/sr), linear{auto}"


def _peak_labels(labels: list[str], models: list[BRDF], peaks: list[float], scale: str) -> list[str]:
    """Legend labels; on a normalised radius each also gives its curve's peak (what 1 stands for)."""
    if scale != "normalised":
        return labels
    return [f"{lab or model_label(m)}; peak {p:.3g} 1/sr" for lab, m, p in zip(labels, models, peaks)]


def _view_deg(theta_view_deg: float, theta_in_deg: float | None) -> float:
    """``theta_in_deg`` is the older name of ``theta_view_deg`` (it set the view direction)."""
    return theta_view_deg if theta_in_deg is None else theta_in_deg


# --- polar in-plane slice -------------------------------------------------------------------------

def polar_slice(models, *, theta_view_deg: float = 45.0, radius: str = "auto", log: bool = False,
                cos: bool = False, channel: str = "luminance", fig: Figure | SubFigure | None = None,
                legend: bool = True, name_models: bool = True,
                theta_in_deg: float | None = None) -> Figure | SubFigure:
    """The in-plane slice of each model as a polar curve: radius f(l, v) in 1/sr (× cosθ_l with
    ``cos``) against the signed angle of ``l``, for the viewer fixed at ``theta_view_deg`` (drawn dashed).

    ``radius`` is ``"linear"``, ``"log"`` (down to f_floor, :func:`brdfkit.plot.data.log_floor`),
    ``"normalised"`` (each curve over its own peak) or ``"auto"`` (:func:`brdfkit.plot.data.choose_radius`);
    ``log=True`` is ``radius="log"``.  ``theta_in_deg`` is the older name of ``theta_view_deg``.
    ``legend``/``name_models`` off leave the legend and the shared parameters to the caller (:func:`all_plots`).
    """
    models, channel = D.as_models(models), D.check_channel(channel)
    theta_view_deg = _view_deg(theta_view_deg, theta_in_deg)
    slices = [D.polar_slice_data(m, theta_view_deg=theta_view_deg, cos=cos, channel=channel) for m in models]
    peaks = [float(np.max(s.values)) for s in slices]
    requested, scale = _radius_scale(radius, log, peaks)
    ours = fig is None
    if ours:  # laid out by _place_polar: constrained layout would keep the empty lower half of the disc
        fig = Figure(figsize=(POLAR_WIDTH_IN, 4.2))
        FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)  # +x (positive angles) to the right
    ax.set_thetamin(-90.0)
    ax.set_thetamax(90.0)
    peak = max(peaks)
    shared, labels = split_labels(models)
    labels = _peak_labels(labels, models, peaks, scale)
    for s, m, c, p, lab in zip(slices, models, _colors(len(models)), peaks, labels):
        values = s.values
        if scale == "normalised" and p > 0:
            values = values / p
        if scale == "log":  # log(0) is −∞: leave zeros (below the horizon) out of the curve
            values = np.where(values > 0, values, np.nan)
        ax.plot(s.theta, values, color=c, label=lab or model_label(m))
    from matplotlib.ticker import MaxNLocator, NullFormatter

    if scale == "log":
        ax.set_rscale("log")
        bottom, top = D.log_floor(peak), (LOG_HEADROOM * peak if peak > 0 else 1.0)
        ax.yaxis.set_minor_formatter(NullFormatter())
    else:
        bottom = 0.0
        top = HEADROOM * (1.0 if scale == "normalised" else peak) if peak > 0 else 1.0
        ax.yaxis.set_major_locator(MaxNLocator(nbins=4))
    ax.set_rlim(bottom, top)
    theta_v = -math.radians(theta_view_deg)
    ax.plot([theta_v, theta_v], [bottom, top], color="0.4", ls="--", lw=1.0)
    ax.annotate("v", (theta_v, top), color="0.3", ha="center", va="bottom")
    quantity = "f·cos θ_l" if cos else "f"
    # The radius's name, put under its tick labels by _place_polar (the radius grows leftward there).
    axis_name = {"normalised": f"{quantity} / peak", "log": f"{quantity} (1/sr, log)"}.get(scale, f"{quantity} (1/sr)")
    title = _title(fig, f"In-plane slice, v fixed at θ_view = {theta_view_deg:g}°; angle: l from the normal "
                        f"(deg)\n{_radius_text(requested, scale, quantity, peaks)}; {_channel_label(channel)}",
                   models, name_models=name_models)
    if legend:
        _legend(fig, labels)
    if ours:
        _place_polar(fig, ax, title, f"← radius: {axis_name}")
        _thin_overlapping_ticks(fig, [ax])
    return fig


#: Width of a polar slice figure and the radius of its half disc, inches; room for the tick labels
#: below the base (r) and around the rim (θ), and the margin at the top and bottom.
POLAR_WIDTH_IN, POLAR_RADIUS_IN = 7.4, 2.7
POLAR_BELOW_IN, POLAR_ABOVE_IN, POLAR_MARGIN_IN = 0.62, 0.5, 0.08
#: Depth of the radius's name below the base, inches (under the r tick labels).
POLAR_AXIS_NAME_IN = 0.33


def _drawn_polar_bbox(ax, renderer=None, *args, **kwargs):
    """What a polar half disc draws, in display units: the disc, its tick labels, its texts."""
    from matplotlib.transforms import Bbox

    renderer = renderer or ax.figure.canvas.get_renderer()
    boxes = [ax.patch.get_window_extent(renderer)]
    boxes += [b for b in (axis.get_tightbbox(renderer) for axis in (ax.xaxis, ax.yaxis)) if b is not None]
    boxes += [t.get_window_extent(renderer) for t in ax.texts if t.get_visible() and t.get_text()]
    return Bbox.union(boxes)


def _place_polar(fig: Figure, ax, title, axis_name: str) -> None:
    """Lay out a polar half disc of :data:`POLAR_RADIUS_IN` by hand: the title above, the legend below,
    the figure as tall as they need, so neither ever shrinks the disc.  (Text extents need no layout
    pass: there is no layout engine here.)"""
    renderer = fig.canvas.get_renderer()
    t = title.get_window_extent(renderer).height / fig.dpi
    leg = fig.legends[0] if fig.legends else None
    l = leg.get_window_extent(renderer).height / fig.dpi + POLAR_MARGIN_IN if leg is not None else 0.0
    r, w = POLAR_RADIUS_IN, POLAR_WIDTH_IN
    base = POLAR_MARGIN_IN + l + POLAR_BELOW_IN
    h = base + r + POLAR_ABOVE_IN + t + POLAR_MARGIN_IN
    fig.set_size_inches(w, h)
    # Matplotlib centres the half disc (r tall) in the square axes box (2r): its base is r/2 above the box's.
    ax.set_position([(w / 2 - r) / w, (base - r / 2) / h, 2 * r / w, 2 * r / h])
    # The square axes box reaches past the figure (only its middle half holds the disc): a tight bounding
    # box (savefig(bbox_inches="tight"), as the report saves) takes the disc and its labels instead.
    ax.get_tightbbox = functools.partial(_drawn_polar_bbox, ax)
    fig.text((w / 2 - r / 2) / w, (base - POLAR_AXIS_NAME_IN) / h, axis_name, ha="center", va="top",
             fontsize="small", color="0.25")
    title.set_y(1.0 - POLAR_MARGIN_IN / h)
    title.set_va("top")
    if leg is not None:
        leg.set_loc("lower center")
        leg.set_bbox_to_anchor((0.5, POLAR_MARGIN_IN / h), transform=fig.transFigure)


# --- 3-D lobe -------------------------------------------------------------------------------------

def lobe_radius(radius: np.ndarray, *, peak: float, log: bool = False, scale: str | None = None) -> np.ndarray:
    """The drawn radius: r itself (linear), with ``log`` (or ``scale="log"``) the decades above
    f_floor, :data:`LOG_DECADES` below ``peak`` (≥ 0), with ``scale="normalised"`` r / ``peak``."""
    scale = D.check_radius(scale) if scale is not None else ("log" if log else "linear")
    if scale == "log":
        floor = D.log_floor(peak)
        return np.log10(np.maximum(radius, floor) / floor)
    if scale == "normalised":
        return radius / peak if peak > 0 else radius
    return radius


def lobe_3d(models, *, theta_view_deg: float = 45.0, radius: str = "auto", log: bool = False,
            cos: bool = False, channel: str = "luminance", fig: Figure | SubFigure | None = None,
            legend: bool = True, name_models: bool = True,
            theta_in_deg: float | None = None) -> Figure | SubFigure:
    """The surface r(ω)·ω with r(ω) = f(l=ω, v) in 1/sr (× cosθ_l with ``cos``), the viewer fixed at
    ``theta_view_deg``; ``radius`` as in :func:`polar_slice` (log: log10(r / f_floor), the decades
    above a floor :data:`LOG_DECADES` below the peak)."""
    models, channel = D.as_models(models), D.check_channel(channel)
    theta_view_deg = _view_deg(theta_view_deg, theta_in_deg)
    lobes = [D.lobe_3d_data(m, theta_view_deg=theta_view_deg, cos=cos, channel=channel,
                            n_theta=LOBE_N_THETA, n_phi=LOBE_N_PHI) for m in models]
    peaks = [float(np.max(lb.radius)) for lb in lobes]
    requested, scale = _radius_scale(radius, log, peaks)
    fig, ours = _new_figure(fig, (7.0, 5.0))
    ax = fig.add_subplot(projection="3d")
    peak = max(peaks)
    extent = 0.0
    for lb, c, p in zip(lobes, _colors(len(models)), peaks):
        p = lb.points(lobe_radius(lb.radius, scale=scale, peak=p if scale == "normalised" else peak))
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
    # Zoomed only in a figure of its own: in a page the zoomed axes would reach into the next panel.
    ax.set_box_aspect((2.0, 2.0, 1.0), zoom=LOBE_ZOOM if ours else 1.0)
    quantity = "f·cos θ_l" if cos else "f"
    unit = {"log": f"log10({quantity} / f_floor)", "normalised": f"{quantity} / peak"}.get(scale, f"{quantity} (1/sr)")
    ax.set_xlabel(f"x, {unit}", fontsize="small")
    ax.set_ylabel(f"y, {unit}", fontsize="small")
    ax.set_zlabel(f"z (normal), {unit}", fontsize="small")
    ax.view_init(elev=20.0, azim=-60.0)
    shared, labels = split_labels(models)
    _title(fig, f"3-D lobe r(ω) = {quantity}(l=ω, v), v fixed at θ_view = {theta_view_deg:g}°\n"
                f"{_radius_text(requested, scale, quantity, peaks)}; {_channel_label(channel)}",
           models, name_models=name_models)
    if legend:
        _legend(fig, _peak_labels(labels, models, peaks, scale),
                [Line2D([], [], color=c, lw=6, alpha=0.6) for c in _colors(len(models))], grow=ours)
    if ours:
        _keep_axes_height(fig, [ax], AXES_HEIGHT_IN["lobe3d"])
        _thin_overlapping_ticks(fig, [ax], laid_out=True)
    return fig


# --- θh/θd slice ----------------------------------------------------------------------------------

def _mask_legend(slices: list, codes: list[np.ndarray], floor: float, labels: list[str], *,
                 width: int) -> list[tuple]:
    """The legend entries that say what the masked colours of the θh/θd slices are, and where,
    wrapped to ``width`` characters."""
    from matplotlib.patches import Patch

    entries = []
    if any((c == D.BELOW_FLOOR).any() for c in codes):
        where = []
        for s, c, lab in zip(slices, codes, labels):
            edge = D.masked_from_theta_h(s, c)
            if edge is None:
                continue
            text = f"{lab + ': ' if lab else ''}every θd beyond θh ≈ {edge:.0f}°"
            zero = D.masked_from_theta_h(s, (s.values == 0.0) & ~s.below_horizon)
            if zero is not None:
                text += f", f = 0 in float64 beyond θh ≈ {zero:.0f}°"
            where.append(text)
        text = (f"f < f_floor = {floor_text(D.SLICE_LOG_DECADES)} = {floor:.3g} 1/sr (0 included): "
                f"no colour on a log scale")
        if where:
            text += "\n" + "; ".join(where) + " (the specular lobe's fall-off in θh)"
        entries.append((Patch(facecolor=BELOW_FLOOR_COLOUR, edgecolor="0.4"), _wrap(text, width)))
    if any((c == D.BELOW_HORIZON).any() for c in codes):
        entries.append((Patch(facecolor=BELOW_HORIZON_COLOUR, edgecolor="0.4"),
                        _wrap("l or v below the horizon (f = 0 there by definition)", width)))
    return entries


def half_diff_slice(models, *, phi_d_deg: float = 90.0, channel: str = "luminance",
                    fig: Figure | SubFigure | None = None, legend: bool = True,
                    name_models: bool = True) -> Figure | SubFigure:
    """Burley's θh/θd image of f (1/sr) for each model side by side, one shared log colour scale from
    f_floor (:func:`brdfkit.plot.data.log_floor`) to the peak; pixels below f_floor and below the
    horizon are masked in the colours :data:`BELOW_FLOOR_COLOUR` and :data:`BELOW_HORIZON_COLOUR`,
    which the legend states (with where the floor cuts the slice off)."""
    import matplotlib

    models, channel = D.as_models(models), D.check_channel(channel)
    slices = [D.half_diff_slice_data(m, phi_d_deg=phi_d_deg, channel=channel) for m in models]
    fig, ours = _new_figure(fig, (3.6 * len(models) + 1.6, 4.4))
    peak = max(float(np.max(s.values)) for s in slices)
    floor = D.log_floor(peak, D.SLICE_LOG_DECADES)
    norm = LogNorm(vmin=floor, vmax=peak if peak > 0 else 1.0, clip=True)
    cmap = matplotlib.colormaps["magma"].with_extremes(bad=BELOW_FLOOR_COLOUR)
    axes = fig.subplots(1, len(models), squeeze=False)[0]
    shared, labels = split_labels(models)
    codes = [D.half_diff_mask(s, floor) for s in slices]
    image = None
    for ax, s, code, lab in zip(axes, slices, codes, labels):
        values = np.ma.masked_array(s.values, mask=code != D.SHOWN)
        image = ax.imshow(values, origin="lower", extent=(0.0, 90.0, 0.0, 90.0), norm=norm,
                          cmap=cmap, interpolation="nearest", aspect="equal")
        horizon = code == D.BELOW_HORIZON
        if horizon.any():
            overlay = np.zeros(horizon.shape + (4,))
            overlay[horizon] = matplotlib.colors.to_rgba(BELOW_HORIZON_COLOUR)
            ax.imshow(overlay, origin="lower", extent=(0.0, 90.0, 0.0, 90.0), interpolation="nearest",
                      aspect="equal")
        ax.set_xlabel("θh (deg)")
        ax.set_ylabel("θd (deg)")
        ax.set_title(_wrap(lab, LABEL_WIDTH // 2), fontsize="small")
    fig.colorbar(image, ax=list(axes), label=f"f (1/sr), {_channel_label(channel)}", shrink=0.9)
    _title(fig, f"θh/θd slice at φd = {phi_d_deg:g}°, log colour scale from f_floor to the peak", models,
           name_models=name_models)
    if legend:
        width = int((fig.bbox.width / fig.dpi - LEGEND_HANDLE_INCHES) * LEGEND_CHARS_PER_INCH) - 2
        _legend(fig, [], extra=_mask_legend(slices, codes, floor, labels, width=max(30, width)), grow=ours)
    if ours:
        _keep_axes_height(fig, list(axes), AXES_HEIGHT_IN["slice"])
        _thin_overlapping_ticks(fig, list(axes), laid_out=True)
    return fig


# --- lit sphere -----------------------------------------------------------------------------------

def sphere_exposure(spheres: list, exposure="auto") -> tuple[float, str]:
    """The exposure in stops the lit spheres are shown at, and how it was chosen: ``"auto"`` (or
    None) is :func:`brdfkit.plot.data.auto_exposure`, a number is checked by the display transform."""
    from ..display import MAX_ABS_EXPOSURE, check_exposure

    if exposure is None or (isinstance(exposure, str) and exposure.strip().lower() == "auto"):
        return D.auto_exposure(spheres), "auto: brightest pixel at 1"
    try:
        return check_exposure(exposure), "given"
    except UserError:
        raise UserError(f"exposure={quote(exposure)}: expected 'auto' or a finite number of stops in "
                        f"[-{MAX_ABS_EXPOSURE:g}, {MAX_ABS_EXPOSURE:g}]") from None


def clipped_fraction(spheres: list, exposure: float) -> float:
    """The fraction of the spheres' pixels with a channel above 1 after ``exposure`` (they clip)."""
    over = sum(int(np.count_nonzero((s.radiance[s.mask] * 2.0 ** exposure > 1.0).any(axis=-1))) for s in spheres)
    return over / max(1, sum(int(np.count_nonzero(s.mask)) for s in spheres))


def lit_sphere(models, *, light_theta_deg: float = 45.0, light_phi_deg: float = 135.0, exposure="auto",
               size: int = 160, fig: Figure | SubFigure | None = None, legend: bool = True,
               name_models: bool = True) -> Figure | SubFigure:
    """Each model on a sphere under one directional light (all three channels), shown through
    :func:`brdfkit.display.display` at one exposure for all: ``"auto"`` (the default) maps the
    brightest pixel to 1 so nothing clips, a number of stops overrides it; the title states it and
    the fraction of pixels that clip.  (``legend`` is accepted for a uniform call from
    :func:`all_plots`; the spheres are named by their panel titles.)"""
    from ..display import display  # the one display transform

    models = D.as_models(models)
    spheres = [D.lit_sphere_data(m, light_theta_deg=light_theta_deg, light_phi_deg=light_phi_deg, size=size)
               for m in models]
    exposure, how = sphere_exposure(spheres, exposure)
    fig, ours = _new_figure(fig, (3.2 * len(models) + 0.4, 3.9))
    axes = fig.subplots(1, len(models), squeeze=False)[0]
    shared, labels = split_labels(models)
    for ax, sphere, lab in zip(axes, spheres, labels):
        ax.imshow(display(sphere.radiance, exposure=exposure), interpolation="nearest",
                  extent=(-1.0, 1.0, -1.0, 1.0))
        # The outline shows the sphere's shape where it is unlit (as black as the background).
        ax.add_patch(Circle((0.0, 0.0), 1.0, fill=False, color="0.5", lw=0.8))
        ax.set_xlim(-1.02, 1.02)
        ax.set_ylim(-1.02, 1.02)
        ax.set_axis_off()
        ax.set_title(_wrap(lab, LABEL_WIDTH // 2), fontsize="small")
    clipped = clipped_fraction(spheres, exposure)
    _title(fig, f"Lit sphere, seen along −z; directional light {D.SPHERE_IRRADIANCE:.4g} W/m²\n"
                f"at θ_light = {light_theta_deg:g}° from the view axis, φ = {light_phi_deg:g}°\n"
                f"exposure {exposure:+.2f} stops ({how}); {100.0 * clipped:.2g} % of pixels clipped",
           models, name_models=name_models)
    if ours:
        _keep_axes_height(fig, list(axes), AXES_HEIGHT_IN["sphere"])
    return fig


# --- directional albedo ---------------------------------------------------------------------------

ENERGY_LABEL = "albedo 1 (energy conservation)"


def albedo_curve(models, *, channel: str = "luminance", theta_deg=None,
                 fig: Figure | SubFigure | None = None, legend: bool = True,
                 name_models: bool = True) -> Figure | SubFigure:
    """Directional albedo ∫ f cosθ_l dω_l (unitless) against the view angle, with the 1.0 line
    (energy conservation) marked."""
    models, channel = D.as_models(models), D.check_channel(channel)
    fig, ours = _new_figure(fig, (6.5, 4.5))
    ax = fig.add_subplot()
    curves = [D.albedo_curve_data(m, theta_deg=theta_deg, channel=channel) for m in models]
    shared, labels = split_labels(models)
    for cv, m, c, lab in zip(curves, models, _colors(len(models)), labels):
        ax.plot(cv.theta_deg, cv.albedo, color=c, marker=".", label=lab or model_label(m))
    one = ax.axhline(1.0, color="0.3", ls="--", lw=1.0, label=ENERGY_LABEL)
    top = HEADROOM * max(1.0, max(float(np.max(cv.albedo)) for cv in curves))
    ax.set_xlim(0.0, 90.0)
    ax.set_ylim(0.0, top)
    ax.set_xlabel("θ_view: v from the normal (deg)")
    ax.set_ylabel(f"directional albedo (unitless)\n{_channel_label(channel)}")
    ax.set_title("deterministic quadrature about the mirror direction", fontsize="small")
    ax.grid(True, alpha=0.3)
    _title(fig, "Directional albedo", models, name_models=name_models)
    if legend:
        _legend(fig, labels, extra=[(one, ENERGY_LABEL)], grow=ours)
    if ours:
        _keep_axes_height(fig, [ax], AXES_HEIGHT_IN["albedo"])
        _thin_overlapping_ticks(fig, [ax], laid_out=True)
    return fig


# --- everything at once ---------------------------------------------------------------------------

#: The plot kinds, as ``brdfkit plot --kind`` names them.
KINDS: tuple[str, ...] = ("polar", "lobe3d", "slice", "sphere", "albedo", "all")


def plot(models, kind: str = "polar", *, theta_view_deg: float = 45.0, radius: str = "auto", log: bool = False,
         cos: bool = False, channel: str = "luminance", exposure="auto", theta_light_deg: float = 45.0,
         fig: Figure | SubFigure | None = None, theta_in_deg: float | None = None, light_phi_deg: float = 135.0,
         phi_d_deg: float = 90.0) -> Figure | SubFigure:
    """One plot by its ``kind`` name (see :data:`KINDS`), with the options that apply to it:
    ``theta_view_deg`` (the fixed viewer of polar and lobe3d; ``theta_in_deg`` is its older name),
    ``radius``/``log`` and ``cos`` (polar, lobe3d), ``channel`` (all but sphere), ``exposure`` and
    ``theta_light_deg`` and ``light_phi_deg`` (sphere: the light's angle from the view axis and about
    it), ``phi_d_deg`` (slice)."""
    if kind not in KINDS:
        raise UserError(f"kind: expected one of {', '.join(KINDS)}, got {quote(kind)}{did_you_mean(kind, KINDS)}")
    theta_view_deg = _view_deg(theta_view_deg, theta_in_deg)
    lobe = dict(theta_view_deg=theta_view_deg, radius=radius, log=log, cos=cos, channel=channel, fig=fig)
    if kind == "polar":
        return polar_slice(models, **lobe)
    if kind == "lobe3d":
        return lobe_3d(models, **lobe)
    if kind == "slice":
        return half_diff_slice(models, channel=channel, phi_d_deg=phi_d_deg, fig=fig)
    if kind == "sphere":
        return lit_sphere(models, exposure=exposure, light_theta_deg=theta_light_deg, light_phi_deg=light_phi_deg,
                          fig=fig)
    if kind == "albedo":
        return albedo_curve(models, channel=channel, fig=fig)
    return all_plots(models, theta_view_deg=theta_view_deg, radius=radius, log=log, cos=cos, channel=channel,
                     exposure=exposure, theta_light_deg=theta_light_deg, light_phi_deg=light_phi_deg,
                     phi_d_deg=phi_d_deg, fig=fig)


def all_plots(models, *, theta_view_deg: float = 45.0, radius: str = "auto", log: bool = False,
              cos: bool = False, channel: str = "luminance", exposure="auto", theta_light_deg: float = 45.0,
              fig: Figure | SubFigure | None = None, theta_in_deg: float | None = None, light_phi_deg: float = 135.0,
              phi_d_deg: float = 90.0) -> Figure | SubFigure:
    """Every plot of the models on one page: polar slice, 3-D lobe and albedo above; the θh/θd
    slices and the lit spheres below; one legend and one statement of the shared parameters for all."""
    models = D.as_models(models)
    theta_view_deg = _view_deg(theta_view_deg, theta_in_deg)
    fig, ours = _new_figure(fig, (19.0, 12.0))
    top, bottom = fig.subfigures(2, 1, height_ratios=(1.1, 1.0))
    left, middle, right = top.subfigures(1, 3)
    quiet = dict(legend=False, name_models=False)
    lobe = dict(theta_view_deg=theta_view_deg, radius=radius, log=log, cos=cos, channel=channel)
    polar_slice(models, fig=left, **lobe, **quiet)
    lobe_3d(models, fig=middle, **lobe, **quiet)
    albedo_curve(models, channel=channel, fig=right, **quiet)
    slices, spheres = bottom.subfigures(1, 2, width_ratios=(1.25, 1.0))
    half_diff_slice(models, channel=channel, phi_d_deg=phi_d_deg, fig=slices, name_models=False)
    lit_sphere(models, exposure=exposure, light_theta_deg=theta_light_deg, light_phi_deg=light_phi_deg, fig=spheres,
               **quiet)
    shared, labels = split_labels(models)
    fig.suptitle(_wrap(f"BRDF plots: {shared}" if shared else "BRDF plots", 180), fontsize="large")
    figure = fig.figure if isinstance(fig, SubFigure) else fig
    if len(models) > 1:
        legend = fig.legend([Line2D([], [], color=c, lw=2) for c in _colors(len(models))], labels,
                               loc="lower center", ncols=min(len(models), 4), fontsize="medium")
        if ours:
            # The page grows by the legend's height, kept clear of the panels by a bottom margin.
            figure.draw_without_rendering()
            extra = legend.get_window_extent().height / figure.dpi + 0.15
            h = figure.get_figheight()
            figure.set_figheight(h + extra)
            figure.get_layout_engine().set(rect=(0.0, extra / (h + extra), 1.0, 1.0 - extra / (h + extra)))
    if ours:
        _thin_overlapping_ticks(figure, [ax for ax in figure.axes if ax.get_label() != "<colorbar>"])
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
