"""References that converge (brdfkit.render.converge): the criterion met and not met, fireflies found from the
per-sample moments, the sidecar's convergence table, and bad settings as one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from brdfkit.errors import UserError
from brdfkit.render import converge as C
from brdfkit.render import references as R
from brdfkit.scene import load_scene
from scenes import tiny_scene_toml

REPO = Path(__file__).resolve().parents[2]
#: Small rounds for small scenes: two batches of 8 spp first, a budget of 32 spp.
SMALL = dict(batch_spp=8, start_spp=16, max_spp=32)
LOOSE = C.Criterion(flip_halves=0.9, rel_stderr=10.0, fireflies=10_000, **SMALL)
STRICT = C.Criterion(flip_halves=1e-6, rel_stderr=1e-6, **SMALL)


def tiny_scene(folder: Path):
    path = folder / "tiny.toml"
    path.write_text(tiny_scene_toml(width=24, height=16, radius=0.8, light="area",
                                    material='{ model = "lambert", albedo = [0.8, 0.3, 0.2] }',
                                    ground='{ model = "lambert", albedo = 0.5 }'))
    return load_scene(path)


# --- the criterion, met and not met -------------------------------------------------------------------


def test_a_loose_criterion_is_met_in_the_first_round_and_stored_as_converged(tmp_path):
    scene = tiny_scene(tmp_path)
    store = tmp_path / "store"
    ref = R.get_reference(scene, converge=LOOSE, max_depth=3, store=store)
    conv = ref.meta["convergence"]
    assert conv["converged"] and not conv["budget_exhausted"]
    assert ref.meta["spp"] == conv["spp"] == LOOSE.start_spp and len(conv["rounds"]) == 1
    assert ref.path.name.endswith(f"-spp{LOOSE.start_spp}-seed0.json")
    v = conv["values"]
    assert 0 < v["flip_halves"] <= LOOSE.flip_halves and 0 < v["rel_stderr"] <= LOOSE.rel_stderr
    assert v["covered_pixels"] > 0
    assert conv["batches"]["count"] == LOOSE.start_spp // LOOSE.batch_spp
    assert ref.meta["passes"] == conv["batches"]["count"] * conv["batches"]["passes"]
    assert "converged at 16 spp" in R.convergence_line(ref.meta)


def test_a_strict_criterion_spends_the_budget_and_is_stored_marked_not_converged(tmp_path):
    scene = tiny_scene(tmp_path)
    store = tmp_path / "store"
    ref = R.get_reference(scene, converge=STRICT, max_depth=3, store=store)
    conv = ref.meta["convergence"]
    assert not conv["converged"] and conv["budget_exhausted"]
    assert ref.meta["spp"] == conv["spp"] == STRICT.max_spp
    assert [r["spp"] for r in conv["rounds"]] == [16, 32]  # doubled each round until the budget
    assert conv["rounds"][1]["flip_halves"] > STRICT.flip_halves
    assert R.convergence_line(ref.meta).startswith("NOT converged (budget 32 spp spent)")
    # More samples, less noise: the second round's relative standard error is below the first's.
    assert conv["rounds"][1]["rel_stderr"] < conv["rounds"][0]["rel_stderr"]
    # What is stored is found again at the spp it reached, and not rendered twice.
    again = R.get_reference(scene, converge=STRICT, max_depth=3, store=store, render_if_missing=False)
    assert again.path == ref.path and np.array_equal(again.image, ref.image)


def test_the_batches_are_the_render_of_their_seeds_combined(tmp_path):
    """Unbiased and reproducible: the reference is every batch's samples with equal weight — exactly the
    service's renders of the batch seeds, combined by their moments."""
    from brdfkit.render.moments import combine
    from brdfkit.render.service import Method, render

    scene = tiny_scene(tmp_path)
    ref = R.render_reference(scene, converge=LOOSE, max_depth=3, seed=1)
    method = Method.mitsuba(max_depth=3, aovs=False)
    parts = [render(scene, method, spp=LOOSE.batch_spp, seed=C.batch_seed(1, b)).moments for b in range(2)]
    both = combine(parts[0], parts[1])
    assert np.allclose(ref.image, both.image, rtol=1e-6, atol=1e-7)
    assert np.allclose(ref.variance, both.variance, rtol=1e-5, atol=1e-9)
    # Seeds 0 and 1 draw disjoint samples.
    seeds0 = set(R.reference_pass_seeds({**ref.meta, "seed": 0}))
    assert seeds0.isdisjoint(R.reference_pass_seeds(ref.meta))


