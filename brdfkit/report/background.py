"""The report's CPU-only work — scoring renders, drawing figures — in other processes, beside the renders.

The renders are timed, so nothing else may compete with them for the CPU; yet between kernels a
render leaves a core idle (Python tracing, the untimed moment and correctness renders, the LDR-FLIP a
ladder's stop needs), and scoring a scene (FLIP, ΔE2000, SSIM, verdicts) and drawing the BRDF plots
need no render at all.  So they run in worker processes started at the lowest CPU priority (nice
:data:`NICE`): the kernel scheduler gives them a core only while the report's own process leaves it
idle (at nice 19 against 0 they get about 1.5 % of a busy core), and what is left when the renders are
done runs on every core.  ``brdfkit bench background`` measures what that does to the timed renders.

This is parallelism inside one report on one machine; work that outgrows a machine (sweeps, reference
suites) runs on Dask (:mod:`brdfkit.sweep`).  Workers are spawned (not forked: OpenMP, which FLIP uses,
does not survive a fork of a process that has used it) and ignore Ctrl-C, which the report's own
process handles; with one core the work runs in the report's process, in order.
"""

from __future__ import annotations

import os
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any, Callable

#: Niceness of the worker processes (19: the lowest priority).
NICE = 19


#: Modules a worker imports while it waits for its first task (colour-science alone takes seconds); the
#: caller names them (the report: its scoring and figure code), so this pool depends on none of them.
DEFAULT_PRELOAD = ("colour",)


def _init_worker(preload: tuple[str, ...] = DEFAULT_PRELOAD) -> None:
    import importlib
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the report's process handles Ctrl-C (and shuts us down)
    try:
        os.nice(NICE)
    except OSError:  # not permitted: run at the inherited priority
        pass
    for name in preload:
        importlib.import_module(name)


def default_workers() -> int:
    """One worker per core; none (work in this process) on one core."""
    n = os.cpu_count() or 1
    return n if n > 1 else 0


class _Task:
    """A submitted call: its worker's result, or — where the workers could not run it (they failed to
    start, or one died) — the call made again in this process."""

    def __init__(self, owner: "Background", future: Future, call: tuple):
        self._owner, self._future, self._call = owner, future, call

    def result(self, timeout: float | None = None):
        from concurrent.futures.process import BrokenProcessPool

        try:
            return self._future.result(timeout)
        except BrokenProcessPool:
            self._owner._broken()
            fn, args, kwargs = self._call
            return fn(*args, **kwargs)


class Background:
    """Runs ``submit(fn, *args)`` in niced worker processes (``workers`` ≥ 1) or at once in this one (0).

    Workers are spawned: a script that calls brdfkit must keep its own work under
    ``if __name__ == "__main__":``, as for any multiprocessing (or Dask) program.  Where they cannot start
    or die, the work is done here instead, with one line on stderr saying so."""

    def __init__(self, workers: int | None = None, *, preload: tuple[str, ...] = DEFAULT_PRELOAD):
        self.workers = default_workers() if workers is None else int(workers)
        self._pool = None
        if self.workers > 0:
            import multiprocessing

            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_init_worker, initargs=(tuple(preload),))

    def submit(self, fn: Callable, *args: Any, **kwargs: Any):
        """A future-like task: ``.result()`` gives ``fn(*args, **kwargs)`` (or raises what it raised)."""
        from concurrent.futures.process import BrokenProcessPool

        if self._pool is not None:
            try:
                return _Task(self, self._pool.submit(fn, *args, **kwargs), (fn, args, kwargs))
            except BrokenProcessPool:
                self._broken()
        done: Future = Future()
        try:
            done.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 - raised again by .result(), as a worker's would be
            done.set_exception(err)
        return done

    def _broken(self) -> None:
        if self._pool is not None:
            import sys

            print("brdfkit: the background worker processes stopped (or could not start); the rest of the work "
                  "runs in this process", file=sys.stderr)
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
            self.workers = 0

    def close(self, *, cancel: bool = False) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=not cancel, cancel_futures=cancel)
            self._pool = None

    def __enter__(self) -> "Background":
        return self

    def __exit__(self, kind, err, tb) -> None:
        self.close(cancel=err is not None)
