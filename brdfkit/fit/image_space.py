"""The image-space objective: the error of a scene's local render with the stand-in against the truth's.

The truth image is rendered once by the local renderer with every material of the scene replaced by
the truth (default scene: the built-in ``sphere-point``), with the scene's own ``[local]`` table.  A stand-in is rendered the same way (same
camera, pixels, seed and samples), and the error is the mean squared error of linear radiance over
the covered pixels (relative: over the truth's mean square), the quantity the BRDF-space fit also
minimises, so the two are comparable.  The local renderer's radiance is linear in f, hence affine in
kd, ks and Schlick F0: :mod:`brdfkit.fit.solve` solves those per channel from basis renders and
searches only the exponent or alpha, derivative-free (why not Dr.Jit's AD: docs/fit.md).

With ``metric`` other than "mse" (a name of :data:`brdfkit.compare.metrics.METRICS`, e.g.
``flip_ldr``), the 1-D search minimises that metric instead (at the display exposure the report
and the sweeps use, :func:`brdfkit.display.auto_exposure`); the linear parameters stay the least
squares ones (fix them in the model spec to search the metric alone, as the sweep comparison does).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from ..brdf import BRDF
from ..errors import UserError

#: The default scene: one sphere under one point light (convex: the error is the lobe's alone).
DEFAULT_SCENE = "sphere-point"
#: Samples per pixel of every render (the same pixel samples for truth and stand-in).
DEFAULT_SPP = 4
#: Sampler seed of every render: the truth and each stand-in share their pixel samples.
FIT_SEED = 0


def with_material(scene, model: BRDF):
    """A copy of ``scene`` with every shape's material replaced by ``model``."""
    return replace(scene, shapes=[replace(s, material=model) for s in scene.shapes])


def problem(truth: BRDF, *, scene: Any = None, metric: str = "mse", spp: int | None = None):
    """The :class:`~brdfkit.fit.solve.Problem` of the image space, and facts for the result."""
    from ..effects import Effects
    from ..render.service import Method, render as render_scene
    from ..scene import Scene, load_scene
    from .solve import Problem

    base = scene if isinstance(scene, Scene) else load_scene(DEFAULT_SCENE if scene is None else str(scene))
    if not base.shapes:
        raise UserError(f"--scene {base.source or base.name}: the scene has no shapes to give a material")
    spp = DEFAULT_SPP if spp is None else spp
    if metric != "mse":
        from ..compare.metrics import metric_name

        metric = metric_name(metric, option="--metric")

    effects = Effects(**base.local_effects())  # the scene's own [local] table (shading, form, …)

    def render(model: BRDF) -> np.ndarray:
        r = render_scene(with_material(base, model), Method.local(effects, aovs=False), spp=spp, seed=FIT_SEED)
        return r.image.reshape(-1, 3).astype(np.float64)

    truth_render = render_scene(with_material(base, truth), Method.local(effects), spp=spp, seed=FIT_SEED)
    shape = truth_render.image.shape
    covered = (truth_render.mask > 0).reshape(-1)
    if not covered.any():
        raise UserError(f"--scene {base.source or base.name}: the camera sees no shape")
    weights = covered / covered.sum()
    target = truth_render.image.reshape(-1, 3).astype(np.float64)
    score = None
    if metric != "mse":
        from ..compare import compare
        from ..display import auto_exposure

        mask = covered.reshape(shape[:2])
        exposure = float(auto_exposure(truth_render.image, mask))
        ref = truth_render.image

        def score(y: np.ndarray) -> float:
            img = np.clip(y, 0.0, None).reshape(shape).astype(np.float32)
            return float(compare(ref, img, metrics=[metric], exposure=exposure, mask=mask)[metric].value)

    prob = Problem(evaluate=render, weights=weights, target=target, score=score)
    return prob, {"scene": base.name, "metric": metric, "spp": spp, "truth_renders": 1}
