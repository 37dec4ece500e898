"""Plugin = formula: the model through its Mitsuba plugin (float32) against its numpy formula (float64).

Mitsuba runs in float32.  Four steps keep float32 rounding out of the verdict on the
conversion (Mitsuba's wi/wo naming, the cosine, the spec round trip) and on the kernels' Dr.Jit
arithmetic, without letting rounding hide a defect:

1. the float64 formula is evaluated on the *float32-rounded* inputs Mitsuba sees, so input
   rounding is no part of the error;
2. the float32 rounding error at each value is *estimated* (:func:`float32_error_estimate`) from
   the formula alone — never from the plugin's or Dr.Jit's own output, so a wrong Dr.Jit kernel
   cannot declare its own values ill conditioned;
3. where that estimate is below :data:`~brdfkit.validate.tolerances.FLOAT32_WELL_CONDITIONED` the
   plugin is held to ``TOLERANCES["plugin_vs_formula"]`` against float64; everywhere else its
   deviation must stay within ``TOLERANCES["float32_rounding"]`` times the estimate;
4. the conversion itself is measured at every significant value against the same public kernels
   traced directly with Dr.Jit float32 (:func:`~brdfkit.validate.mitsuba_calls.kernels_float32`),
   where everything but the conversion cancels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brdfkit.colour import as_rgb

from brdfkit.brdf import BRDF
from brdfkit.brdf.ops import NP, NumpyOps

from .mitsuba_calls import bsdf_eval_pdf, kernels_float32, load_plugin
from .pairs import plugin_pairs, round_to_float32
from .relative import rel
from .tolerances import FLOAT32_WELL_CONDITIONED, QUICK, Size

#: f·cosθ and pdf below this (1/sr) are too small for a relative comparison to mean anything in
#: float32; there the plugin's value must be negligible too (below 10× this).
F_COS_FLOOR = 1e-6
#: Relative input nudge that moves any float32 by one or two ulps (2⁻²³; 2⁻²⁴ often rounds back).
FLOAT32_NUDGE = 2.0 ** -23
#: Random perturbation patterns per point for the float32 error estimate; each is also applied with
#: every sign flipped (antithetic), so a pattern cannot cancel the emulation's own rounding error:
#: of e + Δ and e − Δ one is at least |e| + |Δ| to first order.
CONDITION_PATTERNS = 2


class Float32Ops(NumpyOps):
    """The numpy namespace computing in float32, to emulate the rounding of the plugin's float32 kernels."""

    name = "numpy-float32"

    @staticmethod
    def rgb(s):
        return np.asarray(s, dtype=np.float32)[..., None]

    @staticmethod
    def color(c):
        return np.asarray(as_rgb(c), dtype=np.float32)

    @staticmethod
    def full_like(x, value):
        return np.full(np.shape(x), value, dtype=np.float32)

    @staticmethod
    def powr(base, exponent: float):
        # Dr.Jit's own float32 power (exp2/log2 based): its error reaches ~1e-4 relative at
        # exponent 1000 even for exact inputs, far above numpy's correctly rounded float32
        # power, and it is float32 arithmetic, not a conversion error, so it counts as rounding.
        from brdfkit.brdf.ops import drjit_ops

        ops = drjit_ops()
        b = np.maximum(np.asarray(base, dtype=np.float32), np.float32(0.0))
        out = np.array(ops.powr(ops.mi.Float(b.reshape(-1)), exponent), dtype=np.float32)
        return out.reshape(b.shape)


#: The namespace functions whose results :class:`RandomRoundingOps` perturbs: every function a
#: kernel calls that is not plain + − × ÷ (which numpy rounds in float32 already).
ROUNDED_FUNCTIONS = ("sqrt", "safe_sqrt", "exp", "log", "sin", "cos", "tan", "acos", "atan2", "erf", "erfinv",
                     "powr", "dot", "cross", "normalize")


