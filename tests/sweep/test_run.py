"""`brdfkit sweep` on a LocalCluster: the table, resume, Dask = serial, the outputs, the CLI's errors."""

from __future__ import annotations

import math
import shutil
import signal

import pandas as pd
import pytest

from _sweep_helpers import (LONG_POINTS, brdfkit, kill_group, long_spec, point_files, runs, spec_text, start_sweep,
                            wait_for)

from brdfkit.cli import main

METRICS = ("flip_ldr", "ssim", "relmse")


@pytest.fixture(scope="module")
def done_sweep(tmp_path_factory):
    """A 4-point sweep run once on the default LocalCluster, then again (nothing left to do)."""
    folder = tmp_path_factory.mktemp("sweep")
    spec = folder / "t.toml"
    spec.write_text(spec_text())
    out = folder / "out"
    first = brdfkit("sweep", spec, "--out", out)
    second = brdfkit("sweep", spec, "--out", out)
    return spec, out, first, second


@pytest.mark.slow
def test_local_cluster_sweep_writes_one_row_per_point_with_metrics_floors_and_times(done_sweep):
    spec, out, first, _ = done_sweep
    assert first.returncode == 0, first.stderr
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == 4 and df["key"].is_unique
    assert sorted(zip(df["model.exponent"], df["reference_model.roughness"])) == [
        (10.0, 0.2), (10.0, 0.5), (100.0, 0.2), (100.0, 0.5)]
    for m in METRICS:
        assert df[m].map(math.isfinite).all() and df[f"{m}_floor"].map(math.isfinite).all()
        assert {True, False} >= set(df[f"{m}_below_noise"])
    # A Blinn-Phong lobe differs from GGX by far more than the references differ from each other.
    assert (df["flip_ldr"] > df["flip_ldr_floor"]).all()
    # The floor of a noise-free test (one reference's noise) is below the two-reference floor.
    assert (df["flip_ldr_floor_noise_free"] < df["flip_ldr_floor"]).all()
    for m in METRICS:
        assert df[f"{m}_floor_noise_free"].map(math.isfinite).all()
    assert (df["task_seconds"] > 0).all() and (df["local_samples"] == 24 * 24 * 2).all()
    assert df["worker"].str.startswith("tcp://127.0.0.1:").all()
    csv = pd.read_csv(out / "results.csv")
    assert list(csv.columns) == list(df.columns) and len(csv) == 4
    assert (out / "index.html").read_text().count("<img") == len(list((out / "plots").glob("*.png"))) > 0
    assert len(list((out / "references").glob("*.json"))) == 4  # 2 roughness values × 2 seeds
    run = runs(out)[0]
    assert run["mode"] == "dask-local" and run["points_computed"] == 4 and run["references_rendered"] == 4


@pytest.mark.slow  # its fixture, done_sweep, runs two sweeps
def test_a_rerun_computes_nothing_and_changes_no_point(done_sweep):
    spec, out, first, second = done_sweep
    assert second.returncode == 0, second.stderr
    r = runs(out)[1]
    assert (r["points_done_before"], r["points_computed"], r["references_needed"]) == (4, 0, 0)
    assert "4 of 4 points" in second.stderr


@pytest.mark.slow
def test_growing_the_grid_computes_only_the_new_points_and_reuses_stored_references(done_sweep, tmp_path):
    spec, done, _, _ = done_sweep
    out = tmp_path / "out"
    shutil.copytree(done, out)
    before = point_files(out)
    spec2 = tmp_path / "t.toml"
    spec2.write_text(spec_text(exponents=(10, 100, 1000)))
    res = brdfkit("sweep", spec2, "--out", out, "--serial")
    assert res.returncode == 0, res.stderr
    r = runs(out)[-1]
    assert (r["points_done_before"], r["points_computed"]) == (4, 2)
    assert (r["references_loaded"], r["references_rendered"]) == (4, 0)  # the two new points need the same references
    after = point_files(out)
    assert {k: after[k] for k in before} == before  # the finished points' files are untouched
    assert len(pd.read_csv(out / "results.csv")) == 6


