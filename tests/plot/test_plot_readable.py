"""Plots a reader can read: every lobe of a sweep shows, no tick labels overlap, legends name what
differs and never shrink the plot, comparisons compare like with like, spheres do not clip, and the
θh/θd slice's masked pixels are where the math puts them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfkit.brdf import BlinnPhong, Lambert, Microfacet, Phong
from brdfkit.brdf.fresnel import Schlick
from brdfkit.cli import main
from brdfkit.errors import UserError
from brdfkit.plot import data as D
from brdfkit.plot import figures as F
from brdfkit.plot import spec as S

GGX_SWEEP = [Microfacet(distribution="ggx", alpha=a) for a in (0.05, 0.2, 0.5)]
MIXED = [BlinnPhong(kd=0.5, ks=0.3, exponent=50.0),
         Microfacet(distribution="ggx", alpha=0.2, kd=0.5, fresnel=Schlick(0.3)),
         Microfacet(distribution="ggx", alpha=0.4, kd=0.5, fresnel=Schlick(0.3))]


# --- radius ---------------------------------------------------------------------------------------

def test_auto_radius_picks_log_for_a_sweep_whose_peaks_differ_by_100x():
    # Two Lambert lobes, albedo 0.005 and 0.5: constant f, peaks exactly 100× apart.
    models = [Lambert(0.005), Lambert(0.5)]
    peaks = [float(D.polar_slice_data(m).values.max()) for m in models]
    assert peaks[1] / peaks[0] == pytest.approx(100.0)
    assert D.choose_radius(peaks) == "log"
    fig = F.polar_slice(models)
    assert fig.axes[0].get_yscale() == "log"
    # Every lobe shows: each curve's peak is above the plot's floor by at least a decade.
    lo, _ = fig.axes[0].get_ylim()
    assert all(p >= 10.0 * lo for p in peaks)
    assert "log scale" in fig.get_suptitle() and "100× apart" in fig.get_suptitle()


@pytest.mark.parametrize("ratio, expected", [(1.0, "linear"), (5.0, "linear"), (10.0, "linear"), (10.5, "log"),
                                             (1000.0, "log"), (2000.0, "normalised"), (1e6, "normalised")])
def test_auto_radius_thresholds(ratio, expected):
    assert D.choose_radius([0.3, 0.3 * ratio, 0.3 * math.sqrt(ratio)]) == expected


def test_auto_radius_ignores_black_curves_and_keeps_an_explicit_choice():
    assert D.choose_radius([0.0, 1.0]) == "linear"  # a black curve has no lobe to show
    assert D.choose_radius([1.0, 1e4], "linear") == "linear"
    assert D.check_radius("Normalized") == "normalised"
    with pytest.raises(UserError, match=r"radius: expected one of auto, linear, log, normalised, got 'cube'"):
        D.check_radius("cube")


def test_normalised_radius_draws_each_curve_over_its_own_peak_and_names_the_peaks():
    fig = F.polar_slice(GGX_SWEEP, radius="normalised")
    lines = [ln for ln in fig.axes[0].get_lines() if not ln.get_label().startswith("_")][:3]
    for ln in lines:
        assert np.nanmax(ln.get_ydata()) == pytest.approx(1.0)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    for text, m in zip(legend, GGX_SWEEP):
        assert f"peak {D.polar_slice_data(m).values.max():.3g} 1/sr" in text
    assert "own peak" in fig.get_suptitle()


def test_log_radius_states_f_floor():
    fig = F.polar_slice(GGX_SWEEP, radius="log")
    peak = max(D.polar_slice_data(m).values.max() for m in GGX_SWEEP)
    assert fig.axes[0].get_ylim()[0] == pytest.approx(peak * 10 ** -D.LOG_DECADES)
    assert f"f_floor = 10⁻⁴ × peak = {peak * 1e-4:.3g} 1/sr" in " ".join(fig.get_suptitle().split())


def test_log_and_a_contradicting_radius_are_refused():
    with pytest.raises(UserError, match=r"log: log=True asks for a log radius, but radius='linear'"):
        F.polar_slice(GGX_SWEEP, log=True, radius="linear")


# --- ticks ----------------------------------------------------------------------------------------

def _overlapping_ticks(fig) -> list[tuple[str, str]]:
    """Pairs of drawn tick labels, within one axes, whose boxes overlap (after a draw)."""
    figure = fig.figure if hasattr(fig, "figure") and fig.figure is not None else fig
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    found = []
    for ax in figure.axes:
        boxes = []
        for axis in [ax.xaxis, ax.yaxis] + ([ax.zaxis] if hasattr(ax, "zaxis") else []):
            lo, hi = sorted(axis.get_view_interval())
            for tick, loc in zip(axis.get_major_ticks(), axis.get_majorticklocs()):
                if not lo - 1e-9 * abs(hi) <= loc <= hi + 1e-9 * abs(hi):
                    continue
                for t in (tick.label1, tick.label2):
                    if t.get_visible() and t.get_text().strip():
                        boxes.append((t.get_text(), t.get_window_extent(renderer)))
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                if boxes[i][1].overlaps(boxes[j][1]):
                    found.append((boxes[i][0], boxes[j][0]))
    return found


#: Lobes whose linear radius ticks used to run together ("1.751.501.25…").
SHARP = [BlinnPhong(kd=0.1, ks=0.9, exponent=e) for e in (20.0, 60.0, 200.0)]


@pytest.mark.parametrize("make", [
    # The case: four GGX lobes whose legend once squashed the plot until its ticks ran together.
    lambda: F.polar_slice([Microfacet(distribution="ggx", alpha=a) for a in (0.1, 0.2, 0.4, 0.8)]),
    lambda: F.polar_slice(SHARP[:1]),
    lambda: F.polar_slice(SHARP, radius="linear"),
    lambda: F.polar_slice(SHARP, radius="log"),
    lambda: F.polar_slice(GGX_SWEEP),
    lambda: F.polar_slice(MIXED, cos=True),
    lambda: F.lobe_3d(GGX_SWEEP),
    pytest.param(lambda: F.half_diff_slice(MIXED[:2]), marks=pytest.mark.slow),  # ~1.5 s: the θh/θd grid
    lambda: F.albedo_curve(MIXED),
], ids=["polar-issue", "polar-one", "polar-linear", "polar-log", "polar-auto", "polar-cos", "lobe3d", "slice", "albedo"])
def test_no_tick_labels_overlap(make):
    assert _overlapping_ticks(make()) == []


def test_tick_overlap_check_finds_overlaps():
    # The check itself can fail: squeezed tick labels are reported.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1.0, 1.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_xlim(0, 1e6)
    ax.set_xticks(np.linspace(0, 1e6, 20))
    assert _overlapping_ticks(fig)


# --- legends --------------------------------------------------------------------------------------

def test_a_sweep_legend_names_only_the_swept_parameter():
    fig = F.polar_slice(GGX_SWEEP)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["alpha=0.05", "alpha=0.2", "alpha=0.5"]
    title = " ".join(fig.get_suptitle().split())
    assert "microfacet (distribution=ggx, fresnel=dielectric(eta=1.5), masking=separable, kd=0, smith=exact)" in title
    assert "alpha" not in title


def test_a_mixed_legend_leaves_out_what_the_models_or_their_kind_share():
    shared, labels = F.split_labels(MIXED)
    assert shared == ("shared: kd=0.5; microfacet: distribution=ggx, fresnel=schlick(f0=0.3), "
                      "masking=separable, smith=exact")
    assert labels == ["blinn-phong (ks=0.3, exponent=50, form=normalized)", "microfacet (alpha=0.2)",
                      "microfacet (alpha=0.4)"]
    # Every parameter of every model is on the plot once: in the shared part or in its own label.
    for m, label in zip(MIXED, labels):
        for k, v in m.params().items():
            assert f"{k}={F._fmt(v)}" in label + shared


@pytest.mark.slow
def test_the_legend_never_shrinks_the_plot():
    many = [Microfacet(distribution="ggx", alpha=a, kd=k) for a in (0.1, 0.2, 0.3, 0.5) for k in (0.0, 0.3)]

    def disc_height(fig):
        fig.canvas.draw()
        return fig.axes[0].patch.get_window_extent().height

    assert disc_height(F.polar_slice(many)) == pytest.approx(disc_height(F.polar_slice(many[:1])), rel=0.01)
    for kind in ("albedo", "lobe3d"):
        fig = F.plot(many, kind)
        fig.canvas.draw()
        height_in = fig.axes[0].get_position().height * fig.get_figheight()
        assert height_in >= 0.99 * F.AXES_HEIGHT_IN[kind], kind


# --- like with like -------------------------------------------------------------------------------

def test_the_readme_comparison_inherits_blinn_phongs_weights():
    primary = BlinnPhong(exponent=50.0)  # kd 0.5, ks 0.3 by default
    ggx = S.parse_spec("ggx:alpha=0.2", like=primary)
    assert ggx == Microfacet(distribution="ggx", alpha=0.2, kd=0.5, fresnel=Schlick(0.3))
    # Without inheritance the GGX lobe is the bare dielectric: its normal-incidence reflectance is 0.04.
    bare = S.parse_spec("ggx:alpha=0.2")
    assert bare.kd == (0.0, 0.0, 0.0) and bare.fresnel.eval(1.0)[0] == pytest.approx(0.04)


def test_a_same_model_compare_inherits_all_it_does_not_set():
    primary = Microfacet(distribution="beckmann", alpha=0.1, kd=0.2, fresnel=Schlick(0.9), smith="walter-rational")
    assert S.parse_spec("beckmann:alpha=0.3", like=primary) == Microfacet(
        distribution="beckmann", alpha=0.3, kd=0.2, fresnel=Schlick(0.9), smith="walter-rational")
    # GGX has no Smith variant: it takes the rest; roughness given means alpha is not inherited.
    assert S.parse_spec("ggx:roughness=0.5", like=primary) == Microfacet(
        distribution="ggx", alpha=0.25, kd=0.2, fresnel=Schlick(0.9))
    assert S.parse_spec("phong:exponent=5", like=Phong(kd=0.1, ks=0.6, exponent=40.0)) == Phong(0.1, 0.6, 5.0)
    # Between the classic and the physical form the weights mean different things: not carried.
    assert S.parse_spec("phong:form=classic", like=Phong(kd=0.1, ks=0.6, exponent=40.0)) == Phong(
        exponent=40.0, form="classic")


def test_weights_cross_models_as_reflectances_and_not_from_classic_forms():
    ggx = Microfacet(distribution="ggx", alpha=0.2, kd=0.25)  # dielectric F0 = 0.04
    bp = S.parse_spec("blinn-phong:exponent=80", like=ggx)
    assert bp.kd == (0.25,) * 3 and bp.ks == pytest.approx((0.04,) * 3)
    assert S.parse_spec("lambert", like=ggx).albedo == (0.25,) * 3
    # A bare lobe (kd 0) would make the Lambert compare black: it keeps its own albedo.
    assert S.parse_spec("lambert", like=Microfacet(distribution="ggx")) == Lambert()
    classic = Phong(kd=0.2, ks=0.5, exponent=10.0, form="classic")
    assert S.parse_spec("ggx", like=classic) == Microfacet(distribution="ggx")
    # What the spec sets wins.
    assert S.parse_spec("ggx:kd=0,fresnel.type=schlick,fresnel.f0=0.5", like=BlinnPhong()) == Microfacet(
        distribution="ggx", kd=0.0, fresnel=Schlick(0.5))


def test_the_cli_inherits_by_default_and_not_with_inherit_none(tmp_path, monkeypatch):
    seen = []
    monkeypatch.setattr(F, "save_figure", lambda fig, out, **kw: seen.append(fig) or out)
    assert main(["plot", "blinn-phong", "--exponent", "50", "--compare", "ggx:alpha=0.2",
                 "--out", str(tmp_path / "a.png")]) == 0
    assert main(["plot", "blinn-phong", "--exponent", "50", "--compare", "ggx:alpha=0.2", "--inherit", "none",
                 "--out", str(tmp_path / "b.png")]) == 0
    inherited, bare = (" ".join(t.get_text() for t in fig.legends[0].get_texts()) for fig in seen)
    assert "fresnel=schlick(f0=0.3)" in inherited and "kd=0.5" in seen[0].get_suptitle()
    assert "fresnel=dielectric(eta=1.5)" in bare


# --- directions -----------------------------------------------------------------------------------

def test_theta_in_is_the_older_name_of_theta_view():
    old = F.polar_slice(MIXED, theta_in_deg=30.0)
    new = F.polar_slice(MIXED, theta_view_deg=30.0)
    for a, b in zip(old.axes[0].get_lines(), new.axes[0].get_lines()):
        assert np.array_equal(a.get_ydata(), b.get_ydata(), equal_nan=True)
    assert "θ_view = 30°" in new.get_suptitle()


def test_the_deprecated_option_still_works_and_says_so_in_one_line(tmp_path, capsys):
    out = tmp_path / "p.png"
    assert main(["plot", "phong", "--theta-in", "30", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert err == "brdfkit plot: note: --theta-in is deprecated: it sets the view direction; use --theta-view\n"
    assert out.exists()


def test_theta_light_moves_the_spheres_light():
    fig = F.plot([Lambert(0.8)], "sphere", theta_light_deg=70.0)
    assert "θ_light = 70°" in fig.get_suptitle()


# --- lit sphere exposure --------------------------------------------------------------------------

def test_auto_exposure_leaves_under_a_thousandth_of_the_pixels_clipped():
    models = [BlinnPhong(kd=0.5, ks=0.9, exponent=300.0), Microfacet(distribution="ggx", alpha=0.05, kd=0.5)]
    spheres = [D.lit_sphere_data(m, size=160) for m in models]
    # The old default, 0 stops, clips these highlights ...
    assert F.clipped_fraction(spheres, 0.0) > 0.001
    exposure = D.auto_exposure(spheres)
    assert F.clipped_fraction(spheres, exposure) < 0.001
    # ... and auto is not merely dark: the brightest pixel lands within 1/100 stop of 1.
    peak = max(float(s.radiance.max()) for s in spheres)
    assert 2.0 ** -0.01 <= peak * 2.0 ** exposure <= 1.0
    fig = F.lit_sphere(models, size=160)
    title = " ".join(fig.get_suptitle().split())
    assert f"exposure {exposure:+.2f} stops (auto" in title and "0 % of pixels clipped" in title


def test_a_given_exposure_is_used_and_its_clipping_stated():
    fig = F.lit_sphere([BlinnPhong(kd=0.5, ks=0.9, exponent=300.0)], exposure=0.0, size=64)
    title = " ".join(fig.get_suptitle().split())
    assert "exposure +0.00 stops (given)" in title and "0 % of pixels" not in title


# --- θh/θd mask -----------------------------------------------------------------------------------

#: exp(x) is 0 in float64 for x below this (the log of half the smallest subnormal, 2^-1075).
EXP_UNDERFLOW = -1075.0 * math.log(2.0)


def test_the_slice_mask_is_f_below_f_floor_and_beckmanns_zero_band_is_where_d_underflows():
    alpha = 0.3
    model = Microfacet(distribution="beckmann", alpha=alpha)
    s = D.half_diff_slice_data(model, channel="luminance")
    floor = D.log_floor(float(s.values.max()), D.SLICE_LOG_DECADES)
    codes = D.half_diff_mask(s, floor)
    f = D.channel_values(model.eval(l=s.l, v=s.v), "luminance")
    assert np.array_equal(codes == D.BELOW_FLOOR, f < floor)
    assert not (codes == D.BELOW_HORIZON).any()  # φd = 90° keeps both directions up
    # The band the old plot left grey: f is exactly 0 where exp(−tan²θh/α²) in Beckmann's D underflows.
    th = np.radians(s.theta_h_deg)
    underflow = -np.tan(th) ** 2 / alpha ** 2 < EXP_UNDERFLOW
    assert math.degrees(math.atan(alpha * math.sqrt(-EXP_UNDERFLOW))) == pytest.approx(83.0, abs=0.1)
    assert np.array_equal(np.all(s.values == 0.0, axis=0), underflow)
    assert np.all(s.values[:, ~underflow] > 0.0)


def test_the_slice_masks_below_the_horizon_where_theta_h_plus_theta_d_reaches_90():
    # At φd = 0, l and v lie in the plane of h: their angles from the normal are θh + θd and |θh − θd|.
    s = D.half_diff_slice_data(Lambert(0.5), phi_d_deg=0.0, n=30)
    codes = D.half_diff_mask(s, D.log_floor(float(s.values.max()), D.SLICE_LOG_DECADES))
    th, td = np.meshgrid(s.theta_h_deg, s.theta_d_deg, indexing="xy")
    # (Where θh + θd is 90° to rounding, l lies in the surface and rounding picks the side.)
    assert np.all(codes[th + td > 90.0 + 1e-9] == D.BELOW_HORIZON)
    assert np.all(codes[th + td < 90.0 - 1e-9] == D.SHOWN)  # Lambert is flat: nothing else is masked
    assert (th + td > 90.0 + 1e-9).sum() > 0.4 * th.size


def test_the_slice_figure_masks_those_pixels_and_says_what_they_are():
    model = Microfacet(distribution="beckmann", alpha=0.3)
    fig = F.half_diff_slice(model)
    image = fig.axes[0].get_images()[0]
    s = D.half_diff_slice_data(model)
    floor = D.log_floor(float(s.values.max()), D.SLICE_LOG_DECADES)
    assert np.array_equal(np.ma.getmaskarray(image.get_array()), s.values < floor)
    assert image.norm.vmin == pytest.approx(floor)
    (text,) = [" ".join(t.get_text().split()) for t in fig.legends[0].get_texts()]
    assert f"f < f_floor = 10⁻⁶ × peak = {floor:.3g} 1/sr" in text
    assert "f = 0 in float64 beyond θh ≈ 83°" in text


def test_a_tight_save_of_the_polar_slice_adds_no_blank_band(tmp_path):
    # The report saves with bbox_inches="tight"; the polar axes' square box (twice the half disc's
    # height) must not count, or a blank band appears above the title.
    import struct

    fig = F.polar_slice(MIXED, theta_in_deg=45.0)  # the report's call
    path = tmp_path / "p.png"
    fig.savefig(path, dpi=100, bbox_inches="tight", pad_inches=0.0)
    width, height = struct.unpack(">II", path.read_bytes()[16:24])
    assert height <= round(fig.get_figheight() * 100) + 1 and width <= round(fig.get_figwidth() * 100) + 1
    assert height >= 0.9 * fig.get_figheight() * 100  # ... nor is anything cut off


@pytest.mark.parametrize("call, message", [
    (lambda: F.lit_sphere(Lambert(0.5), exposure="bright"), r"exposure='bright': expected 'auto' or a finite number"),
    (lambda: F.lit_sphere(Lambert(0.5), exposure=1e9), r"exposure=1000000000.0: expected 'auto' or a finite"),
    (lambda: F.polar_slice(Lambert(0.5), radius="cube"), r"radius: expected one of auto, linear, log, normalised"),
    (lambda: F.lobe_3d(Lambert(0.5), theta_view_deg=95.0), r"theta_view_deg: expected a number in \[0, 89.5\]"),
    (lambda: F.plot(Lambert(0.5), "sphere", theta_light_deg=181.0), r"light_theta_deg: expected a number in \[0, 180\]"),
])
def test_bad_values_of_the_new_arguments_name_them(call, message):
    with pytest.raises(UserError, match=message):
        call()
