"""The sweep's best-value table: a best within the noise-free floor is a tie, not an answer."""

from __future__ import annotations

import pandas as pd

from brdfkit.sweep.plots import best_table


def _df(values, free_floor):
    return pd.DataFrame({"model.exponent": [5, 10, 20, 50], "flip_ldr": values, "flip_ldr_floor": 0.01,
                         "flip_ldr_floor_noise_free": free_floor})


def test_a_best_that_stands_out_is_named_alone():
    best = best_table(_df([0.2, 0.08, 0.05, 0.12], 0.007), ["model.exponent"], "flip_ldr", False).iloc[0]
    assert best["best value"] == 20 and best["within noise"] == ""
    assert best["floor (noise-free test)"] == 0.007


def test_a_best_within_noise_says_which_values_tie():
    # Every point below the two-reference floor (0.01): the sweep once named a best value all the same.
    best = best_table(_df([0.0060, 0.0055, 0.0068, 0.0091], 0.007), ["model.exponent"], "flip_ldr", False).iloc[0]
    assert best["best value"] == 10 and best["within noise"] == "tie: 5, 10, 20"
    one = best_table(_df([0.0060, 0.02, 0.03, 0.04], 0.007), ["model.exponent"], "flip_ldr", False).iloc[0]
    assert one["within noise"] == "only 5 (within noise)"
