"""The numbers behind every BRDF plot, computed with the models' own numpy ``eval``.

Nothing here draws: each function samples a model on the directions one plot
needs and returns plain float64 arrays, so the tests can check the data
against ``model.eval`` directly and :mod:`brdfkit.plot.figures` only lays
them out.

Geometry (DESIGN.md conventions): local frame, normal +z; ``l`` toward the
light, ``v`` toward the viewer.  Every plot that fixes one direction fixes
the viewer ``v`` (``theta_view_deg``) and varies ``l``, so the plotted lobe
r(ω) = f(l=ω, v) is the integrand of the directional albedo (with ``cos=True``).
``v`` lies in the x–z plane at the *signed* angle −θ_view from the normal, so
the mirror direction of ``v`` sits at +θ_view.  For the physically based (reciprocal)
models the roles of ``l`` and ``v`` can be swapped; the classic forms are
what they are.

Angles are degrees in the public arguments (``*_deg``) and radians inside.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..brdf import BRDF
from ..colour import REC709_LUMINANCE
from ..params import check_scalar
from ..errors import UserError, did_you_mean, quote

#: The channels a curve or a lobe can show.
CHANNELS: tuple[str, ...] = ("luminance", "R", "G", "B")

#: Rec.709 luminance weights: the one definition, :meth:`NumpyOps.luminance`, applied to the basis colours.
REC709_WEIGHTS: np.ndarray = np.array(REC709_LUMINANCE)

#: Largest angle from the normal of a plotted direction (``v``, and ``l`` in the slice and lobe):
#: at 90° it lies in the surface, where most models give 0/0 and the classic forms' 1/(n·l) is infinite.
MAX_THETA_DEG: float = 89.5

#: Default view angles of the albedo curve: every 5°, then 89° (just short of grazing, see MAX_THETA_DEG).
ALBEDO_THETAS_DEG: np.ndarray = np.append(np.arange(0.0, 90.0, 5.0), 89.0)

#: Raster resolution of PNG output, dots per inch, and the range ``brdfkit plot --dpi`` accepts (below 20
#: no label is legible; above 600 the all-in-one page is over 100 MB).  Here, not in figures.py, so the
#: command's help can state them without loading matplotlib.
PNG_DPI, MIN_DPI, MAX_DPI = 150, 20, 600

#: Irradiance of the lit sphere's directional light, W/m²: π makes a white Lambertian surface facing it radiance 1.
SPHERE_IRRADIANCE: float = math.pi


def check_range(name: str, value, lo: float, hi: float) -> float:
    """A numeric plot option, as a :class:`UserError` naming it when out of range."""
    try:
        return check_scalar(name, value, lo, hi)
    except ValueError as err:
        raise UserError(str(err)) from None


def as_models(models) -> list[BRDF]:
    """One model or a non-empty sequence of models, checked."""
    if isinstance(models, BRDF):
        return [models]
    if not isinstance(models, Sequence) or not models:
        raise UserError(f"models: expected a BRDF or a non-empty list of BRDFs, got {quote(models)}")
    for i, m in enumerate(models):
        if not isinstance(m, BRDF):
            raise UserError(f"models[{i}]: expected a brdfkit BRDF, got {type(m).__name__}")
    return list(models)


def check_channel(channel: str, *, name: str = "channel") -> str:
    """The canonical spelling of a channel name (case-insensitive; 'Y'/'lum' mean luminance)."""
    key = str(channel).strip().lower()
    canon = {"luminance": "luminance", "lum": "luminance", "y": "luminance", "r": "R", "g": "G", "b": "B"}
    if key not in canon:
        raise UserError(f"{name}: expected one of {', '.join(CHANNELS)}, got {quote(channel)}{did_you_mean(channel, CHANNELS)}")
    return canon[key]


def channel_values(rgb: np.ndarray, channel: str) -> np.ndarray:
    """One channel of RGB values ``(..., 3)``: R, G, B, or Rec.709 luminance."""
    channel = check_channel(channel)
    rgb = np.asarray(rgb, dtype=np.float64)
    if channel == "luminance":
        return rgb @ REC709_WEIGHTS
    return rgb[..., "RGB".index(channel)]


def view_direction(theta_view_deg: float) -> np.ndarray:
    """The fixed viewer ``v`` of the slice and lobe plots: signed angle −θ_view in the x–z plane."""
    theta = math.radians(check_range("theta_view_deg", theta_view_deg, 0.0, MAX_THETA_DEG))
    return np.array([-math.sin(theta), 0.0, math.cos(theta)])


# --- log floor and radius scale -------------------------------------------------------------------

#: Decades a log scale shows below the largest value: a floor is needed since log(0) = −∞, and four
#: decades show a Phong lobe's tail without letting round-off noise fill the plot.
LOG_DECADES: float = 4.0

#: Log floor for a model that is 0 everywhere (black): any positive number keeps the log axis valid.
BLACK_LOG_FLOOR: float = 1e-300


#: Decades of the θh/θd slice's colour scale: its peak is at grazing θd, where Fresnel and
#: 1/(cosθl·cosθv) lift f about two decades above the lobe seen at normal incidence, so six decades keep
#: the lobe's fall-off in θh in view.
SLICE_LOG_DECADES: float = 6.0


def log_floor(peak: float, decades: float = LOG_DECADES) -> float:
    """f_floor, the smallest value a log scale shows: ``decades`` (:data:`LOG_DECADES`) below ``peak``
    (the largest value plotted); smaller values, 0 included, are left out or masked."""
    return peak * 10.0 ** (-decades) if peak > 0 else BLACK_LOG_FLOOR


#: The radius scales of the polar and 3-D lobe plots; ``auto`` resolves to one of the others.
RADII: tuple[str, ...] = ("auto", "linear", "log", "normalised")

#: ``auto`` radius: above this ratio between the largest and the smallest peak of the curves, the
#: smaller lobes are hard to see on a linear radius (a tenth of the plot's size), so it turns to log...
AUTO_LOG_RATIO: float = 10.0
#: ... and above this one the smallest lobe would sit within a decade of f_floor on a log radius
#: (LOG_DECADES − 3 decades of its shape left), so each curve is normalised to its own peak instead.
AUTO_NORMALISED_RATIO: float = 1000.0


def check_radius(radius: str, *, name: str = "radius") -> str:
    """A radius scale name of :data:`RADII` (``normalized`` is accepted for ``normalised``)."""
    key = str(radius).strip().lower().replace("normalized", "normalised")
    if key not in RADII:
        raise UserError(f"{name}: expected one of {', '.join(RADII)}, got {quote(radius)}{did_you_mean(radius, RADII)}")
    return key


def choose_radius(peaks, radius: str = "auto") -> str:
    """The radius scale for curves with these peak values: ``radius`` itself unless it is ``auto``,
    which picks linear when the positive peaks are within :data:`AUTO_LOG_RATIO` of each other, log
    up to :data:`AUTO_NORMALISED_RATIO`, normalised beyond (a black curve, peak 0, is left out)."""
    radius = check_radius(radius)
    if radius != "auto":
        return radius
    positive = [float(p) for p in peaks if p > 0]
    if len(positive) < 2:
        return "linear"
    ratio = max(positive) / min(positive)
    if ratio <= AUTO_LOG_RATIO:
        return "linear"
    return "log" if ratio <= AUTO_NORMALISED_RATIO else "normalised"


def peak_ratio(peaks) -> float:
    """Largest over smallest positive peak (1 for fewer than two)."""
    positive = [float(p) for p in peaks if p > 0]
    return max(positive) / min(positive) if len(positive) > 1 else 1.0


# --- polar in-plane slice -------------------------------------------------------------------------

@dataclass
class PolarSlice:
    """f (or f·cosθ_l) along the plane of incidence.

    ``theta`` are signed angles of ``l`` from the normal in radians, l = (sin θ, 0, cos θ);
    ``values`` the chosen channel in 1/sr; ``v`` the fixed viewer.
    """

    theta: np.ndarray
    values: np.ndarray
    v: np.ndarray


#: Directions of the polar slice: 0.125° apart, so an exponent-2000 lobe (about 3° wide) is a curve.
POLAR_SAMPLES: int = 1433


def polar_slice_data(model: BRDF, *, theta_view_deg: float = 45.0, cos: bool = False,
                     channel: str = "luminance", n: int = POLAR_SAMPLES) -> PolarSlice:
    """Sample ``model`` on ``n`` directions l from −:data:`MAX_THETA_DEG` to +:data:`MAX_THETA_DEG`
    in the plane of ``v``."""
    v = view_direction(theta_view_deg)
    theta_max = math.radians(MAX_THETA_DEG)
    theta = np.linspace(-theta_max, theta_max, int(n))
    l = np.stack([np.sin(theta), np.zeros_like(theta), np.cos(theta)], axis=-1)
    values = channel_values(model.eval(l=l, v=v), channel)
    if cos:
        values = values * np.maximum(np.cos(theta), 0.0)
    return PolarSlice(theta=theta, values=values, v=v)


# --- 3-D lobe -------------------------------------------------------------------------------------

@dataclass
class Lobe3D:
    """The surface r(ω)·ω over the upper hemisphere of ``l`` directions.

    ``theta``/``phi`` are the grid (radians, shape ``(n_theta, n_phi)``), ``omega`` the unit
    directions ``(n_theta, n_phi, 3)``, ``radius`` the channel value (1/sr) there.
    """

    theta: np.ndarray
    phi: np.ndarray
    omega: np.ndarray
    radius: np.ndarray
    v: np.ndarray

    def points(self, radius: np.ndarray | None = None) -> np.ndarray:
        """The surface points r·ω, ``(n_theta, n_phi, 3)`` (with another radius, e.g. a log one)."""
        r = self.radius if radius is None else radius
        return self.omega * r[..., None]


def lobe_3d_data(model: BRDF, *, theta_view_deg: float = 45.0, cos: bool = False,
                 channel: str = "luminance", n_theta: int = 31, n_phi: int = 61) -> Lobe3D:
    """Sample r(ω) = f(l=ω, v) (× cosθ_l with ``cos``) on a θ–φ grid of the upper hemisphere
    (θ up to :data:`MAX_THETA_DEG`)."""
    v = view_direction(theta_view_deg)
    theta, phi = np.meshgrid(np.linspace(0.0, math.radians(MAX_THETA_DEG), int(n_theta)),
                             np.linspace(0.0, 2.0 * math.pi, int(n_phi)), indexing="ij")
    omega = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=-1)
    radius = channel_values(model.eval(l=omega, v=v), channel)
    if cos:
        radius = radius * np.maximum(omega[..., 2], 0.0)
    return Lobe3D(theta=theta, phi=phi, omega=omega, radius=radius, v=v)


# --- θh/θd slice ----------------------------------------------------------------------------------

@dataclass
class HalfDiffSlice:
    """Burley's (2012) θh/θd image at a fixed φd.

    ``values[i, j]`` is the channel of f at θd = ``theta_d_deg[i]``, θh = ``theta_h_deg[j]``
    (pixel centres, degrees); ``l`` and ``v`` are the directions used, ``(n, n, 3)``.
    """

    theta_h_deg: np.ndarray
    theta_d_deg: np.ndarray
    phi_d_deg: float
    values: np.ndarray
    l: np.ndarray
    v: np.ndarray

    @property
    def below_horizon(self) -> np.ndarray:
        """Pixels where ``l`` or ``v`` is at or below the horizon (f is 0 there by definition)."""
        return (self.l[..., 2] <= 0.0) | (self.v[..., 2] <= 0.0)


#: Codes of :func:`half_diff_mask`.
SHOWN, BELOW_FLOOR, BELOW_HORIZON = 0, 1, 2


def half_diff_mask(s: HalfDiffSlice, floor: float) -> np.ndarray:
    """What each pixel of a θh/θd slice shows on a log colour scale from ``floor`` (f_floor):
    :data:`SHOWN`, :data:`BELOW_FLOOR` (f < f_floor, 0 included: a log scale has no colour for it)
    or :data:`BELOW_HORIZON` (``l`` or ``v`` below the horizon, where f is 0 by definition)."""
    codes = np.where(s.values < floor, BELOW_FLOOR, SHOWN)
    return np.where(s.below_horizon, BELOW_HORIZON, codes)


def masked_from_theta_h(s: HalfDiffSlice, codes: np.ndarray) -> float | None:
    """The smallest θh (degrees, pixel edge) beyond which every pixel is below f_floor, or None.
    With ``codes`` a boolean array instead, beyond which every pixel is True."""
    full = np.all(codes == BELOW_FLOOR if codes.dtype != bool else codes, axis=0)  # columns are θh
    if not full[-1]:
        return None
    j = len(full) - 1
    while j > 0 and full[j - 1]:
        j -= 1
    step = s.theta_h_deg[1] - s.theta_h_deg[0] if len(s.theta_h_deg) > 1 else 90.0
    return float(s.theta_h_deg[j] - 0.5 * step)


def half_diff_directions(theta_h: np.ndarray, theta_d: np.ndarray, phi_d: float) -> tuple[np.ndarray, np.ndarray]:
    """``l`` and ``v`` from half/difference angles (radians), with φh = 0.

    The difference vector d = (sinθd cosφd, sinθd sinφd, cosθd) is given in the frame where the
    half vector is the pole; rotating that frame by θh about y puts h at (sin θh, 0, cos θh).
    ``l`` is d rotated, ``v`` its mirror image about h.
    """
    st_d, ct_d = np.sin(theta_d), np.cos(theta_d)
    dx, dy, dz = st_d * math.cos(phi_d), st_d * math.sin(phi_d), ct_d
    sh, ch = np.sin(theta_h), np.cos(theta_h)

    def rot_y(x, y, z):
        return np.stack(np.broadcast_arrays(x * ch + z * sh, y, -x * sh + z * ch), axis=-1)

    return rot_y(dx, dy, dz), rot_y(-dx, -dy, dz)


def half_diff_slice_data(model: BRDF, *, phi_d_deg: float = 90.0, channel: str = "luminance",
                         n: int = 90) -> HalfDiffSlice:
    """Sample ``model`` on an ``n`` × ``n`` grid of θh, θd in [0°, 90°] (pixel centres) at φd.

    φd = 90° (the default, Burley's choice) keeps both directions above the horizon everywhere;
    elsewhere f is 0 where ``l`` or ``v`` dips below it.
    """
    phi_d_deg = check_range("phi_d_deg", phi_d_deg, 0.0, 360.0)
    centres = (np.arange(int(n)) + 0.5) * (90.0 / int(n))
    th, td = np.meshgrid(np.radians(centres), np.radians(centres), indexing="xy")  # rows: θd, columns: θh
    l, v = half_diff_directions(th, td, math.radians(phi_d_deg))
    values = channel_values(model.eval(l=l, v=v), channel)
    return HalfDiffSlice(theta_h_deg=centres, theta_d_deg=centres.copy(), phi_d_deg=phi_d_deg,
                         values=values, l=l, v=v)


# --- directional albedo ---------------------------------------------------------------------------

@dataclass
class AlbedoCurve:
    """Directional albedo (unitless, the chosen channel) against the view angle in degrees."""

    theta_deg: np.ndarray
    albedo: np.ndarray


def albedo_curve_data(model: BRDF, *, theta_deg=None, channel: str = "luminance",
                      quadrature: tuple[tuple[str, float], ...] = ()) -> AlbedoCurve:
    """The directional albedo at each view angle, by the hemisphere toolbox's quadrature
    (:func:`brdfkit.brdf.hemisphere.directional_albedo`, the number the renderers and checks use).
    ``quadrature``: that function's rule settings as ``(name, value)`` pairs (``nodes``,
    ``resolution``, ``uniform``; its defaults when empty), for a view that needs fewer digits."""
    raw = ALBEDO_THETAS_DEG if theta_deg is None else theta_deg
    raw = raw.tolist() if isinstance(raw, np.ndarray) else raw  # Python numbers, for the messages
    if not isinstance(raw, Sequence) or isinstance(raw, str) or not raw:
        raise UserError(f"theta_deg: expected a non-empty list of angles in degrees, got {quote(theta_deg)}")
    thetas = np.array([check_range("theta_deg", t, 0.0, MAX_THETA_DEG) for t in raw])
    if quadrature:
        from ..brdf.hemisphere import directional_albedos

        rgb = directional_albedos(model, np.radians(thetas), **dict(quadrature))
    else:
        rgb = np.array([model.directional_albedo(math.radians(t)) for t in thetas])
    return AlbedoCurve(theta_deg=thetas.copy(), albedo=channel_values(rgb, channel))


# --- lit sphere -----------------------------------------------------------------------------------

@dataclass
class LitSphere:
    """A sphere seen from +z (orthographic), lit by one directional light.

    ``radiance`` is linear RGB in W/(m²·sr), float32 ``(size, size, 3)``, 0 off the sphere;
    ``mask`` marks the pixels on it; ``light`` is the world direction toward the light.
    """

    radiance: np.ndarray
    mask: np.ndarray
    light: np.ndarray


def light_direction(theta_deg: float, phi_deg: float) -> np.ndarray:
    """World direction toward the light: ``theta_deg`` from the view axis +z, ``phi_deg`` in the
    image plane counter-clockwise from +x (image right; 90° is up)."""
    t = math.radians(check_range("light_theta_deg", theta_deg, 0.0, 180.0))
    p = math.radians(check_range("light_phi_deg", phi_deg, -360.0, 360.0))
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


def lit_sphere_data(model: BRDF, *, light_theta_deg: float = 45.0, light_phi_deg: float = 135.0,
                    size: int = 128) -> LitSphere:
    """Radiance L = f(l, v)·E·max(n·l, 0) of each visible point of a unit sphere.

    Camera: orthographic along −z (so v = +z in the world); light: directional with irradiance
    :data:`SPHERE_IRRADIANCE` from :func:`light_direction`.  Each pixel is shaded by the one
    illumination sum, :func:`brdfkit.brdf.classic.classic_illumination` (no ambient term).
    """
    from ..brdf.classic import classic_illumination

    size = int(check_range("size", size, 2, 4096))
    c = (np.arange(size) + 0.5) * (2.0 / size) - 1.0
    x, y = np.meshgrid(c, -c, indexing="xy")  # image rows run top (+y) to bottom
    r2 = x * x + y * y
    mask = r2 < 1.0
    n = np.stack([x, y, np.sqrt(np.maximum(1.0 - r2, 0.0))], axis=-1)[mask]
    light = light_direction(light_theta_deg, light_phi_deg)
    radiance = np.zeros((size, size, 3))
    radiance[mask] = classic_illumination(n, np.array([0.0, 0.0, 1.0]), [(light, SPHERE_IRRADIANCE)],
                                          ka=0.0, ia=0.0, model=model)
    return LitSphere(radiance=radiance.astype(np.float32), mask=mask, light=light)


def auto_exposure(spheres: Sequence[LitSphere]) -> float:
    """The ``auto`` exposure of the lit spheres, in stops: the one that maps the largest channel of
    the brightest pixel of them all to 1, so no pixel clips (one exposure for all, so the spheres
    compare); 0 when every sphere is black.  Kept within the display transform's range."""
    from ..display import MAX_ABS_EXPOSURE

    peak = max(float(np.max(s.radiance)) for s in spheres)
    if not peak > 0:
        return 0.0
    # Rounded down to 1/100 stop for the label, so the rounding never pushes the peak over 1.
    stops = math.floor(-math.log2(peak) * 100.0) / 100.0
    return float(min(max(stops, -MAX_ABS_EXPOSURE), MAX_ABS_EXPOSURE))


#: Default angles of the fixed directions, degrees, of ``brdfkit plot`` and ``brdfkit explore`` (the light's φ
#: and the slice's φd: their functions' defaults).
THETA_VIEW_DEG, THETA_LIGHT_DEG = 45.0, 45.0
PHI_LIGHT_DEG = inspect.signature(lit_sphere_data).parameters["light_phi_deg"].default
PHI_D_DEG = inspect.signature(half_diff_slice_data).parameters["phi_d_deg"].default
