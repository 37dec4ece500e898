"""The regression kit's files are brdfkit's one render layout: a failed check's obtained and reference
EXRs and a snapshot carry their variance layer and a header saying what rendered them, and EXRs of
either store layout are read back with their variance and spp."""

from __future__ import annotations

import numpy as np
import pytest

from brdfkit.io import read_exr_layers, read_render
from brdfkit.testing import ReferenceMismatch, RegressionStore, Rendered, assert_matches_reference, load_image


def _pair():
    rng = np.random.default_rng(3)
    image = (0.2 + 0.6 * rng.random((8, 10, 3))).astype(np.float32)
    variance = np.full(image.shape, 1e-4, dtype=np.float32)
    obtained = Rendered(1.5 * image, variance, "obtained", {"renderer": "local", "spp": 16, "seed": 5,
                                                           "pixel_sampling": "box"})
    reference = Rendered(image, variance, "reference", {"integrator": "path", "spp": 64, "seed": 0, "max_depth": 2,
                                                        "variant": "llvm_ad_rgb", "effects": {"spectral": False}})
    return obtained, reference


def test_a_failed_checks_images_and_a_snapshot_are_in_the_one_layout(tmp_path):
    obtained, reference = _pair()
    with pytest.raises(ReferenceMismatch):
        assert_matches_reference(obtained, reference, name="case", results=tmp_path / "results")
    folder = tmp_path / "results" / "case"
    got, ref = read_render(folder / "obtained.exr"), read_render(folder / "reference.exr")
    assert set(read_exr_layers(folder / "obtained.exr")) == {"", "variance"}
    assert np.array_equal(got.image, obtained.image) and np.array_equal(got.variance, obtained.variance)
    assert (got.header.renderer, got.header.spp, got.header.seed) == ("local", 16, 5)
    assert (ref.header.renderer, ref.header.spp, ref.header.max_depth, ref.header.spectral) == ("mitsuba", 64, 2, False)
    # Read back as a check's input, the file brings the spp its variance was estimated from.
    assert load_image(folder / "obtained.exr").meta == {"spp": 16, "pixel_sampling": "box"}

    store = RegressionStore(tmp_path / "store", mode="regen")
    path = store.write_snapshot("test_it.py::test_x", obtained)
    assert read_render(path).header.spp == 16 and read_render(path).header.renderer == "local"
    back = store.read_snapshot("test_it.py::test_x")
    assert np.array_equal(back.image, obtained.image) and np.array_equal(back.variance, obtained.variance)


def test_a_stored_reference_of_the_older_layout_is_an_input_with_its_variance_and_spp(tmp_path):
    from layouts import write_two_file_reference

    _, reference = _pair()
    image_path, _ = write_two_file_reference(tmp_path / "tiny-0123456789abcdef-spp64-seed0.json", reference.image,
                                             reference.variance, reference.meta)
    loaded = load_image(image_path)
    assert np.array_equal(loaded.variance, reference.variance)
    assert loaded.meta == {"spp": 64, "pixel_sampling": "box"}
