"""``brdfkit bench spectral``: both transports timed on the same scene, figures that mean what they say."""

from __future__ import annotations

import json

import numpy as np
import pytest


def test_relative_variance_of_two_seeds():
    from brdfkit.bench.spectral import _relative_variance

    rng = np.random.default_rng(0)
    mean = np.full((64, 64, 3), 2.0)
    a = mean + rng.normal(0, 0.2, mean.shape)
    b = mean + rng.normal(0, 0.2, mean.shape)
    # per-pixel variance 0.04 over a squared mean of 4
    assert abs(_relative_variance(a, b) - 0.01) < 0.001


@pytest.mark.slow
def test_bench_spectral_times_both_sides(capsys):
    from brdfkit.cli import main

    assert main(["bench", "spectral", "--scenes", "colorchecker-a", "--size", "12", "--spp", "2",
                 "--repeat", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    (row,) = out["rows"]
    assert row["has_spectra"] and row["width"] == 12
    assert row["warm_median_s"]["rgb"] > 0 and row["warm_median_s"]["spectral"] > 0
    assert np.isclose(row["equal_noise_cost_ratio"], row["time_ratio"] * row["variance_ratio"])
    # the backend is left on RGB, as every other command expects
    from brdfkit.backend import mitsuba

    assert not mitsuba().variant().endswith("_spectral")
