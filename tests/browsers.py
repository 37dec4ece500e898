"""Headless Chromium for the tests that open a page (the report, the explorer)."""

from __future__ import annotations

import os

import pytest

from brdfkit.report.browser import find_chromium

#: CI sets this so that a missing browser fails the browser tests instead of skipping them.
REQUIRE_BROWSER = os.environ.get("BRDFKIT_REQUIRE_BROWSER", "") == "1"


def need_browser():
    """Skip (on a user's machine) or fail (in CI, BRDFKIT_REQUIRE_BROWSER=1) without headless Chromium."""
    if find_chromium() is None:
        msg = "headless Chromium (Debian's chromium and chromium-driver) is not installed"
        if REQUIRE_BROWSER:
            pytest.fail(msg + " and BRDFKIT_REQUIRE_BROWSER=1 requires it")
        pytest.skip(msg + "; `apt-get install chromium chromium-driver` runs this test (CI does)")