# --- fireflies ------------------------------------------------------------------------------------------


def _moments(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mean, variance of the mean) of per-pixel samples ``(N, H, W, 3)``, as the moment estimator forms them."""
    n = samples.shape[0]
    m1 = samples.mean(axis=0)
    m2 = (samples**2).mean(axis=0)
    return m1.astype(np.float32), (np.maximum(m2 - m1**2, 0) / (n - 1)).astype(np.float32)


def test_a_planted_heavy_tailed_pixel_is_found_and_a_smooth_image_has_none():
    rng = np.random.default_rng(7)
    n = 256
    smooth = rng.normal(0.4, 0.1, size=(n, 20, 30, 3))
    mean, var = _moments(smooth)
    assert not C.fireflies(mean, var, exposure=0.0).any()
    planted = smooth.copy()
    planted[17, 6, 11] += 60.0  # one sample 150× the pixel's mean: it dominates the pixel's sum
    mean, var = _moments(planted)
    ff = C.fireflies(mean, var, exposure=0.0)
    assert np.argwhere(ff).tolist() == [[6, 11]]


def test_a_silhouette_is_not_a_firefly():
    """A pixel half covered by a bright surface over a black background has a large variance against its
    background neighbours, but bounded (each sample is 0 or the surface): not heavy-tailed at the suite's spp."""
    rng = np.random.default_rng(3)
    n = 4096
    img = np.zeros((n, 12, 12, 3))
    img[:, :, :6] = rng.normal(0.5, 0.02, size=(n, 12, 6, 3))  # lit surface on the left
    hit = rng.random((n, 12)) < 0.5  # column 6: half the samples hit the surface
    img[:, :, 6] = np.where(hit[..., None], 0.5, 0.0)
    mean, var = _moments(img)
    assert not C.fireflies(mean, var, exposure=0.0).any()
    # ... while one rare, bright sample in that same column is one.
    img[5, 3, 6] = 400.0
    mean, var = _moments(img)
    assert np.argwhere(C.fireflies(mean, var, exposure=0.0)).tolist() == [[3, 6]]


def test_a_firefly_keeps_a_reference_from_converging():
    rng = np.random.default_rng(11)
    samples = rng.normal(0.4, 0.01, size=(64, 16, 16, 3))
    crit = C.Criterion(flip_halves=1.0, rel_stderr=1.0, batch_spp=16, start_spp=32, max_spp=64)
    mean, var = _moments(samples)
    halves = _moments(samples[0::2])[0], _moments(samples[1::2])[0]
    assert C.measure(mean, var, *halves, spp=64, criterion=crit).converged
    samples[3, 8, 8] += 80.0
    mean, var = _moments(samples)
    halves = _moments(samples[0::2])[0], _moments(samples[1::2])[0]
    m = C.measure(mean, var, *halves, spp=64, criterion=crit)
    assert m.fireflies == 1 and m.firefly_pixels == [[8, 8]] and not m.converged


# --- the sidecar ----------------------------------------------------------------------------------------


def test_sidecar_round_trip_and_which_criterion_a_stored_reference_serves(tmp_path):
    scene = tiny_scene(tmp_path)
    store = tmp_path / "store"
    ref = R.get_reference(scene, converge=STRICT, max_depth=3, store=store)
    loaded = R.load_reference(ref.path)
    assert loaded.meta["convergence"] == ref.meta["convergence"]
    assert C.Criterion.from_meta(loaded.meta["convergence"]["criterion"]) == STRICT
    assert np.array_equal(loaded.image, ref.image) and np.array_equal(loaded.variance, ref.variance)
    assert not R.stale_reasons(ref.path, scene)
    # The content key is that of a fixed-spp reference of the same scene and settings: spp is in the name.
    assert ref.meta["key"] == R.reference_key(R.expected_meta(scene, spp=16, max_depth=3, seed=0))
    find = lambda c: R.find_reference(scene, converge=c, max_depth=3, store=store)  # noqa: E731
    assert find(STRICT).path == ref.path
    # Other thresholds: not this reference.  A larger budget than the one it spent unconverged: not either.
    assert find(C.Criterion(flip_halves=0.5, rel_stderr=1e-6, **SMALL)) is None
    assert find(C.Criterion(flip_halves=1e-6, rel_stderr=1e-6, batch_spp=8, start_spp=16, max_spp=64)) is None
    # A fixed-spp lookup does not take it for a 32-spp render of the service's own passes.
    assert R.find_reference(scene, spp=32, max_depth=3, store=store) is None


