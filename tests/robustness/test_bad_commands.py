"""Misused commands: each gets exit 2, one line on stderr naming what is wrong, no traceback, and
no file created (issue 8).  Run in-process (an uncaught exception fails the test as a traceback
would) from an empty working folder, so any default output would show up in it.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from brdfkit.cli import main
from terminal import default_sigint

#: (argv, what the message must contain).  {scene}: a valid tiny scene file; {exr}/{exr2}: valid EXR
#: images of different sizes; {png}: an 8-bit PNG; {txt}: a text file; {ro}: a folder nobody may write;
#: {dir}: an existing folder; {missing}: a path that does not exist.
COMMANDS = [
    # the top level
    (["nope"], "invalid choice: 'nope'"),
    (["--bogus"], "unrecognized arguments: --bogus"),
    (["render"], "the following arguments are required: SCENE"),
    # render
    (["render", "{missing}"], "no such scene file"),
    (["render", "no-such-builtin"], "no such scene file or built-in scene"),
    (["render", "{scene}", "--renderer", "raytracer"], "--renderer: expected one of 'local', 'mitsuba'"),
    (["render", "{scene}", "--renderer", ""], "--renderer"),
    (["render", "{scene}", "--spp", "many"], "--spp: expected an integer"),
    (["render", "{scene}", "--spp", "0"], "--spp: expected an integer"),
    (["render", "{scene}", "--spp", "-4"], "--spp"),
    (["render", "{scene}", "--spp", "2147483647"], "--spp: expected an integer in [1, 16777216]"),
    (["render", "{scene}", "--spp", "5000000000"], "--spp"),
    (["render", "{scene}", "--spp", "1.5"], "--spp"),
    (["render", "{scene}", "--spp", "nan"], "--spp"),
    (["render", "{scene}", "--renderer", "mitsuba", "--spp", "1"], "--spp: expected an integer ≥ 2"),
    (["render", "{scene}", "--renderer", "mitsuba", "--spp", "99999999"], "--spp"),
    (["render", "{scene}", "--seed", "-1"], "--seed"),
    (["render", "{scene}", "--seed", "x"], "--seed"),
    (["render", "{scene}", "--seed", str(1 << 40)], "--seed"),
    (["render", "{scene}", "--renderer", "mitsuba", "--max-depth", "0"], "--max-depth: expected an integer ≥ 1 or -1"),
    (["render", "{scene}", "--renderer", "mitsuba", "--max-depth", "-2"], "--max-depth"),
    (["render", "{scene}", "--renderer", "mitsuba", "--max-depth", "deep"], "--max-depth"),
    (["render", "{scene}", "--max-depth", "3"], "--max-depth: applies to --renderer mitsuba only"),
    (["render", "{scene}", "--renderer", "mitsuba", "--shading", "flat"], "--shading: applies to --renderer local"),
    (["render", "{scene}", "--shading", "smooth"], "--shading: expected one of"),
    (["render", "{scene}", "--form", "lecture"], "--form: expected one of 'physical', 'classic', 'gooch'"),
    (["render", "{scene}", "--form", ""], "--form: the value is empty"),
    (["render", "{scene}", "--interpolation", "linear"], "--interpolation: expected one of 'perspective', 'affine'"),
    (["render", "{scene}", "--renderer", "mitsuba", "--form", "classic"], "--form: applies to --renderer local only"),
    (["render", "{scene}", "--renderer", "mitsuba", "--interpolation", "affine"],
     "--interpolation: applies to --renderer local only"),
    (["render", "{scene}", "--renderer", "mitsuba", "--lines"], "--lines: applies to --renderer local only"),
    (["render", "{scene}", "--lines", "--no-lines"], "not allowed with argument --lines"),
    (["render", "{scene}", "--reference"], "--reference: applies to --renderer mitsuba only"),
    (["render", "{scene}", "--renderer", "mitsuba", "--refresh"], "--refresh: only meaningful with --reference"),
    (["render", "{scene}", "-o", "{dir}/x.jpg"], "expected a file name ending in .exr or .png"),
    (["render", "{scene}", "-o", "{dir}/x"], "expected a file name ending in .exr or .png"),
    (["render", "{scene}", "-o", "{dir}"], "-o/--out"),
    (["render", "{scene}", "-o", "{ro}/x.exr"], "cannot write in"),
    (["render", "{scene}", "-o", "{scene}/x.exr"], "cannot write in"),
    (["render", "{scene}", "-o", "{dir}/x.png", "--exposure", "bright"], "--exposure: expected a number of stops"),
    (["render", "{scene}", "-o", "{dir}/x.png", "--exposure", "1e9"], "--exposure"),
    (["render", "{scene}", "-o", "{dir}/x.png", "--exposure", "inf"], "--exposure"),
    (["render", "{scene}", "-o", "{dir}/x.exr", "--exposure", "1"], "--exposure: applies to a .png output only"),
    (["render", "{scene}", "--json", "--bogus"], "unrecognized arguments"),
    (["render", "{txt}"], "invalid TOML"),
    (["render", "{exr}"], "not UTF-8"),
    (["render", "{dir}"], "is a folder"),
    (["render", "/dev/zero"], "not a regular file"),
    # compare
    (["compare"], "the following arguments are required"),
    (["compare", "{exr}"], "the following arguments are required: TEST"),
    (["compare", "{missing}", "{exr}"], "no such file"),
    (["compare", "{exr}", "{missing}"], "no such file"),
    (["compare", "{exr}", "{exr2}"], "does not match the reference"),
    (["compare", "{png}", "{exr}"], "is a PNG image (8-bit display values), not OpenEXR radiance"),
    (["compare", "{exr}", "{png}"], "is a PNG image"),
    (["compare", "{exr}", "{pngexr}"], "is a PNG image"),
    (["compare", "{txt}", "{exr}"], "not an OpenEXR file"),
    (["compare", "{txtexr}", "{exr}"], "not an OpenEXR file"),
    (["compare", "{dir}", "{exr}"], "is a folder"),
    (["compare", "{exr}", "{exr}", "--metrics", "nope"], "unknown metric 'nope'"),
    (["compare", "{exr}", "{exr}", "--metrics", ","], "metrics"),
    (["compare", "{exr}", "{exr}", "--exposure", "x"], "--exposure"),
    (["compare", "{exr}", "{exr}", "--exposure", "1000"], "--exposure"),
    (["compare", "{exr}", "{exr}", "--alpha", "2"], "alpha"),
    (["compare", "{exr}", "{exr}", "--alpha", "0"], "alpha"),
    (["compare", "{exr}", "{exr}", "--alpha", "x"], "--alpha"),
    (["compare", "{exr}", "{exr}", "--correction", "holm"], "--correction"),
    (["compare", "{exr}", "{exr}", "--variance", "{missing}"], "no such file"),
    (["compare", "{exr}", "{exr}", "--variance", "{exr2}"], "does not match"),
    (["compare", "{exr}", "{exr}", "--variance", "{negexr}"], "negative"),
    (["compare", "{exr}", "{exr}", "--test-variance", "{missing}"], "--test-variance"),
    (["compare", "{exr}", "{exr}", "--test-variance", "{exr2}"], "does not match the image shape"),
    (["compare", "{exr}", "{exr}", "--test-variance", "{negexr}"], "contains negative variance"),
    (["compare", "{exr}", "{exr}", "--test-variance", "{nanexr}"], "contains NaN or Inf"),
    (["compare", "{exr}", "{exr}", "--test-variance", "{png}"], "is a PNG image"),
    (["compare", "{exr}", "{exr}", "--test-variance", "{txtexr}"], "not an OpenEXR file"),
    (["compare", "{exr}", "{exr}", "--test-spp", "1"], "--test-spp: expected an integer ≥ 2"),
    (["compare", "{exr}", "{exr}", "--reference-spp", "x"], "--reference-spp"),
    (["compare", "{exr}", "{exr}", "--fail-on", "verdict"], "--fail-on verdict: needs a variance"),
    (["compare", "{exr}", "{exr}", "--floor-reference", "{exr2}"], "does not match"),
    (["compare", "{exr}", "{exr}", "--floor-reference", "{exr}"], "identical"),
    (["compare", "{exr}", "{exr}", "-o", "{scene}"], "exists and is not a folder"),
    (["compare", "{exr}", "{exr}", "-o", "{ro}/maps"], "cannot write in"),
    (["compare", "{nanexr}", "{exr}"], "NaN or Inf"),
    (["compare", "{exr}", "{negexr}"], "negative"),
    # plot
    (["plot"], "the following arguments are required: MODEL"),
    (["plot", "nope"], "nope"),
    (["plot", "phong", "--exponent", "-3"], "exponent"),
    (["plot", "phong", "--exponent", "x"], "exponent"),
    (["plot", "phong", "exponent=1", "--exponent", "2"], "given twice"),
    (["plot", "phong", "alpha=0.2"], "alpha"),
    (["plot", "phong", "kd"], "key=value"),
    (["plot", "lambert", "--albedo", "true"], "albedo"),
    (["plot", "lambert", "--albedo", "2"], "albedo"),
    (["plot", "lambert", "--albedo", "0.1,0.2"], "albedo"),
    (["plot", "ggx", "--alpha", "0"], "alpha"),
    (["plot", "ggx", "--alpha", "oops"], "alpha"),
    (["plot", "ggx", "--distribution", "cauchy"], "distribution"),
    (["plot", "phong", "--kind", "pie"], "--kind"),
    (["plot", "phong", "--theta-in", "90"], "--theta-in"),
    (["plot", "phong", "--theta-in", "x"], "--theta-in"),
    (["plot", "phong", "--channel", "alpha"], "--channel"),
    (["plot", "phong", "--kind", "sphere", "--exposure", "lots"], "--exposure"),
    (["plot", "phong", "-o", "{dir}/x.jpg"], "-o/--out"),
    (["plot", "phong", "-o", "{ro}/x.png"], "cannot write in"),
    (["plot", "phong", "-o", "{dir}"], "-o/--out"),
    (["plot", "phong", "--compare", "nope:x=1"], "--compare"),
    (["plot", "phong", "--compare", "ggx:alpha=oops"], "--compare"),
    (["plot", "phong", "--compare", "ggx:alpha"], "--compare"),
    # report
    (["report", "-o", "{scene}"], "exists and is not a folder"),
    (["report", "-o", "{ro}/r"], "cannot write in"),
    (["report", "--scenes", "no-such-scene", "-o", "{dir}/r"], "no-such-scene"),
    (["report", "--scenes", ",", "-o", "{dir}/r"], "--scenes"),
    (["report", "--scenes", "{txt}", "-o", "{dir}/r"], "invalid TOML"),
    (["report", "--reference-spp", "1", "-o", "{dir}/r"], "--reference-spp"),
    (["report", "--reference-spp", "x", "-o", "{dir}/r"], "--reference-spp"),
    (["report", "--exposure", "x", "-o", "{dir}/r"], "--exposure"),
    (["report", "--progress", "--no-progress"], "not allowed with argument"),
    # scenes, references, info
    (["scenes", "nope"], "no such built-in scene"),
    (["scenes", "a", "b"], "unrecognized arguments"),
    (["references", "nope", "--check"], "not a built-in scene"),
    (["references", "--bogus"], "unrecognized arguments"),
    (["info", "extra"], "unrecognized arguments"),
    # bench
    (["bench"], "the following arguments are required"),
    (["bench", "nope"], "invalid choice"),
    (["bench", "renderer", "--size", "0"], "--size: expected an integer ≥ 1"),
    (["bench", "renderer", "--size", "x"], "--size"),
    (["bench", "renderer", "--spp", "-1"], "--spp"),
    (["bench", "renderer", "--repeat", "0"], "--repeat"),
    (["bench", "plugins", "--size", "0"], "--size"),
    (["bench", "plugins", "--repeat", "x"], "--repeat"),
    (["bench", "plugins", "--max-depth", "0"], "--max-depth"),
    (["bench", "plugins", "--width", "4"], "unrecognized arguments"),
    (["bench", "spectral", "--scenes", "nope"], "--scenes: 'nope' is not a built-in scene"),
    (["bench", "spectral", "--scenes", ","], "--scenes"),
    (["bench", "spectral", "--spp", "0"], "--spp"),
    (["bench", "sweep", "--spp", "1"], "--spp"),
    (["bench", "sweep", "--size", "x"], "--size"),
    (["bench", "sweep", "--layouts", "2y1"], "--layouts"),
    (["bench", "sweep", "--ref-spp", "4"], "unrecognized arguments"),
    (["bench", "planner", "--scenes", "nope"], "--scenes: 'nope' is not a built-in scene"),
    (["bench", "planner", "--target", "flip=-1"], "--target"),
    (["bench", "calibration", "--spp", "1"], "--spp: expected an integer in [2, 16777216]"),
    (["bench", "calibration", "--spp", ","], "--spp: expected comma-separated integers"),
    (["bench", "calibration", "--seeds", "0"], "--seeds: expected an integer ≥ 1"),
    (["bench", "calibration", "--size", "x"], "--size"),
    (["bench", "calibration", "--scenes", "npr-gooch"], "not a built-in scene with a GI counterpart"),
    (["bench", "calibration", "--estimator", "both", "--spp", "12"], "not a multiple of 8"),
    # plan, and render --plan
    (["plan"], "the following arguments are required: SCENE"),
    (["plan", "{missing}"], "no such scene file"),
    (["plan", "{scene}", "--target", "ssim=0.1"], "--target: metric 'ssim' is not offered here; choose from flip_ldr"),
    (["plan", "{scene}", "--target", "flip"], "--target: expected METRIC=VALUE"),
    (["plan", "{scene}", "--target", "flip=-0.1"], "--target: expected a finite number > 0"),
    (["plan", "{scene}", "--target", "flip=0"], "--target: expected a finite number > 0"),
    (["plan", "{scene}", "--target", "flip=nan"], "--target: expected a finite number > 0"),
    (["plan", "{scene}", "--target", "de=inf"], "--target"),
    (["plan", "{scene}", "--target", "flip=x"], "--target"),
    (["plan", "{scene}", "--reference-spp", "1"], "--reference-spp"),
    (["plan", "{scene}", "--reference-spp", "x"], "--reference-spp"),
    (["render", "{scene}", "--verify"], "--verify: only meaningful with --target"),
    (["render", "{scene}", "--plan", "--target", "flip=-1"], "--target"),
    (["render", "{scene}", "--plan", "-o", "{dir}/x.jpg"], "expected a file name ending in .exr or .png"),
    # validate
    (["validate", "--case", "no-such-case"], "no-such-case"),
    (["validate", "--size", "huge"], "--size"),
    (["validate", "--bogus"], "unrecognized arguments"),
    (["validate", "--case", "ggx:alfa=0.5"], "--case: ggx.alfa: unknown parameter"),
    (["validate", "--case", "ggx:alpha=-1"], "--case"),
    (["validate", "--case", "ggx:alpha"], "--case"),
    (["validate", "-o", "{dir}/v.txt"], "expected a file name ending in .csv"),
    (["validate", "-o", "{dir}"], "-o/--out"),
    (["validate", "-o", "{ro}/v.csv"], "cannot write in"),
    (["validate", "--csv", "{dir}/v.csv"], "unrecognized arguments"),
]


@pytest.fixture
def files(tmp_path_factory):
    from brdfkit.io import write_exr
    from scenes import tiny_scene_toml

    root = tmp_path_factory.mktemp("inputs")
    (root / "scene.toml").write_text(tiny_scene_toml())
    write_exr(root / "a.exr", np.full((16, 16, 3), 0.5, np.float32))
    write_exr(root / "b.exr", np.full((12, 14, 3), 0.5, np.float32))
    bad = np.full((16, 16, 3), 0.5, np.float32)
    bad[1, 1, 1] = np.nan
    write_exr(root / "nan.exr", bad)
    write_exr(root / "neg.exr", -np.ones((16, 16, 3), np.float32))
    import matplotlib.image

    matplotlib.image.imsave(root / "a.png", np.zeros((8, 8, 3), np.uint8))
    (root / "png.exr").write_bytes((root / "a.png").read_bytes())
    (root / "t.txt").write_text("[[[ not toml")
    (root / "t.exr").write_text("hello")
    (root / "dir").mkdir()
    ro = root / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    return {"scene": root / "scene.toml", "exr": root / "a.exr", "exr2": root / "b.exr", "nanexr": root / "nan.exr",
            "negexr": root / "neg.exr", "png": root / "a.png", "pngexr": root / "png.exr", "txt": root / "t.txt",
            "txtexr": root / "t.exr", "dir": root / "dir", "ro": ro, "missing": root / "missing.toml", "root": root}


def _listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_there_are_enough_misused_commands():
    assert len(COMMANDS) >= 100, len(COMMANDS)


@pytest.mark.parametrize("argv, needle", COMMANDS, ids=[" ".join(a)[:60] for a, _ in COMMANDS])
def test_a_misused_command_is_one_clear_line(argv, needle, files, tmp_path, monkeypatch, capsys):
    if os.geteuid() == 0 and any("{ro}" in a for a in argv):
        # root ignores permission bits: make the read-only folder a file's child instead (not a folder)
        argv = [a.replace("{ro}", "{scene}") for a in argv]
    argv = [a.format(**{k: str(v) for k, v in files.items()}) for a in argv]
    monkeypatch.chdir(tmp_path)
    before_inputs, before_here = _listing(files["root"]), _listing(tmp_path)
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "error" in err, err
    assert needle in err, f"{needle!r} not in {err!r}"
    assert _listing(files["root"]) == before_inputs and _listing(tmp_path) == before_here, "nothing may be written"


@pytest.mark.slow
@pytest.mark.parametrize("argv, needle", COMMANDS[::10], ids=[" ".join(a)[:60] for a, _ in COMMANDS[::10]])
def test_the_installed_command_prints_no_traceback(argv, needle, files, tmp_path):
    argv = [a.replace("{ro}", "{scene}") for a in argv]
    argv = [a.format(**{k: str(v) for k, v in files.items()}) for a in argv]
    proc = subprocess.run([sys.executable, "-m", "brdfkit.cli", *argv], capture_output=True, text=True,
                          timeout=180, cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and needle in proc.stderr, proc.stderr


@pytest.mark.slow
def test_interrupt_and_broken_pipe_print_no_traceback(files, tmp_path):
    import signal
    import time

    proc = subprocess.Popen([sys.executable, "-m", "brdfkit.cli", "render", str(files["scene"]), "--renderer",
                             "mitsuba", "--spp", "2000000", "-o", str(tmp_path / "x.exr")],
                            stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    time.sleep(1.5)  # inside start-up or the render: either way one line, no traceback
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode in (130, -signal.SIGINT) and "Traceback" not in err, err
    assert not any(p.name.startswith(".x.exr.") for p in tmp_path.iterdir()), "temporary files left"
    shell = subprocess.run(f"{sys.executable} -m brdfkit.cli scenes --json | head -c 10", shell=True,
                           capture_output=True, text=True, timeout=120)
    assert "Traceback" not in shell.stderr and "BrokenPipe" not in shell.stderr, shell.stderr


def test_an_interrupt_inside_an_extensions_import_is_an_interruption(monkeypatch, capsys):
    # Ctrl-C while Mitsuba's modules load reaches Python as the SystemError it caused.
    import brdfkit.cli.scenes as scenes_cli

    def interrupted(*a, **k):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as err:
            raise SystemError("<built-in function set_variant> returned a result with an exception set") from err

    monkeypatch.setattr(scenes_cli, "builtin_names", interrupted)
    assert main(["scenes"]) == 130
    assert capsys.readouterr().err.strip() == "brdfkit scenes: interrupted"


def test_ctrl_c_inside_a_mitsuba_plugin_constructor_counts_as_an_interruption():
    # Mitsuba's load_dict turns a KeyboardInterrupt raised in a Python plugin's constructor into a
    # RuntimeError holding the traceback's text (seen when Ctrl-C lands while a scene loads).
    from brdfkit.cli import _caused_by_interrupt

    wrapped = RuntimeError('[parser.cpp:1718] At dictionary node "shape_0.bsdf": failed to instantiate unknown '
                           'plugin of type "brdfkit": Traceback (most recent call last):\n  File "x.py", line 43, '
                           'in <lambda>\nKeyboardInterrupt: ')
    assert _caused_by_interrupt(wrapped)
    assert not _caused_by_interrupt(RuntimeError("plugin failed: no KeyboardInterrupt here"))
    assert not _caused_by_interrupt(RuntimeError("[parser.cpp:1718] failed to instantiate plugin: ValueError: alpha"))
