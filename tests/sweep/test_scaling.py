"""The N-machine model of `brdfkit bench sweep`: list scheduling with dependencies and overheads."""

from __future__ import annotations

import json

import pytest

from _sweep_helpers import brdfkit
from brdfkit.sweep.scaling import Measured, Task, estimate, makespan


def tasks(n_points=8, ref_s=2.0, point_s=1.0):
    refs = [Task("r0", ref_s), Task("r1", ref_s)]
    return refs + [Task(f"p{i}", point_s, ("r0", "r1")) for i in range(n_points)]


def test_one_worker_runs_everything_back_to_back():
    assert makespan(tasks(), 1, 0.01) == pytest.approx(2 * 2.0 + 8 * 1.0 + 10 * 0.01)


def test_many_workers_reach_the_critical_path_and_no_further():
    # Points wait for both references (2 s, in parallel on 2 of the workers), then run side by side.
    assert makespan(tasks(), 100, 0.0) == pytest.approx(3.0)
    assert makespan(tasks(), 4, 0.0) == pytest.approx(2.0 + 2 * 1.0)


def test_scheduler_overhead_bounds_the_dispatch_rate():
    many = [Task(f"t{i}", 0.001) for i in range(1000)]
    # 1000 tasks dispatched at most one per 10 ms: ~10 s however many workers there are.
    assert makespan(many, 1000, 0.01) == pytest.approx(10.0, rel=0.01)


def test_transfer_time_counts_only_across_machines():
    t = tasks(n_points=1)
    t[-1].dep_bytes = 125e6  # one second per reference at 1 Gbit/s
    one = makespan(t, 2, 0.0, machines=1)
    two = makespan(t, 2, 0.0, machines=2)
    assert two - one == pytest.approx(2 * 0.5)  # two references, each remote with probability 1/2


def test_estimate_reports_speedup_against_one_machine():
    rows = estimate(Measured(tasks(), t_fixed=3.0, overhead=0.0), [1, 2, 4])
    assert rows[0]["speedup"] == 1.0 and rows[0]["seconds"] == pytest.approx(15.0)
    assert [r["seconds"] for r in rows] == sorted((r["seconds"] for r in rows), reverse=True)


@pytest.mark.slow
def test_bench_sweep_runs_both_and_prints_the_ratio(capsys):
    """One run (JSON); the text printer is then fed the same measurements, so both outputs are checked
    without timing both sides twice."""
    from brdfkit.bench.sweep import _print

    res = brdfkit("bench", "sweep", "--size", "16", "--spp", "4", "--repeat", "1", "--json", timeout=600)
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["median_s"]["dask"] > 0 and data["median_s"]["plain"] > 0
    assert data["measured"]["dask"]["tasks"] == 16 + 8
    rows = data["scaling"]["25"]
    assert rows[0]["machines"] == 1 and rows[-1]["seconds"] < rows[0]["seconds"]

    def measured(d):
        notes = {k: v for k, v in d.items() if k not in ("t_fixed", "overhead")}
        return Measured(tasks=[], t_fixed=d["t_fixed"], overhead=d["overhead"],
                        workers_per_machine=d.get("workers", 1), notes=notes)

    _print({**data, "measured": {k: measured(v) for k, v in data["measured"].items()}})
    text = capsys.readouterr().out
    assert f"ratio dask / plain: {data['ratio_dask_over_plain']:.3f}" in text
    assert "scaling estimate" in text and "N=32" in text
