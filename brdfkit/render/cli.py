"""``brdfkit render``: render a scene with the local renderer or with Mitsuba, to EXR or PNG.

Examples::

    brdfkit render cornell-box --renderer mitsuba --spp 256 -o cornell.exr
    brdfkit render my_scene.toml --renderer local --shading gouraud -o faceted.png
    brdfkit render classic-equation                # the lecture's I = ka·Ia + Σ Il·(...) (its [local] form)
    brdfkit render lowpoly --shading gouraud --interpolation affine --form classic
    brdfkit render sphere-point --renderer mitsuba --spp 1024 --reference   # use / refresh the store

An EXR output holds linear radiance (float32); a Mitsuba render's EXR also holds its per-pixel
variance of the mean as the layer ``variance`` of the same file (whole or absent together;
``brdfkit compare`` reads it).  A PNG output goes through the one display transform
(:func:`brdfkit.display.display_u8`).  Without ``-o`` the output is
``<scene name>-<renderer>.exr`` in the current folder, the name made safe for a file name.
Mitsuba renders full light transport (``--max-depth -1``, Mitsuba's own default) unless told
otherwise, and the command says which depth it rendered.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from brdfkit.cli import add_json, add_out, add_progress, print_json
from brdfkit.effects import INTERPOLATIONS, LIGHTING_FORMS, SHADING_MODES
from brdfkit.errors import UserError, quote
from brdfkit.params import check_choice, parse_int

RENDERERS = ("local", "mitsuba")
OUTPUT_SUFFIXES = (".exr", ".png")
#: Samples per pixel when --spp is not given: enough for a first look, quick on two cores.
DEFAULT_SPP = {"local": 4, "mitsuba": 64}
#: Mitsuba path length when --max-depth is not given: Mitsuba's own default, unbounded (full light
#: transport, what "a reference" means); 2 is direct light only, what the local renderer computes.
DEFAULT_MAX_DEPTH = -1


def configure(parser: argparse.ArgumentParser) -> None:
    from brdfkit.render.moments import MAX_SPP

    parser.add_argument("scene", metavar="SCENE", help="a scene file (.toml) or a built-in scene name "
                        "(see `brdfkit scenes`)")
    parser.add_argument("--renderer", default="local", help="local (default) or mitsuba")
    parser.add_argument("--spp", default=None, help=f"samples per pixel, at most {MAX_SPP} (default: local "
                        f"{DEFAULT_SPP['local']}, mitsuba {DEFAULT_SPP['mitsuba']})")
    parser.add_argument("--max-depth", default=None, help="Mitsuba path length: -1 = unbounded (default, full "
                        "light transport), 2 = direct light only; mitsuba only")
    parser.add_argument("--shading", default=None, help="flat, gouraud or phong (default: the scene's [local] "
                        "shading, else phong); local only")
    parser.add_argument("--form", default=None, help="lighting form: physical, classic (the lecture's ka·Ia and "
                        "attenuation 1/(a + b·d + c·d²)) or gooch (cool-to-warm NPR tone); default: the scene's "
                        "[local] form, else physical; local only")
    parser.add_argument("--interpolation", default=None, help="perspective (correct) or affine (screen space, "
                        "what a rasterizer without perspective correction does); default: the scene's, else "
                        "perspective; local only")
    lines = parser.add_mutually_exclusive_group()
    lines.add_argument("--lines", dest="lines", action="store_const", const=True, default=None,
                       help="draw silhouette, crease and border lines over meshes (NPR); local only")
    lines.add_argument("--no-lines", dest="lines", action="store_const", const=False,
                       help="no lines, whatever the scene's [local] table says")
    parser.add_argument("--seed", default="0", help="random seed (default 0)")
    add_out(parser, "output file, .exr (linear radiance; with Mitsuba also its variance) or .png (display); "
                    "default <scene>-<renderer>.exr in the current folder (with --reference: none, the "
                    "store holds the render)")
    parser.add_argument("--exposure", default=None, help="exposure in stops for a .png output (default 0)")
    parser.add_argument("--reference", action="store_true",
                        help="mitsuba only: take the render from the reference store if it is current, "
                             "else render it and store it there")
    parser.add_argument("--refresh", action="store_true", help="with --reference: render again even if current")
    parser.add_argument("--store", default=None, help="with --reference: the reference store folder (default: "
                        "the references shipped with brdfkit, and $BRDFKIT_REFERENCES or the user cache for any other)")
    parser.add_argument("--pixel-sampling", choices=("box", "centre"), default="box",
                        help="mitsuba: what each pixel estimates, box (default: the pixel's average) or centre (every "
                             "camera ray through the pixel centre, what a rasterizer samples; "
                             "docs/regression-testing.md)")
    parser.add_argument("--plan", action="store_true",
                        help="render what `brdfkit plan` chooses for the scene at --target: the reference's path "
                             "depth, spp and RGB or spectral transport, or the local renderer's switches (explicit "
                             "--spp/--max-depth still win)")
    parser.add_argument("--target", default=None, help="with --plan: the error budget, e.g. flip=0.02 (the planner's "
                        "default)")
    add_json(parser)
    add_progress(parser)


def _int_option(name: str, text, lo: int, hi: int | None = None, extra: tuple[int, ...] = ()) -> int:
    try:
        return parse_int(name, text, lo, hi, extra=extra)
    except ValueError as err:
        raise UserError(str(err)) from None


def _choice(name: str, text: str, allowed: tuple[str, ...]) -> str:
    try:
        return check_choice(name, text, allowed)
    except ValueError as err:
        raise UserError(str(err)) from None


def default_out(scene_name: str, renderer: str) -> Path:
    """The output a render writes without ``-o``: a safe file name in the current folder, never a path
    the scene's ``name`` could steer elsewhere (``../x``, ``/abs``, NUL, 300 characters)."""
    from brdfkit.io import safe_stem

    return Path(f"{safe_stem(scene_name)}-{renderer}.exr")


