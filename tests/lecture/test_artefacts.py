"""The shading artefacts (issue 12 §2), measured on the local renderer's images, against what each
one is by hand: the vertex colours are closed forms (Lambert under point or directional lights), so the
jumps, centre values and steps the figures report can be worked out here without brdfkit."""

from __future__ import annotations

import json
import math

import pytest

from brdfkit.cli import main
import brdfkit.lecture.artefacts as A


def _lambert(albedo, point, lights):
    """ρ/π·Σ I·cosθ/d² at a point of the plane z = 0 (normal +z), lights [(position, I)]."""
    total = 0.0
    for pos, intensity in lights:
        d = [pos[k] - point[k] for k in range(3)]
        dist = math.sqrt(sum(x * x for x in d))
        total += intensity * max(d[2] / dist, 0.0) / dist**2
    return albedo / math.pi * total


def test_mach_bands_jumps_are_the_hand_slopes():
    a = A.mach_bands(width=240, spp=8)
    phi = math.radians(20.0)
    theta = [math.radians(-60 + 20 * k) for k in range(7)]
    x = [math.sin(t) for t in theta]
    c = [0.8 * math.cos(t - phi) for t in theta]
    slope = [(c[k + 1] - c[k]) / (x[k + 1] - x[k]) for k in range(6)]
    edges = a.numbers["edges"]
    assert len(edges) == 5
    for k, e in enumerate(edges, start=1):
        assert e["x"] == pytest.approx(x[k], abs=1e-12)
        assert e["gouraud"] == pytest.approx(slope[k] - slope[k - 1], rel=0.05)
    # At the middle edge the facets on either side are equally wide: Phong's interpolated normal has no
    # kink in its rate there, Gouraud's colour does.
    mid = edges[2]
    assert abs(mid["phong"]) < 0.1 * abs(mid["gouraud"])
    assert a.figure is not None and "Mach" in a.explanation


def test_gouraud_misses_a_highlight_inside_a_facet_and_smears_one_on_a_vertex():
    a = A.gouraud_highlights(width=240, spp=8, positions=3)
    on_vertex, inside, other_vertex = a.numbers["positions"]
    assert inside["position_in_facet"] == 0.5
    assert 0.9 < on_vertex["peak_ratio"] < 1.05 and 0.9 < other_vertex["peak_ratio"] < 1.05
    assert on_vertex["energy_ratio"] > 1.5  # spread over two facets instead of a narrow lobe
    assert inside["peak_ratio"] < 0.05 and inside["energy_ratio"] < 0.1


def test_affine_interpolation_swims_and_perspective_correct_does_not():
    a = A.affine_swim(width=100, height=75, frames=5, spp=8)
    assert a.numbers["max_swim_perspective"] < 0.03  # pixel sampling only
    assert a.numbers["max_swim_affine"] > 0.2
    assert a.numbers["max_image_difference"] > 0.05


def test_orientation_centre_is_the_average_along_the_diagonal():
    a = A.orientation(size=64, spp=8)
    lights = [((-0.9, -0.9, 0.35), 0.5), ((0.9, 0.9, 0.35), 0.5)]
    ca, cb, cc, cd = (_lambert(0.8, p, lights) for p in ((-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)))
    # The four centre pixels span 1/16 of the square: the Gouraud ramp moves the mean by < 2 %.
    assert a.numbers["centre_gouraud_0deg"] == pytest.approx((ca + cc) / 2, rel=0.03)
    assert a.numbers["centre_gouraud_90deg"] == pytest.approx((cb + cd) / 2, rel=0.5, abs=0.01)
    assert a.numbers["max_difference_gouraud"] > 0.5 and a.numbers["max_difference_phong"] < 1e-3


def test_t_junction_step_is_the_vertex_colour_against_the_edge_average():
    a = A.t_junction(size=64, spp=16)
    light = [((0.0, 0.0, 0.5), 1.0)]
    left = (_lambert(0.8, (0, -1, 0), light) + _lambert(0.8, (0, 1, 0), light)) / 2
    right = _lambert(0.8, (0, 0, 0), light)
    g = a.numbers["gouraud"]
    assert g["left_at_B"] == pytest.approx(left, rel=0.03)
    assert g["right_at_B"] == pytest.approx(right, rel=0.06)  # the rows nearest B are 0.5 and 1.5 pixels off it
    assert g["relative_step"] > 0.8 and a.numbers["phong"]["relative_step"] < 0.03


def test_silhouette_error_falls_with_the_square_of_the_edge_length():
    a = A.silhouettes(size=96, spp=8, levels=(0, 1, 2, 3))
    rows = a.numbers["levels"]
    err = [r["mean_radial_error_px"] for r in rows]
    assert all(e1 > e2 for e1, e2 in zip(err, err[1:]))
    # Each subdivision halves the edges: the sagitta, and with it the outline's error, falls ~4×.
    for ratio in a.numbers["ratio_per_level"]:
        assert 2.5 < ratio < 5.5, a.numbers["ratio_per_level"]
    for r in rows:  # the mean error cannot exceed the largest possible one (plus pixel sampling)
        assert r["mean_radial_error_px"] <= r["max_radial_error_bound_px"] * 1.05 + 0.05


@pytest.mark.slow
def test_lecture_artefacts_command_writes_figures_and_numbers(tmp_path, capsys):
    assert main(["lecture", "artefacts", "--only", "orientation,t-junction", "--spp", "2", "-o", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["artefacts.json", "orientation.png", "t-junction.png"]
    data = json.loads((tmp_path / "artefacts.json").read_text())
    assert [d["name"] for d in data] == ["orientation", "t-junction"]
    assert all(d["explanation"] and d["numbers"] and d["command"] for d in data)
    assert "orientation:" in capsys.readouterr().out
    assert (tmp_path / "orientation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, message", [
    (["--only", "moire"], "--only: 'moire' is not an artefact; expected one of mach-bands"),
    (["--only", ","], "--only: the list is empty"),
    (["--spp", "0"], "--spp: expected an integer in [1, 4096]"),
])
def test_bad_options_are_one_line_errors(tmp_path, capsys, argv, message):
    assert main(["lecture", "artefacts", "-o", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()
