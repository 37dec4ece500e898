"""What a pixel of a reference estimates: the box filter's average over the pixel, or the pixel centre.

Two pixel samplings (:data:`PIXEL_SAMPLINGS`):

- ``"box"`` (the default, and what every shipped reference is): each of a pixel's spp samples goes
  through a uniformly random point of the pixel's square, so the pixel value is the radiance
  *averaged over the pixel* — what a path tracer's box filter, or a supersampling renderer, estimates;
- ``"centre"``: every sample's camera ray goes through the pixel's centre, so the pixel value is the
  radiance *through that one point* — what a rasterizer's forward pass without multisampling
  computes (OpenGL and Direct3D sample each fragment at the pixel centre).  The two differ wherever
  radiance varies inside a pixel: on every silhouette and shadow edge, and slightly on highlights.

A centre reference is rendered by :func:`render_centre_moments`: the camera rays are generated here
(``sensor.sample_ray`` at ``(i + ½, j + ½)``), each is traced by the scene's integrator wrapped in
the same RGB moment estimator as a box render (:func:`brdfkit.render.moments.moment_integrator`),
and the per-pixel moments of the spp samples give the mean and the variance of the mean (N − 1
degrees of freedom), exactly as :func:`~brdfkit.render.moments.render_moments` does for the box.

Edges (:data:`EDGE_CHOICES`): :func:`edge_pixels` finds the pixels whose *footprint* (the pixel's
square) covers more than one surface, or a surface and the background, from the scene's own
coverage — the shape Mitsuba's primary ray hits at a stratified grid of points in each pixel (the
way the per-object masks of :class:`~brdfkit.render.local.LocalRender` tell pixels apart).  A check
with ``edges="exclude"`` leaves them out.
"""

from __future__ import annotations

import numpy as np

from brdfkit.errors import UserError

PIXEL_SAMPLINGS = ("box", "centre")
EDGE_CHOICES = ("include", "exclude")
#: Points per axis of the stratified grid over each pixel with which :func:`edge_pixels` finds the
#: surfaces a pixel's footprint covers: 8×8 = 64 primary rays per pixel; a surface covering less than
#: about 1/64 of a pixel may be missed, and its radiance is then below the noise of any check.
EDGE_GRID = 8


def check_pixel_sampling(value) -> str:
    """``value`` if it is one of :data:`PIXEL_SAMPLINGS`, else a UserError naming the choices."""
    if value not in PIXEL_SAMPLINGS:
        raise UserError(f"pixel_sampling={value!r}: expected one of {', '.join(map(repr, PIXEL_SAMPLINGS))} "
                        "(box: the pixel's average, as a path tracer or a supersampled renderer computes it; "
                        "centre: the radiance through the pixel centre, as a rasterizer samples it)")
    return value


def check_edges(value) -> str:
    """``value`` if it is one of :data:`EDGE_CHOICES`, else a UserError naming the choices."""
    if value not in EDGE_CHOICES:
        raise UserError(f"edges={value!r}: expected one of {', '.join(map(repr, EDGE_CHOICES))} "
                        "(exclude: leave out the pixels whose footprint covers more than one surface)")
    return value


def _film(mi_scene) -> tuple[object, int, int]:
    sensor = mi_scene.sensors()[0]
    width, height = (int(x) for x in sensor.film().crop_size())
    return sensor, width, height