def _load_scene(name_or_path: str):
    from brdfkit.scene import load_scene

    try:
        return load_scene(name_or_path)
    except UserError:
        raise
    except ValueError as err:  # the loader's messages already name the file and key path
        raise UserError(str(err)) from None


def run(args: argparse.Namespace) -> int:
    from brdfkit.io import check_output_file
    from brdfkit.render.moments import MAX_SPP

    # Every option is checked before anything is rendered, so a long render never ends in a usage error.
    renderer = _choice("--renderer", args.renderer, RENDERERS)
    spp = _int_option("--spp", args.spp, 1, MAX_SPP) if args.spp is not None else DEFAULT_SPP[renderer]
    seed = _int_option("--seed", args.seed, 0, (1 << 32) - 1)
    local_changes = {}
    if renderer == "mitsuba":
        if args.shading is not None:
            raise UserError("--shading: applies to --renderer local only (Mitsuba shades with the "
                            "mesh's own normals)")
        for flag, value in (("--form", args.form), ("--interpolation", args.interpolation),
                            ("--lines" if args.lines else "--no-lines", args.lines)):
            if value is not None:
                raise UserError(f"{flag}: applies to --renderer local only (Mitsuba renders light transport)")
        max_depth = (_int_option("--max-depth", args.max_depth, 1, extra=(-1,))
                     if args.max_depth is not None else DEFAULT_MAX_DEPTH)
        if spp < 2:
            raise UserError(f"--spp: expected an integer ≥ 2 for --renderer mitsuba (the variance "
                            f"estimate needs two samples), got {spp}")
    else:
        if args.max_depth is not None:
            raise UserError("--max-depth: applies to --renderer mitsuba only (the local renderer "
                            "computes direct light)")
        for flag, on in (("--reference", args.reference), ("--refresh", args.refresh)):
            if on:
                raise UserError(f"{flag}: applies to --renderer mitsuba only")
        if args.shading is not None:
            local_changes["shading"] = _choice("--shading", args.shading, SHADING_MODES)
        if args.form is not None:
            local_changes["form"] = _choice("--form", args.form, LIGHTING_FORMS)
        if args.interpolation is not None:
            local_changes["interpolation"] = _choice("--interpolation", args.interpolation, INTERPOLATIONS)
        if args.lines is not None:
            local_changes["lines"] = args.lines
    if args.refresh and not args.reference:
        raise UserError("--refresh: only meaningful with --reference")
    exposure = 0.0
    if args.exposure is not None:
        try:
            exposure = float(args.exposure)
        except ValueError:
            raise UserError(f"--exposure: expected a number of stops, got {quote(args.exposure)}") from None

    if args.target is not None and not args.plan:
        raise UserError("--target: only meaningful with --plan")
    if args.plan:
        from brdfkit.plan.decide import DEFAULT_TARGET, parse_target

        target = parse_target(args.target) if args.target is not None else DEFAULT_TARGET
    scene = _load_scene(args.scene)
    out = None
    if not (args.reference and args.out is None):
        out = check_output_file(args.out if args.out is not None else default_out(scene.name, renderer),
                                name="-o/--out", suffixes=OUTPUT_SUFFIXES)
    if out is not None and out.suffix.lower() == ".png":
        from brdfkit.display import check_exposure

        exposure = check_exposure(exposure, name="--exposure")
    elif args.exposure is not None:
        raise UserError("--exposure: applies to a .png output only (an .exr holds linear radiance)")

    chosen = None
    if args.plan:
        from brdfkit.plan.decide import make_plan

        chosen = make_plan(scene, target=target)
        if renderer == "mitsuba":
            if args.spp is None:
                spp = chosen.reference["spp"]
            if args.max_depth is None:
                max_depth = chosen.reference["max_depth"]

    t0 = time.perf_counter()
    variance = None
    result = {"scene": scene.name, "renderer": renderer, "spp": spp, "seed": seed,
              "width": scene.camera.width, "height": scene.camera.height}
    if renderer == "mitsuba":
        from brdfkit.render import references

        result["max_depth"] = max_depth
        if args.reference:
            passes_done: list[int] = []
            ref = references.get_reference(scene, spp=spp, max_depth=max_depth, seed=seed,
                                           store=None if args.store is None else Path(args.store),
                                           refresh=args.refresh, progress=args.progress,
                                           on_pass=passes_done.append, effects=_reference_effects(scene, chosen),
                                           pixel_sampling=args.pixel_sampling)
            result["reference"] = str(ref.path)
            result["reference_status"] = "rendered" if passes_done else "reused"
        else:
            ref = references.render_reference(scene, spp=spp, max_depth=max_depth, seed=seed,
                                              progress=args.progress, effects=_reference_effects(scene, chosen),
                                              pixel_sampling=args.pixel_sampling)
        image, variance = ref.image, ref.variance
        result["spectral"] = bool(ref.meta["effects"].get("spectral"))
    else:
        if args.pixel_sampling != "box":
            raise UserError("--pixel-sampling centre: only for --renderer mitsuba (the local renderer samples "
                            "pixels as the path tracer's box filter does)")
        effects = local_effects(scene, local_changes, chosen=chosen)
        image = _render_local(scene, spp=spp, seed=seed, effects=effects, progress=args.progress)
        result.update(shading=effects.shading, form=effects.form, interpolation=effects.interpolation,
                      lines=effects.lines, gi_counterpart=effects.gi_counterpart)
    result["seconds"] = round(time.perf_counter() - t0, 3)
    _check_finite(image, variance, scene)
    result.update(radiance_summary(image))
    if out is not None:
        result["out"] = str(_write(out, image, variance, exposure, {"spp": spp, "pixel_sampling": args.pixel_sampling}))
    if args.json:
        print_json(result)
        return 0
    depth = ""
    if renderer == "mitsuba":
        depth = ", depth ∞ (full light transport)" if max_depth == -1 else f", depth {max_depth}" + (
            " (direct light only)" if max_depth == 2 else "")
        depth += ", spectral" if result["spectral"] else ""
    else:
        depth = f", {result['shading']} shading" + ("" if result["form"] == "physical" else f", {result['form']} form")
        depth += ", affine interpolation" if result["interpolation"] == "affine" else ""
        depth += ", lines" if result["lines"] else ""
        depth += "" if result["gi_counterpart"] else " (no GI counterpart)"
    if chosen is not None:
        depth += f", as planned for {chosen.target[0]} ≤ {chosen.target[1]:g}"
    if args.reference:
        how = "wrote" if result["reference_status"] == "rendered" else "reused current"
        print(f"{how} reference {result['reference']}")
    if out is not None:
        layers = " (radiance and variance)" if variance is not None and out.suffix.lower() == ".exr" else ""
        print(f"wrote {out}{layers} ({renderer}{depth}, {image.shape[1]}x{image.shape[0]}, {spp} spp, "
              f"{result['seconds']:.2f} s)")
    rgb = "(" + ", ".join(f"{x:.3f}" for x in result["radiance"]) + ")"
    print(f"every pixel: {rgb}" if result["uniform"] else f"mean radiance: {rgb} (linear RGB)")
    return 0


