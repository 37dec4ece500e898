"""Mitsuba 3 reference renders of a :class:`~brdfkit.scene.model.Scene`, with their variance, and the store.

A reference is a Monte Carlo estimate, so it travels with its per-pixel variance (DESIGN.md
principle 6): the scene's ``path`` integrator through the moment estimator of
:mod:`brdfkit.render.moments`.

Store
    ``<store>/<scene>-d<max_depth|inf>-spp<spp>-seed<seed>.exr`` (radiance,
    half float), ``…-var.exr`` (variance of the mean, float32) and ``….json``
    (the sidecar: scene hash, BRDF and conversion fingerprints, versions,
    variant, settings, estimator, render time, and the SHA-256 of both images).
    The scene hash covers the scene file's content; the BRDF fingerprint (the
    models' values on fixed directions) and the conversion fingerprint (the very
    Mitsuba scene dictionary that is rendered) cover the code between the scene and
    the pixels, so a reference goes stale when any of them changes.  The name holds no
    variant: an ``llvm`` and a ``cuda`` render estimate the same image.  The
    sidecar is written last and is the commit marker: a reference exists only
    when its sidecar parses, its settings and hashes match the current scene,
    and both images have the digests it records.  Writers hold an exclusive
    ``fcntl.flock`` on ``.<name>.lock``, readers a shared one, so two
    processes asking for the same missing reference render it once.

A scene is converted to Mitsuba once per request (:class:`_Job`): the dictionary that is
fingerprinted is the one that is loaded and rendered.
"""

from __future__ import annotations

import contextlib
import datetime
import fcntl
import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from brdfkit.errors import UserError
from brdfkit.io import file_sha256
from brdfkit.params import check_int

from .moments import ESTIMATOR, check_settings, emission_scale, render_moments

#: Bumped when the file layout, the estimator or the pass seeding changes (old references then re-render).
#: 2: the conversion fingerprint is that of the rendered dictionary; the BRDF fingerprint covers f only.
FORMAT_VERSION = 2
#: Largest value stored as half float: half's maximum is 65504; a margin keeps rounding from reaching inf.
HALF_MAX = 60000.0
#: Radiance is stored as half float (relative step 2⁻¹¹ ≈ 4.9e-4, small committed files) only where that
#: rounding is at most this fraction of every pixel's own standard error — below the noise, so the
#: z-test cannot tell — and nothing overflows; otherwise float32 (a bright light, a converged or
#: noise-free pixel).  The variance is always float32: half would flush a converged pixel's (≲ 6e-8) to 0.
HALF_NOISE_FRACTION = 0.1
#: Significant digits of the BRDF values hashed into the fingerprint: well above float64 libm noise.
FINGERPRINT_DIGITS = 9
#: Significant digits of the numbers in the converted Mitsuba scene that are hashed (float32 holds ~7).
CONVERSION_DIGITS = 6
#: Decimals to which mesh vertex data (world units, scenes are of unit scale) is rounded before hashing.
MESH_DECIMALS = 5
#: The effect switches that change a Mitsuba render (shadows are always on in a path tracer;
#: shading, area_samples and form concern the local renderer only).
MITSUBA_EFFECTS = ("ambient", "specular", "area_lights", "spectral")

_FIELDS_THAT_MUST_MATCH = ("format", "scene_hash", "brdf_fingerprint", "conversion_fingerprint", "effects",
                           "spp", "max_depth", "seed", "passes", "mitsuba")


@dataclass
class Reference:
    """A reference image with its per-pixel variance of the mean and its sidecar metadata.

    ``image`` and ``variance``: float32 ``(H, W, 3)``; radiance in W/(m²·sr), variance in its square.
    """

    image: np.ndarray
    variance: np.ndarray
    meta: dict
    #: the sidecar in the store, or None for a reference that was rendered but not stored
    path: Path | None = None

    @property
    def stderr(self) -> np.ndarray:
        """Standard error of each pixel's mean, same units as ``image``."""
        return np.sqrt(self.variance)


