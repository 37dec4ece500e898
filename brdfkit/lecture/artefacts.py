"""The shading artefacts the lecture names, rendered by the local renderer and measured (issue 12 §2).

Each function builds a small scene in Python, renders it with :class:`brdfkit.render.local.LocalRenderer`
(the same pixels as every other render: Mitsuba's camera rays, film and box filter), measures the
artefact on the image and returns an :class:`Artefact`: a figure, the measured numbers, the one
sentence that explains it, and the command that reproduces it.  :func:`render_artefacts` runs them all;
``brdfkit lecture artefacts -o DIR`` writes each figure as ``DIR/<name>.png`` and every number to
``DIR/artefacts.json``.

=====================  =====================================================================
``mach-bands``         luminance across Gouraud-shaded facets: the jump of its first derivative
                       at each edge, measured and by hand, against Phong shading's
``gouraud-highlights`` a highlight moving across one facet: Gouraud's peak and energy / Phong's
``affine-swim``        Gouraud colours interpolated in screen space (``interpolation = "affine"``)
                       while the camera moves: how much the colour of a fixed surface point swims
``orientation``        a quad rotated by 90°: its triangulation's diagonal moves, its shading changes
``t-junction``         a vertex on another quad's edge: the step in shading along that edge
``silhouettes``        an icosphere against the analytic sphere: the outline's error per subdivision
=====================  =====================================================================

Scenes use Lambert or Phong materials and point or directional lights, so every vertex colour the
measurements are checked against is a closed form (``tests/lecture/test_artefacts.py`` does that).
Meshes are written as OBJ files into a temporary folder (the scene format's ``mesh`` shape).
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from brdfkit.brdf import Lambert, Phong
from brdfkit.colour import REC709_LUMINANCE
from brdfkit.display import display
from brdfkit.effects import Effects
from brdfkit.scene.model import Camera, DirectionalLight, PointLight, Scene, Shape

#: Samples per pixel of the artefact renders: the measurements average whole rows or areas, so
#: pixel-integration noise stays far below the effects measured (each function states its own).
DEFAULT_SPP = 16
#: Facets of the cylinder strip of the Mach-band and highlight figures, over ±STRIP_HALF_ANGLE_DEG.
STRIP_FACETS = 6
STRIP_HALF_ANGLE_DEG = 60.0
#: Pixels left out at each end of a fit window (pixel footprints straddling an edge mix two facets).
EDGE_MARGIN_PX = 2
#: Width of the windows either side of an edge over which the one-sided derivatives are fitted (pixels):
#: a parabola per side, so the curvature of Phong shading's profile does not read as a jump.
SLOPE_WINDOW_PX = 24


@dataclass
class Artefact:
    """One artefact: its figure, what was measured, and the sentence that explains it."""

    name: str
    title: str
    explanation: str
    numbers: dict[str, Any]
    figure: Any  # a matplotlib Figure (Agg canvas)
    command: str = field(default="")

    def summary(self) -> dict[str, Any]:
        """Everything but the figure, JSON-ready."""
        return {"name": self.name, "title": self.title, "explanation": self.explanation,
                "numbers": _plain(self.numbers), "command": self.command}


def _plain(x):
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_plain(v) for v in list(x)]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


# --- shared pieces -------------------------------------------------------------------------------------


def luminance(img: np.ndarray) -> np.ndarray:
    """Rec.709 luminance of linear RGB (the display transform's primaries)."""
    return np.asarray(img, dtype=np.float64) @ np.asarray(REC709_LUMINANCE)


def _figure(width: float, height: float):
    # matplotlib is imported here, not at the top: `brdfkit --help` imports every command's module.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _show(ax, img: np.ndarray, title: str, *, extent=None) -> None:
    ax.imshow(display(img), interpolation="nearest", extent=extent)
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])


def _write_obj(folder: Path, name: str, vertices, faces, normals=None) -> str:
    """An OBJ file of a triangle mesh (vertex normals optional); its path."""
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in np.asarray(vertices, float)]
    if normals is not None:
        lines += [f"vn {x:.17g} {y:.17g} {z:.17g}" for x, y, z in np.asarray(normals, float)]
        lines += ["f " + " ".join(f"{i + 1}//{i + 1}" for i in f) for f in np.asarray(faces)]
    else:
        lines += ["f " + " ".join(str(i + 1) for i in f) for f in np.asarray(faces)]
    path = folder / f"{name}.obj"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _render(scene: Scene, *, spp: int, seed: int = 0, **effects):
    from brdfkit.render.service import Method, render

    return render(scene, Method.local(Effects(shadows=False, **effects)), spp=spp, seed=seed)


def _top_camera(width: int, height: int, scale: float = 1.0) -> Camera:
    """Orthographic, looking down −z: image x is world x, image y is −(world y)."""
    return Camera(kind="orthographic", origin=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0),
                  scale=scale, width=width, height=height)


