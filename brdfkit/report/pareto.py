"""Accuracy against time: the Pareto front and "time to reach" a quality target."""

from __future__ import annotations

import math
from collections.abc import Sequence


def pareto_front(times: Sequence[float], errors: Sequence[float]) -> list[int]:
    """Indices of the points no other point beats in both time and error (lower is better), by time.

    A point is dominated when another is no slower and no less accurate, and strictly better in one.
    """
    if len(times) != len(errors):
        raise ValueError(f"times and errors: expected equal lengths, got {len(times)} and {len(errors)}")
    order = sorted(range(len(times)), key=lambda i: (times[i], errors[i]))
    front, best = [], math.inf
    for i in order:
        if errors[i] < best:
            front.append(i)
            best = errors[i]
    return front


def time_to_reach(times: Sequence[float], errors: Sequence[float], target: float) -> float | None:
    """The least time among points whose error is ≤ ``target`` (None if no point reaches it)."""
    ok = [t for t, e in zip(times, errors) if e <= target]
    return min(ok) if ok else None
