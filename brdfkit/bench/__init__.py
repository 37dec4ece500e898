"""Benchmarks: a candidate and its peer timed side by side in one run.

Each benchmark is a module with ``configure(parser)`` and ``run(args) -> int``; register
it with one line in :data:`BENCHMARKS` and ``brdfkit bench NAME`` runs it.
"""

from __future__ import annotations

#: benchmark name → (module, one-line help)
BENCHMARKS: dict[str, tuple[str, str]] = {
    "plugins": ("brdfkit.bench.plugins", "path tracing with brdfkit plugin BSDFs vs Mitsuba's C++ built-ins"),
    "renderer": ("brdfkit.bench.renderer", "local renderer vs Mitsuba's direct integrator on built-in scene 3"),
}
