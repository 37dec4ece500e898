"""The Mitsuba reference store: reuse, re-render on change, atomicity, locking, and the variance estimate."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from brdfkit.errors import UserError
from brdfkit.render import moments as M
from brdfkit.render import references as R
from brdfkit.scene import load_scene
from scenes import tiny_scene_toml

REPO = Path(__file__).resolve().parents[2]



def tiny_scene(folder: Path, albedo: str = "[0.8, 0.3, 0.2]", width: int = 24, height: int = 16):
    """A small scene with an area light (so pixels carry real Monte Carlo noise) and a ground plane."""
    path = folder / "tiny.toml"
    path.write_text(tiny_scene_toml(width=width, height=height, radius=0.8, light="area",
                                    material=f'{{ model = "lambert", albedo = {albedo} }}',
                                    ground='{ model = "lambert", albedo = 0.5 }'))
    return load_scene(path)


class PassCounter:
    def __init__(self):
        self.n = 0

    def __call__(self, k: int) -> None:
        self.n += 1


def test_reuse_then_rerender_when_the_scene_changes(tmp_path):
    store = tmp_path / "store"
    scene = tiny_scene(tmp_path)
    count = PassCounter()
    first = R.get_reference(scene, spp=16, max_depth=3, store=store, on_pass=count)
    assert count.n == first.meta["passes"] >= 1
    assert first.path == store / f"tiny-{first.meta['key']}-spp16-seed0.json"
    assert first.meta["key"] == R.reference_key(first.meta) and len(first.meta["key"]) == R.KEY_DIGITS
    assert first.image.shape == first.variance.shape == (16, 24, 3)
    assert np.all(np.isfinite(first.image)) and first.image.max() > 0
    assert np.all(first.variance >= 0) and first.variance.max() > 0
    for key in ("scene_hash", "mitsuba", "brdfkit", "variant", "spp", "max_depth", "seed", "passes",
                "render_time_s", "estimator"):
        assert key in first.meta, key

    again = R.get_reference(scene, spp=16, max_depth=3, store=store, on_pass=count)
    assert count.n == first.meta["passes"], "a current reference must be reused, not rendered"
    assert np.array_equal(again.image, first.image) and np.array_equal(again.variance, first.variance)

    # The store keeps the render's float32 pixels as they are: a fresh render of the same seed is the stored one.
    fresh = R.render_reference(scene, spp=16, max_depth=3)
    assert np.array_equal(first.image, fresh.image) and np.array_equal(first.variance, fresh.variance)

    changed = tiny_scene(tmp_path, albedo="[0.2, 0.8, 0.3]")  # the same file, edited
    assert R.stale_reasons(first.path, changed), "a changed material must make the reference stale"
    with pytest.raises(UserError, match=r"stale .*tiny-.*scene_hash: stored"):
        R.get_reference(changed, spp=16, max_depth=3, store=store, render_if_missing=False)
    redone = R.get_reference(changed, spp=16, max_depth=3, store=store, on_pass=count)
    assert count.n == 2 * first.meta["passes"]
    # New content, new key: a new file beside the old one, which is found as the stale one it replaces.
    assert redone.path != first.path and redone.meta["scene_hash"] != first.meta["scene_hash"]
    assert [s for s, _ in R.stale_candidates([store], changed, max_depth=3, spp=16, seed=0,
                                              key=redone.meta["key"])] == [first.path]
    # Green sphere now: its centre pixel's G/R ratio flips.
    c = redone.image[8, 12]
    assert c[1] > c[0] and first.image[8, 12][0] > first.image[8, 12][1]
    assert not R.stale_reasons(redone.path, changed)

    # Other settings are other references, side by side.
    other = R.get_reference(changed, spp=16, max_depth=2, store=store)
    assert other.meta["key"] != redone.meta["key"] and other.path.name.startswith("tiny-")
    assert sorted(R.stored_references(store)) == sorted([first.path, redone.path, other.path])


def test_code_changes_between_scene_and_pixels_make_a_reference_stale(tmp_path, monkeypatch):
    """Not only the scene file: a changed BRDF formula or Mitsuba conversion must invalidate too."""
    from brdfkit.brdf.lambert import Lambert
    from brdfkit.render import mitsuba_scene

    scene = tiny_scene(tmp_path)
    ref = R.get_reference(scene, spp=4, max_depth=2, store=tmp_path / "store")
    assert R.stale_reasons(ref.path, scene) == []

    with monkeypatch.context() as m:
        real_eval = Lambert._eval
        m.setattr(Lambert, "_eval", lambda self, ops, l, v: real_eval(self, ops, l, v) * 1.001)
        reasons = R.stale_reasons(ref.path, scene)
    assert [r.split(":")[0] for r in reasons] == ["brdf_fingerprint"]

    with monkeypatch.context() as m:
        real_sensor = mitsuba_scene.sensor_dict

        def sensor_with_other_fov_axis(camera, **kw):
            d = real_sensor(camera, **kw)
            d["fov_axis"] = "y"
            return d

        m.setattr(mitsuba_scene, "sensor_dict", sensor_with_other_fov_axis)
        reasons = R.stale_reasons(ref.path, scene)
    assert [r.split(":")[0] for r in reasons] == ["conversion_fingerprint"]

    from brdfkit.effects import Effects

    # Switched-off effects are other references, named for what they leave out.
    other = R.get_reference(scene, spp=4, max_depth=2, store=tmp_path / "store", effects=Effects(specular=False))
    assert other.meta["effects"]["specular"] is False and other.meta["key"] != ref.meta["key"]
    with pytest.raises(UserError, match="shadows"):
        R.get_reference(scene, spp=4, max_depth=2, store=tmp_path / "store", effects=Effects(shadows=False))


def test_edited_image_is_not_trusted(tmp_path):
    store = tmp_path / "store"
    scene = tiny_scene(tmp_path)
    ref = R.get_reference(scene, spp=8, max_depth=2, store=store)
    image = store / ref.meta["files"]["image"]["name"]
    image.write_bytes(image.read_bytes()[:-7] + b"garbage")
    with pytest.raises(UserError, match="sha256"):
        R.load_reference(ref.path)
    count = PassCounter()
    R.get_reference(scene, spp=8, max_depth=2, store=store, on_pass=count)
    assert count.n > 0, "a reference whose image does not match its sidecar must be rendered again"
    R.load_reference(ref.path)


def test_bad_settings_are_named():
    with pytest.raises(UserError, match=r"spp: expected an integer in \[2, 16777216\], got 1"):
        M.check_settings(1, 0, None, 10)
    with pytest.raises(UserError, match="max_depth: expected an integer ≥ 1 or -1, got 0"):
        R.check_max_depth(0)
    with pytest.raises(UserError, match="seed"):
        M.check_settings(4, 2**32, None, 10)


def test_default_passes():
    assert M.default_passes(16, 128 * 128) == 1  # small: one pass, the same samples as mi.render
    assert M.default_passes(64, 128 * 128) == M.MIN_PASSES  # long enough for a progress bar to tick
    assert M.default_passes(4096, 256 * 256) == 128  # 2^28 samples in passes of at most 2^21
    assert M.default_passes(3, 512 * 512) == 3  # never more passes than samples


def test_progress_ticks_once_per_pass(tmp_path, monkeypatch):
    import contextlib

    import brdfkit.progress

    seen = []

    class Recorder:
        def update(self, n=1):
            seen.append(n)

    @contextlib.contextmanager
    def fake_progress(total, desc, **kw):
        seen.append(("total", total, desc, kw.get("enabled")))
        yield Recorder()

    monkeypatch.setattr(brdfkit.progress, "progress", fake_progress)
    R.render_reference(tiny_scene(tmp_path), spp=12, max_depth=2, passes=5, progress=True)
    assert seen == [("total", 5, "mitsuba tiny", True), 1, 1, 1, 1, 1]


def test_one_pass_is_exactly_mitsubas_own_render(tmp_path):
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene, render_mitsuba

    scene = tiny_scene(tmp_path)
    ref = R.render_reference(scene, spp=8, max_depth=2, seed=3, passes=1)
    plain = render_mitsuba(build_mitsuba_scene(scene, max_depth=2, spp=8, seed=3), spp=8, seed=3)
    np.testing.assert_allclose(ref.image, plain, rtol=1e-5, atol=1e-6)


# --- atomicity and concurrency, with real processes -----------------------------------------------

CHILD = textwrap.dedent("""
    import os, sys, time, json
    from pathlib import Path
    from brdfkit.scene import load_scene
    from brdfkit.render import references as R
    scene_file, store, mode = sys.argv[1], Path(sys.argv[2]), sys.argv[3]
    scene = load_scene(scene_file)
    rendered = []
    def on_pass(k):
        rendered.append(k)
        print(f"pass {k}", flush=True)
        if mode == "hang":
            time.sleep(60)
        elif mode == "slow":
            time.sleep(0.25)
    if mode == "kill-in-write":
        import brdfkit.io, signal
        real = brdfkit.io.write_render
        def write_then_die(path, *a, **k):
            real(path, *a, **k)
            os.kill(os.getpid(), signal.SIGKILL)   # after the image (mean and variance), before the sidecar
        brdfkit.io.write_render = write_then_die
    if mode == "slow":
        print("ready", flush=True)
        while not (store / "go").exists():
            time.sleep(0.01)
    ref = R.get_reference(scene, spp=16, max_depth=2, store=store, on_pass=on_pass,
                          refresh=(mode == "kill-in-write"))
    print(json.dumps({"rendered": bool(rendered), "sha": ref.meta["files"]["image"]["sha256"]}), flush=True)
