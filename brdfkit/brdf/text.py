"""Models written as text, as a user types them: ``blinn-phong exponent=50`` or ``ggx:alpha=0.2``.

A spec names a model of :data:`brdfkit.brdf.MODELS` or one of the
:data:`brdfkit.brdf.ALIASES` (``ggx``/``beckmann`` are the microfacet model with that
distribution), followed by ``key=value`` parameters (``table.key=value`` for a
parameter that is itself a table, e.g. ``fresnel.type=schlick``).  Values are read as a
number, a comma-separated list of numbers (a colour), ``true``/``false``, or
else kept as text (a form or distribution name).  The model itself checks the
values, through :func:`brdfkit.brdf.from_spec`; its messages are passed on as
:class:`~brdfkit.errors.UserError`, prefixed with where the spec came from.
"""

from __future__ import annotations

import inspect
from typing import Any

from . import ALIASES, BRDF, MODELS, from_spec
from ..errors import UserError, did_you_mean, quote


def known_names() -> list[str]:
    """Every name a spec may start with: the registered models and the aliases whose model is there."""
    return sorted(set(MODELS) | {a for a, s in ALIASES.items() if s["model"] in MODELS})


def model_parameters() -> dict[str, list[str]]:
    """Parameter name → the registered models that take it (from their constructors)."""
    out: dict[str, list[str]] = {}
    for name, cls in sorted(MODELS.items()):
        for p in inspect.signature(cls.__init__).parameters:
            if p != "self":
                out.setdefault(p, []).append(name)
    return out


def parse_value(text: str) -> Any:
    """A parameter value typed on the command line: number, list of numbers, bool or text."""
    s = text.strip()
    if s.lower() in ("true", "false"):
        return s.lower() == "true"
    parts = [p.strip() for p in s.split(",")]
    try:
        numbers = [float(p) for p in parts]
    except ValueError:
        return s
    return numbers[0] if len(numbers) == 1 else numbers


def parse_pairs(pairs: list[str], *, where: str) -> dict[str, Any]:
    """``["key=value", ...]`` → a dict; a malformed or repeated pair is a UserError naming it.

    A dotted key fills a table: ``fresnel.type=schlick fresnel.f0=0.04`` gives
    ``{"fresnel": {"type": "schlick", "f0": 0.04}}`` (the form a model's spec expects).
    """
    out: dict[str, Any] = {}
    for pair in pairs:
        key, eq, value = pair.partition("=")
        key = key.strip()
        path = key.split(".")
        if not eq or not all(path) or not value.strip():
            raise UserError(f"{where}: expected key=value (or table.key=value), got {quote(pair)}")
        table = out
        for i, part in enumerate(path[:-1]):
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise UserError(f"{where}: {'.'.join(path[:i + 1])!r} is given both as a value and as a table")
        if path[-1] in table:
            raise UserError(f"{where}: parameter {quote(key)} given twice")
        table[path[-1]] = parse_value(value)
    return out


def split_pairs(text: str) -> list[str]:
    """``"alpha=0.2,albedo=0.8,0.2,0.1"`` → ``["alpha=0.2", "albedo=0.8,0.2,0.1"]``.

    Pairs are separated by ``,`` or ``:``; a piece without ``=`` continues the previous value,
    so a colour's commas need no quoting.
    """
    pairs: list[str] = []
    for piece in text.replace(":", ",").split(","):
        if "=" in piece or not pairs:
            pairs.append(piece)
        else:
            pairs[-1] += "," + piece
    return [p for p in pairs if p.strip()]


def parse_option_value(text: str, *, where: str) -> Any:
    """A parameter option's value: a table when it holds ``key=value`` pairs
    (``--fresnel type=schlick,f0=0.04``), else as :func:`parse_value`."""
    if "=" in text:
        return parse_pairs(split_pairs(text), where=where)
    return parse_value(text)


def split_spec(text: str) -> tuple[str, list[str]]:
    """``"ggx:alpha=0.2,fresnel.f0=0.04"`` → ``("ggx", ["alpha=0.2", "fresnel.f0=0.04"])`` (see :func:`split_pairs`)."""
    name, _, rest = text.partition(":")
    return name.strip(), split_pairs(rest)


