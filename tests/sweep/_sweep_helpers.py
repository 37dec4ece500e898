"""Shared by the sweep tests: tiny sweep files, a `brdfkit sweep` runner, and a real Dask cluster
(`dask scheduler` + `dask worker` processes on 127.0.0.1) that the tests can kill."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from terminal import default_sigint

REPO = Path(__file__).resolve().parents[2]
DASK = str(Path(sys.executable).parent / "dask")
#: Every wait in these tests gives up after this long (seconds).
START_TIMEOUT_S = 90


def spec_text(*, size: int = 24, exponents=(10, 100), roughness=(0.2, 0.5), ref_spp: int = 16, local_spp: int = 2,
              extra: str = "") -> str:
    """Blinn-Phong exponent × GGX roughness on sphere-point, tiny images."""
    return f"""name = "t"
scenes = ["sphere-point"]
[scene]
"camera.width" = {size}
"camera.height" = {size}
[model]
model = "blinn-phong"
kd = 0.2
ks = 0.8
exponent = 30
[reference_model]
model = "ggx"
kd = 0.2
roughness = 0.3
fresnel = {{ type = "one" }}
[local]
spp = {local_spp}
[reference]
spp = {ref_spp}
max_depth = 2
[compare]
metrics = ["flip_ldr", "ssim", "relmse"]
[grid]
"model.exponent" = {list(exponents)}
"reference_model.roughness" = {list(roughness)}
{extra}
"""


def env(**extra) -> dict:
    e = dict(os.environ, BRDFKIT_PROGRESS="0", PYTHONUNBUFFERED="1")
    e.update({k: str(v) for k, v in extra.items()})
    return e


def brdfkit(*args, timeout: float = 300, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "brdfkit.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO, env=kw.pop("env", env()), **kw)


def start_sweep(*args, **kw) -> subprocess.Popen:
    """`brdfkit sweep ...` in its own process group (so the test can kill it with its LocalCluster)."""
    return subprocess.Popen([sys.executable, "-m", "brdfkit.cli", "sweep", *map(str, args)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=default_sigint, env=kw.pop("env", env()), **kw)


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


def point_files(out: Path) -> dict[str, bytes]:
    d = Path(out) / "points"
    return {p.name: p.read_bytes() for p in d.glob("*.json") if not p.name.startswith(".")} if d.is_dir() else {}


def runs(out: Path) -> list[dict]:
    return [json.loads(line) for line in (Path(out) / "runs.jsonl").read_text().splitlines()]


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
