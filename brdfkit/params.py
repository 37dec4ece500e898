"""One validation path for every parameter a user gives: scene files, CLI options, Python constructors.

Each check takes the parameter's *name* (a key path such as ``lights[1].intensity`` or an
option such as ``--spp``) and the value, and returns the value in canonical form or raises
``ValueError("<name>: expected <what is allowed>, got <value>")``.  Nothing is coerced:
a string is not a number (``"0.5"``), a boolean is not a number (``true``), a nested list
is not a colour.  The scene loader prefixes the file name; the CLI turns the error into one
line and exit status 2; the models raise it as it is.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
from dataclasses import dataclass
from numbers import Real
from typing import Any, Callable, Iterator

import numpy as np

from .errors import did_you_mean, quote

#: Marks a key with no default: the file (or the constructor call) must give it.
REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One key of a scene-file table (a light's, a shape's): its name, its check, its default.

    ``check(name, value) -> value`` validates and canonicalises (raising ``ValueError`` that
    starts with ``name``); ``default`` is a value, :data:`REQUIRED`, or ``None`` for "derived
    from the other keys"; ``form`` tells the scene loader to convert the file's value first
    (``"transform"``: a ``to_world`` table or array → a matrix; ``"path"``: a file name
    relative to the scene file → an absolute path).  ``attr`` is the Python attribute (default:
    the key's name).
    """

    name: str
    check: Callable[[str, Any], Any]
    default: Any = REQUIRED
    form: str = ""
    attr: str = ""
    doc: str = ""

    @property
    def attribute(self) -> str:
        return self.attr or self.name

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


@dataclass(frozen=True)
class Check:
    """One check as it was made: the parameter's name, its kind ("number", "integer", "colour",
    "choice", "bool") and what it allows.  :func:`recording` collects them, so a user interface
    (``brdfkit explore``) reads each parameter's range from the check itself, never from a copy."""

    name: str
    kind: str
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()

    @property
    def allowed(self) -> str:
        """What the check allows, in the words of its error message."""
        if self.kind == "choice":
            return "one of " + ", ".join(map(repr, self.choices))
        if self.kind == "bool":
            return "true or false"
        if self.kind == "colour":
            return f"3 numbers, each {_interval(self.lo, self.hi, self.lo_open, self.hi_open)[len('a number '):]}" \
                   " (or one, for grey)"
        if self.kind == "integer":
            return f"an integer in [{self.lo:g}, {self.hi:g}]" if self.hi < math.inf else f"an integer ≥ {self.lo:g}"
        return _interval(self.lo, self.hi, self.lo_open, self.hi_open)


_RECORDER: contextvars.ContextVar[list | None] = contextvars.ContextVar("brdfkit_checks", default=None)


@contextlib.contextmanager
def recording() -> Iterator[list[Check]]:
    """Collect every :class:`Check` made inside the block (e.g. while a model is constructed)."""
    checks: list[Check] = []
    token = _RECORDER.set(checks)
    try:
        yield checks
    finally:
        _RECORDER.reset(token)


def _record(name: str, kind: str, **details) -> None:
    checks = _RECORDER.get()
    if checks is not None:
        checks.append(Check(name, kind, **details))


#: Longest value :func:`show` writes (a table of tables is summarised, not written out).
SHOW_LIMIT = 200


def show(x: Any) -> str:
    """A value as the user wrote it (TOML-ish), at most :data:`SHOW_LIMIT` characters."""
    text = _show(x)
    return text if len(text) <= SHOW_LIMIT else text[:SHOW_LIMIT - 5] + " ..." + text[-1]


