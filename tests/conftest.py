"""Fixtures several test files share: the Mitsuba module, a tiny scene file (tests/scenes.py) and renders
made once per test run (tests/renders.py); the --cost-report option (tests/costs.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from costs import pytest_addoption, pytest_configure, pytest_runtest_protocol, pytest_unconfigure  # noqa: F401
from scenes import tiny_scene_toml


@pytest.fixture(scope="session")
def mi():
    """The ``mitsuba`` module with brdfkit's variant set (brdfkit chooses the libLLVM first)."""
    from brdfkit.backend import mitsuba

    return mitsuba()


@pytest.fixture
def tiny_scene_file(tmp_path) -> Path:
    """``tiny_scene_toml()`` written to ``tmp_path/tiny.toml``."""
    path = tmp_path / "tiny.toml"
    path.write_text(tiny_scene_toml())
    return path


@pytest.fixture(scope="session")
def render_once():
    """tests/renders.py's ``render_once(name, renderer=, spp=, seed=, max_depth=)``: a built-in scene's
    render at those settings, made once per test run and shared by every test that asks for it."""
    from renders import render_once

    return render_once
