"""The local-illumination renderer: a Mitsuba integrator that lights each hit point analytically.

Same pixels as the reference (DESIGN.md principle 2): it renders the very
``mi.Scene`` that :func:`~brdfkit.render.mitsuba_scene.build_mitsuba_scene`
builds, through Mitsuba's own film, sampler, camera rays and box filter; only
``sample()`` differs from the path tracer.  That ``sample()``:

1. finds the primary hit with ``scene.ray_intersect``;
2. adds the radiance of a directly seen area light (or, for a missed ray, of the
   ambient ``constant`` emitter) — as the path tracer does at depth 0;
3. lights the hit with every light through the light's own local kernel
   (:meth:`brdfkit.lights.Light.local`: point, spot and directional analytically, area
   lights with ``area_samples`` stratified samples of Mitsuba's own emitter sampling), each
   sample with a ``ray_test`` shadow ray, and shades through the material's public f·cos
   kernel (:meth:`brdfkit.brdf.BRDF.f_cos`) in the one illumination sum
   (:func:`brdfkit.brdf.classic.illumination`);
4. adds the ambient term (see below).

Materials come from the brdfkit :class:`~brdfkit.scene.model.Scene` (each shape's model, with
the effect switches applied once by :meth:`~brdfkit.effects.Effects.material`); the
Mitsuba scene supplies geometry, emitters to sample and camera rays only.

With shadows, Phong shading and only point, spot and directional lights, this is
exactly the expectation of Mitsuba's ``path`` integrator at ``max_depth = 2``.

Shading modes (meshes; spheres are always shaded analytically, per pixel):

- ``phong``: Mitsuba's shading frame — the interpolated vertex normal — lighting per pixel;
- ``gouraud``: a pre-pass lights every vertex (its normal, the view direction from the camera,
  shadows from the vertex); pixels interpolate that colour (a mesh vertex attribute read with
  ``eval_attribute_3``);
- ``flat``: a pre-pass lights every face once, at its centroid with its face normal; pixels
  take their face's colour (a mesh face attribute).

Interpolation (``Effects.interpolation``): ``perspective`` uses the hit point's barycentrics — what
Mitsuba's shading frame and ``eval_attribute`` give, perspective-correct by construction;
``affine`` uses the barycentrics of the camera ray's position in the *projected* triangle (what a
rasterizer without perspective correction interpolates with), for Gouraud's colours and Phong
shading's normals alike (:meth:`LocalRenderer._screen_barycentrics`).

Lighting forms (``Effects.form``): ``physical`` and ``classic`` as below; ``gooch`` shades with the
cool-to-warm tone of :func:`brdfkit.npr.gooch_tone` (n·l averaged over the point, spot and
directional lights; no shadows, no ambient term).  ``Effects.lines`` draws the meshes' silhouette,
crease and border edges over the image (:func:`brdfkit.npr.line_coverage`), each line sample kept
where a ray from the eye reaches it unoccluded in this very Mitsuba scene.

Ambient light (physical form): ambient radiance × the material's directional albedo
ρ(θv) = ∫ f cosθ dω over the hemisphere — what a constant environment would give a surface
that nothing occludes (no ambient occlusion).  ρ is tabulated per material over cosθv
(:mod:`brdfkit.render.ambient`).  Classic form: ``ka·Ia`` with the model's ``ka`` where it
defines one (the classic Phong and Blinn-Phong forms: default ``kd``), else its ``kd`` (the
classroom convention ka = kd), else the same ρ; point and spot lights fall off as the lecture's
``1/(a + b·d + c·d²)`` (each light's ``attenuation``).

Output: float32 ``(H, W, 3)`` linear radiance, and AOVs: ``mask`` (pixel coverage in [0, 1]),
``normal`` (world-space shading normal used, averaged over the pixel's samples),
``depth`` (distance along the camera ray, world units; 0 where nothing was hit) and the shape
index moments behind :meth:`LocalRender.object_mask` (the pixels of one object: per-model metrics).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import partial

import numpy as np

from brdfkit.brdf.classic import illumination
from brdfkit.colour import as_rgb
from brdfkit.brdf.ops import drjit_ops
from brdfkit.errors import UserError, quote
from brdfkit.npr import gooch_tone
from brdfkit.scene.model import Scene
from brdfkit.scene.shapes import SHAPES

from .ambient import albedo_table
from brdfkit.effects import Effects
from .mitsuba_scene import build_mitsuba_scene, light_id, project, shape_id, world_to_camera

AOV_NAMES = ("mask", "normal.x", "normal.y", "normal.z", "depth", "shape.m1", "shape.m2")
#: A pixel belongs wholly to one shape when the mean of its samples' (shape index + 1) and the mean
#: of its square agree with that index to within this (exact integers average exactly in float32
#: for any spp ≤ 2^24; a pixel shared by two shapes misses by at least 1/spp).
PURE_PIXEL_TOL = 1e-3
#: A shading normal whose squared length is below this after interpolation has cancelled (or is
#: NaN): the geometric normal is used instead, so no NaN reaches the BRDF.
MIN_NORMAL_SQ = 0.25
#: Vertex-attribute and face-attribute names the Gouraud and flat pre-passes write on each mesh.
GOURAUD_ATTR = "vertex_brdfkit_gouraud"
FLAT_ATTR = "face_brdfkit_flat"
#: Seed of the fixed random offsets the pre-passes use for area-light strata (they have no sampler).
PREPASS_SEED = 0x6272646B


@dataclass
class LocalRender:
    """A local render: radiance and the AOVs a comparison needs."""

    image: np.ndarray  # (H, W, 3) float32 linear radiance
    mask: np.ndarray | None  # (H, W) float32 coverage (None when rendered without AOVs)
    normal: np.ndarray | None  # (H, W, 3) float32 world-space normal
    depth: np.ndarray | None  # (H, W) float32 ray distance
    seconds: float  # wall time of the render call (kernel compilation included on a first call)
    #: (H, W, 2) float32: the pixel's mean of (index of the shape hit + 1, 0 for nothing) and of its square
    shape_moments: np.ndarray | None = None

    def object_mask(self, index: int) -> np.ndarray:
        """(H, W) bool: the pixels whose every sample hit shape ``index`` of the scene (Mitsuba can tell
        which shape each camera ray hits; a pixel on a silhouette or shared by two shapes is left out)."""
        return object_mask(self.shape_moments, index)


def object_mask(shape_moments: np.ndarray | None, index: int) -> np.ndarray:
    """(H, W) bool: the pixels whose every sample hit shape ``index``, from a render's shape-index moments
    (:attr:`LocalRender.shape_moments`; see :data:`PURE_PIXEL_TOL`)."""
    if shape_moments is None:
        raise ValueError("object_mask: this render was made without AOVs (render(aovs=True))")
    k = float(index + 1)
    m1, m2 = shape_moments[..., 0], shape_moments[..., 1]
    return (np.abs(m1 - k) < PURE_PIXEL_TOL) & (np.abs(m2 - k * k) < PURE_PIXEL_TOL * k)


@dataclass(frozen=True)
class LightContext:
    """What a light's local kernel (:meth:`brdfkit.lights.Light.local`) may use."""

    mi: object
    dr: object
    effects: Effects
    index: int  # the light's index in the scene
    emitter: object | None  # its emitter in the Mitsuba scene (area lights), else None


