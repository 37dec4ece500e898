"""``brdfkit bench calibration``: the output's shape, and a render one bounce short is caught."""

from __future__ import annotations

import json

import pytest

from brdfkit.bench.calibration import crop_window, summarise


def test_crop_window_is_central_and_clipped():
    assert crop_window(128, 128, 64) == (32, 32, 64, 64)
    assert crop_window(256, 160, 64) == (96, 48, 64, 64)
    assert crop_window(64, 64, 100) == (0, 0, 64, 64)  # never beyond the film
    assert crop_window(132, 88, 9) == (61, 39, 9, 9)


@pytest.mark.slow
def test_a_small_run_has_every_row_and_catches_depth_2(capsys):
    """cornell-box, a 16-pixel central window, 2 seeds at 16 and 64 spp, both estimators: one row per
    render kind × spp × estimator, and depth 2 (no indirect light in a box that is mostly lit by it)
    judged "differs" in every trial."""
    from brdfkit.cli import main

    assert main(["bench", "calibration", "--scenes", "cornell-box", "--size", "16", "--seeds", "2",
                 "--spp", "16,64", "--estimator", "both", "--no-planner", "--json", "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = out["rows"]
    assert {(r["kind"], r["max_depth"], r["spp"], r["estimator"]) for r in rows} == {
        (kind, depth, spp, e) for kind, depth in (("unbiased", -1), ("one bounce too few", 2))
        for spp in (16, 64) for e in ("moments", "passes")}
    assert all(r["trials"] == 2 and (r["width"], r["height"]) == (16, 16) for r in rows)
    assert all(0 <= r["agreed"] <= 2 and 0 <= r["min_failed_fraction"] <= r["max_failed_fraction"] <= 1 for r in rows)
    caught = [r for r in rows if r["kind"] != "unbiased" and r["estimator"] == "moments"]
    assert all(r["agreed"] == 0 for r in caught), caught
    s = out["summary"]["moments"]
    assert s["all_caught"] and s["detection_rate"] == 1.0
    assert set(out["summary"]) == {"moments", "passes"} and out["passes"] == 8


def test_summary_counts_trials():
    rows = [{"estimator": "moments", "kind": "unbiased", "scene": "a", "spp": 16, "trials": 20, "agreed": 19,
             "agree_rate": 0.95},
            {"estimator": "moments", "kind": "unbiased", "scene": "b", "spp": 16, "trials": 20, "agreed": 20,
             "agree_rate": 1.0},
            {"estimator": "moments", "kind": "one bounce too few", "scene": "a", "spp": 16, "trials": 20,
             "agreed": 1, "agree_rate": 0.05}]
    s = summarise({"estimators": ["moments"], "rows": rows})["moments"]
    assert s["false_positive_rate"] == pytest.approx(1 / 40) and s["worst"] == "a at 16 spp"
    assert not s["goal_met"] and s["detection_rate"] == pytest.approx(19 / 20) and not s["all_caught"]
