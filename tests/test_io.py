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


# --- the one layout of a render ------------------------------------------------------------------------


def _image_and_variance(seed: int = 0):
    import numpy as np

    rng = np.random.default_rng(seed)
    image = rng.random((6, 5, 3)).astype(np.float32)
    return image, (1e-3 * rng.random((6, 5, 3)) + 1e-9).astype(np.float32)


def test_a_render_round_trips_in_the_one_layout(tmp_path):
    import numpy as np

    from brdfkit.io import RenderHeader, read_exr_attributes, read_exr_layers, read_render, write_exr, write_render

    image, variance = _image_and_variance()
    header = RenderHeader(spp=64, seed=7, renderer="mitsuba", variant="llvm_ad_spectral", spectral=True, max_depth=2,
                          pixel_sampling="box", scene="tiny", key="0123456789abcdef")
    path = tmp_path / "r.exr"
    write_render(path, image, variance, header=header)
    back = read_render(path)
    assert np.array_equal(back.image, image) and np.array_equal(back.variance, variance)  # float32, exact
    assert back.header == header and back.variance_from == f"{path} (variance layer)"
    # One file: the mean as R, G, B, the variance as a layer, the header as brdfkit_<field> strings.
    assert set(read_exr_layers(path)) == {"", "variance"}
    attributes = read_exr_attributes(path)
    assert attributes["spp"] == "64" and attributes["seed"] == "7" and attributes["spectral"] == "true"
    assert attributes["max_depth"] == "2" and attributes["variant"] == "llvm_ad_spectral"

    # A render without a variance (one sample) has no layer, and its header still says what it is.
    one = tmp_path / "one.exr"
    write_render(one, image, header=RenderHeader(spp=1, seed=0, renderer="local", spectral=False))
    back = read_render(one)
    assert back.variance is None and back.variance_from is None and set(read_exr_layers(one)) == {""}
    assert back.header == RenderHeader(spp=1, seed=0, renderer="local", spectral=False)
    # An EXR from elsewhere: no header, no variance.
    other = tmp_path / "other.exr"
    write_exr(other, image)
    assert read_render(other).header == RenderHeader() and read_render(other).variance is None


def test_header_values_that_do_not_parse_are_not_known():
    from brdfkit.io import RenderHeader

    parsed = RenderHeader.from_attributes({"spp": "many", "seed": "3", "spectral": "maybe", "max_depth": "-1",
                                           "renderer": " ", "unrelated": "x"})
    assert parsed == RenderHeader(seed=3, max_depth=-1)
    # A sidecar's fields: its renderer is Mitsuba's path integrator, its transport is in its effects.
    meta = {"spp": 4096, "seed": 1, "max_depth": -1, "integrator": "path", "variant": "llvm_ad_spectral",
            "effects": {"spectral": True, "ambient": True}, "scene": "cornell-box", "key": "k"}
    assert RenderHeader.from_meta(meta) == RenderHeader(spp=4096, seed=1, renderer="mitsuba",
                                                        variant="llvm_ad_spectral", spectral=True, max_depth=-1,
                                                        pixel_sampling="box", scene="cornell-box", key="k")
    assert RenderHeader.from_meta({}) == RenderHeader()


def test_the_older_two_file_store_layout_is_read(tmp_path):
    import numpy as np

    from brdfkit.io import read_render
    from layouts import write_two_file_reference

    image, variance = _image_and_variance(1)
    sidecar = tmp_path / "tiny-0123456789abcdef-spp256-seed3.json"
    image_path, variance_path = write_two_file_reference(
        sidecar, image, variance, {"spp": 256, "seed": 3, "max_depth": 2, "integrator": "path",
                                   "variant": "llvm_ad_rgb", "effects": {"spectral": False}})
    back = read_render(image_path)
    assert np.array_equal(back.variance, variance) and back.variance_from == str(variance_path)
    np.testing.assert_array_equal(back.image, image.astype(np.float16).astype(np.float32))  # stored as half
    assert (back.header.spp, back.header.seed, back.header.max_depth) == (256, 3, 2)
    assert back.header.renderer == "mitsuba" and back.header.spectral is False and back.header.pixel_sampling == "box"

    # A variance that is not the one the sidecar recorded is never paired with the image.
    variance_path.write_bytes(variance_path.read_bytes()[:-5] + b"edits")
    with pytest.raises(UserError, match=r"tiny-.*\.json: files.variance: .*-var.exr does not match the recorded sha256"):
        read_render(image_path)
    variance_path.unlink()
    with pytest.raises(UserError, match=r"files.variance: '.*-var.exr' is missing"):
        read_render(image_path)
    # A JSON file beside an EXR that is not its sidecar changes nothing.
    sidecar.write_text('{"files": {"image": {"name": "another.exr"}, "variance": {"name": "x-var.exr"}}}')
    assert read_render(image_path).variance is None
    sidecar.write_text("not json")
    assert read_render(image_path).variance is None
