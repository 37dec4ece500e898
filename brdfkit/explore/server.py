"""The explorer's web server: tornado (a dependency of dask.distributed), one process, local.

Routes: ``/`` the page; ``/static/...`` its script and style (the page draws on 2-D canvases itself:
no plotting library, nothing fetched from the internet); ``/api/schema`` the controls;
``/api/views?QUERY`` the views of a state (the page's own query, :mod:`.state`);
``/api/stand-ins?QUERY&of=N`` model N's fitted stand-ins.  Bad input in a
query is answered with status 400 and ``{"error": one line}``; the server keeps serving.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import functools
import heapq
import itertools
import json
import math
import signal
import socket
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import tornado.web

from ..errors import UserError
from . import state as X
from . import views as V

STATIC = Path(__file__).with_name("static")

#: Hosts that only this machine can reach; any other --host is announced with a warning.
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")


def _json(data) -> str:
    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None
        raise TypeError(f"cannot write {type(x).__name__} as JSON")

    return json.dumps(data, allow_nan=False, default=clean, separators=(",", ":"))


class _Base(tornado.web.RequestHandler):
    def set_default_headers(self):
        # The page needs nothing from anywhere else; say so to the browser too.
        self.set_header("Content-Security-Policy", "default-src 'self'; img-src 'self' data: blob:; "
                        "style-src 'self'; script-src 'self'")
        self.set_header("Cache-Control", "no-store")

    def send_json(self, data, status: int = 200):
        self.set_status(status)
        self.set_header("Content-Type", "application/json; charset=utf-8")
        self.finish(_json(data))


class Page(_Base):
    def get(self):
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.finish((STATIC / "index.html").read_bytes())


class Schema(_Base):
    _cached: str | None = None

    def get(self):
        if Schema._cached is None:
            Schema._cached = _json(X.schema())
        self.set_header("Content-Type", "application/json; charset=utf-8")
        self.finish(Schema._cached)


#: Processes that compute views: two, one per core of the machine this targets, so that a slow view
#: (the albedo quadrature, the lit sphere) neither holds up the quick ones behind it nor shares a GIL
#: with them; the server's own thread only moves bytes.
COMPUTE_PROCESSES = 2

_POOL: concurrent.futures.ProcessPoolExecutor | None = None


def _worker_init() -> None:
    # Ctrl-C is the server's to handle (one line); a worker just ends with it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def pool() -> concurrent.futures.ProcessPoolExecutor:
    """The worker processes (started once, on first use; spawned, so no thread state is inherited)."""
    global _POOL
    if _POOL is None:
        import multiprocessing

        _POOL = concurrent.futures.ProcessPoolExecutor(max_workers=COMPUTE_PROCESSES, initializer=_worker_init,
                                                       mp_context=multiprocessing.get_context("spawn"))
        import atexit

        atexit.register(close_pool)  # before the interpreter tears its modules down under the pool's threads
    return _POOL


def close_pool() -> None:
    """Stop the worker processes (at exit, or when a caller is done with the explorer)."""
    global _POOL
    if _POOL is not None:
        _POOL.shutdown(wait=True, cancel_futures=True)
        _POOL = None


#: How long the server gathers requests before it hands the first to an idle worker: the page asks for
#: the views of a change at once, one request each, and they arrive within a millisecond or two in no
#: set order; gathered, they go to the workers in :data:`brdfkit.explore.state.VIEWS` order (the
#: numpy views before the lit sphere), so a quick view never waits behind a slow one of the same change.
GATHER_S = 0.002


class Jobs:
    """The work for the worker processes, at most :data:`COMPUTE_PROCESSES` at a time, the lowest
    priority number first (then first come, first served).  One per server, used from its event loop."""

    def __init__(self):
        self._heap: list = []
        self._order = itertools.count()
        self._busy = 0
        self._scheduled = False

    def run(self, priority: int, function, *args) -> asyncio.Future:
        """``function(*args)`` in a worker, once it is this job's turn."""
        loop = asyncio.get_running_loop()
        future = loop.create_future()
        heapq.heappush(self._heap, (priority, next(self._order), function, args, future))
        if not self._scheduled and self._busy < COMPUTE_PROCESSES:
            self._scheduled = True
            loop.call_later(GATHER_S if self._busy == 0 else 0.0, self._dispatch)
        return future

    def _dispatch(self) -> None:
        self._scheduled = False
        while self._heap and self._busy < COMPUTE_PROCESSES:
            _, _, function, args, future = heapq.heappop(self._heap)
            self._busy += 1
            job = asyncio.wrap_future(pool().submit(function, *args))
            job.add_done_callback(lambda job, future=future: self._done(job, future))

    def _done(self, job: asyncio.Future, future: asyncio.Future) -> None:
        self._busy -= 1
        if not future.cancelled():
            if job.exception() is not None:
                future.set_exception(job.exception())
            else:
                future.set_result(job.result())
        self._dispatch()


