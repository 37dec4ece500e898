"""Named parameter sets on which every cross-model check runs (``brdfkit validate`` and the tests).

A :class:`Case` is a model spec (as :func:`brdfkit.brdf.from_spec` takes it), the view angles
its sampler is tested at, and what it claims: classic forms are neither reciprocal nor energy
conserving, so those are measured and reported but not claimed.  Every case's model must be
registered in :data:`brdfkit.brdf.MODELS`: :func:`select_cases` refuses a case it cannot build
rather than leave it (and every test on it) out in silence.

The sets include the hard ones the issue names: exponent 1000, alpha 0.02, a view at 85°,
GGX and Beckmann, both maskings, a Lambertian base (``kd``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from brdfkit.brdf import BRDF, MODELS, from_spec

#: View angles (degrees) at which each sampler is tested unless a case says otherwise.
DEFAULT_VIEWS_DEG = (0.0, 45.0, 85.0)


@dataclass(frozen=True)
class Case:
    """One named parameter set.

    ``reciprocal``: the case claims f(l, v) = f(v, l) (every form but the classic ones, which
    are defined per unit incident light).  ``energy_conserving``: the case claims directional
    albedo ≤ 1 (a normalised, physically based form with kd + ks ≤ 1).  ``lossless``: no
    absorption (albedo 1, F = 1), so it runs the white-furnace render.  ``furnace_claimed``: it
    claims to vanish into the furnace within 1 % — False where a single-scattering microfacet
    model's known energy loss (rays reflected below the horizon, masking; what Kulla–Conty
    compensate) exceeds that: measured, reported.
    """

    name: str
    spec: dict[str, Any]
    views_deg: tuple[float, ...] = DEFAULT_VIEWS_DEG
    reciprocal: bool = True
    energy_conserving: bool = True
    lossless: bool = False
    furnace_claimed: bool = True
    note: str = ""

    @property
    def model_name(self) -> str:
        return self.spec["model"]

    def build(self) -> BRDF:
        return from_spec(dict(self.spec), where=f"case {self.name!r}")

    def physically_based(self) -> bool:
        """The model's own flag (classic and approximate forms say False)."""
        return bool(self.build().physically_based)

    def claims_albedo(self) -> bool:
        """Albedo ≤ 1 is claimed by a physically based form with kd + ks ≤ 1."""
        return self.physically_based() and self.energy_conserving


_CLASSIC_NOTE = "classic form: not reciprocal, not energy conserving (measured, not claimed)"
_CONDUCTOR_AU = {"type": "conductor", "eta": [0.143, 0.374, 1.442], "k": [3.983, 2.385, 1.603]}
_F_ONE = {"type": "one"}  # F ≡ 1: lossless apart from the single-scattering model's own loss

CASES: tuple[Case, ...] = (
    # Lambert
    Case("lambert-grey", {"model": "lambert", "albedo": 0.5}),
    Case("lambert-rgb", {"model": "lambert", "albedo": [0.1, 0.5, 0.9]}),
    Case("lambert-white", {"model": "lambert", "albedo": 1.0}, lossless=True),
    # Phong
    Case("phong-normalized-n20", {"model": "phong", "kd": 0.3, "ks": 0.6, "exponent": 20.0, "form": "normalized"}),
    Case("phong-normalized-n1000", {"model": "phong", "kd": 0.0, "ks": 1.0, "exponent": 1000.0,
                                    "form": "normalized"}),
    Case("phong-classic-n20", {"model": "phong", "kd": 0.3, "ks": 0.6, "exponent": 20.0, "form": "classic"},
         reciprocal=False, energy_conserving=False, note=_CLASSIC_NOTE),
    # Blinn-Phong
    Case("blinn-normalized-n50", {"model": "blinn-phong", "kd": 0.2, "ks": 0.8, "exponent": 50.0,
                                  "form": "normalized"}),
    Case("blinn-normalized-n1000", {"model": "blinn-phong", "kd": 0.0, "ks": 1.0, "exponent": 1000.0,
                                    "form": "normalized"}),
    Case("blinn-approx-n50", {"model": "blinn-phong", "kd": 0.0, "ks": 1.0, "exponent": 50.0, "form": "approx"},
         energy_conserving=False, note="(n+8)/(8π) approximation: reciprocal, overshoots albedo 1 (measured)"),
    Case("blinn-classic-n50", {"model": "blinn-phong", "kd": 0.3, "ks": 0.6, "exponent": 50.0, "form": "classic"},
         reciprocal=False, energy_conserving=False, note=_CLASSIC_NOTE),
    # Microfacet
    Case("ggx-a0.02-separable", {"model": "microfacet", "distribution": "ggx", "alpha": 0.02,
                                 "masking": "separable", "fresnel": _CONDUCTOR_AU}),
    Case("ggx-a0.3-height", {"model": "microfacet", "distribution": "ggx", "alpha": 0.3,
                             "masking": "height-correlated", "fresnel": _CONDUCTOR_AU}),
    Case("beckmann-a0.02-separable", {"model": "microfacet", "distribution": "beckmann", "alpha": 0.02,
                                      "masking": "separable", "fresnel": _CONDUCTOR_AU}),
    Case("beckmann-a0.1-mitsuba-g1", {"model": "microfacet", "distribution": "beckmann", "alpha": 0.1,
                                      "masking": "separable", "smith": "walter-rational", "fresnel": _CONDUCTOR_AU},
         note="Walter's rational G1, as Mitsuba's roughconductor: for the agreement check"),
    Case("beckmann-a0.5-height", {"model": "microfacet", "distribution": "beckmann", "alpha": 0.5,
                                  "masking": "height-correlated", "fresnel": _CONDUCTOR_AU}),
    Case("ggx-a0.2-kd-base", {"model": "microfacet", "distribution": "ggx", "alpha": 0.2, "masking": "separable",
                              "fresnel": {"type": "dielectric", "eta": 1.5}, "kd": 0.5}),
    Case("ggx-a0.05-white", {"model": "microfacet", "distribution": "ggx", "alpha": 0.05, "masking": "separable",
                             "fresnel": _F_ONE}, lossless=True),
    Case("beckmann-a0.05-white", {"model": "microfacet", "distribution": "beckmann", "alpha": 0.05,
                                  "masking": "height-correlated", "fresnel": _F_ONE}, lossless=True),
    Case("ggx-a0.3-white", {"model": "microfacet", "distribution": "ggx", "alpha": 0.3, "masking": "separable",
                            "fresnel": _F_ONE}, lossless=True, furnace_claimed=False,
         note="single scattering loses energy at this roughness (no multiple-scattering term): measured"),
)


def select_cases(names: list[str] | None = None) -> list[Case]:
    """The cases in order; ``names`` selects by case or model name.

    A case whose model is not registered is a ``LookupError``, not a silent omission: the tests
    and ``brdfkit validate`` run on every case, so a case that vanished would take its evidence
    with it.  An unknown name in ``names`` is a ``ValueError`` naming what is allowed.
    """
    unregistered = [c for c in CASES if c.model_name not in MODELS]
    if unregistered:
        c = unregistered[0]
        raise LookupError(f"case {c.name!r}: model {c.model_name!r} is not registered; registered models: "
                         f"{', '.join(sorted(MODELS))}")
    if not names:
        return list(CASES)
    known = {c.name for c in CASES} | {c.model_name for c in CASES}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"case {unknown[0]!r}: unknown; allowed: case names "
                         f"({', '.join(c.name for c in CASES)}) or model names "
                         f"({', '.join(sorted({c.model_name for c in CASES}))})")
    return [c for c in CASES if c.name in names or c.model_name in names]
