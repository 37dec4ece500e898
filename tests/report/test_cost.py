"""The knee of a method's error curve, matching a target, and the cheapest method (report/cost.py)."""

import math

from brdfkit.report.cost import Rung, cheapest, knee, tied, to_match


def _ladder(method, errors, t0=0.01):
    return [Rung(method, 4 ** k, t0 * 4 ** k, e) for k, e in enumerate(errors)]


def test_knee_is_the_cheapest_rung_within_noise_of_the_converged_error():
    rungs = _ladder("path", [0.30, 0.20, 0.105, 0.101, 0.100])
    k = knee(rungs, floor=0.01)
    assert k.rung.spp == 16 and k.converged.spp == 256
    # a smaller floor moves the knee up the ladder
    assert knee(rungs, floor=0.002).rung.spp == 64


def test_a_flat_curve_has_its_knee_at_the_first_rung():
    # local shading far from the reference: antialiasing changes nothing the metric can see
    assert knee(_ladder("local", [0.171, 0.166, 0.164, 0.163, 0.162]), floor=0.014).rung.spp == 1


def test_unscored_rungs_are_ignored_and_an_empty_ladder_has_no_knee():
    assert knee(_ladder("x", [math.nan, math.nan]), floor=0.01) is None
    assert knee(_ladder("x", [math.nan, 0.2, 0.1]), floor=0.0).rung.spp == 16


def test_to_match_and_cheapest():
    local = _ladder("local", [0.16, 0.16], t0=0.001)
    path = _ladder("path", [0.5, 0.2, 0.1, 0.05], t0=0.02)
    assert to_match(path, 0.16).spp == 16
    assert to_match(path, 0.01) is None
    assert cheapest({"local": local, "path": path}, 0.16).method == "local"
    assert cheapest({"local": local, "path": path}, 0.06).method == "path"
    assert cheapest({"local": local, "path": path}, 0.01) is None


def test_the_knee_is_chosen_by_spp_not_by_noisy_seconds():
    # 1 and 4 spp cost about the same; a timing blip must not move the knee
    rungs = [Rung("local", 1, 0.030, 0.171), Rung("local", 4, 0.028, 0.166), Rung("local", 16, 0.05, 0.164)]
    assert knee(rungs, floor=0.014).rung.spp == 1


def test_a_cheapest_within_the_timing_noise_of_another_is_a_tie():
    local = [Rung("local", 1, 0.030, 0.04, low=0.025, high=0.036)]
    path = [Rung("path", 1, 0.050, 0.2), Rung("path", 16, 0.033, 0.04, low=0.028, high=0.041)]
    far = [Rung("far", 4, 0.5, 0.01, low=0.45, high=0.55)]
    ladders = {"local": local, "path": path, "far": far}
    # every method whose spread overlaps the fastest's; one far slower is no tie
    assert sorted((r.method, r.spp) for r in tied(ladders, 0.05)) == [("local", 1), ("path", 16)]
    assert cheapest(ladders, 0.05).method == "local"
    # spreads apart: the cheapest alone
    apart = {"local": local, "path": [Rung("path", 16, 0.045, 0.04, low=0.040, high=0.050)]}
    assert [r.method for r in tied(apart, 0.05)] == ["local"]
    # a rung without a measured spread is its seconds on both sides
    assert Rung("x", 1, 0.2, 0.1).spread == (0.2, 0.2)
    assert tied(ladders, 0.001) == []


def test_a_tie_is_listed_in_an_order_no_timing_decides():
    from brdfkit.render.work import Work

    def rung(method, seconds, rays):
        w = Work(camera_samples=rays, rays=rays, shadow_rays=0, brdf_evaluations=0, path_vertices=0,
                 how="exact") if rays else None
        return Rung(method, 64, seconds, 0.04, w, low=0.85 * seconds, high=1.15 * seconds)

    # two runs of the same two methods, the faster one differing by timing noise: the same list both times,
    # the one of less work first
    run_a = {"path 5": [rung("path 5", 1.20, 3_134_720)], "path ∞": [rung("path ∞", 1.25, 3_150_560)]}
    run_b = {"path 5": [rung("path 5", 1.26, 3_134_720)], "path ∞": [rung("path ∞", 1.19, 3_150_560)]}
    assert cheapest(run_a, 0.05).method != cheapest(run_b, 0.05).method
    assert [r.method for r in tied(run_a, 0.05)] == [r.method for r in tied(run_b, 0.05)] == ["path 5", "path ∞"]
    # without counted work: by name
    no_work = {"b": [rung("b", 1.0, 0)], "a": [rung("a", 1.1, 0)]}
    assert [r.method for r in tied(no_work, 0.05)] == ["a", "b"]


def test_the_same_work_on_one_renderer_is_a_tie_whatever_the_timings_say():
    from brdfkit.render.work import Work

    def rung(method, seconds, rays):
        w = Work(camera_samples=rays, rays=rays, shadow_rays=0, brdf_evaluations=0, path_vertices=0, how="probe")
        return Rung(method, 64, seconds, 0.04, w, low=0.85 * seconds, high=1.15 * seconds)

    # depth 5 and depth ∞ trace rays within 0.5 %; one run under load timed them 40 % apart
    ladders = {"mitsuba depth 5": [rung("mitsuba depth 5", 0.45, 3_134_720)],
               "mitsuba depth ∞": [rung("mitsuba depth ∞", 0.63, 3_150_560)]}
    assert [r.method for r in tied(ladders, 0.05)] == ["mitsuba depth 5", "mitsuba depth ∞"]
    # twice the work is no tie; nor is the same ray count on another renderer (a local ray costs otherwise)
    ladders["mitsuba depth ∞"] = [rung("mitsuba depth ∞", 0.63, 6_300_000)]
    assert [r.method for r in tied(ladders, 0.05)] == ["mitsuba depth 5"]
    other = {"mitsuba depth 5": [rung("mitsuba depth 5", 0.45, 3_134_720)],
             "local (Phong shading)": [rung("local (Phong shading)", 0.63, 3_134_720)]}
    assert [r.method for r in tied(other, 0.05)] == ["mitsuba depth 5"]