def build_model(name: str, params: dict[str, Any], *, where: str, param_where: str | None = None) -> BRDF:
    """The model ``name`` (or alias) with ``params``; bad names and values are UserErrors.

    Messages about the name start with ``where`` (e.g. ``MODEL``), those about a parameter with
    ``param_where`` (e.g. ``--compare ggx``), followed by ``.key``.
    """
    param_where = param_where or where
    key = name.strip().lower()
    if key in ALIASES and ALIASES[key]["model"] in MODELS:
        base = dict(ALIASES[key])
    elif key in MODELS:
        base = {"model": key}
    else:
        raise UserError(f"{where}: unknown model {quote(name)}; expected one of {', '.join(known_names())}"
                        f"{did_you_mean(name, known_names())}")
    for k, value in params.items():
        if k in base and k != "model" and base[k] != value:
            raise UserError(f"{param_where}.{k}: {quote(value)} contradicts the alias {quote(name)} ({k}={quote(base[k])})")
        if k == "model":
            raise UserError(f"{param_where}: 'model' is not a parameter; name the model first, e.g. 'ggx:alpha=0.2'")
    try:
        return from_spec({**base, **params}, where=param_where)
    except (ValueError, TypeError) as err:
        raise UserError(str(err)) from None


def parse_spec(text: str, *, where: str = "model", inherit=None) -> BRDF:
    """A model from one ``name[:key=value,...]`` string.

    ``inherit(name, params)`` (optional) gives parameters the string does not set itself — ``brdfkit
    plot --compare`` takes them from the plot's first model (:func:`brdfkit.plot.spec.parse_spec`).
    """
    name, pairs = split_spec(text)
    if not name:
        raise UserError(f"{where}: expected MODEL[:key=value,...], got {quote(text)}")
    params = parse_pairs(pairs, where=f"{where} {text}")
    if inherit is not None:
        params = {**inherit(name, params), **params}
    return build_model(name, params, where=where, param_where=f"{where} {name}")


def _resolve(name: str) -> dict[str, Any] | None:
    """The alias's preset, or ``{"model": name}``; None for an unknown name (build_model reports it)."""
    key = name.strip().lower()
    if key in ALIASES and ALIASES[key]["model"] in MODELS:
        return dict(ALIASES[key])
    return {"model": key} if key in MODELS else None


def _value_text(value: Any) -> str:
    """A parameter value as :func:`parse_value` reads it back: a grey colour as one number."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        if value and all(v == value[0] for v in value):
            return _value_text(value[0])
        return ",".join(_value_text(v) for v in value)
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value)


def spec_pairs(model: BRDF, *, only_changed: bool = True) -> tuple[str, list[str]]:
    """The name and ``key=value`` pairs that :func:`parse_spec` turns back into ``model``: the
    inverse of :func:`split_spec` (a table as dotted keys, a grey colour as one number).

    The name is an alias where one fits (``ggx`` for a GGX microfacet model); with ``only_changed``
    a parameter at the default of that name is left out, so the text is as short as it can be.
    """
    spec = model.params()
    name = model.model
    for alias, preset in ALIASES.items():
        if preset["model"] == name and all(spec.get(k) == v for k, v in preset.items() if k != "model"):
            name = alias
            break
    base = _resolve(name) or {}
    try:
        defaults = build_model(name, {}, where="model").params() if only_changed else {}
    except UserError:  # a model with a parameter it cannot do without: every parameter is written
        defaults = {}

    def flat(prefix: str, value: Any):
        if isinstance(value, dict):
            for k, v in value.items():
                yield from flat(f"{prefix}.{k}", v)
        else:
            yield prefix, value

    pairs = []
    for key, value in spec.items():
        if key in base or (only_changed and defaults.get(key) == value):
            continue
        pairs += [f"{k}={_value_text(v)}" for k, v in flat(key, value)]
    return name, pairs


def spec_text(model: BRDF, *, only_changed: bool = True) -> str:
    """``model`` as one ``name[:key=value,...]`` string (the ``--compare`` form), see :func:`spec_pairs`."""
    name, pairs = spec_pairs(model, only_changed=only_changed)
    return name + (":" + ",".join(pairs) if pairs else "")
