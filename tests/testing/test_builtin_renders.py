"""brdfkit's own render regression tests, written with its plugin: every built-in scene rendered by
Mitsuba at the plugin's default spp agrees, within its own noise, with the reference shipped in the
package; the local renderer agrees on the convex scene, where direct light is full transport, and on
every built-in scene with the shipped direct-light reference (``check_render(..., renderer="local")``).

A failure here names the scene's reference, the failed criterion with its numbers and the maps
under ``brdfkit-results/``.  References that are stale make these tests error with the command
that re-renders them (``brdfkit references`` for the committed suite)."""

from __future__ import annotations

import pytest

from brdfkit.scene import builtin_names, reference_names


@pytest.mark.slow
@pytest.mark.parametrize("name", reference_names())  # NPR scenes have no GI counterpart, no reference
def test_mitsuba_render_matches_the_shipped_reference(render_regression, name):
    render_regression.check_render(name, renderer="mitsuba")


def test_local_renderer_matches_full_transport_on_the_convex_scene(render_regression):
    # sphere-point: one convex sphere, one point light — nothing to shadow or interreflect, so the
    # local renderer's direct light is the whole light transport (README: "must agree exactly here").
    render_regression.check_render("sphere-point", renderer="local", max_depth=-1)


@pytest.mark.parametrize("name", builtin_names())
def test_local_renderer_matches_the_shipped_direct_light_reference(render_regression, name):
    # Offline from what ships: brdfkit's direct-light references (max_depth 2), the report's correctness pair.
    render_regression.check_render(name, renderer="local", spp=64)
