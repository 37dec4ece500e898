"""How long a sweep would take on N machines, from the task times and overheads measured on one.

The model (stated in ``docs/sweeps.md`` and printed by ``brdfkit bench sweep``):

    T(N) = t_fixed + makespan(N)

- ``t_fixed``: what does not shrink with machines — process start, imports, cluster start,
  planning, the store check, writing the outputs, closing the cluster (measured: the run's wall
  time minus the span from the first task's start to the last task's end).  Every machine's
  workers start in parallel, so it is paid once.
- ``makespan(N)``: the measured tasks (references, then the points that need them) list-scheduled
  the way Dask's scheduler assigns ready tasks to idle workers — the longest ready task first, on
  ``N × workers_per_machine`` workers.  Each task occupies its worker for its measured duration
  plus ``o``, the per-task overhead measured between consecutive tasks on one worker (scheduler
  round trip, serialisation, the client writing the row); the scheduler itself dispatches at most
  one task per ``o`` seconds (a pessimistic bound: all of ``o`` counted as serial scheduler time).
- A point that runs on another machine than one of its references first fetches it: its bytes
  over ``bandwidth`` (an assumption, default 1 Gbit/s), expected for a fraction (N−1)/N of them.

What it leaves out: machines that differ from the measured one, a shared filesystem's latency,
contention on the client when thousands of rows arrive per second, and Dr.Jit kernel compilation
on a machine without a warm kernel cache (``~/.drjit``), which adds the first-task compile time
per machine.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

#: Assumed network bandwidth between machines (bytes per second): 1 Gbit/s.
DEFAULT_BANDWIDTH = 125e6


@dataclass
class Task:
    name: str
    seconds: float
    deps: tuple[str, ...] = ()
    #: bytes each dependency's result weighs (what a point fetches from another machine)
    dep_bytes: float = 0.0


@dataclass
class Measured:
    tasks: list[Task]
    t_fixed: float
    overhead: float
    workers_per_machine: int = 1
    notes: dict = field(default_factory=dict)


def makespan(tasks: list[Task], workers: int, overhead: float, *, machines: int = 1,
             bandwidth: float = DEFAULT_BANDWIDTH) -> float:
    """List-schedule ``tasks`` (dependencies first, longest ready task first) on ``workers``."""
    by_name = {t.name: t for t in tasks}
    waiting = {t.name: set(t.deps) & set(by_name) for t in tasks}
    dependents: dict[str, list[str]] = {t.name: [] for t in tasks}
    for t in tasks:
        for d in waiting[t.name]:
            dependents[d].append(t.name)
    ready_at: dict[str, float] = {}
    ready: list[tuple[float, str]] = []  # (−seconds, name)
    for name, deps in waiting.items():
        if not deps:
            ready_at[name] = 0.0
            heapq.heappush(ready, (-by_name[name].seconds, name))
    free = [0.0] * max(1, workers)  # heap of times at which workers become free
    heapq.heapify(free)
    events: list[tuple[float, str]] = []  # (finish time, name)
    dispatch = 0.0
    remote = (machines - 1) / machines if machines > 1 else 0.0
    end = 0.0
    done = 0
    while done < len(tasks):
        if ready:
            _, name = heapq.heappop(ready)
            t = by_name[name]
            worker_free = heapq.heappop(free)
            start = max(worker_free, ready_at[name], dispatch)
            dispatch = start + overhead  # the scheduler's serial share
            fetch = remote * t.dep_bytes * len(t.deps) / bandwidth
            finish = start + overhead + fetch + t.seconds
            heapq.heappush(free, finish)
            heapq.heappush(events, (finish, name))
            continue
        finish, name = heapq.heappop(events)
        done += 1
        end = max(end, finish)
        for d in dependents[name]:
            waiting[d].discard(name)
            ready_at[d] = max(ready_at.get(d, 0.0), finish)
            if not waiting[d]:
                heapq.heappush(ready, (-by_name[d].seconds, d))
    return end


def estimate(m: Measured, machines: list[int], *, bandwidth: float = DEFAULT_BANDWIDTH,
             replicate: int = 1) -> list[dict]:
    """Predicted wall time and speed-up for each machine count (the task set repeated ``replicate`` times)."""
    tasks = m.tasks
    if replicate > 1:
        tasks = [Task(f"{t.name}#{r}", t.seconds, tuple(f"{d}#{r}" for d in t.deps), t.dep_bytes)
                 for r in range(replicate) for t in m.tasks]
    base = None
    out = []
    for n in machines:
        span = makespan(tasks, n * m.workers_per_machine, m.overhead, machines=n, bandwidth=bandwidth)
        total = m.t_fixed + span
        base = total if base is None else base
        out.append({"machines": n, "workers": n * m.workers_per_machine, "seconds": total, "makespan": span,
                    "speedup": base / total, "efficiency": base / total / (n / machines[0])})
    return out
