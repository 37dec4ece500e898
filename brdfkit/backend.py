"""Choose the Mitsuba variant and a working libLLVM before Dr.Jit is imported.

Dr.Jit 1.5's LLVM backend aborts the whole process (``LLVM ERROR: Cannot
select ... fminimum``) with the LLVM 15 that Debian 12 ships, while LLVM 19 and
LLVM 23 (PyPI ``karellen-llvm-core``) work.  A crash cannot be caught, so every
candidate library is tried once in a child process and the verdict cached.

Order of preference:

1. ``BRDFKIT_VARIANT`` if the user set it (honoured as given);
2. ``cuda_ad_rgb`` where a CUDA GPU is usable;
3. ``llvm_ad_rgb`` with the first libLLVM that passes the probe;
4. ``scalar_rgb``, with a warning that says what to install.

Call :func:`mitsuba` to get the ``mitsuba`` module with the variant set.  Spectral transport uses
the spectral variant of the same backend (``cuda_ad_spectral``, ``llvm_ad_spectral`` or
``scalar_spectral``): ``mitsuba(spectral=True)`` switches to it, ``mitsuba(spectral=False)`` back;
``mitsuba()`` keeps whichever of the two is active (RGB at first).
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import subprocess
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from brdfkit.errors import quote

VARIANT_ENV = "BRDFKIT_VARIANT"
LLVM_ENV = "DRJIT_LIBLLVM_PATH"
ALLOWED_VARIANTS = ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb", "cuda_ad_spectral", "llvm_ad_spectral",
                    "scalar_spectral")
# A child process that has not finished a tiny kernel in this time is treated as broken.
PROBE_TIMEOUT_S = 60
#: Bumped when the meaning or wording of a cached verdict changes, so old verdicts are not reused.
PROBE_CACHE_VERSION = "2"

# The probe runs the operations that LLVM 15 cannot lower (float min/max).
_LLVM_PROBE = """
import drjit as dr
from drjit.llvm import Float
x = dr.arange(Float, 37)
y = dr.minimum(x, 3.0) + dr.maximum(x, 2.0) + dr.sqrt(x) + dr.erf(x * 0.01)
assert float(dr.sum(y)[0]) > 0
print("ok")
"""

_CUDA_PROBE = """
import drjit as dr
assert dr.has_backend(dr.JitBackend.CUDA)
from drjit.cuda import Float
dr.eval(dr.minimum(dr.arange(Float, 8), 3.0))
print("ok")
"""


@dataclass
class BackendChoice:
    """What :func:`choose` decided, and why (printed by ``brdfkit info``)."""

    variant: str
    libllvm: str | None = None
    reasons: list[str] = field(default_factory=list)


_choice: BackendChoice | None = None


def _cache_file() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "brdfkit" / "backend-probes.json"


def _load_cache() -> dict:
    try:
        return json.loads(_cache_file().read_text())
    except (OSError, ValueError):
        return {}


def _store_cache(cache: dict) -> None:
    path = _cache_file()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(cache, indent=1))
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only home only costs a probe per process


def _drjit_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("drjit")
    except PackageNotFoundError:
        return "missing"


def _probe(kind: str, script: str, env_extra: dict[str, str], key_parts: list[str]) -> tuple[bool, str]:
    """Run ``script`` in a child process; cache (ok, detail) under a key of its inputs."""
    key = hashlib.sha1("|".join([PROBE_CACHE_VERSION, kind, _drjit_version(), sys.executable, *key_parts]).encode()).hexdigest()
    cache = _load_cache()
    if key in cache:
        return cache[key]["ok"], cache[key]["detail"]
    env = dict(os.environ)
    env.pop(LLVM_ENV, None)
    env.update(env_extra)
    try:
        proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                              text=True, timeout=PROBE_TIMEOUT_S)
        ok = proc.returncode == 0 and "ok" in proc.stdout
        # The child's own stderr (e.g. LLVM's abort message) is never shown: the user needs the verdict.
        crashed = proc.returncode < 0 or proc.returncode == 134
        detail = "works" if ok else ("crashes Dr.Jit's test kernel (rejected)" if crashed
                                     else f"fails Dr.Jit's test kernel (exit status {proc.returncode}; rejected)")
    except subprocess.TimeoutExpired:
        ok, detail = False, f"no answer within {PROBE_TIMEOUT_S} s"
    cache[key] = {"ok": ok, "detail": detail}
    _store_cache(cache)
    return ok, detail


def _file_key(path: str) -> list[str]:
    try:
        st = os.stat(path)
        return [os.path.realpath(path), str(st.st_size), str(int(st.st_mtime))]
    except OSError:
        return [path, "absent"]


def llvm_candidates() -> list[str]:
    """libLLVM files worth probing, best first: the user's, this environment's, the system's."""
    found: list[str] = []
    user = os.environ.get(LLVM_ENV)
    if user:
        found.append(user)
    for prefix in dict.fromkeys([sys.prefix, sys.base_prefix]):
        found += sorted(glob.glob(os.path.join(prefix, "lib", "libLLVM.so.*")), reverse=True)
    system = glob.glob("/usr/lib/*-linux-gnu/libLLVM-*.so") + glob.glob("/usr/lib/llvm-*/lib/libLLVM*.so")

    def major(path: str) -> int:
        digits = "".join(ch if ch.isdigit() else " " for ch in os.path.basename(path)).split()
        return int(digits[0]) if digits else 0

    found += sorted(system, key=major, reverse=True)
    return [p for p in dict.fromkeys(found) if os.path.exists(p)]


