"""The metric registry and its one dispatcher, :func:`compare`.

colour-science style: each family lives in its own module (:mod:`.pixel`, :mod:`.flip`,
:mod:`.delta_e`); this module lists them under one name each, with what the report needs
to know (better direction, space, unit), and :func:`compare` runs any subset with the
inputs checked once.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Callable, Iterable

import numpy as np

from ..errors import UserError, did_you_mean, quote
from .checks import check_mask, check_pair
from .delta_e import delta_e2000
from ..display import check_exposure, reuse_displays
from .flip import flip_hdr, flip_ldr
from .pixel import psnr, relmse, rmse, ssim
from .result import MetricResult


@dataclass(frozen=True)
class MetricSpec:
    """What the registry knows about one metric."""

    function: Callable[..., MetricResult]
    higher_is_better: bool
    #: "display" (after :func:`brdfkit.display.display`) or "linear" (radiance).
    space: str
    unit: str
    label: str


#: name → metric, in the order tables list them.
METRICS: dict[str, MetricSpec] = {
    "flip_ldr": MetricSpec(flip_ldr, False, "display", "", "LDR-FLIP"),
    "flip_hdr": MetricSpec(flip_hdr, False, "linear", "", "HDR-FLIP"),
    "ssim": MetricSpec(ssim, True, "display", "", "SSIM"),
    "psnr": MetricSpec(psnr, True, "display", "dB", "PSNR"),
    "delta_e2000": MetricSpec(delta_e2000, False, "display", "ΔE00", "ΔE2000"),
    "rmse": MetricSpec(rmse, False, "linear", "radiance", "RMSE"),
    "relmse": MetricSpec(relmse, False, "linear", "", "relMSE"),
}


def register_metric(name: str, spec: MetricSpec) -> None:
    """Make a metric known to :func:`compare`, noise floors, ``brdfkit compare`` and the report.

    ``spec.function(reference, test, *, mask=None[, exposure=0.0])`` returns a
    :class:`MetricResult` named ``name``.  Adding a metric is this call (in its family's module,
    imported here) and a line in docs; ``tests/test_extension.py`` registers one from a test.
    """
    if not name or not callable(getattr(spec, "function", None)):
        raise ValueError(f"register_metric: expected a name and a MetricSpec with a function, got {quote(name)}")
    METRICS[name] = spec


def unregister_metric(name: str) -> None:
    """Forget a metric (tests that register a temporary one)."""
    METRICS.pop(name, None)


def heading(name: str) -> str:
    """A metric's column heading: its label, with its unit where it has a short one (``PSNR dB``)."""
    spec = METRICS[name]
    return f"{spec.label} {spec.unit}" if spec.unit in ("dB",) else spec.label


def check_metric_names(metrics: Iterable[str] | None, *, name: str = "metrics") -> list[str]:
    """The metric names to run (all when ``None``), each checked against :data:`METRICS`; ``name``
    (the option, ``--metrics``) leads the message."""
    if metrics is None:
        return list(METRICS)
    if isinstance(metrics, str):
        metrics = [metrics]
    names = list(metrics)
    if not names:
        raise UserError(f"{name}: the list is empty; choose from {', '.join(METRICS)}")
    for n in names:
        if n not in METRICS:
            raise UserError(f"{name}: unknown metric {quote(n)}; choose from {', '.join(METRICS)}"
                            f"{did_you_mean(n, METRICS)}")
    return list(dict.fromkeys(names))


def compare(reference: np.ndarray, test: np.ndarray, *, metrics: Iterable[str] | None = None,
            exposure: float = 0.0, mask: np.ndarray | None = None) -> dict[str, MetricResult]:
    """Run the chosen metrics (all by default) between a reference and a test image.

    Parameters
    ----------
    reference, test
        Linear RGB radiance ``(H, W, 3)``, finite and non-negative, same shape; reference first.
    metrics
        Names from :data:`METRICS`; ``None`` runs them all.
    exposure
        Display exposure in stops for the LDR metrics (ignored by the linear ones).
    mask
        Optional ``(H, W)`` boolean array of the pixels that count (e.g. covered by geometry).

    Returns
    -------
    dict
        name → :class:`MetricResult`, in the order asked.
    """
    names = check_metric_names(metrics)
    r, t = check_pair(reference, test)
    m = check_mask(mask, r.shape)
    e = check_exposure(exposure)
    out: dict[str, MetricResult] = {}
    with reuse_displays():  # each image's display transform once for all the LDR metrics
        for name in names:
            fn = METRICS[name].function
            kwargs = {"mask": m}
            if "exposure" in inspect.signature(fn).parameters:
                kwargs["exposure"] = e
            out[name] = fn(r, t, **kwargs)
    return out
