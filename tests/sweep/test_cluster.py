"""`brdfkit sweep --scheduler` on a real cluster: `dask scheduler` and two `dask worker` processes on
127.0.0.1, killed and broken the ways machines fail."""

from __future__ import annotations

import glob
import itertools
import os
import time
from pathlib import Path

import pandas as pd
import pytest

from _sweep_helpers import (LONG_POINTS, brdfkit, cluster, kill_group, long_spec, point_files, runs, spec_text,
                            start_sweep, wait_for)

pytestmark = pytest.mark.slow

#: Debian 12's libLLVM: Dr.Jit 1.5 aborts the process on it (what brdfkit's backend probe avoids).
LLVM15 = sorted(glob.glob("/usr/lib/x86_64-linux-gnu/libLLVM-15.so*"))
PRELOAD = Path(__file__).with_name("llvm15_preload.py")
#: A sweep on a broken cluster must end by itself within this long (seconds).
BOUNDED_S = 120


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """A scheduler and two healthy workers (w0, w1), started once for the tests that leave its scheduler up:
    two workers share a sweep, a sweep resumes on it after its first cluster's scheduler was killed, one broken
    worker joins them and is retired, and (last) w0 is killed mid-sweep.
    Each test asks for it through :func:`_two_healthy`, which replaces a worker an earlier test killed."""
    with cluster(tmp_path_factory.mktemp("cluster")) as c:
        yield c


_REPLACEMENTS = itertools.count()


def _two_healthy(c):
    """``c`` with two live healthy workers in ``c.workers[:2]``: a dead one (killed by an earlier test) is
    replaced and waited for.  Tests that add a worker stop it before they end."""
    alive = [w for w in c.workers if w.poll() is None]
    while len(alive) < 2:
        alive.append(c.start_worker(f"replacement-{next(_REPLACEMENTS)}"))  # worker names must be unique
    c.workers[:] = alive
    c.wait_workers(2)
    return c


def test_two_workers_share_the_sweep(tmp_path, pair):
    spec = tmp_path / "t.toml"
    spec.write_text(spec_text(exponents=(5, 10, 50, 100), roughness=(0.2, 0.5)))
    c = _two_healthy(pair)
    res = brdfkit("sweep", spec, "--out", tmp_path / "out", "--scheduler", c.address, timeout=BOUNDED_S)
    assert res.returncode == 0, res.stderr + c.logs()
    df = pd.read_parquet(tmp_path / "out" / "results.parquet")
    assert len(df) == 8
    r = runs(tmp_path / "out")[0]
    assert r["mode"] == "dask-scheduler" and r["scheduler"] == c.address and r["workers"] == 2
    # Both workers computed points (4 references are ready at once, so both start at once).
    assert df["worker"].nunique() == 2, df["worker"].tolist()


def test_a_killed_scheduler_stops_the_sweep_with_a_clear_error_and_a_rerun_resumes(tmp_path, pair):
    spec = long_spec(tmp_path)
    out = tmp_path / "out"
    with cluster(tmp_path / "cluster-1") as c:
        proc = start_sweep(spec, "--out", out, "--scheduler", c.address)
        try:
            wait_for(lambda: len(point_files(out)) >= 3 or proc.poll() is not None, BOUNDED_S, "3 points")
            kill_group(c.scheduler)
            t0 = time.monotonic()
            _, stderr = proc.communicate(timeout=BOUNDED_S)
            took = time.monotonic() - t0
        finally:
            kill_group(proc)
    assert proc.returncode == 1, stderr
    assert f"lost the Dask scheduler {c.address}" in stderr and "run the same command again" in stderr
    # brdfkit's lines only: Dask's own tracebacks and logging go to the results folder's dask.log.
    assert "Traceback" not in stderr and "distributed." not in stderr, stderr
    assert f"Dask's log: {out / 'dask.log'}" in stderr and (out / "dask.log").is_file()
    assert took < 60
    first = point_files(out)
    assert 3 <= len(first) < LONG_POINTS
    c2 = _two_healthy(pair)  # the rerun: on another cluster, the shared one
    res = brdfkit("sweep", spec, "--out", out, "--scheduler", c2.address, timeout=BOUNDED_S * 2)
    assert res.returncode == 0, res.stderr + c2.logs()
    r = runs(out)[-1]
    assert r["points_done_before"] == len(first) and r["points_computed"] == LONG_POINTS - len(first)
    final = point_files(out)
    assert {k: final[k] for k in first} == first
    assert len(pd.read_parquet(out / "results.parquet")) == LONG_POINTS