@dataclass(frozen=True)
class ReferencePaths:
    """Where the parts of one stored reference live."""

    image: Path
    variance: Path
    sidecar: Path
    lock: Path

    def temp_glob(self) -> list[Path]:
        """Temporary files a killed writer may have left (``atomic_write`` names them ``.<name>.*``)."""
        folder = self.sidecar.parent
        out: list[Path] = []
        for target in (self.image, self.variance, self.sidecar):
            out += folder.glob(f".{target.name}.*")
        return out


# --- settings ------------------------------------------------------------------------------------


def mitsuba_effects(effects=None) -> dict[str, bool]:
    """The switches of ``effects`` (an :class:`~brdfkit.effects.Effects`, None = defaults)
    that change a Mitsuba render."""
    from brdfkit.effects import Effects

    effects = Effects() if effects is None else effects
    if not effects.shadows:
        raise UserError("effects.shadows=false: Mitsuba's path tracer always traces shadows; "
                        "a reference cannot leave them out")
    return {k: bool(getattr(effects, k)) for k in MITSUBA_EFFECTS}


def check_max_depth(max_depth) -> int:
    """Mitsuba's path length: -1 (unbounded) or an integer ≥ 1 (2 = direct light only)."""
    try:
        return check_int("max_depth", max_depth, 1, extra=(-1,))
    except ValueError as err:
        raise UserError(str(err)) from None


def reference_name(scene_name: str, *, spp: int, max_depth: int, seed: int,
                   effects: dict[str, bool] | None = None) -> str:
    """The store's file stem for these settings (variant-independent); switched-off effects are
    named (``-noambient``, ``-nospecular``, ``-noarea_lights``), spectral transport ``-spectral``."""
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in scene_name) or "scene"
    fx = dict(effects or {})
    off = "".join(f"-no{k}" for k, on in fx.items() if not on and k != "spectral")
    off += "-spectral" if fx.get("spectral") else ""
    depth = "inf" if max_depth == -1 else str(max_depth)
    return f"{safe}-d{depth}-spp{spp}-seed{seed}{off}"


def reference_paths(store: Path, scene_name: str, *, spp: int, max_depth: int, seed: int,
                    effects: dict[str, bool] | None = None) -> ReferencePaths:
    stem = reference_name(scene_name, spp=spp, max_depth=max_depth, seed=seed, effects=effects)
    store = Path(store)
    return ReferencePaths(image=store / f"{stem}.exr", variance=store / f"{stem}-var.exr",
                          sidecar=store / f"{stem}.json", lock=store / f".{stem}.lock")


# --- what identifies a reference ---------------------------------------------------------------


def brdf_fingerprint(scene) -> str:
    """A digest of what the scene's BRDFs *compute*, not only of their parameters.

    The scene hash covers each material's name and parameters; this covers the code: every
    material's f (numpy float64 — the formula the Mitsuba plugin runs) is evaluated on a fixed
    set of direction pairs and the values are hashed.  The image a reference estimates depends
    on f alone (the samplers only change its noise, and are validated on their own: χ² and
    weight = f·cos/pdf), so a changed formula invalidates the references it affects, while a
    changed sampler or comment does not.
    """
    rng = np.random.default_rng(12345)  # fixed: the directions must be the same in every process
    # Directions over the upper hemisphere, away from the grazing edge where tiny differences blow up.
    u = rng.random((64, 4))

    def hemi(a, b):
        cos_t = 0.05 + 0.95 * a
        sin_t = np.sqrt(1.0 - cos_t**2)
        return np.stack([sin_t * np.cos(2 * np.pi * b), sin_t * np.sin(2 * np.pi * b), cos_t], axis=-1)

    l, v = hemi(u[:, 0], u[:, 1]), hemi(u[:, 2], u[:, 3])
    specs: dict[str, object] = {}
    for shape in scene.shapes:
        specs.setdefault(json.dumps(shape.material.to_spec(), sort_keys=True), shape.material)
    digest = hashlib.sha256()
    for key in sorted(specs):
        values = np.ravel(specs[key].eval(l=l, v=v))
        digest.update(key.encode())
        digest.update(" ".join(f"{x:.{FINGERPRINT_DIGITS - 1}e}" for x in values).encode())
    return digest.hexdigest()[:16]


