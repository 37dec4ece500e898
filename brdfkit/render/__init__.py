"""The two renderers of a brdfkit scene, sharing one Mitsuba scene (camera, film, sampler, box filter).

- :func:`render` (:mod:`.service`) — THE way to render: a :class:`Method` and spp/seed in, a
  :class:`Render` (image, variance of the mean, AOVs, seconds, metadata) out;

- :func:`build_mitsuba_scene` — the scene in Mitsuba, for the path-traced reference;
- :class:`LocalRenderer` / :func:`render_local` — the local-illumination renderer, a Mitsuba
  integrator that evaluates each light analytically with the same BRDF kernels.

Importing this package does not import Mitsuba; the functions do on first use.
"""

from __future__ import annotations

from brdfkit.effects import Effects

__all__ = ["Effects", "Method", "Render", "render", "build_mitsuba_scene", "mitsuba_scene_dict", "LocalRenderer", "LocalRender", "render_local"]


def __getattr__(name):
    if name in ("Method", "Render", "render"):
        from . import service

        return getattr(service, name)
    if name in ("build_mitsuba_scene", "mitsuba_scene_dict"):
        from . import mitsuba_scene

        return getattr(mitsuba_scene, name)
    if name in ("LocalRenderer", "LocalRender", "render_local"):
        from . import local

        return getattr(local, name)
    raise AttributeError(f"module 'brdfkit.render' has no attribute {name!r}")
