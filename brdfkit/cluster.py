"""Dask plumbing that every command which sends work to a cluster shares: ``brdfkit sweep``,
``brdfkit references --scheduler`` and ``brdfkit report --scheduler``.

- :func:`check_address` / :func:`connect`: the scheduler address, checked before anything renders
  (one line naming the address and why: :class:`~brdfkit.errors.UserError`, exit 2);
- :class:`Health` and :func:`wait_some`: every wait is bounded.  The client waits at most
  :data:`POLL_S` at a time for its tasks, asks the scheduler for its workers every
  :data:`HEALTH_EVERY_S`, and stops (:class:`ClusterAborted`) once the scheduler has been unreachable
  for :data:`SCHEDULER_LOST_S` or no worker has been connected for the command's wait;
- :func:`killed_text`: what a task whose workers died (``KilledWorker``) is reported as;
- :func:`collect`: the loop of :mod:`brdfkit.render.dispatch` and the report — submitted tasks in,
  each result handed to the caller as it arrives, the first failure stops the command;
- :func:`route_dask_logs`, :func:`close_later`, :func:`wait_closed`, :func:`close_now`: Dask's own
  logging goes to a file, not the terminal, and clusters close in the background, bounded.

Imports nothing of brdfkit but its errors, and ``distributed`` only inside the functions (a command
without ``--scheduler`` never loads it).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import threading
import time
from pathlib import Path
from typing import Callable

from brdfkit.errors import UserError, quote

#: Longest single wait for a task to finish before the loop checks on the cluster (seconds).
POLL_S = 0.5
#: How often the loop asks the scheduler for its workers (seconds).
HEALTH_EVERY_S = 2.0
#: The client gives up on a scheduler it cannot reach for this long (seconds).
SCHEDULER_LOST_S = 15.0
#: Connecting to ``--scheduler`` gives up after this long (seconds).
CONNECT_TIMEOUT_S = 30.0
#: Stopping a client (and a cluster) waits at most this long (seconds).
CLOSE_TIMEOUT_S = 20.0
#: How long ``references``/``report --scheduler`` wait for a worker to connect (seconds).
WAIT_WORKERS_S = 60.0

#: The loggers of Dask and of the libraries it runs on: while a command runs on Dask their records (a
#: lost scheduler's reconnection tracebacks, a closing cluster's warnings) go to a log file, not the
#: terminal, where the command says what happened in one line of its own.
DASK_LOGGERS = ("distributed", "dask", "tornado", "asyncio", "bokeh")
DASK_LOG = "dask.log"


class ClusterAborted(UserError):
    """The command stopped waiting for the cluster (scheduler lost, no worker, workers dying)."""


def check_address(address: str, *, name: str = "--scheduler") -> str:
    """``address`` as Dask's full address (``tcp://host:port``), or a :class:`UserError` saying what is
    wrong with it: a scheme Dask does not know, no port, a port out of range, a host that does not resolve."""
    from distributed.comm import parse_address, resolve_address

    text = str(address).strip()
    allowed = "expected a Dask scheduler address such as tcp://127.0.0.1:8786"
    try:
        scheme, loc = parse_address(text)
        if scheme in ("tcp", "tls"):
            if ":" not in loc:
                raise ValueError("missing port number")
            port = loc.rsplit(":", 1)[1]
            if not port.isdigit() or not 0 < int(port) < 65536:
                raise ValueError(f"port {port!r} is not in 1-65535")
        return resolve_address(text)
    except (ValueError, OSError) as err:
        raise UserError(f"{name} {quote(text)}: {allowed} ({err})") from None


def connect(address: str, *, name: str = "--scheduler", timeout: float | None = None):
    """A ``distributed.Client`` of the scheduler at ``address``; a :class:`UserError` naming it when the
    address is malformed or nothing answers there within ``timeout`` (default :data:`CONNECT_TIMEOUT_S`)."""
    from distributed import Client

    full = check_address(address, name=name)
    timeout = CONNECT_TIMEOUT_S if timeout is None else timeout
    try:
        return Client(full, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as err:
        raise UserError(f"{name} {address}: cannot connect within {timeout:g} s "
                        f"({type(err).__name__}: {err})") from None


def worker_count(client) -> int | None:
    """Workers connected to the scheduler now, or None when the scheduler cannot be reached."""
    if client.status not in ("running",):
        return None
    try:
        return len(client.nthreads())
    except Exception:
        return None


class Health:
    """The bounded waits of one client: :meth:`check` every :data:`HEALTH_EVERY_S` (:meth:`due`).

    ``saved`` says what is kept when the command stops (appended to every message); ``error`` is the
    exception type raised (the sweep's :class:`~brdfkit.sweep.execute.SweepAborted`)."""

    def __init__(self, client, *, wait_workers_s: float = WAIT_WORKERS_S, saved: Callable[[], str] = lambda: "",
                 error: type = ClusterAborted):
        self.client = client
        self.address = str(getattr(client.scheduler, "address", "") or "")
        self.wait_workers_s = wait_workers_s
        self.saved = saved
        self.error = error
        self.last = 0.0
        self.unreachable_since: float | None = None
        self.no_workers_since: float | None = None
        self.most_workers = 0

    def _stop(self, text: str):
        tail = self.saved()
        return self.error(f"{text}; {tail}" if tail else text)

    def due(self, now: float) -> bool:
        return now - self.last >= HEALTH_EVERY_S

    def check(self, now: float, *, broken: str = "") -> int | None:
        """The number of connected workers (None while the scheduler is unreachable); raises once the
        scheduler has been unreachable, or no worker connected, for too long.  ``broken``: why the workers
        that were there cannot render (the sweep retires them), said at once when none is left."""
        self.last = now
        n = worker_count(self.client)
        if n is None:
            self.unreachable_since = self.unreachable_since or now
            if now - self.unreachable_since > SCHEDULER_LOST_S:
                raise self._stop(f"lost the Dask scheduler {self.address} (unreachable for {SCHEDULER_LOST_S:g} s)")
            return None
        self.unreachable_since = None
        if n == 0:
            if broken:
                raise self._stop(f"no worker can render: {broken}")
            self.no_workers_since = self.no_workers_since or now
            if now - self.no_workers_since > self.wait_workers_s:
                raise self._stop(f"no worker connected to {self.address} for {self.wait_workers_s:g} s")
        else:
            self.no_workers_since = None
            self.most_workers = max(self.most_workers, n)
        return n


def wait_some(client, futures) -> set:
    """The futures among ``futures`` that finished (or failed) within :data:`POLL_S`; empty on a timeout or
    a comm error while the scheduler goes away (the health check then decides)."""
    from distributed import wait

    try:
        with client.as_current():
            done, _ = wait(list(futures), timeout=POLL_S, return_when="FIRST_COMPLETED")
        return set(done)
    except TimeoutError:
        return set()
    except Exception:
        time.sleep(POLL_S)
        return set()


def killed_worker_type():
    try:
        from distributed import KilledWorker
    except ImportError:  # where distributed does not export it at the top
        from distributed.scheduler import KilledWorker
    return KilledWorker


def killed_text(exc) -> str:
    """What a task whose workers died is reported as."""
    return (f"the workers running it died ({exc}); a crash inside Dr.Jit/LLVM or the machine running out of "
            "memory — the worker logs say which")


def collect(client, futures: dict, on_result: Callable[[object, object], None], *,
            wait_workers_s: float | None = None, saved: Callable[[], str] = lambda: "") -> Health:
    """Wait for every future of ``futures`` (future → the caller's tag) and call ``on_result(tag, value)``
    in this thread as each finishes, in the order they finish.  The first task that fails stops the
    command: a :class:`UserError` raised in the task is raised here as it is; any other error, a task
    whose workers died and a lost scheduler as :class:`ClusterAborted` naming the task.  Returns the
    :class:`Health` (its ``most_workers``)."""
    KilledWorker = killed_worker_type()
    live = dict(futures)
    lost: list[tuple[object, str]] = []
    health = Health(client, wait_workers_s=WAIT_WORKERS_S if wait_workers_s is None else wait_workers_s, saved=saved)
    try:
        while live or lost:
            done = wait_some(client, live) if live else time.sleep(POLL_S) or set()
            for f in done:
                tag = live.pop(f)
                if f.status == "finished":
                    try:
                        value = f.result(timeout=CONNECT_TIMEOUT_S)
                    except Exception as err:
                        lost.append((tag, f"{type(err).__name__}: {err}"))
                        continue
                    f.release()
                    on_result(tag, value)
                elif f.status == "error":
                    exc = f.exception(timeout=CONNECT_TIMEOUT_S)
                    if isinstance(exc, UserError):
                        raise exc
                    text = killed_text(exc) if isinstance(exc, KilledWorker) else f"{type(exc).__name__}: {exc}"
                    raise health._stop(f"{tag}: {text}")
                else:  # cancelled or lost: the scheduler went away, or forgot the task
                    lost.append((tag, f.status))
            now = time.time()
            if health.due(now) or lost:
                n = health.check(now)  # raises once the scheduler has been unreachable too long
                if lost and n is not None and client.status == "running":
                    raise health._stop(f"{lost[0][0]}: lost by the scheduler ({lost[0][1]})")
    finally:
        for f in live:
            with contextlib.suppress(Exception):
                f.cancel()
    return health


# --- Dask's logs and closing -------------------------------------------------------------------------


def route_dask_logs(path: Path) -> Path:
    """Send Dask's logging, uncaught exceptions of its threads and "Exception ignored" reports (an
    atexit hook of a cluster torn down by Ctrl-C) to the file ``path`` instead of stderr."""
    import distributed  # noqa: F401 - importing it installs Dask's own stderr handlers, replaced here

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handler = logging.FileHandler(path, encoding="utf-8", delay=True)
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s: %(message)s"))
    # Dask's configuration gives some of its sub-loggers handlers of their own (distributed.client, ...):
    # those lose theirs and pass their records up to the file.
    names = [n for n in list(logging.root.manager.loggerDict) if n.split(".")[0] in DASK_LOGGERS]
    for name in set(names) | set(DASK_LOGGERS):
        logger = logging.getLogger(name)
        for old in list(logger.handlers):
            logger.removeHandler(old)
        top = name in DASK_LOGGERS
        if top:
            logger.addHandler(handler)
        logger.propagate = not top
    log = logging.getLogger("distributed")

    def thread_hook(args):
        log.error("uncaught exception in thread %s", getattr(args.thread, "name", "?"),
                  exc_info=(args.exc_type, args.exc_value, args.exc_traceback))

    def unraisable_hook(unraisable):
        log.error("%s: %r", unraisable.err_msg or "Exception ignored in", unraisable.object,
                  exc_info=(unraisable.exc_type, unraisable.exc_value, unraisable.exc_traceback))

    threading.excepthook = thread_hook
    sys.unraisablehook = unraisable_hook
    return path


_closing: list[threading.Thread] = []


def _close(client, cluster) -> None:
    with contextlib.suppress(Exception):
        client.close(timeout=CLOSE_TIMEOUT_S)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=CLOSE_TIMEOUT_S)