class RandomRoundingOps(Float32Ops):
    """:class:`Float32Ops` whose functions' results are each off by ±:data:`FLOAT32_NUDGE` (random signs;
    ``flip`` = −1 replays the same ``rng`` with every sign flipped).

    Monte Carlo arithmetic (Parker 1997) for the operations float32 libraries round less well
    than numpy does (Dr.Jit's fast sqrt, rsqrt and transcendental approximations, fused
    multiply-adds in a dot product): the spread of the result over a few draws shows how much
    the kernel amplifies an ulp-sized error of any of them — at stationary points too, such as
    n·h = 1 at a lobe's peak, where an error of the inputs changes nothing to first order but
    an ulp of the cosine changes cos^1000 by 1e-4.
    """

    def __init__(self, rng: np.random.Generator, flip: float = 1.0):
        self._rng, self._flip = rng, flip
        for name in ROUNDED_FUNCTIONS:
            setattr(self, name, self._rounded(getattr(Float32Ops, name)))

    def _rounded(self, fn):
        def rounded(*args):
            out = np.asarray(fn(*args), dtype=np.float32)
            sign = self._flip * self._rng.choice([-1.0, 1.0], size=out.shape)
            return (out * (1.0 + FLOAT32_NUDGE * sign)).astype(np.float32)

        return rounded


def float32_error_estimate(kernel, l: np.ndarray, v: np.ndarray, ref: np.ndarray, seed: int) -> np.ndarray:
    """The relative error float32 arithmetic alone must be allowed at each point.

    ``kernel(ops, l, v)`` is a public kernel (``model.f_cos`` or ``model.density``); ``ref`` its
    float64 value.  Two estimates, the larger counts, and neither looks at the plugin or the
    Dr.Jit kernels (so a defect there can never make its own point "ill conditioned"):

    - :func:`first_order_error` — how far the float64 function moves when each input coordinate
      is off by :data:`FLOAT32_NUDGE` relative, summed over the coordinates (no cancellation),
      i.e. its condition with respect to rounding of the order of float32's;
    - the kernel evaluated with :class:`RandomRoundingOps` (numpy in float32, so every
      intermediate is rounded as in a float32 kernel, and every function's result off by an ulp
      or two) on inputs nudged by one or two float32 ulps in random directions, the largest
      deviation over :data:`CONDITION_PATTERNS` sign patterns and their negations: rounding
      inside the kernel, including quantities near 1 (a cosine) that float32 resolves only to
      2⁻²⁴ absolute.
    """
    rng = np.random.default_rng(seed + 2)
    worst = first_order_error(kernel, l, v, ref)
    for _ in range(CONDITION_PATTERNS):
        s_l, s_v = rng.choice([-1.0, 1.0], size=l.shape), rng.choice([-1.0, 1.0], size=v.shape)
        ops_seed = int(rng.integers(2**63))
        for flip in (1.0, -1.0):
            pl = (l * (1.0 + FLOAT32_NUDGE * flip * s_l)).astype(np.float32)
            pv = (v * (1.0 + FLOAT32_NUDGE * flip * s_v)).astype(np.float32)
            ops = RandomRoundingOps(np.random.default_rng(ops_seed), flip)
            with np.errstate(all="ignore"):
                got = np.asarray(kernel(ops, pl, pv), dtype=np.float64)
                worst = np.maximum(worst, rel(np.broadcast_to(got, ref.shape), ref))
    return np.where(np.isfinite(worst), worst, np.inf)


