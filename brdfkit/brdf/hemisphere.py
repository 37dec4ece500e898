"""The hemisphere toolbox: directions, frames, reflection, sampling warps, quadrature and albedo.

Everything brdfkit does *over the hemisphere of directions* is stated here once and used by
the models, the renderers, the plots and the validation:

=============================  ==============================================================
:func:`direction`              the unit vector at (θ, φ) about +z (numpy)
:func:`upper_directions`       random directions on the upper hemisphere, a share grazing
:func:`reflect`                2(w·m)m − w, the mirror of ``w`` about a unit normal ``m``
:func:`mirror`                 the mirror about the normal +z (the lecture's r = 2(n·l)n − l)
:func:`to_world`, :func:`to_local`  the orthonormal frame about a unit axis (Duff et al. 2017)
:func:`square_to_cosine_hemisphere`, :func:`square_to_cosine_power`, :func:`cosine_power_pdf`
                               the sampling warps the models share
:func:`hemisphere_quadrature`  deterministic nodes and weights over the upper hemisphere
:func:`directional_albedo`     ρ(v) = ∫ f(l, v) cosθl dω, by that quadrature
:func:`directional_albedos`    the same at several view angles, one model evaluation
=============================  ==============================================================

Conventions (DESIGN.md): the local frame has the normal at +z; directions are unit vectors
pointing away from the surface.  The ``ops`` functions are written once against
:mod:`brdfkit.brdf.ops` and run on numpy float64 and Dr.Jit alike; the others are numpy.
"""

from __future__ import annotations

import functools
import math

import numpy as np

#: Below this sin θ an axis is taken as the normal itself (the frame about it is then arbitrary).
POLE_EPS = 1e-12
#: :func:`directional_albedo`'s quadrature: Gauss–Legendre nodes per panel, uniform panels per axis,
#: and the geometric refinement toward the mirror direction — breakpoints at distances (π/2)·2⁻ʲ
#: down to ALBEDO_RESOLUTION × the model's narrowest lobe width (:meth:`BRDF.lobe_width`), with at
#: least ALBEDO_DEPTH[0] and at most ALBEDO_DEPTH[1] levels.  Measured against a converged rule
#: (8 nodes, resolution 1e-3): within 3e-7 relative for GGX α 0.01–1 and Phong / Blinn-Phong up to
#: exponent 1000, θv 0–89.9° (``tests/brdf/test_hemisphere.py``), at about 10 ms per view.
ALBEDO_NODES = 6
ALBEDO_UNIFORM_PANELS = 8
ALBEDO_RESOLUTION = 1e-2
ALBEDO_DEPTH = (6, 48)


# --- directions ---------------------------------------------------------------------------------

def direction(theta: float, phi: float = 0.0) -> np.ndarray:
    """The unit vector at polar angle ``theta`` and azimuth ``phi`` (radians) about +z."""
    return np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])


def upper_directions(n: int, rng: np.random.Generator, *, grazing_share: float = 0.0,
                     grazing_cos_max: float = 1e-2) -> np.ndarray:
    """``n`` directions on the upper hemisphere, uniform in solid angle, a ``grazing_share`` of
    them with cosθ drawn from [0, ``grazing_cos_max``] instead (where cosines are tiny)."""
    n_graze = int(n * grazing_share)
    cos_t = np.concatenate([rng.random(n - n_graze), rng.random(n_graze) * grazing_cos_max])
    phi = rng.random(n) * 2.0 * math.pi
    sin_t = np.sqrt(np.maximum(1.0 - cos_t * cos_t, 0.0))
    return np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=-1)


def reflect(ops, w, m):
    """Mirror ``w`` about the unit normal ``m``: 2(w·m)m − w."""
    return ops.scale(m, 2.0 * ops.dot(w, m)) - w


def mirror(ops, d):
    """Mirror ``d`` about the normal +z: r = 2(n·d)n − d (exact: only the signs of x and y change)."""
    return ops.vec(-ops.x(d), -ops.y(d), ops.z(d))


