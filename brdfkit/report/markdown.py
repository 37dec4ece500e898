"""report.md's Markdown: the one escape and the one table writer of the report.

Text is escaped for Markdown, not HTML: a scene name or sentence shows as written in any CommonMark
renderer *and* reads as written in the raw file (``Mitsuba's``, not ``Mitsuba&#x27;s``). CommonMark lets
a backslash escape any ASCII punctuation, so the characters that would start emphasis, code, links,
headings, table cells or raw HTML are backslash-escaped; ``&`` only where it would start an entity.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

from .html import format_cell

#: Characters that change the meaning of inline Markdown (or a table row, or raw HTML) when unescaped,
#: and an ``&`` that a Markdown renderer would read as the start of an entity (``&amp;``, ``&#39;``).
_SPECIAL = re.compile(r"[\\`*_\[\]|#<>]|&(?=#?\w+;)")


def escape(text: object) -> str:
    """``text`` for report.md, shown as written: Markdown's special characters backslash-escaped, line
    breaks as spaces (a table cell is one line)."""
    s = _SPECIAL.sub(lambda m: "\\" + m.group(0), str(text))
    return s.replace("\r", " ").replace("\n", " ")


def table(headers: Sequence[object], rows: Iterable[Sequence[object]]) -> str:
    """A Markdown table; cells formatted like the page's (:func:`brdfkit.report.html.format_cell`)."""
    lines = ["| " + " | ".join(escape(h) for h in headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(escape(format_cell(c)) for c in row) + " |" for row in rows]
    return "\n".join(lines)