def _canonical_numbers(x, out: list[str]) -> None:
    """Append a platform-stable text form of a Mitsuba scene dictionary's contents to ``out``."""
    mi = _mitsuba()
    if isinstance(x, dict):
        for k in sorted(x):
            out.append(f"{k}:")
            _canonical_numbers(x[k], out)
    elif isinstance(x, (list, tuple)):
        out.append("[")
        for a in x:
            _canonical_numbers(a, out)
        out.append("]")
    elif isinstance(x, bool) or isinstance(x, (str, int)) or x is None:
        out.append(repr(x))
    elif isinstance(x, (float, np.floating)):
        out.append(f"{float(x):.{CONVERSION_DIGITS - 1}e}")
    elif isinstance(x, mi.ScalarTransform4f):
        _canonical_numbers(np.array(x.matrix, dtype=np.float64).ravel().tolist(), out)
    elif isinstance(x, mi.Mesh):
        # A mesh's pixels depend on its buffers; hash them rounded, not as text (they can be large).
        params = mi.traverse(x)
        h = hashlib.sha256()
        for key in ("vertex_positions", "faces", "vertex_normals"):
            if key in params:
                a = np.array(params[key])
                a = np.round(a.astype(np.float64), MESH_DECIMALS) if a.dtype.kind == "f" else a
                h.update(key.encode() + np.ascontiguousarray(a).tobytes())
        out.append(f"mesh:{h.hexdigest()}")
    else:
        out.append(type(x).__name__)


def conversion_fingerprint(mitsuba_dict: dict) -> str:
    """A digest of the Mitsuba scene dictionary that is rendered: camera, film, integrator, lights,
    shapes and mesh buffers as Mitsuba sees them.

    The scene hash covers the brdfkit scene; this covers the conversion code, so a changed
    convention (a field of view axis, a light's units) invalidates the references it changes.
    The sampler's ``sample_count`` is left out: the moment render sets the sample count of
    every pass itself, and ``spp`` is a sidecar field of its own.
    """
    d = dict(mitsuba_dict)
    sensor = dict(d.get("sensor", {}))
    sensor["sampler"] = {k: v for k, v in sensor.get("sampler", {}).items() if k != "sample_count"}
    d["sensor"] = sensor
    out: list[str] = []
    _canonical_numbers(d, out)
    return hashlib.sha256(" ".join(out).encode()).hexdigest()[:16]


@dataclass
class _Job:
    """One reference request: its settings, the Mitsuba dictionary (converted once) and the
    sidecar fields a stored reference must match."""

    scene: object
    spp: int
    max_depth: int
    seed: int
    passes: int
    effects: object
    mitsuba_dict: dict
    expected: dict


def _job(scene, *, spp, max_depth, seed, passes, effects) -> _Job:
    from brdfkit.effects import Effects
    from brdfkit.render.mitsuba_scene import mitsuba_scene_dict
    from brdfkit.scene import scene_hash

    pixels = int(scene.camera.width) * int(scene.camera.height)
    max_depth = check_max_depth(max_depth)
    spp, seed, passes = check_settings(spp, seed, passes, pixels)
    fx = mitsuba_effects(effects)
    effects = (Effects() if effects is None else effects).with_(**fx)
    d = mitsuba_scene_dict(scene, max_depth=max_depth, integrator="path", spp=spp, seed=seed, effects=effects)
    mi = _mitsuba()
    expected = {"format": FORMAT_VERSION, "scene_hash": scene_hash(scene), "brdf_fingerprint": brdf_fingerprint(scene),
                "conversion_fingerprint": conversion_fingerprint(d), "effects": fx, "spp": spp,
                "max_depth": max_depth, "seed": seed, "passes": passes, "mitsuba": mi.__version__}
    return _Job(scene, spp, max_depth, seed, passes, effects, d, expected)


