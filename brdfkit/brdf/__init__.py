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

#: model name → class (the names scene files and plugin specs use).
MODELS: dict[str, type[BRDF]] = {cls.model: cls for cls in (Lambert, Phong, BlinnPhong, Microfacet)}


def from_spec(spec: dict[str, Any], *, where: str = "material") -> BRDF:
    """Build a model from ``{"model": name, **parameters}``.

    Errors are ``ValueError`` messages that start with ``where`` (e.g. the
    scene file and key path) and name the key, the value and what is allowed.
    """
    if not isinstance(spec, dict):
        raise ValueError(f"{where}: expected a table with a 'model' key, got {spec!r}")
    return build(MODELS, spec, key="model", what="model", where=where)


__all__ = ["BRDF", "Sample", "Lambert", "Phong", "BlinnPhong", "Microfacet", "MODELS", "from_spec"]
