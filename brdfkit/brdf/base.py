"""The interface every BRDF implements.

Conventions (DESIGN.md): local shading frame with the normal at +z; ``l``
points to the light, ``v`` to the viewer, both away from the surface.
f is in 1/sr *without* the cosine; directions below the horizon give exactly
0 and pdf 0.

**Kernels** (generic over an ``ops`` namespace, :mod:`brdfkit.brdf.ops`: numpy float64 or the
Dr.Jit arrays of the Mitsuba variant) — the one interface every renderer shades through:

- :meth:`BRDF.f_cos` ``(ops, l, v)`` → f·max(cosθl, 0), RGB: what a light sample multiplies
  (the local renderer, the Mitsuba plugin's ``eval``, the lit-sphere plot);
- :meth:`BRDF.density` ``(ops, l, v)`` → the solid-angle pdf of :meth:`sample_f`;
- :meth:`BRDF.sample_f` ``(ops, v, u_lobe, u1, u2)`` → ``(l, weight, pdf)`` with weight
  f·cosθ/pdf, derived here once from the same f and pdf so the three can never disagree.
  ``u_lobe`` chooses the lobe (Mitsuba's 1-D ``sample1``), ``(u1, u2)`` the direction.

A model supplies three hooks: ``_eval(ops, l, v)`` → RGB f, ``_pdf(ops, l, v)`` → scalar and
``_sample_dir(ops, v, u_lobe, u1, u2)`` → direction.  Only this module calls them.

**numpy API** (float64, checked inputs): :meth:`BRDF.eval`, :meth:`BRDF.pdf`,
:meth:`BRDF.sample`, :meth:`BRDF.directional_albedo`.  Directions must be finite unit vectors
(within :data:`UNIT_NORM_TOL`); anything else is a ``ValueError`` naming the argument.  The Dr.Jit
kernels assume the same (unit, finite) and are not checked: the renderers pass Mitsuba's own
normalised directions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from . import hemisphere
from .ops import NP
from .spec import Specced
from brdfkit.errors import quote

#: A numpy direction whose length differs from 1 by more than this is refused (not silently used:
#: an unnormalised l gives a cosine power of the wrong base, e.g. 2.2e12 for |l| = 2).  float32
#: round-off of a unit vector is ~1e-7.
UNIT_NORM_TOL = 1e-5
#: A pdf above this has overflowed (or is about to overflow) float32 — a glossy lobe seen within
#: ~1e-35 of the horizon: such a direction is treated as never sampled (pdf 0, weight 0), the same
#: in ``density`` and ``sample_f`` so that a path tracer's MIS never meets inf/inf.
PDF_OVERFLOW = 1e38
#: The lobe-selection floor: where a model has two lobes, each is sampled at least this often, so
#: the mixture's pdf is positive wherever its f is (the lobe weights are heuristics, not bounds).
P_LOBE_MIN = 0.1


@dataclass
class Sample:
    """A sampled direction ``l`` with its weight f·cosθ/pdf (RGB) and its solid-angle pdf."""

    l: np.ndarray
    weight: np.ndarray
    pdf: np.ndarray


def lobe_probability(w_first: float, w_second: float) -> float:
    """The one lobe-selection policy: the probability of sampling the first of two lobes.

    ``w_first``/``w_second`` are the lobes' weights (their luminance albedo at normal incidence,
    as each model estimates it).  A lobe of weight 0 is never sampled; otherwise the share is
    kept in [:data:`P_LOBE_MIN`, 1 − :data:`P_LOBE_MIN`].
    """
    if not w_first > 0:
        return 0.0
    if not w_second > 0:
        return 1.0
    return float(min(max(w_first / (w_first + w_second), P_LOBE_MIN), 1.0 - P_LOBE_MIN))


class BRDF(Specced):
    """Base class: the public kernels, the numpy wrappers, specs."""

    spec_key = "model"

    #: The name under which :func:`brdfkit.brdf.from_spec` knows the model.
    model: ClassVar[str] = ""
    #: True for forms meant to be energy conserving (the classic and approximate forms are not).
    physically_based: ClassVar[bool] = True
    #: Lobes in Mitsuba's terms: "diffuse", "glossy" or both.
    lobes: ClassVar[tuple[str, ...]] = ()
    #: Probability that :meth:`sample_f` samples the diffuse lobe (see :func:`lobe_probability`).
    p_diffuse: float = 1.0

    # --- what a model supplies ---------------------------------------------------------------
    def _eval(self, ops, l, v):
        raise NotImplementedError

    def _pdf(self, ops, l, v):
        raise NotImplementedError

    def _sample_dir(self, ops, v, u_lobe, u1, u2):
        raise NotImplementedError

    # --- the public kernels (generic over ops) ------------------------------------------------
    def f_cos(self, ops, l, v):
        """f(l, v)·max(cosθl, 0), RGB: the reflected radiance per unit incident irradiance-at-normal."""
        return self._eval(ops, l, v) * ops.rgb(ops.maximum(ops.z(l), 0.0))

    def density(self, ops, l, v):
        """The solid-angle density with which :meth:`sample_f` produces ``l`` given ``v``."""
        p = self._pdf(ops, l, v)
        return ops.where(p < PDF_OVERFLOW, p, 0.0)

    def sample_f(self, ops, v, u_lobe, u1, u2):
        """Direction, weight f·cosθ/pdf and pdf; weight 0 and pdf 0 for a rejected sample."""
        l = self._sample_dir(ops, v, u_lobe, u1, u2)
        pdf = self.density(ops, l, v)
        ok = pdf > 0
        weight = ops.where_rgb(ok, self.f_cos(ops, l, v) / ops.rgb(ops.where(ok, pdf, 1.0)), 0.0)
        return l, weight, ops.where(ok, pdf, 0.0)

    # --- public numpy API ---------------------------------------------------------------------
    def eval(self, l=None, v=None) -> np.ndarray:
        """f(l, v) in 1/sr without the cosine, RGB, for unit directions of shape ``(..., 3)``."""
        l, v = _directions(l=l, v=v)
        with np.errstate(all="ignore"):
            return np.broadcast_to(self._eval(NP, l, v), l.shape).copy()

    def pdf(self, l=None, v=None) -> np.ndarray:
        """Solid-angle density of :meth:`sample` producing ``l`` given ``v``."""
        l, v = _directions(l=l, v=v)
        with np.errstate(all="ignore"):
            return np.broadcast_to(self.density(NP, l, v), l.shape[:-1]).copy()

    def sample(self, v=None, u=None) -> Sample:
        """Sample ``l`` given ``v`` from uniform numbers ``u`` in [0, 1).

        ``u`` has shape ``(..., 3)`` — the lobe choice, then the 2-D direction sample, as a
        path tracer passes them — or ``(..., 2)``, in which case the lobe is chosen with
        ``u[..., 0]`` and that number is stretched back onto [0, 1) for the direction
        (:func:`split_lobe_sample`), so a stratified 2-D pattern stays stratified in each lobe.
        """
        v = _as_dirs("v", v)
        u = _as_unit_square("u", u)
        shape = np.broadcast_shapes(v.shape[:-1], u.shape[:-1])
        v, u = np.broadcast_to(v, shape + (3,)), np.broadcast_to(u, shape + u.shape[-1:])
        if u.shape[-1] == 3:
            ul, u1, u2 = u[..., 0], u[..., 1], u[..., 2]
        else:
            ul, u1, u2 = u[..., 0], split_lobe_sample(u[..., 0], self.p_diffuse), u[..., 1]
        with np.errstate(all="ignore"):
            l, w, p = self.sample_f(NP, v, ul, u1, u2)
        return Sample(l=l, weight=np.broadcast_to(w, l.shape).copy(), pdf=np.broadcast_to(p, l.shape[:-1]).copy())

    def directional_albedo(self, theta_v: float) -> np.ndarray:
        """ρ(v) = ∫ f cosθ dω (RGB) for a view at ``theta_v`` radians (:func:`hemisphere.directional_albedo`)."""
        return hemisphere.directional_albedo(self, float(theta_v))

    @property
    def reciprocal(self) -> bool:
        """Whether f(l, v) = f(v, l) is claimed: every form but the classic ones (defined per unit
        incident light) and Turquin's energy compensation (a factor that depends on v alone)."""
        return getattr(self, "form", None) != "classic"

    def lobe_width(self, mu: float) -> float | None:
        """The angular width (radians, in l) of the model's narrowest lobe about the mirror direction
        for a view of cosine ``mu``, so quadratures can resolve it; None when there is no narrow lobe."""
        return None

    # --- parameters ---------------------------------------------------------------------------
    def params(self) -> dict[str, Any]:
        """The constructor arguments (plain Python values) that rebuild this model."""
        raise NotImplementedError


