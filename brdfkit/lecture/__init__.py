"""The lecture's demonstrations that are not a comparison with global illumination.

- :mod:`.artefacts` — the shading artefacts the lecture names (Mach bands, Gouraud's missed and
  smeared highlights, affine interpolation's "swimming" colours, orientation dependence,
  T-junctions, polygonal silhouettes), each rendered by the local renderer, measured, and drawn
  as one figure with a one-sentence explanation: :func:`~.artefacts.artefacts`;
- :mod:`.cli` — ``brdfkit lecture artefacts -o DIR``.

Non-photorealistic shading (Gooch's tone, silhouettes, creases) is a lighting form of the local
renderer (:mod:`brdfkit.npr`) with a built-in scene, ``npr-gooch``.
"""

__all__ = ["ARTEFACTS", "Artefact", "render_artefacts"]


def __getattr__(name):
    # Imported on first use, so `brdfkit --help` (which imports brdfkit.cli.lecture) stays quick.
    if name in __all__:
        from . import artefacts

        return getattr(artefacts, name)
    raise AttributeError(f"module 'brdfkit.lecture' has no attribute {name!r}")
