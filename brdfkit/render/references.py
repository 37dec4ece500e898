"""Mitsuba 3 reference renders of a :class:`~brdfkit.scene.model.Scene`, with their variance, and the store.

A reference is a Monte Carlo estimate, so it travels with its per-pixel
variance (DESIGN.md principle 6).

Estimator
    The scene's ``path`` integrator is wrapped in :class:`RGBMoment` (the way
    Mitsuba's render tests use its ``moment`` integrator, but in RGB: Mitsuba's
    own ``moment`` stores XYZ moments, from which RGB variances cannot be
    recovered).  Each pixel's ``N = spp`` samples x_i give the first and second
    moments m1 = Σx/N, m2 = Σx²/N (the box filter of radius ½ gives every
    sample to exactly one pixel, with weight 1), and the variance *of the pixel
    mean* is the unbiased

        Var[m1] ≈ (m2 − m1²) / (N − 1)          (N − 1 degrees of freedom)

    The samples are drawn in ``passes`` renders of about spp/passes samples
    each — pass k uses Mitsuba seed ``seed·passes + k`` — to bound memory and to
    tick a progress bar; the moments are combined weighted by each pass's
    sample count, so the estimate does not depend on the split.  With
    ``passes = 1`` (the default for small renders, :data:`SINGLE_PASS_SAMPLES`)
    the image is exactly ``mi.render(scene, spp=spp, seed=seed)``: the same
    pixel sample positions as the local renderer at the same spp and seed.

Store
    ``<store>/<scene>-d<max_depth|inf>-spp<spp>-seed<seed>.exr`` (radiance,
    half float), ``…-var.exr`` (variance of the mean, float32) and ``….json``
    (the sidecar: scene hash, BRDF and conversion fingerprints, versions,
    variant, settings, estimator, render time, and the SHA-256 of both images).
    The scene hash covers the scene file's content; the BRDF fingerprint (the
    models' values on fixed directions) and the conversion fingerprint (the
    Mitsuba scene the converter makes) cover the code between the scene and the
    pixels, so a reference goes stale when any of them changes.  The name holds no
    variant: an ``llvm`` and a ``cuda`` render estimate the same image.  The
    sidecar is written last and is the commit marker: a reference exists only
    when its sidecar parses, its settings and hashes match the current scene,
    and both images have the digests it records.  Writers hold an exclusive
    ``fcntl.flock`` on ``.<name>.lock``, readers a shared one, so two
    processes asking for the same missing reference render it once.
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

#: Bumped when the file layout, the estimator or the pass seeding changes (old references then re-render).
FORMAT_VERSION = 1
#: Samples (spp × pixels) rendered in one pass: bounds the memory of the LLVM/CUDA wavefront, which
#: holds every sample of a pass at once.
MAX_SAMPLES_PER_PASS = 1 << 21
#: Passes a longer render is split into at least (when spp allows): the progress bar ticks once per pass.
MIN_PASSES = 8
#: Renders of at most this many samples (e.g. 128×128 pixels × 16 spp, well under 2 s) run as one pass,
#: so they are exactly ``mi.render(scene, spp, seed)`` and share the local renderer's pixel samples.
SINGLE_PASS_SAMPLES = 1 << 18
#: Fewest samples per pixel with which a variance can be estimated (N − 1 ≥ 1 degree of freedom).
MIN_SPP = 2
#: Mitsuba seeds are 32-bit unsigned integers; pass seeds ``seed·passes + k`` must stay below this.
SEED_LIMIT = 1 << 32
#: Radiance is stored as half float (relative step 2⁻¹¹ ≈ 4.9e-4) to keep committed files small.
IMAGE_HALF = True
#: Variance stays float32: half would flush the variance of a converged pixel (≲ 6e-8) to zero.
VARIANCE_HALF = False
#: Significant digits of the BRDF values hashed into the fingerprint: well above float64 libm noise.
FINGERPRINT_DIGITS = 9
#: Significant digits of the numbers in the converted Mitsuba scene that are hashed (float32 holds ~7).
CONVERSION_DIGITS = 6
#: Decimals to which mesh vertex data (world units, scenes are of unit scale) is rounded before hashing.
MESH_DECIMALS = 5
#: The effect switches that change a Mitsuba render (shadows are always on in a path tracer;
#: shading, area_samples and form concern the local renderer only).
MITSUBA_EFFECTS = ("ambient", "specular", "area_lights")
#: The estimator, as the sidecar states it.
ESTIMATOR = ("per-pixel RGB moments over all spp samples (box filter); variance of the mean = "
             "(E[x^2] - E[x]^2) / (spp - 1), clamped at 0 against float32 round-off; "
             "passes combined weighted by samples; pass k uses Mitsuba seed seed*passes + k")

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


def _check_int(name: str, value, lo: int, hi: int | None = None, extra: tuple[int, ...] = ()) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise UserError(f"{name}: expected an integer, got {value!r}")
    value = int(value)
    if value in extra:
        return value
    if value < lo or (hi is not None and value > hi):
        allowed = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        if extra:
            allowed += " or " + " or ".join(map(str, extra))
        raise UserError(f"{name}: expected an integer {allowed}, got {value}")
    return value


def default_passes(spp: int, pixels: int) -> int:
    """Passes for ``spp`` samples on ``pixels`` pixels: one for a small render (at most
    :data:`SINGLE_PASS_SAMPLES`), else at least :data:`MIN_PASSES` (≤ spp) and enough that no
    pass exceeds :data:`MAX_SAMPLES_PER_PASS` samples."""
    if spp * pixels <= SINGLE_PASS_SAMPLES:
        return 1
    by_memory = -(-spp * pixels // MAX_SAMPLES_PER_PASS)
    return max(1, min(spp, max(MIN_PASSES, by_memory)))


def pass_seeds(seed: int, passes: int) -> list[int]:
    """Mitsuba seeds of the passes: disjoint between references with the same ``passes``."""
    return [seed * passes + k for k in range(passes)]


def _validate(spp, max_depth, seed, passes, pixels: int) -> tuple[int, int, int, int]:
    spp = _check_int("spp", spp, MIN_SPP)
    max_depth = _check_int("max_depth", max_depth, 1, extra=(-1,))
    seed = _check_int("seed", seed, 0)
    passes = default_passes(spp, pixels) if passes is None else _check_int("passes", passes, 1, spp)
    if seed * passes + passes - 1 >= SEED_LIMIT:
        raise UserError(f"seed: expected an integer in [0, {(SEED_LIMIT - passes) // passes}] for "
                        f"{passes} passes (Mitsuba seeds are 32-bit), got {seed}")
    return spp, max_depth, seed, passes


def mitsuba_effects(effects=None) -> dict[str, bool]:
    """The switches of ``effects`` (an :class:`~brdfkit.effects.Effects`, None = defaults)
    that change a Mitsuba render."""
    from brdfkit.effects import Effects

    effects = Effects() if effects is None else effects
    if not effects.shadows:
        raise UserError("effects.shadows=false: Mitsuba's path tracer always traces shadows; "
                        "a reference cannot leave them out")
    return {k: bool(getattr(effects, k)) for k in MITSUBA_EFFECTS}


def reference_name(scene_name: str, *, spp: int, max_depth: int, seed: int,
                   effects: dict[str, bool] | None = None) -> str:
    """The store's file stem for these settings (variant-independent); switched-off effects are
    named (``-noambient``, ``-nospecular``, ``-noarea_lights``)."""
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in scene_name) or "scene"
    off = "".join(f"-no{k}" for k, on in (effects or {}).items() if not on)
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

    The scene hash covers each material's name and parameters; this covers the
    code: every material is evaluated (f, pdf and sampled directions, numpy
    float64 — the same formulas the Mitsuba plugin runs) on a fixed set of
    directions, and the values are hashed.  A changed formula changes the
    fingerprint and so invalidates the references it affects; a changed comment
    does not.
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
        model = specs[key]
        s = model.sample(v=v, u=u[:, :2])
        values = np.concatenate([np.ravel(model.eval(l=l, v=v)), np.ravel(model.pdf(l=l, v=v)),
                                 np.ravel(s.l), np.ravel(s.weight)])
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


def conversion_fingerprint(scene, *, max_depth: int, effects=None) -> str:
    """A digest of the Mitsuba scene that :func:`brdfkit.render.mitsuba_scene.mitsuba_scene_dict`
    makes of ``scene``: camera, film, lights, shapes and mesh buffers as Mitsuba will see them.

    The scene hash covers the brdfkit scene; this covers the conversion code, so
    a changed convention (a field of view axis, a light's units) invalidates the
    references it changes.
    """
    from brdfkit.render.mitsuba_scene import mitsuba_scene_dict

    d = mitsuba_scene_dict(scene, max_depth=max_depth, integrator="path", spp=1, seed=0, effects=effects)
    d.get("sensor", {}).get("sampler", {}).pop("seed", None)  # the seed is a setting of its own
    d.get("sensor", {}).get("sampler", {}).pop("sample_count", None)  # so is spp
    out: list[str] = []
    _canonical_numbers(d, out)
    return hashlib.sha256(" ".join(out).encode()).hexdigest()[:16]


def _scene_hash(scene) -> str:
    from brdfkit.scene import scene_hash

    return scene_hash(scene)


def expected_meta(scene, *, spp: int, max_depth: int, seed: int, passes: int, effects=None) -> dict:
    """The sidecar fields a stored reference must have to be reused for ``scene`` and these settings."""
    from brdfkit.effects import Effects

    mi = _mitsuba()
    fx = mitsuba_effects(effects)
    effects = (Effects() if effects is None else effects).with_(**fx)
    return {"format": FORMAT_VERSION, "scene_hash": _scene_hash(scene), "brdf_fingerprint": brdf_fingerprint(scene),
            "conversion_fingerprint": conversion_fingerprint(scene, max_depth=max_depth, effects=effects),
            "effects": fx, "spp": spp, "max_depth": max_depth, "seed": seed, "passes": passes,
            "mitsuba": mi.__version__}


def mismatches(meta: dict, expected: dict) -> list[str]:
    """Why a stored sidecar does not serve ``expected`` (empty when it does)."""
    return [f"{k}: stored {meta.get(k)!r}, wanted {expected[k]!r}" for k in _FIELDS_THAT_MUST_MATCH
            if k in expected and meta.get(k) != expected[k]]


# --- rendering ------------------------------------------------------------------------------------


def _mitsuba():
    from brdfkit.backend import mitsuba

    return mitsuba()


_moment_registered: set[str] = set()
MOMENT_PLUGIN = "brdfkit_rgb_moment"


def _moment_integrator(nested):
    """A :class:`RGBMoment` integrator around the Mitsuba integrator object ``nested``."""
    mi = _mitsuba()
    if mi.variant() not in _moment_registered:
        import drjit as dr

        class RGBMoment(mi.SamplingIntegrator):
            """Runs ``nested`` and adds AOVs m1.{R,G,B} (x) and m2.{R,G,B} (x²) per sample."""

            def __init__(self, props):
                mi.SamplingIntegrator.__init__(self, props)
                self.nested = props["nested"]

            def sample(self, scene, sampler, ray, medium=None, active=True):
                spec, valid, aovs = self.nested.sample(scene, sampler, ray, medium, active)
                rgb = [spec[0], spec[1], spec[2]]
                return spec, valid, rgb + [dr.square(c) for c in rgb] + list(aovs)

            def aov_names(self):
                return ["m1.R", "m1.G", "m1.B", "m2.R", "m2.G", "m2.B"] + list(self.nested.aov_names())

            def to_string(self):
                return f"RGBMoment[{self.nested}]"

        mi.register_integrator(MOMENT_PLUGIN, lambda props: RGBMoment(props))
        _moment_registered.add(mi.variant())
    return mi.load_dict({"type": MOMENT_PLUGIN, "nested": nested})


@dataclass
class MomentRender:
    """The output of :func:`render_moments`."""

    image: np.ndarray  # float32 (H, W, 3): the mean over all samples
    variance: np.ndarray  # float32 (H, W, 3): variance of that mean
    seconds: float  # wall time of all passes (the first includes any kernel compilation)
    first_pass_seconds: float
    passes: int


def render_moments(mi_scene, *, integrator=None, spp: int, seed: int = 0, passes: int | None = None,
                   desc: str = "mitsuba", progress: bool | None = None,
                   on_pass: Callable[[int], None] | None = None) -> MomentRender:
    """Render a loaded Mitsuba scene with the moment estimator: with its own integrator (e.g.
    ``path``), or with ``integrator`` (an integrator object, e.g. the local renderer's).

    ``progress``: True/False forces the bar on/off, None shows it on a terminal
    after :data:`brdfkit.progress.PROGRESS_DELAY_S` seconds.  ``on_pass(k)`` is
    called after pass k (tests use it to interrupt a render part-way).
    """
    from brdfkit.progress import progress as progress_bar

    mi = _mitsuba()
    film = mi_scene.sensors()[0].film()
    width, height = (int(x) for x in film.crop_size())
    spp, _, seed, passes = _validate(spp, 1, seed, passes, width * height)
    integrator = _moment_integrator(integrator if integrator is not None else mi_scene.integrator())
    counts = [spp // passes + (1 if k < spp % passes else 0) for k in range(passes)]
    s1 = np.zeros((height, width, 3))
    s2 = np.zeros((height, width, 3))
    t0 = time.perf_counter()
    first = 0.0
    with progress_bar(total=passes, desc=desc, unit="pass", enabled=progress) as bar:
        for k, (n, pass_seed) in enumerate(zip(counts, pass_seeds(seed, passes))):
            out = np.array(mi.render(mi_scene, integrator=integrator, spp=n, seed=pass_seed), dtype=np.float64)
            if k == 0:  # the film's channel order, by name (the film may add channels of its own)
                names = [f.name for f in film.bitmap().struct_()]
                i1 = [names.index(f"m1.{c}") for c in "RGB"]
                i2 = [names.index(f"m2.{c}") for c in "RGB"]
            m1, m2 = out[..., i1], out[..., i2]
            s1 += n * m1
            s2 += n * m2
            if k == 0:
                first = time.perf_counter() - t0
            bar.update(1)
            if on_pass is not None:
                on_pass(k)
    seconds = time.perf_counter() - t0
    mean = s1 / spp
    # float32 moments can give m2 − m1² slightly below 0 where a pixel hardly varies: clamp at 0.
    var = np.maximum(s2 / spp - mean**2, 0.0) / (spp - 1)
    return MomentRender(mean.astype(np.float32), var.astype(np.float32), seconds, first, passes)


def render_reference(scene, *, spp: int, max_depth: int, seed: int = 0, passes: int | None = None,
                     effects=None, progress: bool | None = None,
                     on_pass: Callable[[int], None] | None = None) -> Reference:
    """Render ``scene`` with Mitsuba's ``path`` integrator (``max_depth`` 2 = direct light only) and
    return the image, its variance and the sidecar metadata, without touching any store.

    ``effects``: an :class:`~brdfkit.effects.Effects` (ambient, specular and area_lights
    apply; None = all on).
    """
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene

    mi = _mitsuba()  # first: it picks the libLLVM that Dr.Jit must load on import
    import drjit as dr
    pixels = int(scene.camera.width) * int(scene.camera.height)
    spp, max_depth, seed, passes = _validate(spp, max_depth, seed, passes, pixels)
    meta = expected_meta(scene, spp=spp, max_depth=max_depth, seed=seed, passes=passes, effects=effects)
    t0 = time.perf_counter()
    mi_scene = build_mitsuba_scene(scene, max_depth=max_depth, integrator="path", spp=spp, seed=seed,
                                   effects=effects)
    build_s = time.perf_counter() - t0
    out = render_moments(mi_scene, spp=spp, seed=seed, passes=passes, desc=f"mitsuba {scene.name}",
                         progress=progress, on_pass=on_pass)
    import brdfkit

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
    write_exr(paths.image, ref.image, half=IMAGE_HALF)
    write_exr(paths.variance, ref.variance, half=VARIANCE_HALF)
    meta = dict(ref.meta)
    meta["files"] = {
        "image": {"name": paths.image.name, "sha256": file_sha256(paths.image, cached=False),
                  "dtype": "float16" if IMAGE_HALF else "float32", "content": "radiance, linear Rec.709 RGB"},
        "variance": {"name": paths.variance.name, "sha256": file_sha256(paths.variance, cached=False),
                     "dtype": "float16" if VARIANCE_HALF else "float32", "content": "variance of the pixel mean"},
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
    pixels = int(scene.camera.width) * int(scene.camera.height)
    spp, max_depth, seed, passes = _validate(spp, max_depth, seed, passes, pixels)
    paths = reference_paths(Path(store), scene.name, spp=spp, max_depth=max_depth, seed=seed,
                            effects=mitsuba_effects(effects))
    expected = expected_meta(scene, spp=spp, max_depth=max_depth, seed=seed, passes=passes, effects=effects)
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
        ref = render_reference(scene, spp=spp, max_depth=max_depth, seed=seed, passes=passes,
                               effects=effects, progress=progress, on_pass=on_pass)
        return store_reference(ref, paths)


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
    or stale).  ``seed`` in :data:`SUITE_SEEDS` picks one of the two independent references."""
    return get_reference(scene, spp=SUITE_SPP, max_depth=SUITE_MAX_DEPTH, seed=seed, store=store,
                         render_if_missing=render_if_missing, progress=progress)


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


def main(argv: list[str] | None = None) -> int:
    """``python -m brdfkit.render.references [--check] [NAME ...]``: (re)render the built-in suite's
    committed references that are missing or stale, or with ``--check`` only list their state."""
    import argparse
    import sys

    from brdfkit.scene import builtin_names, load_scene

    parser = argparse.ArgumentParser(prog="python -m brdfkit.render.references", description=main.__doc__)
    parser.add_argument("names", nargs="*", help="built-in scenes (default: all)")
    parser.add_argument("--check", action="store_true", help="only report current / stale / missing")
    parser.add_argument("--store", default=str(REPO_STORE))
    args = parser.parse_args(argv)
    names = args.names or builtin_names()
    try:
        unknown = [n for n in names if n not in builtin_names()]
        if unknown:
            raise UserError(f"{unknown[0]!r}: not a built-in scene; built-ins: {', '.join(builtin_names())}")
        store = Path(args.store)
        if args.check:
            state = check_store(store)
            for sidecar, reasons in state.items():
                print(f"{'current' if not reasons else 'STALE'}  {sidecar}  {'; '.join(reasons)}")
            return 0 if not any(state.values()) else 1
        for name in names:
            for seed in SUITE_SEEDS:
                ref = suite_reference(load_scene(name), seed=seed, store=store)
                print(f"{ref.path.name}: {ref.meta['render_time_s']:.1f} s render, {ref.meta['passes']} passes",
                      flush=True)
    except UserError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