def test_a_worker_that_cannot_set_up_mitsuba_is_retired_and_the_others_finish(tmp_path, pair):
    spec = tmp_path / "t.toml"
    spec.write_text(spec_text())
    c = _two_healthy(pair)
    broken = c.start_worker("broken", BRDFKIT_VARIANT="nonsense_rgb")
    try:
        c.wait_workers(3)
        res = brdfkit("sweep", spec, "--out", tmp_path / "out", "--scheduler", c.address, timeout=BOUNDED_S)
        assert res.returncode == 0, res.stderr + c.logs()
    finally:
        kill_group(broken)  # retired already; the shared cluster goes on with its two healthy workers
        c.workers.remove(broken)
    r = runs(tmp_path / "out")[0]
    assert len(r["retired_workers"]) == 1
    why = r["retired_workers"][0]["why"]
    assert "cannot set up Mitsuba" in why and "BRDFKIT_VARIANT=nonsense_rgb: not a Mitsuba variant" in why
    assert "retiring worker tcp://127.0.0.1:" in res.stderr
    assert len(pd.read_parquet(tmp_path / "out" / "results.parquet")) == 4


def test_a_worker_killed_mid_sweep_loses_no_point(tmp_path, pair):
    # 4× long_spec's reference samples: with warm kernels long_spec's sweep took 1.2 s in one run, so its
    # progress bar (drawn after PROGRESS_DELAY_S) never showed, and the kill came near the end
    from _sweep_helpers import LONG_EXPONENTS, LONG_ROUGHNESS

    spec = tmp_path / "t.toml"
    spec.write_text(spec_text(size=32, exponents=LONG_EXPONENTS, roughness=LONG_ROUGHNESS, ref_spp=1024, local_spp=4))
    out = tmp_path / "out"
    c = _two_healthy(pair)
    proc = start_sweep(spec, "--out", out, "--scheduler", c.address, "--progress")
    try:
        wait_for(lambda: len(point_files(out)) >= 2 or proc.poll() is not None, BOUNDED_S, "2 points")
        kill_group(c.workers[0])  # the machine is gone: nanny and worker
        stdout, stderr = proc.communicate(timeout=BOUNDED_S * 2)
    finally:
        kill_group(proc)
    assert proc.returncode == 0, stderr + c.logs()
    assert "sweep t:" in stderr and "point" in stderr  # the progress bar (asked for: stderr is no terminal)
    assert "Traceback" not in stderr and "distributed." not in stderr, stderr  # Dask's own lines: out/dask.log
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == LONG_POINTS and df["key"].is_unique
    assert runs(out)[0]["points_computed"] == LONG_POINTS


def test_a_cluster_of_broken_workers_fails_fast_with_their_reason(tmp_path):
    spec = tmp_path / "t.toml"
    spec.write_text(spec_text())
    with cluster(tmp_path / "cluster", workers=2, BRDFKIT_VARIANT="nonsense_rgb") as c:
        t0 = time.monotonic()
        res = brdfkit("sweep", spec, "--out", tmp_path / "out", "--scheduler", c.address, timeout=BOUNDED_S)
        took = time.monotonic() - t0
    assert res.returncode == 1
    assert "no worker can render" in res.stderr and "BRDFKIT_VARIANT=nonsense_rgb" in res.stderr
    assert "0 of 4 points are saved" in res.stderr
    assert took < 60


@pytest.mark.skipif(not LLVM15, reason="Debian's libLLVM-15 is not installed: this test makes workers load it")
def test_workers_that_crash_in_llvm_15_end_the_sweep_instead_of_hanging_it(tmp_path):
    """The crash a plain multiprocessing pool hangs on: a worker that loads LLVM 15 aborts in its first kernel."""
    spec = tmp_path / "t.toml"
    spec.write_text(spec_text())
    c_dir = tmp_path / "cluster"
    from _sweep_helpers import Cluster

    c = Cluster(c_dir)
    try:
        c.start_scheduler(DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="1")
        for i in range(2):
            c.start_worker(f"w{i}", preload=str(PRELOAD), BRDFKIT_TEST_LLVM=LLVM15[0])
        c.wait_workers(2)
        t0 = time.monotonic()
        res = brdfkit("sweep", spec, "--out", tmp_path / "out", "--scheduler", c.address, timeout=BOUNDED_S * 2)
        took = time.monotonic() - t0
    finally:
        c.stop()
    assert res.returncode == 1, res.stderr
    assert "workers keep dying" in res.stderr and "KilledWorker" not in res.stderr.splitlines()[-1], res.stderr
    assert took < BOUNDED_S * 2
    assert (tmp_path / "out" / "runs.jsonl").exists()


def test_ctrl_c_of_a_sweep_ends_on_one_line(tmp_path):
    """Ctrl-C (SIGINT to the terminal's process group: the sweep and its LocalCluster's processes)."""
    import signal

    spec = long_spec(tmp_path)
    out = tmp_path / "out"
    proc = start_sweep(spec, "--out", out, "--processes", "1")
    try:
        wait_for(lambda: len(point_files(out)) >= 1 or proc.poll() is not None, BOUNDED_S, "1 point")
        os.killpg(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=BOUNDED_S)
    finally:
        kill_group(proc)
    assert proc.returncode == 130, stderr
    assert stderr.strip().splitlines()[-1] == "brdfkit sweep: interrupted", stderr
    assert "Traceback" not in stderr and "Exception ignored" not in stderr and "distributed." not in stderr, stderr
    assert not list(out.rglob(".*.lock")), "no lock file left"
