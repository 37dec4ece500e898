"""docs/plots.md shows one committed example of each plot kind, drawn by the command it prints."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from brdfkit.plot import figures as F

DOCS = Path(__file__).resolve().parents[2] / "docs"

#: Largest example PNG the docs may commit, bytes: the repository stays small.
MAX_EXAMPLE_BYTES = 300_000


def _commands() -> dict[str, list[str]]:
    """``docs/plots/NAME.png`` → the ``brdfkit plot`` argument list that writes it, from the page."""
    text = (DOCS / "plots.md").read_text().replace("\\\n", " ")
    out = {}
    for line in re.findall(r"^brdfkit plot .*$", text, flags=re.M):
        argv = shlex.split(line)[1:]
        out[argv[argv.index("--out") + 1]] = argv
    return out


@pytest.mark.parametrize("kind", F.KINDS)
def test_each_kind_has_a_small_committed_example_with_its_command(kind):
    name = f"docs/plots/{kind}.png"
    path = DOCS.parent / name
    assert path.is_file() and 0 < path.stat().st_size <= MAX_EXAMPLE_BYTES, name
    assert f"(plots/{kind}.png)" in (DOCS / "plots.md").read_text()
    argv = _commands()[name]
    assert argv[argv.index("--kind") + 1] == kind if "--kind" in argv else kind == "polar"


def test_every_example_on_the_page_exists():
    for name in _commands():
        assert (DOCS.parent / name).is_file(), name
    assert (DOCS.parent / "docs/plots/polar.png").is_file() and "docs/plots/polar.png" in (
        DOCS.parent / "README.md").read_text()
