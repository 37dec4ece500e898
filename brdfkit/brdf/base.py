"""The interface every BRDF implements, and the parameter checks they share.

Conventions (DESIGN.md): local shading frame with the normal at +z; ``l``
points to the light, ``v`` to the viewer, both away from the surface.
``eval`` returns f in 1/sr *without* the cosine; directions below the horizon
give exactly 0 and pdf 0.

A model implements three kernels written against an ``ops`` namespace
(:mod:`brdfkit.brdf.ops`): ``_eval(ops, l, v)`` → RGB, ``_pdf(ops, l, v)`` →
scalar and ``_sample_dir(ops, v, u1, u2)`` → direction.  The sample weight
f·cosθ/pdf is derived here once, from the same ``_eval`` and ``_pdf``, so
the three can never disagree.  The public numpy methods wrap the kernels for
float64 arrays; the Mitsuba plugin calls the same kernels with Dr.Jit arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .ops import NP
from .spec import Specced


@dataclass
class Sample:
    """A sampled direction ``l`` with its weight f·cosθ/pdf (RGB) and its solid-angle pdf."""

    l: np.ndarray
    weight: np.ndarray
    pdf: np.ndarray


class BRDF(Specced):
    """Base class: parameter storage, numpy wrappers, sample weights, specs."""

    spec_key = "model"

    #: The name under which :func:`brdfkit.brdf.from_spec` knows the model.
    model: ClassVar[str] = ""
    #: True for forms that are reciprocal and energy conserving (the classic forms are not).
    physically_based: ClassVar[bool] = True
    #: Lobes in Mitsuba's terms: "diffuse", "glossy" or both.
    lobes: ClassVar[tuple[str, ...]] = ()

    # --- kernels (generic over ops) -------------------------------------------------
    def _eval(self, ops, l, v):
        raise NotImplementedError

    def _pdf(self, ops, l, v):
        raise NotImplementedError

    def _sample_dir(self, ops, v, u1, u2):
        raise NotImplementedError

    def _sample(self, ops, v, u1, u2):
        """Direction, weight f·cosθ/pdf and pdf; weight 0 and pdf 0 for a rejected sample."""
        l = self._sample_dir(ops, v, u1, u2)
        pdf = self._pdf(ops, l, v)
        f = self._eval(ops, l, v)
        ok = pdf > 0
        weight = ops.where_rgb(ok, f * ops.rgb(ops.maximum(ops.z(l), 0.0) / ops.where(ok, pdf, 1.0)), 0.0)
        return l, weight, ops.where(ok, pdf, 0.0)

    # --- public numpy API ---------------------------------------------------------------
    def eval(self, l=None, v=None) -> np.ndarray:
        """f(l, v) in 1/sr without the cosine, RGB, for directions of shape ``(..., 3)``."""
        l, v = _directions(l=l, v=v)
        with np.errstate(all="ignore"):
            return np.broadcast_to(self._eval(NP, l, v), l.shape).copy()

    def pdf(self, l=None, v=None) -> np.ndarray:
        """Solid-angle density of :meth:`sample` producing ``l`` given ``v``."""
        l, v = _directions(l=l, v=v)
        with np.errstate(all="ignore"):
            return np.broadcast_to(self._pdf(NP, l, v), l.shape[:-1]).copy()

    def sample(self, v=None, u=None) -> Sample:
        """Sample ``l`` given ``v`` from uniform numbers ``u`` in [0, 1)², shape ``(..., 2)``."""
        v = _as_dirs("v", v)
        u = np.asarray(u, dtype=np.float64)
        if u.shape[-1:] != (2,):
            raise ValueError(f"u: expected shape (..., 2) of numbers in [0, 1), got shape {u.shape}")
        shape = np.broadcast_shapes(v.shape[:-1], u.shape[:-1])
        v, u = np.broadcast_to(v, shape + (3,)), np.broadcast_to(u, shape + (2,))
        with np.errstate(all="ignore"):
            l, w, p = self._sample(NP, v, u[..., 0], u[..., 1])
        return Sample(l=l, weight=np.broadcast_to(w, l.shape).copy(), pdf=np.broadcast_to(p, l.shape[:-1]).copy())

    def directional_albedo(self, theta_v: float, n: int = 200_000, seed: int = 0) -> np.ndarray:
        """Directional albedo ∫ f cosθ dω for a view at ``theta_v`` radians (Monte Carlo, importance sampled)."""
        rng = np.random.default_rng(seed)
        v = np.array([math.sin(theta_v), 0.0, math.cos(theta_v)])
        s = self.sample(v, rng.random((n, 2)))
        return s.weight.mean(axis=0)

    # --- parameters -----------------------------------------------------------------------
    def params(self) -> dict[str, Any]:
        """The constructor arguments (plain Python values) that rebuild this model."""
        raise NotImplementedError


# --- checks shared by all constructors -------------------------------------------------------

def _as_dirs(name: str, x) -> np.ndarray:
    if x is None:
        raise TypeError(f"{name}: a direction array of shape (..., 3) is required")
    a = np.asarray(x, dtype=np.float64)
    if a.shape[-1:] != (3,):
        raise ValueError(f"{name}: expected shape (..., 3), got shape {a.shape}")
    return a


def _directions(l, v) -> tuple[np.ndarray, np.ndarray]:
    return tuple(np.broadcast_arrays(_as_dirs("l", l), _as_dirs("v", v)))


def check_rgb(name: str, value, lo: float = 0.0, hi: float = math.inf) -> tuple[float, float, float]:
    """A colour parameter: one number or three, each finite and in [lo, hi]."""
    allowed = f"one number or 3 numbers in [{lo:g}, {hi:g}]"
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {allowed}, got {value!r}") from None
    if arr.size == 1:
        arr = np.repeat(arr, 3)
    if arr.size != 3 or not np.all(np.isfinite(arr)) or np.any(arr < lo) or np.any(arr > hi):
        raise ValueError(f"{name}: expected {allowed}, got {value!r}")
    return tuple(float(x) for x in arr)


def check_scalar(name: str, value, lo: float, hi: float = math.inf, *, lo_open: bool = False) -> float:
    """A real parameter in [lo, hi] (or (lo, hi] with ``lo_open``)."""
    bracket = "(" if lo_open else "["
    allowed = f"a number in {bracket}{lo:g}, {hi:g}]"
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {allowed}, got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(x) or x > hi or x < lo or (lo_open and x == lo):
        raise ValueError(f"{name}: expected {allowed}, got {value!r}")
    return x


def check_choice(name: str, value, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"{name}: expected one of {', '.join(map(repr, allowed))}, got {value!r}")
    return value


# --- sampling warps shared by the models -----------------------------------------------------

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


def to_world(ops, axis, d):
    """Rotate ``d`` (given about +z) into the frame whose z axis is the unit vector ``axis``.

    Duff et al. 2017's branchless orthonormal basis; exact for axis = ±z.
    """
    ax, ay, az = ops.x(axis), ops.y(axis), ops.z(axis)
    sign = ops.where(az >= 0, 1.0, -1.0)
    a = -1.0 / (sign + az)
    b = ax * ay * a
    s = ops.vec(1.0 + sign * ax * ax * a, sign * b, -sign * ax)
    t = ops.vec(b, sign + ay * ay * a, -ay)
    dx, dy, dz = ops.x(d), ops.y(d), ops.z(d)
    return ops.scale(s, dx) + ops.scale(t, dy) + ops.scale(axis, dz)


def pick_lobe(u1, p_first: float):
    """Split one uniform number into a lobe choice (first with probability ``p_first``) and a fresh uniform."""
    first = u1 < p_first
    u_first = u1 / max(p_first, 1e-300)
    u_second = (u1 - p_first) / max(1.0 - p_first, 1e-300)
    return first, u_first, u_second