def view_priority(query: str) -> int:
    """A ``/api/views`` request's place in the queue: that of the first view it asks for in
    :data:`brdfkit.explore.state.VIEWS` (all views, or a bad name: after them; the worker checks)."""
    from urllib.parse import parse_qsl

    names = [n for k, v in parse_qsl(query, keep_blank_values=True) if k == "views" for n in v.split(",")]
    return min((X.VIEWS.index(n) if n in X.VIEWS else len(X.VIEWS) for n in names), default=len(X.VIEWS))


def warm_up() -> None:
    """Start the workers and compute one page in each, so the first change a user makes is warm."""
    jobs = [pool().submit(answer_or_error, "") for _ in range(COMPUTE_PROCESSES)]
    for job in jobs:
        job.result()


def answer_or_error(query: str) -> tuple[int, str, float, float]:
    """A worker's reply to ``/api/views?query``: (200, the JSON answer) or (400, ``{"error": one line}``),
    then the seconds it took to make, wall clock and this process's CPU (the page's timing breakdown)."""
    wall, cpu = time.perf_counter(), time.process_time()
    try:
        status, body = 200, answer(query)
    except UserError as err:
        status, body = 400, _json({"error": str(err)})
    return status, body, time.perf_counter() - wall, time.process_time() - cpu


def server_timing(total_s: float, compute_s: float, cpu_s: float) -> str:
    """The ``Server-Timing`` header of a views answer (ms): ``wait`` from its arrival to a worker's
    start on it and back (the queue, the hand-over), ``compute`` the worker's wall clock, ``cpu`` its CPU."""
    return (f"wait;dur={1e3 * max(total_s - compute_s, 0.0):.2f}, compute;dur={1e3 * compute_s:.2f}, "
            f"cpu;dur={1e3 * cpu_s:.2f}")


class Views(_Base):
    async def get(self):
        query = self.request.query
        arrived = time.perf_counter()
        status, body, compute_s, cpu_s = await self.application.settings["jobs"].run(
            view_priority(query), answer_or_error, query)
        self.set_status(status)
        self.set_header("Content-Type", "application/json; charset=utf-8")
        self.set_header("Server-Timing", server_timing(time.perf_counter() - arrived, compute_s, cpu_s))
        self.finish(body)


def stand_in_plan(query: str) -> tuple[int, object]:
    """A worker's plan for ``/api/stand-ins?QUERY&of=N``: (200, (the model's full spec text, the
    stand-ins' names)) or (400, ``{"error": one line}``)."""
    from urllib.parse import parse_qsl, urlencode

    pairs = parse_qsl(query, keep_blank_values=True)
    of = [v for k, v in pairs if k == "of"]
    try:
        if len(of) != 1:
            raise UserError("of: expected one model number (of=1 for the first model)")
        state = X.parse_query(urlencode([(k, v) for k, v in pairs if k != "of"], safe=":,="))
        model, names = X.stand_in_plan(state, of[0])
    except UserError as err:
        return 400, _json({"error": str(err)})
    from ..plot.spec import spec_text

    return 200, (spec_text(model, only_changed=False), names)


def stand_in_or_error(spec: str, name: str) -> tuple[int, object]:
    """(200, :func:`brdfkit.explore.state.stand_in` of the model ``spec``) or (400, its error line)."""
    from ..plot.spec import parse_spec

    try:
        return 200, X.stand_in(parse_spec(spec, where="model"), name)
    except UserError as err:
        return 400, f"stand-in {name}: {err}"


#: The stand-ins' fits (~0.2–1 s each) queue behind every view, so views keep their latency meanwhile.
STAND_IN_PRIORITY = 100


class StandIns(_Base):
    """``/api/stand-ins?QUERY&of=N``: model N's fitted stand-ins (``brdfkit.fit``, BRDF space), one
    fit a job, so the two workers fit two at a time."""

    async def get(self):
        jobs = self.application.settings["jobs"]
        status, plan = await jobs.run(STAND_IN_PRIORITY, stand_in_plan, self.request.query)
        if status != 200:
            self.set_status(status)
            self.set_header("Content-Type", "application/json; charset=utf-8")
            self.finish(plan)
            return
        spec, names = plan
        done = await asyncio.gather(*(jobs.run(STAND_IN_PRIORITY, stand_in_or_error, spec, n) for n in names))
        errors = [body for status, body in done if status != 200]
        if errors:
            self.send_json({"error": errors[0]}, 400)
            return
        self.send_json({"truth": spec, "stand_ins": [body for _, body in done]})


