"""References that converge: a render grown in batches until it meets a stated criterion, within a budget.

The criterion (:class:`Criterion`), measured on the render's own samples after each round:

- **halves**: LDR-FLIP between two independent halves of the render (its even and its odd batches, each
  half the samples) below ``flip_halves``, at the display exposure the report uses (:func:`auto_exposure`);
- **relative standard error**: per pixel ``Σ_c √Var[mean_c] / Σ_c mean_c`` (the channels' standard errors
  added: an upper bound for the correlated channels of one path) on the *covered* pixels — those that are
  visible on the display (:func:`covered`) — at the ``percentile``-th percentile, below ``rel_stderr``;
- **fireflies**: at most ``fireflies`` heavy-tailed pixels (:func:`fireflies`).

The render (:func:`render_converged`) is a sequence of batches of ``batch_spp`` samples per pixel, each one
call of the render service (:func:`brdfkit.render.service.render`) with its own seed, so every batch's
samples are independent of every other's (of this reference and of the suite's other seeds): batch b of
the reference of seed s uses the service seed ``s·MAX_BATCHES + b`` (its passes then Mitsuba seeds
``(s·MAX_BATCHES + b)·passes + k``: :func:`batch_pass_seeds`).  The batches are combined by their
per-sample moments (:func:`brdfkit.render.moments.combine`).  The render starts at ``start_spp`` and
doubles its samples each round until the criterion holds or ``max_spp`` (the budget) is reached; then it
stops and says so: the reference is stored *marked not converged*, with its measured values.

Unbiased: every pixel gets every sample of every batch, with the same weight; nothing is clamped and no
sample is dropped.  Fireflies are met by more samples *everywhere* (more rounds), which puts more samples
where they are without a per-pixel decision (a pixel's sample count chosen from its own samples would
bias its mean).  The only data-dependent choice is when the whole image stops.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from brdfkit.errors import UserError, quote

#: The LDR-FLIP between two independent halves a converged reference stays below.  The halves have N/2
#: samples each; the whole reference's own FLIP from the noise-free image is then about
#: 0.015 · 2^−0.5 · 2^−0.36 ≈ 0.008 (FLIP noise falls as spp^−0.36, issue 20): under half the 0.02 the
#: planner targets, so a truth's noise never decides a verdict at that target.
FLIP_HALVES = 0.015
#: Relative standard error of the pixel mean, on the covered pixels, at :data:`PERCENTILE`: 95 % of the
#: visible pixels within ±3 % (one standard error) of their converged value.
REL_STDERR = 0.03
PERCENTILE = 95.0
#: Heavy-tailed pixels a converged reference may keep.
FIREFLIES = 0
#: A pixel is a firefly candidate when its variance of the mean is at least this many times the median of
#: its 8 neighbours' (the variance estimates of a smooth region at ≥ 512 spp agree within a factor ~2;
#: a silhouette pixel, mixing two surfaces, reaches ~10 against its smoother side).
FIREFLY_RATIO = 32.0
#: ... and its relative standard error is at least this (a spike whose error is below it does not show:
#: ~3 of 255 display codes at mid grey).
FIREFLY_REL = 0.05
#: ... and its standard error shows on the page: mean ± one standard error are at least this many 8-bit codes
#: apart after the display transform (:func:`brdfkit.display.display`) at the criterion's exposure (a
#: silhouette pixel's bounded noise, L·√(f(1−f)/N), stays below it at the suite's spp).
FIREFLY_CODES = 2.0
#: Display-linear luminance (after the exposure) below which a pixel shows black on an 8-bit page: half
#: the first sRGB code (0.5/255 on the OETF's linear segment, slope 12.92).  Darker pixels are not
#: "covered" for the criterion: their relative error cannot be seen.
VISIBLE_LINEAR = 0.5 / 255 / 12.92
#: Samples per pixel of one batch, the first round's and the budget, for the suite's references.
BATCH_SPP = 512
START_SPP = 4096
BUDGET_SPP = 16384
#: Batches one reference may hold at most: batch b of seed s has service seed s·MAX_BATCHES + b.
MAX_BATCHES = 1024


def _finite(name: str, value, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo < value <= hi:
        raise UserError(f"convergence.{name}: expected a number in ({lo:g}, {hi:g}], got {quote(value)}")
    return float(value)


@dataclass(frozen=True)
class Criterion:
    """When a reference has converged, and the budget it may spend (see the module docstring)."""

    flip_halves: float = FLIP_HALVES
    rel_stderr: float = REL_STDERR
    percentile: float = PERCENTILE
    fireflies: int = FIREFLIES
    batch_spp: int = BATCH_SPP
    start_spp: int = START_SPP
    max_spp: int = BUDGET_SPP

    def __post_init__(self):
        from brdfkit.params import check_int

        _finite("flip_halves", self.flip_halves, 0.0, 1.0)
        _finite("rel_stderr", self.rel_stderr, 0.0, float("inf"))
        _finite("percentile", self.percentile, 0.0, 100.0)
        try:
            check_int("convergence.fireflies", self.fireflies, 0)
            check_int("convergence.batch_spp", self.batch_spp, 2)
            check_int("convergence.start_spp", self.start_spp, 2 * self.batch_spp)
            check_int("convergence.max_spp", self.max_spp, self.start_spp, MAX_BATCHES * self.batch_spp)
        except ValueError as err:
            raise UserError(str(err)) from None
        for name in ("start_spp", "max_spp"):
            n = getattr(self, name)
            if n % (2 * self.batch_spp):
                raise UserError(f"convergence.{name}: expected a multiple of 2 × batch_spp = {2 * self.batch_spp} "
                                f"(two halves of whole batches), got {n}")

    def to_meta(self) -> dict:
        return asdict(self)

    def serves(self, stored: dict) -> bool:
        """Whether a reference stored with criterion ``stored`` (a sidecar's table) was rendered to this one's
        thresholds and rounds (its budget aside: the store takes one that converged, or that spent a budget at
        least this one's — what rendering to this criterion would give, or better)."""
        if not isinstance(stored, dict):
            return False
        return all(stored.get(k) == v for k, v in self.to_meta().items() if k != "max_spp")

    @classmethod
    def from_meta(cls, meta) -> "Criterion":
        """The criterion a sidecar records (:meth:`to_meta`); a :class:`UserError` naming the key otherwise."""
        if not isinstance(meta, dict):
            raise UserError(f"convergence.criterion: expected a table, got {quote(meta)}")
        known = set(cls.__dataclass_fields__)
        extra = sorted(set(meta) - known)
        if extra:
            raise UserError(f"convergence.criterion.{extra[0]}: not a setting; allowed: {', '.join(sorted(known))}")
        return cls(**meta)

    def text(self) -> str:
        return (f"LDR-FLIP(halves) ≤ {self.flip_halves:g}, p{self.percentile:g} relative standard error ≤ "
                f"{self.rel_stderr:g}, ≤ {self.fireflies} fireflies; {self.start_spp}–{self.max_spp} spp")


# --- measuring --------------------------------------------------------------------------------------------


def exposure_of(image: np.ndarray) -> float:
    """The display exposure the criterion is measured at: :func:`brdfkit.display.auto_exposure` over the
    pixels that are not black."""
    from brdfkit.display import auto_exposure

    lit = np.asarray(image).sum(axis=-1) > 0
    return auto_exposure(image, lit if lit.any() else None)


def covered(image: np.ndarray, exposure: float) -> np.ndarray:
    """(H, W) bool: the pixels visible on the display at ``exposure`` (:data:`VISIBLE_LINEAR`)."""
    from brdfkit.colour import REC709_LUMINANCE

    lum = np.asarray(image, dtype=np.float64) @ np.array(REC709_LUMINANCE)
    return (2.0 ** exposure) * lum >= VISIBLE_LINEAR


def relative_stderr(image: np.ndarray, variance: np.ndarray) -> np.ndarray:
    """(H, W): ``Σ_c √Var[mean_c] / Σ_c mean_c`` (inf where the mean is 0 and the variance is not; 0 where
    both are)."""
    s = np.sqrt(np.maximum(np.asarray(variance, dtype=np.float64), 0.0)).sum(axis=-1)
    m = np.asarray(image, dtype=np.float64).sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(m > 0, s / np.where(m > 0, m, 1.0), np.where(s > 0, np.inf, 0.0))
    return rel


def _neighbour_median(v: np.ndarray) -> np.ndarray:
    """(H, W): the median of each pixel's 8 neighbours (the border repeated)."""
    p = np.pad(v, 1, mode="edge")
    h, w = v.shape
    stack = [p[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx]
    return np.median(np.stack(stack), axis=0)


def display_codes(image: np.ndarray, variance: np.ndarray, exposure: float) -> np.ndarray:
    """(H, W): how many 8-bit display codes (largest channel) one standard error moves each pixel."""
    from brdfkit.display import display

    img = np.asarray(image, dtype=np.float64)
    err = np.sqrt(np.maximum(np.asarray(variance, dtype=np.float64), 0.0))
    lo = display(np.maximum(img - err, 0.0).astype(np.float32), exposure=exposure)
    hi = display((img + err).astype(np.float32), exposure=exposure)
    return 255.0 * 0.5 * np.max(np.asarray(hi, dtype=np.float64) - np.asarray(lo, dtype=np.float64), axis=-1)


def fireflies(image: np.ndarray, variance: np.ndarray, *, exposure: float, ratio: float = FIREFLY_RATIO,
              rel: float = FIREFLY_REL, codes: float = FIREFLY_CODES) -> np.ndarray:
    """(H, W) bool: heavy-tailed pixels, found from the per-sample moments (the variance of the mean).

    A firefly is a covered pixel whose variance of the mean (of the channel sum, bounded by its channels'
    standard errors) is at least ``ratio`` times the median of its 8 neighbours' and whose relative standard
    error is at least ``rel``: a few rare, large samples that its neighbours, lit alike, did not draw.  Its
    relative variance bounds the largest single sample's share of the pixel's sum from below (Σx²/(Σx)² ≤
    max x/Σx), so a firefly's sum is dominated by few samples."""
    s2 = np.sqrt(np.maximum(np.asarray(variance, dtype=np.float64), 0.0)).sum(axis=-1) ** 2
    around = _neighbour_median(s2)
    spike = s2 > ratio * around
    ff = spike & (relative_stderr(image, variance) >= rel) & covered(image, exposure)
    if ff.any():
        ff &= display_codes(image, variance, exposure) >= codes
    return ff


@dataclass
class Measured:
    """One round's measurement (:func:`measure`)."""

    spp: int
    flip_halves: float
    rel_stderr: float  # at the criterion's percentile, on the covered pixels
    fireflies: int
    covered_pixels: int
    exposure: float
    converged: bool
    firefly_pixels: list  # [[row, col], ...] (the first few)

    def to_meta(self) -> dict:
        return {"spp": self.spp, "flip_halves": round(self.flip_halves, 6), "rel_stderr": round(self.rel_stderr, 6),
                "fireflies": self.fireflies, "covered_pixels": self.covered_pixels,
                "exposure": round(self.exposure, 4), "converged": self.converged,
                "firefly_pixels": self.firefly_pixels}


#: Firefly positions a sidecar lists at most.
LISTED_FIREFLIES = 20


def measure(image: np.ndarray, variance: np.ndarray, half_a: np.ndarray, half_b: np.ndarray, *, spp: int,
            criterion: Criterion) -> Measured:
    """The criterion's values for a render (mean ``image``, variance of the mean ``variance``) and its two
    independent halves' means."""
    from brdfkit.compare.flip import flip_ldr

    e = exposure_of(image)
    mask = covered(image, e)
    flip = float(flip_ldr(half_a, half_b, exposure=e).value)
    rel = relative_stderr(image, variance)[mask]
    p = float(np.percentile(rel, criterion.percentile)) if rel.size else 0.0
    ff = fireflies(image, variance, exposure=e)
    where = [[int(r), int(c)] for r, c in np.argwhere(ff)[:LISTED_FIREFLIES]]
    n = int(ff.sum())
    ok = flip <= criterion.flip_halves and p <= criterion.rel_stderr and n <= criterion.fireflies
    return Measured(spp, flip, p, n, int(mask.sum()), e, bool(ok), where)


# --- rendering ---------------------------------------------------------------------------------------------


def batch_seed(seed: int, batch: int) -> int:
    """The render service's seed of batch ``batch`` of the reference of ``seed``."""
    return seed * MAX_BATCHES + batch


def batch_pass_seeds(seed: int, batches: int, passes_per_batch: int) -> list[int]:
    """Every Mitsuba seed of a converged reference's passes (batches of ``passes_per_batch`` passes)."""
    from .moments import pass_seeds

    return [s for b in range(batches) for s in pass_seeds(batch_seed(seed, b), passes_per_batch)]


@dataclass
class Converged:
    """A converged (or budget-stopped) render: the moments of all its samples and the record of each round."""

    moments: object  # brdfkit.render.moments.MomentRender of all batches
    batches: int
    passes_per_batch: int
    rounds: list  # [Measured, ...], one per round
    seconds: float
    first: object  # the first batch's Render (its meta: variant, versions, ...)

    @property
    def last(self) -> Measured:
        return self.rounds[-1]


def render_converged(scene, method, *, seed: int, criterion: Criterion, progress: bool | None = None,
                     on_round: Callable[[Measured], None] | None = None) -> Converged:
    """Render ``scene`` by ``method`` (a Mitsuba :class:`~brdfkit.render.service.Method`) in batches until
    ``criterion`` holds or its budget is spent (see the module docstring); ``on_round(measured)`` after each
    round."""
    from .moments import combine
    from .service import render

    if not isinstance(criterion, Criterion):
        raise UserError(f"criterion: expected a brdfkit.render.converge.Criterion, got {quote(criterion)}")
    halves: list = [None, None]
    batches = 0
    passes = 0
    first = None
    seconds = 0.0
    rounds: list[Measured] = []
    target = criterion.start_spp
    while True:
        while batches * criterion.batch_spp < target:
            r = render(scene, method, spp=criterion.batch_spp, seed=batch_seed(seed, batches), progress=progress)
            first = first or r
            passes = r.passes
            seconds += r.seconds + r.compile_seconds
            h = batches % 2
            halves[h] = r.moments if halves[h] is None else combine(halves[h], r.moments)
            batches += 1
        total = combine(halves[0], halves[1])
        m = measure(total.image, total.variance, halves[0].image, halves[1].image, spp=total.spp,
                    criterion=criterion)
        rounds.append(m)
        if on_round is not None:
            on_round(m)
        if m.converged or target >= criterion.max_spp:
            return Converged(total, batches, passes, rounds, seconds, first)
        target = min(2 * target, criterion.max_spp)


def record(c: Converged, criterion: Criterion) -> dict:
    """The sidecar's ``convergence`` table: the criterion, the last round's values, each round's, the spp
    reached and whether the budget ran out first."""
    last = c.last
    return {"criterion": criterion.to_meta(), "converged": last.converged, "spp": last.spp,
            "budget_exhausted": not last.converged, "values": last.to_meta(),
            "rounds": [{k: v for k, v in r.to_meta().items() if k != "firefly_pixels"} for r in c.rounds],
            "batches": {"count": c.batches, "spp": criterion.batch_spp, "passes": c.passes_per_batch,
                        "seeds": f"batch b: service seed seed*{MAX_BATCHES} + b; its pass k: Mitsuba seed "
                                 f"(seed*{MAX_BATCHES} + b)*{c.passes_per_batch} + k"},
            "firefly_rule": (f"covered pixel whose variance of the mean is ≥ {FIREFLY_RATIO:g}× its 8 neighbours' "
                             f"median, whose relative standard error is ≥ {FIREFLY_REL:g} and whose standard error "
                             f"moves it ≥ {FIREFLY_CODES:g} 8-bit display codes"),
            "covered_rule": f"display-linear luminance ≥ {VISIBLE_LINEAR:.3g} at the auto exposure"}


def summary(conv: dict) -> str:
    """One line of a sidecar's ``convergence`` table: ``converged at 8192 spp: FLIP(halves) 0.0061, p95 rel.
    s.e. 0.012, 0 fireflies`` (or ``NOT converged (budget 16384 spp): ...``)."""
    v = conv.get("values", {})
    c = conv.get("criterion", {})
    head = (f"converged at {conv.get('spp')} spp" if conv.get("converged")
            else f"NOT converged (budget {c.get('max_spp')} spp spent)")
    return (f"{head}: FLIP(halves) {v.get('flip_halves', float('nan')):.4f} (≤ {c.get('flip_halves')}), "
            f"p{c.get('percentile', PERCENTILE):g} rel. s.e. {v.get('rel_stderr', float('nan')):.4f} "
            f"(≤ {c.get('rel_stderr')}), {v.get('fireflies')} fireflies (≤ {c.get('fireflies')})")
