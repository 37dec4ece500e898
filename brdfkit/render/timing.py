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


#: Repeats of a cheap render's timing (``render(..., repeat_timing=True)``): a render whose first timing is
#: under :data:`REPEAT_BELOW_S` is timed again, the same render, until the timings add up to
#: :data:`REPEAT_UNTIL_S` or there are :data:`MAX_TIMINGS` of them (its median and spread are what a cost
#: column can rank by); a slower one is timed once.  Measured on 2026-12-22 over the 176 repeated renders of
#: one `brdfkit report` (load 0.1–3.5): a first timing under 0.03 s was off its median by 77 % at the 90th
#: percentile, one of 0.03–0.06 s by 42 %, but one of 0.06–0.1 s by 7 % and one of 0.1 s or more by 10 %, below
#: :data:`MIN_RELATIVE_SPREAD`: repeating those (15 s of the report's 24 s of repeats) bought a spread the
#: floor already states.
REPEAT_BELOW_S = 0.05
REPEAT_UNTIL_S = 0.2
MAX_TIMINGS = 5
#: A timing's noise at the least, relative to its median: the spread a single timing (or a few that happen
#: to agree) cannot show, so two figures closer than this are never ranked (:func:`spread`).  Measured on
#: 2026-12-22 between two `brdfkit report` runs on the shared 2-core machine (load ~10): the same Mitsuba
#: rungs' times differed by a median 16 % (14 % for the repeated ones) once the runs' overall ratio is
#: taken out; a quiet machine varies less.
MIN_RELATIVE_SPREAD = 0.15


def repeat(fn: Callable[[], Any], first: float) -> tuple[float, ...]:
    """``first`` (the seconds of a timed call of ``fn``) and, where it is under :data:`REPEAT_BELOW_S`, the
    seconds of further :func:`timed` calls of ``fn``, until they add up to :data:`REPEAT_UNTIL_S` or number
    :data:`MAX_TIMINGS`."""
    out = [float(first)]
    if first >= REPEAT_BELOW_S:
        return tuple(out)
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
