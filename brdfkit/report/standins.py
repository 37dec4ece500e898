"""Stand-ins against one truth: what each stand-in model costs the local renderer.

Where a scene's materials stand in for truths (docs/scene-format.md), one local render draws every
stand-in at once, so its time says nothing about any one model. Here the scene is drawn once per
stand-in model — every object by that model's stand-in for its truth, wherever the scene has one —
and timed like the report's other renders (kernel compilation apart, an untimed warm-up first, the
median of the render service's repeats of a cheap render).
"""

from __future__ import annotations

import json
from dataclasses import replace

from .objects import model_name

#: Samples per pixel of each stand-in model's timed render.
STAND_IN_SPP = 16


def _truth_key(shape) -> str:
    return json.dumps(shape.reference_material.to_spec(), sort_keys=True)


def drawn_by(scene, model: str):
    """``scene`` with every object that names a truth drawn by the scene's ``model`` stand-in for that
    truth; None where some truth has no stand-in of that model in the scene."""
    stand_ins = {(_truth_key(s), model_name(s.material)): s.material for s in scene.shapes if s.truth is not None}
    shapes = []
    for s in scene.shapes:
        if s.truth is None:
            shapes.append(s)
            continue
        m = stand_ins.get((_truth_key(s), model))
        if m is None:
            return None
        shapes.append(replace(s, material=m))
    return replace(scene, shapes=shapes)


def stand_in_seconds(scene, effects, *, seed: int) -> dict[str, float]:
    """Stand-in model name → seconds of a local render of :func:`drawn_by` (``STAND_IN_SPP`` spp, the
    median of the render service's timings, ``repeat_timing``; it warms each up first), for each stand-in
    model of ``scene``."""
    from brdfkit.render.service import Method, render

    models = list(dict.fromkeys(model_name(s.material) for s in scene.shapes if s.truth is not None))
    method = Method.local(effects, aovs=False)
    out = {}
    for model in models:
        variant = drawn_by(scene, model)
        if variant is None:
            continue
        out[model] = render(variant, method, spp=STAND_IN_SPP, seed=seed, repeat_timing=True).seconds
    return out
