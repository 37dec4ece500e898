"""Time a render with kernel compilation stated apart.

Dr.Jit records, per launched kernel, the time spent generating and compiling it
(``codegen_time``, ``backend_time``); a render's *run time* is its wall time minus
those, so a first render that compiles and a later one that hits the kernel cache
are measured alike.  Both numbers are reported.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable


@dataclass(frozen=True)
class Timed:
    value: Any
    #: wall-clock seconds minus kernel compilation
    seconds: float
    #: seconds Dr.Jit spent generating and compiling kernels during the call
    compile_seconds: float
    #: kernels launched during the call, and how many of them came from Dr.Jit's kernel caches
    kernels: int = 0
    cached_kernels: int = 0


def timed(fn: Callable[[], Any]) -> Timed:
    """Call ``fn`` (which must evaluate its Dr.Jit outputs) and time it."""
    from brdfkit.backend import mitsuba

    mitsuba()
    import drjit as dr

    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history()  # reading the history clears it
    dr.sync_thread()
    t0 = time.perf_counter()
    value = fn()
    dr.sync_thread()
    wall = time.perf_counter() - t0
    history = [k for k in dr.kernel_history() if "codegen_time" in k]
    compile_ms = sum(k.get("codegen_time", 0.0) + k.get("backend_time", 0.0) for k in history)
    compile_s = min(compile_ms / 1000.0, wall)
    cached = sum(1 for k in history if k.get("cache_hit") or k.get("cache_disk"))
    return Timed(value=value, seconds=wall - compile_s, compile_seconds=compile_s, kernels=len(history),
                 cached_kernels=cached)
