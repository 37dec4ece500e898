"""``brdfkit render``: render a scene with the local renderer or with Mitsuba, to EXR or PNG.

Examples::

    brdfkit render cornell-box --renderer mitsuba --spp 256 --out cornell.exr
    brdfkit render my_scene.toml --renderer local --shading gouraud --out faceted.png
    brdfkit render sphere-point --renderer mitsuba --spp 1024 --reference   # use / refresh the store

An EXR output holds linear radiance (float32); a PNG output goes through the
one display transform (:func:`brdfkit.display.display_u8`).  A
Mitsuba render also writes its per-pixel variance of the mean next to an EXR
output, as ``<out>-var.exr``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from brdfkit.errors import UserError
from brdfkit.params import check_choice, parse_int
from brdfkit.effects import SHADING_MODES

RENDERERS = ("local", "mitsuba")
OUTPUT_SUFFIXES = (".exr", ".png")
#: Samples per pixel when --spp is not given: enough for a first look, quick on two cores.
DEFAULT_SPP = {"local": 4, "mitsuba": 64}
#: Mitsuba path length when --max-depth is not given: 2 = direct light only, what the local renderer computes.
DEFAULT_MAX_DEPTH = 2


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scene", metavar="SCENE", help="a scene file (.toml) or a built-in scene name "
                        "(see `brdfkit scenes`)")
    parser.add_argument("--renderer", default="local", help="local (default) or mitsuba")
    parser.add_argument("--spp", default=None, help=f"samples per pixel (default: local {DEFAULT_SPP['local']}, "
                        f"mitsuba {DEFAULT_SPP['mitsuba']})")
    parser.add_argument("--max-depth", default=None, help="Mitsuba path length, 2 = direct light only "
                        f"(default {DEFAULT_MAX_DEPTH}; -1 = unbounded); mitsuba only")
    parser.add_argument("--shading", default=None, help="flat, gouraud or phong (default phong); local only")
    parser.add_argument("--seed", default="0", help="random seed (default 0)")
    parser.add_argument("--out", default=None, help="output file, .exr (linear radiance) or .png (display); "
                        "default <scene>-<renderer>.exr in the current folder (with --reference: none, "
                        "the store holds the render)")
    parser.add_argument("--exposure", default=None, help="exposure in stops for a .png output (default 0)")
    parser.add_argument("--reference", action="store_true",
                        help="mitsuba only: take the render from the reference store if it is current, "
                             "else render it and store it there")
    parser.add_argument("--refresh", action="store_true", help="with --reference: render again even if current")
    parser.add_argument("--store", default="references", help="the reference store folder (default references)")
    bar = parser.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_const", const=True, default=None,
                     help="show a progress bar even when stderr is not a terminal")
    bar.add_argument("--no-progress", dest="progress", action="store_const", const=False,
                     help="never show a progress bar")


def _int_option(name: str, text, lo: int, extra: tuple[int, ...] = ()) -> int:
    try:
        return parse_int(name, text, lo, extra=extra)
    except ValueError as err:
        raise UserError(str(err)) from None


def _choice(name: str, text: str, allowed: tuple[str, ...]) -> str:
    try:
        return check_choice(name, text, allowed)
    except ValueError as err:
        raise UserError(str(err)) from None


def _check_out(text: str | None, scene_name: str, renderer: str) -> Path:
    """The output path, checked before any rendering so a long render never ends in a write error."""
    out = Path(text) if text else Path(f"{scene_name}-{renderer}.exr")
    if out.suffix.lower() not in OUTPUT_SUFFIXES:
        raise UserError(f"--out {out}: expected a file ending in {' or '.join(OUTPUT_SUFFIXES)}, "
                        f"got {out.suffix or 'no suffix'!r}")
    if out.is_dir():
        raise UserError(f"--out {out}: is a folder; give a file name ending in .exr or .png")
    parent = out.parent if str(out.parent) else Path(".")
    existing = parent
    while not existing.exists():  # atomic_write creates missing folders; check the first that exists
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise UserError(f"--out {out}: cannot write in {existing} (not a writable folder)")
    if out.exists() and not os.access(out, os.W_OK):
        raise UserError(f"--out {out}: the file exists and is not writable")
    return out


def _load_scene(name_or_path: str):
    from brdfkit.scene import load_scene

    try:
        return load_scene(name_or_path)
    except UserError:
        raise
    except ValueError as err:  # the loader's messages already name the file and key path
        raise UserError(str(err)) from None


def run(args: argparse.Namespace) -> int:
    # Every option is checked before anything is rendered, so a long render never ends in a usage error.
    renderer = _choice("--renderer", args.renderer, RENDERERS)
    spp = _int_option("--spp", args.spp, 1) if args.spp is not None else DEFAULT_SPP[renderer]
    seed = _int_option("--seed", args.seed, 0)
    if renderer == "mitsuba":
        if args.shading is not None:
            raise UserError("--shading: applies to --renderer local only (Mitsuba shades with the "
                            "mesh's own normals)")
        max_depth = (_int_option("--max-depth", args.max_depth, 1, extra=(-1,))
                     if args.max_depth is not None else DEFAULT_MAX_DEPTH)
        if spp < 2:
            raise UserError(f"--spp: expected an integer >= 2 for --renderer mitsuba (the variance "
                            f"estimate needs two samples), got {spp}")
    else:
        if args.max_depth is not None:
            raise UserError("--max-depth: applies to --renderer mitsuba only (the local renderer "
                            "computes direct light)")
        for flag, on in (("--reference", args.reference), ("--refresh", args.refresh)):
            if on:
                raise UserError(f"{flag}: applies to --renderer mitsuba only")
        shading = _choice("--shading", args.shading, SHADING_MODES) if args.shading is not None else "phong"
    if args.refresh and not args.reference:
        raise UserError("--refresh: only meaningful with --reference")
    exposure = 0.0
    if args.exposure is not None:
        try:
            exposure = float(args.exposure)
        except ValueError:
            raise UserError(f"--exposure: expected a number of stops, got {args.exposure!r}") from None

    scene = _load_scene(args.scene)
    out = None if (args.reference and args.out is None) else _check_out(args.out, scene.name, renderer)
    if out is not None and out.suffix.lower() == ".png":
        from brdfkit.display import check_exposure

        exposure = check_exposure(exposure, name="--exposure")
    elif args.exposure is not None:
        raise UserError("--exposure: applies to a .png output only (an .exr holds linear radiance)")

    t0 = time.perf_counter()
    variance = None
    if renderer == "mitsuba":
        from brdfkit.render import references

        if args.reference:
            passes_done: list[int] = []
            ref = references.get_reference(scene, spp=spp, max_depth=max_depth, seed=seed,
                                           store=Path(args.store), refresh=args.refresh, progress=args.progress,
                                           on_pass=passes_done.append)
            files = ", ".join(str(ref.path.parent / ref.meta["files"][k]["name"]) for k in ("image", "variance"))
            if passes_done:
                print(f"wrote reference {ref.path} with {files} (rendered in {ref.meta['render_time_s']:.2f} s)")
            else:
                print(f"reused reference {ref.path} (current; rendered {ref.meta.get('created_utc', '?')} "
                      f"in {ref.meta['render_time_s']:.2f} s)")
        else:
            ref = references.render_reference(scene, spp=spp, max_depth=max_depth, seed=seed,
                                              progress=args.progress)
        image, variance = ref.image, ref.variance
    else:
        image = _render_local(scene, spp=spp, seed=seed, shading=shading)
    seconds = time.perf_counter() - t0
    if out is None:
        return 0

    written = _write(out, image, variance, exposure)
    what = " and ".join(str(p) for p in written)
    print(f"wrote {what} ({renderer}, {image.shape[1]}x{image.shape[0]}, {spp} spp, {seconds:.2f} s)")
    return 0


def _render_local(scene, *, spp: int, seed: int, shading: str):
    """The local renderer's image for ``scene`` (float32 (H, W, 3) linear radiance)."""
    from brdfkit.plan import plan
    from brdfkit.render.local import render_local

    # Simulate only what the scene calls for (brdfkit.plan): e.g. no shadow rays for one convex object.
    effects = plan(scene).local_effects(shading=shading)
    return render_local(scene, effects=effects, spp=spp, seed=seed).image


def _write(out: Path, image, variance, exposure: float) -> list[Path]:
    from brdfkit.io import write_exr, write_png

    written = [out]
    try:
        if out.suffix.lower() == ".png":
            from brdfkit.display import display_u8

            write_png(out, display_u8(image, exposure=exposure))
        else:
            write_exr(out, image)
            if variance is not None:
                var_path = out.with_name(f"{out.stem}-var{out.suffix}")
                write_exr(var_path, variance)
                written.append(var_path)
    except OSError as err:
        raise UserError(f"--out {out}: cannot write ({err.strerror or err})") from None
    return written
