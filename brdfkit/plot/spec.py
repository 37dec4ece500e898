"""``brdfkit plot``'s model specs: a model written as text (``ggx:alpha=0.2``, the grammar and its errors
in :mod:`brdfkit.brdf.text`), what a ``--compare`` model inherits from the first, and ``fit:MODEL``."""

from __future__ import annotations

import inspect
from typing import Any

from ..brdf import ALIASES, BRDF, MODELS  # noqa: F401 - ALIASES, MODELS: public here too
# A model written as text (``ggx:alpha=0.2``) is the BRDF layer's (brdfkit/brdf/text.py); plot's own part
# is what a --compare model inherits from the first, and the fit: prefix.
from ..brdf import text as T
from ..brdf.text import (build_model, known_names, model_parameters, parse_option_value, parse_pairs,  # noqa: F401
                         parse_value, spec_pairs, spec_text, split_pairs, split_spec, _resolve, _value_text)


def parse_spec(text: str, *, where: str = "--compare", like: BRDF | None = None) -> BRDF:
    """A model from one ``name[:key=value,...]`` string (the ``--compare`` form,
    :func:`brdfkit.brdf.text.parse_spec`).

    With ``like`` (the plot's first model), the parameters the string does not set are taken from it
    by :func:`inherited_params`, so that a comparison compares like with like.
    """
    inherit = None if like is None else (lambda name, params: inherited_params(like, name, params))
    return T.parse_spec(text, where=where, inherit=inherit)


#: ``--compare fit:MODEL``: the stand-in MODEL fitted to the plot's first model (brdfkit.fit, BRDF space).
FIT_PREFIX = "fit:"


def parse_compare(text: str, *, first: BRDF, like: BRDF | None) -> BRDF:
    """A ``--compare`` model: ``fit:MODEL`` is :func:`brdfkit.fit.fit` of MODEL to ``first``; anything
    else is :func:`parse_spec` (inheriting from ``like``)."""
    if text.strip().lower().startswith(FIT_PREFIX):
        from ..fit import fit

        return fit(text.strip()[len(FIT_PREFIX):], to=first).brdf
    return parse_spec(text, where="--compare", like=like)


#: The inheritance rule of ``brdfkit plot --compare`` in one sentence (``--help`` and the docs quote it).
INHERIT_RULE = (
    "A --compare model takes from MODEL every parameter it does not set itself when it is the same "
    "model (ggx and beckmann are both microfacet), so a sweep differs only in what it names; a "
    "different model takes the weights the two share: the diffuse weight (kd, Lambert's albedo) and "
    "the specular weight (ks of Phong/Blinn-Phong as a microfacet model's Schlick F0, and a microfacet "
    "model's Fresnel reflectance at normal incidence as ks); a Lambert model does not take a diffuse "
    "weight of 0 (it would be black). Classic-form weights are the lecture's "
    "coefficients, not reflectances, and are not carried across models or between forms. --inherit none "
    "turns this off.")


def _diffuse_weight(params: dict[str, Any], model: str) -> tuple[str, Any] | None:
    """The (key, value) of the diffuse weight a model's parameters give, as a reflectance."""
    if model == "lambert":
        return "albedo", params.get("albedo")
    if model == "microfacet":
        return "kd", params.get("kd")
    if "kd" in params and params.get("form") != "classic":
        return "kd", params["kd"]
    return None


def inherited_params(like: BRDF, name: str, given: dict[str, Any]) -> dict[str, Any]:
    """The parameters a ``--compare`` model ``name`` takes from ``like``, by :data:`INHERIT_RULE`.

    ``given`` are the parameters the spec sets itself (never overridden).  Returns only the inherited
    ones; an unknown ``name`` inherits nothing (:func:`build_model` names the error).
    """
    base = _resolve(name)
    if base is None:
        return {}
    target = base["model"]
    accepted = set(inspect.signature(MODELS[target].__init__).parameters) - {"self"}
    source = like.params()
    out: dict[str, Any] = {}
    if like.model == target:
        for key, value in source.items():
            if key in given or key in base or key not in accepted:
                continue
            if key == "smith" and source.get("distribution") != base.get("distribution", source.get("distribution")):
                continue  # Beckmann's Smith form means nothing to GGX
            if key == "alpha" and "roughness" in given:
                continue  # the spec gives the width its own way
            out[key] = value
        if "ka" in out and given.get("form", out.get("form")) != "classic":
            out.pop("ka")  # ka belongs to the classic form only
        if "form" in given and (given["form"] == "classic") != (source.get("form") == "classic"):
            for key in ("kd", "ks"):  # coefficients in one form are not reflectances in the other
                out.pop(key, None)
        return out
    # Different models: the weights they share, as reflectances.
    target_form = given.get("form", "normalized")
    diffuse = _diffuse_weight(source, like.model)
    if diffuse is not None and diffuse[1] is not None:
        key = {"lambert": "albedo", "microfacet": "kd"}.get(target, "kd")
        black = isinstance(diffuse[1], list | tuple | int | float) and not any(
            v for v in (diffuse[1] if isinstance(diffuse[1], list | tuple) else [diffuse[1]]))
        # A Lambert surface is its diffuse weight alone: a 0 from a model without a diffuse lobe would
        # leave nothing to see, so it keeps its own default.
        if key in accepted and key not in given and target_form != "classic" and not (black and target == "lambert"):
            out[key] = diffuse[1]
    if target == "microfacet" and "ks" in source and source.get("form") != "classic" and "fresnel" not in given:
        out["fresnel"] = {"type": "schlick", "f0": source["ks"]}
    if like.model == "microfacet" and "ks" in accepted and "ks" not in given and target_form != "classic":
        f0 = [float(x) for x in like.fresnel.eval(1.0)]
        out["ks"] = f0[0] if all(x == f0[0] for x in f0) else f0
    return out