def expected_meta(scene, *, spp: int, max_depth: int, seed: int, passes: int | None = None, effects=None) -> dict:
    """The sidecar fields a stored reference must have to be reused for ``scene`` and these settings."""
    return _job(scene, spp=spp, max_depth=max_depth, seed=seed, passes=passes, effects=effects).expected


def mismatches(meta: dict, expected: dict) -> list[str]:
    """Why a stored sidecar does not serve ``expected`` (empty when it does)."""
    return [f"{k}: stored {meta.get(k)!r}, wanted {expected[k]!r}" for k in _FIELDS_THAT_MUST_MATCH
            if k in expected and meta.get(k) != expected[k]]


# --- rendering ------------------------------------------------------------------------------------


def _mitsuba():
    from brdfkit.backend import mitsuba

    return mitsuba()


def render_reference(scene, *, spp: int, max_depth: int, seed: int = 0, passes: int | None = None,
                     effects=None, progress: bool | None = None,
                     on_pass: Callable[[int], None] | None = None) -> Reference:
    """Render ``scene`` with Mitsuba's ``path`` integrator (``max_depth`` 2 = direct light only) and
    return the image, its variance and the sidecar metadata, without touching any store.

    ``effects``: an :class:`~brdfkit.effects.Effects` (ambient, specular and area_lights
    apply; None = all on).
    """
    return _render(_job(scene, spp=spp, max_depth=max_depth, seed=seed, passes=passes, effects=effects),
                   progress=progress, on_pass=on_pass)