@dataclass
class _Material:
    index: int
    shape: object  # the Mitsuba shape (geometry, and the lanes that hit it)
    model: object  # the brdfkit BRDF, from the Scene, effects applied
    is_mesh: bool
    albedo: object | None = None  # mi Float table of ρ(cosθv), RGB interleaved
    ka: tuple | None = None
    gooch: tuple | None = None  # (k_c, k_w) of the cool-to-warm tone (form = "gooch")
    vertex_colours: object | None = None  # mi Float, RGB interleaved: Gouraud colours for affine interpolation


class LocalRenderer:
    """Local illumination for one scene and one set of :class:`Effects`.

    ``mi_scene`` may be passed to share an already built Mitsuba scene (it must have been built
    from ``scene`` with the same ``area_lights`` switch); otherwise it is built here.  The
    Gouraud/flat pre-pass runs once, at construction.
    """

    def __init__(self, scene: Scene, *, effects: Effects | None = None, mi_scene=None):
        from brdfkit.backend import mitsuba

        effects = effects or Effects()
        if effects.spectral:
            raise UserError("effects.spectral=true: the local renderer transports light in RGB (its spectral "
                            "gap to the reference is part of what it is measured on)")
        mitsuba(spectral=False)  # RGB kernels, whatever variant was active before
        self.ops = ops = drjit_ops()
        self.mi, self.dr = ops.mi, ops.dr
        self.scene = scene
        self.effects = effects
        self.mi_scene = mi_scene if mi_scene is not None else build_mitsuba_scene(
            scene, integrator="brdfkit_local", spp=1, effects=effects)
        self._collect()
        self._integrators = {True: _make_integrator(self, aovs=True), False: _make_integrator(self, aovs=False)}
        if effects.shading in ("gouraud", "flat"):
            self._prepass()
        #: (H, W) coverage of the NPR line overlay, or None (``effects.lines``)
        self.lines = self._line_overlay() if effects.lines else None

    # --- what the scene holds ------------------------------------------------------------------
    def _collect(self) -> None:
        mi, dr, fx = self.mi, self.dr, self.effects
        by_id = {s.id(): s for s in self.mi_scene.shapes()}
        self.materials: list[_Material] = []
        for i, shape in enumerate(self.scene.shapes):
            if shape_id(i) not in by_id:
                raise RuntimeError(f"{shape_id(i)}: the Mitsuba scene was not built from this scene")
            s = by_id[shape_id(i)]
            self.materials.append(_Material(i, s, fx.material(shape.material), not SHAPES[shape.kind].analytic))
        self.lights, roles = [], []
        #: whether a camera ray can see an emitting surface (an area light): added as at depth 0
        self.sees_emitters = False
        for i, light in enumerate(self.scene.lights):
            holder = by_id.get(light_id(i))
            ctx = LightContext(mi, dr, fx, i, holder.emitter() if holder is not None else None)
            kernel = light.local(ctx)
            if kernel is not None:
                self.lights.append(kernel)
                roles.append(light.role)
                self.sees_emitters |= light.role == "area"
        ambient = [k.ambient for k in self.lights if k.ambient is not None]
        self.ambient = tuple(float(sum(a[c] for a in ambient)) for c in range(3)) if ambient else None
        if fx.form == "gooch":
            self.ambient = None  # Gooch's tone has no ambient term
            for m in self.materials:
                m.gooch = fx.gooch.ends(m.model)
        if self.ambient is not None:
            for m in self.materials:
                # The lecture's ka (the classic forms' own, default kd); where a model has none, the
                # usual classroom choice ka = kd.
                ka = getattr(m.model, "ka", None)
                ka = getattr(m.model, "kd", None) if ka is None else ka
                if fx.form == "classic" and ka is not None:
                    m.ka = tuple(float(x) for x in as_rgb(ka))
                else:
                    m.albedo = mi.Float(albedo_table(m.model).reshape(-1).astype(np.float32))
        self.n_samples = sum(k.count for k in self.lights)
        #: Indices (into the flat list of light samples) of the point, spot and directional lights':
        #: the directions Gooch's tone averages n·l over.
        self.delta_samples, k = [], 0
        for kernel, role in zip(self.lights, roles):
            if role == "delta":
                self.delta_samples += list(range(k, k + kernel.count))
            k += kernel.count
        if fx.form == "gooch" and not self.delta_samples:
            raise UserError(f"{self.scene.source or self.scene.name}: form = 'gooch' needs a point, spot or "
                            "directional light (the tone's l)")
        self.to_camera = mi.Transform4f(world_to_camera(self.scene.camera).tolist())
        cam = self.scene.camera
        self.cam_origin = np.asarray(cam.origin, float)
        fwd = np.asarray(cam.target, float) - self.cam_origin
        self.cam_forward = fwd / np.linalg.norm(fwd)

    # --- lighting at a set of points (shared by the per-pixel pass and the pre-passes) ----------
    def _light_samples(self, it, n_shade, u2d, active):
        """``[(l, E)]``: unit world directions to the light samples and what multiplies f·cosθ there.

        ``it`` is an interaction (``p``, ``n`` set) used to spawn shadow rays; ``u2d`` holds, per
        light, the 2-D numbers its kernel asked for.  A sample below the horizon of the shading
        normal ``n_shade`` or carrying no light gets E = 0 without a shadow ray: every model's
        f·cosθ is 0 there, and the rays are the cost.  Inactive lanes get ``(n_shade, 0)``.

        The light geometry runs inside a symbolic conditional on ``active``, so SIMD packets with
        no active lane (camera rays that missed everything) skip it; see :func:`_unoccluded`.
        """
        mi, dr = self.mi, self.dr
        count = self.n_samples
        if count == 0:
            return []
        return dr.if_stmt(args=(active,), cond=active,
                          true_fn=lambda a: self._light_samples_active(it, n_shade, u2d, a),
                          false_fn=lambda a: [(mi.Vector3f(n_shade), mi.Color3f(0.0)) for _ in range(count)],
                          mode="symbolic")

    def _light_samples_active(self, it, n_shade, u2d, active):
        """The body of :meth:`_light_samples`, traced for packets with at least one active lane."""
        mi, dr, scene = self.mi, self.dr, self.mi_scene
        out = []
        for kernel, u in zip(self.lights, u2d):
            for s in kernel.samples(it, u, active):
                l, E = mi.Vector3f(s.l), mi.Color3f(s.E)  # whatever array types the kernel built them with
                lit = active & (dr.dot(l, n_shade) > 0) & (dr.max(E) > 0)
                if self.effects.shadows and self.effects.form != "gooch":  # Gooch's tone casts no shadows
                    spawn = ((lambda l=l: it.spawn_ray(l)) if s.target is None
                             else (lambda t=mi.Point3f(s.target): it.spawn_ray_to(t)))
                    lit = _unoccluded(scene, spawn, lit, dr)
                out.append((l, dr.select(lit, E, 0.0)))
        return out

    def _draw_2d(self, sampler, active):
        """Per light, the 2-D numbers its kernel asked for, drawn from the pixel sampler."""
        return [[sampler.next_2d(active) for _ in range(k.samples_2d)] for k in self.lights]

    def _shade(self, mat: _Material, frame, wi, samples):
        """The illumination sum for one material: ambient + Σ f(l, v)·cosθ·E over the light samples
        (``form = "gooch"``: the cool-to-warm tone of n·l averaged over the delta lights instead)."""
        mi, dr = self.mi, self.dr
        if mat.gooch is not None:
            cos_nl = sum(frame.to_local(samples[k][0]).z for k in self.delta_samples) / len(self.delta_samples)
            return gooch_tone(self.ops, cos_nl, *mat.gooch)
        ambient = None
        if self.ambient is not None:
            amb = mi.Color3f(*self.ambient)
            if mat.ka is not None:
                ambient = mi.Color3f(*mat.ka) * amb
            else:
                ambient = _lookup(mat.albedo, wi.z, mi, dr) * dr.select(wi.z > 0, amb, 0.0)
        lights = [(frame.to_local(l), E) for l, E in samples]
        L = illumination(self.ops, mat.model, wi, lights, ambient)
        return mi.Color3f(0.0) if L is None else L

    def _hits_any(self, si, materials, active):
        mi = self.mi
        hit = mi.Bool(False)
        for m in materials:
            hit |= si.shape == mi.ShapePtr(m.shape)
        return active & hit

    def _shade_frame(self, mat: _Material, s, t, n, wi, samples, active=True):
        """:meth:`_shade` with the frame passed as its three axes (the form ``dr.switch`` routes)."""
        return self._shade(mat, self.mi.Frame3f(s, t, n), wi, samples)

    # --- screen-space (affine) interpolation ------------------------------------------------------
    def _screen_barycentrics(self, mesh, prim, ray, active):
        """Barycentric weights of the camera ray's screen position in the projected triangle ``prim``,
        and the triangle's vertex indices.

        A rasterizer that interpolates linearly in screen space (no perspective correction) uses these
        weights; the hit point's own barycentrics — what Mitsuba's ``eval_attribute`` and shading frame
        use — are the perspective-correct ones.  Both agree under an orthographic camera.  Screen space
        is the sensor's camera space divided by depth (perspective); any affine map of it (the pixel
        grid) leaves the weights unchanged.
        """
        mi, dr = self.mi, self.dr
        fi = mesh.face_indices(prim, active)
        perspective = self.scene.camera.kind == "perspective"

        def screen(q):
            return mi.Point2f(q.x / q.z, q.y / q.z) if perspective else mi.Point2f(q.x, q.y)

        s0, s1, s2 = (screen(self.to_camera @ mesh.vertex_position(i, active)) for i in (fi.x, fi.y, fi.z))
        sp = screen(self.to_camera @ ray.d) if perspective else screen(self.to_camera @ ray.o)
        e1, e2, ep = s1 - s0, s2 - s0, sp - s0
        den = e1.x * e2.y - e1.y * e2.x
        ok = den != 0  # a triangle seen exactly edge-on: no screen area (and hardly ever hit)
        inv = dr.select(ok, 1.0 / dr.select(ok, den, 1.0), 0.0)
        b1 = dr.select(ok, (ep.x * e2.y - ep.y * e2.x) * inv, 1.0 / 3.0)
        b2 = dr.select(ok, (e1.x * ep.y - e1.y * ep.x) * inv, 1.0 / 3.0)
        return (1.0 - b1 - b2, b1, b2), fi

    # --- Gouraud and flat pre-passes --------------------------------------------------------------
    def _view_dirs(self, p):
        mi = self.mi
        if self.scene.camera.kind == "orthographic":
            return -mi.Vector3f(*map(float, self.cam_forward))
        return self.dr.normalize(mi.Point3f(*map(float, self.cam_origin)) - p)

    def _light_points(self, mat: _Material, p, n):
        """Lighting of material ``mat`` at points ``p`` with unit normals ``n`` (Dr.Jit arrays) as numpy (N, 3)."""
        mi, dr = self.mi, self.dr
        count = dr.width(p)
        it = dr.zeros(mi.SurfaceInteraction3f, count)
        it.p, it.n, it.t = p, n, mi.Float(0.0)
        it.sh_frame = mi.Frame3f(n)
        it.wi = it.sh_frame.to_local(self._view_dirs(p))
        ok = dr.squared_norm(n) > MIN_NORMAL_SQ
        rng = mi.PCG32(count, mi.UInt64(PREPASS_SEED + mat.index))
        u2d = [[mi.Point2f(rng.next_float32(), rng.next_float32()) for _ in range(k.samples_2d)]
               for k in self.lights]
        L = self._shade(mat, it.sh_frame, it.wi, self._light_samples(it, n, u2d, ok))
        L = dr.select(ok, L, 0.0)
        dr.eval(L)
        # Color3f arrays convert to (3, N); attributes are stored vertex by vertex, (N, 3).
        return np.array(L, dtype=np.float32).T.copy() if count else np.zeros((0, 3), np.float32)

    def _prepass(self) -> None:
        mi, dr = self.mi, self.dr
        for mat in self.materials:
            if not mat.is_mesh:
                continue
            mesh = mat.shape
            if self.effects.shading == "gouraud":
                idx = dr.arange(mi.UInt32, mesh.vertex_count())
                L = self._light_points(mat, mesh.vertex_position(idx), dr.normalize(mesh.vertex_normal(idx)))
                name = GOURAUD_ATTR
            else:
                idx = dr.arange(mi.UInt32, mesh.face_count())
                fi = mesh.face_indices(idx)
                c = (mesh.vertex_position(fi.x) + mesh.vertex_position(fi.y) + mesh.vertex_position(fi.z)) / 3.0
                n = mesh.face_normal(idx)
                n = dr.select(dr.squared_norm(n) > MIN_NORMAL_SQ, n, 0.0)  # degenerate face: never lit
                L = self._light_points(mat, c, n)
                name = FLAT_ATTR
            if mesh.has_attribute(name):
                mesh.remove_attribute(name)
            mesh.add_attribute(name, 3, L.reshape(-1).tolist())
            if name == GOURAUD_ATTR:
                mat.vertex_colours = mi.Float(L.reshape(-1))

    # --- NPR lines ----------------------------------------------------------------------------------
    def _line_overlay(self) -> np.ndarray:
        """(H, W) coverage of every mesh's silhouette, crease and border edges that the eye sees
        (:mod:`brdfkit.npr`); visibility by shadow-ray queries of this very Mitsuba scene."""
        from brdfkit.npr import LINE_VISIBILITY_EPS, feature_edges, line_coverage
        from brdfkit.scene.shapes import triangulate

        mi = self.mi
        cam = self.scene.camera
        perspective = cam.kind == "perspective"
        segments = []
        for shape in self.scene.shapes:
            if SHAPES[shape.kind].analytic:
                continue  # an analytic sphere has no edges
            mesh = triangulate(shape)
            view = {"eye": self.cam_origin} if perspective else {"view_dir": self.cam_forward}
            edges = feature_edges(mesh.vertices, mesh.faces, mesh.face_normals,
                                  crease_angle_deg=self.effects.crease_angle_deg, **view)
            segments.append(edges.all())
        segments = np.concatenate(segments, axis=0) if segments else np.zeros((0, 2, 3))
        reach = float(np.linalg.norm(np.ptp(segments.reshape(-1, 3), axis=0))) if len(segments) else 1.0

        def visible(points: np.ndarray) -> np.ndarray:
            if perspective:
                origin = np.broadcast_to(self.cam_origin, points.shape)
            else:  # from in front of the point, along the view direction
                origin = points - (reach + 1.0 + float(np.abs(points).max())) * self.cam_forward
            d = points - origin
            dist = np.linalg.norm(d, axis=1)
            ray = mi.Ray3f(mi.Point3f(origin.T.astype(np.float32)),
                           mi.Vector3f((d / dist[:, None]).T.astype(np.float32)))
            ray.maxt = mi.Float((dist * (1.0 - LINE_VISIBILITY_EPS)).astype(np.float32))
            blocked = self.mi_scene.ray_test(ray, mi.Bool(True))
            return ~np.array(blocked, dtype=bool).reshape(-1)

        return line_coverage(segments, lambda p: project(cam, p), visible, (int(cam.height), int(cam.width)))

    # --- the per-sample kernel ----------------------------------------------------------------------
    def sample(self, scene, sampler, ray, active, *, aovs: bool = True):
        """Radiance of one camera ray, its validity and the AOV channels (empty with ``aovs=False``)."""
        mi, dr = self.mi, self.dr
        fx = self.effects
        # Camera rays are coherent: say so, as Mitsuba's own integrators do for their first bounce.
        si = scene.ray_intersect(ray, mi.RayFlags.Minimal | mi.RayFlags.ShadingFrame, True, active)
        valid = active & si.is_valid()
        L = mi.Color3f(0.0)
        # What the path tracer adds at depth 0: a directly seen emitter, or the environment.
        if self.sees_emitters:
            L += si.emitter(scene).eval(si, valid)
        env = scene.environment()
        if env is not None and fx.ambient:
            L += dr.select(valid, 0.0, env.eval(si, active & ~valid))

        # Shading frame: Mitsuba's (interpolated normal), unless interpolation cancelled it.
        bad = ~(dr.squared_norm(si.sh_frame.n) > MIN_NORMAL_SQ)
        geo = mi.Frame3f(si.n)
        frame = mi.Frame3f(dr.select(bad, geo.s, si.sh_frame.s), dr.select(bad, geo.t, si.sh_frame.t),
                           dr.select(bad, geo.n, si.sh_frame.n))
        wi = dr.select(bad, geo.to_local(-ray.d), si.wi)
        affine = {}  # material index → Gouraud colour interpolated in screen space
        if fx.interpolation == "affine" and fx.shading != "flat":
            for mat in self.materials:
                if not mat.is_mesh:
                    continue
                hit = valid & (si.shape == mi.ShapePtr(mat.shape))
                b, fi = self._screen_barycentrics(mat.shape, si.prim_index, ray, hit)
                if fx.shading == "gouraud":
                    c = [dr.gather(mi.Color3f, mat.vertex_colours, i, hit) for i in (fi.x, fi.y, fi.z)]
                    affine[mat.index] = b[0] * c[0] + b[1] * c[1] + b[2] * c[2]
                    continue
                vn = [mat.shape.vertex_normal(i, hit) for i in (fi.x, fi.y, fi.z)]
                n = dr.normalize(b[0] * vn[0] + b[1] * vn[1] + b[2] * vn[2])
                ok = hit & (dr.squared_norm(n) > MIN_NORMAL_SQ)
                f = mi.Frame3f(n)
                frame = mi.Frame3f(dr.select(ok, f.s, frame.s), dr.select(ok, f.t, frame.t), dr.select(ok, f.n, frame.n))
                wi = dr.select(ok, f.to_local(-ray.d), wi)
        normal = frame.n

        per_pixel = [m for m in self.materials if not (m.is_mesh and fx.shading != "phong")]
        samples = None
        if per_pixel:
            lanes = valid
            if len(per_pixel) < len(self.materials):  # lanes on Gouraud/flat meshes need no light samples
                lanes = self._hits_any(si, per_pixel, valid)
            samples = self._light_samples(si, frame.n, self._draw_2d(sampler, valid), lanes)
        for mat in self.materials:
            hit = valid & (si.shape == mi.ShapePtr(mat.shape))
            if mat.is_mesh and fx.shading == "gouraud":
                colour = affine[mat.index] if mat.index in affine else mat.shape.eval_attribute_3(GOURAUD_ATTR, si, hit)
                L += dr.select(hit, colour, 0.0)
            elif mat.is_mesh and fx.shading == "flat":
                L += dr.select(hit, mat.shape.eval_attribute_3(FLAT_ATTR, si, hit), 0.0)
                normal = dr.select(hit, si.n, normal)
        if len(per_pixel) == 1:
            hit = valid & (si.shape == mi.ShapePtr(per_pixel[0].shape))
            L += dr.select(hit, self._shade(per_pixel[0], frame, wi, samples), 0.0)
        elif per_pixel:
            # One material per lane: an indirect call runs each lane's own kernel only, instead of
            # every material's on every lane.
            index, hit = mi.UInt32(0), mi.Bool(False)
            for k, mat in enumerate(per_pixel):
                here = si.shape == mi.ShapePtr(mat.shape)
                index, hit = dr.select(here, k, index), hit | here
            targets = [partial(self._shade_frame, mat) for mat in per_pixel]
            L += dr.switch(index, targets, frame.s, frame.t, frame.n, wi, samples, valid & hit)
        if not aovs:
            return L, active, []
        shape = mi.Float(0.0)
        for mat in self.materials:
            shape = dr.select(valid & (si.shape == mi.ShapePtr(mat.shape)), float(mat.index + 1), shape)
        channels = [dr.select(valid, 1.0, 0.0), dr.select(valid, normal.x, 0.0), dr.select(valid, normal.y, 0.0),
                    dr.select(valid, normal.z, 0.0), dr.select(valid, si.t, 0.0), shape, shape * shape]
        return L, active, channels

    # --- public ---------------------------------------------------------------------------------------
    def render(self, *, spp: int = 4, seed: int = 0, aovs: bool = True, progress: bool | None = None) -> LocalRender:
        """Render with ``spp`` samples per pixel (supersampling) and sampler ``seed``.

        ``aovs=False`` skips the mask/normal/depth channels (``None`` in the result): the film
        then holds RGB only, like Mitsuba's own integrators, which is what the benchmark times.
        A render of more samples than one wavefront holds (:data:`~brdfkit.render.moments.MAX_SAMPLES_PER_PASS`) runs in
        passes (pass k with seed ``seed·passes + k``, averaged by sample count); a smaller one is
        exactly ``mi.render(scene, spp, seed)``, the reference's pixel samples.
        """
        from brdfkit.progress import progress as progress_bar

        from .moments import MAX_SPP, pass_seeds, split_passes

        if isinstance(spp, bool) or not isinstance(spp, int) or not 1 <= spp <= MAX_SPP:
            raise UserError(f"spp: expected an integer in [1, {MAX_SPP}], got {quote(spp)}")
        passes = local_passes(spp, int(self.scene.camera.width) * int(self.scene.camera.height))
        t0 = time.perf_counter()
        total = None
        with progress_bar(total=passes, desc=f"local {self.scene.name}", unit="pass", enabled=progress) as bar:
            for n, pass_seed in zip(split_passes(spp, passes), pass_seeds(int(seed), passes) if passes > 1 else [seed]):
                img = self.mi.render(self.mi_scene, integrator=self._integrators[bool(aovs)], spp=n,
                                     seed=int(pass_seed))
                arr = np.array(img, dtype=np.float64 if passes > 1 else np.float32) * (n / spp if passes > 1 else 1)
                total = arr if total is None else total + arr
                bar.update(1)
        arr = total.astype(np.float32)
        if self.lines is not None:  # NPR lines: black, antialiased, over the radiance
            arr[..., :3] *= (1.0 - self.lines[..., None]).astype(np.float32)
        seconds = time.perf_counter() - t0
        if not aovs:
            return LocalRender(image=np.ascontiguousarray(arr[..., :3]), mask=None, normal=None, depth=None,
                               seconds=seconds)
        return LocalRender(image=np.ascontiguousarray(arr[..., :3]), mask=np.ascontiguousarray(arr[..., 3]),
                           normal=np.ascontiguousarray(arr[..., 4:7]), depth=np.ascontiguousarray(arr[..., 7]),
                           seconds=seconds, shape_moments=np.ascontiguousarray(arr[..., 8:10]))

    def integrator(self, *, aovs: bool = True):
        """The Mitsuba integrator object (for ``mi.render`` with this renderer's ``mi_scene``)."""
        return self._integrators[bool(aovs)]


