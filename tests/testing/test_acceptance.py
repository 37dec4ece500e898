"""The acceptance figures of issue 11, measured on real renders with fewer trials than the closing note's
(``tests/testing/acceptance.py --trials 100`` gives those).  The seeds are fixed, so each outcome is
reproducible; the assertions are the acceptance thresholds themselves.  The pure-noise and the bias test
on sphere-point draw the same trials, rendered once (``acceptance._trial``)."""

from __future__ import annotations

import pytest

import acceptance  # tests/testing/acceptance.py (pytest puts this folder on sys.path)

TRIALS = 12
# cornell-box renders cost ~4 s each at the default spp (sphere-point's ~0.3 s): fewer trials there, each
# render compared with the shipped reference and with every other render (15 independent-seed pairs,
# more than the 11 consecutive pairs of 12 trials). It can still fail, on any one failing comparison: a
# rule whose false-failure rate against the reference were 40 % would pass the 6 independent reference
# comparisons with probability 0.6⁶ < 5 % (the pairs share renders, so they are left out of that bound).
CORNELL_TRIALS = 6


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["sphere-point", "cornell-box"])
def test_pure_noise_does_not_fail(scene):
    trials = CORNELL_TRIALS if scene == "cornell-box" else TRIALS
    r = acceptance.pure_noise(scene, trials, all_pairs=scene == "cornell-box")
    # ≤ α = 1 %: over these trials that is none (the 100-trial run: see the closing note)
    assert r["false_failures_vs_reference"] == 0 and r["false_failures_render_vs_render"] == 0, r
    assert r["render_vs_render_pairs"] == (trials * (trials - 1) // 2 if scene == "cornell-box" else trials - 1), r


@pytest.mark.slow
def test_a_one_percent_bias_on_sphere_point_fails():
    r = acceptance.brightness_bias("sphere-point", TRIALS)
    assert r["detected"] == TRIALS, r


@pytest.mark.slow
def test_a_missing_bounce_on_cornell_box_fails(tmp_path):
    # only the one-bounce-short rate is an acceptance threshold: the renders against full transport are
    # left to the script's full run. Each depth-2 trial must fail against the depth-3 reference: 6 trials
    # (cornell-box renders are the suite's dearest) still fail the test if the rule's power were below
    # ~50 % (all 6 caught with probability < 2 %); the reference at 512 spp (the script's: 4096) carries
    # more variance, which the rule allows for, so catching the missing bounce is harder, not easier.
    r = acceptance.missing_bounce("cornell-box", CORNELL_TRIALS, depths=(3,), store=tmp_path, reference_spp=512,
                                  vs_full_transport=False)
    assert r["one_bounce_short"]["max_depth 2 vs reference at 3"] == CORNELL_TRIALS, r