#: Pixels within this relative spread of each other count as one value (float32 rounding of a uniform image).
UNIFORM_RTOL = 1e-4


def radiance_summary(image) -> dict:
    """The image's mean linear RGB radiance, and whether every pixel has that value (a scene whose
    every pixel sees the same n, l and v, such as classic-equation: the printed value is its I)."""
    import numpy as np

    flat = np.asarray(image, dtype=np.float64).reshape(-1, 3)
    mean = flat.mean(axis=0)
    spread = np.abs(flat - mean).max(axis=0)
    uniform = bool(np.all(spread <= UNIFORM_RTOL * np.maximum(np.abs(mean), 1e-12)))
    return {"radiance": [float(x) for x in mean], "uniform": uniform}


def _reference_effects(scene, chosen):
    """The switches a Mitsuba render simulates: the plan's where one was made, else everything the
    scene gives — spectral transport where it gives spectra."""
    from brdfkit.effects import Effects

    if chosen is None:
        return Effects(spectral=scene.has_spectra())
    r = chosen.reference
    return Effects(spectral=r["spectral"], ambient=r["ambient"], specular=r["specular"])


def local_effects(scene, changes: dict, *, chosen=None):
    """The local renderer's switches for ``scene``: what the scene calls for (:mod:`brdfkit.plan`, e.g. no
    shadow rays for one convex object; or the planner's choice with ``--plan``), then the scene's
    ``[local]`` table, then the command line's ``changes`` (shading, form, interpolation, lines)."""
    from brdfkit.effects import Effects
    from brdfkit.plan import plan

    if chosen is not None:
        loc = {k: v for k, v in chosen.local.items() if k != "shading"}  # the planner's shading is its default
        return Effects(**{**loc, **scene.local_effects(), **changes})
    return plan(scene).local_effects(**changes)