def answer(query: str) -> str:
    """The JSON answer to ``/api/views?query``: the canonical state, the views asked for, the exports."""
    from urllib.parse import unquote_plus

    # The page asks for each view of a change alone (views=NAME): the rest of the query, the same for
    # all of them, is parsed and answered once per worker (_common).
    parts = query.split("&")
    views = [p for p in parts if p.startswith("views=")]
    state = None
    if len(views) == 1:
        state, common = _common("&".join(p for p in parts if not p.startswith("views=")))
        state = None if state.views else replace(state, views=X.parse_views(unquote_plus(views[0][len("views="):])))
    if state is None:  # no views= or more than one (the full parse names the mistake)
        state = X.parse_query(query)
        common = _common_of(state)
    return '{"views":' + _json(V.compute(state, state.views or None)) + "," + common[1:]


#: Parsed states and their common answers kept per worker (one per state the page showed lately).
COMMON_CACHE = 32


@functools.lru_cache(maxsize=COMMON_CACHE)
def _common(query: str) -> tuple[X.State, str]:
    state = X.parse_query(query)
    return state, _common_of(state)


def _common_of(state: X.State) -> str:
    """What every views answer of ``state`` carries, as JSON: the canonical query, the models and the
    settings as the page holds them, the legend, the exports."""
    return _json({
        "query": state.query(),
        "models": [X.model_state(m) for m in state.models],
        "settings": {k: getattr(state, k) for k in ("view", "light", "light_phi", "phi_d", "radius",
                                                    "exposure", "channel", "cos")},
        "legend": V.legend(state),
        "plot_command": X.plot_command(state),
        "materials": X.material_snippet(state),
    })


class NotFound(_Base):
    def prepare(self):
        self.set_status(404)
        self.finish("not found")


def make_app() -> tornado.web.Application:
    return tornado.web.Application([
        (r"/", Page),
        (r"/api/schema", Schema),
        (r"/api/views", Views),
        (r"/api/stand-ins", StandIns),
        (r"/static/(.*)", tornado.web.StaticFileHandler, {"path": str(STATIC)}),
    ], default_handler_class=NotFound, compress_response=False, log_function=_log, jobs=Jobs())


def _log(handler: tornado.web.RequestHandler) -> None:
    """Only what went wrong on the server (a 400 is the user's mistake, shown on the page)."""
    if handler.get_status() >= 500:
        print(f"brdfkit explore: {handler.get_status()} {handler.request.method} {handler.request.uri}", file=sys.stderr)


def bind(host: str, port: int) -> list[socket.socket]:
    """Listening sockets on ``host``:``port`` (0: a free port); a UserError naming --host/--port when
    the address cannot be used."""
    from tornado.netutil import bind_sockets

    try:
        return bind_sockets(port, address=host)
    except socket.gaierror:
        raise UserError(f"--host: {host!r} is not an address or a host name this machine knows") from None
    except OSError as err:
        raise UserError(f"--port: cannot listen on {host}:{port} ({err.strerror or err}); "
                        "give another port, or 0 for any free one") from None


class Explorer:
    """The server in a thread of its own (tests and the benchmark); ``url`` once started.

    Its worker processes are spawned, so a script that starts one needs Python's usual
    ``if __name__ == "__main__":`` guard around it (multiprocessing's rule for spawned workers)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0):
        self.sockets = bind(host, port)
        self.port = self.sockets[0].getsockname()[1]
        self.url = f"http://{'[%s]' % host if ':' in host else host}:{self.port}/"
        self._loop: asyncio.AbstractEventLoop | None = None
        self._started = threading.Event()
        self._thread = threading.Thread(target=self._run, name="brdfkit-explore", daemon=True)

    def _run(self):
        from tornado.httpserver import HTTPServer

        self._loop = asyncio.new_event_loop()
        asyncio.set_event_loop(self._loop)
        server = HTTPServer(make_app())
        server.add_sockets(self.sockets)
        self._started.set()
        self._loop.run_forever()
        server.stop()
        self._loop.close()

    def start(self) -> "Explorer":
        warm_up()
        self._thread.start()
        self._started.wait()
        return self

    def stop(self) -> None:
        if self._loop is not None:
            self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=10)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


def serve(sockets: list[socket.socket]) -> None:
    """Serve on ``sockets`` in this thread until interrupted (Ctrl-C raises KeyboardInterrupt here)."""
    from tornado.httpserver import HTTPServer

    async def main():
        server = HTTPServer(make_app())
        server.add_sockets(sockets)
        await asyncio.Event().wait()

    asyncio.run(main())
