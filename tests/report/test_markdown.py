"""report.md's one Markdown escape and table writer (brdfkit/report/markdown.py)."""

from __future__ import annotations

import re

from brdfkit.report import markdown as M

NAME = "tiny<script>alert(1)</script>|*x*"


def test_escape_shows_names_as_written_and_opens_no_html():
    out = M.escape(NAME)
    assert "<script>" not in out and r"\<script\>" in out
    assert re.search(r"(?<!\\)[|*<>]", out) is None  # every pipe, asterisk and angle bracket escaped


def test_escape_is_markdown_not_html():
    # Quotes and apostrophes read as written (report.md once showed Mitsuba&#x27;s and &quot;Not reached&quot;).
    text = "Mitsuba's \"Not reached\" R&D"
    assert M.escape(text) == text
    # An ampersand that would start an entity is escaped, so it too shows as written.
    out = M.escape("&amp; &#39;")
    assert re.search(r"(?<!\\)&", out) is None
    assert re.sub(r"\\(.)", r"\1", out) == "&amp; &#39;"  # a renderer drops the backslashes: as written
    assert M.escape("a\nb") == "a b"


def test_table_keeps_one_cell_per_column():
    table = M.table(["a", "b"], [[NAME, 1.5]])
    row = table.splitlines()[2]
    assert row.count("|") - row.count("\\|") == 3
    assert table.splitlines()[1] == "|---|---|"
    assert "1.5" in row


def test_docs_state_the_verdict_the_report_uses():
    # docs/report.md once said "Bonferroni … agrees when at most 1 %" while the page said Šidák, 0.25 %.
    from pathlib import Path

    from brdfkit.report.questions import MAX_SIGNIFICANT

    text = (Path(__file__).parents[2] / "docs" / "report.md").read_text(encoding="utf-8")
    correctness = text[text.index("## 1 · Correctness"):text.index("## 2 ·")]
    assert "Šidák" in correctness and "Bonferroni" not in text
    assert f"{100 * MAX_SIGNIFICANT:g} %" in correctness
