"""Run a planned sweep: on Dask (a LocalCluster, or ``--scheduler ADDRESS``), or serially in-process.

Flow on the client (this process):

1. the points already in the results folder are skipped (their key is their content);
2. the references they need are loaded from the store where present (content-checked);
3. missing references and the remaining points are submitted as Dask tasks, each point depending
   on its reference futures (Dask moves the images worker to worker); references go first;
4. as tasks finish, references are stored and each point's row is written to
   ``points/<key>.json`` at once, so a sweep killed at any moment keeps everything finished;
5. the table (Parquet, CSV), plots and summary are written from the point files.

Every wait is bounded (:mod:`brdfkit.cluster`, shared with ``references``/``report --scheduler``):
the loop waits at most :data:`~brdfkit.cluster.POLL_S` at a time, checks the scheduler
connection and the workers every :data:`HEALTH_EVERY_S`, and stops with a clear error when the
scheduler has been unreachable for :data:`SCHEDULER_LOST_S`, when no worker has been connected for
``wait_workers_s``, or when every worker has failed to set up Mitsuba.  A point whose task fails
is recorded under ``errors/`` and retried by the next run; the others go on.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import threading
import time
import traceback
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from brdfkit import cluster
from brdfkit.cluster import CONNECT_TIMEOUT_S, route_dask_logs  # noqa: F401 - route_dask_logs: cli/sweep.py's
from brdfkit.errors import UserError
from brdfkit.progress import progress

from . import tasks
from .plan import Plan
from .results import ResultsFolder

#: Starting the LocalCluster (scheduler, nannies, worker processes) gives up after this long (seconds).
CLUSTER_START_TIMEOUT_S = 120.0
#: A sweep stops once this many points have died with their workers (``KilledWorker``): workers
#: that keep dying point to the machine (a crash in Dr.Jit/LLVM, memory), not to one point.
MAX_KILLED_POINTS = 3
#: A sweep stops once more workers than this failed to set up Mitsuba (a nanny restarts a broken
#: worker under a new address, which would fail again).
MAX_RETIRED_WORKERS = 16
#: Minimum seconds between rewrites of the tidy table while a sweep runs.
TABLE_EVERY_S = 10.0
#: Default LocalCluster layout, chosen by measurement (``brdfkit bench sweep --layouts``, docs/sweeps.md):
#: on 2 cores one worker process with 2 Dr.Jit threads finished a 16-point sweep faster than two
#: processes with one thread each.  Bigger machines: one process per this many cores.
CORES_PER_PROCESS = 8


#: What Dask's nanny sets in every worker process before it starts (distributed's default
#: ``distributed.nanny.pre-spawn-environ``); ``--serial`` sets the same in its own process.
PRE_SPAWN_ENVIRON = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
# (Dask also sets MALLOC_TRIM_THRESHOLD_; the sweep's LocalCluster does not: see LOCAL_CLUSTER_CONFIG.)


class SweepAborted(cluster.ClusterAborted):
    """The sweep stopped before every point finished; what finished is saved and a rerun resumes."""


def default_layout(cores: int | None = None) -> tuple[int, int]:
    """(worker processes, Dr.Jit threads per process) for a LocalCluster on ``cores`` cores."""
    cores = cores or os.cpu_count() or 1
    processes = max(1, cores // CORES_PER_PROCESS)
    return processes, max(1, cores // processes)


@dataclass
class RunOptions:
    out: Path
    store: Path | None = None
    scheduler: str | None = None
    processes: int | None = None
    threads: int | None = None
    serial: bool = False
    progress: bool | None = None
    wait_workers_s: float = 60.0
    #: print what happens (dashboard, counts) to this stream; None: silent
    log: object = sys.stderr

    @property
    def store_dir(self) -> Path:
        return Path(self.store) if self.store is not None else Path(self.out) / "references"


@dataclass
class RunStats:
    run: str
    points_total: int
    points_done_before: int
    points_computed: int = 0
    points_failed: int = 0
    references_needed: int = 0
    references_loaded: int = 0
    references_rendered: int = 0
    retired_workers: list = field(default_factory=list)
    mode: str = ""
    scheduler: str = ""
    dashboard: str = ""
    workers: int = 0
    threads: int | None = None
    started_unix: float = 0.0
    finished_unix: float = 0.0
    first_task_unix: float | None = None
    last_task_unix: float | None = None
    task_seconds: float = 0.0
    #: seconds the client spent on finished tasks (fetching results, storing references, writing rows)
    client_seconds: float = 0.0
    aborted: str = ""
    errors: dict = field(default_factory=dict)

    def record(self) -> dict:
        d = dict(self.__dict__)
        d["wall_seconds"] = self.finished_unix - self.started_unix
        return d


def _say(opts: RunOptions, msg: str) -> None:
    if opts.log is not None:
        print(msg, file=opts.log, flush=True)


def run(plan: Plan, opts: RunOptions) -> RunStats:
    """Compute every point of ``plan`` not yet in ``opts.out``; write rows as they finish."""
    results = ResultsFolder(opts.out)
    results.prepare(plan.spec.text)
    done = results.done()
    todo = [j for j in plan.points if j.key not in done]
    stats = RunStats(run=time.strftime("%Y%m%dT%H%M%S") + "-" + uuid.uuid4().hex[:6],
                     points_total=len(plan.points), points_done_before=len(plan.points) - len(todo),
                     started_unix=time.time(), threads=opts.threads)
    needed = sorted({k for j in todo for k in j.refs})
    stats.references_needed = len(needed)
    results.clear_errors()
    try:
        if todo:
            if opts.serial:
                stats.mode = "serial"
                _run_serial(plan, todo, needed, results, opts, stats)
            else:
                _run_dask(plan, todo, needed, results, opts, stats)
    except BaseException as err:
        stats.aborted = f"{type(err).__name__}: {err}"
        raise
    finally:
        stats.finished_unix = time.time()
        results.log_run(stats.record())
        with contextlib.suppress(Exception):
            results.write_table(results.table(plan))
    return stats


# --- references on the client ------------------------------------------------------------------------


def _load_stored(plan: Plan, needed: list[str], store: Path) -> dict:
    from brdfkit.render.references import get_reference

    out = {}
    for key in needed:
        job = plan.refs[key]
        try:  # the reference in the store for exactly these settings and this scene content
            out[key] = get_reference(job.scene, spp=job.spp, max_depth=job.max_depth, seed=job.seed,
                                     store=Path(store), render_if_missing=False, effects=job.effects(), progress=False)
        except UserError:
            pass
    return out


def _store(plan: Plan, key: str, ref, store: Path):
    """Put a reference rendered on a worker into ``store`` (:func:`~brdfkit.render.references.keep_reference`:
    the store's lock and commit protocol, images first, sidecar last); returns the stored reference."""
    from brdfkit.render.references import keep_reference

    job = plan.refs[key]
    return keep_reference(ref, job.scene, spp=job.spp, max_depth=job.max_depth, seed=job.seed, effects=job.effects(),
                          store=Path(store))


def _worker_environ() -> None:
    """Give this process the environment Dask gives its worker processes (one OpenMP/BLAS thread:
    ``distributed.nanny.pre-spawn-environ``), unless the user set those variables.  It matters:
    FLIP's OpenMP threads next to Dr.Jit's pool made a 64² comparison 8x slower (130 ms vs 15 ms).
    Effective for the libraries not loaded yet (the metrics load on first use)."""
    for k, v in PRE_SPAWN_ENVIRON.items():
        os.environ.setdefault(k, v)


# --- serial ------------------------------------------------------------------------------------------------


def _run_serial(plan, todo, needed, results: ResultsFolder, opts: RunOptions, stats: RunStats) -> None:
    """Every task in this process, in order: the benchmark's peer and a debugging aid."""
    _worker_environ()
    tasks.setup_worker(opts.threads)
    stats.workers, stats.threads = 1, tasks.setup_worker(opts.threads)["threads"]
    refs = _load_stored(plan, needed, opts.store_dir)
    stats.references_loaded = len(refs)
    with progress(len(todo), f"sweep {plan.spec.name}", unit="point", enabled=opts.progress) as bar:
        for job in todo:
            try:
                for key in job.refs:
                    if key not in refs:
                        t0 = time.time()
                        refs[key] = _store(plan, key, tasks.reference_task(plan.refs[key], opts.threads),
                                           opts.store_dir)
                        stats.task_seconds += time.time() - t0
                        stats.references_rendered += 1
                        stats.first_task_unix = stats.first_task_unix or t0
                result = tasks.point_task(job, opts.threads, *[refs[k] for k in job.refs])
            except UserError:
                raise
            except Exception as err:  # one point's failure does not stop the others
                stats.points_failed += 1
                stats.errors[job.key] = f"{type(err).__name__}: {err}"
                results.write_error(job, traceback.format_exc())
                bar.update(1)
                continue
            stats.task_seconds += result["task_seconds"]
            stats.first_task_unix = stats.first_task_unix or result["started_unix"]
            stats.last_task_unix = result["finished_unix"]
            results.write_point(job, result, stats.run)
            stats.points_computed += 1
            bar.update(1)


# --- Dask ------------------------------------------------------------------------------------------------


#: Dask settings of the sweep's own LocalCluster:
#: - glibc's own malloc trim threshold instead of Dask's ``MALLOC_TRIM_THRESHOLD_=65536``, which hands
#:   every freed buffer over 64 KiB back to the OS: measured on 2 cores, it made a 128² comparison
#:   1.5x slower (58 vs 38 ms) and a reference render ~8 % slower (fresh pages for every buffer);
#: - no statistical profiler in the workers (it samples the task thread's stack every 10 ms, under the
#:   GIL the renders' Python tracing needs).
LOCAL_CLUSTER_CONFIG = {"distributed.worker.profile.enabled": False,
                        "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}


#: Loaded in each worker process of the sweep's LocalCluster: Ctrl-C is the sweep's to handle (the
#: terminal sends SIGINT to every process of its group, and each worker would print its own traceback).
QUIET_WORKER = "brdfkit.sweep.quiet_worker"


def start_local_cluster(processes: int):
    """A LocalCluster of ``processes`` worker processes (one task at a time each), on 127.0.0.1 only."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        return LocalCluster(n_workers=processes, threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address="127.0.0.1:0",  # its HTTP server runs regardless; any free port
                            worker_dashboard_address=None, silence_logs=logging.CRITICAL,
                            preload=[QUIET_WORKER])


def _connect(opts: RunOptions):
    """(client, cluster or None, thread-count for tasks)."""
    from distributed import Client

    if opts.scheduler:
        return cluster.connect(opts.scheduler), None, opts.threads
    processes, threads = default_layout()
    processes = opts.processes or processes
    threads = opts.threads or max(1, (os.cpu_count() or 1) // processes)
    local = start_local_cluster(processes)
    client = Client(local, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    return client, local, threads


def _run_dask(plan, todo, needed, results: ResultsFolder, opts: RunOptions, stats: RunStats) -> None:
    # Start the cluster while the client checks the store: both take about a second.
    box: dict = {}

    def start():
        try:
            box["value"] = _connect(opts)
            box["warm"] = _warm(box["value"][0], box["value"][2])
        except BaseException as err:  # re-raised in the main thread
            box["error"] = err

    starter = threading.Thread(target=start, name="brdfkit-sweep-cluster", daemon=True)
    starter.start()
    try:
        stored = _load_stored(plan, needed, opts.store_dir)
    finally:
        starter.join(CLUSTER_START_TIMEOUT_S)
    if starter.is_alive():
        raise SweepAborted(f"the Dask cluster did not start within {CLUSTER_START_TIMEOUT_S:g} s")
    if "error" in box:
        raise box["error"]
    client, local, threads = box["value"]
    stats.threads = threads
    stats.mode = "dask-scheduler" if opts.scheduler else "dask-local"
    stats.references_loaded = len(stored)
    try:
        stats.scheduler = str(client.scheduler.address)
        link = cluster.dashboard_link(client)
        stats.dashboard = link
        _say(opts, f"brdfkit sweep: {len(todo)} of {len(plan.points)} points to compute "
                   f"({stats.points_done_before} already in {results.out}); scheduler {stats.scheduler}"
                   + (f", dashboard {link}" if link else ""))
        _submit_and_collect(client, plan, todo, needed, stored, threads, results, opts, stats, box.get("warm", {}))
    finally:
        # Close in the background: the caller writes the outputs meanwhile, then calls wait_closed().
        cluster.close_later(client, local)


# Kept under their old names for the sweep's callers (brdfkit/sweep/cli.py, __init__.py).
DASK_LOG = cluster.DASK_LOG
close_now = cluster.close_now
wait_closed = cluster.wait_closed


def _warm(client, threads) -> dict:
    """Set up every connected worker (imports, backend, threads) now: {worker: info or exception}."""
    try:
        return client.run(tasks.warm_task, threads, on_error="return")
    except Exception as err:  # a worker lost while warming is found again by the tasks
        return {"?": err}


def _submit_and_collect(client, plan, todo, needed, stored, threads, results: ResultsFolder, opts: RunOptions,
                        stats: RunStats, warmed: dict) -> None:
    KilledWorker = cluster.killed_worker_type()
    bad_workers: dict[str, str] = {}

    def retire(worker: str, why: str) -> None:
        if worker in bad_workers:
            return
        bad_workers[worker] = why
        if len(bad_workers) > MAX_RETIRED_WORKERS:  # nannies that keep restarting broken workers
            raise SweepAborted(f"{len(bad_workers)} workers could not set up Mitsuba; the last: {why}; "
                               f"{_saved(stats)}")
        stats.retired_workers.append({"worker": worker, "why": why})
        _say(opts, f"brdfkit sweep: retiring {why}")
        with contextlib.suppress(Exception):
            client.retire_workers([worker], close_workers=True, remove=True)

    for worker, info in warmed.items():
        if isinstance(info, BaseException):
            if isinstance(info, tasks.WorkerSetupError):
                retire(worker, str(info))
        else:
            stats.workers += 1

    live: dict = {}  # future → ("ref" | "point", key)
    ref_futures: dict = {}
    for key in needed:
        if key in stored:
            # Held in the task itself, so a lost worker's copy is re-created from the scheduler's.
            f = client.submit(tasks.hold, stored[key], key=f"brdfkit-stored-{key}", pure=False)
        else:
            f = client.submit(tasks.reference_task, plan.refs[key], threads, key=f"brdfkit-ref-{key}", pure=False)
            live[f] = ("ref", key)
        ref_futures[key] = f
    jobs = {j.key: j for j in todo}
    for job in todo:
        f = client.submit(tasks.point_task, job, threads, *[ref_futures[k] for k in job.refs],
                          key=f"brdfkit-point-{job.key}", pure=False)
        live[f] = ("point", job.key)
    ref_futures.clear()  # the point tasks hold their references; Dask frees each after its last point

    killed = 0
    lost: list = []
    health = cluster.Health(client, wait_workers_s=opts.wait_workers_s, saved=lambda: _saved(stats),
                            error=SweepAborted)
    last_table = time.time()
    desc = f"sweep {plan.spec.name}"
    with progress(len(todo), desc, unit="point", enabled=opts.progress) as bar:
        if stats.points_done_before:
            bar.set_postfix_str(f"{stats.points_done_before} done earlier")
        while live:
            for f in cluster.wait_some(client, live):
                kind, key = live.pop(f)
                status = f.status
                if status == "finished":
                    h0 = time.perf_counter()
                    try:
                        value = f.result(timeout=CONNECT_TIMEOUT_S)
                    except Exception as err:
                        lost.append((f, kind, key, f"{type(err).__name__}: {err}"))
                        continue
                    if kind == "ref":
                        _store(plan, key, value, opts.store_dir)
                        stats.references_rendered += 1
                        _task_times(stats, value.meta.get("sweep_task", {}))
                    else:
                        results.write_point(jobs[key], value, stats.run)
                        stats.points_computed += 1
                        _task_times(stats, value)
                        bar.update(1)
                    f.release()
                    stats.client_seconds += time.perf_counter() - h0
                elif status == "error":
                    exc = f.exception(timeout=CONNECT_TIMEOUT_S)
                    if isinstance(exc, tasks.WorkerSetupError):
                        retire(exc.worker, str(exc))
                        client.retry([f])
                        live[f] = (kind, key)
                        continue
                    text = f"{type(exc).__name__}: {exc}"
                    if isinstance(exc, KilledWorker):
                        killed += 1
                        text = cluster.killed_text(exc)
                    if kind == "point":
                        stats.points_failed += 1
                        stats.errors[key] = text
                        tb = "".join(traceback.format_exception(type(exc), exc, f.traceback()))
                        results.write_error(jobs[key], tb)
                        bar.update(1)
                        bar.set_postfix_str(f"{stats.points_failed} failed")
                    else:
                        stats.errors[f"reference {key}"] = text
                    if killed >= MAX_KILLED_POINTS:
                        raise SweepAborted(f"workers keep dying ({killed} tasks killed their workers): {text}; "
                                           f"{_saved(stats)}")
                else:  # cancelled or lost: the scheduler went away, or forgot the task
                    lost.append((f, kind, key, status))
            now = time.time()
            if health.due(now) or lost:
                n_workers = health.check(now, broken="; ".join(bad_workers.values()))
                if n_workers is not None:
                    if lost and client.status == "running":
                        for f, kind, key, why in lost:  # the scheduler is fine: these tasks were lost
                            if kind == "point":
                                stats.points_failed += 1
                                stats.errors[key] = f"lost by the scheduler ({why})"
                                results.write_error(jobs[key], f"lost by the scheduler ({why})")
                                bar.update(1)
                        lost.clear()
                    stats.workers = max(stats.workers, n_workers)
            if now - last_table >= TABLE_EVERY_S:
                last_table = now
                with contextlib.suppress(Exception):
                    results.write_table(results.table(plan))
    if lost:
        raise SweepAborted(f"lost the Dask scheduler {stats.scheduler}; {_saved(stats)}")


def _task_times(stats: RunStats, rec: dict) -> None:
    s, e = rec.get("started_unix"), rec.get("finished_unix")
    if s is None or e is None:
        return
    stats.task_seconds += e - s
    stats.first_task_unix = s if stats.first_task_unix is None else min(stats.first_task_unix, s)
    stats.last_task_unix = e if stats.last_task_unix is None else max(stats.last_task_unix, e)


def _saved(stats: RunStats) -> str:
    done = stats.points_done_before + stats.points_computed
    return (f"{done} of {stats.points_total} points are saved; run the same command again to compute "
            f"the other {stats.points_total - done}")
