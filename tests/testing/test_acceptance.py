"""The acceptance figures of issue 11, measured on real renders with fewer trials than the closing note's
(``tests/testing/acceptance.py --trials 100`` gives those).  The seeds are fixed, so each outcome is
reproducible; the assertions are the acceptance thresholds themselves.  The pure-noise and the bias test
on sphere-point draw the same trials, rendered once (``acceptance._trial``)."""

from __future__ import annotations

import pytest

import acceptance  # tests/testing/acceptance.py (pytest puts this folder on sys.path)

TRIALS = 12


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["sphere-point", "cornell-box"])
def test_pure_noise_does_not_fail(scene):
    r = acceptance.pure_noise(scene, TRIALS)
    # ≤ α = 1 %: over 12 trials that is none (the 100-trial run: see the closing note)
    assert r["false_failures_vs_reference"] == 0 and r["false_failures_render_vs_render"] == 0, r


@pytest.mark.slow
def test_a_one_percent_bias_on_sphere_point_fails():
    r = acceptance.brightness_bias("sphere-point", TRIALS)
    assert r["detected"] == TRIALS, r


@pytest.mark.slow
def test_a_missing_bounce_on_cornell_box_fails(tmp_path):
    # only the one-bounce-short rate is an acceptance threshold: the renders against full transport are
    # left to the script's full run
    r = acceptance.missing_bounce("cornell-box", TRIALS, depths=(3,), store=tmp_path, reference_spp=1024,
                                  vs_full_transport=False)
    assert r["one_bounce_short"]["max_depth 2 vs reference at 3"] == TRIALS, r
