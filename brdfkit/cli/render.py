"""``brdfkit render``: render a scene with the local renderer or with Mitsuba, to EXR or PNG.

Examples::

    brdfkit render cornell-box --renderer mitsuba --spp 256 -o cornell.exr
    brdfkit render my_scene.toml --renderer local --shading gouraud -o faceted.png
    brdfkit render classic-equation                # the lecture's I = ka·Ia + Σ Il·(...) (its [local] form)
    brdfkit render lowpoly --shading gouraud --interpolation affine --form classic
    brdfkit render sphere-point --renderer mitsuba --spp 1024 --reference   # use / refresh the store
    brdfkit render cornell-box --target flip=0.02 --verify   # the cheapest configuration for that error

An EXR output is brdfkit's one render layout (:func:`brdfkit.io.write_render`): linear radiance
(float32), its per-pixel variance of the mean as the layer ``variance`` of the same file (whole or
absent together; a Mitsuba render always, a local one from 2 spp), and spp, seed, renderer, variant,
spectral or RGB transport and pixel sampling in its header (``brdfkit compare`` reads them).
``--spectral`` / ``--rgb`` choose Mitsuba's transport; by default the scene's own choice, spectral
where it gives spectra.  A PNG output goes through the one display transform
(:func:`brdfkit.display.display_u8`).  Without ``-o`` the output is
``<scene name>-<renderer>.exr`` in the current folder, the name made safe for a file name.
Mitsuba renders full light transport (``--max-depth -1``, Mitsuba's own default) unless told
otherwise, and the command says which depth it rendered.

``--target METRIC=VALUE`` (without ``--renderer`` or ``--plan``) renders the cheapest configuration the
planner finds to meet that error against full light transport (:mod:`brdfkit.plan.decide`:
``ScenePlan.choice``): the local renderer where its measured gap to full transport fits the target and
it is cheaper, else the planned reference (path depth, spp from the measured noise model, RGB or
spectral).  It prints the configuration and its predicted error; ``--verify`` also measures it: against
the committed suite reference where one is stored for the scene (a built-in scene), else against a
reference rendered here at :func:`verify_spp` samples (it says which), and the render's own noise
(the metric against a second seed, over √2) next to the predicted noise.  With ``--plan`` or
``--renderer``, ``--target`` is the budget of the planned configuration of that renderer, as before.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from brdfkit.cli import add_json, add_out, add_progress, print_json
from brdfkit.effects import INTERPOLATIONS, LIGHTING_FORMS, SHADING_MODES
from brdfkit.errors import UserError, quote
from brdfkit.io import RenderHeader
from brdfkit.params import check_choice, parse_int
from brdfkit.render.service import RENDERERS

OUTPUT_SUFFIXES = (".exr", ".png")
#: Samples per pixel when --spp is not given: enough for a first look, quick on two cores.
DEFAULT_SPP = {"local": 4, "mitsuba": 64}
#: Mitsuba path length when --max-depth is not given: Mitsuba's own default, unbounded (full light
#: transport, what "a reference" means); 2 is direct light only, what the local renderer computes.
DEFAULT_MAX_DEPTH = -1
#: --verify without a committed reference: the truth has this many times the chosen spp, at least
#: VERIFY_MIN_SPP (its own noise is then well below the render's: the noise model says how far).
VERIFY_SPP_FACTOR = 16
VERIFY_MIN_SPP = 1024
#: ... and at most this many (a truth rendered here must stay a matter of minutes).
VERIFY_MAX_SPP = 16384
#: Seed of --verify's truth where it is rendered here (the render's own seed and the next are the pair
#: its noise is measured from).
VERIFY_SEED = 1000


def configure(parser: argparse.ArgumentParser) -> None:
    from brdfkit.render.moments import MAX_SPP

    parser.add_argument("scene", metavar="SCENE", help="a scene file (.toml) or a built-in scene name "
                        "(see `brdfkit scenes`)")
    parser.add_argument("--renderer", default=None, help="local (default) or mitsuba; with --target alone: "
                        "the planner's choice")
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
    transport = parser.add_mutually_exclusive_group()
    transport.add_argument("--spectral", dest="spectral", action="store_const", const=True, default=None,
                           help="mitsuba: transport light per wavelength (default: the scene's choice, spectral "
                                "where it gives spectra)")
    transport.add_argument("--rgb", dest="spectral", action="store_const", const=False,
                           help="mitsuba: transport light in RGB, also for a scene that gives spectra (the local "
                                "renderer always does)")
    parser.add_argument("--seed", default="0", help="random seed (default 0)")
    add_out(parser, "output file, .exr (linear radiance and, from 2 spp, its variance layer) or .png (display); "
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
    parser.add_argument("--target", default=None, help="the error budget, e.g. flip=0.02: alone, render the cheapest "
                        "configuration the planner finds to meet it (local or reference) and print its predicted "
                        "error; with --plan or --renderer, the budget of that renderer's planned configuration "
                        "(default with --plan: the planner's, flip=0.02)")
    parser.add_argument("--verify", action="store_true", help="with --target: also measure the error, against the "
                        "committed suite reference where one exists (a built-in scene), else a reference rendered "
                        "at high spp, and the render's noise against a second seed")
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
    from brdfkit.render.moments import MAX_SPP, SEED_LIMIT

    # Every option is checked before anything is rendered, so a long render never ends in a usage error.
    auto = args.target is not None and not args.plan and args.renderer is None
    if args.verify and args.target is None:
        raise UserError("--verify: only meaningful with --target (the error it measures is the target's)")
    if args.verify and not auto:
        raise UserError("--verify: measures the configuration --target alone chooses; with --renderer or --plan the "
                        "configuration is yours: leave --verify out, or --renderer/--plan out")
    if auto:
        _check_auto(args)
    elif args.target is not None:
        args.plan = True  # --renderer R --target T: R's planned configuration, as with --plan
    renderer = _choice("--renderer", args.renderer if args.renderer is not None else "local", RENDERERS)
    spp = _int_option("--spp", args.spp, 1, MAX_SPP) if args.spp is not None else DEFAULT_SPP[renderer]
    seed = _int_option("--seed", args.seed, 0, SEED_LIMIT - 1)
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
        if args.spectral:
            raise UserError("--spectral: applies to --renderer mitsuba only (the local renderer transports "
                            "light in RGB; its spectral gap to the reference is part of what it is measured on)")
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

    if args.plan or auto:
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
    if args.plan or auto:
        from brdfkit.plan.decide import make_plan

        chosen = make_plan(scene, target=target)
        if auto:
            choice = chosen.choice
            renderer, spp = choice["renderer"], int(choice["settings"]["spp"])
            max_depth = int(choice["settings"].get("max_depth", DEFAULT_MAX_DEPTH))
            if args.out is None:  # the default name says the renderer, known only now
                out = check_output_file(default_out(scene.name, renderer), name="-o/--out", suffixes=OUTPUT_SUFFIXES)
        elif renderer == "mitsuba":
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
                                           on_pass=passes_done.append,
                                           effects=_reference_effects(scene, chosen, args.spectral),
                                           pixel_sampling=args.pixel_sampling)
            result["reference"] = str(ref.path)
            result["reference_status"] = "rendered" if passes_done else "reused"
        else:
            ref = references.render_reference(scene, spp=spp, max_depth=max_depth, seed=seed,
                                              progress=args.progress,
                                              effects=_reference_effects(scene, chosen, args.spectral),
                                              pixel_sampling=args.pixel_sampling)
        image, variance, passes = ref.image, ref.variance, int(ref.meta.get("passes", 1))
        result["spectral"] = bool(ref.meta["effects"].get("spectral"))
        header = RenderHeader.from_meta(ref.meta)
    else:
        if args.pixel_sampling != "box":
            raise UserError("--pixel-sampling centre: only for --renderer mitsuba (the local renderer samples "
                            "pixels as the path tracer's box filter does)")
        from brdfkit.render.service import Method, render

        effects = local_effects(scene, local_changes, chosen=chosen)
        # A render of >= 2 spp carries the variance of its pixel mean (the moment estimator).
        rendered = render(scene, Method.local(effects, aovs=False), spp=spp, seed=seed, progress=args.progress)
        image, variance, passes = rendered.image, rendered.variance, rendered.passes
        header = RenderHeader(spp=spp, seed=seed, renderer="local", variant=rendered.meta["variant"], spectral=False,
                              pixel_sampling="box", scene=scene.name)
        result.update(shading=effects.shading, form=effects.form, interpolation=effects.interpolation,
                      lines=effects.lines, gi_counterpart=effects.gi_counterpart)
    result["seconds"] = round(time.perf_counter() - t0, 3)
    _check_finite(image, variance, scene)
    result.update(radiance_summary(image))
    if auto:
        result["target"] = {k: chosen.choice[k] for k in ("metric", "target", "renderer", "settings", "predicted",
                                                          "bound", "predicted_noise", "seconds", "why", "alternative")}
        spectral_noise = chosen.reference["spectral"] if renderer == "mitsuba" else scene.has_spectra()
        result["target"]["noise_model"] = chosen.noise["spectral" if spectral_noise else "rgb"]
        if args.verify:
            result["verify"] = verify(scene, chosen, image, renderer=renderer, spp=spp, seed=seed, passes=passes,
                                      max_depth=max_depth if renderer == "mitsuba" else None,
                                      effects=effects if renderer == "local" else None)
    if out is not None:
        result["out"] = str(_write(out, image, variance, exposure, header))
    if args.json:
        print_json(result)
        return 0
    depth = ""
    if renderer == "mitsuba":
        depth = ", depth ∞ (full light transport)" if max_depth == -1 else f", depth {max_depth}" + (
            " (direct light only)" if max_depth == 2 else "")
        depth += ", spectral" if result["spectral"] else (", RGB" if scene.has_spectra() else "")
    else:
        depth = f", {result['shading']} shading" + ("" if result["form"] == "physical" else f", {result['form']} form")
        depth += ", affine interpolation" if result["interpolation"] == "affine" else ""
        depth += ", lines" if result["lines"] else ""
        depth += "" if result["gi_counterpart"] else " (no GI counterpart)"
    if chosen is not None:
        # what the plan chose: everything with --target alone; with --renderer, its effects (and for Mitsuba the
        # depth and spp) unless an option fixed them
        fixed = [flag for flag, v in (("--spp", args.spp), ("--max-depth", args.max_depth)) if v is not None]
        depth += f", as planned for {chosen.target[0]} ≤ {chosen.target[1]:g}"
        depth += f" (but {' and '.join(fixed)} as given)" if fixed and not auto else ""
        depth += " (spp: the default; the plan chooses spp for a Mitsuba render)" if (
            not auto and renderer == "local" and args.spp is None) else ""
    if args.reference:
        how = "wrote" if result["reference_status"] == "rendered" else "reused current"
        print(f"{how} reference {result['reference']}")
    if out is not None:
        layers = " (radiance and variance)" if variance is not None and out.suffix.lower() == ".exr" else ""
        print(f"wrote {out}{layers} ({renderer}{depth}, {image.shape[1]}x{image.shape[0]}, {spp} spp, "
              f"{result['seconds']:.2f} s)")
    rgb = "(" + ", ".join(f"{x:.3f}" for x in result["radiance"]) + ")"
    print(f"every pixel: {rgb}" if result["uniform"] else f"mean radiance: {rgb} (linear RGB)")
    if auto:
        _print_target(result)
    return 0


def _check_auto(args) -> None:
    """--target alone lets the planner choose the configuration: options that fix part of it are refused."""
    fixed = (("--spp", args.spp), ("--max-depth", args.max_depth), ("--shading", args.shading),
             ("--form", args.form), ("--interpolation", args.interpolation),
             ("--lines" if args.lines else "--no-lines", args.lines),
             ("--spectral" if args.spectral else "--rgb", args.spectral),
             ("--reference", args.reference or None), ("--refresh", args.refresh or None),
             ("--pixel-sampling", None if args.pixel_sampling == "box" else args.pixel_sampling))
    for flag, value in fixed:
        if value is not None:
            raise UserError(f"{flag}: --target alone lets the planner choose the configuration; to fix it, give "
                            "--renderer local|mitsuba (its planned configuration at --target) or leave --target out")


def verify_spp(spp: int) -> int:
    """Samples of --verify's truth where no committed reference exists: VERIFY_SPP_FACTOR × the chosen spp,
    at least VERIFY_MIN_SPP, at most VERIFY_MAX_SPP (and the render service's limit)."""
    from brdfkit.render.moments import MAX_SPP

    return min(max(VERIFY_SPP_FACTOR * spp, VERIFY_MIN_SPP), VERIFY_MAX_SPP, MAX_SPP)


def verify(scene, chosen, image, *, renderer: str, spp: int, seed: int, passes: int, max_depth, effects) -> dict:
    """The measured error of a --target render: against the committed suite reference of the scene where
    one is stored, else against a full-transport reference rendered here; and its noise (the metric
    against the same configuration at the next seed, over √2) beside the predicted noise.

    The truth's samples must be independent of the render's: a suite reference whose pass seeds
    (:func:`brdfkit.render.moments.pass_seeds`) overlap the render's shares samples with it (common random
    numbers: its noise would cancel), so the other suite seed is taken, or the error is measured on the
    second render (the next seed); failing both, a truth is rendered here at a seed beyond both renders'."""

    from brdfkit.effects import Effects
    from brdfkit.plan import predict as P
    from brdfkit.render import references
    from brdfkit.render.moments import SEED_LIMIT, check_settings, pass_seeds
    from brdfkit.render.service import Method, render

    metric = chosen.target[0]
    ctx = P.context(scene)  # the planner's covered pixels and exposure: its metrics, measured alike
    other_seed = (seed + 1) % SEED_LIMIT
    if renderer == "mitsuba":
        r = chosen.reference
        method = Method.mitsuba(max_depth=max_depth, spectral=r["spectral"], aovs=False,
                                effects=Effects(ambient=r["ambient"], specular=r["specular"]))
    else:
        method = Method.local(effects, aovs=False)
    second = render(scene, method, spp=spp, seed=other_seed)
    noise = P.render_noise(image, second.image, ctx.mask, ctx.exposure)[metric]
    # The error is measured on the first of the two renders (seed, then the next) that has a suite
    # reference with samples independent of its own.
    sides = [(seed, image, set(pass_seeds(seed, passes))),
             (other_seed, second.image, set(pass_seeds(other_seed, second.passes)))]
    ref = measured_side = None
    for side in sides:
        for suite_seed in references.SUITE_SEEDS:
            settings = references.suite_settings(scene, suite_seed)
            found = references.find_reference(scene, **settings)
            if found is not None and side[2].isdisjoint(references.reference_pass_seeds(found.meta)):
                ref, measured_side = found, side
                break
        if ref is not None:
            break
    if ref is not None:
        shipped = references.package_store()
        committed = shipped is not None and Path(ref.path).resolve().is_relative_to(Path(shipped).resolve())
        truth = {"kind": ("committed" if committed else "stored") + " suite reference", "path": str(ref.path),
                 "spp": int(ref.meta["spp"]), "seed": settings["seed"],
                 "convergence": references.convergence_line(ref.meta)}
    else:
        measured_side = sides[0]
        truth_spp = verify_spp(spp)
        _, _, q = check_settings(truth_spp, 0, None, scene.camera.width * scene.camera.height)
        used = sides[0][2] | sides[1][2]
        truth_seed = max(VERIFY_SEED, max(used) // q + 1)  # its pass seeds start beyond the renders'
        ref = references.render_reference(scene, spp=truth_spp, max_depth=-1, seed=truth_seed, progress=False,
                                          effects=Effects(spectral=scene.has_spectra()))
        truth = {"kind": "reference rendered here", "path": None, "spp": truth_spp, "seed": truth_seed}
    truth["transport"] = "spectral" if scene.has_spectra() else "RGB"
    # The truth is a Monte Carlo estimate too: its own noise (the noise model at its spp, full depth) is in
    # the measured error, and where it is not well below the render's, it dominates what is measured.
    model = chosen.noise["spectral" if scene.has_spectra() else "rgb"]
    truth["predicted_noise"] = model["a"][metric] * truth["spp"] ** (-model["beta"][metric])
    measured = P.metrics(ref.image, measured_side[1], ctx.mask, ctx.exposure)[metric]
    predicted = chosen.choice["predicted"]
    predicted_noise = chosen.choice["predicted_noise"]
    return {"metric": metric, "truth": truth, "measured": measured, "measured_seed": measured_side[0],
            "predicted": predicted,
            "ratio": measured / predicted if predicted > 0 else None, "meets_target": measured <= chosen.target[1],
            "noise": {"measured": noise, "predicted": predicted_noise, "seeds": [seed, other_seed],
                      "ratio": noise / predicted_noise if predicted_noise else None}}


def _print_target(result) -> None:
    t = result["target"]
    s = t["settings"]
    if t["renderer"] == "mitsuba":
        how = (f"mitsuba, depth {'∞' if s['max_depth'] == -1 else s['max_depth']}, {s['spp']} spp, "
               f"{'spectral' if s['spectral'] else 'RGB'}" + ("" if s["ambient"] else ", no ambient")
               + ("" if s["specular"] else ", no glossy lobes"))
    else:
        how = (f"local, {s['spp']} spp, {'shadows' if s['shadows'] else 'no shadows'}, "
               f"{s['area_samples']} area-light samples")
    alt = t["alternative"]
    print(f"target {t['metric']} ≤ {t['target']:g}: chose {how} (about {t['seconds']:.3g} s) — {t['why']}")
    print(f"predicted {t['metric']}: {t['predicted']:.4f} (bound {t['bound']:.4f})"
          + ("" if t["predicted_noise"] is None else f", of it noise {t['predicted_noise']:.4f}")
          + f"; {alt['renderer']}: predicted {alt['predicted']:.4f}, bound {alt['bound']:.4f}, about {alt['seconds']:.3g} s")
    v = result.get("verify")
    if v is None:
        return
    tr = v["truth"]
    where = f"seed {tr['seed']}" + (f", {tr['path']}" if tr["path"] else "")
    print(f"verified {v['metric']} (seed {v['measured_seed']}): {v['measured']:.4f} against the {tr['kind']} ({tr['spp']} spp, {tr['transport']}, "
          f"{where}; its own noise about {tr['predicted_noise']:.4f}); predicted {v['predicted']:.4f}" + ("" if v["ratio"] is None else f", measured/predicted "
                                                         f"{v['ratio']:.2f}")
          + ("" if v["meets_target"] else f" — ABOVE the target {result['target']['target']:g}"))
    n = v["noise"]
    print(f"noise (seeds {n['seeds'][0]} and {n['seeds'][1]}, metric / √2): {n['measured']:.4f}"
          + ("" if n["predicted"] is None else f"; predicted {n['predicted']:.4f}, measured/predicted {n['ratio']:.2f}"))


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


def _reference_effects(scene, chosen, spectral: bool | None = None):
    """The switches a Mitsuba render simulates: the plan's where one was made, else everything the
    scene gives — spectral transport where it gives spectra; ``spectral`` (``--spectral``/``--rgb``)
    overrides either."""
    from brdfkit.effects import Effects

    if chosen is None:
        fx = Effects(spectral=scene.has_spectra())
    else:
        r = chosen.reference
        fx = Effects(spectral=r["spectral"], ambient=r["ambient"], specular=r["specular"])
    return fx if spectral is None else fx.with_(spectral=spectral)


def local_effects(scene, changes: dict, *, chosen=None):
    """The local renderer's switches for ``scene``: what the scene calls for (:mod:`brdfkit.plan`, e.g. no
    shadow rays for one convex object; or the planner's choice with ``--plan``), then the scene's
    ``[local]`` table, then the command line's ``changes`` (shading, form, interpolation, lines)."""
    from brdfkit.plan import plan

    if chosen is not None:
        from brdfkit.plan.decide import planned_local_effects

        return planned_local_effects(scene, chosen.local).with_(**changes)
    return plan(scene).local_effects(**changes)


def _check_finite(image, variance, scene) -> None:
    """A render whose radiance (or variance) overflowed float32 is refused with the lights to blame."""
    import numpy as np

    if np.all(np.isfinite(image)) and (variance is None or np.all(np.isfinite(variance))):
        return
    what = "radiance" if not np.all(np.isfinite(image)) else "variance"
    raise UserError(f"{scene.source or scene.name}: the render's {what} overflowed float32 (a light too "
                    "bright or too close to a surface); lower the lights' intensity or move them away")


def _write(out: Path, image, variance, exposure: float, header=None) -> Path:
    from brdfkit.io import write_png, write_render

    if out.suffix.lower() == ".png":  # a failed write is brdfkit.io's one line, naming the file
        from brdfkit.display import display_u8

        write_png(out, display_u8(image, exposure=exposure))
    else:
        # The one layout: mean, variance layer, and the header a check and `brdfkit compare` read.
        write_render(out, image, variance, header=header)
    return out