def _basis(ops, axis):
    """Duff et al. 2017's branchless orthonormal basis (s, t) about the unit ``axis``; exact for ±z."""
    ax, ay, az = ops.x(axis), ops.y(axis), ops.z(axis)
    sign = ops.where(az >= 0, 1.0, -1.0)
    a = -1.0 / (sign + az)
    b = ax * ay * a
    s = ops.vec(1.0 + sign * ax * ax * a, sign * b, -sign * ax)
    t = ops.vec(b, sign + ay * ay * a, -ay)
    return s, t


def to_world(ops, axis, d):
    """Rotate ``d`` (given about +z) into the frame whose z axis is the unit vector ``axis``."""
    s, t = _basis(ops, axis)
    return ops.scale(s, ops.x(d)) + ops.scale(t, ops.y(d)) + ops.scale(axis, ops.z(d))


def to_local(ops, axis, d):
    """The inverse of :func:`to_world`: world direction ``d`` in the frame about ``axis`` (axis → +z)."""
    s, t = _basis(ops, axis)
    return ops.vec(ops.dot(d, s), ops.dot(d, t), ops.dot(d, axis))


# --- sampling warps ------------------------------------------------------------------------------

def square_to_cosine_hemisphere(ops, u1, u2):
    """Cosine-weighted direction about +z (Shirley–Chiu concentric disk, lifted); pdf cosθ/π."""
    a, b = 2.0 * u1 - 1.0, 2.0 * u2 - 1.0
    steep = ops.abs(a) < ops.abs(b)
    r = ops.where(steep, b, a)
    rp = ops.where(steep, a, b)
    phi = (0.25 * math.pi) * rp / ops.where(r == 0, 1.0, r)
    phi = ops.where(steep, 0.5 * math.pi - phi, phi)
    dx, dy = r * ops.cos(phi), r * ops.sin(phi)
    return ops.vec(dx, dy, ops.safe_sqrt(1.0 - dx * dx - dy * dy))


def square_to_cosine_power(ops, u1, u2, exponent: float):
    """Direction about +z with density (n+1)/(2π)·cos^n θ (n = ``exponent``)."""
    cos_t = ops.powr(1.0 - u1, 1.0 / (exponent + 1.0))
    sin_t = ops.safe_sqrt(1.0 - cos_t * cos_t)
    phi = 2.0 * math.pi * u2
    return ops.vec(sin_t * ops.cos(phi), sin_t * ops.sin(phi), cos_t)


def cosine_power_pdf(ops, cos_t, exponent: float):
    """Density of :func:`square_to_cosine_power` at a direction with cosine ``cos_t``."""
    return ops.where(cos_t > 0, (exponent + 1.0) / (2.0 * math.pi) * ops.powr(cos_t, exponent), 0.0)


# --- deterministic quadrature over the upper hemisphere -------------------------------------------

