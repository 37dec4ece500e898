"""The renderer benchmark runs end to end at a tiny size and reports what it promises."""

from __future__ import annotations

import argparse
import json
import math

import pytest

from brdfkit.bench import renderer as bench
from brdfkit.errors import UserError


def test_side_by_side_reports_both_renderers():
    r = bench.side_by_side(size=24, spp=1, repeat=2)
    assert (r["scene"], r["size"], r["spp"]) == ("ground-shadows", 24, 1)
    for key in ("build_s", "first_call_s", "warm_median_s", "warm_min_s"):
        assert set(r[key]) == {"local", "local+aovs", "direct", "direct e=L"}
        # one local renderer draws with and without AOVs (the render service's cache): one build
        values = [v for k, v in r[key].items() if not (key == "build_s" and k == "local+aovs")]
        assert all(v > 0 and math.isfinite(v) for v in values), (key, r[key])
    assert r["build_s"]["local+aovs"] == 0
    assert all(len(v) == 2 for v in r["warm_all_s"].values())
    # The summary is derived from the raw timings: medians, minima and the ratio, recomputed here.
    import statistics

    for k, times in r["warm_all_s"].items():
        assert r["warm_median_s"][k] == statistics.median(times) and r["warm_min_s"][k] == min(times)
    assert r["ratio_local_over_direct"] == pytest.approx(statistics.median(r["warm_all_s"]["local"])
                                                         / statistics.median(r["warm_all_s"]["direct"]))


def test_cli_prints_a_table_or_json_and_rejects_bad_counts(capsys):
    parser = argparse.ArgumentParser()
    bench.configure(parser)
    assert bench.run(parser.parse_args(["--size", "16", "--spp", "1", "--repeat", "1"])) == 0
    assert "ratio local / direct" in capsys.readouterr().out
    assert bench.run(parser.parse_args(["--size", "16", "--spp", "1", "--repeat", "1", "--json"])) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["side_by_side"]["size"] == 16 and "variant" in data["backend"]
    with pytest.raises(UserError, match="--spp: expected an integer ≥ 1, got 0"):
        bench.run(parser.parse_args(["--spp", "0"]))
