"""The references ship inside the package: the packages pyproject.toml lists, and a real wheel installed
outside the checkout that passes a user's test offline and writes nothing into site-packages."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest
from terminal import default_sigint

REPO = Path(__file__).resolve().parents[2]


def test_every_package_under_brdfkit_is_listed_in_pyproject():
    # Every folder under brdfkit/ is a package to setuptools (namespace packages included). The walk is
    # done here rather than by setuptools.find_namespace_packages: importing setuptools inside a test
    # process where distutils is already imported fails in setuptools' own distutils shim.
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    root = REPO / "brdfkit"
    found = {".".join(("brdfkit",) + d.relative_to(root).parts) for d in [root, *root.rglob("*")]
             if d.is_dir() and "__pycache__" not in d.parts}
    mapped = {"brdfkit.references", "brdfkit.lecture.figures"}  # package-dir: references/, docs/lecture/
    assert found | mapped == listed, \
        "pyproject.toml [tool.setuptools] packages must list every package (the list is explicit because " \
        f"references/ and docs/lecture/ are mapped in): add {sorted(found - listed)}, drop {sorted(listed - found - mapped)}"


def _files(folder: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in folder.rglob("*") if p.is_file()}


@pytest.mark.slow
def test_a_wheel_installed_outside_the_checkout_works_offline(tmp_path):
    """Non-editable: build the wheel, install it into a fresh environment outside the checkout (its
    dependencies are this environment's, offered by a path file), run a user's test that uses a
    built-in reference, and compare site-packages before and after."""
    import sysconfig

    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w",
                    str(wheels), str(REPO)], check=True, capture_output=True, timeout=300)
    [wheel] = wheels.glob("brdfkit-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys._base_executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps",
                    "--no-index", str(wheel)], check=True, capture_output=True, timeout=300)
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")  # numpy, mitsuba, pytest, ...
    shipped = site / "brdfkit" / "references"
    assert len(list(shipped.glob("*.json"))) >= 2 and (shipped / "README.md").is_file()
    # What the report's suite-wide sections read (brdfkit/report/sections.py): the lecture's artefact figures
    # and the committed proof-by-ablation result.
    figures = site / "brdfkit" / "lecture" / "figures"
    assert (figures / "artefacts.json").is_file() and len(list(figures.glob("*.png"))) >= 6
    assert (site / "brdfkit" / "report" / "data" / "planner-ablation.json").is_file()

    user = tmp_path / "project"
    user.mkdir()
    (user / "test_user.py").write_text(textwrap.dedent("""
        import brdfkit
        import pytest
        from brdfkit.render.references import package_store
        from brdfkit.scene import builtin_names

        def test_installed_not_the_checkout():
            assert "/venv/" in brdfkit.__file__ and package_store() is not None
            assert "/venv/" in str(package_store())

        def test_against_a_builtin_reference(render_regression):
            render_regression.check_render("sphere-point", spp=64)

        # The local renderer against the shipped direct-light references: every built-in scene, offline.
        @pytest.mark.parametrize("name", builtin_names())
        def test_local_renderer_on_every_builtin_scene(render_regression, name):
            render_regression.check_render(name, renderer="local", spp=32)

        def test_local_against_full_transport_names_interreflection(render_regression):
            with pytest.raises(pytest.fail.Exception) as failed:
                render_regression.check_render("cornell-box", renderer="local", max_depth=-1, spp=16)
            assert "direct light only" in str(failed.value) and "interreflection" in str(failed.value)

        def test_a_written_reference_leaves_no_lock_file(tmp_path):
            from brdfkit.render.references import get_reference
            from brdfkit.scene import load_scene

            get_reference(load_scene("white-furnace"), spp=4, max_depth=2, store=tmp_path, progress=False)
            assert len(list(tmp_path.glob("*.json"))) == 1
            assert not list(tmp_path.glob(".*")), sorted(p.name for p in tmp_path.iterdir())
    """))
    before = _files(site)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("BRDFKIT_REFERENCES", "PYTHON"))}
    # Bytecode caches are the interpreter's and pytest's (assertion rewriting), not brdfkit's: off, so
    # that site-packages can be compared whole.
    env.update(HOME=str(tmp_path / "home"), XDG_CACHE_HOME=str(tmp_path / "cache"), BRDFKIT_PROGRESS="0",
               PYTHONDONTWRITEBYTECODE="1",
               # offline: any attempt to reach a network would fail
               http_proxy="http://127.0.0.1:9", https_proxy="http://127.0.0.1:9", no_proxy="")
    # The dependencies come from this environment through deps.pth; so does karellen-llvm-core's libLLVM,
    # which sits under this environment's prefix, not the new one's: name it, as a user would
    # (brdfkit.backend.LLVM_ENV), so Mitsuba runs vectorised there as here.
    import glob

    here = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libLLVM.so.*")), reverse=True)
    if here and "DRJIT_LIBLLVM_PATH" not in env:
        env["DRJIT_LIBLLVM_PATH"] = here[0]
    proc = subprocess.run([str(python), "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_user.py"], cwd=user,
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    after = _files(site)
    assert after == before, f"site-packages changed: {sorted(set(after) ^ set(before))}"
    assert not (tmp_path / "cache" / "brdfkit" / "references").exists()

    # The built-in example sweeps, by name, from the wheel's package data.
    listed = subprocess.run([str(python), "-m", "brdfkit.cli", "sweep", "--list"], cwd=user, capture_output=True,
                            text=True, env=env, timeout=120)
    assert listed.returncode == 0 and "blinn-phong-vs-ggx" in listed.stdout, listed.stdout + listed.stderr
    checked = subprocess.run([str(python), "-m", "brdfkit.cli", "sweep", "blinn-phong-vs-ggx", "--check"], cwd=user,
                             capture_output=True, text=True, env=env, timeout=300)
    assert checked.returncode == 0 and "40 points" in checked.stdout, checked.stdout + checked.stderr
    assert "/venv/" in checked.stdout  # the example file inside the installed package
    # pip install 'brdfkit[pytest]' brings what the plugin needs.
    requires = subprocess.run([str(python), "-c", "import importlib.metadata as m; "
                               "print('\\n'.join(m.requires('brdfkit'))); print(m.metadata('brdfkit').get_all('Provides-Extra'))"],
                              capture_output=True, text=True, env=env, timeout=60).stdout
    assert any(line.startswith("pytest") and 'extra == "pytest"' in line for line in requires.splitlines()), requires

    # Ctrl-C of a sweep on its LocalCluster (SIGINT to the terminal's process group) ends on brdfkit's line:
    # the workers load brdfkit's preload from the wheel, Dask's own lines go to the results folder's log.
    import signal
    import time

    (user / "t.toml").write_text(textwrap.dedent("""
        name = "t"
        scenes = ["sphere-point"]
        [scene]
        "camera.width" = 32
        "camera.height" = 32
        [model]
        model = "blinn-phong"
        [reference_model]
        model = "ggx"
        [local]
        spp = 4
        [reference]
        spp = 256
        max_depth = 2
        [grid]
        "model.exponent" = [5, 10, 20, 50, 100, 200]
        "reference_model.roughness" = [0.2, 0.3, 0.4, 0.6, 0.8]
    """))
    out = user / "sweep-out"
    sweep = subprocess.Popen([str(python), "-m", "brdfkit.cli", "sweep", "t.toml", "--out", str(out), "--processes", "1"],
                             cwd=user, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                             start_new_session=True, preexec_fn=default_sigint)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and sweep.poll() is None and not list((out / "points").glob("*.json")):
            time.sleep(0.1)
        assert sweep.poll() is None, sweep.communicate()
        os.killpg(sweep.pid, signal.SIGINT)
        _, stderr = sweep.communicate(timeout=120)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(sweep.pid, signal.SIGKILL)
    assert sweep.returncode == 130 and stderr.strip().splitlines()[-1] == "brdfkit sweep: interrupted", stderr
    assert "Traceback" not in stderr and "Exception ignored" not in stderr, stderr
    assert not list(out.rglob(".*.lock")), "no lock file left once the writes are done"