def split_lobe_sample(u, p_first: float):
    """Stretch ``u`` (which chose the first lobe where ``u < p_first``) back onto [0, 1) per lobe."""
    first = u < p_first
    a = u / max(p_first, 1e-300)
    b = (u - p_first) / max(1.0 - p_first, 1e-300)
    return np.where(first, a, b)


def pick_lobe(ops, u_lobe, p_first: float):
    """True where the first lobe is chosen (probability ``p_first``)."""
    return u_lobe < p_first


# --- checks of the numpy entry points ---------------------------------------------------------

def _as_dirs(name: str, x) -> np.ndarray:
    if x is None:
        raise TypeError(f"{name}: a direction array of shape (..., 3) is required")
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected an array of unit directions of shape (..., 3), got {quote(x)}") from None
    if a.shape[-1:] != (3,):
        raise ValueError(f"{name}: expected shape (..., 3), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or Inf; expected finite unit directions")
    norm = np.sqrt(np.sum(a * a, axis=-1))
    bad = np.abs(norm - 1.0) > UNIT_NORM_TOL
    if np.any(bad):
        flat, lengths = a.reshape(-1, 3), norm.reshape(-1)
        k = int(np.flatnonzero(bad.reshape(-1))[0])
        raise ValueError(f"{name}: expected unit directions (|{name}| = 1 within {UNIT_NORM_TOL:g}), got "
                         f"{np.round(flat[k], 6).tolist()} of length {float(lengths[k]):.6g}; normalise it first")
    return a


def _as_unit_square(name: str, x) -> np.ndarray:
    try:
        u = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected numbers in [0, 1) of shape (..., 2) or (..., 3), got {quote(x)}") from None
    if u.shape[-1:] not in ((2,), (3,)):
        raise ValueError(f"{name}: expected shape (..., 2) or (..., 3) of numbers in [0, 1), got shape {u.shape}")
    if not (np.all(np.isfinite(u)) and np.all(u >= 0.0) and np.all(u <= 1.0)):
        raise ValueError(f"{name}: expected numbers in [0, 1), got values outside it (or NaN)")
    return u


def _directions(l, v) -> tuple[np.ndarray, np.ndarray]:
    return tuple(np.broadcast_arrays(_as_dirs("l", l), _as_dirs("v", v)))