def strip_mesh(facets: int = STRIP_FACETS, half_angle_deg: float = STRIP_HALF_ANGLE_DEG):
    """A cylinder of radius 1 about the y axis, |θ| ≤ half_angle, as ``facets`` flat quads with the
    cylinder's exact normals at the vertices: ``(vertices, faces, normals, θ_k, x_k)``."""
    theta = np.radians(np.linspace(-half_angle_deg, half_angle_deg, facets + 1))
    x, z = np.sin(theta), np.cos(theta)
    v = np.array([[x[k], y, z[k]] for k in range(facets + 1) for y in (-1.0, 1.0)])
    n = np.array([[x[k], 0.0, z[k]] for k in range(facets + 1) for _ in (0, 1)])
    f = []
    for k in range(facets):
        a, b, c, d = 2 * k, 2 * k + 2, 2 * k + 3, 2 * k + 1  # (x_k,−1) (x_k+1,−1) (x_k+1,1) (x_k,1)
        f += [(a, b, c), (a, c, d)]
    return v, np.array(f), n, theta, x


def _pixel_x(width: int, scale: float = 1.0) -> np.ndarray:
    """World x of each pixel column's centre under :func:`_top_camera`."""
    return -scale + (np.arange(width) + 0.5) * (2.0 * scale / width)


def _slope_at(x: np.ndarray, y: np.ndarray, at: float) -> float:
    """The derivative at ``at`` of the parabola fitted to (x, y) (one side of an edge)."""
    a, b, _ = np.polyfit(x - at, y, 2)
    return float(b)


# --- 1. Mach bands ------------------------------------------------------------------------------------------


def mach_bands(*, width: int = 480, height: int = 24, spp: int = DEFAULT_SPP,
               light_angle_deg: float = 20.0, albedo: float = 0.8) -> Artefact:
    """Luminance across a Gouraud-shaded cylinder strip: piecewise linear, with a jump of its first
    derivative at every edge; Phong shading's profile, for comparison, and the hand value of each jump.

    Lit by a directional light of irradiance π at ``light_angle_deg`` from +z in the x–z plane, a
    Lambert vertex reflects ρ·cos(θ_k − φ): Gouraud's slope on facet k is (c_{k+1} − c_k)/(x_{k+1} − x_k)
    exactly (the strip is seen orthographically, so screen and surface interpolation agree).
    """
    v, f, n, theta, xk = strip_mesh()
    phi = math.radians(light_angle_deg)
    light = DirectionalLight((-math.sin(phi), 0.0, -math.cos(phi)), (math.pi,) * 3)
    with tempfile.TemporaryDirectory() as tmp:
        mesh = Shape("mesh", Lambert(albedo), params={"filename": _write_obj(Path(tmp), "strip", v, f, n)})
        scene = Scene("mach-bands", _top_camera(width, height), [mesh], [light])
        imgs = {s: _render(scene, spp=spp, shading=s).image for s in ("gouraud", "phong")}
    px = _pixel_x(width)
    profile = {s: luminance(img).mean(axis=0) for s, img in imgs.items()}
    dx = px[1] - px[0]
    c = albedo * np.maximum(np.cos(theta - phi), 0.0)  # the vertex colours, by hand
    hand_slopes = np.diff(c) / np.diff(xk)
    edges = []
    for k in range(1, len(xk) - 1):
        left = (px > xk[k] - (SLOPE_WINDOW_PX + EDGE_MARGIN_PX) * dx) & (px < xk[k] - EDGE_MARGIN_PX * dx)
        right = (px > xk[k] + EDGE_MARGIN_PX * dx) & (px < xk[k] + (SLOPE_WINDOW_PX + EDGE_MARGIN_PX) * dx)
        row = {"x": float(xk[k]), "hand_gouraud": float(hand_slopes[k] - hand_slopes[k - 1])}
        for s in ("gouraud", "phong"):
            row[s] = (_slope_at(px[right], profile[s][right], xk[k])
                      - _slope_at(px[left], profile[s][left], xk[k]))
        edges.append(row)
    g = np.array([e["gouraud"] for e in edges])
    p = np.array([e["phong"] for e in edges])
    numbers = {"edges": edges, "max_abs_jump_gouraud": float(np.abs(g).max()),
               "max_abs_jump_phong": float(np.abs(p).max()),
               "gouraud_over_phong": float(np.abs(g).max() / max(np.abs(p).max(), 1e-12)),
               "units": "jump of d(luminance)/dx, radiance per unit of world x (the strip spans x = ±0.87)",
               "facets": STRIP_FACETS}

    fig = _figure(9.0, 5.2)
    axs = fig.subplots(3, 1, height_ratios=[1, 2.2, 1.6], sharex=True)
    strip = np.concatenate([imgs["gouraud"], imgs["phong"]], axis=0)
    axs[0].imshow(display(strip), interpolation="nearest", extent=(-1, 1, 0, 2), aspect="auto")
    for x in xk[1:-1]:
        axs[0].axvline(x, color="c", lw=0.5, ls=":")
    axs[0].set_yticks([0.5, 1.5], ["Phong", "Gouraud"])
    axs[0].set_title("a cylinder strip of 6 facets, lit from 20°: Gouraud (top) vs Phong (bottom) shading",
                     fontsize=9)
    interior = (px > xk[0] + 3 * dx) & (px < xk[-1] - 3 * dx)  # the strip's own outline is no kink
    for s, style in (("gouraud", "-"), ("phong", "--")):
        axs[1].plot(px[interior], profile[s][interior], style, label=f"{s.capitalize()} shading", lw=1.2)
        deriv = np.gradient(profile[s], dx)
        axs[2].plot(px[interior], deriv[interior], style, lw=1.0, label=s.capitalize())
    axs[2].set_xlim(xk[0] - 0.03, xk[-1] + 0.03)
    for e in edges:
        for ax in axs[1:]:
            ax.axvline(e["x"], color="0.6", lw=0.7, ls=":")
        axs[2].annotate(f"{e['gouraud']:+.2f}", (e["x"], 0.0), fontsize=7, xytext=(2, 2), textcoords="offset points")
    axs[1].set_ylabel("luminance")
    axs[1].legend(fontsize=8)
    axs[1].set_title("luminance across the strip; dotted: facet edges (where the first derivative jumps)",
                     fontsize=9)
    axs[2].set_ylabel("d(luminance)/dx")
    axs[2].set_xlabel("x (world units)")
    axs[2].set_title("its derivative: a step at every edge for Gouraud (numbers: the jump), smaller ones for Phong",
                     fontsize=9)
    explanation = (f"Gouraud shading interpolates colours linearly across each facet, so the luminance has a "
                   f"kink at every edge — its first derivative jumps by {np.abs(g).min():.2f} to {np.abs(g).max():.2f} "
                   f"per unit x here (Phong shading, whose interpolated normal only changes its rate: "
                   f"{np.abs(p).min():.3f} to {np.abs(p).max():.2f}, largest where the facets are most "
                   "foreshortened) — and the eye's lateral inhibition exaggerates each kink into a light or dark "
                   "band (Mach bands).")
    return Artefact("mach-bands", "Mach bands", explanation, numbers, fig,
                    "brdfkit lecture artefacts --only mach-bands")


