"""Machine-independent work of a render: camera samples, rays, shadow rays, BRDF evaluations, path vertices.

Seconds depend on the machine; these counts do not, so the report states cost in both.

- **Local renderer** (:mod:`brdfkit.render.local`), counted from its loop: one camera ray per camera
  sample; at each primary hit on a per-pixel-shaded surface, one BRDF evaluation (``f_cos``) per light
  sample and one shadow ray per light sample that is above the horizon and carries light.  The hits
  come from the render's coverage AOV (exact for that render; the expectation for another spp on the
  same pixels), so BRDF evaluations are exact and shadow rays an upper bound (the horizon and
  spot-cone skips are not counted), which :attr:`Work.how` says.
- **Mitsuba's path tracer** (C++, not instrumentable from here), counted by :func:`path_work`: a probe
  that follows the ``path`` integrator's loop — ray, emitter sample with one shadow ray where the BSDF
  is smooth and the emitter sample has density, one BSDF evaluation for it, one BSDF sample, the depth
  limit, Russian roulette from depth :data:`RR_DEPTH` with continuation probability
  min(max(throughput)·η², 0.95), termination on zero throughput — on the very ``mi.Scene``, with
  :data:`PROBE_SPP` samples per pixel; the mean counts per camera sample are scaled to the spp asked.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

#: Samples per pixel of the path-length probe (its counts are means per camera sample).
PROBE_SPP = 2
#: Mitsuba's ``path`` default: Russian roulette starts at this depth.
RR_DEPTH = 5
#: Mitsuba's ``path``: the continuation probability is capped at this.
RR_MAX = 0.95
#: The probe stops a path after this many bounces (with Russian roulette a path survives k bounces with
#: probability ≤ 0.95^k: 1e-11 at 500).
MAX_PROBE_BOUNCES = 500


@dataclass(frozen=True)
class Work:
    """Counts for one render (floats: the probe's are means scaled to the render's spp)."""

    camera_samples: float
    rays: float  # every ray intersected against the scene: camera rays and path continuations
    shadow_rays: float
    brdf_evaluations: float  # BRDF evaluations and BRDF samples
    path_vertices: float  # surface hits that were shaded
    how: str  # how the counts were obtained (exact, upper bound, probe)

    def scaled(self, factor: float) -> "Work":
        return replace(self, camera_samples=self.camera_samples * factor, rays=self.rays * factor,
                       shadow_rays=self.shadow_rays * factor, brdf_evaluations=self.brdf_evaluations * factor,
                       path_vertices=self.path_vertices * factor)

    @property
    def total_rays(self) -> float:
        """Rays of every kind: what a ray tracer's cost is mostly made of."""
        return self.rays + self.shadow_rays

    def as_dict(self, prefix: str = "work_") -> dict:
        return {f"{prefix}camera_samples": self.camera_samples, f"{prefix}rays": self.rays,
                f"{prefix}shadow_rays": self.shadow_rays, f"{prefix}brdf_evaluations": self.brdf_evaluations,
                f"{prefix}path_vertices": self.path_vertices, f"{prefix}total_rays": self.total_rays,
                f"{prefix}how": self.how}


LOCAL_HOW = ("local: counted from its loop — camera samples exact; hits from the coverage AOV; BRDF "
             "evaluations = hits × light samples; shadow rays ≤ hits × light samples (skips below the "
             "horizon not counted)")


def local_work(*, spp: int, pixels: int, covered_fraction: float, light_samples: int, shadows: bool) -> Work:
    """The local renderer's work at ``spp`` over ``pixels`` pixels of which ``covered_fraction`` (the mean
    coverage AOV) see a per-pixel-shaded surface, with ``light_samples`` light samples per hit."""
    samples = float(spp) * pixels
    hits = samples * float(covered_fraction)
    return Work(camera_samples=samples, rays=samples, shadow_rays=hits * light_samples if shadows else 0.0,
                brdf_evaluations=hits * light_samples, path_vertices=hits, how=LOCAL_HOW)


def path_how(probe_spp: int = PROBE_SPP) -> str:
    return (f"Mitsuba path: camera samples exact; rays, shadow rays, BRDF evaluations and path vertices from a "
            f"{probe_spp}-spp probe of the path integrator's loop (depth limit, Russian roulette from depth "
            f"{RR_DEPTH}), scaled to the spp")


