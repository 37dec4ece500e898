"""Fair cost: each method at the knee of its own error curve, and what path tracing needs to match local.

A *method* is one renderer setting whose samples per pixel are varied: the local renderer (Phong
shading, its spp ladder) and Mitsuba's path tracer at each depth (its spp ladder).  Its *converged
error* is the error at the top of its ladder; its *knee* is the cheapest rung whose error is within
noise of that: ``error ≤ converged + floor``, where the floor is the same metric between two
independent references over the same pixels (what noise alone gives); within a method the fewest spp
is the cheapest (its work grows with spp).  Beyond the knee, more samples buy nothing the metric can
see, so the knee is the fair price of its answer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Quality targets (LDR-FLIP) of the "cheapest method to reach" columns.
FLIP_TARGETS = (0.02, 0.05, 0.1)
#: The target the first screen's summary states.
SUMMARY_TARGET = 0.05


@dataclass(frozen=True)
class Rung:
    method: str
    spp: int
    seconds: float
    error: float
    work: object | None = None  # brdfkit.render.work.Work
    #: the timing noise of ``seconds``: (low, high) (:attr:`brdfkit.report.suite.Candidate.seconds_spread`);
    #: NaN where unknown, read as ``seconds`` itself
    low: float = math.nan
    high: float = math.nan

    @property
    def rays(self) -> float:
        return self.work.total_rays if self.work is not None else float("nan")

    @property
    def spread(self) -> tuple[float, float]:
        """(low, high) seconds, ``seconds`` for a bound not measured."""
        return (self.low if self.low == self.low else self.seconds, self.high if self.high == self.high else self.seconds)


@dataclass(frozen=True)
class Knee:
    method: str
    rung: Rung  # the cheapest rung within noise of the converged error
    converged: Rung  # the top of the ladder
    floor: float


def ladder(candidates, method: str, key: str, metric: str = "flip_ldr") -> list[Rung]:
    """The rungs of ``method`` in region ``key`` (``"all"`` for every covered pixel), by spp."""
    out = []
    for c in candidates:
        if c.method != method:
            continue
        err = c.metrics.get(metric, math.nan) if key == "all" else c.by_region.get(key, {}).get(metric, math.nan)
        low, high = getattr(c, "seconds_spread", (math.nan, math.nan))
        out.append(Rung(method, c.spp, c.seconds, err, c.work, low, high))
    return sorted(out, key=lambda r: r.spp)


def knee(rungs: list[Rung], floor: float) -> Knee | None:
    """The cheapest rung with error ≤ converged + floor (None for an empty or unscored ladder)."""
    rungs = [r for r in rungs if r.error == r.error]
    if not rungs:
        return None
    top = rungs[-1]
    ok = [r for r in rungs if r.error <= top.error + floor]
    # Within one method work grows with spp, so the fewest spp is the cheapest; seconds of rungs a few
    # milliseconds apart would let timing noise pick.
    return Knee(top.method, min(ok, key=lambda r: r.spp), top, floor)


def to_match(rungs: list[Rung], target: float) -> Rung | None:
    """The fewest-spp rung whose error is ≤ ``target`` (None: no rung of the ladder reaches it)."""
    ok = [r for r in rungs if r.error == r.error and r.error <= target]
    return min(ok, key=lambda r: r.spp) if ok else None


def cheapest(ladders: dict[str, list[Rung]], target: float) -> Rung | None:
    """The cheapest rung of any method reaching ``target``: each method's fewest spp that reaches it,
    then the fastest of those (methods differ in what a sample costs, so time decides between them)."""
    best = [r for r in (to_match(rs, target) for rs in ladders.values()) if r is not None]
    return min(best, key=lambda r: r.seconds) if best else None


def same_work(a: Rung, b: Rung) -> bool:
    """Whether two rungs of one renderer (the method's first word: ``local``, ``mitsuba``) do the same
    machine-independent work within the timing floor (:data:`~brdfkit.render.timing.MIN_RELATIVE_SPREAD`):
    then they cost the same, whatever one run's timings say (Mitsuba at depth 5 and at depth ∞, whose Russian
    roulette starts at depth 5, trace rays within 0.5 % of each other, yet a single timing under load can put
    either 30 % ahead)."""
    from brdfkit.render.timing import MIN_RELATIVE_SPREAD

    if a.method.split()[0] != b.method.split()[0] or not (a.rays > 0 and b.rays > 0):
        return False
    return abs(a.rays - b.rays) <= MIN_RELATIVE_SPREAD * max(a.rays, b.rays)


def tied(ladders: dict[str, list[Rung]], target: float) -> list[Rung]:
    """The rungs that reach ``target`` (each method's fewest spp) no slower than :func:`cheapest`'s
    beyond timing noise: those whose timing spread overlaps the cheapest's (its low end at most the
    cheapest's high end), or that do the same work on the same renderer (:func:`same_work`); empty where
    none reaches it.  More than one is a tie: which of them times
    fastest in one run is the timings' noise, not the methods' cost, so a tie is listed in an order no
    timing decides — the least machine-independent work (:attr:`Rung.rays`) first, then by method and spp
    — and two runs that find the same tie write the same cell."""
    best = cheapest(ladders, target)
    if best is None:
        return []
    group = [best] + [r for r in (to_match(rs, target) for rs in ladders.values())
                      if r is not None and r is not best and (r.spread[0] <= best.spread[1] or same_work(r, best))]
    if len(group) == 1:
        return group
    return sorted(group, key=lambda r: (r.rays if r.rays == r.rays else math.inf, r.method, r.spp))