def _show(x: Any) -> str:
    """A value as the user wrote it (TOML-ish): lists and numbers plainly, strings quoted and shortened
    (:func:`brdfkit.errors.quote`)."""
    if isinstance(x, (bool, np.bool_)):
        return "true" if x else "false"
    if isinstance(x, str):
        return quote(x)
    if isinstance(x, dict):
        inner = ", ".join(f"{k} = {_show(v)}" for k, v in list(x.items())[:8])
        return "a table {" + inner + (", ..." if len(x) > 8 else "") + "}"
    if isinstance(x, (list, tuple)):
        inner = ", ".join(_show(a) for a in list(x)[:8])
        return "[" + inner + (", ..." if len(x) > 8 else "") + "]"
    if isinstance(x, np.ndarray):
        return _show(x.tolist())
    if x is None:
        return "nothing"
    if isinstance(x, float):
        return repr(x)
    if isinstance(x, (int, np.integer, np.floating)):
        text = repr(x.item() if hasattr(x, "item") else x)
        return text if len(text) <= 40 else f"{text[:12]}... (an integer of {len(text)} digits)"
    # dates, times and anything else: the type, not a Python repr the user never wrote
    return f"a {type(x).__name__} ({x})"


def is_number(x: Any) -> bool:
    """A real number that is not a boolean (numpy scalars included)."""
    return isinstance(x, Real) and not isinstance(x, (bool, np.bool_))


def finite_or_inf(x) -> float:
    """``float(x)``, or ±inf for an integer too large for a float (TOML integers have no limit), so
    the range checks refuse it rather than raise OverflowError."""
    try:
        return float(x)
    except OverflowError:
        return math.inf if x > 0 else -math.inf


def _interval(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    if (lo, hi) == (-math.inf, math.inf):
        return "a finite number"
    if hi == math.inf:
        return f"a number {'>' if lo_open else '≥'} {lo:g}"
    if lo == -math.inf:
        return f"a number {'<' if hi_open else '≤'} {hi:g}"
    return f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def _in(x: float, lo: float, hi: float, lo_open: bool, hi_open: bool) -> bool:
    return math.isfinite(x) and (x > lo if lo_open else x >= lo) and (x < hi if hi_open else x <= hi)


def check_scalar(name: str, value, lo: float = -math.inf, hi: float = math.inf, *,
                 lo_open: bool = False, hi_open: bool = False) -> float:
    """A finite real number in the interval given (closed unless ``lo_open``/``hi_open``)."""
    _record(name, "number", lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open)
    if isinstance(value, np.ndarray) and value.shape == () and is_number(value.item()):
        value = value.item()
    if not (is_number(value) and _in(finite_or_inf(value), lo, hi, lo_open, hi_open)):
        raise ValueError(f"{name}: expected {_interval(lo, hi, lo_open, hi_open)}, got {show(value)}")
    return float(value)


def check_int(name: str, value, lo: int, hi: int | None = None, *, extra: tuple[int, ...] = ()) -> int:
    """An integer (not a bool, not a float such as 2.0) in [lo, hi], or one of ``extra``."""
    _record(name, "integer", lo=lo, hi=math.inf if hi is None else hi)
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if ok and (int(value) in extra or (int(value) >= lo and (hi is None or int(value) <= hi))):
        return int(value)
    allowed = f"an integer ≥ {lo}" if hi is None else f"an integer in [{lo}, {hi}]"
    allowed += "".join(f" or {e}" for e in extra)
    raise ValueError(f"{name}: expected {allowed}, got {show(value)}")


def parse_int(name: str, text: str, lo: int, hi: int | None = None, *, extra: tuple[int, ...] = ()) -> int:
    """A command-line integer: the text of a decimal integer, then :func:`check_int`."""
    try:
        value = int(str(text).strip())
    except ValueError:
        allowed = f"an integer ≥ {lo}" if hi is None else f"an integer in [{lo}, {hi}]"
        raise ValueError(f"{name}: expected {allowed}, got {quote(str(text))}") from None
    return check_int(name, value, lo, hi, extra=extra)


def parse_float(name: str, text: str, lo: float = -math.inf, hi: float = math.inf, *,
                lo_open: bool = False, hi_open: bool = False) -> float:
    """A command-line number: the text of a finite decimal number, then :func:`check_scalar`."""
    try:
        value = float(str(text).strip())
    except ValueError:
        raise ValueError(f"{name}: expected {_interval(lo, hi, lo_open, hi_open)}, got {quote(str(text))}") from None
    return check_scalar(name, value, lo, hi, lo_open=lo_open, hi_open=hi_open)


def check_rgb(name: str, value, lo: float = 0.0, hi: float = math.inf, *,
              lo_open: bool = False) -> tuple[float, float, float]:
    """A colour: one number (grey) or three, each finite and in [lo, hi] ((lo, hi] with ``lo_open``);
    three as a list, tuple or 1-D array of numbers.  A list of one (``[0.4]``) is neither form and is
    refused, as the scene format documents (one number, or three)."""
    _record(name, "colour", lo=lo, hi=hi, lo_open=lo_open)
    each = (f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]" if hi < math.inf
            else f"{'>' if lo_open else '≥'} {lo:g}")
    allowed = f"3 numbers {each} (or one, for grey)"
    vals = None
    if is_number(value):
        vals = [value]
    elif isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        vals = [value.item()]
    elif isinstance(value, np.ndarray) and value.ndim == 1 and value.dtype.kind in "iuf":
        vals = value.tolist() if len(value) == 3 else None
    elif isinstance(value, (list, tuple)) and all(is_number(a) for a in value):
        vals = list(value) if len(value) == 3 else None
    if vals is None or not all(_in(finite_or_inf(a), lo, hi, lo_open, False) for a in vals):
        if isinstance(value, (list, tuple, np.ndarray)) and len(value) == 1:
            allowed = f"3 numbers {each}, or one number for grey written without brackets"
        raise ValueError(f"{name}: expected {allowed}, got {show(value)}")
    vals = [float(a) for a in vals]
    return tuple(vals * 3) if len(vals) == 1 else tuple(vals)


