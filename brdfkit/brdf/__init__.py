"""BRDF models, each written once against :mod:`brdfkit.brdf.ops`.

Use the classes directly, or build one from a plain dict (a scene file's
material table, a plugin property) with :func:`from_spec`.
"""

from __future__ import annotations

import inspect
from typing import Any

from .base import BRDF, Sample
from .lambert import Lambert
from .microfacet import Microfacet
from .phong import BlinnPhong, Phong

#: model name → class (the names scene files and plugin specs use).
MODELS: dict[str, type[BRDF]] = {cls.model: cls for cls in (Lambert, Phong, BlinnPhong, Microfacet)}


def from_spec(spec: dict[str, Any], *, where: str = "material") -> BRDF:
    """Build a model from ``{"model": name, **parameters}``.

    Errors are ``ValueError`` messages that start with ``where`` (e.g. the
    scene file and key path) and name the key, the value and what is allowed.
    """
    if not isinstance(spec, dict):
        raise ValueError(f"{where}: expected a table with a 'model' key, got {spec!r}")
    if "model" not in spec:
        raise ValueError(f"{where}.model: missing; expected one of {', '.join(map(repr, sorted(MODELS)))}")
    name = spec["model"]
    if name not in MODELS:
        raise ValueError(f"{where}.model: expected one of {', '.join(map(repr, sorted(MODELS)))}, got {name!r}")
    cls = MODELS[name]
    params = {k: v for k, v in spec.items() if k != "model"}
    signature = inspect.signature(cls.__init__).parameters
    accepted = [p for p in signature if p != "self"]
    missing = [p for p in accepted if signature[p].default is inspect.Parameter.empty and p not in params]
    if missing:
        raise ValueError(f"{where}.{missing[0]}: missing; model {name!r} needs {', '.join(missing)}")
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise ValueError(f"{where}.{unknown[0]}: unknown parameter for model {name!r}; "
                         f"allowed: {', '.join(accepted)}")
    try:
        return cls(**params)
    except ValueError as err:
        raise ValueError(f"{where}.{err}") from None


__all__ = ["BRDF", "Sample", "Lambert", "Phong", "BlinnPhong", "Microfacet", "MODELS", "from_spec"]
