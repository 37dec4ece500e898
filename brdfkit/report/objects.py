"""Per-object and per-model answers: which pixels belong to which object, and each metric pooled there.

The object of a pixel comes from Mitsuba: the local renderer's shape-index AOV (the index of the shape
each camera ray hits, through ``scene.ray_intersect`` of the very ``mi.Scene`` the reference is
rendered from, with the same camera and box filter; :meth:`brdfkit.render.local.LocalRender.object_mask`).
A pixel counts for an object only when *every* sample of it hit that object, so silhouette pixels
(shared with the background or another object) count for none.

Every metric of :mod:`brdfkit.compare` except PSNR is the pooled mean of a per-pixel map that does not
depend on the mask (FLIP, SSIM, ΔE2000, relMSE; RMSE is the root of one): the report computes the maps
once per comparison and pools them over each object's pixels (:func:`pool`), instead of running every
metric again per object.  ``tests/report/test_objects.py`` checks that pooling gives what
:func:`brdfkit.compare.compare` gives with the object's mask.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: An object (or model group) covering fewer pixels than this is named but not scored: SSIM's window
#: is 11×11 pixels and FLIP's filters span several pixels, so a handful of pixels says little.
MIN_OBJECT_PIXELS = 100


def model_name(brdf) -> str:
    """The BRDF's name as the report shows it: Lambert, Phong, Blinn-Phong, GGX, Beckmann (the
    *model*; never the shading mode).  The classic lighting form is said where a model has it."""
    model = getattr(brdf, "model", type(brdf).__name__)
    if model == "microfacet":
        name = {"ggx": "GGX", "beckmann": "Beckmann"}.get(brdf.distribution, brdf.distribution)
    else:
        name = {"lambert": "Lambert", "phong": "Phong", "blinn-phong": "Blinn-Phong"}.get(model, str(model))
    form = getattr(brdf, "form", None)
    if form == "classic":
        name += " (classic form)"
    return name


def model_detail(brdf) -> str:
    """The parameters that tell two objects of one model apart (exponent, alpha, albedo)."""
    p = brdf.params() if hasattr(brdf, "params") else {}
    bits = []
    for key in ("exponent", "alpha", "kd", "ks", "albedo"):
        if key in p:
            v = p[key]
            bits.append(f"{key} {_number_text(v)}")
    fresnel = getattr(brdf, "fresnel", None)
    if fresnel is not None:
        bits.append(fresnel_detail(fresnel))
    if getattr(brdf, "multiple_scattering", "none") != "none":
        bits.append(f"{brdf.multiple_scattering} multiple scattering")
    return ", ".join(bits)


def fresnel_detail(fresnel) -> str:
    """A Fresnel term in a few words, with its reflectance at normal incidence (what tells a copper GGX
    from a grey dielectric one): ``Fresnel conductor (Cu), F0 [0.955, 0.638, 0.538]``."""
    import numpy as np

    f0 = np.asarray(fresnel.eval(1.0), dtype=float).reshape(-1)[:3]
    kind = fresnel.type or type(fresnel).__name__.lower()
    name = f" ({fresnel.material})" if getattr(fresnel, "material", None) else ""
    return f"Fresnel {kind}{name}, F0 {_number_text(f0.tolist())}"


def _number_text(v) -> str:
    """A parameter's value in 3 digits: one number for a grey colour, else ``[r, g, b]``."""
    if isinstance(v, (list, tuple)):
        if len(set(v)) == 1:
            v = v[0]
        else:
            return "[" + ", ".join(f"{x:.3g}" for x in v) + "]"
    return f"{v:.3g}" if isinstance(v, float) else str(v)


class _Region:
    """Pixels of the image (``mask``), scored when there are enough of them."""

    mask: np.ndarray

    @property
    def pixels(self) -> int:
        return int(self.mask.sum())

    @property
    def scored(self) -> bool:
        return self.pixels >= MIN_OBJECT_PIXELS


@dataclass
class SceneObject(_Region):
    """One shape of the scene with the pixels that are wholly its own."""

    index: int
    name: str
    model: str
    detail: str
    mask: np.ndarray  # (H, W) bool
    #: what the path tracer renders for it, in words ("" where that is the material itself)
    truth: str = ""