""")


def _child(tmp_path: Path, scene_file: Path, store: Path, mode: str) -> subprocess.Popen:
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    env = dict(os.environ, BRDFKIT_PROGRESS="0")
    return subprocess.Popen([sys.executable, str(script), str(scene_file), str(store), mode],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=REPO)


def _wait_for_line(proc: subprocess.Popen, text: str, timeout_s: float = 120) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        line = proc.stdout.readline()
        if not line:
            raise AssertionError(f"child ended before printing {text!r}: {proc.stderr.read()[-2000:]}")
        if text in line:
            return
    raise AssertionError(f"child did not print {text!r} within {timeout_s} s")


def _reference_files(store: Path) -> list[str]:
    return sorted(p.name for p in store.iterdir() if not p.name.endswith(".lock")) if store.exists() else []


@pytest.mark.slow  # ~1.2 s CPU (--cost-report): a render process started and killed
def test_killed_render_leaves_no_reference(tmp_path):
    scene = tiny_scene(tmp_path)
    store = tmp_path / "store"
    proc = _child(tmp_path, tmp_path / "tiny.toml", store, "hang")
    try:
        _wait_for_line(proc, "pass 0")
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert _reference_files(store) == [], "a render killed mid-way must leave nothing but its lock file"
    # The next caller renders it cleanly.
    ref = R.get_reference(scene, spp=16, max_depth=2, store=store)
    assert _reference_files(store) == sorted([ref.path.name, ref.meta["files"]["image"]["name"]])


@pytest.mark.slow  # ~1.2 s CPU (--cost-report): a render process started and killed
def test_kill_while_replacing_never_pairs_old_sidecar_with_new_image(tmp_path):
    scene = tiny_scene(tmp_path)
    store = tmp_path / "store"
    old = R.get_reference(scene, spp=16, max_depth=2, store=store)
    proc = _child(tmp_path, tmp_path / "tiny.toml", store, "kill-in-write")
    proc.wait(timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read()[-2000:]
    # The new image landed, the sidecar did not: there is no reference (not the old sidecar over a new image).
    assert not old.path.exists()
    with pytest.raises(UserError, match="no usable reference"):
        R.get_reference(scene, spp=16, max_depth=2, store=store, render_if_missing=False)
    count = PassCounter()
    ref = R.get_reference(scene, spp=16, max_depth=2, store=store, on_pass=count)
    assert count.n > 0
    assert not [p for p in store.iterdir() if p.name.startswith(".") and not p.name.endswith(".lock")], \
        "temporary files of the killed writer must be swept"
    assert R.load_reference(ref.path).meta["files"] == ref.meta["files"]


@pytest.mark.slow
def test_two_processes_render_once(tmp_path):
    tiny_scene(tmp_path)
    store = tmp_path / "store"
    store.mkdir()
    procs = [_child(tmp_path, tmp_path / "tiny.toml", store, "slow") for _ in range(2)]
    try:
        for p in procs:
            _wait_for_line(p, "ready")
        (store / "go").touch()
        results = []
        for p in procs:
            out, err = p.communicate(timeout=180)
            assert p.returncode == 0, err[-2000:]
            results.append(json.loads(out.strip().splitlines()[-1]))
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    assert sorted(r["rendered"] for r in results) == [False, True], \
        "exactly one process renders; the other waits for the lock and reuses its result"
    assert results[0]["sha"] == results[1]["sha"]
    (store / "go").unlink()
    [sidecar] = R.stored_references(store)
    ref = R.load_reference(sidecar)
    assert ref.meta["files"]["image"]["sha256"] == results[0]["sha"]


# --- the variance estimate -------------------------------------------------------------------------


@pytest.mark.slow
def test_variance_estimate_matches_the_spread_of_independent_references(tmp_path):
    """Var[pixel mean] estimated inside one reference ≈ the variance across independent references."""
    # 25 seeds of 96×64 pixels (not 100 of 48×32): the same power (sigma below ≈ 0.011 either way: it
    # shrinks with the seeds and with the pixels), a quarter of the renders, each dominated by its set-up.
    scene = tiny_scene(tmp_path, width=96, height=64)
    m, spp = 25, 4
    refs = [R.render_reference(scene, spp=spp, max_depth=3, seed=s) for s in range(m)]
    # One channel: R, G and B of a pixel come from the same samples, so they are not independent.
    images = np.stack([r.image[..., 1] for r in refs]).astype(np.float64)
    estimated = np.stack([r.variance[..., 1] for r in refs]).astype(np.float64).mean(axis=0)
    empirical = images.var(axis=0, ddof=1)
    noisy = estimated > 0
    assert noisy.mean() > 0.3, "the test scene must have noisy pixels"
    ratio = empirical[noisy].sum() / estimated[noisy].sum()
    # Each pixel's sample variance over m seeds has relative sd sqrt(2/(m-1)); pixels are independent.
    v = estimated[noisy]
    sigma = np.sqrt(2.0 / (m - 1)) * np.sqrt((v**2).sum()) / v.sum()
    # 4 sigma is a 1-in-15 000 false alarm, and tight enough to catch dividing by spp instead of spp - 1.
    assert 4 * sigma < 1 - (spp - 1) / spp
    assert abs(ratio - 1.0) < 4 * sigma, f"ratio {ratio:.3f}, 5 sigma = {5 * sigma:.3f}"


def test_moments_do_not_depend_on_the_pass_split(tmp_path):
    scene = tiny_scene(tmp_path)
    one = R.render_reference(scene, spp=32, max_depth=3, seed=0, passes=1)
    many = R.render_reference(scene, spp=32, max_depth=3, seed=0, passes=7)  # uneven split: 5,5,5,5,4,4,4
    assert many.meta["passes"] == 7
    noisy = (one.variance > 0) & (many.variance > 0)
    # Different random numbers, same estimator: mean variances agree within sampling noise.
    ratio = many.variance[noisy].sum() / one.variance[noisy].sum()
    assert 0.8 < ratio < 1.25
    z = (one.image - many.image)[noisy] / np.sqrt(one.variance[noisy] + many.variance[noisy])
    assert abs(z.mean()) < 0.2 and 0.6 < z.std() < 1.5


# --- content keys and where references live --------------------------------------------------------


def test_a_renamed_copy_finds_the_reference_and_one_name_never_collides(tmp_path):
    store = tmp_path / "store"
    scene = tiny_scene(tmp_path)
    first = R.get_reference(scene, spp=8, max_depth=2, store=store)
    # A copy under another name and another file: the same content, so the same reference, not rendered again.
    copy_file = tmp_path / "copy" / "mine.toml"
    copy_file.parent.mkdir()
    copy_file.write_text((tmp_path / "tiny.toml").read_text().replace('name = "tiny"', 'name = "renamed"'))
    copy = load_scene(copy_file)
    assert copy.name == "renamed"
    count = PassCounter()
    found = R.get_reference(copy, spp=8, max_depth=2, store=store, on_pass=count)
    assert count.n == 0 and found.path == first.path
    # Another scene with the same name "tiny": its own reference; the first is untouched.
    other_file = tmp_path / "other" / "tiny.toml"
    other_file.parent.mkdir()
    other_file.write_text(tiny_scene_toml(width=24, height=16, radius=0.5, light="area",
                                          material='{ model = "lambert", albedo = 0.9 }'))
    other = R.get_reference(load_scene(other_file), spp=8, max_depth=2, store=store)
    assert other.meta["scene"] == "tiny" and other.meta["key"] != first.meta["key"]
    assert R.load_reference(first.path).meta["files"] == first.meta["files"]
    assert len(R.stored_references(store)) == 2


def test_default_store_is_the_users_never_the_shipped_one(tmp_path, monkeypatch):
    user = tmp_path / "mine"
    monkeypatch.setenv(R.STORE_ENV, str(user))
    read, write = R.default_stores()
    assert write == user and read[0] == user
    shipped = R.package_store()
    assert shipped is not None and shipped in read and (shipped / "README.md").is_file()
    ref = R.get_reference(tiny_scene(tmp_path), spp=4, max_depth=2)
    assert ref.path.parent == user
    monkeypatch.delenv(R.STORE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert R.user_store() == tmp_path / "cache" / "brdfkit" / "references"


def test_writing_into_installed_packages_or_the_shipped_store_is_refused(tmp_path, monkeypatch):
    import sysconfig

    site = Path(sysconfig.get_paths()["purelib"])
    with pytest.raises(UserError, match="inside the installed packages"):
        R.check_writable_store(site / "brdfkit-refs")
    monkeypatch.setenv(R.STORE_ENV, str(site / "somewhere"))
    with pytest.raises(UserError, match=r"\$BRDFKIT_REFERENCES .*inside the installed packages"):
        R.get_reference(tiny_scene(tmp_path), spp=4, max_depth=2)
    with pytest.raises(UserError, match="shipped reference store"):
        R.check_writable_store(R.package_store())
    assert R.check_writable_store(tmp_path / "ok") == tmp_path / "ok"


def test_reading_a_store_creates_nothing_in_it(tmp_path):
    store = tmp_path / "store"
    scene = tiny_scene(tmp_path)
    ref = R.get_reference(scene, spp=4, max_depth=2, store=store)
    for lock in store.glob(".*.lock"):
        lock.unlink()
    store.chmod(0o555)
    try:
        before = sorted(p.name for p in store.iterdir())
        again = R.get_reference(scene, spp=4, max_depth=2, store=store)
        assert again.path == ref.path and sorted(p.name for p in store.iterdir()) == before
    finally:
        store.chmod(0o755)


# --- the committed references ------------------------------------------------------------------------


def _suite_sidecar(store: Path, scene_name: str, seed: int) -> Path:
    scene = load_scene(scene_name)
    found = R.find_reference(scene, store=store, **R.suite_settings(scene, seed))
    assert found is not None, f"built-in scene {scene_name!r} seed {seed} has no current committed reference " \
                              "rendered to the suite's convergence criterion; render it: brdfkit references"
    return found.path


def test_the_shipped_store_is_the_checkouts_references_folder():
    """In this (editable) install the package's ``brdfkit.references`` is the top-level folder itself."""
    assert R.package_store().resolve() == (REPO / "references").resolve() == R.REPO_STORE.resolve()


