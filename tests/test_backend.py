"""Backend choice: BRDFKIT_VARIANT is honoured, a crashing libLLVM is probed in a child and rejected.

Every test runs ``brdfkit info`` in a subprocess with its own XDG_CACHE_HOME, so probe verdicts
cached by other runs play no part and nothing here touches the user's cache.
"""

import json
import os
import subprocess
import sys

import pytest

from brdfkit import backend

BAD_LLVM = "/usr/lib/x86_64-linux-gnu/libLLVM-15.so"  # Debian 12's LLVM 15: aborts Dr.Jit 1.5


def _info(tmp_path, **env):
    e = {k: v for k, v in os.environ.items() if k not in (backend.VARIANT_ENV, backend.LLVM_ENV)}
    e.update(env, XDG_CACHE_HOME=str(tmp_path / "cache"))
    proc = subprocess.run([sys.executable, "-m", "brdfkit.cli", "info", "--json"], env=e, capture_output=True,
                          text=True, timeout=300)
    return proc


@pytest.mark.slow
def test_user_variant_is_honoured(tmp_path):
    proc = _info(tmp_path, BRDFKIT_VARIANT="scalar_rgb")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["variant"] == "scalar_rgb"
    assert any("BRDFKIT_VARIANT=scalar_rgb set by the user" in r for r in data["why"])


@pytest.mark.slow
def test_unknown_user_variant_names_the_variable_and_the_choices(tmp_path):
    proc = _info(tmp_path, BRDFKIT_VARIANT="gpu_fast")
    assert proc.returncode != 0
    assert "BRDFKIT_VARIANT=gpu_fast: not a Mitsuba variant" in proc.stderr
    assert "scalar_rgb" in proc.stderr


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists(BAD_LLVM), reason=f"{BAD_LLVM} (Debian's LLVM 15) is not installed here")
def test_crashing_libllvm_is_rejected(tmp_path):
    proc = _info(tmp_path, DRJIT_LIBLLVM_PATH=BAD_LLVM)
    assert proc.returncode == 0, proc.stderr  # the crash stayed in the probe's child process
    data = json.loads(proc.stdout)
    rejected = [r for r in data["why"] if r.startswith(f"libLLVM {BAD_LLVM}:")]
    assert rejected and "works" not in rejected[0], data["why"]
    assert data["libllvm"] != BAD_LLVM
    if data["variant"] == "llvm_ad_rgb":
        assert any(r.endswith(": works") for r in data["why"])
    # The verdict is cached where XDG_CACHE_HOME points, not in the user's home.
    cache = json.loads((tmp_path / "cache" / "brdfkit" / "backend-probes.json").read_text())
    assert any(not v["ok"] for v in cache.values())


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists(BAD_LLVM), reason=f"{BAD_LLVM} (Debian's LLVM 15) is not installed here")
def test_the_user_never_sees_llvm_error(tmp_path):
    proc = _info(tmp_path, DRJIT_LIBLLVM_PATH=BAD_LLVM)
    assert "LLVM ERROR" not in proc.stdout + proc.stderr


@pytest.mark.slow
def test_info_prints_variant_library_and_reasons(tmp_path):
    e = {k: v for k, v in os.environ.items() if k not in (backend.VARIANT_ENV, backend.LLVM_ENV)}
    e["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    proc = subprocess.run([sys.executable, "-m", "brdfkit.cli", "info"], env=e, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("variant  ") and lines[0].split()[1] in backend.ALLOWED_VARIANTS
    assert lines[1].startswith("libLLVM  ")
    assert "why:" in lines and any(ln.startswith("  - cuda_ad_rgb: ") for ln in lines)
    assert "LLVM ERROR" not in proc.stdout + proc.stderr
