"""The planner: which effects a scene calls for, for a target error (DESIGN.md: Scene → Plan → renderers).

- :mod:`.structure` — what the scene's structure rules out, with proofs (:func:`plan`, :class:`Plan`);
- :mod:`.spectral` — the closed form for RGB against spectral transport;
- :mod:`.predict` — each effect's contribution to the image error, with its uncertainty and evidence;
- :mod:`.decide` — the error budget: which effects to keep, and the configurations it chooses;
- :mod:`.cli` — ``brdfkit plan``.
"""

from .structure import EFFECT_NAMES, Plan, mesh_is_convex, plan

__all__ = ["Plan", "plan", "mesh_is_convex", "EFFECT_NAMES"]