@pytest.mark.slow
def test_outputs_only_rewrites_the_page_from_the_folder(done_sweep, tmp_path):
    spec, done, _, _ = done_sweep
    out = tmp_path / "out"
    shutil.copytree(done, out)
    (out / "index.html").unlink()
    res = brdfkit("sweep", spec, "--out", out, "--outputs-only")
    assert res.returncode == 0 and res.stdout.strip() == str(out / "index.html")
    page = (out / "index.html").read_text()
    assert "Sweep t" in page and "4 of 4 points finished" in page and "Best value per series" in page
    assert len(runs(out)) == 2  # no run: nothing computed, nothing logged


@pytest.mark.slow
def test_dask_and_serial_give_the_same_numbers(done_sweep, tmp_path):
    spec, out, _, _ = done_sweep
    serial = tmp_path / "serial"
    res = brdfkit("sweep", spec, "--out", serial, "--serial")
    assert res.returncode == 0, res.stderr
    a = pd.read_parquet(out / "results.parquet").set_index("key").sort_index()
    b = pd.read_parquet(serial / "results.parquet").set_index("key").sort_index()
    assert list(a.index) == list(b.index)
    for m in METRICS:
        pd.testing.assert_series_equal(a[m], b[m], rtol=1e-12)
        pd.testing.assert_series_equal(a[f"{m}_floor"], b[f"{m}_floor"], rtol=1e-12)
    assert runs(serial)[0]["mode"] == "serial"


@pytest.mark.slow
def test_killed_mid_sweep_resumes_without_recomputing_or_losing_points(tmp_path):
    """Kill `brdfkit sweep` (client, scheduler and its LocalCluster workers: the whole process group)
    once a few points are saved; the rerun computes exactly the others and the table has every point once."""
    spec = long_spec(tmp_path)
    out = tmp_path / "out"
    proc = start_sweep(spec, "--out", out)
    try:
        wait_for(lambda: len(point_files(out)) >= 3 or proc.poll() is not None, 240, "3 finished points")
    finally:
        kill_group(proc, signal.SIGKILL)
    first = point_files(out)
    first_refs = {p.name: p.stat().st_mtime_ns for p in (out / "references").glob("*.json")}
    assert 3 <= len(first) < LONG_POINTS, f"the sweep was not interrupted mid-way ({len(first)} points saved)"
    assert not list((out / "points").glob("*.tmp"))
    res = brdfkit("sweep", spec, "--out", out)
    assert res.returncode == 0, res.stderr
    r = runs(out)[-1]
    assert r["points_done_before"] == len(first) and r["points_computed"] == LONG_POINTS - len(first)
    final = point_files(out)
    assert {k: final[k] for k in first} == first  # finished points: not recomputed, not rewritten
    # References stored before the kill are loaded, not rendered again.
    assert {p.name: p.stat().st_mtime_ns for p in (out / "references").glob("*.json") if p.name in first_refs} \
        == first_refs
    assert r["references_loaded"] + r["references_rendered"] == r["references_needed"]
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == LONG_POINTS and df["key"].is_unique and set(df["key"]) == {k[:-5] for k in final}


@pytest.mark.slow
def test_cli_check_lists_points_and_errors_are_one_line_exit_2(tmp_path, capsys):
    spec = tmp_path / "t.toml"
    spec.write_text(spec_text())
    res = brdfkit("sweep", spec, "--check")
    assert res.returncode == 0 and "4 points (0 duplicates merged), 4 references" in res.stdout
    # The errors in this process: the same main() and stderr as the command above (started as a process), without
    # an interpreter's and Dask's start-up each; an exception escaping main() would fail the test here.
    capsys.readouterr()
    bad = tmp_path / "bad.toml"
    bad.write_text(spec_text(exponents=(10, "high")))
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        f"brdfkit sweep: error: {bad}: grid: model.exponent[1], reference_model.roughness[0]: model.exponent: "
        "expected a number ≥ 0, got 'high'"]
    assert not (tmp_path / "o").exists()  # nothing written for a file that does not validate
    assert main(["sweep", str(spec), "--processes", "0"]) == 2
    assert "--processes: expected an integer >= 1, got 0" in capsys.readouterr().err
