"""What the explorer shows, to and from the URL's query string, and its controls.

The query holds one ``m=`` per model in the ``brdfkit plot --compare`` form (``m=ggx:alpha=0.2``,
parsed by :func:`brdfkit.plot.spec.parse_spec`, no inheritance: each model says what it is) and
the view settings (``view``, ``light``, ``light_phi``, ``phi_d``, ``radius``, ``exposure``,
``channel``, ``cos``).  Every value is checked by the code that uses it — the model's constructor
(:mod:`brdfkit.params`), the plot data's own ranges — so a bad URL gives that check's message,
prefixed with where in the URL it was.  The controls' ranges are read from the same checks with
:func:`brdfkit.params.recording`; nothing here restates a range.
"""

from __future__ import annotations

import functools
import inspect
import math
from dataclasses import dataclass, field, replace
from typing import Any
from urllib.parse import parse_qsl, urlencode

from ..brdf import BRDF, MODELS
from ..errors import UserError
from ..params import Check, parse_float, recording
from ..plot import data as D
from ..plot import spec as S
from ..plot.data import PHI_D_DEG, PHI_LIGHT_DEG, THETA_LIGHT_DEG, THETA_VIEW_DEG

#: The models a new page shows: the plot's own first example (docs/plots.md).
DEFAULT_SPECS: tuple[str, ...] = ("blinn-phong:exponent=50", "ggx:alpha=0.2,kd=0.5,fresnel.type=schlick,fresnel.f0=0.3")

#: At most this many models overlaid (each view stays legible, and a URL stays a URL).
MAX_MODELS = 8

#: The views, in the order the page asks for them after a change: the numpy views (goal 100 ms) first,
#: the lit sphere (goal 300 ms) last, so that with two workers (:data:`brdfkit.explore.server.COMPUTE_PROCESSES`)
#: the albedo runs beside the slice rather than behind the sphere.
VIEWS: tuple[str, ...] = ("polar", "lobe", "slice", "albedo", "sphere")

#: What each view reads besides the models: the page asks again for a view only when one of these changes.
READS: dict[str, tuple[str, ...]] = {
    "polar": ("view", "cos", "channel", "radius"),
    "lobe": ("view", "cos", "channel", "radius"),
    "slice": ("phi_d", "channel"),
    "sphere": ("light", "light_phi", "exposure"),
    "albedo": ("channel",),
}

#: Default directions, degrees: those of ``brdfkit plot`` (:mod:`brdfkit.plot.data`).
LIGHT_PHI_DEG = PHI_LIGHT_DEG



def _checks_of(call) -> dict[str, Check]:
    """The checks ``call()`` makes, by name (the first of each)."""
    with recording() as checks:
        call()
    out: dict[str, Check] = {}
    for c in checks:
        out.setdefault(c.name, c)
    return out


def setting_checks() -> dict[str, Check]:
    """The URL's numeric settings → the check of :mod:`brdfkit.plot.data` that guards each."""
    found = {**_checks_of(lambda: D.view_direction(THETA_VIEW_DEG)),
             **_checks_of(lambda: D.light_direction(THETA_LIGHT_DEG, LIGHT_PHI_DEG)),
             **_checks_of(lambda: D.half_diff_slice_data(S.build_model("lambert", {}, where="model"), n=1))}
    return {"view": found["theta_view_deg"], "light": found["light_theta_deg"],
            "light_phi": found["light_phi_deg"], "phi_d": found["phi_d_deg"]}


@dataclass(frozen=True)
class State:
    """Everything the page shows: the models and the view settings (degrees, names)."""

    models: tuple[BRDF, ...]
    view: float = THETA_VIEW_DEG
    light: float = THETA_LIGHT_DEG
    light_phi: float = LIGHT_PHI_DEG
    phi_d: float = PHI_D_DEG
    radius: str = "auto"
    exposure: float | str = "auto"
    channel: str = "luminance"
    cos: bool = False
    #: which views to compute (all when empty); not part of the URL
    views: tuple[str, ...] = field(default=(), compare=False)

    def query(self) -> str:
        """The URL query of this state (the canonical, shortest form: defaults left out)."""
        pairs = [("m", S.spec_text(m)) for m in self.models]
        default = State(models=self.models)
        for key in ("view", "light", "light_phi", "phi_d", "radius", "exposure", "channel", "cos"):
            value = getattr(self, key)
            if value != getattr(default, key):
                pairs.append((key, _text(value)))
        return urlencode(pairs, safe=":,=")


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value)


