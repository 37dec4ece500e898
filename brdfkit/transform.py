"""Affine transforms (``to_world``): parsed from a scene file's forms, checked once.

The file forms are documented in ``docs/scene-format.md`` (a table applied as scale, rotate,
translate; one ``matrix``; or an array of steps).  :func:`parse_transform` turns one into a
4×4 float64 matrix and :func:`check_transform` states what a usable ``to_world`` is — the
Python API (``Shape(to_world=...)``, ``AreaLight(to_world=...)``) goes through the same check.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import did_you_mean
from .params import MAX_EXTENT, MIN_VECTOR_LENGTH, check_scalar, check_vec3, show

#: The names of a transform step.
TRANSFORM_OPS = ("scale", "rotate", "translate", "matrix")
#: A linear part whose smallest singular value is below this fraction of its largest flattens the
#: shape: normals (which need the inverse) are undefined and float32 ray tests degenerate.
SINGULAR_REL = 1e-7
#: Singular values and translations must lie within these bounds (world units): outside them the
#: renderers' float32 positions lose every digit (1e-9) or overflow in squared distances (MAX_EXTENT,
#: stated in brdfkit.params with every point's bound).
MIN_SCALE = 1e-9


def rotation(axis, angle_deg: float) -> np.ndarray:
    """Right-handed 3×3 rotation by ``angle_deg`` degrees about ``axis`` (Rodrigues), as Mitsuba's rotate.

    Multiples of 90° use exact sines and cosines, so axis-aligned walls stay exactly axis-aligned.
    """
    x, y, z = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    quarter = angle_deg / 90.0
    if quarter == round(quarter):
        s, c = ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0))[int(round(quarter)) % 4]
    else:
        s, c = math.sin(math.radians(angle_deg)), math.cos(math.radians(angle_deg))
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def check_transform(name: str, m) -> np.ndarray:
    """A ``to_world``: a finite affine 4×4 matrix whose linear part is well conditioned and of sane size."""
    try:
        a = np.array(m, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a 4×4 affine matrix, got {show(m)}") from None
    if a.shape != (4, 4) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected a 4×4 matrix of finite numbers, got {show(m)}")
    if not np.array_equal(a[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"{name}: expected an affine matrix (last row [0, 0, 0, 1]), got last row {show(a[3])}")
    s = np.linalg.svd(a[:3, :3], compute_uv=False)
    if s[0] > MAX_EXTENT or np.abs(a[:3, 3]).max() > MAX_EXTENT:
        raise ValueError(f"{name}: scales the shape by up to {s[0]:.3g} or moves it by up to "
                         f"{np.abs(a[:3, 3]).max():.3g}; expected at most {MAX_EXTENT:g} (float32 positions "
                         "would overflow)")
    if s[-1] < MIN_SCALE:
        raise ValueError(f"{name}: shrinks the shape to {s[-1]:.3g} of its size along some axis; expected "
                         f"at least {MIN_SCALE:g} (a zero or vanishing scale flattens it)")
    if s[-1] < SINGULAR_REL * s[0]:
        raise ValueError(f"{name}: is nearly singular (its scales range from {s[-1]:.3g} to {s[0]:.3g}); "
                         f"expected a ratio above {SINGULAR_REL:g}, or the shape is flattened")
    return a


def parse_transform(name: str, x: Any) -> np.ndarray:
    """``to_world`` as written in a scene file → a checked 4×4 matrix (``ValueError`` naming the key path).

    A table is applied as scale, then rotate, then translate (or is one ``matrix``); an array of
    one-key tables is applied in the order listed (the first acts first).
    """
    if isinstance(x, list):
        if not x:
            raise ValueError(f"{name}: expected one or more steps, got an empty array")
        m = np.eye(4)
        for i, step in enumerate(x):
            w = f"{name}[{i}]"
            _check_table(w, step)
            if len(step) != 1:
                raise ValueError(f"{w}: expected exactly one of {', '.join(TRANSFORM_OPS)} per step, "
                                 f"got {', '.join(step) or 'none'}")
            (op, val), = step.items()
            with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported by check_transform
                m = _op(f"{w}.{op}", op, val) @ m
    else:
        _check_table(name, x)
        if "matrix" in x and len(x) > 1:
            raise ValueError(f"{name}.matrix: cannot be combined with scale, rotate or translate in one "
                             "table; use an array of steps")
        m = np.eye(4)
        for op in TRANSFORM_OPS:  # the documented order: scale, rotate, translate (matrix alone)
            if op in x:
                with np.errstate(over="ignore", invalid="ignore"):
                    m = _op(f"{name}.{op}", op, x[op]) @ m
    return check_transform(name, m)


def _check_table(name: str, x) -> None:
    if not isinstance(x, dict):
        raise ValueError(f"{name}: expected a table of {', '.join(TRANSFORM_OPS)} (or an array of steps), "
                         f"got {show(x)}")
    for key in x:
        if key not in TRANSFORM_OPS:
            raise ValueError(f"{name}.{key}: unknown key; allowed: {', '.join(TRANSFORM_OPS)}"
                             f"{did_you_mean(key, TRANSFORM_OPS)}")


def _op(name: str, op: str, val) -> np.ndarray:
    m = np.eye(4)
    if op == "translate":
        m[:3, 3] = check_vec3(name, val)
    elif op == "scale":
        s = (check_scalar(name, val),) * 3 if not isinstance(val, (list, tuple)) else check_vec3(name, val)
        if any(a == 0 for a in s):
            raise ValueError(f"{name}: expected non-zero scale factors, got {show(val)}")
        m[:3, :3] = np.diag(s)
    elif op == "rotate":
        if not isinstance(val, dict):
            raise ValueError(f"{name}: expected a table {{ axis = [x, y, z], angle = degrees }}, got {show(val)}")
        for key in val:
            if key not in ("axis", "angle"):
                raise ValueError(f"{name}.{key}: unknown key; allowed: axis, angle{did_you_mean(key, ('axis', 'angle'))}")
        for key in ("axis", "angle"):
            if key not in val:
                raise ValueError(f"{name}.{key}: required key is missing")
        axis = np.array(check_vec3(f"{name}.axis", val["axis"]))
        if np.linalg.norm(axis) < MIN_VECTOR_LENGTH:
            raise ValueError(f"{name}.axis: expected a non-zero vector, got {show(val['axis'])}")
        m[:3, :3] = rotation(axis, check_scalar(f"{name}.angle", val["angle"]))
    else:  # matrix
        rows = val
        if not (isinstance(rows, list) and len(rows) == 4 and all(isinstance(r, list) and len(r) == 4 for r in rows)):
            raise ValueError(f"{name}: expected 4 rows of 4 finite numbers, got {show(val)}")
        for i, r in enumerate(rows):
            for j, a in enumerate(r):
                check_scalar(f"{name}[{i}][{j}]", a)
        m = np.array(rows, dtype=np.float64)
        if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
            raise ValueError(f"{name}: expected an affine matrix (last row [0, 0, 0, 1]), got last row {show(rows[3])}")
    return m


def is_identity(m) -> bool:
    return m is None or np.array_equal(np.asarray(m, dtype=np.float64), np.eye(4))


#: A look-at ``up`` closer than this (|cos|) to the view axis is replaced: look_at would be singular.
PARALLEL_UP_COS = 0.999


def safe_up(origin, target, up) -> list[float]:
    """``up`` unless it is (nearly) parallel to the view axis, then a perpendicular axis."""
    axis = np.asarray(target, float) - np.asarray(origin, float)
    axis /= np.linalg.norm(axis)
    up = np.asarray(up, float)
    if abs(np.dot(axis, up / np.linalg.norm(up))) < PARALLEL_UP_COS:
        return up.tolist()
    other = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    return np.cross(axis, other).tolist()


def look_at(origin, target, up=(0.0, 1.0, 0.0)):
    """Mitsuba's ``ScalarTransform4f.look_at`` (+z toward ``target``), with :func:`safe_up`."""
    from .backend import mitsuba

    mi = mitsuba()
    o, t = [float(x) for x in origin], [float(x) for x in target]
    return mi.ScalarTransform4f().look_at(origin=o, target=t, up=safe_up(o, t, up))
