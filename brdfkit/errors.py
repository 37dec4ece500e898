"""The error a user's mistake raises, and the two helpers every message uses to show a value.

The CLI prints a :class:`UserError`'s message as one line and exits 2, no traceback.  A value the
user gave is shown through :func:`quote` (shortened: a 200,000-character name is not echoed whole)
and an unknown name is followed by :func:`did_you_mean` (the nearest known name, where one is close).
"""

from __future__ import annotations

import difflib
from typing import Iterable


class UserError(ValueError):
    """Bad input: the message names the file, the key path, the value and what is allowed."""


#: Longest quoted value in a message (characters of its repr): enough for any real name or path.
QUOTE_LIMIT = 80
#: How close (difflib's ratio, 0..1) a known name must be to an unknown one to be suggested.
SUGGEST_CUTOFF = 0.6


def quote(value, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)``, shortened reprlib-style when longer than ``limit``: the start, ``...`` and the
    length, e.g. ``'xxxxxxxx...' (200000 characters)``."""
    text = repr(value)
    if len(text) <= limit:
        return text
    if isinstance(value, (str, bytes)):
        return repr(value[:max(limit - 12, 8)]) + f"... ({len(value)} characters)"
    return text[:max(limit - 3, 8)] + "..."


#: Longest run of non-blank characters an error line keeps whole (a path is at most 4096 bytes on Linux).
LONGEST_WORD = 300


def shorten_words(message: str, limit: int = LONGEST_WORD) -> str:
    """``message`` with every run of non-blank characters longer than ``limit`` cut to its start and end
    (``xxxx…(200000 characters)…xxxx``): the last guard, in the CLI, for a value a message did not quote
    through :func:`quote` (a path of 200,000 characters)."""
    import re

    def cut(m):
        w = m.group(0)
        return f"{w[:limit // 3]}...({len(w)} characters)...{w[-limit // 6:]}"

    return re.sub(r"\S{%d,}" % (limit + 1), cut, message)


def misspelt(required: str, present: Iterable) -> str | None:
    """Of the keys ``present`` in a table that lacks the ``required`` one, the one that looks like a typo of
    it (``tye`` for ``type``), if any: the message then names that key rather than "type is missing"."""
    for key in present:
        if isinstance(key, str) and key != required and did_you_mean(key, [required]):
            return key
    return None


def did_you_mean(name, known: Iterable) -> str:
    """``"; did you mean 'cornell-box'?"`` when one of ``known`` is close to ``name``, else ``""``:
    appended to a message that names an unknown scene, model, key, option, metric or command."""
    if not isinstance(name, str) or not name or len(name) > 200:
        return ""
    candidates = {str(k): k for k in known}
    lowered = {c.lower(): c for c in candidates}
    if name.lower() in lowered and lowered[name.lower()] != name:  # only the case differs
        return f"; did you mean {quote(lowered[name.lower()])}?"
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=SUGGEST_CUTOFF)
    return f"; did you mean {quote(close[0])}?" if close else ""