def path_work(mi_scene, *, max_depth: int, spp: int, probe_spp: int = PROBE_SPP, seed: int = 0) -> Work:
    """The work of Mitsuba's ``path`` integrator at ``max_depth`` (−1: unbounded) and ``spp`` on
    ``mi_scene`` (see the module docstring); the counts per camera sample are measured at ``probe_spp``."""
    from brdfkit.backend import mitsuba

    mi = mitsuba()
    import drjit as dr

    sensor = mi_scene.sensors()[0]
    w, h = (int(x) for x in sensor.film().crop_size())
    n = w * h * int(probe_spp)
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(int(seed), n)
    idx = dr.arange(mi.UInt32, n)
    pix = idx // int(probe_spp)
    pos = mi.Point2f(mi.Float(pix % w), mi.Float(pix // w)) + sampler.next_2d()
    pos = mi.Point2f(pos.x / w, pos.y / h)
    ray, _ = sensor.sample_ray(0.0, sampler.next_1d(), pos, mi.Point2f(0.5))
    ctx = mi.BSDFContext()
    throughput = dr.full(mi.Spectrum, 1.0, n)
    eta = dr.full(mi.Float, 1.0, n)
    active = dr.full(mi.Bool, True, n)
    zero = dr.zeros(mi.UInt32, n)
    # opaque: one compiled loop serves every depth of a scene (a literal would be baked into the kernel)
    limit = dr.opaque(mi.UInt32, 0xFFFFFFFF if max_depth == -1 else int(max_depth))

    def body(sampler, ray, depth, throughput, eta, active, rays, shadow, evals, vertices):
        si = mi_scene.ray_intersect(ray, active)
        valid = active & si.is_valid()
        rays = rays + dr.select(active, 1, 0)
        vertices = vertices + dr.select(valid, 1, 0)
        active_next = valid & (depth + 1 < limit)
        bsdf = si.bsdf(ray)
        active_em = active_next & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
        ds, _ = mi_scene.sample_emitter_direction(si, sampler.next_2d(active_em), False, active_em)
        active_em &= ds.pdf != 0.0
        shadow = shadow + dr.select(active_em, 1, 0)
        # eval_pdf for the emitter sample, then the BSDF sample
        evals = evals + dr.select(active_em, 1, 0) + dr.select(active_next, 1, 0)
        bs, weight = bsdf.sample(ctx, si, sampler.next_1d(active_next), sampler.next_2d(active_next), active_next)
        ray = dr.select(active_next, si.spawn_ray(si.to_world(bs.wo)), ray)
        throughput = dr.select(active_next, throughput * weight, 0.0)
        eta = dr.select(active_next, eta * bs.eta, eta)
        depth = dr.select(valid, depth + 1, depth)
        tmax = dr.max(mi.unpolarized_spectrum(throughput))
        rr_prob = dr.minimum(tmax * dr.square(eta), RR_MAX)
        rr_active = depth >= RR_DEPTH
        rr_continue = sampler.next_1d(active_next) < rr_prob
        throughput = dr.select(rr_active, throughput * dr.rcp(rr_prob), throughput)
        active = active_next & (~rr_active | rr_continue) & (tmax != 0.0) & (depth < MAX_PROBE_BOUNCES)
        return sampler, ray, depth, throughput, eta, active, rays, shadow, evals, vertices

    state = dr.while_loop(state=(sampler, ray, mi.UInt32(0), throughput, eta, active, zero, zero, zero, zero),
                          cond=lambda *st: st[5], body=body, mode="symbolic", label="brdfkit path-length probe")
    # One launch of the loop for all four counters (each reduction of an unevaluated output would run it again).
    dr.eval(*state[6:])
    totals = [dr.sum(mi.UInt64(x)) for x in state[6:]]
    counts = dict(zip(("rays", "shadow", "evals", "vertices"),
                      (int(t[0]) if hasattr(t, "__len__") else int(t) for t in totals)))
    per = 1.0 / n
    samples = float(spp) * w * h
    return Work(camera_samples=samples, rays=counts["rays"] * per * samples,
                shadow_rays=counts["shadow"] * per * samples, brdf_evaluations=counts["evals"] * per * samples,
                path_vertices=counts["vertices"] * per * samples, how=path_how(probe_spp))
