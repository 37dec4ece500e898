"""Relative errors, the way every check states them."""

from __future__ import annotations

import math

import numpy as np

#: Where the reference of a column is exactly 0, the scale is this share of the column's largest
#: reference instead (a 0 compared with a 0 counts as no error, a value against a 0 as a large one).
ZERO_SCALE_SHARE = 1e-12


def rel(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    """|got − want| / |want| elementwise (∞ where want is 0 and got is not)."""
    with np.errstate(all="ignore"):
        return np.abs(got - want) / np.maximum(np.abs(want), 1e-300)


def max_rel(got: np.ndarray, want: np.ndarray) -> float:
    """max |got − want| / |want| over all elements, ∞ if anything is not finite, 0 if there is nothing."""
    if got.size == 0:
        return 0.0
    if not (np.all(np.isfinite(got)) and np.all(np.isfinite(want))):
        return math.inf
    scale = np.maximum(np.abs(want), np.max(np.abs(want), axis=0, initial=0.0) * ZERO_SCALE_SHARE + 1e-300)
    return float(np.max(np.abs(got - want) / scale))