# --- 2. Gouraud's missed and smeared highlights -----------------------------------------------------------


def gouraud_highlights(*, width: int = 480, height: int = 16, spp: int = DEFAULT_SPP, positions: int = 9,
                       exponent: float = 100.0) -> Artefact:
    """A highlight moving across one facet of the cylinder strip: peak and energy (sum of radiance over
    the image) of Gouraud shading against Phong shading, per light position.

    The view is +z (orthographic), so the highlight is centred where the normal bisects l and +z:
    θ_h = φ_l/2.  θ_h runs from the vertex at 0° to the next one (``positions`` steps), so the first
    and last positions put the highlight on a vertex, the middle one inside the facet.
    """
    v, f, n, theta, xk = strip_mesh()
    k0 = STRIP_FACETS // 2  # the vertex at θ = 0
    material = Phong(0.0, 1.0, exponent)  # the glossy lobe alone: every pixel is highlight
    rows, images = [], []
    with tempfile.TemporaryDirectory() as tmp:
        path = _write_obj(Path(tmp), "strip", v, f, n)
        for t in np.linspace(0.0, 1.0, positions):
            theta_h = theta[k0] + t * (theta[k0 + 1] - theta[k0])
            phi = 2.0 * theta_h
            scene = Scene("highlight", _top_camera(width, height), [Shape("mesh", material, params={"filename": path})],
                          [DirectionalLight((-math.sin(phi), 0.0, -math.cos(phi)), (1.0, 1.0, 1.0))])
            out = {s: luminance(_render(scene, spp=spp, shading=s).image) for s in ("gouraud", "phong")}
            prof = {s: img.mean(axis=0) for s, img in out.items()}
            rows.append({"position_in_facet": float(t), "highlight_normal_deg": float(math.degrees(theta_h)),
                         "peak_ratio": float(prof["gouraud"].max() / prof["phong"].max()),
                         "energy_ratio": float(out["gouraud"].sum() / out["phong"].sum())})
            images.append((t, prof))
    peaks = np.array([r["peak_ratio"] for r in rows])
    energy = np.array([r["energy_ratio"] for r in rows])
    numbers = {"positions": rows, "min_peak_ratio": float(peaks.min()), "max_energy_ratio": float(energy.max()),
               "min_energy_ratio": float(energy.min()), "exponent": exponent,
               "facet_width_deg": float(math.degrees(theta[k0 + 1] - theta[k0]))}

    fig = _figure(9.0, 5.0)
    axs = fig.subplots(2, 1, height_ratios=[1.4, 1])
    px = _pixel_x(width)
    for (t, prof), color in zip(images[:: max(1, positions // 4)], ("C0", "C1", "C2", "C3", "C4")):
        axs[0].plot(px, prof["phong"], "--", color=color, lw=1.0)
        axs[0].plot(px, prof["gouraud"], "-", color=color, lw=1.4, label=f"{t:.2f} of the facet")
    for x in xk:
        axs[0].axvline(x, color="0.7", lw=0.6, ls=":")
    axs[0].set_xlim(xk[k0 - 1], xk[k0 + 2])
    axs[0].set_ylabel("luminance")
    axs[0].set_xlabel("x (world units)")
    axs[0].set_title("highlight profile as the light moves across one facet: Gouraud (solid) vs Phong (dashed); "
                     "dotted: vertices", fontsize=9)
    axs[0].legend(fontsize=7, title="highlight centre at", title_fontsize=7)
    pos = [r["position_in_facet"] for r in rows]
    axs[1].plot(pos, peaks, "o-", label="peak, Gouraud / Phong")
    axs[1].plot(pos, energy, "s-", label="energy, Gouraud / Phong")
    axs[1].axhline(1.0, color="0.5", lw=0.7)
    axs[1].set_xlabel("highlight centre, as a fraction of the facet (0 and 1: on a vertex)")
    axs[1].set_yscale("log")
    axs[1].legend(fontsize=8)
    explanation = (f"Gouraud shading evaluates the highlight only at the vertices: centred inside a facet it is "
                   f"missed (peak {100 * peaks.min():.1f} % of Phong shading's, energy {100 * energy.min():.1f} %), "
                   f"centred on a vertex it is smeared over both neighbouring facets (energy "
                   f"{energy.max():.1f}× Phong's).")
    return Artefact("gouraud-highlights", "Gouraud's missed and smeared highlights", explanation, numbers, fig,
                    "brdfkit lecture artefacts --only gouraud-highlights")


# --- 3. Affine (screen-space) interpolation: colours swim ---------------------------------------------------

#: The floor quad of the swim figure (y = 0), its fan triangulation's diagonal A–C, and the points tracked.
FLOOR = np.array([[-2.0, 0.0, -2.0], [2.0, 0.0, -2.0], [2.0, 0.0, 2.0], [-2.0, 0.0, 2.0]])
#: All three lie in the triangle A–C–D lit by the light near D, well away from the diagonal A–C (where
#: Gouraud's colour has a kink that bilinear reading of the image would blur).
TRACKED = np.array([[-1.2, 0.0, 0.8], [-0.3, 0.0, 1.3], [-1.4, 0.0, -0.2]])


def _sample(img: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of ``img`` (H, W) at pixel coordinates ``xy`` (N, 2), pixel centres at +0.5."""
    h, w = img.shape[:2]
    x = np.clip(xy[:, 0] - 0.5, 0, w - 1.001)
    y = np.clip(xy[:, 1] - 0.5, 0, h - 1.001)
    i, j = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - i, y - j
    return ((1 - fx) * (1 - fy) * img[j, i] + fx * (1 - fy) * img[j, i + 1]
            + (1 - fx) * fy * img[j + 1, i] + fx * fy * img[j + 1, i + 1])


def affine_swim(*, width: int = 200, height: int = 150, spp: int = DEFAULT_SPP, frames: int = 13,
                sweep_deg: float = 40.0) -> Artefact:
    """Gouraud colours interpolated in screen space (affine) and on the surface (perspective-correct) while
    the camera circles a floor lit by a low point light near one corner.

    The floor is Lambert, so its vertex colours do not depend on the view: at a fixed point of the floor
    the perspective-correct colour is the same in every frame, and how much the affine one changes is
    the swim.  Each tracked point is projected into each frame (:func:`brdfkit.render.mitsuba_scene.project`)
    and the image read there by bilinear interpolation.
    """
    from brdfkit.render.mitsuba_scene import project

    faces = np.array([(0, 1, 2), (0, 2, 3)])
    normals = np.tile([0.0, 1.0, 0.0], (4, 1))
    light = PointLight((-1.6, 0.4, 1.6), (3.0, 2.6, 2.0))
    track = {"perspective": [], "affine": []}
    diff = []
    keep = {}
    angles = np.linspace(-sweep_deg, sweep_deg, frames)
    with tempfile.TemporaryDirectory() as tmp:
        floor = Shape("mesh", Lambert(0.8), params={"filename": _write_obj(Path(tmp), "floor", FLOOR, faces, normals)})
        for k, a in enumerate(np.radians(angles)):
            cam = Camera(origin=(4.5 * math.sin(a), 1.6, 4.5 * math.cos(a)), target=(0.0, 0.0, 0.0), fov_deg=55.0,
                         width=width, height=height)
            scene = Scene("swim", cam, [floor], [light])
            xy = project(cam, TRACKED)
            out = {}
            for mode in ("perspective", "affine"):
                r = _render(scene, spp=spp, shading="gouraud", interpolation=mode)
                out[mode] = r
                track[mode].append(_sample(luminance(r.image), xy))
            covered = out["perspective"].mask > 0.999
            lum_p, lum_a = luminance(out["perspective"].image), luminance(out["affine"].image)
            diff.append(float(np.abs(lum_a - lum_p)[covered].max() / lum_p[covered].max()))
            if k in (0, frames // 2, frames - 1):
                keep[k] = (out, xy, float(math.degrees(a)))
    tr = {m: np.array(v) for m, v in track.items()}  # (frames, points)
    swim = {m: (v.max(axis=0) - v.min(axis=0)) / v.mean(axis=0) for m, v in tr.items()}
    numbers = {"swim_affine": [float(s) for s in swim["affine"]],
               "swim_perspective": [float(s) for s in swim["perspective"]],
               "max_swim_affine": float(swim["affine"].max()), "max_swim_perspective": float(swim["perspective"].max()),
               "max_image_difference": float(max(diff)),
               "what": "swim = (max − min)/mean over the frames of the luminance at a fixed floor point; "
                       "image difference = max |affine − perspective| / max over covered pixels",
               "frames": frames, "camera_sweep_deg": [float(-sweep_deg), float(sweep_deg)]}

    fig = _figure(9.5, 7.0)
    gs = fig.add_gridspec(3, 3, height_ratios=[1, 1, 1.2])
    for col, k in enumerate(sorted(keep)):
        out, xy, deg = keep[k]
        for row, mode in enumerate(("perspective", "affine")):
            ax = fig.add_subplot(gs[row, col])
            _show(ax, out[mode].image, f"{mode}, camera at {deg:+.0f}°")
            for p in range(len(TRACKED)):
                ax.plot(xy[p, 0] - 0.5, xy[p, 1] - 0.5, "o", mfc="none", mec=f"C{p}", ms=6, mew=1.5)
    ax = fig.add_subplot(gs[2, :])
    for p in range(len(TRACKED)):
        ax.plot(angles, tr["perspective"][:, p], "-", color=f"C{p}", lw=1.2)
        ax.plot(angles, tr["affine"][:, p], "--", color=f"C{p}", lw=1.2)
    ax.set_xlabel("camera angle (degrees)")
    ax.set_ylabel("luminance at the point")
    ax.set_title("the three marked floor points: perspective-correct (solid) stays put, affine (dashed) swims",
                 fontsize=9)
    explanation = (f"Interpolating Gouraud colours linearly in screen space instead of on the surface makes them "
                   f"slide as the camera moves: the colour at a fixed floor point changes by up to "
                   f"{100 * swim['affine'].max():.0f} % over the sweep (perspective-correct: "
                   f"{100 * swim['perspective'].max():.1f} %, pixel sampling), and a frame differs by up to "
                   f"{100 * max(diff):.0f} % of its brightest pixel.")
    return Artefact("affine-swim", "Perspective and interpolation: colours swim", explanation, numbers, fig,
                    "brdfkit lecture artefacts --only affine-swim")


# --- 4. Orientation dependence --------------------------------------------------------------------------------

SQUARE = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])  # A B C D
SQUARE_LIGHTS = ((-0.9, -0.9, 0.35), (0.9, 0.9, 0.35))  # near A and near C
#: Their intensity (W/sr): A and C then reflect about 0.83, B and D about 0.01.
SQUARE_INTENSITY = 0.5


def lambert_vertex_colour(albedo: float, point, normal, lights) -> float:
    """ρ/π·Σ I·max(n·l, 0)/d² for point lights ``[(position, intensity), ...]`` (a grey Lambert vertex)."""
    total = 0.0
    for pos, intensity in lights:
        d = np.subtract(pos, point)
        dist = float(np.linalg.norm(d))
        total += intensity * max(float(np.dot(normal, d / dist)), 0.0) / dist**2
    return albedo / math.pi * total


def orientation(*, size: int = 160, spp: int = DEFAULT_SPP, albedo: float = 0.8) -> Artefact:
    """A square drawn as two triangles (diagonal A–C), then the same square rotated by 90° about its
    normal (the diagonal now B–D), under the same two point lights near A and C.  Phong shading (the
    control) is the same picture both times; Gouraud shading is not."""
    faces = np.array([(0, 1, 2), (0, 2, 3)])
    normals = np.tile([0.0, 0.0, 1.0], (4, 1))
    lights = [PointLight(p, (SQUARE_INTENSITY,) * 3) for p in SQUARE_LIGHTS]
    rot = np.array([[0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    imgs = {}
    with tempfile.TemporaryDirectory() as tmp:
        path = _write_obj(Path(tmp), "square", SQUARE, faces, normals)
        for label, m in (("0°", np.eye(4)), ("90°", rot)):
            scene = Scene("orientation", _top_camera(size, size, 1.05),
                          [Shape("mesh", Lambert(albedo), params={"filename": path}, to_world=m)], lights)
            for s in ("gouraud", "phong"):
                imgs[(s, label)] = luminance(_render(scene, spp=spp, shading=s).image)
    c = [lambert_vertex_colour(albedo, p, (0, 0, 1), [(q, SQUARE_INTENSITY) for q in SQUARE_LIGHTS]) for p in SQUARE]
    mid = size // 2
    centre = {k: float(v[mid - 1:mid + 1, mid - 1:mid + 1].mean()) for k, v in imgs.items()}
    inside = np.zeros((size, size), bool)
    edge = int(math.ceil(size * (1 - 1 / 1.05) / 2)) + 2
    inside[edge:-edge, edge:-edge] = True
    g = np.abs(imgs[("gouraud", "0°")] - imgs[("gouraud", "90°")])
    p = np.abs(imgs[("phong", "0°")] - imgs[("phong", "90°")])
    peak = imgs[("gouraud", "0°")][inside].max()
    numbers = {"vertex_colours_ABCD": c, "centre_gouraud_0deg": centre[("gouraud", "0°")],
               "centre_gouraud_90deg": centre[("gouraud", "90°")],
               "centre_by_hand_diagonal_AC": (c[0] + c[2]) / 2, "centre_by_hand_diagonal_BD": (c[1] + c[3]) / 2,
               "max_difference_gouraud": float(g[inside].max() / peak),
               "mean_difference_gouraud": float(g[inside].mean() / peak),
               "max_difference_phong": float(p[inside].max() / peak),
               "what": "differences are |0° − 90°| luminance over the square, relative to its brightest pixel"}

    fig = _figure(9.5, 3.4)
    axs = fig.subplots(1, 4)
    for ax, key in zip(axs, (("gouraud", "0°"), ("gouraud", "90°"), ("phong", "0°"))):
        img = imgs[key]
        ax.imshow(display(np.repeat(img[..., None], 3, axis=2)), interpolation="nearest")
        ax.set_title(f"{key[0].capitalize()}, rotated {key[1]}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    lo, hi = 0.08 * size, 0.92 * size
    corners = {"0°": {"A": (lo, hi), "B": (hi, hi), "C": (hi, lo), "D": (lo, lo)},      # image x right, y down
               "90°": {"A": (hi, hi), "B": (hi, lo), "C": (lo, lo), "D": (lo, hi)}}     # rotated +90° about z
    for ax, label in zip(axs[:2], ("0°", "90°")):  # the diagonal each triangulation uses, and the vertices
        (ax_, ay), (cx, cy) = corners[label]["A"], corners[label]["C"]
        ax.plot([ax_, cx], [ay, cy], "c:", lw=1)
        for name, (x, y) in corners[label].items():
            ax.text(x, y, name, color="c", fontsize=9, ha="center", va="center")
    im = axs[3].imshow(g / peak, cmap="magma", vmin=0)
    axs[3].set_title("|Gouraud 0° − 90°|", fontsize=9)
    axs[3].set_xticks([])
    axs[3].set_yticks([])
    fig.colorbar(im, ax=axs[3], shrink=0.8)
    explanation = (f"A quad is drawn as two triangles and the diagonal that splits it decides how its vertex "
                   f"colours blend: rotating it by 90° moves the diagonal and changes the Gouraud colour at its "
                   f"centre from {centre[('gouraud', '0°')]:.3f} to {centre[('gouraud', '90°')]:.3f} (by hand "
                   f"(c_A + c_C)/2 = {(c[0] + c[2]) / 2:.3f} and (c_B + c_D)/2 = {(c[1] + c[3]) / 2:.3f}), up to "
                   f"{100 * numbers['max_difference_gouraud']:.0f} % of the brightest pixel — Phong shading: "
                   f"{100 * numbers['max_difference_phong']:.1g} %.")
    return Artefact("orientation", "Orientation dependence", explanation, numbers, fig,
                    "brdfkit lecture artefacts --only orientation")


# --- 5. Shared vertices / T-junctions -------------------------------------------------------------------------

#: Three quads: one on the left, x ∈ [−1, 0], two on the right sharing vertex B = (0, 0), which lies on
#: the left quad's edge x = 0 without being one of its vertices.
T_VERTICES = np.array([[-1.0, -1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 1.0, 0.0],  # left quad
                       [1.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 0.0]])    # B = index 6
T_FACES = np.array([(0, 1, 2), (0, 2, 3),            # left: corners only
                    (1, 4, 5), (1, 5, 6),            # bottom right
                    (6, 5, 7), (6, 7, 2)])           # top right
T_LIGHT = (0.0, 0.0, 0.5)  # right above B


def t_junction(*, size: int = 160, spp: int = DEFAULT_SPP, albedo: float = 0.8) -> Artefact:
    """The lecture's shared-vertex figure: the shading just left and just right of the edge x = 0, along
    it.  A point light right above B makes B far brighter than the left quad's corners on that edge.
    Each side's value at the edge is extrapolated from its two nearest columns; the step at B is
    averaged over the four rows nearest B."""
    normals = np.tile([0.0, 0.0, 1.0], (len(T_VERTICES), 1))
    light = PointLight(T_LIGHT, (1.0, 1.0, 1.0))
    imgs = {}
    with tempfile.TemporaryDirectory() as tmp:
        path = _write_obj(Path(tmp), "tjunction", T_VERTICES, T_FACES, normals)
        scene = Scene("t-junction", _top_camera(size, size, 1.0),
                      [Shape("mesh", Lambert(albedo), params={"filename": path})], [light])
        for s in ("gouraud", "phong"):
            imgs[s] = luminance(_render(scene, spp=spp, shading=s).image)
    half = size // 2  # x = 0 is the boundary between columns half − 1 and half
    y = -(-1.0 + (np.arange(size) + 0.5) * (2.0 / size))  # world y of each row (image y points down)

    def sides(img):
        """The shading extrapolated to the edge from each side (two columns each, linearly)."""
        left = 1.5 * img[:, half - 1] - 0.5 * img[:, half - 2]
        right = 1.5 * img[:, half] - 0.5 * img[:, half + 1]
        return left, right

    cv = {tuple(p[:2]): lambert_vertex_colour(albedo, p, (0, 0, 1), [(T_LIGHT, 1.0)]) for p in T_VERTICES}
    hand_left, hand_right = (cv[(0.0, -1.0)] + cv[(0.0, 1.0)]) / 2, cv[(0.0, 0.0)]
    out = {}
    near_b = slice(half - 2, half + 2)  # the four rows nearest B (y = ±0.5, ±1.5 pixels)
    for s, img in imgs.items():
        left, right = sides(img)
        lb, rb = float(left[near_b].mean()), float(right[near_b].mean())
        out[s] = {"left_at_B": lb, "right_at_B": rb, "step_at_B": rb - lb,
                  "relative_step": abs(rb - lb) / max(abs(rb), 1e-12),
                  "max_step_along_edge": float(np.abs(right - left).max())}
    numbers = {"gouraud": out["gouraud"], "phong": out["phong"], "by_hand_left_at_B": hand_left,
               "by_hand_right_at_B": hand_right, "by_hand_step": hand_right - hand_left}

    fig = _figure(9.0, 3.6)
    axs = fig.subplots(1, 3, width_ratios=[1, 1, 1.4])
    for ax, s in zip(axs, ("gouraud", "phong")):
        ax.imshow(display(np.repeat(imgs[s][..., None], 3, axis=2)), interpolation="nearest",
                  extent=(-1, 1, -1, 1))
        ax.plot([0, 1, 0], [0, 0, 0], "c:", lw=0.8)
        ax.plot([0], [0], "co", mfc="none", ms=7)
        ax.set_title(f"{s.capitalize()} shading (B circled)", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    for s, style, colours in (("gouraud", "-", ("C0", "C3")), ("phong", "--", ("C2", "C1"))):
        left, right = sides(imgs[s])
        axs[2].plot(y, left, style, color=colours[0], label=f"{s.capitalize()}, left of the edge")
        axs[2].plot(y, right, style, color=colours[1], label=f"{s.capitalize()}, right of the edge")
    axs[2].set_xlabel("y along the edge x = 0 (B at y = 0)")
    axs[2].set_ylabel("luminance")
    axs[2].legend(fontsize=7)
    g = out["gouraud"]
    explanation = (f"Vertex B lies on the left quad's edge without being one of its vertices, so that quad "
                   f"interpolates past B between its own corners ({g['left_at_B']:.3f}) while the right quads "
                   f"use B's own colour ({g['right_at_B']:.3f}): Gouraud shading jumps by "
                   f"{100 * g['relative_step']:.0f} % along the T-junction (by hand {hand_left:.3f} against "
                   f"{hand_right:.3f}; Phong shading: {100 * out['phong']['relative_step']:.2g} %).")
    return Artefact("t-junction", "Shared vertices: T-junctions", explanation, numbers, fig,
                    "brdfkit lecture artefacts --only t-junction")


# --- 6. Polygonal silhouettes ---------------------------------------------------------------------------------


def silhouettes(*, size: int = 256, spp: int = DEFAULT_SPP, levels: tuple[int, ...] = (0, 1, 2, 3, 4, 5),
                scale: float = 1.1) -> Artefact:
    """The outline of an icosphere of radius 1 against the analytic sphere's, per subdivision level.

    Both are rendered with the same camera rays (same seed), so the difference of their coverage masks
    counts exactly the pixel samples that fall between the two outlines.  The icosphere lies inside the
    sphere, so that area divided by the circle's perimeter is the outline's mean radial error (pixels);
    its largest possible value is the sagitta of the longest edge, 1 − min |edge midpoint|, by geometry.
    """
    from brdfkit.npr import mesh_edges
    from brdfkit.scene.meshes import icosphere

    cam = _top_camera(size, size, scale)
    light = [DirectionalLight((0.0, 0.0, -1.0), (1.0, 1.0, 1.0))]
    sphere = _render(Scene("sphere", cam, [Shape("sphere", Lambert(0.8))], light), spp=spp, seed=5)
    r_px = size / (2.0 * scale)
    perimeter = 2.0 * math.pi * r_px
    rows, masks = [], {}
    for s in levels:
        mesh = _render(Scene("ico", cam, [Shape("icosphere", Lambert(0.8), params={"subdivisions": s})], light),
                       spp=spp, seed=5, shading="phong")
        deficit = float((sphere.mask - mesh.mask).sum())
        v, f, _ = icosphere(s)
        ends = mesh_edges(v, f)[0]
        sagitta = 1.0 - float(np.linalg.norm(v[ends].mean(axis=1), axis=1).min())
        rows.append({"subdivisions": s, "faces": int(len(f)), "area_deficit_px": deficit,
                     "mean_radial_error_px": deficit / perimeter, "mean_radial_error": deficit / perimeter / r_px,
                     "max_radial_error_bound": sagitta, "max_radial_error_bound_px": sagitta * r_px})
        masks[s] = sphere.mask - mesh.mask
    err = np.array([r["mean_radial_error_px"] for r in rows])
    numbers = {"levels": rows, "radius_px": r_px,
               "ratio_per_level": [float(a / b) for a, b in zip(err[:-1], err[1:]) if b > 0]}

    fig = _figure(9.5, 3.8)
    axs = fig.subplots(1, 4, width_ratios=[1, 1, 1, 1.6])
    for ax, s in zip(axs[:3], levels[:3]):
        ax.imshow(masks[s], cmap="magma", vmin=0, vmax=1, interpolation="nearest")
        ax.set_title(f"sphere − icosphere({s}), {rows[levels.index(s)]['faces']} faces", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    faces = [r["faces"] for r in rows]
    axs[3].loglog(faces, err, "o-", label="measured mean radial error")
    axs[3].loglog(faces, [r["max_radial_error_bound_px"] for r in rows], "s--", label="bound: sagitta of the longest edge")
    axs[3].axhline(1.0, color="0.6", lw=0.7, ls=":")
    axs[3].set_xlabel("faces")
    axs[3].set_ylabel("pixels (radius = %.0f px)" % r_px)
    axs[3].legend(fontsize=7)
    explanation = (f"Interpolated normals hide the facets inside a mesh but not its outline: the icosphere's "
                   f"silhouette stays a polygon, {rows[0]['mean_radial_error_px']:.1f} px inside the true circle "
                   f"on average with 20 faces and {rows[-1]['mean_radial_error_px']:.3f} px with "
                   f"{rows[-1]['faces']}, falling about 4× per subdivision (the square of the edge length).")
    return Artefact("silhouettes", "Polygonal silhouettes", explanation, numbers, fig,
                    "brdfkit lecture artefacts --only silhouettes")


#: Every artefact, by name, in the lecture's order.
ARTEFACTS: dict[str, Callable[..., Artefact]] = {
    "mach-bands": mach_bands,
    "gouraud-highlights": gouraud_highlights,
    "affine-swim": affine_swim,
    "orientation": orientation,
    "t-junction": t_junction,
    "silhouettes": silhouettes,
}


def render_artefacts(names=None, **options) -> list[Artefact]:
    """The artefacts named (default: all, in the lecture's order), each rendered and measured.
    ``options`` (e.g. ``spp``) go to every function that takes them."""
    import inspect

    from brdfkit.errors import UserError, did_you_mean, quote

    names = list(ARTEFACTS) if names is None else list(names)
    for n in names:
        if n not in ARTEFACTS:
            raise UserError(f"{quote(n)}: no such artefact; expected one of {', '.join(ARTEFACTS)}{did_you_mean(n, ARTEFACTS)}")
    out = []
    for n in names:
        fn = ARTEFACTS[n]
        accepted = inspect.signature(fn).parameters
        out.append(fn(**{k: v for k, v in options.items() if k in accepted}))
    return out


__all__ = ["Artefact", "ARTEFACTS", "render_artefacts", "mach_bands", "gouraud_highlights", "affine_swim", "orientation",
           "t_junction", "silhouettes", "strip_mesh", "lambert_vertex_colour", "luminance"]
