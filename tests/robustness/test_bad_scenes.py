"""Every malformed scene of the generated corpus (tests/robustness/corpus.py) gets one clear line:
exit 2, no traceback, a message naming the file and the key path, and no file created (issue 8).

The scenes are refused while loading, so ``brdfkit render`` is run in-process (an uncaught exception
fails the test the way a traceback would); a sample also runs as a real subprocess.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from corpus import BAD_MESHES, TRI_OBJ, all_cases

from brdfkit.cli import main

CASES = all_cases()
KINDS = ("syntax", "encoding", "structure", "types", "ranges", "meshes", "paths", "names", "sizes", "nesting")


def test_the_corpus_covers_every_kind_with_enough_cases():
    counts = Counter(c.kind for c in CASES)
    assert set(KINDS) <= set(counts), counts
    assert len(CASES) >= 200, len(CASES)


def _folder(tmp_path: Path) -> Path:
    (tmp_path / "tri.obj").write_text(TRI_OBJ)
    (tmp_path / "folder.obj").mkdir()
    for name, data, _ in BAD_MESHES:
        (tmp_path / name).write_bytes(data)
    return tmp_path


def _listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.parametrize("case", CASES, ids=[f"{c.kind}:{c.ident}" for c in CASES])
def test_a_bad_scene_is_one_clear_line(case, tmp_path, capsys):
    folder = _folder(tmp_path)
    scene = folder / "scene.toml"
    scene.write_bytes(case.text)
    before = _listing(folder)
    assert main(["render", str(scene), "-o", str(folder / "out" / "x.exr")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("brdfkit render: error: ") and err.count("\n") == 1, err
    assert str(scene) in err, f"the message must name the file: {err}"
    assert case.where in err, f"the message must name {case.where!r}: {err}"
    assert _listing(folder) == before, "a refused scene must leave no file behind"


SAMPLE = [c for c in CASES if c.kind in ("nesting", "encoding")] + [CASES[i] for i in range(0, len(CASES), 97)]


@pytest.mark.slow
@pytest.mark.parametrize("case", SAMPLE, ids=[f"{c.kind}:{c.ident}" for c in SAMPLE])
def test_the_installed_command_prints_no_traceback(case, tmp_path):
    folder = _folder(tmp_path)
    scene = folder / "scene.toml"
    scene.write_bytes(case.text)
    proc = subprocess.run([sys.executable, "-m", "brdfkit.cli", "render", str(scene), "-o", str(folder / "x.exr")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.count("\n") == 1 and case.where in proc.stderr


@pytest.mark.parametrize("path, needle", [("/dev/zero", "not a regular file"), ("/dev/null", "not a regular file"),
                                          ("folder", "is a folder"), ("fifo", "not a regular file"),
                                          ("missing.toml", "no such scene file")])
def test_a_scene_path_that_is_not_a_file(path, needle, tmp_path, capsys):
    (tmp_path / "folder").mkdir()
    os.mkfifo(tmp_path / "fifo")  # reading it would block for ever
    target = path if path.startswith("/") else str(tmp_path / path)
    assert main(["render", target, "-o", str(tmp_path / "x.exr")]) == 2
    err = capsys.readouterr().err
    assert needle in err and target in err and err.count("\n") == 1, err
