"""The stand-in models a fit can choose, what it fits of each, and the folk rules beside the fit.

A stand-in is a model spec as a user types it (``"blinn-phong"``, ``"phong:form=classic"``,
``"ggx"``); every parameter the spec names is held fixed, the others are fitted:

============  =====================================  ===============================
model         fitted linearly (per RGB channel, [0,1])  searched (1-D, log space)
============  =====================================  ===============================
lambert       albedo                                 —
phong         kd, ks                                 exponent in [EXPONENT_RANGE]
blinn-phong   kd, ks                                 exponent
ggx/beckmann  kd, Schlick F0 (``fresnel.f0``)          alpha in [ALPHA_RANGE]
============  =====================================  ===============================

f·cosθ is affine in the linear parameters (kd/π or kd·cosθ, ks times the lobe, and Schlick's
F = s + F0·(1 − s)), so for one value of the searched parameter they are the solution of a small
bounded least-squares problem (:mod:`brdfkit.fit.solve`).  The microfacet stand-ins are single
scattering (``multiple_scattering = "none"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..brdf import BRDF
from ..brdf.phong import blinn_phong_exact_norm
from ..colour import as_rgb
from ..errors import UserError
from ..brdf.text import build_model, parse_pairs, split_spec

#: The stand-ins :func:`brdfkit.fit.stand_ins` fits by default: every cheaper model, both Phong forms.
STAND_INS = ("lambert", "phong", "phong:form=classic", "blinn-phong", "blinn-phong:form=classic", "ggx",
             "beckmann")
#: Where the exponent is searched: below 0.01 the lobe is flat to 1 %, above 1e5 it is narrower than
#: any lobe the quadrature resolves (0.2°).
EXPONENT_RANGE = (1e-2, 1e5)
#: Where alpha is searched: 10× Mitsuba's clamp (ALPHA_MIN) up to a lobe far wider than any real surface.
ALPHA_RANGE = (1e-3, 4.0)
#: The linear parameters' range (params.py: kd, ks, albedo and Schlick F0 are all in [0, 1]).
LINEAR_RANGE = (0.0, 1.0)


@dataclass(frozen=True)
class StandIn:
    """One stand-in: its spec's name, the fixed parameters, what is fitted and how."""

    name: str  # as given, e.g. "phong:form=classic"
    model: str  # the model or alias, e.g. "phong", "ggx"
    fixed: dict[str, Any]
    linear: tuple[str, ...]  # fitted per channel in LINEAR_RANGE ("f0" means fresnel.f0, Schlick)
    search: str | None  # the searched parameter, or None
    bounds: tuple[float, float] = (1.0, 1.0)
    #: linear parameters whose basis does not depend on the searched one (the diffuse term)
    static: tuple[str, ...] = field(default=())
    #: whether f·cos is non-zero with every fitted linear parameter at 0 (a fixed weight, a Fresnel term)
    offset: bool = False

    def spec(self, values: dict[str, Any]) -> dict[str, Any]:
        """The parameters (fixed and ``values``) as a spec's parameters (``f0`` → Schlick Fresnel)."""
        out = dict(self.fixed)
        for key, value in values.items():
            if key == "f0":
                out["fresnel"] = {"type": "schlick", "f0": value}
            else:
                out[key] = value
        return out

    def build(self, values: dict[str, Any]) -> BRDF:
        return build_model(self.model, self.spec(values), where="MODEL", param_where=self.name)

    def full_spec(self, values: dict[str, Any]) -> dict[str, Any]:
        """A spec for :func:`brdfkit.brdf.from_spec` (the model's own, full name)."""
        return self.build(values).to_spec()


