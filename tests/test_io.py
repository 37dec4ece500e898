"""brdfkit.io's two guards: every input path through resolve_input, every failed write one UserError."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from brdfkit.errors import UserError
from brdfkit.io import atomic_write, check_output_dir, make_dirs, resolve_input, write_text


def _make(tmp_path: Path, kind: str) -> Path:
    p = tmp_path / f"x-{kind}"
    if kind == "file":
        p.write_text("x")
    elif kind == "folder":
        p.mkdir()
    elif kind == "fifo":
        os.mkfifo(p)
    elif kind == "loop":
        p.symlink_to(tmp_path / "x-loop2")
        (tmp_path / "x-loop2").symlink_to(p)
    elif kind == "dangling":
        p.symlink_to(tmp_path / "nowhere")
    return p


@pytest.mark.parametrize("kind, needle", [("missing", "no such mesh file"), ("folder", "is a folder, not a mesh file"),
                                          ("fifo", "is not a regular file"), ("loop", "is a loop of symbolic links"),
                                          ("dangling", "no such mesh file")])
def test_every_way_a_name_can_fail_is_one_user_error(kind, needle, tmp_path):
    p = _make(tmp_path, kind)
    with pytest.raises(UserError, match=needle) as err:
        resolve_input(p, what="mesh file")
    assert str(err.value).startswith(str(p))
    with pytest.raises(UserError, match=needle) as err:
        resolve_input(p, what="mesh file", label="s.toml: shapes[0].filename", given="x.obj")
    assert str(err.value).startswith("s.toml: shapes[0].filename: ") and "'x.obj'" in str(err.value)


def test_devices_empty_names_nul_and_permission(tmp_path, monkeypatch):
    with pytest.raises(UserError, match="is not a regular file"):
        resolve_input("/dev/null", what="scene file")
    with pytest.raises(UserError, match="the file name is empty"):
        resolve_input("", what="scene file")
    with pytest.raises(UserError, match="NUL character"):
        resolve_input("a\0b", what="scene file")
    p = _make(tmp_path, "file")
    assert resolve_input(p) == p.resolve()
    monkeypatch.setattr(os, "access", lambda path, mode: False)  # what a file of mode 000 gives a non-root user
    with pytest.raises(UserError, match="cannot be read \\(permission denied\\)"):
        resolve_input(p, what="spectrum file")


@pytest.mark.parametrize("target", ["/proc/x.txt", "/proc/new/x.txt"])
def test_a_failed_write_names_the_path_and_leaves_nothing(target):
    with pytest.raises(UserError, match=f"^{target}: cannot write \\("):
        write_text(target, "x")
    with pytest.raises(UserError, match="cannot write"):
        make_dirs(Path(target).parent / "sub")


def test_an_error_inside_the_block_removes_the_temporary_file(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(UserError, match=f"{target}: cannot write"):
        with atomic_write(target) as tmp:
            tmp.write_text("half")
            raise OSError(28, "No space left on device")
    assert list(tmp_path.iterdir()) == []


def test_the_output_check_writes_a_probe_and_leaves_nothing(tmp_path):
    assert check_output_dir(tmp_path / "new" / "deeper", name="-o") == tmp_path / "new" / "deeper"
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(UserError, match="-o: cannot write in /proc"):  # os.access says yes here to root
        check_output_dir("/proc/maps-dir", name="-o")