def close_later(client, cluster=None) -> None:
    """Close ``client`` (and ``cluster``, a LocalCluster the command started) in the background: the
    command writes its outputs meanwhile, then calls :func:`wait_closed`."""
    closer = threading.Thread(target=_close, args=(client, cluster), name="brdfkit-dask-close", daemon=True)
    closer.start()
    _closing.append(closer)


def wait_closed(timeout: float = CLOSE_TIMEOUT_S * 2) -> None:
    """Wait (bounded) for the clients and clusters of earlier runs to finish closing."""
    deadline = time.monotonic() + timeout
    while _closing:
        _closing.pop().join(max(0.0, deadline - time.monotonic()))


def close_now() -> None:
    """After an interruption: finish closing the clusters (bounded), and drop distributed's own atexit
    hook, which would try again on a half-closed cluster at exit."""
    import atexit

    wait_closed()
    with contextlib.suppress(Exception):
        from distributed.deploy import spec as _spec

        atexit.unregister(_spec.close_clusters)


def _has_bokeh() -> bool:
    """Whether this process can serve Dask's dashboard pages (they need bokeh)."""
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None


def dashboard_link(client) -> str:
    """The dashboard's address when the scheduler serves one (its HTTP server runs without bokeh too,
    but the pages need bokeh), else ""."""
    try:
        services = client.scheduler_info().get("services", {})
        if "dashboard" not in services or not client.run_on_scheduler(_has_bokeh):
            return ""
    except Exception:
        return ""
    return str(client.dashboard_link)


def _worker():
    try:
        from distributed import get_worker

        return get_worker()
    except (ImportError, ValueError):  # not inside a Dask task
        return None


def worker_address() -> str:
    """The Dask worker's address, or ``local pid N`` outside a worker (a sweep's rows)."""
    w = _worker()
    return str(w.address) if w is not None else f"local pid {os.getpid()}"


def worker_name() -> str:
    """The Dask worker running this code (its name where it has one, and address), or ``this process``
    outside a worker: what ``references`` and the report say rendered and timed what."""
    w = _worker()
    if w is None:
        return "this process"
    name = str(w.name) if w.name is not None and str(w.name) != str(w.address) else ""
    return f"{name} ({w.address})" if name else str(w.address)
