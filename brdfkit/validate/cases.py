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
from brdfkit.errors import did_you_mean, quote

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
    # Microfacet with multiple-scattering compensation (docs/multiple-scattering.md)
    Case("ggx-a1-white-kulla-conty", {"model": "microfacet", "distribution": "ggx", "alpha": 1.0,
                                      "masking": "height-correlated", "fresnel": _F_ONE,
                                      "multiple_scattering": "kulla-conty"}, lossless=True),
    Case("ggx-a0.6-gold-kulla-conty", {"model": "microfacet", "distribution": "ggx", "alpha": 0.6,
                                       "masking": "height-correlated", "fresnel": _CONDUCTOR_AU,
                                       "multiple_scattering": "kulla-conty"}),
    Case("ggx-a0.6-white-turquin", {"model": "microfacet", "distribution": "ggx", "alpha": 0.6, "masking": "separable",
                                    "fresnel": _F_ONE, "multiple_scattering": "turquin"}, reciprocal=False,
         lossless=True, note="Turquin 2019 scales f by a function of v alone: not reciprocal (measured)"),
)


#: The distribution checks (the weak white furnace of each normal distribution): selectable by name,
#: run by default and with any microfacet case only when no selection is given.
DISTRIBUTION_CHECKS = ("ggx-distribution", "beckmann-distribution")


def case_from_spec(text: str) -> Case:
    """A case from a model spec, ``MODEL[:key=value,...]`` as ``brdfkit plot --compare`` takes it
    (``ggx:alpha=0.5``).  Its claims follow from the model: reciprocity unless a classic form or
    Turquin's multiple-scattering compensation; albedo ≤ 1 for a physically based form whose
    largest kd + ks is at most 1; the white furnace
    for a lossless model (albedo 1, or F = 1 with no diffuse base), claimed within 1 % except by a
    single-scattering microfacet model rougher than alpha 0.05 (its energy loss is measured)."""
    import numpy as np

    from brdfkit.brdf.text import parse_spec

    model = parse_spec(text, where="--case")
    spec = model.to_spec()
    peak = lambda key: float(np.max(spec.get(key, 0.0)))  # noqa: E731
    conserving = bool(model.physically_based) and peak("kd") + peak("ks") <= 1.0
    if spec["model"] == "lambert":
        lossless = peak("albedo") == 1.0 and float(np.min(spec["albedo"])) == 1.0
    elif spec["model"] == "microfacet":
        lossless = spec.get("fresnel", {}).get("type") == "one" and peak("kd") == 0.0
    else:
        lossless = False
    single = spec["model"] == "microfacet" and spec.get("multiple_scattering", "none") == "none"
    furnace = not (single and float(spec.get("alpha", 0.0)) > 0.05)
    return Case(text, spec, reciprocal=model.reciprocal, energy_conserving=conserving, lossless=lossless,
                furnace_claimed=furnace, note="" if furnace else "single scattering loses energy at this roughness")


def select_cases(names: list[str] | None = None) -> list[Case]:
    """The cases in order; ``names`` selects by exact case name, by model name (every case of that
    model), or by model spec (``ggx:alpha=0.5``, a case of its own; see :func:`case_from_spec`).

    A case whose model is not registered is a ``LookupError``, not a silent omission: the tests
    and ``brdfkit validate`` run on every case, so a case that vanished would take its evidence
    with it.  An unknown name in ``names`` is a ``ValueError`` naming what is allowed.
    """
    unregistered = [c for c in CASES if c.model_name not in MODELS]
    if unregistered:
        c = unregistered[0]
        raise LookupError(f"case {quote(c.name)}: model {quote(c.model_name)} is not registered; registered models: "
                         f"{', '.join(sorted(MODELS))}")
    if not names:
        return list(CASES)
    by_name = {c.name: c for c in CASES}
    models = {c.model_name for c in CASES}
    out: list[Case] = []
    for name in names:
        if name in by_name:
            picked = [by_name[name]]
        elif name in models:
            picked = [c for c in CASES if c.model_name == name]
        elif name in DISTRIBUTION_CHECKS:
            picked = []
        elif ":" in name or _is_model_name(name):
            from brdfkit.errors import UserError

            try:
                picked = [case_from_spec(name)]
            except UserError as err:
                raise ValueError(str(err).removeprefix("--case: ").removeprefix("--case ")) from None
        else:
            known = [c.name for c in CASES] + list(DISTRIBUTION_CHECKS) + list(models)
            raise ValueError(f"case {quote(name)}: unknown; allowed: case names "
                             f"({', '.join(c.name for c in CASES)}), {', '.join(DISTRIBUTION_CHECKS)}, "
                             f"model names ({', '.join(sorted(models))}) or a model spec such as 'ggx:alpha=0.5'"
                             f"{did_you_mean(name, known)}")
        out += [c for c in picked if c not in out]
    return out


def selected_distributions(names: list[str] | None) -> tuple[str, ...]:
    """The distribution checks a selection asks for: all when there is no selection."""
    if not names:
        return DISTRIBUTION_CHECKS
    return tuple(n for n in DISTRIBUTION_CHECKS if n in names)


def _is_model_name(name: str) -> bool:
    from brdfkit.brdf.text import known_names

    return name.strip().lower() in known_names()