def local_passes(spp: int, pixels: int) -> int:
    """Passes of a local render of ``spp`` samples on ``pixels`` pixels: as few as
    :data:`~brdfkit.render.moments.MAX_SAMPLES_PER_PASS` allows (pass k uses seed seed·passes + k)."""
    from .moments import passes_for

    return min(spp, passes_for(spp, pixels))


def render_local(scene: Scene, *, effects: Effects | None = None, spp: int = 4, seed: int = 0) -> LocalRender:
    """Render ``scene`` with local illumination (see :class:`LocalRenderer`)."""
    return LocalRenderer(scene, effects=effects).render(spp=spp, seed=seed)


def _unoccluded(scene, spawn, lit, dr):
    """``lit`` (a Dr.Jit Bool) with the lanes whose shadow ray ``spawn()`` hits something cleared.

    The ray is built and traced inside a symbolic conditional: Dr.Jit's LLVM backend then skips
    every SIMD packet in which no lane is lit (missed camera rays, surfaces facing away, outside a
    spot cone), whereas a masked ``ray_test`` alone still builds the rays and calls Embree for
    every packet.  Measured on built-in scene 3 (512², 4 spp): the two masked shadow rays cost
    ~16 ms of kernel time, ~10 ms this way; with every lane masked off they still cost ~12 ms.
    """
    return dr.if_stmt(args=(lit,), cond=lit,
                      true_fn=lambda m: m & ~scene.ray_test(spawn(), m),
                      false_fn=lambda m: m, mode="symbolic")


