"""BRDF models, each written once against :mod:`brdfkit.brdf.ops`.

Use the classes directly, or build one from a plain dict (a scene file's
material table, a plugin property) with :func:`from_spec`.
"""

from __future__ import annotations

from typing import Any

from .base import BRDF, Sample
from .lambert import Lambert
from .microfacet import Microfacet
from .phong import BlinnPhong, Phong
from .spec import build
from brdfkit.errors import quote

#: model name → class (the names scene files and plugin specs use).
MODELS: dict[str, type[BRDF]] = {cls.model: cls for cls in (Lambert, Phong, BlinnPhong, Microfacet)}

#: Short names for a model with one parameter preset; accepted wherever a model name is
#: (scene files, ``from_spec``, the CLI).  A model's ``to_spec`` always gives the full name.
ALIASES: dict[str, dict[str, Any]] = {
    "ggx": {"model": "microfacet", "distribution": "ggx"},
    "beckmann": {"model": "microfacet", "distribution": "beckmann"},
}


def register_model(cls: type[BRDF]) -> type[BRDF]:
    """Make a model class known under ``cls.model`` (scene files, ``from_spec``, the Mitsuba plugin,
    the CLI); usable as a class decorator.  The built-in models are listed in :data:`MODELS` above."""
    if not (isinstance(cls, type) and issubclass(cls, BRDF) and cls.model):
        raise ValueError(f"register_model: expected a BRDF subclass with a model name, got {cls!r}")
    MODELS[cls.model] = cls
    return cls


def unregister_model(name: str) -> None:
    """Forget a model (tests that register a temporary one)."""
    MODELS.pop(name, None)


def model_names() -> list[str]:
    """Every name a spec's ``model`` may take: the registered models and the aliases."""
    return sorted(set(MODELS) | set(ALIASES))


def resolve_alias(spec: dict[str, Any], *, where: str = "material") -> dict[str, Any]:
    """``spec`` with an alias model name replaced by the model and its preset parameters."""
    name = spec.get("model")
    if not isinstance(name, str) or name not in ALIASES:
        return spec
    preset = ALIASES[name]
    for key, value in preset.items():
        if key != "model" and key in spec and spec[key] != value:
            raise ValueError(f"{where}.{key}: model {quote(name)} means {key} = {quote(value)}, got {quote(spec[key])}; "
                             f"use model = {quote(preset['model'])} to choose {key}")
    return {**spec, **preset}


def from_spec(spec: dict[str, Any], *, where: str = "material") -> BRDF:
    """Build a model from ``{"model": name, **parameters}`` (``name`` may be an alias, e.g. ``ggx``).

    Errors are ``ValueError`` messages that start with ``where`` (e.g. the
    scene file and key path) and name the key, the value and what is allowed.
    """
    from ..params import show

    if not isinstance(spec, dict):
        raise ValueError(f"{where}: expected a table with a 'model' key, got {show(spec)}")
    registry = {**MODELS, **{a: MODELS[p["model"]] for a, p in ALIASES.items()}}
    return build(registry, resolve_alias(spec, where=where), key="model", what="model", where=where)


__all__ = ["BRDF", "Sample", "Lambert", "Phong", "BlinnPhong", "Microfacet", "MODELS", "ALIASES", "from_spec",
           "model_names", "register_model", "unregister_model"]
