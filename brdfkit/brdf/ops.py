"""The tiny array namespace every BRDF formula is written against.

A formula is written once, as a function of ``ops`` and of its arrays.  With
:data:`NP` it evaluates numpy float64 arrays — directions ``(..., 3)``,
scalars ``(...)``, colours ``(..., 3)`` — for plots and tests.  With
:func:`drjit_ops` it traces Dr.Jit arrays — ``Vector3f``, ``Float``,
``Color3f`` of the active Mitsuba variant — inside the BSDF plugin and the
local renderer.  The two namespaces expose the same names; nothing else in
:mod:`brdfkit.brdf` knows which one it has.

Scalars and colours differ only in numpy, where a scalar field must gain a
trailing axis before it meets an RGB array: use :meth:`rgb` to lift a
scalar to colour and :meth:`where_rgb` to select colours by a scalar mask.

Tabulated functions: a :class:`Table` holds samples on a uniform grid over [0, 1] (1-D) or
[0, 1]² (2-D); ``ops.lookup(table, x)`` / ``ops.lookup(table, x, y)`` interpolates them
(piecewise linear, bilinear), in numpy directly and in Dr.Jit by ``dr.gather`` from the table's
values uploaded once per variant.  The caller maps its own coordinates onto [0, 1].
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import special


from ..colour import REC709_LUMINANCE, as_rgb

#: Below this squared length (float32's smallest normal number is 1.2e-38) a Dr.Jit vector is
#: rescaled before normalising: its squared norm has lost precision or underflowed to 0.
MIN_NORMAL_SQUARED_NORM = 1e-30


class Table:
    """Samples of a scalar function on a uniform grid over [0, 1] (shape ``(n,)``) or [0, 1]² (``(n0, n1)``).

    Node ``i`` of an axis with ``n`` nodes sits at ``i / (n − 1)``; :meth:`NumpyOps.lookup` and
    :meth:`DrJitOps.lookup` interpolate linearly along each axis and clamp coordinates into
    [0, 1].  The values are copied and frozen; the Dr.Jit copy is made on first use per variant.
    """

    def __init__(self, values):
        v = np.array(values, dtype=np.float64)
        if v.ndim not in (1, 2) or min(v.shape) < 2:
            raise ValueError(f"values: expected a 1-D or 2-D grid with at least 2 nodes per axis, got shape {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError("values: contains NaN or Inf; a table must be finite")
        v.setflags(write=False)
        self.values = v
        self._device: dict[str, Any] = {}

    @property
    def shape(self) -> tuple[int, ...]:
        return self.values.shape

    def device(self, mi):
        """The values as one flat ``mi.Float`` of the active variant (row-major), uploaded once."""
        key = mi.variant()
        if key not in self._device:
            self._device[key] = mi.Float(np.ascontiguousarray(self.values.ravel(), dtype=np.float32))
        return self._device[key]

    def __repr__(self) -> str:
        return f"Table(shape={self.shape})"


def _cell(x, n: int, floor, clip, minimum):
    """Cell index ``i`` in [0, n − 2] and the fraction ``t`` in [0, 1] of ``x`` (clamped to [0, 1])."""
    xs = clip(x, 0.0, 1.0) * (n - 1)
    i = minimum(floor(xs), n - 2)
    return i, xs - i


class NumpyOps:
    """float64 numpy arrays: directions and colours are ``(..., 3)``."""

    name = "numpy"
    pi = math.pi

    # Elementary functions.
    sqrt = staticmethod(np.sqrt)
    exp = staticmethod(np.exp)
    log = staticmethod(np.log)
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    tan = staticmethod(np.tan)
    acos = staticmethod(np.arccos)
    atan2 = staticmethod(np.arctan2)
    abs = staticmethod(np.abs)
    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)
    erf = staticmethod(special.erf)
    erfinv = staticmethod(special.erfinv)

    @staticmethod
    def safe_sqrt(x):
        return np.sqrt(np.maximum(x, 0.0))

    @staticmethod
    def clip(x, lo, hi):
        return np.clip(x, lo, hi)

    @staticmethod
    def powr(base, exponent: float):
        """``base**exponent`` for a non-negative base (clamped) and a constant exponent; 0**0 = 1."""
        return np.power(np.maximum(base, 0.0), exponent)

    @staticmethod
    def where(mask, a, b):
        return np.where(mask, a, b)

    @staticmethod
    def where_rgb(mask, a, b):
        return np.where(np.asarray(mask)[..., None], a, b)

    @staticmethod
    def rgb(s):
        """Lift a scalar field to a grey colour that broadcasts against RGB."""
        return np.asarray(s, dtype=np.float64)[..., None]

    @staticmethod
    def color(c):
        """A constant colour (a model parameter: RGB, or a spectrum, which numpy sees as its RGB)."""
        return np.asarray(as_rgb(c), dtype=np.float64)

    @staticmethod
    def luminance(c) -> float:
        """Rec.709 luminance of a constant colour (used for lobe-selection weights)."""
        return float(np.dot(REC709_LUMINANCE, as_rgb(c)))

    @staticmethod
    def full_like(x, value):
        return np.full(np.shape(x), value, dtype=np.float64)

    # Vectors.
    @staticmethod
    def vec(x, y, z):
        return np.stack(np.broadcast_arrays(x, y, z), axis=-1)

    @staticmethod
    def x(v):
        return v[..., 0]

    @staticmethod
    def y(v):
        return v[..., 1]

    @staticmethod
    def z(v):
        return v[..., 2]

    @staticmethod
    def dot(a, b):
        # Component by component: the same sum in the same order as np.sum(a * b, axis=-1), bit for
        # bit, without a reduction over an axis of 3 (~7x slower: ~1 ms on 20 000 directions).
        return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]

    @staticmethod
    def cross(a, b):
        return np.cross(a, b)

    @staticmethod
    def scale(v, s):
        """A vector times a scalar field."""
        return v * np.asarray(s)[..., None]

    @staticmethod
    def normalize(v):
        # Scale by the largest component first, so |v|² cannot underflow (or overflow); 0 stays 0.
        # (Component by component, as dot: the same numbers as np.max / np.sum over the last axis.)
        a = np.abs(v)
        m = np.maximum(np.maximum(a[..., 0], a[..., 1]), a[..., 2])[..., None]
        w = v / np.where(m > 0, m, 1.0)
        n = np.sqrt(w[..., 0] * w[..., 0] + w[..., 1] * w[..., 1] + w[..., 2] * w[..., 2])[..., None]
        return w / np.where(n > 0, n, 1.0)

    # Tables.
    @staticmethod
    def lookup(table: Table, x, y=None):
        """Linear (1-D) or bilinear (2-D) interpolation of ``table`` at coordinates in [0, 1] (clamped)."""
        vals = table.values
        x = np.asarray(x)
        i, t = _cell(x, vals.shape[0], np.floor, np.clip, np.minimum)
        i = i.astype(np.intp)
        if vals.ndim == 1:
            if y is not None:
                raise ValueError("lookup: a 1-D table takes one coordinate")
            return vals[i] * (1.0 - t) + vals[i + 1] * t
        if y is None:
            raise ValueError("lookup: a 2-D table takes two coordinates")
        j, s = _cell(np.asarray(y), vals.shape[1], np.floor, np.clip, np.minimum)
        j = j.astype(np.intp)
        lo = vals[i, j] * (1.0 - s) + vals[i, j + 1] * s
        hi = vals[i + 1, j] * (1.0 - s) + vals[i + 1, j + 1] * s
        return lo * (1.0 - t) + hi * t


NP = NumpyOps()


class DrJitOps:
    """Dr.Jit arrays of the active Mitsuba variant (``Float``, ``Vector3f``, ``Color3f``)."""

    name = "drjit"
    pi = math.pi

    def __init__(self, mi, dr):
        self.mi, self.dr = mi, dr
        self.sqrt, self.exp, self.log = dr.sqrt, dr.exp, dr.log
        self.sin, self.cos, self.tan = dr.sin, dr.cos, dr.tan
        self.acos, self.atan2, self.abs = dr.acos, dr.atan2, dr.abs
        self.maximum, self.minimum = dr.maximum, dr.minimum
        self.erf, self.erfinv = dr.erf, dr.erfinv
        self.safe_sqrt = dr.safe_sqrt
        self.where = self.where_rgb = dr.select
        self.dot, self.cross = dr.dot, dr.cross

    def clip(self, x, lo, hi):
        return self.dr.clip(x, lo, hi)

    def normalize(self, v):
        """``v / |v|`` that stays finite: where |v|² would underflow float32 (|v| ≲ 1e-19, e.g. l + v
        for two grazing directions of opposite azimuth) ``v`` is first scaled by its largest
        component; the zero vector stays 0."""
        dr = self.dr
        sq = dr.squared_norm(v)
        tiny = sq < MIN_NORMAL_SQUARED_NORM
        m = dr.maximum(dr.maximum(dr.abs(v.x), dr.abs(v.y)), dr.abs(v.z))
        w = dr.select(tiny, v / dr.select(m > 0, m, 1.0), v)
        sq = dr.select(tiny, dr.squared_norm(w), sq)
        return w * dr.select(sq > 0, dr.rsqrt(sq), 0.0)

    def powr(self, base, exponent: float):
        dr = self.dr
        base = dr.maximum(base, 0.0)
        if exponent == 0:
            return dr.full(self.mi.Float, 1.0, dr.width(base))
        # dr.power goes through log2: keep log2(0) = -inf out of the product.
        return dr.select(base > 0, dr.power(base, float(exponent)), 0.0)

    def rgb(self, s):
        return s

    def color(self, c):
        return self.mi.Color3f(*as_rgb(c))

    luminance = staticmethod(NumpyOps.luminance)

    def full_like(self, x, value):
        return self.dr.full(self.mi.Float, value, self.dr.width(x))

    def vec(self, x, y, z):
        return self.mi.Vector3f(x, y, z)

    @staticmethod
    def x(v):
        return v.x

    @staticmethod
    def y(v):
        return v.y

    @staticmethod
    def z(v):
        return v.z

    @staticmethod
    def scale(v, s):
        return v * s

    def lookup(self, table: Table, x, y=None):
        """:meth:`NumpyOps.lookup` in Dr.Jit: the same interpolation, gathering from ``table.device``."""
        mi, dr = self.mi, self.dr
        buf = table.device(mi)
        n0 = table.shape[0]
        i, t = _cell(x, n0, dr.floor, dr.clip, dr.minimum)
        i = mi.UInt32(i)
        if len(table.shape) == 1:
            if y is not None:
                raise ValueError("lookup: a 1-D table takes one coordinate")
            return dr.gather(mi.Float, buf, i) * (1.0 - t) + dr.gather(mi.Float, buf, i + 1) * t
        if y is None:
            raise ValueError("lookup: a 2-D table takes two coordinates")
        n1 = table.shape[1]
        j, s = _cell(y, n1, dr.floor, dr.clip, dr.minimum)
        k = i * n1 + mi.UInt32(j)

        def at(idx):
            return dr.gather(mi.Float, buf, idx)

        lo = at(k) * (1.0 - s) + at(k + 1) * s
        hi = at(k + n1) * (1.0 - s) + at(k + n1 + 1) * s
        return lo * (1.0 - t) + hi * t


class SpectralOps(DrJitOps):
    """Dr.Jit in a spectral variant: a colour is a ``mi.Spectrum`` at the sampled wavelengths of one
    interaction.  ``colour_at(c)`` evaluates a colour parameter (RGB or spectrum) there; the
    Mitsuba plugin binds one of these per call, so the models' kernels run unchanged."""

    def __init__(self, base: DrJitOps, colour_at):
        self.__dict__.update(base.__dict__)
        self._colour_at = colour_at

    def color(self, c):
        return self._colour_at(c)


_drjit_ops: dict[str, DrJitOps] = {}


def drjit_ops() -> DrJitOps:
    """The Dr.Jit namespace for brdfkit's Mitsuba variant (chosen by :mod:`brdfkit.backend`)."""
    from brdfkit.backend import mitsuba

    mi = mitsuba()
    import drjit as dr

    if mi.variant() not in _drjit_ops:
        _drjit_ops[mi.variant()] = DrJitOps(mi, dr)
    return _drjit_ops[mi.variant()]