def hemisphere_quadrature(v: np.ndarray, *, n_theta: int = 24, n_phi: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``l`` (N, 3) and weights (N,) integrating over the upper hemisphere in solid angle.

    The polar coordinates are taken about the mirror direction of ``v``, where glossy lobes
    peak: θ′ is split into geometric panels (finer toward the axis, down to π·2⁻¹⁶ rad) with
    Gauss–Legendre nodes in each, and each ring of constant θ′ is integrated in φ′ over exactly
    its part above the horizon (computed in closed form), so the cut at the horizon never falls
    inside a quadrature cell.  Smooth integrands converge fast; a lobe of angular width w is
    resolved while n_phi ≫ 2π·(offset from the axis)/w.
    """
    v = np.asarray(v, dtype=np.float64)
    c = np.array([-v[0], -v[1], v[2]]) / np.linalg.norm(v)
    theta_c = math.acos(min(max(c[2], -1.0), 1.0))
    sin_c = math.sin(theta_c)
    if sin_c < POLE_EPS:
        e1 = np.array([1.0, 0.0, 0.0])
    else:
        e1 = np.array([0.0, 0.0, 1.0]) - c[2] * c
        e1 /= np.linalg.norm(e1)
    e2 = np.cross(c, e1)  # horizontal: e2·z = 0, so l·z = cosθ′ c_z + sinθ′ cosφ′ e1_z
    top = math.pi / 2 + theta_c  # rings beyond this lie wholly below the horizon
    breaks = {0.0, top, math.pi / 2 - theta_c} | {math.pi * 2.0 ** -k for k in range(1, 17)}
    breaks = np.array(sorted(b for b in breaks if 0.0 <= b <= top))
    gx, gw = gauss_legendre(n_theta)
    th, wth = [], []
    for a, b in zip(breaks[:-1], breaks[1:]):
        th.append(0.5 * (b - a) * gx + 0.5 * (a + b))
        wth.append(0.5 * (b - a) * gw)
    th, wth = np.concatenate(th), np.concatenate(wth)
    # φ′ half-range of each ring above the horizon: cosθ′ cosθc + sinθ′ sinθc cosφ′ > 0.
    with np.errstate(divide="ignore", invalid="ignore"):
        cos_phi_max = np.where(th + theta_c <= math.pi / 2, -1.0,
                               -np.cos(th) * c[2] / (np.sin(th) * max(sin_c, POLE_EPS)))
    phi_max = np.arccos(np.clip(cos_phi_max, -1.0, 1.0))
    px, pw = gauss_legendre(n_phi)
    phi = phi_max[:, None] * px[None, :]
    w = (wth * np.sin(th) * phi_max)[:, None] * pw[None, :]
    st, ct = np.sin(th)[:, None, None], np.cos(th)[:, None, None]
    l = ct * c + st * (np.cos(phi)[..., None] * e1 + np.sin(phi)[..., None] * e2)
    l = l.reshape(-1, 3)
    w = w.reshape(-1)
    keep = (w > 0) & (l[:, 2] > 0)
    return l[keep], w[keep]


@functools.lru_cache(maxsize=None)
def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n``-point Gauss–Legendre nodes and weights on [−1, 1] (numpy's ``leggauss``, computed once
    per ``n``: it costs ~0.5 ms, as much as a small quadrature's whole model evaluation); read-only."""
    x, w = np.polynomial.legendre.leggauss(int(n))
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


def gauss_panels(breaks, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of ``n``-point Gauss–Legendre on each panel between sorted ``breaks``."""
    x, w = gauss_legendre(n)
    b = np.array(sorted(breaks), dtype=np.float64)
    a, c = b[:-1], b[1:]
    half = 0.5 * (c - a)
    return (half[:, None] * x + (0.5 * (a + c))[:, None]).ravel(), (half[:, None] * w).ravel()


def breaks_toward(peak: float, lo: float, hi: float, depth: int, uniform: int = ALBEDO_UNIFORM_PANELS) -> set[float]:
    """``uniform`` equal panels on [lo, hi], refined geometrically toward ``peak`` (``depth`` halvings)."""
    b = set(np.linspace(lo, hi, uniform + 1).tolist()) | {peak}
    for j in range(1, depth + 1):
        d = (hi - lo) * 2.0 ** -j
        b |= {min(max(peak - d, lo), hi), min(max(peak + d, lo), hi)}
    return b


def directional_albedo(model, theta_v: float, *, nodes: int = ALBEDO_NODES, resolution: float = ALBEDO_RESOLUTION,
                       depth: tuple[int, int] = ALBEDO_DEPTH, uniform: int = ALBEDO_UNIFORM_PANELS) -> np.ndarray:
    """ρ(v) = ∫ f(l, v) cosθl dω over the upper hemisphere (RGB) for a view at ``theta_v`` radians.

    Deterministic, so the ambient table, the plots, the multiple-scattering tables and the
    validation all see the same number for the same model: tensor Gauss–Legendre over
    θl ∈ [0, π/2] and φl ∈ [0, π] (isotropic models are even in φl with v at φ = 0), panels refined
    geometrically toward the mirror direction (θv, π) down to ``resolution`` × the model's lobe
    width there (:meth:`BRDF.lobe_width`; a narrow lobe at grazing view is ≈ 2αμv wide).  The
    horizon is an edge of the domain and f·cosθl vanishes there continuously, so no panel
    straddles a kink.  See :data:`ALBEDO_NODES` for the measured accuracy.
    """
    l, v, weights = _albedo_rule(model, theta_v, nodes, resolution, depth, uniform)
    f = model.eval(l=l, v=np.broadcast_to(v, l.shape))
    return _albedo_sum(f, weights)


def directional_albedos(model, thetas_v, *, nodes: int = ALBEDO_NODES, resolution: float = ALBEDO_RESOLUTION,
                        depth: tuple[int, int] = ALBEDO_DEPTH, uniform: int = ALBEDO_UNIFORM_PANELS) -> np.ndarray:
    """:func:`directional_albedo` at each view angle of ``thetas_v`` (radians), shape ``(n, channels)``:
    the same rule at each, the model evaluated once on all their nodes together (an albedo curve's
    20 angles cost one ``eval`` instead of 20; the sums are the same, to the last bits of ``eval``)."""
    rules = [_albedo_rule(model, t, nodes, resolution, depth, uniform) for t in thetas_v]
    l = np.concatenate([r[0] for r in rules])
    v = np.concatenate([np.broadcast_to(r[1], r[0].shape) for r in rules])
    f = np.asarray(model.eval(l=l, v=v), dtype=np.float64)
    ends = np.cumsum([r[0].shape[0] for r in rules])
    return np.array([_albedo_sum(f[end - r[0].shape[0]:end], r[2]) for r, end in zip(rules, ends)])


def _albedo_rule(model, theta_v, nodes, resolution, depth, uniform) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The nodes l ``(n, 3)``, the view v ``(3,)`` and the weights (× cosθl sinθl, on the θ × φ grid)
    of :func:`directional_albedo`'s rule at ``theta_v``."""
    theta_v = float(theta_v)
    mu = math.cos(theta_v)
    width = model.lobe_width(mu) if hasattr(model, "lobe_width") else None
    if width:
        levels = math.ceil(math.log2((math.pi / 2) / (resolution * max(width, 1e-300))))
    else:
        levels = depth[0]
    levels = int(min(max(levels, depth[0]), depth[1]))
    th, wth = gauss_panels(breaks_toward(theta_v, 0.0, math.pi / 2, levels, uniform), nodes)
    ph, wph = gauss_panels(breaks_toward(math.pi, 0.0, math.pi, levels, uniform), nodes)
    T, P = np.meshgrid(th, ph, indexing="ij")
    st = np.sin(T)
    l = np.stack([st * np.cos(P), st * np.sin(P), np.cos(T)], axis=-1).reshape(-1, 3)
    return l, np.array([math.sin(theta_v), 0.0, mu]), np.cos(T) * st * np.outer(wth, wph)


def _albedo_sum(f, weights: np.ndarray) -> np.ndarray:
    """2 Σ f · weights over the θ × φ grid (the factor 2: φl over [π, 2π] mirrors [0, π])."""
    f = np.asarray(f, dtype=np.float64).reshape(weights.shape + (-1,))
    return 2.0 * np.einsum("ijc,ij->c", f, weights)


__all__ = ["direction", "upper_directions", "reflect", "mirror", "to_world", "to_local",
           "square_to_cosine_hemisphere", "square_to_cosine_power", "cosine_power_pdf",
           "hemisphere_quadrature", "gauss_legendre", "gauss_panels", "breaks_toward", "directional_albedo",
           "directional_albedos"]
