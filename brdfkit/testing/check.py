"""Checks against references, in pytest or not: :func:`assert_matches_reference`, and the references a
regression test keeps (:class:`RegressionStore`).

A test's reference is one of:

- **a brdfkit scene's path-traced reference** (mean and variance, Mitsuba ``path``): looked up by
  content key (:func:`brdfkit.render.references.reference_key`) in the regression store and then
  in the references shipped with brdfkit, at any stored spp;
- **a snapshot**: the image a test stored earlier (with its variance when it had one), named by
  the test — for a renderer's own output, as pytest-regressions keeps its images;
- **an explicit image** (an array or EXR file), checked as given.

The update flow (``mode``): ``"check"`` never writes — a missing or stale reference fails, naming
the command that creates it; ``"regen"`` (re)writes the references that are missing, stale or (for
snapshots) differ, and the check still fails, so nobody regenerates by accident; ``"regen-all"``
rewrites every reference the run touches and checks against the new one.  A scene reference is
rendered at the spp of the one it replaces (else the requested spp, else :data:`DEFAULT_REFERENCE_SPP`)
with a fresh seed, and stored with its variance.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import secrets
from dataclasses import dataclass
from pathlib import Path

from brdfkit.errors import UserError, quote

from .decision import Verdict, match_reference
from .inputs import Rendered, as_scene, default_effects, load_image

#: Default results folder of :func:`assert_matches_reference` outside pytest (relative to the working folder).
DEFAULT_RESULTS = Path("brdfkit-results")
#: spp of a scene reference created without one given: the built-in suite's.
DEFAULT_REFERENCE_SPP = 4096
#: Fresh seeds of regenerated references are drawn from [FRESH_SEED_MIN, FRESH_SEED_LIMIT): above the
#: suite's 0 and 1, and small enough that pass seeds ``seed·passes + k`` stay 32-bit for 4096 passes.
FRESH_SEED_MIN, FRESH_SEED_LIMIT = 2, 1 << 20
MODES = ("check", "regen", "regen-all")
#: The sub-folder of a regression store that holds snapshots (scene references sit at its top level).
SNAPSHOTS = "snapshots"


class ReferenceMismatch(AssertionError):
    """A check failed; ``verdict`` says why (its message has one line per failed criterion)."""

    def __init__(self, message: str, verdict: Verdict | None = None):
        super().__init__(message)
        self.verdict = verdict


class ReferenceUnavailable(AssertionError):
    """A reference is missing or stale; the message names the command that (re)creates it."""


def _utc() -> str:
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def check_images(obtained: Rendered, reference: Rendered | None, *, name: str, results: Path | None,
                 context: list[str] | None = None, **rule) -> Verdict:
    """Decide, and on failure write the files under ``results`` and raise :class:`ReferenceMismatch`."""
    rule = dict(rule)
    if reference is not None and reference.variance is not None:
        rule.setdefault("reference_spp", reference.meta.get("spp"))
    if obtained.variance is not None:
        rule.setdefault("test_spp", obtained.meta.get("spp"))
    wanted = rule.get("pixel_sampling", "box")
    stored = None if reference is None else reference.meta.get("pixel_sampling")
    if stored is None and reference is not None and "scene_hash" in reference.meta:
        stored = "box"  # a brdfkit reference that names no pixel sampling is the box filter's
    if stored is not None and stored != wanted:
        raise UserError(f"pixel_sampling={wanted!r}: the reference {reference.label} estimates {stored!r} pixels; "
                        f"check against a reference of {wanted!r} pixels (scene=… with pixel_sampling={wanted!r} "
                        "renders and stores one)")
    verdict = match_reference(obtained.image, None if reference is None else reference.image,
                              variance=None if reference is None else reference.variance,
                              test_variance=obtained.variance, **rule)
    if not verdict.passed:
        if results is not None:
            from .results import write_failure

            verdict.files = write_failure(results, name, verdict, obtained, reference,
                                          exposure=float(rule.get("exposure", 0.0)), context=context)
        lines = [f"{name}: {verdict.summary()}"] + [f"  {c}" for c in (context or [])]
        if verdict.files is not None:
            lines.append(f"  summary of all failures: {Path(verdict.files).parent / 'index.html'}")
        raise ReferenceMismatch("\n".join(lines), verdict)
    return verdict


def assert_matches_reference(image, reference=None, *, variance=None, test_variance=None, name: str = "check",
                             results: str | Path | None = DEFAULT_RESULTS, **rule) -> Verdict:
    """Check ``image`` against ``reference``; raise :class:`ReferenceMismatch` (an AssertionError) if it
    does not match, after writing the failure's files under ``results`` (None: write nothing).

    ``image``, ``reference``: ``(H, W, 3)`` arrays, EXR files (their ``variance`` layer is read), or
    objects with ``image`` and ``variance`` (a stored reference, :func:`render_scene`'s result).
    ``variance``/``test_variance``: the reference's/the image's variance of the pixel mean, when not
    carried by the inputs.  ``rule``: the options of :func:`brdfkit.testing.match_reference`
    (``alpha``, ``pass_fraction``, ``rtol``, ``atol``, ``metrics``, ``expected_mean``, ``mean_rtol``,
    ``mask``, ``exposure``, ``reference_spp``, ``test_spp``, ``pixel_sampling``, ``edges``,
    ``edge_mask``).  The spp behind each variance is read from the inputs where they carry it
    (brdfkit's stored references, :func:`render_scene`'s result, an EXR written by ``brdfkit render``);
    give ``test_spp=`` for any other image with a variance.  Returns the :class:`Verdict` when it matches.
    """
    obtained = load_image(image, variance=test_variance, label="image")
    ref = None if reference is None else load_image(reference, variance=variance, label="reference")
    return check_images(obtained, ref, name=name, results=None if results is None else Path(results), **rule)


# --- the references a regression test keeps ---------------------------------------------------------


@dataclass
class Resolved:
    """A reference found or (re)written by :class:`RegressionStore`: ``status`` is "found",
    "created" or "regenerated"; ``where`` its file."""

    reference: Rendered
    status: str
    where: Path
    note: str = ""


class RegressionStore:
    """The references of a test run: ``folder`` (read and written), the shipped store (read only).

    ``command``, given to each lookup, is the exact command line that regenerates the reference
    (the plugin passes ``pytest --brdfkit-regen <node id>``); the messages name it.
    """

    def __init__(self, folder: Path, *, mode: str = "check"):
        from brdfkit.render.references import check_writable_store

        if mode not in MODES:
            raise UserError(f"mode={quote(mode)}: expected one of {', '.join(MODES)}")
        self.folder = check_writable_store(Path(folder), name="reference store")
        self.mode = mode
        self.written: list[Path] = []

    # -- scene references --

    def _read_stores(self) -> list[Path]:
        from brdfkit.render.references import package_store

        shipped = package_store()
        return [self.folder] + ([shipped] if shipped is not None and shipped.resolve() != self.folder.resolve() else [])

    def scene_reference(self, scene, *, max_depth: int = -1, effects=None, spp: int | None = None,
                        what: str = "", command: str = "mode='regen'", pixel_sampling: str = "box") -> Resolved:
        from brdfkit.render import references as R

        scene = as_scene(scene)
        effects = default_effects(scene) if effects is None else effects
        job_meta = R.expected_meta(scene, spp=2, max_depth=max_depth, seed=0, effects=effects,
                                   pixel_sampling=pixel_sampling)
        key = R.reference_key(job_meta)
        stores = self._read_stores()
        found = None
        for store in stores:
            sidecars = R.find_sidecars(store, key, spp=spp)
            for sidecar in sorted(sidecars, key=lambda p: -int(R.read_sidecar(p).get("spp", 0))):
                try:
                    meta = R.read_sidecar(sidecar)
                    if R.stale_reasons(sidecar, scene):
                        continue
                    found = R.load_reference(sidecar)
                    break
                except UserError:
                    continue
            if found is not None:
                break
        settings = (f"max_depth {max_depth}" + (f", {spp} spp" if spp else "")
                    + ("" if pixel_sampling == "box" else f", pixel sampling {pixel_sampling}"))
        if found is not None and self.mode != "regen-all":
            return Resolved(Rendered(found.image, found.variance, str(found.path), found.meta), "found", found.path)
        stale = R.stale_candidates(stores, scene, max_depth=max_depth, effects=effects, spp=spp, key=key,
                                   pixel_sampling=pixel_sampling)
        if found is None and self.mode == "check":
            if stale:
                why = "; ".join(R.mismatches(stale[0][1], job_meta | {k: stale[0][1].get(k) for k in ("spp", "seed", "passes")}))
                raise ReferenceUnavailable(
                    f"{what}: the reference of scene {scene.name!r} ({settings}) is stale — {stale[0][0]} was made "
                    f"for other content ({why}); regenerate it: {command}")
            raise ReferenceUnavailable(f"{what}: no reference of scene {scene.name!r} ({settings}) in {self.folder} "
                                       f"or the shipped store; create it: {command}")
        # Regenerate: at the spp of what it replaces, with a fresh seed; mean and variance stored.
        previous = found.meta if found is not None else (stale[0][1] if stale else {})
        new_spp = int(previous.get("spp") or spp or DEFAULT_REFERENCE_SPP)
        used = {int(m.get("seed", -1)) for _, m in stale} | {int(previous.get("seed", -1))}
        seed = next(s for s in iter(lambda: FRESH_SEED_MIN + secrets.randbelow(FRESH_SEED_LIMIT - FRESH_SEED_MIN), None)
                    if s not in used)
        ref = R.get_reference(scene, spp=new_spp, max_depth=max_depth, seed=seed, effects=effects, store=self.folder,
                              progress=False, pixel_sampling=pixel_sampling)
        for sidecar, _ in stale:
            if sidecar.parent.resolve() == self.folder.resolve():
                R.remove_reference(sidecar)
        if found is not None and found.path.parent.resolve() == self.folder.resolve() and found.path != ref.path:
            R.remove_reference(found.path)
        self.written.append(ref.path)
        status = "regenerated" if (found is not None or stale) else "created"
        return Resolved(Rendered(ref.image, ref.variance, str(ref.path), ref.meta), status, ref.path,
                        f"{status} the reference of scene {scene.name!r} ({settings}) at {new_spp} spp, seed {seed}: "
                        f"{ref.path}")

    # -- snapshots --

    def snapshot_paths(self, test_id: str) -> tuple[Path, Path]:
        from brdfkit.io import safe_stem

        stem = f"{safe_stem(test_id)[:80]}-{hashlib.sha256(test_id.encode()).hexdigest()[:8]}"
        folder = self.folder / SNAPSHOTS
        return folder / f"{stem}.exr", folder / f"{stem}.json"

    def read_snapshot(self, test_id: str, *, command: str = "mode='regen'") -> Rendered | None:
        from brdfkit.io import file_sha256, read_render

        image_path, sidecar = self.snapshot_paths(test_id)
        if not sidecar.is_file():
            return None
        try:
            meta = json.loads(sidecar.read_text())
            entry = meta["files"]["image"]
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise UserError(f"{sidecar}: not a snapshot sidecar ({err})") from None
        if not image_path.is_file() or file_sha256(image_path, cached=False) != entry.get("sha256"):
            raise UserError(f"{sidecar}: {image_path.name} is missing or does not match the recorded sha256 "
                            f"(a half-written or edited snapshot); regenerate it: {command}")
        stored = read_render(image_path)
        return Rendered(stored.image[..., :3], stored.variance, str(image_path), meta)

    def write_snapshot(self, test_id: str, obtained: Rendered) -> Path:
        import brdfkit
        from brdfkit.io import RenderHeader, file_sha256, write_render, write_text

        image_path, sidecar = self.snapshot_paths(test_id)
        if sidecar.exists():
            sidecar.unlink()  # the commit marker goes first, and comes back last
        write_render(image_path, obtained.image, obtained.variance, header=RenderHeader.from_meta(obtained.meta))
        meta = {"test": test_id, "created_utc": _utc(), "brdfkit": brdfkit.__version__,
                "shape": list(obtained.image.shape), "has_variance": obtained.variance is not None,
                "files": {"image": {"name": image_path.name, "sha256": file_sha256(image_path, cached=False),
                                    "dtype": "float32"}}}
        write_text(sidecar, json.dumps(meta, indent=1) + "\n")
        self.written.append(image_path)
        return image_path
