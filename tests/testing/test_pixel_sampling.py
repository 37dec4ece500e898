"""Pixel sampling (box | centre) and edges (include | exclude) of a regression check, the spp a check
needs, and the store's lock files."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from brdfkit.errors import UserError
from brdfkit.testing import match_reference
from brdfkit.testing.decision import UnknownSampleCount


@pytest.fixture(scope="module")
def sphere():
    from brdfkit.scene import load_scene

    return load_scene("sphere-point")


def _centre_radiance(scene, xs, ys):
    """sphere-point's radiance along the camera ray through pixel centres (xs + ½, ys + ½), in closed
    form: brdfkit's normalised Phong under a point light, the camera looking down −z from (0, 0, 4)."""
    cam, light = scene.camera, scene.lights[0]
    w, h = cam.width, cam.height
    t = math.tan(math.radians(cam.fov_deg) / 2)
    px, py = (np.asarray(xs) + 0.5) / w * 2 - 1, 1 - (np.asarray(ys) + 0.5) / h * 2
    d = np.stack([px * t, py * t * h / w, -np.ones_like(px)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    eye = np.array([0.0, 0.0, 4.0])
    b = d @ eye
    hit = -b - np.sqrt(b * b - (eye @ eye - 1.0))
    p = eye + hit[:, None] * d
    n, v = p, -d
    to_l = np.array([2.0, 3.0, 4.0]) - p
    r2 = (to_l**2).sum(axis=-1)
    l = to_l / np.sqrt(r2)[:, None]
    cos = (n * l).sum(axis=-1)
    rv = np.clip((((2 * cos)[:, None] * n - l) * v).sum(axis=-1), 0, None)
    f = 0.5 / np.pi + 0.3 * 32 / (2 * np.pi) * rv**30
    return f * cos * 30.0 / r2


@pytest.mark.slow
def test_a_centre_reference_estimates_the_radiance_through_each_pixel_centre(sphere, tmp_path):
    from brdfkit.render.references import find_sidecars, get_reference, read_sidecar, reference_key, expected_meta

    centre = get_reference(sphere, spp=4, max_depth=-1, seed=0, store=tmp_path, progress=False,
                           pixel_sampling="centre")
    box = get_reference(sphere, spp=4, max_depth=-1, seed=0, store=tmp_path, progress=False)
    # Another stored reference, under its own key, that says what it is.
    assert centre.path != box.path and read_sidecar(centre.path)["pixel_sampling"] == "centre"
    assert "pixel_sampling" not in read_sidecar(box.path)
    key = reference_key(expected_meta(sphere, spp=4, max_depth=-1, seed=0, pixel_sampling="centre"))
    assert find_sidecars(tmp_path, key) == [centre.path]
    assert not list(tmp_path.glob(".*.lock")), "no lock file once the writes are done"
    # Every sample of a pixel goes through its centre: a point light on a convex sphere is then exact.
    ys, xs = np.nonzero(centre.image[..., 0] > 0)
    # float32 against float64: 2e-4 relative, and 1e-7 absolute near the terminator (cos → 0)
    np.testing.assert_allclose(centre.image[ys, xs, 0], _centre_radiance(sphere, xs, ys), rtol=2e-4, atol=1e-7)
    assert float(centre.variance.max()) < 1e-6 * float(centre.image.max()) ** 2
    # The box reference averages over the pixel: it differs at the silhouette, where the centre does not.
    assert float(box.variance.max()) > 1e-4
    from brdfkit.render.references import remove_reference

    remove_reference(box.path)  # removing one leaves no lock file either
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_edge_pixels_are_the_pixels_the_silhouette_crosses(sphere):
    from brdfkit.render.pixels import scene_edge_pixels

    edges = scene_edge_pixels(sphere)
    cam = sphere.camera
    # The silhouette's radius in pixels: the sphere (radius 1, distance 4) subtends asin(1/4).
    radius = math.tan(math.asin(0.25)) / math.tan(math.radians(cam.fov_deg) / 2) * cam.width / 2
    yy, xx = np.mgrid[0:cam.height, 0:cam.width] + 0.5
    dist = np.hypot(xx - cam.width / 2, yy - cam.height / 2) - radius
    assert edges.any() and np.all(np.abs(dist[edges]) < 0.75)  # within half a pixel's diagonal
    assert np.all(edges[np.abs(dist) < 0.3])  # and every pixel the circle clearly crosses


def test_edges_exclude_leaves_out_the_edge_mask_and_needs_one():
    rng = np.random.default_rng(1)
    ref = rng.uniform(0.5, 1.0, (16, 16, 3)).astype(np.float32)
    var = np.full_like(ref, 1e-4)
    img = ref.copy()
    img[:, 8] += 1.0  # a column far off: a silhouette drawn one pixel wide of the reference's
    edge = np.zeros((16, 16), bool)
    edge[:, 8] = True
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnknownSampleCount)
        assert not match_reference(img, ref, variance=var).passed
        v = match_reference(img, ref, variance=var, edges="exclude", edge_mask=edge)
        assert v.passed and "16 edge pixels left out" in v.rule_text
        with pytest.raises(UserError, match="edges='exclude': needs the reference's coverage"):
            match_reference(img, ref, variance=var, edges="exclude")
    with pytest.raises(UserError, match="pixel_sampling='middle'"):
        match_reference(img, ref, variance=var, pixel_sampling="middle")
    with pytest.raises(UserError, match="edges='none'"):
        match_reference(img, ref, variance=var, edges="none")


def test_a_check_refuses_a_reference_of_other_pixels():
    from brdfkit.testing.check import check_images
    from brdfkit.testing.inputs import Rendered

    ref = Rendered(np.ones((4, 4, 3), np.float32), np.full((4, 4, 3), 1e-4, np.float32), "stored",
                   {"scene_hash": "x", "spp": 64})  # a brdfkit reference naming no pixel sampling: box
    obtained = Rendered(np.ones((4, 4, 3), np.float32))
    with pytest.raises(UserError, match="estimates 'box' pixels"):
        check_images(obtained, ref, name="t", results=None, pixel_sampling="centre")
    assert check_images(obtained, ref, name="t", results=None).passed


def test_a_variance_without_its_spp_is_warned_about_in_one_line():
    ref = np.ones((8, 8, 3), np.float32)
    var = np.full_like(ref, 1e-4)
    with pytest.warns(UnknownSampleCount) as caught:
        match_reference(ref, ref, variance=var, reference_spp=1024, test_variance=var)
    assert len(caught) == 1 and "test_spp=N" in str(caught[0].message) and "\n" not in str(caught[0].message)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnknownSampleCount)
        match_reference(ref, ref, variance=var, reference_spp=1024, test_variance=var, test_spp=4)


