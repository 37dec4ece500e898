"""The moment estimator: a render's per-pixel mean *and* the variance of that mean.

Any Mitsuba integrator (the path tracer for a reference, the local renderer's own for its
supersampling noise) is wrapped in :class:`RGBMoment` — the way Mitsuba's render tests use its
``moment`` integrator, but in RGB (Mitsuba's own ``moment`` stores XYZ moments, from which RGB
variances cannot be recovered).  Each pixel's ``N = spp`` samples x_i give the first and second
moments m1 = Σx/N, m2 = Σx²/N (the box filter of radius ½ gives every sample to exactly one
pixel, with weight 1), and the variance *of the pixel mean* is the unbiased

    Var[m1] ≈ (m2 − m1²) / (N − 1)          (N − 1 degrees of freedom)

The samples are drawn in ``passes`` renders of about spp/passes samples each — pass k uses
Mitsuba seed ``seed·passes + k`` — to bound memory and to tick a progress bar; the moments are
combined in float64 weighted by each pass's sample count, so the estimate does not depend on the
split.  With ``passes = 1`` (the default for small renders, :data:`SINGLE_PASS_SAMPLES`) the
image is exactly ``mi.render(scene, spp=spp, seed=seed)``: the same pixel sample positions as
the local renderer at the same spp and seed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from brdfkit.errors import UserError, quote
from brdfkit.params import check_int

#: Samples (spp × pixels) rendered in one pass, by every renderer: bounds the memory of the LLVM/CUDA
#: wavefront, which holds every sample of a pass at once (the local renderer's ~0.3 kB each with AOVs).
#: The one definition; a reference's pass count (part of its key) follows from it.
MAX_SAMPLES_PER_PASS = 1 << 21
#: Passes a longer render is split into at least (when spp allows): the progress bar ticks once per pass.
MIN_PASSES = 8
#: Renders of at most this many samples (e.g. 128×128 pixels × 16 spp, well under 2 s) run as one pass,
#: so they are exactly ``mi.render(scene, spp, seed)`` and share the local renderer's pixel samples.
SINGLE_PASS_SAMPLES = 1 << 18
#: Fewest samples per pixel with which a variance can be estimated (N − 1 ≥ 1 degree of freedom).
MIN_SPP = 2
#: Most samples per pixel any render accepts (local or Mitsuba): past 2²⁴ a float32 film's running
#: mean has no digit left for one more sample (its relative step is 2⁻²⁴), so more buys nothing.
MAX_SPP = 1 << 24
#: Mitsuba seeds are 32-bit unsigned integers; pass seeds ``seed·passes + k`` must stay below this.
SEED_LIMIT = 1 << 32
#: The estimator, as sidecars and reports state it.
ESTIMATOR = ("per-pixel RGB moments over all spp samples (box filter); variance of the mean = "
             "(E[x^2] - E[x]^2) / (spp - 1), clamped at 0 against float32 round-off; "
             "passes combined weighted by samples; pass k uses Mitsuba seed seed*passes + k")
MOMENT_PLUGIN = "brdfkit_rgb_moment"


def split_passes(spp: int, passes: int) -> list[int]:
    """The sample count of each pass: ``spp`` split as evenly as integers allow."""
    return [spp // passes + (1 if k < spp % passes else 0) for k in range(passes)]


def passes_for(samples: int, pixels: int, per_pass: int = MAX_SAMPLES_PER_PASS) -> int:
    """The fewest passes that keep each under ``per_pass`` samples (spp × pixels): ``samples`` spp on
    ``pixels`` pixels."""
    return max(1, -(-samples * pixels // per_pass))


def power_of_two_passes(samples: int, pixels: int, per_pass: int = MAX_SAMPLES_PER_PASS) -> int:
    """Passes for ``samples`` spp on ``pixels`` pixels that each take the same power-of-two spp, where that
    needs at most 4× the passes of :func:`passes_for`; else :func:`passes_for`'s.

    Mitsuba compiles one kernel for a 1-spp render, one for a power-of-two spp and one for any other spp (the
    pixel index is the sample index shifted, or divided, by the spp), so renders whose passes keep to powers of
    two share one compiled kernel: a chained ladder rung of 192 spp as 6 passes of 32, not 4 of 48, costs a
    first run no kernel compilation of its own (issue 18)."""
    base = passes_for(samples, pixels, per_pass)
    each = 1 << max(0, (samples // base).bit_length() - 1)  # the largest power of two ≤ samples / base
    while each > 1 and samples % each:
        each >>= 1
    return samples // each if samples // each <= 4 * base else base


def default_passes(spp: int, pixels: int) -> int:
    """Passes for ``spp`` samples on ``pixels`` pixels: one for a small render (at most
    :data:`SINGLE_PASS_SAMPLES`), else at least :data:`MIN_PASSES` (≤ spp) and enough that no
    pass exceeds :data:`MAX_SAMPLES_PER_PASS` samples."""
    if spp * pixels <= SINGLE_PASS_SAMPLES:
        return 1
    return max(1, min(spp, max(MIN_PASSES, passes_for(spp, pixels))))


def pass_seeds(seed: int, passes: int) -> list[int]:
    """Mitsuba seeds of the passes: disjoint between renders with the same ``passes``."""
    return [seed * passes + k for k in range(passes)]


def check_settings(spp, seed, passes, pixels: int, *, min_spp: int = MIN_SPP) -> tuple[int, int, int]:
    """(spp, seed, passes) checked, passes defaulted (:func:`default_passes`); UserError naming the setting.
    ``min_spp``: 1 for a render that needs no variance (the render service's 1-spp renders)."""
    try:
        spp = check_int("spp", spp, min_spp, MAX_SPP)
        seed = check_int("seed", seed, 0)
        passes = default_passes(spp, pixels) if passes is None else check_int("passes", passes, 1, spp)
    except ValueError as err:
        raise UserError(str(err)) from None
    if seed * passes + passes - 1 >= SEED_LIMIT:
        raise UserError(f"seed: expected an integer in [0, {(SEED_LIMIT - passes) // passes}] for "
                        f"{passes} passes (Mitsuba seeds are 32-bit), got {seed}")
    return spp, seed, passes


_registered: set[str] = set()


def moment_integrator(nested, scale: float = 1.0):
    """A :class:`RGBMoment` integrator around the Mitsuba integrator object ``nested``; the moments
    are of x/``scale`` (see :func:`render_moments`)."""
    from brdfkit.backend import mitsuba

    mi = mitsuba()
    if mi.variant() not in _registered:
        import drjit as dr

        class RGBMoment(mi.SamplingIntegrator):
            """Runs ``nested`` and adds AOVs m1.{R,G,B} (x) and m2.{R,G,B} (x²) per sample."""

            def __init__(self, props):
                mi.SamplingIntegrator.__init__(self, props)
                self.nested = props["nested"]
                # Opaque: the scale is a kernel input, not a constant in the kernel's code.
                self.inv_scale = dr.opaque(mi.Float, 1.0 / props.get("scale", 1.0))

            def sample(self, scene, sampler, ray, medium=None, active=True):
                spec, valid, aovs = self.nested.sample(scene, sampler, ray, medium, active)
                if mi.is_spectral:
                    # Each sample's own RGB estimate, as the film forms it: the spectrum at the ray's
                    # wavelengths, divided by their sampling density, through the CIE observer to sRGB.
                    w = 1.0 / mi.pdf_rgb_spectrum(ray.wavelengths)
                    c = mi.spectrum_to_srgb(mi.unpolarized_spectrum(spec) * w, ray.wavelengths, active)
                    channels = [c.x, c.y, c.z]
                else:
                    channels = [spec[0], spec[1], spec[2]]
                # Moments of x/scale: x² would overflow the float32 film for x ≳ 1.8e19.
                rgb = [x * self.inv_scale for x in channels]
                return spec, valid, rgb + [dr.square(x) for x in rgb] + list(aovs)

            def aov_names(self):
                return ["m1.R", "m1.G", "m1.B", "m2.R", "m2.G", "m2.B"] + list(self.nested.aov_names())

            def to_string(self):
                return f"RGBMoment[{self.nested}]"

        mi.register_integrator(MOMENT_PLUGIN, lambda props: RGBMoment(props))
        _registered.add(mi.variant())
    return mi.load_dict({"type": MOMENT_PLUGIN, "nested": nested, "scale": float(scale)})


@dataclass
class MomentRender:
    """The output of :func:`render_moments` (or of :func:`combine`)."""

    image: np.ndarray  # float32 (H, W, 3): the mean over all samples
    variance: np.ndarray  # float32 (H, W, 3): variance of that mean
    seconds: float  # wall time of all passes (the first includes any kernel compilation)
    first_pass_seconds: float
    passes: int
    spp: int = 0
    #: float64 (H, W, 3) per-pixel means of x and of x² over the samples (x itself, not x/scale; the mean
    #: unclipped): what :func:`combine` adds another render's samples to
    m1: np.ndarray | None = None
    m2: np.ndarray | None = None
    #: spectral transport: the image is the mean clipped at 0 (colours outside the sRGB gamut)
    clip: bool = False
    #: the nested integrator's AOVs, name → float32 (H, W) mean over the samples (``render_moments(aovs=True)``)
    aovs: dict | None = None


def _from_moments(m1: np.ndarray, m2: np.ndarray, spp: int, clip: bool, seconds: float, first: float,
                  passes: int) -> MomentRender:
    """The image (mean, clipped at 0 for spectral transport) and the variance of the mean, N − 1 dof."""
    # float32 moments can give m2 − m1² slightly below 0 where a pixel hardly varies: clamp at 0.
    var = np.maximum(m2 - m1**2, 0.0) / (spp - 1)
    # A colour outside the sRGB gamut has negative components: the mean is clipped at 0, as the display
    # transform clips it (brdfkit's images are non-negative radiance); its variance is the estimator's,
    # from the unclipped mean.
    mean = np.maximum(m1, 0.0) if clip else m1
    with np.errstate(over="ignore"):  # beyond float32: inf, which the callers refuse by name
        return MomentRender(mean.astype(np.float32), var.astype(np.float32), seconds, first, passes, spp, m1, m2, clip)


def combine(a: MomentRender, b: MomentRender) -> MomentRender:
    """The moments of ``a``'s and ``b``'s samples together: two renders of one scene with disjoint seeds
    are one render of ``a.spp + b.spp`` samples per pixel (each pixel's samples are independent), so a
    1024-spp estimate is a 256-spp one plus 768 more samples.  Seconds and passes add up."""
    if a.m1 is None or b.m1 is None:
        raise ValueError("combine: both renders need their moments (render_moments keeps them)")
    if a.m1.shape != b.m1.shape or a.clip != b.clip:
        raise ValueError(f"combine: renders of different films ({a.m1.shape} vs {b.m1.shape}) or transports")
    n = a.spp + b.spp
    m1 = (a.spp * a.m1 + b.spp * b.m1) / n
    m2 = (a.spp * a.m2 + b.spp * b.m2) / n
    return _from_moments(m1, m2, n, a.clip, a.seconds + b.seconds, a.first_pass_seconds, a.passes + b.passes)


def render_moments(mi_scene, *, integrator=None, spp: int, seed: int = 0, passes: int | None = None,
                   desc: str = "mitsuba", progress: bool | None = None, scale: float = 1.0,
                   on_pass: Callable[[int], None] | None = None, aovs: bool = False) -> MomentRender:
    """Render a loaded Mitsuba scene with the moment estimator: with its own integrator (e.g.
    ``path``), or with ``integrator`` (an integrator object, e.g. the local renderer's).

    ``aovs``: also keep the nested integrator's AOV channels (their mean over the samples, in
    :attr:`MomentRender.aovs`).

    ``scale``: the film accumulates the moments of x/scale in float32 and they are scaled back in
    float64, so a scene whose radiance is of order ``scale`` (:func:`emission_scale`) keeps x²
    finite; the mean and variance returned are of x itself.

    ``progress``: True/False forces the bar on/off, None shows it on a terminal
    after :data:`brdfkit.progress.PROGRESS_DELAY_S` seconds.  ``on_pass(k)`` is
    called after pass k (tests use it to interrupt a render part-way).
    """
    from brdfkit.backend import mitsuba
    from brdfkit.progress import progress as progress_bar

    mi = mitsuba()
    film = mi_scene.sensors()[0].film()
    width, height = (int(x) for x in film.crop_size())
    spp, seed, passes = check_settings(spp, seed, passes, width * height)
    check_scale(scale)
    nested = integrator if integrator is not None else mi_scene.integrator()
    wrapped = moment_integrator(nested, scale)
    aov_names = list(nested.aov_names()) if aovs else []
    aov_sums = np.zeros((height, width, len(aov_names)))
    channels = {}

    def pass_sums(k: int, n: int, pass_seed: int):
        out = np.array(mi.render(mi_scene, integrator=wrapped, spp=n, seed=pass_seed), dtype=np.float64)
        if not channels:  # the film's channel order, by name (the film may add channels of its own)
            names = [f.name for f in film.bitmap().struct_()]
            channels.update(m1=[names.index(f"m1.{c}") for c in "RGB"], m2=[names.index(f"m2.{c}") for c in "RGB"],
                            aovs=[names.index(a) for a in aov_names])
        if aov_names:
            aov_sums[...] += n * out[..., channels["aovs"]]
        return n * out[..., channels["m1"]], n * out[..., channels["m2"]]

    out = accumulate(pass_sums, (height, width), spp=spp, seed=seed, passes=passes, scale=scale,
                     spectral=bool(mi.is_spectral), desc=desc, progress=progress, on_pass=on_pass)
    if aovs:
        out.aovs = {a: (aov_sums[..., i] / spp).astype(np.float32) for i, a in enumerate(aov_names)}
    return out


def check_scale(scale) -> None:
    """``scale`` of a moment render: a finite number > 0 (see :func:`render_moments`)."""
    if not (isinstance(scale, (int, float)) and 0 < scale < float("inf")):
        raise UserError(f"scale: expected a finite number > 0, got {quote(scale)}")


def accumulate(pass_sums: Callable[[int, int, int], tuple[np.ndarray, np.ndarray]], shape: tuple[int, int], *,
               spp: int, seed: int, passes: int, scale: float, spectral: bool, desc: str,
               progress: bool | None = None, on_pass: Callable[[int], None] | None = None) -> MomentRender:
    """The passes of a moment render: ``pass_sums(k, n, pass_seed)`` gives pass k's sums of x/scale and
    (x/scale)² over its ``n`` samples per pixel, each ``shape + (3,)``; they are added up in float64 and
    turned into the mean and variance of the mean (:func:`_from_moments`). The one loop of box renders
    (:func:`render_moments`) and pixel-centre ones (:func:`brdfkit.render.pixels.render_centre_moments`)."""
    from brdfkit.progress import progress as progress_bar

    s1 = np.zeros((*shape, 3))
    s2 = np.zeros((*shape, 3))
    t0 = time.perf_counter()
    first = 0.0
    with progress_bar(total=passes, desc=desc, unit="pass", enabled=progress) as bar:
        for k, (n, pass_seed) in enumerate(zip(split_passes(spp, passes), pass_seeds(seed, passes))):
            a, b = pass_sums(k, n, pass_seed)
            s1 += a
            s2 += b
            if k == 0:
                first = time.perf_counter() - t0
            bar.update(1)
            if on_pass is not None:
                on_pass(k)
    seconds = time.perf_counter() - t0
    return _from_moments(s1 / spp * scale, s2 / spp * (scale * scale), spp, spectral, seconds, first, passes)


def emission_scale(scene) -> float:
    """The scale of a scene's radiance for :func:`render_moments`: its brightest light's emitted
    quantity (intensity, irradiance or radiance), 1 for a scene no brighter than that."""
    return max([1.0] + [light.emission() for light in scene.lights])


@dataclass
class PassMoments:
    """One render split into passes of equal sample counts, each pass's per-pixel moments kept apart
    (:func:`render_passes`): the two ways of measuring a render's own variance, from the same samples.

    - :meth:`moments` — per-sample moments over the first ``k`` passes' samples (``N − 1`` degrees of
      freedom for N samples per pixel): exactly :func:`render_moments` with ``passes = k``;
    - :meth:`independent_passes` — the spread of the ``k`` pass means, ``Σ(μ_j − μ̄)² / (k − 1) / k``
      (``k − 1`` degrees of freedom), as a test that renders independent images estimates it.

    Which holds on heavy tails (``brdfkit bench calibration --estimator both``: cornell-box,
    ground-shadows, material-row, lowpoly; 20 seeds at 16, 64, 256 spp against the committed
    references): neither alone at 16 spp (every trial fails with either), both once the verdict
    pools variances over 3×3 pixels (0 false positives); moments keep the power (depth 2 caught 240/240,
    8 passes 221/240), so the report and the verdict use moments.
    """

    spp_per_pass: int
    m1: np.ndarray  # float64 (K, H, W, 3): each pass's mean of x
    m2: np.ndarray  # float64 (K, H, W, 3): each pass's mean of x²
    seconds: float
    #: spectral transport: a mean outside the sRGB gamut is clipped at 0, as :func:`render_moments` does
    clip: bool = False

    @property
    def passes(self) -> int:
        return int(self.m1.shape[0])

    def _k(self, k: int | None, least: int) -> int:
        k = self.passes if k is None else int(k)
        if not least <= k <= self.passes:
            raise UserError(f"passes: expected an integer in [{least}, {self.passes}], got {k}")
        return k

    def moments(self, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(mean, variance of the mean) from the per-sample moments of the first ``k`` passes (all: None)."""
        k = self._k(k, 1)
        n = k * self.spp_per_pass
        if n < MIN_SPP:
            raise UserError(f"passes={k}: {n} sample(s) per pixel; a variance needs at least {MIN_SPP}")
        mean = self.m1[:k].mean(axis=0)
        var = np.maximum(self.m2[:k].mean(axis=0) - mean**2, 0.0) / (n - 1)
        return self._image(mean), var.astype(np.float32)

    def _image(self, mean: np.ndarray) -> np.ndarray:
        return (np.maximum(mean, 0.0) if self.clip else mean).astype(np.float32)

    def independent_passes(self, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(mean, variance of the mean) from the spread of the first ``k`` ≥ 2 pass means."""
        k = self._k(k, 2)
        means = self.m1[:k]
        return self._image(means.mean(axis=0)), (means.var(axis=0, ddof=1) / k).astype(np.float32)


def render_passes(mi_scene, *, integrator=None, spp_per_pass: int, passes: int, seed: int = 0,
                  scale: float = 1.0) -> PassMoments:
    """Render ``passes`` passes of ``spp_per_pass`` samples with the moment estimator, keeping each
    pass's moments (:class:`PassMoments`).  Pass k uses Mitsuba seed ``seed·passes + k``, so
    ``moments()`` over all passes is :func:`render_moments` with ``spp = passes·spp_per_pass`` and the
    same ``passes`` and seed (the float32 film aside)."""
    from brdfkit.backend import mitsuba

    mi = mitsuba()
    film = mi_scene.sensors()[0].film()
    width, height = (int(x) for x in film.crop_size())
    spp, seed, passes = check_settings(spp_per_pass * passes, seed, passes, width * height)
    check_scale(scale)
    wrapped = moment_integrator(integrator if integrator is not None else mi_scene.integrator(), scale)
    m1 = np.empty((passes, height, width, 3))
    m2 = np.empty((passes, height, width, 3))
    t0 = time.perf_counter()
    for k, pass_seed in enumerate(pass_seeds(seed, passes)):
        out = np.array(mi.render(mi_scene, integrator=wrapped, spp=int(spp_per_pass), seed=pass_seed),
                       dtype=np.float64)
        if k == 0:
            names = [f.name for f in film.bitmap().struct_()]
            i1 = [names.index(f"m1.{c}") for c in "RGB"]
            i2 = [names.index(f"m2.{c}") for c in "RGB"]
        m1[k] = out[..., i1] * scale
        m2[k] = out[..., i2] * (scale * scale)
    return PassMoments(int(spp_per_pass), m1, m2, time.perf_counter() - t0, clip=bool(mi.is_spectral))
