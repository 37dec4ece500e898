"""The value a metric returns, and the masked mean every metric uses to pool its map."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class MetricResult:
    """One metric between a reference and a test image.

    Attributes
    ----------
    name
        Registry name of the metric (``"ssim"``, ``"flip_ldr"``, …).
    value
        The pooled value (a Python float; ``inf`` for PSNR of identical images).
    map
        Per-pixel ``(H, W)`` float32 map whose (masked) pooling gives ``value``, or ``None``
        where the metric has no per-pixel form (PSNR).
    details
        Options the value depends on (exposure, data range, window, ε, …), for the report.

    What the metric is (label, direction, aliases) is its registry entry, ``METRICS[name]``
    (:mod:`brdfkit.compare.metrics`), which imports this module.
    """

    name: str
    value: float
    map: np.ndarray | None
    details: dict = field(default_factory=dict)


def masked_mean(values: np.ndarray, mask: np.ndarray | None) -> float:
    """Mean of an ``(H, W)`` or ``(H, W, C)`` array over the pixels where ``mask`` is True (all if None)."""
    v = np.asarray(values, dtype=np.float64)
    if mask is None:
        return float(v.mean())
    return float(v[mask].mean())
