"""The (l, v) direction pairs the pointwise checks evaluate a model at.

Random pairs alone rarely land where a narrow lobe lives or where cosines are tiny, so each
set mixes uniform pairs, grazing ones and pairs drawn from the model's own sampler; the
plugin's set adds the two configurations every lobe model singles out, the mirror pair
(l = mirror of v about n: h = n, the lobe's peak) and retro-reflection (l = v).
"""

from __future__ import annotations

import math

import numpy as np

from brdfkit.brdf import BRDF
from brdfkit.brdf.hemisphere import mirror, upper_directions
from brdfkit.brdf.ops import NP

#: Share of the random directions drawn within ~0.6° of the horizon, where cosines are tiny.
GRAZING_SHARE = 0.25
#: cosθ of those grazing directions is drawn from [0, GRAZING_COS_MAX] (θ from 89.4° to 90°).
GRAZING_COS_MAX = 1e-2
#: Share of the plugin's pairs that are mirror pairs, and the same share retro-reflection pairs.
SPECIAL_PAIR_SHARE = 0.05


def random_pairs(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` pairs on the upper hemisphere, a :data:`GRAZING_SHARE` of each side grazing; grazing l
    meets non-grazing v and the other way round."""
    rng = np.random.default_rng(seed)
    l = upper_directions(n, rng, grazing_share=GRAZING_SHARE, grazing_cos_max=GRAZING_COS_MAX)
    v = upper_directions(n, rng, grazing_share=GRAZING_SHARE, grazing_cos_max=GRAZING_COS_MAX)
    return l, v[rng.permutation(n)]


def sampled_light(model: BRDF, v: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """For each view, a light direction from the model's own sampler, and where it was accepted."""
    s = model.sample(v=v, u=rng.random((len(v), 3)))
    return s.l, s.pdf > 0


def plugin_pairs(model: BRDF, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of :func:`brdfkit.validate.plugin.plugin_vs_formula` (float64, not yet rounded):
    half from the model's sampler (inside its lobes), :data:`SPECIAL_PAIR_SHARE` mirror pairs and
    as many retro-reflection pairs, the rest :func:`random_pairs` (a share grazing)."""
    l, v = random_pairs(n, seed)
    rng = np.random.default_rng(seed + 1)
    half = n // 2
    l_s, ok = sampled_light(model, v[:half], rng)
    l[:half][ok] = l_s[ok]
    k = int(n * SPECIAL_PAIR_SHARE)
    mirrored = slice(half, half + k)
    retro = slice(half + k, half + 2 * k)
    l[mirrored] = mirror(NP, v[mirrored])
    l[retro] = v[retro]
    return l, v


def agreement_pairs(model: BRDF, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of :func:`brdfkit.validate.builtin.builtin_agreement`, float32-rounded so both sides see
    the same inputs: a third uniform, a third grazing (cosθ of l, v or both log-uniform in
    [1e-4, 0.1]), a third from the model's own sampler (so a narrow lobe is well covered)."""
    rng = np.random.default_rng(seed)

    def upper(m):
        d = rng.normal(size=(m, 3))
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        d[:, 2] = np.abs(d[:, 2])
        return d

    def with_cos(cos):
        phi, s = rng.random(cos.shape) * 2 * math.pi, np.sqrt(1 - cos * cos)
        return np.stack([s * np.cos(phi), s * np.sin(phi), cos], -1)

    def grazing_cos(m):
        return 10 ** rng.uniform(-4, -1, m)

    k = n // 3
    which = rng.integers(0, 3, k)  # 0: l grazing, 1: v grazing, 2: both
    l_g = np.where((which != 1)[:, None], with_cos(grazing_cos(k)), upper(k))
    v_g = np.where((which != 0)[:, None], with_cos(grazing_cos(k)), upper(k))
    m = n - 2 * k
    v_s = np.concatenate([upper(m // 2), with_cos(grazing_cos(m - m // 2))])
    l_s, _ = sampled_light(model, v_s, rng)
    l, v = np.concatenate([upper(k), l_g, l_s]), np.concatenate([upper(k), v_g, v_s])
    return round_to_float32(l), round_to_float32(v)


def round_to_float32(d: np.ndarray) -> np.ndarray:
    """``d`` rounded to float32 and back: the inputs a float32 kernel really sees, in float64."""
    return np.asarray(d, dtype=np.float32).astype(np.float64)
