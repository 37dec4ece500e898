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


#: Repeats of a cheap render's timing (``render(..., repeat_timing=True)``): timed again, the same render,
#: until the timings add up to :data:`REPEAT_UNTIL_S` or there are :data:`MAX_TIMINGS` of them.  A render of
#: milliseconds is timed several times (its median and spread are what a cost column can rank by); one of
#: 0.2 s or more once, where a second would cost as much as the render itself.
REPEAT_UNTIL_S = 0.2
MAX_TIMINGS = 5
#: A timing's noise at the least, relative to its median: the spread a single timing (or a few that happen
#: to agree) cannot show, so two figures closer than this are never ranked (:func:`spread`).  Measured on
#: 2026-12-22 between two `brdfkit report` runs on the shared 2-core machine (load ~10): the same Mitsuba
#: rungs' times differed by a median 16 % (14 % for the repeated ones) once the runs' overall ratio is
#: taken out; a quiet machine varies less.
MIN_RELATIVE_SPREAD = 0.15


def repeat(fn: Callable[[], Any], first: float) -> tuple[float, ...]:
    """``first`` (the seconds of a timed call of ``fn``) and the seconds of further :func:`timed` calls
    of ``fn``, until they add up to :data:`REPEAT_UNTIL_S` or number :data:`MAX_TIMINGS`."""
    out = [float(first)]
    while sum(out) < REPEAT_UNTIL_S and len(out) < MAX_TIMINGS:
        out.append(timed(fn).seconds)
    return tuple(out)


def median(timings) -> float:
    """The median of ``timings`` (seconds)."""
    import statistics

    return float(statistics.median(timings))


def spread(timings) -> tuple[float, float]:
    """(low, high): the range of ``timings``, widened to at least ±:data:`MIN_RELATIVE_SPREAD` of their
    median — what two figures must not overlap in to be ranked."""
    m = median(timings)
    return min(min(timings), m * (1 - MIN_RELATIVE_SPREAD)), max(max(timings), m * (1 + MIN_RELATIVE_SPREAD))
