"""BRDF plots, as Disney's BRDF Explorer offers them, for one model or several overlaid.

- :func:`polar_slice` — the in-plane slice for the viewer fixed at θ_view (radius linear, log or
  normalised, ``auto`` by default; optionally × cosθ);
- :func:`lobe_3d` — the surface r(ω) = f(l=ω, v) for a fixed v;
- :func:`half_diff_slice` — Burley's θh/θd image (log colour scale from f_floor, masked below it);
- :func:`lit_sphere` — a sphere shaded by the model under one directional light, at an exposure
  that does not clip unless one is given;
- :func:`albedo_curve` — directional albedo against the view angle, with the 1.0 line;
- :func:`all_plots` — all of them on one page; :func:`plot` picks one by its ``--kind`` name.

Each returns a matplotlib figure (built headless, never through pyplot), which
:func:`save_figure` writes as PNG, SVG or PDF atomically.  The numbers behind
them are in :mod:`brdfkit.plot.data`; ``brdfkit plot`` is :mod:`brdfkit.cli.plot`; docs/plots.md
shows each kind.  With several models, what they share is stated once in the title and the legend
names what differs.
"""

from __future__ import annotations

import importlib

# Imported on first use: ``brdfkit --help`` loads every subcommand's module, and matplotlib
# should not slow down the commands that never plot.
_EXPORTS = {
    "CHANNELS": "data",
    "FORMATS": "figures", "KINDS": "figures", "albedo_curve": "figures", "all_plots": "figures",
    "half_diff_slice": "figures", "lit_sphere": "figures", "lobe_3d": "figures", "model_label": "figures",
    "plot": "figures", "polar_slice": "figures", "save_figure": "figures",
    "parse_spec": "spec",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
