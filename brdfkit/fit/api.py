"""``brdfkit.fit(model, to=...)``: the best parameters of a cheaper stand-in for a truth material."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..brdf import BRDF, from_spec
from ..errors import UserError
from . import solve
from .models import STAND_INS, StandIn, folk_rule, stand_in

SPACES = ("brdf", "image")


@dataclass
class FitResult:
    """A fitted stand-in.  ``parameters`` and ``folk`` are full specs for :func:`brdfkit.brdf.from_spec`."""

    model: str  # the stand-in as asked, e.g. "blinn-phong" or "phong:form=classic"
    parameters: dict[str, Any]
    brdf: BRDF
    residual: float  # relative RMS error (docs/fit.md): of f·cos (brdf space) or of the image (image space)
    space: str
    truth: dict[str, Any]
    fitted: dict[str, Any]  # the parameters the fit chose (the others were fixed by the model spec)
    folk: dict[str, Any] | None = None
    folk_residual: float | None = None
    folk_values: dict[str, Any] | None = None  # the folk rule's values of the fitted parameters
    evaluations: int = 0  # model evaluations over the quadrature (brdf space) or renders (image space)
    renders: int = 0
    seconds: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)  # image space: the metric searched and its value

    def to_json(self) -> dict[str, Any]:
        """Plain JSON-able data (``brdfkit fit --json`` prints it)."""
        return {"model": self.model, "parameters": self.parameters, "residual": self.residual, "space": self.space,
                "truth": self.truth, "fitted": self.fitted, "folk": self.folk, "folk_residual": self.folk_residual, "folk_values": self.folk_values,
                "evaluations": self.evaluations, "renders": self.renders, "seconds": self.seconds, **self.extra}


def truth_model(to: Any) -> BRDF:
    """The truth from a BRDF, a spec dict or a spec string such as ``"ggx:alpha=0.3,kd=0.2"``."""
    if isinstance(to, BRDF):
        return to
    if isinstance(to, str):
        from ..brdf.text import parse_spec

        return parse_spec(to, where="--to")
    if isinstance(to, dict):
        try:
            return from_spec(to, where="to")
        except (ValueError, TypeError) as err:
            raise UserError(str(err)) from None
    raise UserError(f"to: expected a BRDF, a spec table or a spec string such as 'ggx:alpha=0.3', got {to!r}")


def fit(model: str, *, to: Any, space: str = "brdf", views: Sequence[float] | None = None, scene: Any = None,
        start: dict[str, Any] | None = None, lights: str = "front", metric: str = "mse",
        spp: int | None = None) -> FitResult:
    """Fit stand-in ``model`` to the truth ``to``.

    ``model``: a stand-in spec (:data:`STAND_INS`); the parameters it names are held fixed.
    ``space``: "brdf" (least squares on f·cos over the hemisphere, :mod:`brdfkit.fit.brdf_space`;
    ``views`` are view angles in degrees, default the lit sphere's weighting; ``lights`` "front", the
    lights on the camera's side, or "all") or "image" (the image
    error of ``scene``, default the built-in sphere-point, through the local renderer,
    :mod:`brdfkit.fit.image_space`; ``metric`` "mse" or a metric of :mod:`brdfkit.compare`).
    ``start`` is accepted for the searched parameter's interval: ``{"exponent": (lo, hi)}``.
    """
    t0 = time.perf_counter()
    if space not in SPACES:
        raise UserError(f"space: expected one of {', '.join(SPACES)}, got {space!r}")
    s = stand_in(model)
    truth = truth_model(to)
    if start:
        s = _with_bounds(s, start)
    extra: dict[str, Any] = {}
    if space == "brdf":
        if scene is not None or metric != "mse" or spp is not None:
            raise UserError("scene, metric, spp: only for space='image'")
        from .brdf_space import problem

        prob = problem(truth, views, lights)
    else:
        from .image_space import problem

        prob, extra = problem(truth, scene=scene, metric=metric, spp=spp)
    values, residual = solve.solve(prob, s)
    rule = folk_rule(s, truth)
    folk_res = solve.evaluate(prob, s, rule) if rule is not None else None
    brdf = s.build(values)
    if prob.score is not None:
        extra["score"] = float(prob.score(prob.predict(brdf)))
        prob.evaluations -= 1
    if s.search == "exponent" and "ks" in values and not np.any(np.asarray(values["ks"]) > 0):
        # no specular lobe left: its exponent changes nothing, so the value found means nothing
        extra["note"] = "ks = 0: the fitted lobe is empty and its exponent is undetermined"
    renders = prob.evaluations if space == "image" else 0
    return FitResult(model=model, parameters=brdf.to_spec(), brdf=brdf, residual=residual, space=space,
                     truth=truth.to_spec(), fitted=values, folk=s.full_spec(rule) if rule is not None else None,
                     folk_residual=folk_res, folk_values=rule, evaluations=prob.evaluations, renders=renders + extra.pop("truth_renders", 0),
                     seconds=time.perf_counter() - t0, extra=extra)


def stand_ins(truth: Any, models: Sequence[str] = STAND_INS, space: str = "brdf", **options) -> list[FitResult]:
    """:func:`fit` of every stand-in in ``models`` to ``truth`` (one result each, in that order)."""
    t = truth_model(truth)
    return [fit(m, to=t, space=space, **options) for m in models]


def _with_bounds(s: StandIn, start: dict[str, Any]) -> StandIn:
    from dataclasses import replace

    if set(start) - {s.search}:
        raise UserError(f"start: only the searched parameter ({s.search or 'none'}) takes an interval, "
                        f"got {', '.join(sorted(start))}")
    lo, hi = (float(x) for x in start[s.search])
    if not 0 < lo < hi:
        raise UserError(f"start.{s.search}: expected an interval (lo, hi) with 0 < lo < hi, got {start[s.search]!r}")
    return replace(s, bounds=(lo, hi))