@pytest.mark.slow
def test_committed_references_are_current():
    """Every built-in scene has its committed references, and each still matches the scene, the
    BRDF code and the Mitsuba conversion (re-render stale ones: ``brdfkit references``)."""
    from brdfkit.scene import builtin_names, load_scene, reference_names

    state = R.check_store(R.REPO_STORE)
    stale = {name: reasons for name, reasons in state.items() if reasons}
    assert not stale, f"stale committed references: {stale}"
    for scene in reference_names():  # NPR scenes have no GI counterpart, so no reference
        for seed in R.SUITE_SEEDS:
            assert _suite_sidecar(R.REPO_STORE, scene, seed).name in state
    for scene in builtin_names():  # the direct-light references of check_render(renderer="local")
        found = R.find_reference(load_scene(scene), store=R.REPO_STORE, **R.direct_settings(load_scene(scene)))
        assert found is not None, scene
        assert len(R.find_sidecars(R.REPO_STORE, found.meta["key"], seed=R.DIRECT_SEED)) == 1, scene
    # Each states its measured convergence: the criterion, the values reached, the spp, converged or not.
    for sidecar in state:
        conv = R.read_sidecar(R.REPO_STORE / sidecar).get("convergence")
        assert isinstance(conv, dict), f"{sidecar}: no convergence table; re-render it: brdfkit references"
        assert conv["spp"] == R.read_sidecar(R.REPO_STORE / sidecar)["spp"] and conv["values"]["spp"] == conv["spp"]
        assert conv["converged"] == conv["values"]["converged"] != conv["budget_exhausted"]
    assert len(state) == len(reference_names()) * len(R.SUITE_SEEDS) + len(builtin_names()), \
        "no references but the suite's and the direct-light ones"


