"""The figures draw the data they claim to, and the files they write are valid and whole."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from brdfkit.brdf import BlinnPhong, Lambert, Microfacet, Phong
from brdfkit.display import display
from brdfkit.errors import UserError
from brdfkit.plot import data as D
from brdfkit.plot import figures as F

LAMBERT = Lambert((0.8, 0.5, 0.2))
PHONG = Phong(kd=0.2, ks=0.6, exponent=40.0)
GGX = Microfacet(distribution="ggx", alpha=0.2)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _curves(fig: Figure) -> list:
    """The model curves of a figure's first axes (lines that carry a model's label)."""
    return [ln for ln in fig.axes[0].get_lines() if not ln.get_label().startswith("_")
            and "energy" not in ln.get_label()]


def test_polar_figure_draws_eval_along_the_plane():
    fig = F.polar_slice([LAMBERT, PHONG], theta_view_deg=30.0, channel="G", radius="linear")
    lines = _curves(fig)
    # Lambert and Phong share no parameter: each label is the model's whole label.
    assert [ln.get_label() for ln in lines] == [F.model_label(LAMBERT), F.model_label(PHONG)]
    for ln, model in zip(lines, (LAMBERT, PHONG)):
        theta = np.asarray(ln.get_xdata())
        l = np.stack([np.sin(theta), 0 * theta, np.cos(theta)], axis=-1)
        v = np.array([-math.sin(math.radians(30.0)), 0.0, math.cos(math.radians(30.0))])
        assert np.asarray(ln.get_ydata()) == pytest.approx(model.eval(l=l, v=v)[:, 1], rel=1e-12)
    # The Lambert curve is the circle of radius albedo/π.
    assert np.asarray(lines[0].get_ydata()) == pytest.approx(np.full(len(theta), 0.5 / math.pi))
    assert fig.legends, "several models get a legend"


def test_polar_log_scale_and_cosine():
    fig = F.polar_slice(PHONG, theta_view_deg=20.0, log=True, cos=True)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    (line,) = _curves(fig)
    s = D.polar_slice_data(PHONG, theta_view_deg=20.0, cos=True)
    assert np.asarray(line.get_ydata()) == pytest.approx(s.values, rel=1e-12)
    lo, hi = ax.get_ylim()
    assert lo == pytest.approx(s.values.max() * 10 ** -F.LOG_DECADES) and hi > s.values.max()
    assert "f·cos θ_l (1/sr)" in fig.get_suptitle() and "log scale" in fig.get_suptitle()
    # One model: the title names it and its parameters (wrapped to the figure's width).
    assert F.model_label(PHONG) in " ".join(fig.get_suptitle().split())


def test_model_label_names_model_and_parameters():
    assert F.model_label(PHONG) == "phong (kd=0.2, ks=0.6, exponent=40, form=normalized)"
    assert F.model_label(LAMBERT) == "lambert (albedo=(0.8, 0.5, 0.2))"
    assert "fresnel=dielectric(eta=1.5)" in F.model_label(GGX)
    assert all(len(line) <= 30 for line in F.model_label(GGX, width=30).splitlines())


def test_lobe_3d_figure_has_3d_axes_and_log_radius():
    fig = F.lobe_3d([LAMBERT, GGX], theta_view_deg=40.0)
    assert fig.axes[0].name == "3d"
    assert "1/sr" in fig.axes[0].get_xlabel()
    r = np.array([1e-6, 1e-3, 1.0, 10.0])
    # log10(r / floor) with the floor LOG_DECADES below the peak; values under the floor sit at 0.
    assert F.lobe_radius(r, log=True, peak=10.0) == pytest.approx([0.0, 0.0, 3.0, 4.0])  # floor 1e-3
    assert F.lobe_radius(r, log=False, peak=10.0) is r
    assert F.lobe_radius(r, scale="normalised", peak=10.0) == pytest.approx(r / 10.0)


@pytest.mark.slow
def test_slice_figure_images_are_the_data_on_a_shared_log_scale():
    fig = F.half_diff_slice([LAMBERT, GGX], channel="luminance")
    images = [ax.get_images()[0] for ax in fig.axes if ax.get_images()]
    assert len(images) == 2
    for im, model in zip(images, (LAMBERT, GGX)):
        expected = D.half_diff_slice_data(model, channel="luminance").values
        assert np.asarray(im.get_array()) == pytest.approx(expected, rel=1e-12)
        assert isinstance(im.norm, LogNorm)
        assert im.get_extent() == [0.0, 90.0, 0.0, 90.0]
    assert images[0].norm is images[1].norm
    assert any("1/sr" in ax.get_ylabel() for ax in fig.axes)  # the colour bar


def test_albedo_figure_marks_one_and_plots_the_curves():
    fig = F.albedo_curve([LAMBERT, PHONG], channel="R")
    ax = fig.axes[0]
    (one,) = [ln for ln in ax.get_lines() if "energy" in ln.get_label()]
    assert list(one.get_ydata()) == [1.0, 1.0]
    lambert, phong = _curves(fig)
    # Lambert's curve is its albedo, to the accuracy the hemisphere toolbox states for its quadrature.
    assert np.asarray(lambert.get_ydata()) == pytest.approx(np.full(len(D.ALBEDO_THETAS_DEG), 0.8), rel=1e-6)
    expected = D.albedo_curve_data(PHONG, channel="R").albedo
    assert np.asarray(phong.get_ydata()) == pytest.approx(expected, rel=1e-12)
    assert "unitless" in ax.get_ylabel() and "deg" in ax.get_xlabel()
    assert "quadrature" in ax.get_title()


def test_lit_sphere_figure_shows_the_display_transform_of_the_radiance():
    fig = F.lit_sphere([LAMBERT, BlinnPhong(exponent=80.0)], exposure=-1.0, size=24)
    images = [ax.get_images()[0] for ax in fig.axes]
    sphere = D.lit_sphere_data(LAMBERT, size=24)
    assert np.asarray(images[0].get_array()) == pytest.approx(display(sphere.radiance, exposure=-1.0))
    assert "W/m²" in fig.get_suptitle()
    with pytest.raises(UserError, match="exposure"):
        F.lit_sphere(LAMBERT, exposure=1e9)


def test_plot_dispatches_every_kind_and_rejects_others():
    assert set(F.KINDS) == {"polar", "lobe3d", "slice", "sphere", "albedo", "all"}
    with pytest.raises(UserError, match="kind: expected one of polar, lobe3d, slice, sphere, albedo, all, got 'pie'"):
        F.plot(LAMBERT, "pie")
    with pytest.raises(UserError, match=r"models\[1\]: expected a brdfkit BRDF, got str"):
        F.plot([LAMBERT, "ggx"], "polar")


@pytest.fixture(scope="module")
def all_figure() -> Figure:
    """Every kind on one page (built once: the formats below only differ in how it is written)."""
    return F.all_plots([LAMBERT, GGX], log=True)


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".png", ".svg", ".pdf"])
def test_all_plots_saved_in_each_format_is_valid(tmp_path, suffix, all_figure):
    path = F.save_figure(all_figure, tmp_path / f"all{suffix}")
    data = path.read_bytes()
    if suffix == ".png":
        assert data.startswith(PNG_SIGNATURE)
    elif suffix == ".svg":
        root = ET.fromstring(data)
        assert root.tag.endswith("svg")
    else:
        assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
    assert [p.name for p in tmp_path.iterdir()] == [f"all{suffix}"], "no temporary file is left behind"


def test_a_failed_save_leaves_the_old_file_and_no_partial_one(tmp_path, monkeypatch):
    out = tmp_path / "lobes.png"
    out.write_bytes(b"old")
    fig = F.polar_slice(LAMBERT)

    def broken(path, **kwargs):
        with open(path, "wb") as fh:
            fh.write(PNG_SIGNATURE)  # half a file, then the failure
        raise RuntimeError("disk full")

    monkeypatch.setattr(fig, "savefig", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        F.save_figure(fig, out)
    assert out.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["lobes.png"]


def test_save_rejects_unknown_formats(tmp_path):
    with pytest.raises(UserError,
                       match=r"out .*x\.jpg: expected a file name ending in \.png or \.svg or \.pdf, got '\.jpg'"):
        F.save_figure(F.polar_slice(LAMBERT), tmp_path / "x.jpg")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("kind", ["polar", "lobe3d", "slice"])
def test_a_black_model_plots_on_a_log_scale_without_warnings(kind, tmp_path):
    # f = 0 everywhere: no log(0), no empty colour range; the pytest config turns warnings into errors.
    F.save_figure(F.plot(Lambert(0.0), kind, log=True), tmp_path / "black.png")
    assert (tmp_path / "black.png").read_bytes().startswith(PNG_SIGNATURE)


def test_package_exports_resolve_and_defer_matplotlib():
    import subprocess
    import sys

    import brdfkit.plot as P
    from brdfkit.plot import spec as S

    # Each lazily exported name is the very object of the module that defines it, and nothing else is exported.
    expected = {"CHANNELS": D.CHANNELS, "FORMATS": F.FORMATS, "KINDS": F.KINDS, "albedo_curve": F.albedo_curve,
                "all_plots": F.all_plots, "half_diff_slice": F.half_diff_slice, "lit_sphere": F.lit_sphere,
                "lobe_3d": F.lobe_3d, "model_label": F.model_label, "plot": F.plot, "polar_slice": F.polar_slice,
                "save_figure": F.save_figure, "parse_spec": S.parse_spec}
    assert sorted(P.__all__) == sorted(expected)
    for name, obj in expected.items():
        assert getattr(P, name) is obj, name
    with pytest.raises(AttributeError, match="has no attribute 'lobe3d'"):
        P.lobe3d  # noqa: B018 (the attribute access is the test)
    # `brdfkit --help` imports every subcommand: the plot command must not pull matplotlib in.
    code = "import sys, brdfkit.plot, brdfkit.cli.plot; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "False", out.stderr