def _rays(mi, dr, sensor, sampler, width: int, height: int, per_pixel: int, offsets):
    """Camera rays for ``per_pixel`` samples of every pixel (pixel-major order), through the film points
    ``pixel + offsets`` (an ``mi.Point2f`` of offsets in [0, 1)²)."""
    n = width * height * per_pixel
    pix = dr.arange(mi.UInt32, n) // per_pixel
    pos = mi.Point2f(mi.Float(pix % width), mi.Float(pix // width)) + offsets
    pos = mi.Point2f(pos.x / width, pos.y / height)
    ray, _ = sensor.sample_ray(0.0, sampler.next_1d(), pos, mi.Point2f(0.5))
    return ray


def render_centre_moments(mi_scene, *, integrator=None, spp: int, seed: int = 0, passes: int | None = None,
                          scale: float = 1.0, progress: bool | None = None, desc: str = "mitsuba centre",
                          on_pass=None):
    """Render ``mi_scene`` with every camera ray through its pixel's centre (see the module docstring);
    returns a :class:`~brdfkit.render.moments.MomentRender` (mean, variance of the mean, spp).

    ``integrator``: as for :func:`~brdfkit.render.moments.render_moments` (default: the scene's own).
    Pass k uses the sampler seed ``seed·passes + k``, as a box render's passes do."""
    from brdfkit.backend import mitsuba

    from .moments import accumulate, check_scale, check_settings, moment_integrator

    mi = mitsuba()
    import drjit as dr

    sensor, width, height = _film(mi_scene)
    spp, seed, passes = check_settings(spp, seed, passes, width * height)
    check_scale(scale)
    wrapped = moment_integrator(integrator if integrator is not None else mi_scene.integrator(), scale)

    def pass_sums(k: int, n: int, pass_seed: int):
        sampler = mi.load_dict({"type": "independent"})
        sampler.seed(int(pass_seed), width * height * n)
        ray = _rays(mi, dr, sensor, sampler, width, height, n, mi.Point2f(0.5))
        _, _, aovs = wrapped.sample(mi_scene, sampler, ray, None, True)
        # aovs[0:3]: x/scale, aovs[3:6]: (x/scale)² of each sample (RGBMoment)
        cols = [np.array(a, dtype=np.float64).reshape(height, width, n).sum(axis=2) for a in aovs[:6]]
        return np.stack(cols[:3], axis=-1), np.stack(cols[3:], axis=-1)

    return accumulate(pass_sums, (height, width), spp=spp, seed=seed, passes=passes, scale=scale,
                      spectral=bool(mi.is_spectral), desc=desc, progress=progress, on_pass=on_pass)


def edge_pixels(mi_scene, *, grid: int = EDGE_GRID) -> np.ndarray:
    """(H, W) bool: the pixels whose square covers more than one surface, or a surface and the
    background, found by the shape hit at ``grid``×``grid`` stratified points of each pixel."""
    from brdfkit.backend import mitsuba

    mi = mitsuba()
    import drjit as dr

    sensor, width, height = _film(mi_scene)
    per_pixel = int(grid) * int(grid)
    n = width * height * per_pixel
    k = dr.arange(mi.UInt32, n) % per_pixel
    offsets = mi.Point2f((mi.Float(k % grid) + 0.5) / grid, (mi.Float(k // grid) + 0.5) / grid)
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(0, n)
    ray = _rays(mi, dr, sensor, sampler, width, height, per_pixel, offsets)
    si = mi_scene.ray_intersect(ray, mi.RayFlags.Minimal, True, True)
    index = dr.zeros(mi.Float, n)
    for i, shape in enumerate(mi_scene.shapes()):
        index = dr.select(si.is_valid() & (si.shape == mi.ShapePtr(shape)), mi.Float(i + 1), index)
    ids = np.array(index).reshape(height * width, per_pixel)
    return (ids.min(axis=1) != ids.max(axis=1)).reshape(height, width)


def scene_edge_pixels(scene, *, grid: int = EDGE_GRID) -> np.ndarray:
    """:func:`edge_pixels` of a brdfkit :class:`~brdfkit.scene.Scene` (its geometry and camera as the
    references render them)."""
    from .mitsuba_scene import build_mitsuba_scene

    return edge_pixels(build_mitsuba_scene(scene, effects=_geometry_effects(scene)), grid=grid)


def _geometry_effects(scene):
    from brdfkit.effects import Effects

    return Effects(spectral=bool(scene.has_spectra()))


__all__ = ["scene_edge_pixels", "PIXEL_SAMPLINGS", "EDGE_CHOICES", "EDGE_GRID", "check_pixel_sampling", "check_edges",
           "render_centre_moments", "edge_pixels"]