def test_committed_references_are_small_and_independent():
    for sidecar in R.stored_references(R.REPO_STORE):
        meta = R.read_sidecar(sidecar)
        assert meta["files"]["image"]["dtype"] in ("float16", "float32")
        size = sum((R.REPO_STORE / entry["name"]).stat().st_size for entry in meta["files"].values())
        width, height = meta["resolution"]
        # One float32 file of radiance and variance (or, in the older layout, radiance in half floats where
        # the noise allowed and the variance in float32): never more than raw float32 radiance and variance
        # (24 bytes a pixel) plus the EXR header.
        budget = (12 if meta["files"]["image"]["dtype"] == "float32" else 6) * width * height + 12 * width * height
        assert size < budget + 40_000, f"{sidecar.name}: {size} bytes for {width}×{height}; keep committed references small"
    # The two seeds of a scene are independent estimates: their difference is noise of the stated size.
    a, b = (R.load_reference(_suite_sidecar(R.REPO_STORE, "cornell-box", s)) for s in R.SUITE_SEEDS)
    var = a.variance + b.variance
    ok = var > 0
    z = (a.image - b.image)[ok] / np.sqrt(var[ok])
    assert ok.mean() > 0.5 and abs(z.mean()) < 0.05 and 0.8 < z.std() < 1.25