def _lookup(table, cos_v, mi, dr):
    """Linear interpolation in an RGB table over cosθv ∈ [0, 1] (see :func:`albedo_table`)."""
    k = dr.width(table) // 3
    x = dr.clip(cos_v, 0.0, 1.0) * (k - 1)
    i0 = mi.UInt32(dr.minimum(dr.floor(x), k - 2))
    t = x - mi.Float(i0)
    c0 = dr.gather(mi.Color3f, table, i0)
    c1 = dr.gather(mi.Color3f, table, i0 + 1)
    return c0 * (1.0 - t) + c1 * t


def _make_integrator(renderer: LocalRenderer, *, aovs: bool):
    """The renderer as a Mitsuba integrator.  It holds the renderer weakly: a cycle (renderer →
    integrator → renderer) would keep the renderer's ``mi.Scene`` alive until Python's cycle
    collector ran, and a collection that frees a scene's plugin BSDFs while Dr.Jit traces another
    render's calls over every registered BSDF crashes the process (seen: 1 run in 3 of the planner)."""
    return _integrator_class(renderer.mi)(renderer, aovs)


_INTEGRATOR_CLASSES: dict[str, type] = {}


def _integrator_class(mi) -> type:
    """One integrator class per Mitsuba variant (a class made per renderer would be a new type each time)."""
    import weakref

    variant = mi.variant()
    if variant not in _INTEGRATOR_CLASSES:
        class BrdfkitLocalIntegrator(mi.SamplingIntegrator):
            def __init__(self, renderer, aovs):
                mi.SamplingIntegrator.__init__(self, mi.Properties())
                self._renderer = weakref.ref(renderer)
                self._aovs = bool(aovs)

            def aov_names(self):
                return list(AOV_NAMES) if self._aovs else []

            def sample(self, scene, sampler, ray, medium=None, active=True):
                return self._renderer().sample(scene, sampler, ray, active, aovs=self._aovs)

            def to_string(self):
                r = self._renderer()
                return f"BrdfkitLocalIntegrator[{r.effects if r is not None else 'released'}]"

        _INTEGRATOR_CLASSES[variant] = BrdfkitLocalIntegrator
    return _INTEGRATOR_CLASSES[variant]
