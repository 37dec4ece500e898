"""The mutation corpus (tests/robustness/mutations.py, issue 22), checked by one rule rather than case by
case: every bad input ends with exit status 2 and exactly one line on stderr, no traceback, naming the
file or the option it is about (and the key inside a file), at most :data:`MAX_LINE` characters (a value
quoted in it is shortened), suggesting the known name a typo was made from, and leaving nothing on disk.

Run in-process from an empty working folder (an uncaught exception fails the test the way a traceback
would); a sample also runs as a real subprocess.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from brdfkit.errors import QUOTE_LIMIT
from mutations import (GOOD_MESHES, UNWRITABLE, long_name_cases, mesh_cases, option_cases, path_cases, scene_cases,
                       scene_name_cases, sweep_cases, write_cases)

from brdfkit.cli import build_parser, main
from brdfkit.scene import builtin_names, builtin_text

#: The longest error line the rule allows: enough for a message with its list of allowed names.
MAX_LINE = 1000
EXAMPLE_SWEEP = Path(__file__).parents[2] / "brdfkit" / "sweep" / "examples" / "blinn-phong-vs-ggx.toml"

CASES = (scene_cases({n: builtin_text(n) for n in builtin_names()}) + mesh_cases() + path_cases()
         + sweep_cases(EXAMPLE_SWEEP.read_text()) + option_cases(build_parser())
         + scene_name_cases(builtin_names()) + write_cases() + long_name_cases())
KINDS = ("scene-mutations", "meshes", "paths", "sweep-mutations", "options", "writes", "long-names")


def test_the_corpus_has_every_kind_and_enough_cases():
    counts = Counter(c.kind for c in CASES)
    assert set(counts) == set(KINDS), counts
    assert len(CASES) >= 400, counts
    assert sum(c.suggest is not None for c in CASES) >= 100, "typos of known names"


def test_the_unmutated_inputs_are_valid(tmp_path, capsys):
    """Each mutation starts from something valid: the dumped built-in scenes, the meshes, the sweep."""
    from brdfkit.scene import load
    from brdfkit.scene.meshes import read_mesh
    from brdfkit.sweep import load_spec
    from mutations import toml_dumps
    import tomllib

    for name in builtin_names():
        (tmp_path / f"{name}.toml").write_text(toml_dumps(tomllib.loads(builtin_text(name))))
        load(tmp_path / f"{name}.toml")
    for name, data in GOOD_MESHES.items():
        (tmp_path / name).write_bytes(data)
        v, f, _ = read_mesh(tmp_path / name)
        assert len(v) == 4 and len(f) == 2, name
    (tmp_path / "s.toml").write_text(toml_dumps(tomllib.loads(EXAMPLE_SWEEP.read_text())))
    assert len(load_spec(tmp_path / "s.toml").points) == 40


def _materialise(case, folder: Path) -> dict[str, str]:
    """Write the case's files and the shared valid inputs into ``folder``; the placeholders' values."""
    from brdfkit.io import write_exr
    from scenes import tiny_scene_toml

    (folder / "scene.toml").write_text(tiny_scene_toml())
    write_exr(folder / "a.exr", np.full((8, 8, 3), 0.5, np.float32))
    (folder / "sweep.toml").write_text(EXAMPLE_SWEEP.read_text())
    for name, data in GOOD_MESHES.items():
        (folder / name).write_bytes(data)
    for name, data in case.files.items():
        if name.startswith("@"):
            continue
        p = folder / name
        if data == "folder":
            p.mkdir()
        elif data == "fifo":
            os.mkfifo(p)  # reading it would block for ever
        elif data == "loop":
            p.symlink_to(f"{name}.b")
            (folder / f"{name}.b").symlink_to(name)
        elif data == "self-loop":
            p.symlink_to(name)
        elif data == "dangling":
            p.symlink_to("nowhere/at/all")
        else:
            p.write_bytes(data)
    return {"dir": str(folder), "scene": str(folder / "scene.toml"), "exr": str(folder / "a.exr"),
            "sweep": str(folder / "sweep.toml"), "case": str(folder / "case.toml")}


def _listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def check_rule(case, rc: int, err: str, values: dict[str, str]) -> None:
    """THE rule every bad-input case meets."""
    assert rc == 2, (rc, err[:MAX_LINE])
    assert "Traceback" not in err, err
    assert err.endswith("\n") and err.count("\n") == 1, f"one line expected: {err[:MAX_LINE]!r}"
    assert err.startswith("brdfkit") and ": error: " in err, err
    assert len(err) <= MAX_LINE, f"{len(err)} characters: {err[:200]}..."
    names = [n.format(**values) for n in case.names]
    # brdfkit.errors.quote keeps a long value's first QUOTE_LIMIT - 12 characters and says its length: a
    # folder longer than that (pytest-xdist's tmp_path is) is named by the start quote keeps of it.
    kept = max(QUOTE_LIMIT - 12, 8)
    assert any(n in err or (len(n) > kept and repr(n[:kept])[:-1] in err and " characters)" in err) for n in names), \
        f"the line must name one of {names}: {err}"
    for key in ("@where", "@also"):
        if key in case.files:
            assert case.files[key] in err, f"the line must name {case.files[key]!r}: {err}"
    if case.suggest is not None:
        assert f"did you mean {case.suggest!r}?" in err, f"expected a suggestion of {case.suggest!r}: {err}"


@pytest.mark.parametrize("case", CASES, ids=[f"{c.kind}:{c.ident}" for c in CASES])
def test_a_mutated_input_is_one_clear_line(case, tmp_path, monkeypatch, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    here = tmp_path / "here"
    here.mkdir()
    values = _materialise(case, folder)
    monkeypatch.chdir(here)
    before = _listing(tmp_path)
    rc = main([a.format(**values) for a in case.argv])
    err = capsys.readouterr().err
    check_rule(case, rc, err, values)
    assert _listing(tmp_path) == before, "a refused input must leave nothing on disk"


#: Linux passes no single argument longer than this to a new process (MAX_ARG_STRLEN, 32 pages): no shell
#: can hand brdfkit a 200,000-character argument, so those cases are checked in process (above) only.
MAX_ARG_BYTES = 32 * 4096
SAMPLE = [c for c in CASES if all(len(a.encode()) < MAX_ARG_BYTES for a in c.argv)][::37]


@pytest.mark.slow
@pytest.mark.parametrize("case", SAMPLE, ids=[f"{c.kind}:{c.ident}" for c in SAMPLE])
def test_the_installed_command_meets_the_rule(case, tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    values = _materialise(case, folder)
    proc = subprocess.run([sys.executable, "-m", "brdfkit.cli", *[a.format(**values) for a in case.argv]],
                          capture_output=True, text=True, timeout=180, cwd=tmp_path)
    check_rule(case, proc.returncode, proc.stderr, values)


# --- a write that passes the up-front check and then fails ---------------------------------------------------

@pytest.mark.parametrize("argv", [["compare", "{exr}", "{exr}", "-o", f"{UNWRITABLE}/maps"],
                                  ["plot", "lambert", "-o", f"{UNWRITABLE}/x.png"],
                                  ["render", "{scene}", "-o", f"{UNWRITABLE}/x.exr"],
                                  ["render", "{scene}", "-o", f"{UNWRITABLE}/new/x.png"]])
def test_a_write_the_check_let_through_is_still_one_line(argv, tmp_path, monkeypatch, capsys):
    """As if the up-front check were fooled (as ``os.access`` is for root): the write itself fails, and
    brdfkit.io turns that into the one line too."""
    import brdfkit.io as io

    monkeypatch.setattr(io, "check_output_dir", lambda folder, *, name: Path(folder))
    values = {"exr": str(tmp_path / "a.exr"), "scene": str(tmp_path / "s.toml")}
    io.write_exr(tmp_path / "a.exr", np.full((16, 16, 3), 0.5, np.float32))
    from scenes import tiny_scene_toml

    (tmp_path / "s.toml").write_text(tiny_scene_toml(width=8, height=6))
    before = _listing(tmp_path)
    rc = main([a.format(**values) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and UNWRITABLE in err and "cannot write" in err, err
    assert _listing(tmp_path) == before


@pytest.mark.parametrize("write", ["text", "exr", "layers", "render", "png", "folder"])
def test_every_writer_of_brdfkit_io_names_the_path(write, tmp_path):
    from brdfkit import io
    from brdfkit.errors import UserError

    img = np.zeros((4, 4, 3), np.float32)
    target = Path(UNWRITABLE) / "sub" / f"x.{ {'text': 'txt', 'png': 'png', 'folder': 'd'}.get(write, 'exr') }"
    do = {"text": lambda: io.write_text(target, "x"), "exr": lambda: io.write_exr(target, img),
          "layers": lambda: io.write_exr_layers(target, {"radiance": img, "variance": img}),
          "render": lambda: io.write_render(target, img, img, header=io.RenderHeader(spp=4, seed=0)),
          "png": lambda: io.write_png(target, np.zeros((4, 4, 3), np.uint8)), "folder": lambda: io.make_dirs(target)}
    with pytest.raises(UserError, match="cannot write") as err:
        do[write]()
    assert str(target.parent) in str(err.value)


@pytest.mark.slow
def test_the_installed_command_into_a_full_device_is_one_line():
    proc = subprocess.run(f"{sys.executable} -m brdfkit.cli scenes cornell-box > /dev/full", shell=True,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == "brdfkit scenes: error: cannot write the standard output (No space left on device)\n"


def test_a_full_standard_output_is_one_line(monkeypatch, capsys):
    class Full:
        def write(self, text):
            raise OSError(errno.ENOSPC, "No space left on device")

        def flush(self):
            pass

        def fileno(self):
            return 1

    monkeypatch.setattr(sys, "stdout", Full())
    assert main(["scenes", "cornell-box"]) == 2
    err = capsys.readouterr().err
    assert err == "brdfkit scenes: error: cannot write the standard output (No space left on device)\n", err


# --- the rule over the first corpus too ---------------------------------------------------------------------

from test_bad_commands import COMMANDS, files  # noqa: E402,F401  (the hand-written corpus and its fixture)


def _what_the_line_may_name(argv: list[str]) -> list[str]:
    """What the user wrote that a message can name: each option, each path, each other value, and the
    metavar of an argument (``SCENE``) — never the command names, which every line starts with."""
    out = []
    commands = set(build_parser()._subparsers._group_actions[0].choices) | {"artefacts"}
    for i, a in enumerate(argv):
        if a.startswith("-"):
            out.append(a.split("=", 1)[0])
        elif a not in commands or i > 1:
            out.append(a)
    return [a for a in out if a] + ["SCENE", "MODEL", "REFERENCE", "TEST", "COMMAND", "BENCHMARK",
                                                  "the following arguments are required"]


@pytest.mark.parametrize("argv, needle", COMMANDS, ids=[" ".join(a)[:60] for a, _ in COMMANDS])
def test_every_line_of_the_first_corpus_names_what_it_is_about(argv, needle, files, tmp_path, monkeypatch, capsys):
    if os.geteuid() == 0 and any("{ro}" in a for a in argv):
        argv = [a.replace("{ro}", "{scene}") for a in argv]
    argv = [a.format(**{k: str(v) for k, v in files.items()}) for a in argv]
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err) <= MAX_LINE and err.count("\n") == 1, err
    names = _what_the_line_may_name(argv)
    assert any(n in err for n in names), f"the line names none of {names}: {err}"