def parse_query(query: str) -> State:
    """A :class:`State` from a URL query (``m=...&view=30``); every mistake a :class:`UserError`
    that names the URL key, the value and what is allowed.  No ``m`` at all: :data:`DEFAULT_SPECS`."""
    pairs = parse_qsl(query.lstrip("?"), keep_blank_values=True)
    known = {"m", "view", "light", "light_phi", "phi_d", "radius", "exposure", "channel", "cos", "views"}
    for key, _ in pairs:
        if key not in known:
            raise UserError(f"URL key {key!r}: unknown; expected one of {', '.join(sorted(known))}")
    specs = [v for k, v in pairs if k == "m"] or list(DEFAULT_SPECS)
    if len(specs) > MAX_MODELS:
        raise UserError(f"m: at most {MAX_MODELS} models, got {len(specs)}")
    models = tuple(parse_model(text, index=i) for i, text in enumerate(specs))
    values = {}
    for key, value in pairs:
        if key != "m":
            if key in values:
                raise UserError(f"{key}: given twice in the URL")
            values[key] = value
    state = State(models=models)
    checks = setting_checks()
    for key, check in checks.items():
        if key in values:
            try:
                number = parse_float(key, values[key], check.lo, check.hi, lo_open=check.lo_open,
                                     hi_open=check.hi_open)
            except ValueError as err:
                raise UserError(str(err)) from None
            state = replace(state, **{key: number})
    if "radius" in values:
        state = replace(state, radius=D.check_radius(values["radius"], name="radius"))
    if "channel" in values:
        state = replace(state, channel=D.check_channel(values["channel"], name="channel"))
    if "exposure" in values:
        state = replace(state, exposure=parse_exposure(values["exposure"]))
    if "cos" in values:
        if values["cos"] not in ("0", "1"):
            raise UserError(f"cos: expected 0 or 1, got {values['cos']!r}")
        state = replace(state, cos=values["cos"] == "1")
    if "views" in values:
        state = replace(state, views=parse_views(values["views"]))
    return state


def parse_views(text: str) -> tuple[str, ...]:
    """The URL's ``views=polar,lobe``: names among :data:`VIEWS` (empty: all)."""
    names = tuple(v for v in text.split(",") if v)
    for v in names:
        if v not in VIEWS:
            raise UserError(f"views: expected names among {', '.join(VIEWS)}, got {v!r}")
    return names


def parse_exposure(text: str) -> float | str:
    """``auto`` or a number of stops in the display transform's range (its own check)."""
    from ..display import check_exposure

    if text.strip().lower() == "auto":
        return "auto"
    try:
        value = float(text)
    except ValueError:
        raise UserError(f"exposure={text!r}: expected auto or a number of stops (e.g. 0, -1.5, 2)") from None
    return check_exposure(value, name="exposure")


def parse_model(text: str, *, index: int) -> BRDF:
    """Model ``index`` (0-based) of the URL from its ``name[:key=value,...]`` text."""
    where = f"model {index + 1}"
    name, pairs = S.split_spec(text)
    if not name:
        raise UserError(f"{where}: expected MODEL[:key=value,...] (e.g. ggx:alpha=0.2), got {text!r}")
    params = S.parse_pairs(pairs, where=f"{where} ({text})")
    return S.build_model(name, params, where=where, param_where=f"{where} ({name})")


# --- the controls ---------------------------------------------------------------------------------

def value_text(value: Any) -> str:
    """A parameter's value as its control shows it (a table as ``key=value`` pairs)."""
    if value is None:
        return ""
    if isinstance(value, dict):
        return ",".join(f"{k}={value_text(v)}" for k, v in value.items())
    return S._value_text(value)


def model_controls(name: str) -> list[dict[str, Any]]:
    """The controls of model ``name`` (see :func:`_model_controls`; built once per name: copies)."""
    return [dict(c) for c in _model_controls(name)]


@functools.lru_cache(maxsize=None)
def _model_controls(name: str) -> tuple[dict[str, Any], ...]:
    """The controls of model ``name`` (a model or an alias): one per constructor parameter the name
    leaves free, with the range, choices and wording of the check that guards it (recorded while
    the model is built with its defaults, and once per value of each choice), and its default as text.
    A parameter no such build checks (a table such as ``fresnel``, one that is only given on request
    such as ``ka`` or ``roughness``) is a text field; the model checks what is typed there."""
    preset = S._resolve(name)
    cls = MODELS[preset["model"]]
    checks: dict[str, Check] = {}

    def build(params):
        with recording() as made:
            model = S.build_model(name, params, where="model")
        for c in made:
            checks.setdefault(c.name, c)
        return model

    try:
        default = build({})
    except UserError:  # a model that needs a parameter given: its controls are text fields it checks
        default = None
    for c in list(checks.values()):
        if c.kind == "choice":
            for choice in c.choices:
                try:
                    build({c.name: choice})
                except UserError:
                    pass  # a combination the model refuses (its message says why when a user picks it)
    params = default.params() if default is not None else {}
    out = []
    for p, par in inspect.signature(cls.__init__).parameters.items():
        if p == "self" or p in preset:
            continue
        c = checks.get(p)
        # params() leaves out what is at a default that changes nothing (multiple_scattering = "none")
        given = params.get(p, None if par.default is inspect.Parameter.empty else par.default)
        control = {"name": p, "default": value_text(given)}
        if c is not None and c.kind in ("number", "integer", "colour", "choice", "bool"):
            control.update(kind=c.kind, lo=_finite(c.lo), hi=_finite(c.hi), lo_open=c.lo_open,
                           hi_open=c.hi_open, choices=list(c.choices), allowed=c.allowed)
        else:
            control.update(kind="text", allowed="checked by the model when given")
        instead_of = getattr(cls, "alternatives", {}).get(p)
        if instead_of is not None:  # typed, it is sent instead of that one (the model takes one or the other)
            control.update(instead_of=instead_of,
                           allowed=f"instead of {instead_of}, checked by the model when given")
        out.append(control)
    return tuple(out)


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def schema() -> dict[str, Any]:
    """Everything the page needs to build its controls: each model's, and the settings'."""
    settings = {k: {"lo": _finite(c.lo), "hi": _finite(c.hi), "allowed": c.allowed} for k, c in setting_checks().items()}
    defaults = State(models=())
    return {
        "models": {name: model_controls(name) for name in S.known_names()},
        "settings": settings,
        "radii": list(D.RADII),
        "channels": list(D.CHANNELS),
        "defaults": {k: getattr(defaults, k) for k in ("view", "light", "light_phi", "phi_d", "radius", "exposure",
                                                       "channel", "cos")},
        "max_models": MAX_MODELS,
        "views": list(VIEWS), "reads": READS,
    }