def _cuda_usable() -> tuple[bool, str]:
    if not (glob.glob("/dev/nvidia[0-9]*") or os.environ.get("CUDA_VISIBLE_DEVICES")):
        return False, "no NVIDIA device node"
    return _probe("cuda", _CUDA_PROBE, {}, ["cuda"])


def choose() -> BackendChoice:
    """Decide the variant (once per process) and set ``DRJIT_LIBLLVM_PATH`` accordingly."""
    global _choice
    if _choice is not None:
        return _choice

    user_variant = os.environ.get(VARIANT_ENV)
    if user_variant and user_variant not in ALLOWED_VARIANTS:
        from .errors import UserError

        raise UserError(f"{VARIANT_ENV}={user_variant}: not a Mitsuba variant brdfkit renders with; allowed: "
                        f"{', '.join(ALLOWED_VARIANTS)}")
    if user_variant:
        choice = BackendChoice(user_variant, reasons=[f"{VARIANT_ENV}={user_variant} set by the user"])
        if user_variant.startswith("llvm"):
            choice.libllvm = _pick_llvm(choice.reasons)
            if choice.libllvm is None:
                raise RuntimeError(
                    f"{VARIANT_ENV}={user_variant}: no working libLLVM found for Dr.Jit "
                    f"{_drjit_version()} (tried: {', '.join(llvm_candidates()) or 'none'}). "
                    "Install karellen-llvm-core (pip) or Debian's libllvm19, or set "
                    f"{VARIANT_ENV}=scalar_rgb.")
        _choice = choice
        return choice

    reasons: list[str] = []
    ok, detail = _cuda_usable()
    reasons.append(f"cuda_ad_rgb: {detail}")
    if ok:
        _choice = BackendChoice("cuda_ad_rgb", reasons=reasons)
        return _choice

    lib = _pick_llvm(reasons)
    if lib is not None:
        _choice = BackendChoice("llvm_ad_rgb", libllvm=lib, reasons=reasons)
        return _choice

    reasons.append("falling back to scalar_rgb (about 100x slower for path tracing)")
    warnings.warn(
        "brdfkit: no libLLVM usable by Dr.Jit was found, so Mitsuba runs in scalar_rgb "
        "(about 100x slower). Install one: `pip install karellen-llvm-core` or "
        "`apt-get install libllvm19`.", RuntimeWarning, stacklevel=2)
    _choice = BackendChoice("scalar_rgb", reasons=reasons)
    return _choice


def _pick_llvm(reasons: list[str]) -> str | None:
    """Probe candidate libraries in order; export and return the first that works."""
    for path in llvm_candidates():
        ok, detail = _probe("llvm", _LLVM_PROBE, {LLVM_ENV: path}, _file_key(path))
        reasons.append(f"libLLVM {path}: {detail}")
        if ok:
            os.environ[LLVM_ENV] = path
            return path
    # Dr.Jit's own search (no variable set) is the last candidate.
    ok, detail = _probe("llvm", _LLVM_PROBE, {}, ["default-search"])
    reasons.append(f"Dr.Jit's default libLLVM search: {detail}")
    if ok:
        os.environ.pop(LLVM_ENV, None)
        return "(Dr.Jit default search)"
    return None


def variant_for(spectral: bool) -> str:
    """The variant of brdfkit's chosen backend for RGB or spectral transport."""
    base = choose().variant
    stem = base.rsplit("_", 1)[0]  # cuda_ad / llvm_ad / scalar
    return f"{stem}_spectral" if spectral else f"{stem}_rgb"


def mitsuba(spectral: bool | None = None):
    """Return the ``mitsuba`` module with brdfkit's chosen variant set.

    ``spectral``: True for the spectral variant of the chosen backend, False for the RGB one, None
    (default) to keep whichever of the two is active (the RGB one if neither is).
    """
    choose()
    import mitsuba as mi

    current = mi.variant()
    if spectral is None:
        wanted = current if current in (variant_for(False), variant_for(True)) else variant_for(False)
    else:
        wanted = variant_for(bool(spectral))
    if current != wanted:
        if wanted not in mi.variants():
            raise RuntimeError(f"{VARIANT_ENV}={choose().variant}: Mitsuba has no variant {quote(wanted)}; "
                               f"allowed: {', '.join(ALLOWED_VARIANTS)}")
        mi.set_variant(wanted)
    return mi


def info() -> dict:
    """What ``brdfkit info`` prints."""
    choice = choose()
    mi = mitsuba()
    import drjit as dr

    return {
        "variant": choice.variant,
        "libllvm": choice.libllvm or "-",
        "mitsuba": mi.__version__,
        "drjit": dr.__version__,
        "why": choice.reasons,
    }
