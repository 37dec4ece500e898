"""``brdfkit render -o X.exr`` killed at random moments never leaves a corrupt or mismatched output,
and the next run leaves no temporary file (issue 8, section 4).

The output is one EXR holding radiance and its variance, written to a temporary file and renamed
into place: after any SIGKILL, X.exr is either the previous complete render or the new complete
one — both layers, the same shape — and a later write removes the dead writer's temporary file.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from scenes import tiny_scene_toml

from brdfkit.io import read_exr_layers

TRIALS = 20
# The kills fall in [0.4, 1.0] × the time of a whole 64-spp run: the first ~60 % of a run is Python's and
# Mitsuba's start-up, where a kill cannot touch the output, so these kills land about as often in the render
# and its write (the window this test is about) as 32 drawn over the whole run did. A window reaching past the
# run's end ([0.5, 1.2]) let a loaded machine finish most 16-spp runs first (7 of 16 killed in one CI-like run).
KILL_FROM, KILL_TO = 0.4, 1.0


def _start(scene, out, spp):
    env = dict(os.environ, BRDFKIT_PROGRESS="0")
    return subprocess.Popen([sys.executable, "-m", "brdfkit.cli", "render", str(scene), "--renderer", "mitsuba",
                             "--spp", str(spp), "-o", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, env=env)


def _whole(out) -> bool:
    layers = read_exr_layers(out)
    image, var = layers[""], layers["variance"]
    return image.shape == var.shape == (12, 20, 3) and np.all(np.isfinite(image)) and np.all(var >= 0)


@pytest.mark.slow
def test_random_kills_leave_whole_outputs_and_no_temporary_files(tmp_path):
    scene = tmp_path / "tiny.toml"
    scene.write_text(tiny_scene_toml(light="area", ground='{ model = "lambert", albedo = 0.5 }'))
    out = tmp_path / "x.exr"
    t0 = time.monotonic()
    assert _start(scene, out, 64).wait(timeout=300) == 0
    full = time.monotonic() - t0
    assert _whole(out)
    rng = random.Random(20261215)
    killed = 0
    for trial in range(TRIALS):
        proc = _start(scene, out, rng.choice((16, 64, 256)))
        time.sleep(rng.uniform(KILL_FROM * full, KILL_TO * full))
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            killed += 1
        proc.wait(timeout=300)
        assert out.exists() and _whole(out), f"trial {trial}: the output is not a whole render"
    assert killed >= TRIALS // 2, f"only {killed} of {TRIALS} runs were killed while running"
    assert _start(scene, out, 16).wait(timeout=300) == 0
    assert _whole(out)
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".x.exr.")]
    assert leftovers == [], f"temporary files left after the next run: {leftovers}"