def _render(job: _Job, *, progress=None, on_pass=None) -> Reference:
    from brdfkit.backend import mitsuba

    mi = mitsuba(spectral=job.effects.spectral)  # first: it picks the libLLVM that Dr.Jit must load
    import drjit as dr

    import brdfkit

    scene = job.scene
    t0 = time.perf_counter()
    mi_scene = mi.load_dict(job.mitsuba_dict)
    build_s = time.perf_counter() - t0
    out = render_moments(mi_scene, spp=job.spp, seed=job.seed, passes=job.passes, desc=f"mitsuba {scene.name}",
                         progress=progress, scale=emission_scale(scene), on_pass=on_pass)
    meta = dict(job.expected)
    meta.update({
        "scene": scene.name, "scene_source": scene.source,
        "resolution": [int(scene.camera.width), int(scene.camera.height)],
        "integrator": "path", "pass_seeds": "seed*passes + k, k = 0..passes-1", "estimator": ESTIMATOR,
        "variance_of": "pixel mean", "variant": mi.variant(), "drjit": dr.__version__,
        "brdfkit": brdfkit.__version__,
        "render_time_s": round(out.seconds, 3), "first_pass_s": round(out.first_pass_seconds, 3),
        "scene_build_s": round(build_s, 3),
        "created_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    })
    return Reference(out.image, out.variance, meta)


# --- the store ---------------------------------------------------------------------------------------


@contextlib.contextmanager
def _locked(path: Path, exclusive: bool) -> Iterator[None]:
    """Hold ``flock`` on ``path`` (shared or exclusive); a store we cannot write is read unlocked."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as err:
        if exclusive:
            raise UserError(f"{path.parent}: cannot write the reference store ({err.strerror})") from None
        yield  # read-only store: nobody can be writing it through us
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def read_sidecar(path: Path) -> dict:
    """Parse a sidecar; :class:`UserError` naming the file if it is missing or not JSON."""
    try:
        meta = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise UserError(f"{path}: no such reference sidecar") from None
    except (OSError, ValueError) as err:
        raise UserError(f"{path}: not a reference sidecar ({err})") from None
    if not isinstance(meta, dict) or "files" not in meta:
        raise UserError(f"{path}: not a reference sidecar (no 'files' table)")
    return meta


def load_reference(sidecar: Path) -> Reference:
    """Load a stored reference by its sidecar, checking both images against the digests it records."""
    from brdfkit.io import read_exr

    sidecar = Path(sidecar)
    meta = read_sidecar(sidecar)
    arrays = []
    for part in ("image", "variance"):
        entry = meta["files"].get(part) or {}
        name = str(entry.get("name", ""))
        if not name or Path(name).name != name:  # a sidecar names files beside itself, nothing else
            raise UserError(f"{sidecar}: files.{part}.name: expected a file name in the same folder, got {name!r}")
        path = sidecar.parent / name
        if not path.is_file():
            raise UserError(f"{sidecar}: files.{part}: {path.name!r} is missing")
        if file_sha256(path, cached=False) != entry.get("sha256"):
            raise UserError(f"{sidecar}: files.{part}: {path.name} does not match the recorded sha256 "
                            "(a half-replaced or edited reference)")
        arrays.append(read_exr(path)[..., :3])
    if arrays[0].shape != arrays[1].shape:
        raise UserError(f"{sidecar}: image {arrays[0].shape} and variance {arrays[1].shape} differ in shape")
    return Reference(arrays[0], arrays[1], meta, sidecar)


def _try_load(paths: ReferencePaths, expected: dict) -> tuple[Reference | None, list[str]]:
    if not paths.sidecar.exists():
        return None, ["no stored reference"]
    try:
        meta = read_sidecar(paths.sidecar)
    except UserError as err:
        return None, [str(err)]
    reasons = mismatches(meta, expected)
    if reasons:
        return None, reasons
    try:
        return load_reference(paths.sidecar), []
    except UserError as err:
        return None, [str(err)]


def image_storage(image: np.ndarray, variance: np.ndarray) -> str:
    """``"float16"`` where half precision loses nothing the noise does not hide, else ``"float32"``
    (see :data:`HALF_NOISE_FRACTION`)."""
    img = np.asarray(image, dtype=np.float32)
    if not np.all(np.isfinite(img)) or float(np.abs(img).max(initial=0.0)) >= HALF_MAX:
        return "float32"
    rounding = np.abs(img.astype(np.float16).astype(np.float32) - img)
    allowed = HALF_NOISE_FRACTION * np.sqrt(np.maximum(np.asarray(variance, dtype=np.float64), 0.0))
    return "float16" if bool(np.all(rounding <= allowed)) else "float32"


def store_reference(ref: Reference, paths: ReferencePaths) -> Reference:
    """Write ``ref`` to ``paths``: sidecar removed first, images next, sidecar (with digests) last.

    The caller holds the exclusive lock.  A process killed at any point leaves
    either no sidecar (so no reference) or a sidecar whose digests match.
    """
    from brdfkit.io import write_exr, write_text

    for tmp in paths.temp_glob():  # left by a writer that was killed; we hold the lock, so none is live
        with contextlib.suppress(OSError):
            tmp.unlink()
    with contextlib.suppress(FileNotFoundError):
        paths.sidecar.unlink()
    if not (np.all(np.isfinite(ref.image)) and np.all(np.isfinite(ref.variance))):
        raise UserError(f"{paths.sidecar}: the render overflowed float32 (a light too bright or too close to a "
                        "surface); nothing stored")
    dtype = image_storage(ref.image, ref.variance)
    write_exr(paths.image, ref.image, half=dtype == "float16")
    write_exr(paths.variance, ref.variance)
    meta = dict(ref.meta)
    meta["files"] = {
        "image": {"name": paths.image.name, "sha256": file_sha256(paths.image, cached=False),
                  "dtype": dtype, "content": "radiance, linear Rec.709 RGB"},
        "variance": {"name": paths.variance.name, "sha256": file_sha256(paths.variance, cached=False),
                     "dtype": "float32", "content": "variance of the pixel mean"},
    }
    write_text(paths.sidecar, json.dumps(meta, indent=1, sort_keys=True) + "\n")
    return load_reference(paths.sidecar)


def get_reference(scene, *, spp: int, max_depth: int, seed: int = 0, store: Path = Path("references"),
                  render_if_missing: bool = True, refresh: bool = False, passes: int | None = None,
                  effects=None, progress: bool | None = None,
                  on_pass: Callable[[int], None] | None = None) -> Reference:
    """The stored reference of ``scene`` for these settings, rendered (and stored) if missing or stale.

    A stored reference is reused when its sidecar's scene hash, BRDF
    fingerprint, settings and Mitsuba version match; otherwise it is rendered
    again and replaced (``refresh`` forces that).  With ``render_if_missing``
    False a missing or stale reference is a :class:`UserError` saying why.
    """
    job = _job(scene, spp=spp, max_depth=max_depth, seed=seed, passes=passes, effects=effects)
    paths = reference_paths(Path(store), scene.name, spp=job.spp, max_depth=job.max_depth, seed=job.seed,
                            effects=job.expected["effects"])
    expected = job.expected
    if not refresh:
        with _locked(paths.lock, exclusive=False):
            ref, reasons = _try_load(paths, expected)
        if ref is not None:
            return ref
        if not render_if_missing:
            raise UserError(f"{paths.sidecar}: no usable reference for scene {scene.name!r} "
                            f"({'; '.join(reasons)}); render it with render_if_missing=True")
    with _locked(paths.lock, exclusive=True):
        if not refresh:
            # Another process may have rendered it while we waited for the lock.
            ref, _ = _try_load(paths, expected)
            if ref is not None:
                return ref
        return store_reference(_render(job, progress=progress, on_pass=on_pass), paths)


def stored_references(store: Path = Path("references")) -> list[Path]:
    """The sidecars in ``store``, sorted."""
    return sorted(p for p in Path(store).glob("*.json") if not p.name.startswith("."))


def stale_reasons(sidecar: Path, scene) -> list[str]:
    """Why the stored reference at ``sidecar`` no longer matches ``scene`` (empty when current)."""
    meta = read_sidecar(sidecar)
    from brdfkit.effects import Effects

    expected = expected_meta(scene, spp=meta.get("spp"), max_depth=meta.get("max_depth"),
                             seed=meta.get("seed"), passes=meta.get("passes"),
                             effects=Effects().with_(**(meta.get("effects") or {})))
    return mismatches(meta, expected)


# --- the committed references of the built-in suite ----------------------------------------------------

#: The repository's reference folder (found from this file; absent in a wheel install).
REPO_STORE = Path(__file__).resolve().parents[2] / "references"
#: Settings of the committed references: full light transport (unbounded depth, Russian roulette),
#: 4096 spp, two independent seeds so every metric can be reported next to its noise floor.
SUITE_SPP = 4096
SUITE_MAX_DEPTH = -1
SUITE_SEEDS = (0, 1)


def suite_reference(scene, *, seed: int = SUITE_SEEDS[0], store: Path = REPO_STORE,
                    render_if_missing: bool = True, progress: bool | None = None) -> Reference:
    """The committed full-transport reference of a built-in scene (rendered and stored if missing
    or stale).  ``seed`` in :data:`SUITE_SEEDS` picks one of the two independent references.  A scene
    that gives spectra is rendered spectrally (its truth); an RGB scene in RGB."""
    from brdfkit.effects import Effects

    return get_reference(scene, spp=SUITE_SPP, max_depth=SUITE_MAX_DEPTH, seed=seed, store=store,
                         render_if_missing=render_if_missing, progress=progress,
                         effects=Effects(spectral=scene.has_spectra()))


def check_store(store: Path = REPO_STORE) -> dict[str, list[str]]:
    """Every stored reference of a built-in scene, with why it is stale (empty list: current)."""
    from brdfkit.scene import builtin_names, load_scene

    out: dict[str, list[str]] = {}
    builtins = set(builtin_names())
    for sidecar in stored_references(store):
        name = str(read_sidecar(sidecar).get("scene", ""))
        if name not in builtins:
            out[sidecar.name] = [f"scene {name!r} is not a built-in scene"]
            continue
        reasons = stale_reasons(sidecar, load_scene(name))
        if not reasons:
            try:
                load_reference(sidecar)
            except UserError as err:
                reasons = [str(err)]
        out[sidecar.name] = reasons
    return out
