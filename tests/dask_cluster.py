"""A real Dask cluster for tests: `dask scheduler` and `dask worker` processes on 127.0.0.1, each its own
process group (so a test can kill one), and a `brdfkit` command runner.  Shared by the sweep tests and the
tests of `references`/`report --scheduler` (tests/test_cluster.py)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DASK = str(Path(sys.executable).parent / "dask")
#: Every wait in these tests gives up after this long (seconds).
START_TIMEOUT_S = 90


def env(**extra) -> dict:
    e = dict(os.environ, BRDFKIT_PROGRESS="0", PYTHONUNBUFFERED="1")
    e.update({k: str(v) for k, v in extra.items()})
    return e


def brdfkit(*args, timeout: float = 300, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "brdfkit.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO, env=kw.pop("env", env()), **kw)


def kill_group(proc: subprocess.Popen, sig=signal.SIGKILL, timeout: float = 30) -> None:
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=timeout)


def wait_for(cond, timeout: float, what: str, interval: float = 0.02):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = cond()
        if v:
            return v
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


class Cluster:
    """A scheduler and workers, each its own process group, all on 127.0.0.1."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.scheduler: subprocess.Popen | None = None
        self.workers: list[subprocess.Popen] = []
        self.address = ""
        self._logs = []

    def _log(self, name: str):
        f = open(self.folder / f"{name}.log", "w")
        self._logs.append(f)
        return f

    def start_scheduler(self, **env_extra) -> str:
        sfile = self.folder / f"scheduler-{len(self._logs)}.json"
        self.scheduler = subprocess.Popen(
            [DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", str(sfile)],
            stdout=self._log("scheduler"), stderr=subprocess.STDOUT, start_new_session=True, env=env(**env_extra))
        wait_for(lambda: sfile.exists() and sfile.stat().st_size > 0, START_TIMEOUT_S, "the scheduler file")
        self.address = wait_for(lambda: _address(sfile), START_TIMEOUT_S, "the scheduler address")
        return self.address

    def start_worker(self, name: str, *, preload: str | None = None, **env_extra) -> subprocess.Popen:
        cmd = [DASK, "worker", self.address, "--nthreads", "1", "--nworkers", "1", "--host", "127.0.0.1",
               "--no-dashboard", "--name", name, "--death-timeout", "60"]
        if preload:
            cmd += ["--preload", preload]
        w = subprocess.Popen(cmd, stdout=self._log(f"worker-{name}"), stderr=subprocess.STDOUT,
                             start_new_session=True, env=env(**env_extra))
        self.workers.append(w)
        return w

    def wait_workers(self, n: int) -> None:
        from distributed import Client

        with Client(self.address, timeout=START_TIMEOUT_S, set_as_default=False) as c:
            c.wait_for_workers(n, timeout=START_TIMEOUT_S)

    def logs(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.read_text()[-3000:]}" for p in sorted(self.folder.glob("*.log")))

    def stop(self) -> None:
        for p in [*self.workers, self.scheduler]:
            if p is not None and p.poll() is None:
                kill_group(p, signal.SIGTERM, timeout=15)
        for p in [*self.workers, self.scheduler]:
            if p is not None and p.poll() is None:
                kill_group(p)
        for f in self._logs:
            f.close()


def _address(sfile: Path) -> str:
    try:
        return json.loads(sfile.read_text()).get("address", "")
    except ValueError:
        return ""


@contextmanager
def cluster(folder: Path, workers: int = 2, **worker_env):
    c = Cluster(folder)
    try:
        c.start_scheduler()
        for i in range(workers):
            c.start_worker(f"w{i}", **worker_env)
        c.wait_workers(workers)
        yield c
    finally:
        c.stop()
