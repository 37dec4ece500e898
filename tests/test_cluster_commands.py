"""`brdfkit references --scheduler` and `brdfkit report --scheduler` (brdfkit/cluster.py, render/dispatch.py,
report/dispatch.py): the scheduler address checked up front, and on a real `dask scheduler` + `dask worker`
pair on 127.0.0.1 the same numbers as in one process."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pandas as pd
import pytest
from dask_cluster import Cluster, brdfkit, cluster

from brdfkit.cli import main
from brdfkit.errors import UserError

#: A scene's commands on the cluster must end within this long (seconds, on a busy 2-core machine).
BOUNDED_S = 600


@pytest.mark.parametrize("address, why", [
    ("http://127.0.0.1:8786", "unknown address scheme 'http'"),
    ("127.0.0.1", "missing port"),
    ("tcp://127.0.0.1:99999", "port '99999' is not in 1-65535"),
    ("tcp://a:b:c", "port 'c' is not in 1-65535"),
])
def test_a_malformed_scheduler_address_is_one_line_naming_it(address, why):
    from brdfkit.cluster import check_address

    with pytest.raises(UserError) as err:
        check_address(address)
    text = str(err.value)
    assert text.startswith(f"--scheduler '{address}': expected a Dask scheduler address such as tcp://")
    assert why in text and "\n" not in text


def test_a_scheduler_address_without_scheme_is_tcp():
    from brdfkit.cluster import check_address

    assert check_address("127.0.0.1:8786") == "tcp://127.0.0.1:8786"


@pytest.mark.slow  # the whole command line in this process: brdfkit's and Dask's imports
def test_references_with_a_malformed_address_exit_2_before_anything_is_written(tmp_path, capsys):
    store = tmp_path / "store"
    code = main(["references", "white-furnace", "--store", str(store), "--scheduler", "http://127.0.0.1:1"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("brdfkit references: error: --scheduler 'http://127.0.0.1:1': expected a Dask scheduler")
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not store.exists()


def test_references_check_with_a_scheduler_is_refused(tmp_path, capsys):
    code = main(["references", "white-furnace", "--check", "--scheduler", "tcp://127.0.0.1:8786"])
    err = capsys.readouterr().err
    assert code == 2 and "--check and --scheduler: choose one" in err and err.count("\n") == 1


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow  # the whole command line in this process: brdfkit's and Dask's imports
def test_report_with_an_unreachable_scheduler_exit_2_before_anything_renders(tmp_path, capsys, monkeypatch):
    from brdfkit import cluster as C

    monkeypatch.setattr(C, "CONNECT_TIMEOUT_S", 1.0)
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    out = tmp_path / "report"
    code = main(["report", "--scenes", "white-furnace", "--quick", "-o", str(out), "--scheduler", address])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith(f"brdfkit report: error: --scheduler {address}: cannot connect within 1 s"), err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (out / "index.html").exists() and not (out / "metrics.csv").exists()


# --- on a real cluster ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """A `dask scheduler` and one `dask worker` (named w0, one thread) on 127.0.0.1: their address."""
    with cluster(tmp_path_factory.mktemp("cluster"), workers=1) as c:
        yield c


def _sidecars(store: Path) -> dict[str, dict]:
    return {p.name: json.loads(p.read_text()) for p in sorted(store.glob("*.json"))}


@pytest.mark.slow
def test_references_on_the_cluster_are_the_images_of_one_process(tmp_path, scheduler, monkeypatch):
    here, there = tmp_path / "here", tmp_path / "there"
    # One process: this one (the runs on the cluster below are the command in processes of their own).
    monkeypatch.setenv("BRDFKIT_PROGRESS", "0")
    assert main(["references", "white-furnace", "--store", str(here)]) == 0
    res = brdfkit("references", "white-furnace", "--store", there, "--scheduler", scheduler.address,
                  timeout=BOUNDED_S)
    assert res.returncode == 0, res.stderr + scheduler.logs()
    assert "Traceback" not in res.stderr and "distributed." not in res.stderr, res.stderr
    # Every reference rendered on the worker (the store was empty), none by the client.
    lines = [line for line in res.stdout.splitlines() if ".json: " in line and " s render" in line]
    assert len(lines) == 3 and all(" on w0 (tcp://127.0.0.1:" in line for line in lines), res.stdout
    a, b = _sidecars(here), _sidecars(there)
    assert sorted(a) == sorted(b) and len(a) == 3  # two full-transport seeds and the direct-light reference
    for name in a:  # bit-identical files (the one EXR holds the mean and its variance layer): the seeds are equal
        assert "image" in a[name]["files"], a[name]["files"]
        for part in a[name]["files"]:
            assert a[name]["files"][part]["sha256"] == b[name]["files"][part]["sha256"], (name, part)
    # A second run on the cluster finds them all stored and renders nothing.
    res = brdfkit("references", "white-furnace", "--store", there, "--scheduler", scheduler.address,
                  timeout=BOUNDED_S)
    assert res.returncode == 0 and " on w0 " not in res.stdout, res.stdout + res.stderr
    assert _sidecars(there) == b


#: Columns that hold times, their spread and count (seconds_low, seconds_high, timings), or a choice made by
#: time (cost.cheapest: the fastest method to reach a target): they differ between any two runs, in one
#: process or not.
def _timing(column: str) -> bool:
    return column.endswith("seconds") or column.startswith(("cheapest_", "seconds_")) or column == "timings"


@pytest.mark.slow
def test_report_on_the_cluster_has_the_numbers_of_one_process(tmp_path, scheduler, monkeypatch):
    common = ["--scenes", "white-furnace,npr-gooch", "--quick", "--reference-spp", "64", "--no-progress"]
    # One process: this one (the run on the cluster below is the command in a process of its own).
    monkeypatch.setenv("BRDFKIT_PROGRESS", "0")
    assert main(["report", *common, "-o", str(tmp_path / "here"), "--store", str(tmp_path / "store-here")]) == 0
    res = brdfkit("report", *common, "-o", tmp_path / "there", "--store", tmp_path / "store-there",
                  "--scheduler", scheduler.address, timeout=BOUNDED_S)
    assert res.returncode == 0, res.stderr + scheduler.logs()
    assert "Traceback" not in res.stderr and "distributed." not in res.stderr, res.stderr
    # The references were missing: rendered on the worker, stored by the client; each scene ran on the worker.
    assert res.stdout.count("reference white-furnace seed ") == 2 and len(list((tmp_path / "store-there").glob("*.json"))) == 2
    assert "white-furnace on w0 (tcp://127.0.0.1:" in res.stdout and "npr-gooch on w0 (tcp://" in res.stdout
    for name in ("metrics.csv", "objects.csv", "summary.csv"):
        a, b = pd.read_csv(tmp_path / "here" / name), pd.read_csv(tmp_path / "there" / name)
        assert list(a.columns) == list(b.columns) and len(a) == len(b) > 0, name
        numbers = [c for c in a.columns if not _timing(c)]
        pd.testing.assert_frame_equal(a[numbers], b[numbers], check_exact=True, obj=name)
    metrics = pd.read_csv(tmp_path / "there" / "metrics.csv")
    assert metrics["flip_ldr"].notna().sum() >= 8 and metrics["verdict"].notna().any()
    page = (tmp_path / "there" / "report.md").read_text()
    assert "timed on" in page and f"Dask scheduler {scheduler.address}" in page and "white-furnace: w0 (" in page
    assert "timed on" not in (tmp_path / "here" / "report.md").read_text()


@pytest.mark.slow
def test_references_on_a_scheduler_without_workers_stop_within_the_bounded_wait(tmp_path, capsys, monkeypatch):
    from brdfkit import cluster as C

    monkeypatch.setattr(C, "WAIT_WORKERS_S", 3.0)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))  # Dask's log: brdfkit's cache folder
    c = Cluster(tmp_path / "cluster")
    try:
        c.start_scheduler()  # and no worker
        code = main(["references", "white-furnace", "--store", str(tmp_path / "store"), "--scheduler", c.address])
    finally:
        c.stop()
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith(f"brdfkit references: stopped: no worker connected to {c.address} for 3 s; "
                          "0 of 3 references are stored; run the same command again"), err
    assert f"(Dask's log: {tmp_path / 'cache' / 'brdfkit' / 'dask-references.log'})" in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not list((tmp_path / "store").glob("*.json"))