@pytest.mark.slow
def test_references_check_json_lists_every_committed_reference(capsys):
    import json as _json

    from brdfkit.cli import main

    rc = main(["references", "--check", "--json"])
    out = _json.loads(capsys.readouterr().out)
    states = {r["state"] for r in out["references"]}
    assert rc == (0 if out["current"] else 1)
    assert states <= {"current", "STALE"} and len(out["references"]) >= 22  # 11 scenes × 2 seeds


@pytest.mark.slow
def test_references_check_says_each_references_kind_and_counts_the_unconverged(capsys):
    import json as _json
    import re

    from brdfkit.cli import main

    main(["references", "--check", "--json"])
    listed = _json.loads(capsys.readouterr().out)["references"]
    rc = main(["references", "--check"])
    lines = capsys.readouterr().out.splitlines()
    current = [line for line in lines if line.startswith("current  ")]
    assert current and all(re.match(r"current  \S+\.json  (direct light|full transport), ", line) for line in current)
    unconverged = sum((r["convergence"] or {}).get("converged") is False for r in listed)
    stale = sum(r["state"] == "STALE" for r in listed)
    assert lines[-1] == (f"{len(listed)} stored: {len(listed) - stale} current ({unconverged} of them NOT converged "
                         f"within their budget), {stale} stale, 0 missing"), lines[-1]
    assert rc == (0 if stale == 0 else 1)  # not converged within the budget is not stale