def model_state(model: BRDF) -> dict[str, Any]:
    """One model as the page holds it: its (alias) name, its spec text, each control's value."""
    name, _ = S.spec_pairs(model)
    params = model.params()
    return {"name": name, "spec": S.spec_text(model),
            "values": {c["name"]: value_text(params[c["name"]]) if c["name"] in params else c["default"]
                       for c in _model_controls(name)}}


# --- the fitted stand-ins -------------------------------------------------------------------------

def stand_in_names(model: BRDF) -> tuple[str, ...]:
    """The stand-ins the page offers for ``model``: those of :data:`brdfkit.fit.STAND_INS` of another
    kind than its own (for GGX: Lambert, the Phongs and Blinn-Phongs in both forms, not GGX or
    Beckmann, which are microfacet models as it is)."""
    from ..fit import STAND_INS

    return tuple(n for n in STAND_INS if S.parse_spec(n, where="stand-in").model != model.model)


def stand_in_plan(state: State, of: str) -> tuple[BRDF, tuple[str, ...]]:
    """Model ``of`` (1-based, the URL's ``of=``) of ``state`` and the names of its stand-ins; a
    UserError when ``of`` names no model or the stand-ins would make more than :data:`MAX_MODELS`."""
    n = len(state.models)
    try:
        index = int(of)
    except ValueError:
        index = 0
    if not 1 <= index <= n:
        raise UserError(f"of: expected a model number from 1 to {n}, got {of!r}")
    model = state.models[index - 1]
    names = stand_in_names(model)
    if n + len(names) > MAX_MODELS:
        raise UserError(f"model {index}: its {len(names)} stand-ins ({', '.join(names)}) would make {n + len(names)} "
                        f"models; at most {MAX_MODELS} (remove some first)")
    return model, names


def stand_in(model: BRDF, name: str) -> dict[str, Any]:
    """The stand-in ``name`` fitted to ``model`` by :func:`brdfkit.fit.fit` (BRDF space, its defaults),
    as the page adds it: the model's state (:func:`model_state`), its fit's residual (relative RMS
    error of f·cos θ_l) and the parameters the fit returned."""
    from ..fit import fit

    r = fit(name, to=model, space="brdf")
    return {"stand_in": name, **model_state(r.brdf), "residual": r.residual, "parameters": r.parameters,
            "note": r.extra.get("note")}


# --- exports --------------------------------------------------------------------------------------

def plot_command(state: State) -> str:
    """The ``brdfkit plot`` command that draws the same models and settings (every view: --kind all)."""
    import shlex

    first, *rest = state.models
    name, pairs = S.spec_pairs(first)
    words = ["brdfkit", "plot", name, *pairs]
    for m in rest:
        words += ["--compare", S.spec_text(m)]
    if rest:
        words += ["--inherit", "none"]
    words += ["--kind", "all", "--theta-view", _text(state.view), "--theta-light", _text(state.light)]
    if state.light_phi != LIGHT_PHI_DEG:
        words += ["--phi-light", _text(state.light_phi)]
    if state.phi_d != PHI_D_DEG:
        words += ["--phi-d", _text(state.phi_d)]
    words += ["--radius", state.radius, "--exposure", _text(state.exposure)]
    if state.channel != "luminance":
        words += ["--channel", state.channel]
    if state.cos:
        words.append("--cos")
    words += ["--out", "explore.png"]
    return " ".join(shlex.quote(w) for w in words)


def material_snippet(state: State) -> str:
    """The models as a scene file's ``[materials]`` table (docs/scene-format.md), one entry each."""
    from ..scene.dump import toml_value

    lines = ["[materials]"]
    for i, m in enumerate(state.models):
        lines.append(f"explore-{i + 1} = {toml_value(m.to_spec())}")
    return "\n".join(lines) + "\n"