def test_a_converged_reference_serves_a_larger_budget(tmp_path):
    scene = tiny_scene(tmp_path)
    store = tmp_path / "store"
    ref = R.get_reference(scene, converge=LOOSE, max_depth=3, store=store)
    bigger = C.Criterion(flip_halves=0.9, rel_stderr=10.0, fireflies=10_000, batch_spp=8, start_spp=16, max_spp=64)
    assert R.find_reference(scene, converge=bigger, max_depth=3, store=store).path == ref.path


# --- bad settings -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, message", [
    (dict(flip_halves=0), r"^convergence\.flip_halves: expected a number in \(0, 1\], got 0$"),
    (dict(rel_stderr="x"), r"^convergence\.rel_stderr: expected a number in \(0, inf\], got 'x'$"),
    (dict(percentile=101), r"^convergence\.percentile: expected a number in \(0, 100\], got 101$"),
    (dict(fireflies=-1), r"^convergence\.fireflies: expected an integer ≥ 0, got -1$"),
    (dict(batch_spp=512, start_spp=4096, max_spp=5000), r"^convergence\.max_spp: expected a multiple of 2 × batch_spp"
                                                         r" = 1024 \(two halves of whole batches\), got 5000$"),
    (dict(start_spp=8192, max_spp=4096), r"^convergence\.max_spp: expected an integer in \[8192, 524288\], got 4096$"),
])
def test_bad_criteria_are_one_line(kwargs, message):
    with pytest.raises(UserError, match=message):
        C.Criterion(**kwargs)


def test_bad_requests_are_one_line(tmp_path):
    scene = tiny_scene(tmp_path)
    with pytest.raises(UserError, match=r"^spp/passes and converge: a converged reference chooses its own spp"):
        R.get_reference(scene, spp=16, converge=LOOSE, max_depth=3, store=tmp_path / "s")
    with pytest.raises(UserError, match=r"^converge: expected a brdfkit.render.converge.Criterion, got 3$"):
        R.get_reference(scene, converge=3, max_depth=3, store=tmp_path / "s")
    with pytest.raises(UserError, match=r"^convergence\.criterion\.floor: not a setting; allowed: batch_spp, "):
        C.Criterion.from_meta({"floor": 1})
    with pytest.raises(UserError, match=r"no reference of scene 'tiny' .* rendered to the convergence criterion"):
        R.get_reference(scene, converge=LOOSE, max_depth=3, store=tmp_path / "s", render_if_missing=False)
    assert not (tmp_path / "s").exists() or not any((tmp_path / "s").iterdir())


@pytest.mark.parametrize("value, message", [
    ("x", "brdfkit references: error: --max-spp: expected an integer ≥ 4096, got 'x'"),
    ("5000", "brdfkit references: error: --max-spp: expected a multiple of 2 × batch_spp = 1024 (two halves of "
             "whole batches), got 5000"),
])
def test_a_bad_budget_on_the_command_line_is_one_line(tmp_path, value, message):
    r = subprocess.run([sys.executable, "-m", "brdfkit", "references", "white-furnace", "--store", str(tmp_path),
                        "--max-spp", value], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 2 and r.stderr.strip() == message and r.stdout == ""
    assert not any(tmp_path.iterdir())


def test_the_references_help_states_the_suite_criterions_numbers(capsys):
    # --max-spp's help spells out the first round and the budget: they must be SUITE_CRITERION's
    from brdfkit.cli import main
    from brdfkit.render.references import SUITE_CRITERION

    assert main(["references", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert f"at least their first round's {SUITE_CRITERION.start_spp} spp" in text
    assert f"the suite criterion's {SUITE_CRITERION.max_spp}," in text
