"""The environment of a user's ``pytest`` run that a test starts in a subprocess (tests/testing/test_plugin.py,
the walkthrough of docs/regression-testing.md in tests/testing/test_docs.py).

- ``-p no:hypothesispytest``: this checkout's venv has Hypothesis (for brdfkit's own property tests),
  whose pytest plugin the user's run would load through its entry point — about 1 s of imports per run,
  and nothing a user's run of brdfkit's plugin needs. brdfkit's plugin still loads through its own
  ``pytest11`` entry point, and ``test_the_plugin_is_registered_by_the_entry_point`` runs ``pytest`` with
  every plugin installed.
- with ``home``: a home of its own, but with Dr.Jit's compiled kernels (``~/.drjit``) linked to this
  process's: a cache of machine code that no message, file or exit status depends on; without it each run
  compiles every kernel again. tests/testing/test_packaging.py keeps an empty home (a first run compiles).
"""

from __future__ import annotations

import os
from pathlib import Path

NO_HYPOTHESIS = "-p no:hypothesispytest"


def user_env(env: dict, home: Path | None = None) -> dict:
    env = dict(env, PYTEST_ADDOPTS=f"{env.get('PYTEST_ADDOPTS', '')} {NO_HYPOTHESIS}".strip())
    if home is not None:
        kernels = Path.home() / ".drjit"
        if kernels.is_dir() and not (home / ".drjit").exists():
            home.mkdir(parents=True, exist_ok=True)
            (home / ".drjit").symlink_to(kernels, target_is_directory=True)
        env["HOME"] = str(home)
    return env
