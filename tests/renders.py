"""Renders shared by the tests of one run: each built-in scene at given settings is rendered once per
test process and handed to every test that asks for the same one (the ``render_once`` fixture of
tests/conftest.py, and tests/testing/acceptance.py's trials).

The one line that renders is in :func:`render_once`: ``brdfkit.testing.render_scene``, which renders through
the render service (``brdfkit.render.service.render``: Mitsuba by way of ``render_reference``, the local
renderer directly), the path a user's regression test takes; callers read ``image``, ``variance`` and ``meta``.
"""

from __future__ import annotations

import functools


@functools.lru_cache(maxsize=None)
def render_once(name: str, *, renderer: str = "mitsuba", spp: int, seed: int = 0, max_depth: int = -1):
    """The render of built-in scene ``name`` (image, its variance of the mean, meta), made once per process.
    It is shared: a caller that needs a changed image makes a new one instead of writing into it."""
    from brdfkit.testing import render_scene

    return render_scene(name, renderer=renderer, spp=spp, seed=seed, max_depth=max_depth)
