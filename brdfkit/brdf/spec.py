"""Objects rebuilt from plain dicts — BRDF models and Fresnel terms share one mechanism.

A spec is ``{KEY: NAME, **parameters}`` (``KEY`` is ``"model"`` for BRDFs, ``"type"`` for
Fresnel terms).  :func:`build` checks the name against a registry and the keys against the
constructor's signature before calling it, so every error names ``where.key``, the value and
what is allowed.
"""

from __future__ import annotations

import inspect
from typing import Any, ClassVar

from ..errors import did_you_mean, misspelt, quote


class Specced:
    """``params()`` → constructor arguments; ``to_spec``, ``repr``, equality and hash follow from it."""

    #: The spec key holding the name ("model" or "type") and the attribute holding the name.
    spec_key: ClassVar[str] = ""

    def params(self) -> dict[str, Any]:
        raise NotImplementedError

    def spec_name(self) -> str:
        return getattr(self, self.spec_key)

    def to_spec(self) -> dict[str, Any]:
        return {self.spec_key: self.spec_name(), **self.params()}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params().items())
        return f"{type(self).__name__}({args})"

    def __eq__(self, other) -> bool:
        return type(self) is type(other) and self.to_spec() == other.to_spec()

    def __hash__(self):
        return hash(repr(self))


def build(registry: dict[str, type], spec: dict[str, Any], *, key: str, what: str, where: str):
    """``registry[spec[key]](**rest)``, every mistake a ``ValueError`` starting with ``where``."""
    names = ", ".join(map(repr, sorted(registry)))
    if key not in spec:
        typo = misspelt(key, spec)
        if typo is not None:
            raise ValueError(f"{where}.{typo}: unknown key{did_you_mean(typo, [key])}")
        raise ValueError(f"{where}.{key}: missing; expected one of {names}")
    from ..params import show

    name = spec[key]
    if not isinstance(name, str) or name not in registry:
        raise ValueError(f"{where}.{key}: expected one of {names}, got {show(name)}{did_you_mean(name, registry)}")
    cls = registry[name]
    params = {k: v for k, v in spec.items() if k != key}
    signature = inspect.signature(cls.__init__).parameters
    named = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    accepted = [p for p, par in signature.items() if p != "self" and par.kind in named]
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise ValueError(f"{where}.{unknown[0]}: unknown parameter for {what} {quote(name)}; "
                         f"allowed: {', '.join(accepted) or 'none'}{did_you_mean(unknown[0], accepted)}")
    missing = [p for p in accepted if signature[p].default is inspect.Parameter.empty and p not in params]
    if missing:
        raise ValueError(f"{where}.{missing[0]}: missing; {what} {quote(name)} needs {', '.join(missing)}")
    try:
        return cls(**params)
    except ValueError as err:
        raise ValueError(f"{where}.{err}") from None