def stand_in(text: str) -> StandIn:
    """The :class:`StandIn` of a spec such as ``"blinn-phong:form=classic"``; a UserError for an
    unknown model or a bad parameter (checked by building the model once)."""
    if not isinstance(text, str):
        raise UserError(f"MODEL: expected a stand-in name such as {', '.join(STAND_INS)}, got {text!r}")
    name, pairs = split_spec(text)
    model = name.strip().lower()
    fixed = parse_pairs(pairs, where=f"MODEL {text}")
    probe = build_model(model, fixed, where="MODEL", param_where=name)  # checks the name and values
    if probe.model == "lambert":
        linear, search, bounds, static = ("albedo",), None, (1.0, 1.0), ("albedo",)
    elif probe.model in ("phong", "blinn-phong"):
        linear, search, bounds, static = ("kd", "ks"), "exponent", EXPONENT_RANGE, ("kd",)
    elif probe.model == "microfacet":
        if getattr(probe, "multiple_scattering", "none") != "none":
            raise UserError(f"MODEL {text}: the stand-ins are single-scattering; leave multiple_scattering out")
        fixed = {**fixed, **({} if "distribution" in fixed or model in ("ggx", "beckmann")
                             else {"distribution": probe.distribution})}
        linear = ("kd", "f0")
        search, bounds, static = "alpha", ALPHA_RANGE, ("kd",)
        if "fresnel" in fixed:
            linear = ("kd",)
        if "roughness" in fixed:
            fixed = {**{k: v for k, v in fixed.items() if k != "roughness"}, "alpha": probe.alpha}
    else:
        raise UserError(f"MODEL {text}: no stand-in fit for model {probe.model!r}; expected one of "
                        f"{', '.join(STAND_INS)}")
    linear = tuple(k for k in linear if k not in fixed)
    if search in fixed:
        search = None
    weights = {"lambert": ("albedo",), "microfacet": ("kd", "fresnel")}.get(probe.model, ("kd", "ks"))
    offset = probe.model == "microfacet" or any(k in fixed for k in weights)
    return StandIn(text, model, fixed, linear, search, bounds, tuple(k for k in static if k in linear), offset)


# --- folk rules ------------------------------------------------------------------------------------

def _rgb(value) -> list[float]:
    return [float(value)] * 3 if isinstance(value, int | float) else [float(x) for x in as_rgb(value)]


def _grey(rgb) -> Any:
    vals = _rgb(rgb)
    return vals[0] if all(x == vals[0] for x in vals) else vals


def normal_albedo(truth: BRDF) -> Any:
    """The truth's directional albedo at normal incidence (RGB, or one number for grey)."""
    return _grey([min(max(float(x), 0.0), 1.0) for x in truth.directional_albedo(0.0)])


def folk_rule(s: StandIn, truth: BRDF) -> dict[str, Any] | None:
    """The folk conversion of ``truth`` to stand-in ``s`` (only the parameters the fit chooses), or
    None where no rule applies.  The rules and their sources: docs/fit.md."""
    classic = s.fixed.get("form") == "classic"
    if s.linear == ("albedo",) and s.search is None:
        return {"albedo": normal_albedo(truth)}
    if truth.model == "microfacet":
        alpha, kd, f0 = truth.alpha, _grey(truth.kd), _grey(truth.fresnel.eval(1.0))
        if s.search == "exponent":
            n = max(2.0 / alpha**2 - 2.0, 0.0)  # Walters et al. 2007 / the BRDF Explorer's rule
            if s.model == "phong":
                n /= 4.0  # Blinn-Phong's exponent is ≈ 4× Phong's (Fisher & Woo 1994)
            rule = {"exponent": n, "kd": kd, "ks": f0}
        elif s.search == "alpha":
            rule = {"alpha": alpha, "kd": kd, "f0": f0}
        else:
            return None
    elif truth.model in ("phong", "blinn-phong") and s.search == "alpha" and truth.form != "classic":
        n = truth.exponent if truth.model == "blinn-phong" else 4.0 * truth.exponent
        rule = {"alpha": math.sqrt(2.0 / (n + 2.0)), "kd": _grey(truth.kd), "f0": _grey(truth.ks)}
    else:
        return None
    if classic:  # the classic coefficients from the normalized ones (docs/classic-vs-physical.md)
        n = rule["exponent"]
        norm = blinn_phong_exact_norm(n) if s.model == "blinn-phong" else (n + 2.0) / (2.0 * math.pi)
        rule["kd"] = _grey([x / math.pi for x in _rgb(rule["kd"])])
        rule["ks"] = _grey([min(x * norm, 1.0) for x in _rgb(rule["ks"])])
    return {k: v for k, v in rule.items() if k in s.linear or k == s.search}
