"""Mitsuba 3 reference renders of a :class:`~brdfkit.scene.model.Scene`, with their variance, and the store.

A reference is a Monte Carlo estimate, so it travels with its per-pixel variance (DESIGN.md
principle 6): the scene's ``path`` integrator through the moment estimator of
:mod:`brdfkit.render.moments`.

Store
    Files are keyed by *content*, not by the scene's name:
    ``<store>/<name>-<key>-spp<spp>-seed<seed>.exr`` (brdfkit's one render layout,
    :func:`brdfkit.io.write_render`: float32 radiance with its variance of the mean as the
    layer ``variance``, and spp, seed, renderer, variant, spectral or RGB, depth, pixel
    sampling and key in the header) and ``….json`` (the sidecar: scene hash, BRDF and
    conversion fingerprints, versions, variant, settings, estimator, render time, and the
    SHA-256 of the image).  References stored in the older layout — radiance (half float
    where the noise hid the rounding) and ``…-var.exr`` as two files, both digests in the
    sidecar — are read as they are (:func:`load_reference`, :func:`brdfkit.io.read_render`);
    :func:`rewrite_layout` rewrites one in the one layout under the same key.
    ``<key>`` (:func:`reference_key`) is a digest of what decides the image
    the reference estimates: the canonical scene hash (which leaves the scene's name
    out), the BRDF fingerprint (the models' values on fixed directions), the
    conversion fingerprint (the very Mitsuba scene dictionary that is rendered),
    the Mitsuba effects, ``max_depth``, the Mitsuba version and the store format.
    ``<name>`` is only a label for people: lookups match ``*-<key>-spp…-seed…``, so
    two scenes with one name never share a reference and a renamed copy of a scene
    finds the reference of the original.  The name holds no variant: an ``llvm``
    and a ``cuda`` render estimate the same image.

    A stored reference whose scene, BRDF code or conversion changed is not found
    under the new key; it is *stale*, and :func:`stale_candidates` finds it again
    by the scene's source (its file, or ``builtin:NAME``) and settings, so messages
    can say what changed.

    The sidecar is written last and is the commit marker: a reference exists only
    when its sidecar parses, its settings and hashes match the current scene, and
    its files have the digests it records.  Writers hold an exclusive
    ``fcntl.flock`` on ``.<key>-spp…-seed….lock``, readers a shared one, so two
    processes asking for the same missing reference render it once.

Where references live (:func:`default_stores`)
    The built-in suite's references ship inside the package as ``brdfkit.references``
    (the repository's top-level ``references/`` folder, mapped into the package at
    build time; :func:`package_store`).  Everything else is written to the user's
    store (:func:`user_store`): ``$BRDFKIT_REFERENCES`` if set, else
    ``$XDG_CACHE_HOME/brdfkit/references`` (``~/.cache/brdfkit/references``) — never
    into an installed package or the committed store unless that folder is named.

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
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from brdfkit.errors import UserError, quote
from brdfkit.io import RenderHeader, file_sha256
from brdfkit.params import check_int

from .converge import BUDGET_SPP, Criterion
from .moments import check_settings

#: Bumped when what a reference estimates, the estimator or the pass seeding changes (old references then
#: re-render).  2: the conversion fingerprint is that of the rendered dictionary; the BRDF fingerprint
#: covers f only.  3: files named by content key (:func:`reference_key`), not by scene name and settings.
#: The move from two files to one (:data:`LAYOUT`) left it at 3: both layouts are read, keys stay.
FORMAT_VERSION = 3
#: The files of a reference written now: one EXR in brdfkit's render layout (mean, ``variance`` layer,
#: header), float32 throughout (Mitsuba's EXR writer gives a file one pixel type; half would flush a
#: converged pixel's variance, ≲ 6e-8, to 0).  Sidecars say it as ``files.image.layers``; a sidecar with
#: a ``files.variance`` entry is of the older two-file layout.
LAYOUT = ("R, G, B", "variance.R, variance.G, variance.B")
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
                           "spp", "max_depth", "seed", "passes", "mitsuba", "pixel_sampling")
#: The sidecar fields the content key is a digest of: what decides the image a reference estimates
#: (spp and seed only decide its noise, and are named in the file name beside the key).
#: ``pixel_sampling`` is recorded only for a reference that is not the box filter's (a centre reference,
#: :mod:`brdfkit.render.pixels`), so box references keep the key they had before it existed.
KEY_FIELDS = ("format", "scene_hash", "brdf_fingerprint", "conversion_fingerprint", "effects", "max_depth",
              "mitsuba", "pixel_sampling")
#: Key fields left out of the digest where a sidecar does not have them (so older keys stay valid).
OPTIONAL_KEY_FIELDS = ("pixel_sampling",)
#: Hex digits of the content key in file names: 64 bits, no collision among any realistic number of scenes.
KEY_DIGITS = 16
#: Longest scene-name label in a file name (the key, not the label, identifies the reference).
LABEL_CHARS = 40
#: The environment variable naming the user's reference store.
STORE_ENV = "BRDFKIT_REFERENCES"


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
    """Where the parts of one stored reference live (``variance``: the older layout's second file)."""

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


def reference_key(meta: dict) -> str:
    """The content key of a reference: a digest of its sidecar's :data:`KEY_FIELDS`."""
    fields = {k: meta.get(k) for k in KEY_FIELDS if k not in OPTIONAL_KEY_FIELDS or meta.get(k) is not None}
    blob = json.dumps(fields, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:KEY_DIGITS]


def _suffix(spp: int, seed: int) -> str:
    return f"spp{spp}-seed{seed}"


def reference_name(scene_name: str, *, key: str, spp: int, seed: int) -> str:
    """The store's file stem: a label made from the scene's name, then the content key and settings."""
    from brdfkit.io import safe_stem

    label = safe_stem(scene_name)[:LABEL_CHARS].rstrip("-_.") or "scene"
    return f"{label}-{key}-{_suffix(spp, seed)}"


def reference_paths(store: Path, scene_name: str, *, key: str, spp: int, seed: int) -> ReferencePaths:
    """Where the reference of content ``key`` and these settings is written in ``store`` (labelled
    ``scene_name``); the lock is named by key and settings only, so every label of one content shares it."""
    store = Path(store)
    stem = reference_name(scene_name, key=key, spp=spp, seed=seed)
    return ReferencePaths(image=store / f"{stem}.exr", variance=store / f"{stem}-var.exr",
                          sidecar=store / f"{stem}.json", lock=store / f".{key}-{_suffix(spp, seed)}.lock")


def paths_of(sidecar: Path) -> ReferencePaths:
    """The files of the stored reference whose sidecar is ``sidecar``."""
    sidecar = Path(sidecar)
    stem = sidecar.name[:-len(".json")]
    key_and_settings = "-".join(stem.rsplit("-", 3)[1:])
    return ReferencePaths(image=sidecar.with_name(f"{stem}.exr"), variance=sidecar.with_name(f"{stem}-var.exr"),
                          sidecar=sidecar, lock=sidecar.with_name(f".{key_and_settings}.lock"))


def find_sidecars(store: Path, key: str, *, spp: int | None = None, seed: int | None = None) -> list[Path]:
    """The sidecars in ``store`` with content key ``key`` (and, when given, these spp and seed), sorted."""
    pattern = f"*-{key}-spp{'*' if spp is None else spp}-seed{'*' if seed is None else seed}.json"
    return sorted(p for p in Path(store).glob(pattern) if not p.name.startswith("."))


# --- where stores live -------------------------------------------------------------------------------


def package_store() -> Path | None:
    """The folder of the references shipped with brdfkit (the package ``brdfkit.references``, which
    is the repository's ``references/`` mapped in at build time), or None where there is none."""
    from importlib import resources

    try:
        folder = Path(str(resources.files("brdfkit.references")))
    except (ModuleNotFoundError, TypeError):
        # An editable install made before the mapping existed: the checkout's folder, if there is one.
        folder = Path(__file__).resolve().parents[2] / "references"
    return folder if folder.is_dir() else None


def user_store() -> Path:
    """The user's reference store: ``$BRDFKIT_REFERENCES`` if set, else the user cache
    (``$XDG_CACHE_HOME/brdfkit/references``, by default ``~/.cache/brdfkit/references``)."""
    named = os.environ.get(STORE_ENV, "").strip()
    if named:
        return Path(named).expanduser()
    return cache_dir() / "references"


def cache_dir() -> Path:
    """brdfkit's folder in the user cache: ``$XDG_CACHE_HOME/brdfkit`` (by default ``~/.cache/brdfkit``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "brdfkit"


def default_stores() -> tuple[list[Path], Path]:
    """(folders read, in order; the folder written): the user's store first, then the shipped one;
    new references always go to the user's store."""
    write = user_store()
    read = [write] + [p for p in [package_store()] if p is not None and p.resolve() != write.resolve()]
    return read, write


def installed_locations() -> list[Path]:
    """Folders that belong to installed Python packages (site-packages) and the shipped store:
    nothing brdfkit renders on a user's behalf is written inside them."""
    import site
    import sysconfig

    out = {Path(sysconfig.get_paths()[k]) for k in ("purelib", "platlib")}
    with contextlib.suppress(Exception):
        out.update(Path(p) for p in site.getsitepackages())
    return sorted(out)


def check_writable_store(folder: Path, *, name: str = "store") -> Path:
    """``folder`` as a place to write user references: a :class:`UserError` if it lies inside
    site-packages or is the shipped store (where a non-editable install must never be written)."""
    folder = Path(folder).expanduser()
    resolved = folder.resolve()
    shipped = package_store()
    for root in installed_locations():
        if resolved == root.resolve() or root.resolve() in resolved.parents:
            raise UserError(f"{name} {folder}: inside the installed packages ({root}); name a folder of your own "
                            f"(${STORE_ENV}) or leave it unset for the user cache")
    if shipped is not None and resolved == shipped.resolve():
        raise UserError(f"{name} {folder}: is brdfkit's shipped reference store; user references go to "
                        f"${STORE_ENV} or the user cache ({user_store()})")
    return folder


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
        specs.setdefault(json.dumps(shape.reference_material.to_spec(), sort_keys=True), shape.reference_material)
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
    pixel_sampling: str = "box"

    @property
    def key(self) -> str:
        return reference_key(self.expected)

    def paths(self, store: Path) -> ReferencePaths:
        return reference_paths(store, self.scene.name, key=self.key, spp=self.spp, seed=self.seed)


def transport(scene, effects=None, spectral: bool | None = None) -> bool:
    """Whether a reference of ``scene`` is spectral: ``spectral`` where given, else ``effects.spectral``
    where an :class:`~brdfkit.effects.Effects` is given (it states its transport), else the scene's own
    choice — spectral where it gives spectra (:meth:`brdfkit.render.service.Method.resolved`)."""
    if spectral is not None:
        return bool(spectral)
    return bool(scene.has_spectra()) if effects is None else bool(effects.spectral)


def _job(scene, *, spp, max_depth, seed, passes, effects, pixel_sampling="box", spectral=None) -> _Job:
    from brdfkit.effects import Effects
    from brdfkit.render.mitsuba_scene import mitsuba_scene_dict
    from brdfkit.scene import scene_hash

    from .pixels import check_pixel_sampling

    pixels = int(scene.camera.width) * int(scene.camera.height)
    pixel_sampling = check_pixel_sampling(pixel_sampling)
    max_depth = check_max_depth(max_depth)
    spp, seed, passes = check_settings(spp, seed, passes, pixels)
    effects = (Effects() if effects is None else effects).with_(spectral=transport(scene, effects, spectral))
    fx = mitsuba_effects(effects)
    effects = effects.with_(**fx)
    d = mitsuba_scene_dict(scene, max_depth=max_depth, integrator="path", spp=spp, seed=seed, effects=effects)
    mi = _mitsuba()
    # A reference renders each shape's truth: its identity is that of the scene with every truth drawn (the
    # same reference for every stand-in of one truth; unchanged for a scene that names no truths).
    expected = {"format": FORMAT_VERSION, "scene_hash": scene_hash(scene.with_truths()), "brdf_fingerprint": brdf_fingerprint(scene),
                "conversion_fingerprint": conversion_fingerprint(d), "effects": fx, "spp": spp,
                "max_depth": max_depth, "seed": seed, "passes": passes, "mitsuba": mi.__version__}
    if pixel_sampling != "box":
        expected["pixel_sampling"] = pixel_sampling
    return _Job(scene, spp, max_depth, seed, passes, effects, d, expected, pixel_sampling)


def expected_meta(scene, *, spp: int, max_depth: int, seed: int, passes: int | None = None, effects=None,
                  pixel_sampling: str = "box", spectral: bool | None = None) -> dict:
    """The sidecar fields a stored reference must have to be reused for ``scene`` and these settings
    (``spectral``: :func:`transport`)."""
    return _job(scene, spp=spp, max_depth=max_depth, seed=seed, passes=passes, effects=effects,
                pixel_sampling=pixel_sampling, spectral=spectral).expected


def scene_origin(scene) -> str:
    """Where a scene came from, as stale references are matched: ``builtin:NAME``, a scene file's
    absolute path, or the scene's own ``source`` label (a scene made from text)."""
    source = str(getattr(scene, "source", "") or "")
    if source and not source.startswith("builtin:") and Path(source).is_file():
        return str(Path(source).resolve())
    return source or f"name:{scene.name}"


def mismatches(meta: dict, expected: dict) -> list[str]:
    """Why a stored sidecar does not serve ``expected`` (empty when it does)."""
    return [f"{k}: stored {meta.get(k)!r}, wanted {expected[k]!r}" for k in _FIELDS_THAT_MUST_MATCH
            if k in expected and meta.get(k) != expected[k]]


# --- rendering ------------------------------------------------------------------------------------


def _mitsuba():
    from brdfkit.backend import mitsuba

    return mitsuba()


def render_reference(scene, *, spp: int | None = None, max_depth: int, seed: int = 0, passes: int | None = None,
                     effects=None, progress: bool | None = None,
                     on_pass: Callable[[int], None] | None = None, pixel_sampling: str = "box",
                     spectral: bool | None = None, converge: Criterion | None = None) -> Reference:
    """Render ``scene`` with Mitsuba's ``path`` integrator (``max_depth`` 2 = direct light only) and
    return the image, its variance and the sidecar metadata, without touching any store.

    ``effects``: an :class:`~brdfkit.effects.Effects` (ambient, specular and area_lights
    apply; None = all on).  ``spectral``: None renders a scene that gives spectra spectrally (unless
    ``effects`` states RGB), True/False forces (:func:`transport`).  ``pixel_sampling``: ``"box"``
    (the pixel's average) or ``"centre"`` (the radiance through each pixel's centre;
    :mod:`brdfkit.render.pixels`).  Rendered by the render service (:func:`brdfkit.render.service.render`).
    ``converge``: a :class:`~brdfkit.render.converge.Criterion` instead of ``spp`` — rendered until it holds
    or its budget is spent (the sidecar's ``convergence`` table says which).
    """
    if _check_converge(spp, passes, converge):
        return _render_converged(scene, converge, max_depth=max_depth, seed=seed, effects=effects,
                                 pixel_sampling=pixel_sampling, spectral=spectral, progress=progress)
    return _render(_job(scene, spp=spp, max_depth=max_depth, seed=seed, passes=passes, effects=effects,
                        pixel_sampling=pixel_sampling, spectral=spectral), progress=progress, on_pass=on_pass)


def _check_converge(spp, passes, converge) -> bool:
    """Whether a request is for a converged reference (``converge``, no spp or passes), else one of ``spp``."""
    if converge is None:
        if spp is None:
            raise UserError("spp: a reference needs spp, or a convergence criterion (converge=Criterion())")
        return False
    if not isinstance(converge, Criterion):
        raise UserError(f"converge: expected a brdfkit.render.converge.Criterion, got {quote(converge)}")
    if spp is not None or passes is not None:
        raise UserError("spp/passes and converge: a converged reference chooses its own spp (criterion.start_spp "
                        "to criterion.max_spp); give one or the other")
    return True


def _render(job: _Job, *, progress=None, on_pass=None) -> Reference:
    from .service import render

    method = _method(job)
    out = render(job.scene, method, spp=job.spp, seed=job.seed, passes=job.passes, progress=progress, on_pass=on_pass)
    meta = _meta(job, out, seconds=out.seconds + out.compile_seconds, pass_seeds=out.meta["pass_seeds"])
    return Reference(out.image, out.variance, meta)


def _method(job: _Job):
    from .service import Method

    return Method.mitsuba(max_depth=job.max_depth, effects=job.effects, spectral=bool(job.effects.spectral),
                          pixel_sampling=job.pixel_sampling, aovs=False)


def _meta(job: _Job, out, *, seconds: float, pass_seeds: str) -> dict:
    """The sidecar of ``job``'s reference rendered as ``out`` (a service :class:`~brdfkit.render.service.Render`,
    the first batch's for a converged reference)."""
    meta = dict(job.expected)
    meta.update({
        "renderer": "mitsuba", "scene": job.scene.name, "scene_source": scene_origin(job.scene), "key": job.key,
        "resolution": out.meta["resolution"], "integrator": "path", "pass_seeds": pass_seeds,
        "estimator": out.meta["estimator"], "variance_of": out.meta["variance_of"], "variant": out.meta["variant"],
        "drjit": out.meta["drjit"], "brdfkit": out.meta["brdfkit"],
        "render_time_s": round(seconds, 3),
        "first_pass_s": round(out.moments.first_pass_seconds, 3), "scene_build_s": out.meta["scene_build_s"],
        "created_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    })
    return meta


# --- references that converge ------------------------------------------------------------------------


def _render_converged(scene, criterion: Criterion, *, max_depth, seed, effects, pixel_sampling="box", spectral=None,
                      progress=None, on_round=None) -> Reference:
    """Render a reference until ``criterion`` holds or its budget is spent (:mod:`brdfkit.render.converge`);
    the sidecar's ``convergence`` table states the criterion, the values reached and the spp."""
    from .converge import record, render_converged

    start = _job(scene, spp=criterion.start_spp, max_depth=max_depth, seed=seed, passes=None, effects=effects,
                 pixel_sampling=pixel_sampling, spectral=spectral)
    c = render_converged(scene, _method(start), seed=start.seed, criterion=criterion, progress=progress,
                         on_round=on_round)
    job = _job(scene, spp=c.moments.spp, max_depth=max_depth, seed=seed, passes=c.batches * c.passes_per_batch,
               effects=effects, pixel_sampling=pixel_sampling, spectral=spectral)
    conv = record(c, criterion)
    meta = _meta(job, c.first, seconds=c.seconds, pass_seeds=conv["batches"]["seeds"])
    meta["convergence"] = conv
    return Reference(c.moments.image, c.moments.variance, meta)


def _find_converged(stores: list[Path], scene, criterion: Criterion, *, max_depth, seed, effects,
                    pixel_sampling="box", spectral=None) -> tuple[Reference | None, list[str]]:
    """The stored reference of these settings rendered to ``criterion`` (at whatever spp it reached)."""
    start = _job(scene, spp=criterion.start_spp, max_depth=max_depth, seed=seed, passes=None, effects=effects,
                 pixel_sampling=pixel_sampling, spectral=spectral)
    reasons: list[str] = []
    for store in stores:
        for sidecar in find_sidecars(store, start.key, seed=start.seed):
            try:
                meta = read_sidecar(sidecar)
            except UserError as err:
                reasons.append(str(err))
                continue
            conv = meta.get("convergence")
            if not (isinstance(conv, dict) and criterion.serves(conv.get("criterion"))
                    and (conv.get("converged") or conv["criterion"].get("max_spp", 0) >= criterion.max_spp)):
                reasons.append(f"{sidecar.name}: not rendered to this convergence criterion")
                continue
            try:
                job = _job(scene, spp=meta.get("spp"), max_depth=max_depth, seed=seed, passes=meta.get("passes"),
                           effects=effects, pixel_sampling=pixel_sampling, spectral=spectral)
            except UserError as err:
                reasons.append(f"{sidecar.name}: {err}")
                continue
            with _locked(paths_of(sidecar).lock, exclusive=False):
                ref, why = _try_load(sidecar, job.expected)
            if ref is not None:
                return ref, []
            reasons += why
    return None, reasons


def reference_pass_seeds(meta: dict) -> list[int]:
    """Every Mitsuba seed a stored reference's samples were drawn with (a converged one's batches,
    :func:`brdfkit.render.converge.batch_pass_seeds`; else ``seed·passes + k``)."""
    from .converge import batch_pass_seeds
    from .moments import pass_seeds

    conv = meta.get("convergence")
    if isinstance(conv, dict):
        b = conv["batches"]
        return batch_pass_seeds(int(meta["seed"]), int(b["count"]), int(b["passes"]))
    return pass_seeds(int(meta["seed"]), int(meta.get("passes", 1)))


def converged(meta: dict) -> bool | None:
    """Whether a reference met its convergence criterion (its sidecar's ``convergence`` table): False where
    it spent its budget first, None for one rendered at a fixed spp."""
    conv = meta.get("convergence")
    return conv.get("converged") if isinstance(conv, dict) else None


def convergence_line(meta: dict) -> str:
    """One line on a reference's measured convergence (its sidecar's ``convergence`` table), or that it
    was rendered at a fixed spp."""
    from .converge import summary

    conv = meta.get("convergence")
    return summary(conv) if isinstance(conv, dict) else f"fixed {meta.get('spp')} spp (no convergence criterion)"


# --- the store ---------------------------------------------------------------------------------------


@contextlib.contextmanager
def _locked(path: Path, exclusive: bool) -> Iterator[None]:
    """Hold ``flock`` on ``path``: exclusive (creating the lock file) or shared.

    A shared lock is taken only where the lock file exists, so reading a store creates nothing in it
    (the shipped store inside an installed package is only ever read).  Reading unlocked is safe:
    the sidecar is written last and records both images' digests, so a reader racing a writer sees
    no reference, or a whole one.

    The exclusive holder removes the lock file before it lets go, so a store holds no ``.<key>….lock``
    once its writes are done (``git add references`` adds none).  A waiter that then wakes holding the
    lock of a removed file sees that the path no longer names its file and takes the lock anew, so two
    writers never hold "the" lock at once.
    """
    if not exclusive:
        try:
            fd = os.open(path, os.O_RDONLY)
        except OSError:
            yield  # no lock file (nobody is writing here) or a store we cannot open
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_SH)
            yield
        finally:
            os.close(fd)  # closing releases the lock
        return
    while True:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as err:
            raise UserError(f"{path.parent}: cannot write the reference store ({err.strerror})") from None
        fcntl.flock(fd, fcntl.LOCK_EX)
        try:
            current = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            current = False
        if current:
            break
        os.close(fd)  # the holder before us removed this file: lock the path's file anew
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)
        os.close(fd)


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
    """Load a stored reference by its sidecar, checking its files against the digests it records: the one
    EXR of the render layout, or the older layout's image and ``-var.exr``."""
    from brdfkit.io import read_exr, read_render, sidecar_file

    sidecar = Path(sidecar)
    meta = read_sidecar(sidecar)
    parts = ("image", "variance") if "variance" in meta["files"] else ("image",)
    paths = [sidecar_file(sidecar, meta["files"], part) for part in parts]
    if len(paths) == 2:  # the older layout: the mean and its variance as two files
        image, variance = (read_exr(path)[..., :3] for path in paths)
    else:
        stored = read_render(paths[0])
        if stored.variance is None:
            raise UserError(f"{paths[0]}: has no variance layer; a stored reference carries its variance of the mean")
        image, variance = stored.image[..., :3], stored.variance
    if image.shape != variance.shape:
        raise UserError(f"{sidecar}: image {image.shape} and variance {variance.shape} differ in shape")
    return Reference(image, variance, meta, sidecar)


def _try_load(sidecar: Path, expected: dict) -> tuple[Reference | None, list[str]]:
    if not sidecar.exists():
        return None, ["no stored reference"]
    try:
        meta = read_sidecar(sidecar)
    except UserError as err:
        return None, [str(err)]
    reasons = mismatches(meta, expected)
    if reasons:
        return None, reasons
    try:
        return load_reference(sidecar), []
    except UserError as err:
        return None, [str(err)]


def _find_current(stores: list[Path], job: "_Job", *, lock: bool = True) -> tuple[Reference | None, list[str]]:
    """The first usable stored reference of ``job`` in ``stores`` (each read under its shared lock,
    unless the caller holds the exclusive one: ``lock=False``)."""
    reasons: list[str] = []
    for store in stores:
        for sidecar in find_sidecars(store, job.key, spp=job.spp, seed=job.seed):
            with _locked(paths_of(sidecar).lock, exclusive=False) if lock else contextlib.nullcontext():
                ref, why = _try_load(sidecar, job.expected)
            if ref is not None:
                return ref, []
            reasons += why
    return None, reasons


def stale_candidates(stores: list[Path], scene, *, max_depth: int, effects=None, spp: int | None = None,
                     seed: int | None = None, key: str | None = None,
                     pixel_sampling: str = "box") -> list[tuple[Path, dict]]:
    """Stored references of the same scene (by :func:`scene_origin`) and settings whose content key is
    not ``key`` (the current one): what a changed scene file, BRDF formula or conversion left behind.
    (sidecar, meta) pairs, newest first."""
    origin = scene_origin(scene)
    fx = mitsuba_effects(effects)
    defaults = mitsuba_effects(None)
    out = []
    for store in stores:
        for sidecar in stored_references(store):
            try:
                meta = read_sidecar(sidecar)
            except UserError:
                continue
            # Effects a sidecar older than a switch does not name had that switch's default value.
            stored_fx = {**defaults, **(meta.get("effects") or {})} if isinstance(meta.get("effects"), dict) else None
            if (meta.get("scene_source") != origin or meta.get("max_depth") != max_depth
                    or stored_fx != fx or meta.get("pixel_sampling", "box") != pixel_sampling
                    or (spp is not None and meta.get("spp") != spp)
                    or (seed is not None and meta.get("seed") != seed) or reference_key(meta) == key):
                continue
            out.append((sidecar, meta))
    return sorted(out, key=lambda sm: str(sm[1].get("created_utc", "")), reverse=True)


def store_reference(ref: Reference, paths: ReferencePaths) -> Reference:
    """Write ``ref`` to ``paths``: sidecar removed first, the image (mean and variance layer) next, sidecar
    (with its digest) last; an older layout's ``-var.exr`` goes after the new sidecar is written.

    The caller holds the exclusive lock.  A process killed at any point leaves
    either no sidecar (so no reference) or a sidecar whose digest matches.
    """
    from brdfkit.io import write_render, write_text

    for tmp in paths.temp_glob():  # left by a writer that was killed; we hold the lock, so none is live
        with contextlib.suppress(OSError):
            tmp.unlink()
    with contextlib.suppress(FileNotFoundError):
        paths.sidecar.unlink()
    if not (np.all(np.isfinite(ref.image)) and np.all(np.isfinite(ref.variance))):
        raise UserError(f"{paths.sidecar}: the render overflowed float32 (a light too bright or too close to a "
                        "surface); nothing stored")
    meta = dict(ref.meta)
    write_render(paths.image, ref.image, ref.variance, header=RenderHeader.from_meta(meta))
    meta["files"] = {
        "image": {"name": paths.image.name, "sha256": file_sha256(paths.image, cached=False),
                  "dtype": "float32", "layers": list(LAYOUT),
                  "content": "radiance, linear Rec.709 RGB, and its variance of the pixel mean (layer 'variance')"},
    }
    write_text(paths.sidecar, json.dumps(meta, indent=1, sort_keys=True) + "\n")
    with contextlib.suppress(FileNotFoundError):
        paths.variance.unlink()
    return load_reference(paths.sidecar)


def rewrite_layout(sidecar: Path) -> Reference:
    """Rewrite a reference stored in the older two-file layout in the one layout, under the same name and
    key (the pixels are unchanged: half floats are exact in float32); a reference already in it is
    returned as it is."""
    paths = paths_of(sidecar)
    with _locked(paths.lock, exclusive=True):
        ref = load_reference(paths.sidecar)
        if "variance" not in ref.meta["files"]:
            return ref
        return store_reference(ref, paths)


def get_reference(scene, *, spp: int | None = None, max_depth: int, seed: int = 0, store: Path | None = None,
                  render_if_missing: bool = True, refresh: bool = False, passes: int | None = None,
                  effects=None, progress: bool | None = None,
                  on_pass: Callable[[int], None] | None = None, pixel_sampling: str = "box",
                  spectral: bool | None = None, converge: Criterion | None = None) -> Reference:
    """The stored reference of ``scene`` for these settings, rendered (and stored) if missing or stale.

    ``store``: one folder, read and written; None (the default) reads the user's store and then the
    references shipped with brdfkit, and writes to the user's store (:func:`default_stores`).
    A stored reference is used when its content key (:func:`reference_key`) and settings match;
    otherwise it is rendered and stored (``refresh`` forces that).  With ``render_if_missing``
    False a missing or stale reference is a :class:`UserError` saying why (for a stale one: what
    changed since it was stored).  ``effects``, ``spectral`` and ``converge`` as for :func:`render_reference`:
    a converged reference is found by its criterion, at whatever spp it reached.
    """
    if _check_converge(spp, passes, converge):
        return _get_converged(scene, converge, max_depth=max_depth, seed=seed, store=store, effects=effects,
                              pixel_sampling=pixel_sampling, spectral=spectral, render_if_missing=render_if_missing,
                              refresh=refresh, progress=progress)
    job = _job(scene, spp=spp, max_depth=max_depth, seed=seed, passes=passes, effects=effects,
               pixel_sampling=pixel_sampling, spectral=spectral)
    read, write = _stores(store)
    if not refresh:
        ref, reasons = _find_current(read, job)
        if ref is not None:
            return ref
        if not render_if_missing:
            stale = stale_candidates(read, scene, max_depth=job.max_depth, effects=job.effects, spp=job.spp,
                                     seed=job.seed, key=job.key, pixel_sampling=job.pixel_sampling)
            if stale:
                reasons = [f"stale {stale[0][0]}: " + "; ".join(mismatches(stale[0][1], job.expected))]
            raise UserError(f"{job.paths(write).sidecar}: no usable reference for scene {quote(scene.name)} "
                            f"({'; '.join(reasons) or 'no stored reference'}); render it with "
                            "render_if_missing=True")
    return _store_job(job, write, lambda: _render(job, progress=progress, on_pass=on_pass), reuse=not refresh)


def _get_converged(scene, criterion, *, max_depth, seed, store, effects, pixel_sampling, spectral,
                   render_if_missing, refresh, progress) -> Reference:
    read, write = _stores(store)
    settings = dict(max_depth=max_depth, seed=seed, effects=effects, pixel_sampling=pixel_sampling, spectral=spectral)
    if not refresh:
        ref, reasons = _find_converged(read, scene, criterion, **settings)
        if ref is not None:
            return ref
        if not render_if_missing:
            start = _job(scene, spp=criterion.start_spp, passes=None, **settings)
            raise UserError(f"{write}: no reference of scene {quote(scene.name)} (key {start.key}, seed {start.seed}) "
                            f"rendered to the convergence criterion ({'; '.join(reasons) or 'no stored reference'}); "
                            "render it with render_if_missing=True (brdfkit references)")
    ref = _render_converged(scene, criterion, progress=progress, **settings)
    return _keep_converged(ref, scene, criterion, write, settings)


def _keep_converged(ref: Reference, scene, criterion: Criterion, store: Path, settings: dict) -> Reference:
    """Store a converged reference under the job of the spp and passes it reached."""
    meta = ref.meta
    if not isinstance(meta.get("convergence"), dict) or not criterion.serves(meta["convergence"].get("criterion")):
        raise UserError(f"{store}: the reference given was not rendered to this convergence criterion")
    job = _job(scene, spp=meta.get("spp"), passes=meta.get("passes"), **settings)
    _check_rendered_here(meta, job)
    return _store_job(job, store, lambda: ref, reuse=False)


def _stores(store: Path | None) -> tuple[list[Path], Path]:
    """(folders read, folder written) for a ``store`` argument: None = :func:`default_stores`, the written
    one checked writable; a folder = that folder alone."""
    if store is not None:
        return [Path(store)], Path(store)
    read, write = default_stores()
    check_writable_store(write, name=f"${STORE_ENV}" if os.environ.get(STORE_ENV) else "the user store")
    return read, write


def _check_rendered_here(meta: dict, job: "_Job") -> None:
    """A reference rendered elsewhere (a Dask worker) must carry this process's content key for ``job``."""
    if meta.get("key") != job.key:
        why = "; ".join(mismatches(meta, job.expected)) or "a different content key"
        raise UserError(f"{job.paths(Path('.')).sidecar.name}: the reference rendered elsewhere is not this "
                        f"scene's here ({why}): run the same brdfkit and Mitsuba on the workers as on the client")


def _store_job(job: _Job, store: Path, make: Callable[[], Reference], *, reuse: bool = True) -> Reference:
    """Store ``make()`` as ``job``'s reference in ``store`` under the exclusive lock; with ``reuse``, the
    reference another process stored while this one waited for the lock instead (``make`` not called)."""
    paths = job.paths(store)
    with _locked(paths.lock, exclusive=True):
        if reuse:
            ref, _ = _find_current([store], job, lock=False)
            if ref is not None:
                return ref
        return store_reference(make(), paths)


def find_reference(scene, *, spp: int | None = None, max_depth: int, seed: int = 0, store: Path | None = None,
                   effects=None, pixel_sampling: str = "box", spectral: bool | None = None,
                   converge: Criterion | None = None) -> Reference | None:
    """The current stored reference of ``scene`` for these settings (as :func:`get_reference` finds it), or
    None where it has to be rendered: what a client that renders references elsewhere (on Dask workers,
    :mod:`brdfkit.render.dispatch`) asks first."""
    read = default_stores()[0] if store is None else [Path(store)]
    if _check_converge(spp, None, converge):
        return _find_converged(read, scene, converge, max_depth=max_depth, seed=seed, effects=effects,
                               pixel_sampling=pixel_sampling, spectral=spectral)[0]
    job = _job(scene, spp=spp, max_depth=max_depth, seed=seed, passes=None, effects=effects,
               pixel_sampling=pixel_sampling, spectral=spectral)
    return _find_current(read, job)[0]


def keep_reference(ref: Reference, scene, *, spp: int | None = None, max_depth: int, seed: int = 0,
                   store: Path | None = None, effects=None, pixel_sampling: str = "box", spectral: bool | None = None,
                   converge: Criterion | None = None) -> Reference:
    """Store ``ref``, rendered elsewhere (a Dask worker) by :func:`render_reference` with these very
    arguments, as :func:`get_reference` stores what it renders (the store's lock; images first, sidecar
    last); where another process stored it meanwhile, that one is kept and returned.  A render whose content
    key is not this process's (the worker runs another brdfkit or Mitsuba) is a :class:`UserError`."""
    if _check_converge(spp, None, converge):
        return _keep_converged(ref, scene, converge, _stores(store)[1], dict(max_depth=max_depth, seed=seed, effects=effects,
                                                                   pixel_sampling=pixel_sampling, spectral=spectral))
    job = _job(scene, spp=spp, max_depth=max_depth, seed=seed, passes=None, effects=effects,
               pixel_sampling=pixel_sampling, spectral=spectral)
    _check_rendered_here(ref.meta, job)
    return _store_job(job, _stores(store)[1], lambda: ref)


def stored_references(store: Path | None = None) -> list[Path]:
    """The sidecars in ``store`` (default: the shipped store), sorted."""
    store = package_store() if store is None else Path(store)
    if store is None or not Path(store).is_dir():
        return []
    return sorted(p for p in Path(store).glob("*.json") if not p.name.startswith("."))


def stale_reasons(sidecar: Path, scene) -> list[str]:
    """Why the stored reference at ``sidecar`` no longer matches ``scene`` (empty when current)."""
    meta = read_sidecar(sidecar)
    from brdfkit.effects import Effects

    expected = expected_meta(scene, spp=meta.get("spp"), max_depth=meta.get("max_depth"),
                             seed=meta.get("seed"), passes=meta.get("passes"),
                             effects=Effects().with_(**(meta.get("effects") or {})),
                             pixel_sampling=meta.get("pixel_sampling", "box"))
    reasons = mismatches(meta, expected)
    if not reasons and not sidecar.name.endswith(f"-{reference_key(expected)}-{_suffix(meta['spp'], meta['seed'])}.json"):
        reasons = [f"file name: not named by its content key {reference_key(expected)}"]
    return reasons


def remove_reference(sidecar: Path) -> None:
    """Delete a stored reference: its sidecar first (so it stops existing at once), then its images."""
    paths = paths_of(sidecar)
    with _locked(paths.lock, exclusive=True):
        for f in (paths.sidecar, paths.image, paths.variance):
            with contextlib.suppress(FileNotFoundError):
                f.unlink()


# --- the committed references of the built-in suite ----------------------------------------------------

#: The repository's reference folder, where ``brdfkit references`` writes: ``references/`` of this
#: checkout (absent in a wheel install, whose shipped store is read-only: :func:`package_store`).
REPO_STORE = Path(__file__).resolve().parents[2] / "references"
#: Settings of the committed references: full light transport (unbounded depth, Russian roulette),
#: rendered to :data:`SUITE_CRITERION` (from 4096 spp, within a budget of 16384), two independent seeds so
#: every metric can be reported next to its noise floor.  :data:`SUITE_SPP` is the criterion's first round.
SUITE_CRITERION = Criterion()
SUITE_SPP = SUITE_CRITERION.start_spp
SUITE_MAX_DEPTH = -1
SUITE_SEEDS = (0, 1)


def suite_reference(scene, *, seed: int = SUITE_SEEDS[0], store: Path | None = None,
                    render_if_missing: bool = True, progress: bool | None = None) -> Reference:
    """The committed full-transport reference of a built-in scene (rendered and stored if missing
    or stale).  ``seed`` in :data:`SUITE_SEEDS` picks one of the two independent references.  A scene
    that gives spectra is rendered spectrally (its truth); an RGB scene in RGB.  ``store`` as for
    :func:`get_reference`."""
    return get_reference(scene, store=store, render_if_missing=render_if_missing, progress=progress,
                         **suite_settings(scene, seed))


def suite_settings(scene, seed: int = SUITE_SEEDS[0]) -> dict:
    """The :func:`get_reference` settings of a built-in scene's full-transport reference of ``seed``:
    rendered to :data:`SUITE_CRITERION`."""
    from brdfkit.effects import Effects

    return {"converge": SUITE_CRITERION, "max_depth": SUITE_MAX_DEPTH, "seed": seed,
            "effects": Effects(spectral=scene.has_spectra())}


#: The direct-light references shipped beside them, one per built-in scene (NPR ones included: their
#: geometry is checked in the physical form): what ``render_regression.check_render(scene,
#: renderer="local")`` checks the local renderer against (brdfkit.testing), offline.
DIRECT_SPP = 1024
#: Their convergence criterion: from :data:`DIRECT_SPP`, within the full-transport references' budget
#: (:data:`~brdfkit.render.converge.BUDGET_SPP`; a budget of 4096 left four of the twelve unconverged, by
#: FLIP(halves) 0.0198 or by 1–5 fireflies).
DIRECT_CRITERION = Criterion(start_spp=DIRECT_SPP, max_spp=BUDGET_SPP)
DIRECT_MAX_DEPTH = 2
DIRECT_SEED = 0


def direct_effects(scene):
    """The effects of a scene's direct-light reference: the Mitsuba side of the report's correctness pair
    (:mod:`brdfkit.report.questions`) — RGB transport (the local renderer's), and no ambient light where
    something can occlude it (the local ambient term is unoccluded by design)."""
    from brdfkit.effects import Effects
    from brdfkit.plan.structure import plan

    p = plan(scene)
    return Effects(ambient=not (p.ambient and p.shadows))


def direct_reference(scene, *, store: Path | None = None, render_if_missing: bool = True,
                     progress: bool | None = None) -> Reference:
    """The committed direct-light reference of a built-in scene (rendered and stored if missing or stale);
    ``store`` as for :func:`get_reference`."""
    return get_reference(scene, store=store, render_if_missing=render_if_missing, progress=progress,
                         **direct_settings(scene))


def direct_settings(scene) -> dict:
    """The :func:`get_reference` settings of a built-in scene's direct-light reference."""
    return {"converge": DIRECT_CRITERION, "max_depth": DIRECT_MAX_DEPTH, "seed": DIRECT_SEED, "effects": direct_effects(scene)}


def check_store(store: Path | None = None, names=None) -> dict[str, list[str]]:
    """Every stored reference in ``store`` (default: the shipped one), with why it is stale (empty
    list: current); a reference of anything but a built-in scene is listed as such.  ``names``: only the
    references of those built-in scenes (by the sidecar's ``scene_source``)."""
    from brdfkit.scene import builtin_names, load_scene

    out: dict[str, list[str]] = {}
    builtins = set(builtin_names())
    for sidecar in stored_references(store):
        try:
            source = str(read_sidecar(sidecar).get("scene_source", ""))
        except UserError as err:
            out[sidecar.name] = [str(err)]
            continue
        name = source.removeprefix("builtin:")
        if names is not None and (not source.startswith("builtin:") or name not in names):
            continue
        if not source.startswith("builtin:") or name not in builtins:
            out[sidecar.name] = [f"scene source {source!r} is not a built-in scene"]
            continue
        reasons = stale_reasons(sidecar, load_scene(name))
        if not reasons:
            try:
                load_reference(sidecar)
            except UserError as err:
                reasons = [str(err)]
        out[sidecar.name] = reasons
    return out