def _render_local(scene, *, spp: int, seed: int, effects, progress=None):
    """The local renderer's image for ``scene`` (float32 (H, W, 3) linear radiance)."""
    from brdfkit.render.local import LocalRenderer

    return LocalRenderer(scene, effects=effects).render(spp=spp, seed=seed, progress=progress).image


def _check_finite(image, variance, scene) -> None:
    """A render whose radiance (or variance) overflowed float32 is refused with the lights to blame."""
    import numpy as np

    if np.all(np.isfinite(image)) and (variance is None or np.all(np.isfinite(variance))):
        return
    what = "radiance" if not np.all(np.isfinite(image)) else "variance"
    raise UserError(f"{scene.source or scene.name}: the render's {what} overflowed float32 (a light too "
                    "bright or too close to a surface); lower the lights' intensity or move them away")


def _write(out: Path, image, variance, exposure: float, attributes: dict | None = None) -> Path:
    from brdfkit.io import write_exr, write_exr_layers, write_png

    if out.suffix.lower() == ".png":  # a failed write is brdfkit.io's one line, naming the file
        from brdfkit.display import display_u8

        write_png(out, display_u8(image, exposure=exposure))
    elif variance is not None:
        # The spp its variance was estimated from travels in the header: a check reads it (brdfkit.testing).
        write_exr_layers(out, {"radiance": image, "variance": variance}, attributes=attributes)
    else:
        write_exr(out, image)
    return out
