"""Calling a BSDF on numpy arrays, in brdfkit's names: a loaded Mitsuba BSDF, or a model's kernels in float32.

Mitsuba's ``si.wi`` is our ``v`` (toward the viewer) and ``wo`` our ``l`` (toward the light);
its ``eval`` returns f·cosθl and ``sample`` takes the lobe sample ``sample1`` and the 2-D
direction sample ``sample2``.  Inputs are (N, 3) / (N,) numpy arrays, rounded to float32 on
the way in; outputs are float64 numpy arrays: directions and colours (N, 3), scalars (N,).
"""

from __future__ import annotations

import numpy as np

from brdfkit.backend import mitsuba
from brdfkit.brdf import BRDF


def _mi():
    mi = mitsuba()  # before drjit: the backend picks the libLLVM
    import drjit as dr

    return mi, dr


def to_vector3f(a: np.ndarray):
    """(N, 3) numpy → ``mi.Vector3f`` (float32)."""
    mi, _ = _mi()
    a = np.asarray(a, dtype=np.float32)
    return mi.Vector3f(mi.Float(a[:, 0]), mi.Float(a[:, 1]), mi.Float(a[:, 2]))


def to_float(a: np.ndarray):
    """(N,) numpy → ``mi.Float`` (float32)."""
    mi, _ = _mi()
    return mi.Float(np.ascontiguousarray(a, dtype=np.float32))


def to_numpy(x) -> np.ndarray:
    """A Dr.Jit Vector3f / Color3f as (N, 3) float64, a Float as (N,)."""
    a = np.array(x, dtype=np.float64)
    return a.T if a.ndim == 2 else a


def load_plugin(model: BRDF):
    """The model as an instantiated Mitsuba BSDF (through :func:`brdfkit.brdf.mitsuba_plugin.to_mitsuba`)."""
    from brdfkit.brdf.mitsuba_plugin import to_mitsuba

    mi, _ = _mi()
    return mi.load_dict(to_mitsuba(model))


def _interaction(v: np.ndarray):
    mi, dr = _mi()
    si = dr.zeros(mi.SurfaceInteraction3f, len(v))
    si.wi = to_vector3f(v)
    return si


def bsdf_eval_pdf(bsdf, l: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A loaded BSDF's ``eval`` (f·cosθl, RGB) and ``pdf`` at our (l, v) pairs."""
    mi, _ = _mi()
    si, ctx, wo = _interaction(v), mi.BSDFContext(), to_vector3f(l)
    return to_numpy(bsdf.eval(ctx, si, wo)), to_numpy(bsdf.pdf(ctx, si, wo))


def bsdf_sample(bsdf, v: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A loaded BSDF's ``sample`` at views ``v`` with ``u`` (N, 3) = (lobe, direction, direction):
    the sampled ``l``, the weight f·cosθ/pdf (RGB) and the pdf Mitsuba reports."""
    mi, _ = _mi()
    si, ctx = _interaction(v), mi.BSDFContext()
    u = np.asarray(u, dtype=np.float32)
    bs, weight = bsdf.sample(ctx, si, to_float(u[:, 0]), mi.Vector2f(to_float(u[:, 1]), to_float(u[:, 2])))
    return to_numpy(bs.wo), to_numpy(weight), to_numpy(bs.pdf)


def kernels_float32(model: BRDF, l: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The model's public kernels traced with Dr.Jit float32, no Mitsuba interface in between:
    ``f_cos`` (RGB) and ``density`` at (l, v)."""
    from brdfkit.brdf.ops import drjit_ops

    ops = drjit_ops()
    L, V = to_vector3f(l), to_vector3f(v)
    f_cos = np.broadcast_to(to_numpy(model.f_cos(ops, L, V)), (len(l), 3))
    return f_cos, np.broadcast_to(to_numpy(model.density(ops, L, V)), (len(l),))
