"""The docs run: every ``python`` block of docs/api.md, and every step of docs/regression-testing.md."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from user_pytest import user_env

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _blocks(text: str, info: str) -> list[tuple[str, str]]:
    """(info string, body) of every fenced block whose info string starts with ``info``."""
    return [(m.group(1).strip(), m.group(2)) for m in re.finditer(r"^```([^\n]*)\n(.*?)^```", text, re.S | re.M)
            if m.group(1).strip().split(" ")[0] == info]


@pytest.mark.slow
def test_api_page_examples_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("BRDFKIT_REFERENCES", str(tmp_path / "store"))
    blocks = _blocks((DOCS / "api.md").read_text(), "python")
    assert len(blocks) >= 8
    namespace: dict = {}  # the page imports what it uses, as a user copying it would
    for i, (_, body) in enumerate(blocks):
        exec(compile(body, f"docs/api.md block {i + 1}", "exec"), namespace)
    assert (tmp_path / "lobes.png").stat().st_size > 0
    assert list((tmp_path / "store").glob("small-*.json")), "the custom scene's reference went to the named store"


def test_api_page_names_are_stable():
    import brdfkit

    for name in brdfkit.__all__:
        assert not name.startswith("_") or name == "__version__"
        assert getattr(brdfkit, name) is not None
    import brdfkit.testing

    assert all(not n.startswith("_") for n in brdfkit.testing.__all__)
    assert all(hasattr(brdfkit.testing, n) for n in brdfkit.testing.__all__)
    text = (DOCS / "api.md").read_text()
    for name in re.findall(r"`brdfkit\.([a-z_]+)\(", text):
        assert name in brdfkit.__all__, f"docs/api.md names brdfkit.{name}, which brdfkit does not export"


@pytest.mark.slow
def test_regression_testing_walkthrough_runs(tmp_path):
    """Writes each file the page shows, runs each ``$`` command in order and checks the exit status it
    states (``# exit N``) and the lines it says the output contains (``# shows: TEXT``)."""
    text = (DOCS / "regression-testing.md").read_text()
    env = user_env(dict(os.environ, BRDFKIT_PROGRESS="0"))  # the page's commands, Hypothesis's plugin left out
    env.pop("BRDFKIT_REFERENCES", None)
    steps = 0
    for m in re.finditer(r"^```([^\n]*)\n(.*?)^```", text, re.S | re.M):
        info, body = m.group(1).strip(), m.group(2)
        file_ = re.search(r"file=(\S+)", info)
        if file_:
            (tmp_path / file_.group(1)).write_text(body)
            continue
        if info.split(" ")[0] != "console":
            continue
        for line in body.splitlines():
            if not line.startswith("$ "):
                continue
            command, _, note = line[2:].partition("#")
            words = shlex.split(command)
            if words[0] in ("pytest", "brdfkit"):
                words = [sys.executable, "-m", "pytest" if words[0] == "pytest" else "brdfkit.cli"] + words[1:]
            redirect = None
            if ">" in words:  # `command > FILE`: the page writes a file with a command's output
                redirect, words = tmp_path / words[words.index(">") + 1], words[:words.index(">")]
            proc = subprocess.run(words, cwd=tmp_path, capture_output=True, text=True, env=env, timeout=600)
            out = proc.stdout + proc.stderr
            if redirect is not None:
                redirect.write_text(proc.stdout)
                out = proc.stderr
            want = re.search(r"exit (\d+)", note)
            assert want, f"step {line!r} states no exit status"
            assert proc.returncode == int(want.group(1)), f"{line}\n{out[-3000:]}"
            for shown in re.findall(r"shows: ([^;]+)", note):
                assert shown.strip() in out, f"{line}: expected {shown.strip()!r} in\n{out[-3000:]}"
            steps += 1
    assert steps >= 8
