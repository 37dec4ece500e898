"""The pytest plugin end to end: real ``pytest`` runs in a fresh folder, the plugin loaded through its
``pytest11`` entry point, each step of the update flow asserted on exit status, messages and files."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from brdfkit.io import read_exr_layers
from scenes import tiny_scene_toml
from user_pytest import user_env

SNAPSHOT_TEST = textwrap.dedent("""
    import os
    import numpy as np

    def image():
        y, x = np.mgrid[0:12, 0:16]
        img = np.stack([0.2 + x / 32, 0.3 + y / 24, 0.1 + 0 * x], axis=-1).astype(np.float32)
        return img * float(os.environ.get("GAIN", "1"))

    def test_snapshot(render_regression):
        render_regression.check(image())
""")

SCENE_TEST = textwrap.dedent("""
    import numpy as np

    def test_scene(render_regression):
        r = render_regression.render("scene.toml", spp=64)
        render_regression.check(r, scene="scene.toml", spp=256)
""")


def _run(folder: Path, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    from brdfkit import backend

    probes = backend._cache_file()  # the libLLVM probe verdicts: copied, so no run probes again
    if probes.is_file():
        mine = folder / "cache" / probes.relative_to(probes.parents[1])
        mine.parent.mkdir(parents=True, exist_ok=True)
        mine.write_bytes(probes.read_bytes())
    full_env = user_env(dict(os.environ, BRDFKIT_PROGRESS="0", XDG_CACHE_HOME=str(folder / "cache")), folder / "home")
    full_env.pop("BRDFKIT_REFERENCES", None)
    full_env.update(env or {})
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args], cwd=folder,
                          capture_output=True, text=True, env=full_env, timeout=300)


def _project(tmp_path: Path, test: str, ini: str = "[pytest]\nbrdfkit_references = refs\n") -> Path:
    (tmp_path / "test_it.py").write_text(test)
    (tmp_path / "pytest.ini").write_text(ini)
    return tmp_path


def _command(out: str) -> list[str]:
    """The exact command a message names (after 'create it: ' or 'regenerate it: ')."""
    m = re.search(r"(?:create|regenerate) it: (pytest [^\n]+)", out)
    assert m, out
    return shlex.split(m.group(1))[1:]


def test_the_plugin_is_registered_by_the_entry_point():
    from importlib.metadata import entry_points

    [ep] = [e for e in entry_points(group="pytest11") if e.name == "brdfkit"]
    assert ep.value == "brdfkit.testing.plugin"
    out = subprocess.run([sys.executable, "-m", "pytest", "--help"], capture_output=True, text=True, timeout=120).stdout
    for option in ("--brdfkit-regen", "--brdfkit-regen-all", "--brdfkit-references", "--brdfkit-results"):
        assert option in out


@pytest.mark.slow
def test_snapshot_update_flow(tmp_path):
    root = _project(tmp_path, SNAPSHOT_TEST)
    first = _run(root)
    assert first.returncode == 1 and "no snapshot in" in first.stdout, first.stdout
    command = _command(first.stdout)
    assert command == ["--brdfkit-regen", "test_it.py::test_snapshot"]
    assert not (root / "refs").exists(), "a plain run writes no reference"

    made = _run(root, *command)  # the exact command: writes the snapshot, and still fails
    assert made.returncode == 1 and "wrote its snapshot" in made.stdout, made.stdout
    [sidecar] = (root / "refs" / "snapshots").glob("*.json")
    assert json.loads(sidecar.read_text())["test"] == "test_it.py::test_snapshot"
    assert _run(root).returncode == 0

    broken = _run(root, env={"GAIN": "1.01"})  # a 1 % change of a deterministic image
    assert broken.returncode == 1
    assert "plain tolerance" in broken.stdout and "tolerance: 576 of 576 pixel-channels" in broken.stdout
    assert "if the change is intended, regenerate: pytest --brdfkit-regen test_it.py::test_snapshot" in broken.stdout
    assert "Traceback" not in broken.stdout and "plugin.py" not in broken.stdout
    results = root / "brdfkit-results"
    [folder] = [p for p in results.iterdir() if p.is_dir()]
    assert {"obtained.exr", "reference.exr", "difference.exr", "flip.exr", "obtained.png", "check.json"} <= {
        p.name for p in folder.iterdir()}
    assert "test_it.py::test_snapshot" in (results / "index.html").read_text()

    regen = _run(root, "--brdfkit-regen", env={"GAIN": "1.01"})  # rewrites what differs, still fails
    assert regen.returncode == 1 and "rewrote the snapshot" in regen.stdout
    assert _run(root, env={"GAIN": "1.01"}).returncode == 0
    assert not (results / "index.html").exists(), "the page shows the failures of the last run only"
    every = _run(root, "--brdfkit-regen-all")  # rewrites everything and passes
    assert every.returncode == 0, every.stdout
    assert _run(root).returncode == 0
    assert not (root / "cache" / "brdfkit" / "references").exists(), "no reference in the user's cache"


@pytest.mark.slow
def test_scene_reference_update_flow(tmp_path):
    root = _project(tmp_path, SCENE_TEST)
    scene = root / "scene.toml"
    scene.write_text(tiny_scene_toml(width=32, height=24, light="area", ground='{ model = "lambert", albedo = 0.5 }'))
    first = _run(root)
    assert first.returncode == 1 and "no reference of scene 'tiny'" in first.stdout, first.stdout
    made = _run(root, *_command(first.stdout))
    assert made.returncode == 1 and "created the reference of scene 'tiny' (max_depth -1, 256 spp)" in made.stdout
    [sidecar] = (root / "refs").glob("*.json")
    meta = json.loads(sidecar.read_text())
    assert meta["spp"] == 256 and meta["seed"] >= 2 and sidecar.name.startswith(f"tiny-{meta['key']}-spp256-")
    assert _run(root).returncode == 0  # a Mitsuba render at 64 spp agrees with it within noise

    # An intended change to the scene: the reference is stale, an error naming the command, not re-rendered.
    scene.write_text(scene.read_text().replace("radiance = [8, 8, 8]", "radiance = [9, 9, 9]"))
    stale = _run(root)
    assert stale.returncode == 1 and "is stale" in stale.stdout and "scene_hash: stored" in stale.stdout
    assert _command(stale.stdout) == ["--brdfkit-regen", "test_it.py::test_scene"]
    assert sorted((root / "refs").glob("*.json")) == [sidecar], "a stale reference is never silently re-rendered"
    regen = _run(root, "--brdfkit-regen")
    assert regen.returncode == 1 and "regenerated the reference" in regen.stdout
    [new] = (root / "refs").glob("*.json")
    new_meta = json.loads(new.read_text())
    assert new_meta["spp"] == meta["spp"], "rendered at the spp of the reference it replaces"
    assert new_meta["seed"] != meta["seed"] and new_meta["key"] != meta["key"]
    assert list(new_meta["files"]) == ["image"], "one file: the mean and its variance layer"
    assert "variance" in read_exr_layers(root / "refs" / new_meta["files"]["image"]["name"])
    assert _run(root).returncode == 0


@pytest.mark.slow
def test_the_store_is_where_the_user_names_it(tmp_path):
    root = _project(tmp_path, SNAPSHOT_TEST, ini="[pytest]\n")
    named = tmp_path / "by-env"
    out = _run(root, "--brdfkit-regen", env={"BRDFKIT_REFERENCES": str(named)})
    assert out.returncode == 1 and list((named / "snapshots").glob("*.json"))
    cli = tmp_path / "by-option"
    out = _run(root, "--brdfkit-references", str(cli))
    assert "create it: pytest --brdfkit-regen --brdfkit-references" in out.stdout and str(cli) in out.stdout
    out = _run(root, "--brdfkit-regen")  # nothing named: the user cache
    assert list((tmp_path / "cache" / "brdfkit" / "references" / "snapshots").glob("*.json"))
    import sysconfig

    site = sysconfig.get_paths()["purelib"]
    out = _run(root, "--brdfkit-references", os.path.join(site, "refs"))
    assert out.returncode == 1 and "inside the installed packages" in out.stdout
    assert not Path(site, "refs").exists()
