"""The metric registry and its one dispatcher, :func:`compare`.

colour-science style: each family lives in its own module (:mod:`.pixel`, :mod:`.flip`,
:mod:`.delta_e`); this module lists them under one name each, with what the report needs
to know (better direction, space, unit), and :func:`compare` runs any subset with the
inputs checked once.
"""

from __future__ import annotations

import inspect
import math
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
    """What the registry knows about one metric: every table, plot, option and message reads it here."""

    function: Callable[..., MetricResult]
    #: The direction: True for similarity metrics (SSIM, PSNR), False for error metrics.
    higher_is_better: bool
    #: "display" (after :func:`brdfkit.display.display`) or "linear" (radiance).
    space: str
    unit: str
    #: The name tables, plots and messages show (``LDR-FLIP``).
    label: str
    #: Other names users type for it (``--target``, ``--fail-on``, ``--metrics``, sweep files, bounds),
    #: lower case; the registry name is always accepted too.
    aliases: tuple[str, ...] = ()
    #: The value of two identical images, the best a comparison can score: 0 for an error metric,
    #: 1 for SSIM, ∞ for PSNR.  A log axis draws the distance from it (:meth:`gap`).
    ideal: float = 0.0

    def gap(self, value: float) -> float:
        """How far ``value`` is from :attr:`ideal`, for axes where lower is better: ``1 − SSIM`` for SSIM,
        the value itself for an error metric (PSNR, whose ideal is ∞, has none: ValueError)."""
        if not math.isfinite(self.ideal):
            raise ValueError(f"{self.label}: its ideal is {self.ideal:g}, so it has no distance to it")
        return abs(float(value) - self.ideal)

    @property
    def gap_label(self) -> str:
        """The axis label of :meth:`gap` (``1 − SSIM``; the label itself for an error metric)."""
        return self.label if self.ideal == 0.0 else f"{self.ideal:g} − {self.label}"


#: name → metric, in the order tables list them.
METRICS: dict[str, MetricSpec] = {
    "flip_ldr": MetricSpec(flip_ldr, False, "display", "", "LDR-FLIP", aliases=("flip",)),
    "flip_hdr": MetricSpec(flip_hdr, False, "linear", "", "HDR-FLIP"),
    "ssim": MetricSpec(ssim, True, "display", "", "SSIM", ideal=1.0),
    "psnr": MetricSpec(psnr, True, "display", "dB", "PSNR", ideal=math.inf),
    "delta_e2000": MetricSpec(delta_e2000, False, "display", "ΔE00", "ΔE2000",
                              aliases=("de", "delta_e", "deltae", "de2000")),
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
    taken = {a: n for n, s in METRICS.items() if n != name for a in (n, *s.aliases)}
    for alias in (name, *spec.aliases):
        if alias in taken:
            raise ValueError(f"register_metric: {quote(alias)} already names {quote(taken[alias])}; choose another")
        if alias != alias.lower():
            raise ValueError(f"register_metric: {quote(alias)}: names and aliases are lower case (users' are lowered)")
    METRICS[name] = spec


def unregister_metric(name: str) -> None:
    """Forget a metric (tests that register a temporary one)."""
    METRICS.pop(name, None)


def heading(name: str) -> str:
    """A metric's column heading: its label, with its unit where it has a short one (``PSNR dB``)."""
    spec = METRICS[name]
    return f"{spec.label} {spec.unit}" if spec.unit in ("dB",) else spec.label


def spellings(names: Iterable[str] | None = None) -> str:
    """``flip_ldr (flip), ssim, …``: the names ``names`` (all metrics by default) with their aliases, for
    help texts and the messages below."""
    names = list(METRICS) if names is None else list(names)
    return ", ".join(n + (f" ({', '.join(METRICS[n].aliases)})" if METRICS[n].aliases else "") for n in names)


def metric_name(text: str, *, option: str = "metric", among: Iterable[str] | None = None,
                also: tuple[str, ...] = ()) -> str:
    """The registry name of a metric written as its name or an alias, in any case (``FLIP`` → ``flip_ldr``).

    ``among`` narrows what is allowed (the planner's targets); ``also`` are names the caller accepts
    besides metrics (``--fail-on``'s ``significant``), returned as they are.  Anything else is a
    :class:`UserError` led by ``option`` that lists what is allowed and suggests the nearest spelling.
    """
    allowed = list(METRICS) if among is None else [n for n in METRICS if n in set(among)]
    known = {n: n for n in (*also, *allowed)}
    known.update({a: n for n in allowed for a in METRICS[n].aliases})
    key = str(text).strip().lower()
    if key not in known:
        elsewhere = any(key == n or key in spec.aliases for n, spec in METRICS.items())
        what = (f"metric {quote(text)} is not offered here" if elsewhere
                else f"unknown {'name' if also else 'metric'} {quote(text)}")
        choices = ", ".join((*also, spellings(allowed)))
        raise UserError(f"{option}: {what}; choose from {choices}{did_you_mean(key, known)}")
    return known[key]


def check_metric_names(metrics: Iterable[str] | None, *, name: str = "metrics") -> list[str]:
    """The metric names to run (all when ``None``), each a name or an alias of :data:`METRICS`
    (:func:`metric_name`), as registry names; ``name`` (the option, ``--metrics``) leads the message."""
    if metrics is None:
        return list(METRICS)
    if isinstance(metrics, str):
        metrics = [metrics]
    names = list(metrics)
    if not names:
        raise UserError(f"{name}: the list is empty; choose from {spellings()}")
    return list(dict.fromkeys(metric_name(n, option=name) for n in names))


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
