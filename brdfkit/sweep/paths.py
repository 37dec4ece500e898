"""Key paths (``scene.lights[0].position``, ``model.exponent``): parse, read, set, flatten.

A path is dot-separated names, each optionally followed by ``[i]`` array indices (from 0), the
way scene-file error messages name keys.  In TOML a path with brackets must be quoted
(``"scene.lights[0].position" = …``); nested tables (``[grid.model]`` ``exponent = …``) give
the same paths as dotted keys.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from brdfkit.errors import UserError, quote
from brdfkit.params import show

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*")
_INDEX = re.compile(r"\[(\d+)\]")
#: Keys that name what a table *is* (a BRDF's model, a light's, shape's or Fresnel term's type):
#: setting one to a new value starts the table afresh, so the old kind's keys do not linger.
KIND_KEYS = ("model", "type")

Step = str | int


def parse(path: str, *, where: str) -> tuple[Step, ...]:
    """``"lights[0].position"`` → ``("lights", 0, "position")``; a :class:`UserError` if malformed."""
    steps: list[Step] = []
    if not isinstance(path, str) or not path:
        raise UserError(f"{where}: expected a key path like model.exponent or scene.lights[0].position, "
                        f"got {show(path)}")
    for part in path.split("."):
        m = _NAME.match(part)
        if not m:
            raise UserError(f"{where}: {quote(path)}: expected a key name at {quote(part)} (letters, digits, _ and -)")
        steps.append(m.group(0))
        rest = part[m.end():]
        while rest:
            m = _INDEX.match(rest)
            if not m:
                raise UserError(f"{where}: {quote(path)}: expected [INDEX] after {quote(steps[-1])}, got {quote(rest)}")
            steps.append(int(m.group(1)))
            rest = rest[m.end():]
    return tuple(steps)


def text(steps: tuple[Step, ...]) -> str:
    """The inverse of :func:`parse`."""
    out = ""
    for s in steps:
        out += f"[{s}]" if isinstance(s, int) else (f".{s}" if out else s)
    return out


def flatten(table: dict, *, where: str, leaves_are_arrays: bool = False, label: str = "") -> list[tuple[str, Any, str]]:
    """(path, value, origin) for every leaf of nested tables; keys may themselves be dotted paths.

    ``leaves_are_arrays``: a grid, whose every leaf must be an array of values (a table is always
    descended).  Otherwise a leaf is any non-table value.  ``label`` (the sweep file) leads a message.
    """
    out: list[tuple[str, Any, str]] = []

    def walk(prefix: str, x: dict, origin: str):
        for k, v in x.items():
            path = f"{prefix}.{k}" if prefix else str(k)
            org = f"{origin}.{k}" if origin else str(k)
            if isinstance(v, dict):
                walk(path, v, org)
            else:
                out.append((path, v, org))

    walk("", table, where)
    if leaves_are_arrays:
        for path, v, org in out:
            if not isinstance(v, list) or not v:
                raise UserError(f"{label + ': ' if label else ''}{org}: expected an array of one or more values for "
                                f"the axis {path}, got "
                                f"{show(v)} (a single vector is written [[x, y, z]])")
    return out


def get(data: Any, steps: tuple[Step, ...], default: Any = None) -> Any:
    """The value at ``steps`` in nested dicts/lists, or ``default`` where the path does not exist."""
    x = data
    for s in steps:
        if isinstance(s, int):
            if not isinstance(x, list) or s >= len(x):
                return default
            x = x[s]
        else:
            if not isinstance(x, dict) or s not in x:
                return default
            x = x[s]
    return x


def assign(data: dict, steps: tuple[Step, ...], value: Any, *, where: str, what: str) -> None:
    """Set ``steps`` in ``data`` to ``value`` (a copy), creating missing tables; arrays must already
    hold the index.  Setting a :data:`KIND_KEYS` key to a new value empties its table first."""
    x: Any = data
    for i, s in enumerate(steps[:-1]):
        nxt = steps[i + 1]
        at = text(steps[:i + 1])
        if isinstance(s, int):
            if not isinstance(x, list):
                raise UserError(f"{where}: {at} is not an array in {what}")
            if s >= len(x):
                raise UserError(f"{where}: {at}: {what} has {len(x)} entries (indices 0 to {len(x) - 1})")
            if not isinstance(x[s], (dict, list)):
                raise UserError(f"{where}: {at} is {show(x[s])} in {what}, not a table to set "
                                f"{text(steps)} in")
            x = x[s]
        else:
            if not isinstance(x, dict):
                raise UserError(f"{where}: {text(steps[:i])} is {show(x)} in {what}, not a table")
            if s not in x:
                x[s] = [] if isinstance(nxt, int) else {}
            elif not isinstance(x[s], (dict, list)):
                hint = (" (a named material: set materials." + x[s] + "... instead)"
                        if s == "material" and isinstance(x[s], str) else "")
                raise UserError(f"{where}: {at} is {show(x[s])} in {what}, not a table to set {text(steps)} in"
                                + hint)
            x = x[s]
    last = steps[-1]
    if isinstance(last, int):
        if not isinstance(x, list) or last >= len(x):
            n = len(x) if isinstance(x, list) else 0
            raise UserError(f"{where}: {text(steps)}: {what} has {n} entries (indices 0 to {n - 1})")
        x[last] = copy.deepcopy(value)
        return
    if not isinstance(x, dict):
        raise UserError(f"{where}: {text(steps[:-1])} is {show(x)} in {what}, not a table")
    if last in KIND_KEYS and x.get(last) != value:
        x.clear()
    x[last] = copy.deepcopy(value)


def apply_order(steps: tuple[Step, ...]) -> tuple:
    """Sort key for overrides: shallow paths first (a whole table before its keys), and within a
    table its kind key (``model``/``type``) before the others."""
    return (len(steps), 0 if steps and steps[-1] in KIND_KEYS else 1)
