"""Fixtures several test files share: the Mitsuba module and a tiny scene file (tests/scenes.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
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