def test_the_spp_travels_in_the_header_of_an_exr_brdfkit_renders(tmp_path):
    from brdfkit.io import write_exr_layers
    from brdfkit.testing import load_image

    img = np.ones((4, 4, 3), np.float32)
    write_exr_layers(tmp_path / "x.exr", {"radiance": img, "variance": img * 1e-4}, attributes={"spp": 16})
    assert load_image(tmp_path / "x.exr").meta["spp"] == 16
    write_exr_layers(tmp_path / "y.exr", {"radiance": img, "variance": img * 1e-4})
    assert "spp" not in load_image(tmp_path / "y.exr").meta


def test_the_pooling_window_holds_enough_samples_at_every_spp():
    from brdfkit.compare.noise import VERDICT_MIN_POOLED_SAMPLES, VERDICT_POOL_RADIUS, verdict_pool_radius

    assert verdict_pool_radius(None) == VERDICT_POOL_RADIUS and verdict_pool_radius(4096) == VERDICT_POOL_RADIUS
    for spp in (2, 3, 4, 8, 16):
        r = verdict_pool_radius(spp)
        assert (2 * r + 1) ** 2 * spp >= VERDICT_MIN_POOLED_SAMPLES > (2 * r - 1) ** 2 * spp or r == VERDICT_POOL_RADIUS
    assert verdict_pool_radius(2) == 2 and verdict_pool_radius(4) == 1
    assert verdict_pool_radius(2, 0) == 0  # pooling switched off stays off


def test_local_transport_note_names_interreflection():
    from brdfkit.testing.plugin import local_transport_note

    assert "interreflection" in local_transport_note("cornell-box", -1)
    assert "no interreflection" in local_transport_note("sphere-point", -1)


def test_builtin_example_sweeps_by_name(capsys):
    from brdfkit.cli import main
    from brdfkit.sweep.spec import example_names, load_spec

    assert "blinn-phong-vs-ggx" in example_names()
    assert load_spec("blinn-phong-vs-ggx").name == "blinn-phong-vs-ggx"
    assert main(["sweep", "--list"]) == 0
    assert "blinn-phong-vs-ggx" in capsys.readouterr().out
    assert main(["sweep", "no-such-sweep"]) == 2
    assert "brdfkit sweep --list" in capsys.readouterr().err


@pytest.mark.slow
def test_render_and_compare_state_the_pixel_sampling(tmp_path, capsys):
    from brdfkit.cli import main

    for name, seed in (("a", "1"), ("b", "2")):
        assert main(["render", "sphere-point", "--renderer", "mitsuba", "--spp", "16", "--seed", seed,
                     "--pixel-sampling", "centre", "-o", str(tmp_path / f"{name}.exr")]) == 0
    a, b = str(tmp_path / "a.exr"), str(tmp_path / "b.exr")
    capsys.readouterr()
    # Two centre renders agree; their spp (16, from the headers) gives the t-test its degrees of freedom.
    assert main(["compare", a, b, "--pixel-sampling", "centre", "--fail-on", "verdict"]) == 0
    assert "Student's t from 16 and 16 spp" in capsys.readouterr().out
    # Checked as box pixels, the reference's header refuses, in one line.
    assert main(["compare", a, b, "--fail-on", "verdict"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "estimates 'centre' pixels" in err
    assert main(["compare", a, b, "--pixel-sampling", "centre", "--edges", "exclude", "--scene", "sphere-point",
                 "--json"]) == 0
    from brdfkit.render.pixels import scene_edge_pixels
    from brdfkit.scene import load_scene

    left_out = int(scene_edge_pixels(load_scene("sphere-point")).sum())
    assert left_out > 0 and f'"edge_pixels_left_out": {left_out}' in capsys.readouterr().out