def first_order_error(kernel, l: np.ndarray, v: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Σ over the six input coordinates of |kernel(input with that coordinate × (1 + FLOAT32_NUDGE)) − ref| / |ref|,
    in float64: a deterministic first-order bound of the error input-sized rounding causes."""
    total = np.zeros(ref.shape)
    for which in (0, 1):
        for axis in range(3):
            pl, pv = l.copy(), v.copy()
            (pl, pv)[which][:, axis] *= 1.0 + FLOAT32_NUDGE
            with np.errstate(all="ignore"):
                total = total + rel(np.broadcast_to(kernel(NP, pl, pv), ref.shape), ref)
    return total


@dataclass(frozen=True)
class PluginAgreement:
    """How far the plugin is from the formula, with float32 rounding separated out.

    ``conversion_rel``: plugin (through Mitsuba's interface) against the same public kernels
    traced directly with Dr.Jit float32 on the same inputs, at every significant value.
    ``eval_rel`` / ``pdf_rel``: plugin against the float64 formula on the float32-rounded
    inputs, at the values where float32 arithmetic is estimated accurate to
    :data:`FLOAT32_WELL_CONDITIONED`.  ``rounding_ratio``: at the other significant values, the
    largest deviation from float64 in units of the rounding error estimated there, so that no
    value escapes the check: a sharp lobe whose every value is set apart is still held to
    deviations that rounding explains.
    """

    conversion_rel: float
    eval_rel: float  # f·cosθ (Mitsuba's eval), over the well-conditioned values
    pdf_rel: float  # pdf, over the well-conditioned values
    rounding_ratio: float  # max |plugin − float64| / (estimated float32 error), over the set-apart values
    compared: int  # (pair, channel) f·cosθ values and pdf values compared with float64 at the bound
    ill_conditioned: int  # significant values set apart: float32 rounding alone may exceed FLOAT32_WELL_CONDITIONED
    float32_max_rel: float  # over those: the largest deviation of the plugin from float64 (reported)
    significant: int  # (pair, channel) f·cosθ values and pdf values above F_COS_FLOOR

    @property
    def value(self) -> float:
        """The number held to ``TOLERANCES["plugin_vs_formula"]``."""
        return max(self.conversion_rel, self.eval_rel, self.pdf_rel)


def plugin_vs_formula(model: BRDF, *, size: Size = QUICK, seed: int = 0, plugin=None) -> PluginAgreement:
    """Evaluate ``model`` through Mitsuba (``eval`` and ``pdf``) and through numpy at the same float32 inputs.

    ``plugin`` replaces the loaded plugin (a test passes a deliberately broken one to show the
    check fails on it).  Values below :data:`F_COS_FLOOR` are checked in absolute terms only.
    """
    bsdf = plugin if plugin is not None else load_plugin(model)
    l, v = (round_to_float32(d) for d in plugin_pairs(model, size.pairs, seed))  # what Mitsuba sees
    got = bsdf_eval_pdf(bsdf, l, v)
    direct = kernels_float32(model, l, v)
    with np.errstate(all="ignore"):
        ref = (model.f_cos(NP, l, v), model.density(NP, l, v))
    est = (float32_error_estimate(model.f_cos, l, v, ref[0], seed),
           float32_error_estimate(model.density, l, v, ref[1], seed))
    sig = tuple(r > F_COS_FLOOR for r in ref)
    significant = int(sum(s.sum() for s in sig))
    # Where the value is negligible the plugin's must be negligible too (absolute check).
    finite = all(np.all(np.isfinite(g)) for g in got)
    tiny_ok = all(np.all(np.abs(g[~s]) <= 10 * F_COS_FLOOR) for g, s in zip(got, sig))
    if not (finite and tiny_ok):
        return PluginAgreement(math.inf, math.inf, math.inf, math.inf, 0, 0, math.inf, significant)

    def worst(x):
        return float(np.max(x, initial=0.0))

    use = tuple(s & (e <= FLOAT32_WELL_CONDITIONED) for s, e in zip(sig, est))
    apart = tuple(s & ~u for s, u in zip(sig, use))
    dev = tuple(rel(g, r) for g, r in zip(got, ref))
    return PluginAgreement(
        conversion_rel=max(worst(rel(g, d)[s]) for g, d, s in zip(got, direct, sig)),
        eval_rel=worst(dev[0][use[0]]), pdf_rel=worst(dev[1][use[1]]),
        rounding_ratio=max(worst(d[a] / e[a]) for d, e, a in zip(dev, est, apart)),
        compared=int(sum(u.sum() for u in use)), ill_conditioned=int(sum(a.sum() for a in apart)),
        float32_max_rel=max(worst(d[a]) for d, a in zip(dev, apart)), significant=significant)