def test_a_named_npr_scene_has_only_its_direct_light_reference(tmp_path, capsys):
    # npr-gooch has no GI counterpart, so no full-transport references, but the command keeps its direct-light
    # one (check_render(renderer="local") checks its geometry): naming it asks for that one alone
    from brdfkit.cli import main

    rc = main(["references", "--check", "--store", str(tmp_path / "empty"), "npr-gooch"])
    out = capsys.readouterr()
    missing = [line for line in out.out.splitlines() if line.startswith("MISSING")]
    assert rc == 1 and "error" not in out.err
    assert len(missing) == 1 and missing[0].startswith("MISSING  npr-gooch direct light (max_depth 2"), missing


def test_references_check_of_named_scenes_lists_their_references_only(capsys):
    import json as _json

    from brdfkit.cli import main

    main(["references", "--check", "--json", "npr-gooch", "sphere-point"])
    listed = [Path(r["sidecar"]).name for r in _json.loads(capsys.readouterr().out)["references"]]
    # npr-gooch keeps its direct-light reference only; sphere-point its two suite seeds and its direct light
    assert sorted(n.split("-")[0] for n in listed) == ["npr", "sphere", "sphere", "sphere"], listed
    main(["references", "--check", "npr-gooch"])
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and "npr-gooch-" in lines[0] and lines[-1].startswith("1 stored: 1 current"), lines