#: The largest coordinate (world units) of a point, a vector or a translation: beyond it the
#: renderers' float32 positions lose every digit, and squared distances overflow.
MAX_EXTENT = 1e12
#: A vector shorter than this (world units) cannot be normalised meaningfully (user input is O(1)): a
#: light's direction, a spot's or a camera's target minus its position, a camera's up, a rotation axis.
MIN_VECTOR_LENGTH = 1e-9


def check_vec3(name: str, value) -> tuple[float, float, float]:
    """Three finite numbers (a point or a vector), each of magnitude at most :data:`MAX_EXTENT`."""
    vals = value.tolist() if isinstance(value, np.ndarray) and value.ndim == 1 else value
    if not (isinstance(vals, (list, tuple)) and len(vals) == 3
            and all(is_number(a) and math.isfinite(finite_or_inf(a)) for a in vals)):
        raise ValueError(f"{name}: expected 3 finite numbers, got {show(value)}")
    if max(abs(float(a)) for a in vals) > MAX_EXTENT:
        raise ValueError(f"{name}: expected 3 numbers of magnitude at most {MAX_EXTENT:g} (float32 positions "
                         f"lose every digit beyond), got {show(value)}")
    return tuple(float(a) for a in vals)


def check_choice(name: str, value, allowed: tuple[str, ...]) -> str:
    """One of the names ``allowed`` (exactly, case included)."""
    _record(name, "choice", choices=tuple(allowed))
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name}: expected one of {', '.join(map(repr, allowed))}, got {show(value)}"
                         f"{did_you_mean(value, allowed)}")
    return value


def check_bool(name: str, value) -> bool:
    """``true`` or ``false`` (not 0, 1 or a string)."""
    _record(name, "bool")
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: expected true or false, got {show(value)}")
    return bool(value)


def check_string(name: str, value) -> str:
    if not isinstance(value, str):
        raise ValueError(f"{name}: expected a string, got {show(value)}")
    return value


__all__ = ["REQUIRED", "Key", "Check", "recording", "show", "is_number", "check_scalar", "check_int", "parse_int", "parse_float", "check_rgb",
           "MAX_EXTENT", "MIN_VECTOR_LENGTH", "check_vec3", "check_choice", "check_bool", "check_string"]