@dataclass
class ModelGroup(_Region):
    """The objects of one scene that share a model: the summary's row (scene, model)."""

    model: str
    objects: list[SceneObject]
    mask: np.ndarray  # union of the objects' pixels

    @property
    def key(self) -> str:
        return f"model:{self.model}"


def scene_objects(scene, local_render, covered: np.ndarray) -> list[SceneObject]:
    """The scene's shapes with their pure pixels (within ``covered``), from the local render's shape AOV."""
    out = []
    for i, shape in enumerate(scene.shapes):
        name = shape.name or f"{shape.kind} {i + 1}"
        truth = shape.truth
        out.append(SceneObject(index=i, name=name, model=model_name(shape.material),
                               detail=model_detail(shape.material),
                               mask=local_render.object_mask(i) & covered,
                               truth="" if truth is None else f"{model_name(truth)}: {model_detail(truth)}"))
    return out


def model_groups(objects: list[SceneObject]) -> list[ModelGroup]:
    """Objects grouped by model, in the scene's order."""
    groups: dict[str, list[SceneObject]] = {}
    for o in objects:
        groups.setdefault(o.model, []).append(o)
    out = []
    for model, objs in groups.items():
        mask = np.zeros_like(objs[0].mask)
        for o in objs:
            mask |= o.mask
        out.append(ModelGroup(model=model, objects=objs, mask=mask))
    return out


def regions(objects: list[SceneObject], groups: list[ModelGroup]) -> dict[str, np.ndarray]:
    """Every pooled region by key: ``"model:<name>"`` for each model group, ``"object:<index>"`` for
    each object; only regions large enough to score (:data:`MIN_OBJECT_PIXELS`)."""
    out = {g.key: g.mask for g in groups if g.scored}
    out.update({f"object:{o.index}": o.mask for o in objects if o.scored})
    return out


def _psnr_map(reference, test, exposure: float) -> np.ndarray:
    """PSNR's per-pixel squared error of the display images (channel mean), as
    :func:`brdfkit.compare.pixel.psnr` pools it."""
    from brdfkit.display import display

    dr = display(reference, exposure=exposure).astype(np.float64)
    dt = display(test, exposure=exposure).astype(np.float64)
    return ((dt - dr) ** 2).mean(axis=2)


def _psnr_value(se_map: np.ndarray, mask: np.ndarray) -> float:
    from brdfkit.compare.pixel import DISPLAY_DATA_RANGE

    if not mask.any():
        return float("nan")
    mse = float(np.mean(se_map[mask], dtype=np.float64))
    return math.inf if mse == 0.0 else 10.0 * math.log10(DISPLAY_DATA_RANGE ** 2 / mse)


def pool(name: str, result, mask: np.ndarray, *, reference=None, test=None, exposure: float = 0.0,
         psnr_map: np.ndarray | None = None) -> float:
    """Metric ``name`` over the pixels of ``mask`` from its full-image ``result`` (a MetricResult with
    its map).  PSNR has no map of its own: its squared-error map of the display images is formed from
    ``reference`` and ``test`` (or given as ``psnr_map``)."""
    from brdfkit.compare.pixel import SSIM_WINDOW

    if name == "psnr":
        if psnr_map is None:
            if reference is None:
                return float("nan")
            psnr_map = _psnr_map(reference, test, exposure)
        return _psnr_value(psnr_map, mask)
    m = result.map
    if m is None:
        return float("nan")
    if name == "ssim":
        pad = (SSIM_WINDOW - 1) // 2
        interior = np.zeros(m.shape, dtype=bool)
        interior[pad:m.shape[0] - pad, pad:m.shape[1] - pad] = True
        mask = mask & interior
    if not mask.any():
        return float("nan")
    value = float(np.mean(m[mask], dtype=np.float64))
    return math.sqrt(value) if name == "rmse" else value


def pool_all(results: dict, masks: dict[str, np.ndarray], *, reference, test, exposure: float) -> dict[str, dict]:
    """``{region key: {metric: value}}`` for every region of ``masks`` (PSNR's map formed once)."""
    if not masks:
        return {}
    se = _psnr_map(reference, test, exposure) if "psnr" in results else None
    return {key: {name: pool(name, r, mask, psnr_map=se) for name, r in results.items()}
            for key, mask in masks.items()}