# --- the file layout ---------------------------------------------------------------------------------


def test_a_reference_is_one_exr_and_the_older_two_file_layout_is_used_and_rewritten(tmp_path):
    from brdfkit.io import read_exr_layers, read_render
    from layouts import to_two_file_layout

    store = tmp_path / "store"
    scene = tiny_scene(tmp_path)
    ref = R.get_reference(scene, spp=8, max_depth=2, store=store)
    # The one layout: the mean with its variance layer, and what identifies the render in the header.
    image_file = store / ref.meta["files"]["image"]["name"]
    assert list(ref.meta["files"]) == ["image"] and set(read_exr_layers(image_file)) == {"", "variance"}
    stored = read_render(image_file)
    assert np.array_equal(stored.variance, ref.variance) and np.array_equal(stored.image, ref.image)
    h = stored.header
    assert (h.spp, h.seed, h.max_depth, h.renderer, h.spectral, h.pixel_sampling, h.key) == (
        8, 0, 2, "mitsuba", False, "box", ref.meta["key"])
    assert h.variant == ref.meta["variant"] and h.scene == "tiny"

    # The older layout (image, -var.exr, sidecar with both digests) under the same name is current: reused.
    _, variance_file = to_two_file_layout(ref.path)
    count = PassCounter()
    old = R.get_reference(scene, spp=8, max_depth=2, store=store, on_pass=count)
    assert count.n == 0 and old.path == ref.path and "variance" in old.meta["files"]
    assert np.array_equal(old.variance, ref.variance)
    np.testing.assert_allclose(old.image, ref.image, rtol=2**-11, atol=1e-7)  # its radiance was half float
    assert R.stale_reasons(ref.path, scene) == []

    # Rewritten in the one layout: the same key and name, the same pixels, the -var.exr gone.
    new = R.rewrite_layout(ref.path)
    assert new.path == ref.path and new.meta["key"] == ref.meta["key"] and list(new.meta["files"]) == ["image"]
    assert np.array_equal(new.image, old.image) and np.array_equal(new.variance, old.variance)
    assert not variance_file.exists() and _reference_files(store) == sorted([ref.path.name, image_file.name])
    assert R.rewrite_layout(ref.path).meta["files"] == new.meta["files"], "one in the layout is left as it is"
