"""``brdfkit sweep``: accuracy against parameters, over models × parameters × scenes, on Dask.

A sweep file (TOML, ``docs/sweeps.md``) names scenes, a local-render configuration and a
reference configuration, and grids or lists of overrides at key paths.  Each point is a local
render compared with a Mitsuba reference (and a second reference for every metric's noise floor);
points and references are Dask tasks keyed by content, so a rerun computes only what is missing.

- :mod:`.spec` — the file format and its validation; :mod:`.paths` — key paths;
- :mod:`.plan` — points → scenes, references and content keys;
- :mod:`.tasks` — what runs on a worker: renders through the render service
  (:func:`brdfkit.render.service.render`), references through the store, comparisons through
  :mod:`brdfkit.compare` (Mitsuba only through :func:`brdfkit.backend.mitsuba`);
- :mod:`.execute` — LocalCluster / ``--scheduler`` / serial execution, resume;
- :mod:`.results` — the results folder and the tidy table; :mod:`.plots`, :mod:`.summary` — figures
  and the HTML page; :mod:`.scaling` — the N-machine estimate of ``brdfkit bench sweep``.
"""

from __future__ import annotations

from .execute import RunOptions, RunStats, SweepAborted, default_layout
from .plan import Plan, make_plan
from .spec import Spec, load_spec, loads_spec


def run_sweep(spec: Spec, opts: RunOptions, *, outputs: bool = True) -> RunStats:
    """Plan ``spec``, compute what is missing in ``opts.out``, write the table (and, with
    ``outputs``, the plots and the summary page)."""
    from . import execute

    plan = make_plan(spec)
    try:
        stats = execute.run(plan, opts)
        if outputs:
            from .summary import write_outputs

            write_outputs(plan, opts.out, stats)
    finally:
        execute.wait_closed()
    return stats


__all__ = ["RunOptions", "RunStats", "SweepAborted", "Spec", "Plan", "default_layout", "load_spec", "loads_spec",
           "make_plan", "run_sweep"]
