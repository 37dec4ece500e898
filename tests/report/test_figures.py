"""The report's charts: one colour per method, on the overview's charts and every scene's."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import pandas as pd  # noqa: E402

from brdfkit.report.cost import Rung  # noqa: E402
from brdfkit.report.figures import accuracy_vs_time, cost_grid, method_colour  # noqa: E402

METHODS = ("local (Phong shading)", "mitsuba depth 2", "mitsuba depth ∞", "local (16 area-light samples)")


def _line_colours(fig) -> dict[str, str]:
    from matplotlib.colors import to_hex

    out = {}
    for ax in fig.axes:
        for line in ax.get_lines():
            if line.get_label() in METHODS:
                out[line.get_label()] = to_hex(line.get_color())
    return out


def test_a_method_has_one_colour_on_every_chart():
    # The scene's chart draws the methods in one order, the overview's cost grid in another (and with one
    # method fewer): the colours must not depend on the order or on which methods a chart has.
    rows = pd.DataFrame([{"method": m, "seconds": 0.01 * (i + 1) * s, "flip_ldr": 0.1 / s, "ssim": 1 - 0.1 / s}
                         for i, m in enumerate(METHODS) for s in (1, 4)])
    scene = _line_colours(accuracy_vs_time(rows, title="s"))
    panels = [{"title": "s · m", "floor": 0.01, "knees": [],
               "ladders": {m: [Rung(m, s, 0.01 * s, 0.1 / s) for s in (1, 4)] for m in reversed(METHODS[1:])}}]
    overview = _line_colours(cost_grid(panels))
    assert set(overview) == set(METHODS[1:]) and set(scene) == set(METHODS)
    for m in overview:
        assert overview[m] == scene[m] == method_colour(m)
    assert len({method_colour(m) for m in METHODS}) == len(METHODS)
