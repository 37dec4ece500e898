"""Every command's and subcommand's ``--help`` prints and exits 0 (a help text is %-formatted by argparse:
one stray % in a one-line help broke ``brdfkit bench --help``)."""

from __future__ import annotations

import pytest

from brdfkit.bench import BENCHMARKS
from brdfkit.cli import COMMANDS, main
from brdfkit.cli.lecture import LECTURE_COMMANDS

ALL = ([[name] for name in COMMANDS] + [["bench", name] for name in BENCHMARKS]
       + [["lecture", name] for name in LECTURE_COMMANDS])


@pytest.mark.parametrize("words", [[]] + ALL, ids=lambda w: " ".join(w) or "brdfkit")
def test_help_prints_and_exits_0(words, capsys):
    assert main([*words, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: ") and "--help" in out
