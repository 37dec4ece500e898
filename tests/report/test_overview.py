"""The first screen's cells: a failed correctness check is red and says NO, a small group says it is not
scored, a ladder that never matches local says so instead of a dash."""

import math

import pandas as pd

from brdfkit.report.overview import SUMMARY_HEADERS, summary_cells

ROW = {"scene": "s", "model": "GGX", "objects": 2, "pixels": 5000, "scored": True,
       "correct_significant_fraction": 0.0, "correct": True, "gap_flip": 0.15, "flip_floor": 0.01,
       "largest_effect": "spectral transport", "largest_effect_flip": 0.11,
       "local_knee_spp": 4, "local_knee_seconds": 0.021, "local_knee_rays": 55000.0, "local_knee_flip": 0.15,
       "path_method": "mitsuba depth ∞", "path_match_local_spp": 4, "path_match_local_seconds": 0.055,
       "path_match_local_rays": 81000.0, "cheapest_method": "mitsuba depth 5", "cheapest_spp": 64,
       "cheapest_seconds": 0.146}


def _cells(**changes):
    row = next(pd.DataFrame([{**ROW, **changes}]).itertuples(index=False))
    cells = summary_cells(row, (1, 1024))
    assert len(cells) == len(SUMMARY_HEADERS)
    return cells


def test_a_row_that_agrees_and_is_far_from_full_transport():
    cells = _cells()
    assert cells[2] == ("yes · 0 %", "good")
    assert cells[3][1] == "bad" and cells[3][0].startswith("0.15 (noise 0.01)")
    assert cells[4][0] == "spectral 0.11"
    assert cells[5][0] == "4 spp · 21 ms · 55 k"
    assert cells[6][0] == "path ∞: 4 spp · 55 ms · 81 k"
    assert cells[7][0] == "path 5 64 spp · 146 ms"


def test_a_failed_correctness_check_is_red():
    assert _cells(correct=False, correct_significant_fraction=0.12)[2] == ("NO · 12 %", "bad")


def test_within_noise_and_not_reached_are_said_in_words():
    cells = _cells(gap_flip=0.012, path_match_local_spp=math.nan, largest_effect=math.nan,
                   largest_effect_flip=math.nan)
    assert cells[3][1] == "good"
    assert cells[4] == ("none (all 0 by proof)", "good")
    assert cells[6] == ("not reached ≤ 1024 spp", "warn")


def test_a_small_group_is_named_but_not_scored():
    cells = _cells(scored=False, pixels=40)
    assert cells[1][0] == "GGX (2)"
    assert all(c == ("not scored: 40 px < 100 px", "na") for c in cells[2:])


def test_a_row_is_correct_only_when_each_of_its_objects_is():
    # yard-bp: the pooled row agreed ("yes · 0.084 %") while its barrel object did not ("NO (0.34 %)").
    import numpy as np

    from brdfkit.report.objects import ModelGroup, SceneObject
    from brdfkit.report.overview import group_correct
    from brdfkit.report.questions import Check

    big = np.ones((40, 40), bool)
    objs = [SceneObject(index=i, name=n, model="Blinn-Phong", detail="", mask=big) for i, n in enumerate(("ground", "barrel"))]
    group = ModelGroup(model="Blinn-Phong", objects=objs, mask=big)
    check = Check(spp=256, ambient=False, significant={group.key: 0.00084, "object:0": 0.0, "object:1": 0.0034},
                  metrics={}, seconds=0.0, note="", passed={group.key: True, "object:0": True, "object:1": False})
    assert group_correct(check, group) == (False, "barrel 0.34 %")
    check.passed["object:1"] = True
    assert group_correct(check, group) == (True, "")
    check.passed = {}
    assert group_correct(check, group) == (None, "")
    assert _cells(correct=False, correct_wrong_objects="barrel 0.34 %")[2] == ("NO · barrel 0.34 %", "bad")


def test_a_cheapest_within_timing_noise_of_another_says_tie_and_names_each_with_its_time():
    cells = _cells(cheapest_tied_with="mitsuba depth ∞ 64 spp 0.151 s (0.128–0.174 s); "
                                      "local (Phong shading) 4 spp 0.13 s (0.0028–0.0079 s)",
                   cheapest_seconds_low=0.124, cheapest_seconds_high=0.168)
    # each member with its timings' spread, the reason no method is ranked first
    assert cells[7][0] == "tie: path 5 64 spp · 124–168 ms ~ path ∞ 64 spp · 128–174 ms ~ local 4 spp · 2.8–7.9 ms"
    assert _cells(cheapest_tied_with=None)[7][0] == "path 5 64 spp · 146 ms"


def test_a_gap_against_a_reference_that_did_not_converge_says_so():
    # material-row's truth ran out of budget (fireflies): its gap cell must not read as settled
    assert _cells(gap_flip=0.012, reference_converged=False)[3] == (
        "0.012 (noise 0.01) · reference not converged", "warn")
    assert _cells(gap_flip=0.15, reference_converged=False)[3] == (
        "0.15 (noise 0.01) · reference not converged", "bad")
    assert _cells(gap_flip=0.012, reference_converged=True)[3] == ("0.012 (noise 0.01)", "good")
    assert "not converged" not in _cells()[3][0]  # a reference stored before references converged: no claim


def test_the_not_converged_mark_survives_a_column_of_booleans():
    # every row of a report with converged references: pandas stores the column as numpy booleans
    rows = pd.DataFrame([{**ROW, "reference_converged": False}, {**ROW, "reference_converged": True}])
    first, second = rows.itertuples(index=False)
    assert "reference not converged" in summary_cells(first, (1, 1024))[3][0]
    assert "not converged" not in summary_cells(second, (1, 1024))[3][0]
