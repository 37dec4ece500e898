"""``brdfkit compare REFERENCE TEST``: metrics between two EXR images, and their error maps.

Prints a table (or JSON with ``--json``) of every metric; with ``--floor-reference`` (a second,
independent reference) each metric's noise floor and whether the difference is below it; with
``--variance`` (the reference's variance of the mean) the per-pixel z-test. ``-o/--out DIR`` writes
the error maps (PNG for viewing, EXR for numbers) and ``metrics.json``, each file atomically.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from ..errors import UserError
from .checks import check_image, check_variance
from ..display import DISPLAY_TRANSFORM_TEXT, check_exposure, colormap_u8, display_u8
from .metrics import METRICS, check_metric_names, compare
from .noise import CORRECTIONS, noise_floor, summary, z_test

#: ΔE00 at which the ΔE PNG saturates: ~10 just-noticeable differences, a fixed scale so maps
#: from different runs can be compared by eye.
DELTA_E_PNG_MAX = 10.0

#: The signed-difference PNG is scaled to ±(this percentile of |t − r|) so that a few fireflies
#: do not wash out the rest; the range used is recorded in the JSON.
DIFFERENCE_PNG_PERCENTILE = 99.5


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("reference", metavar="REFERENCE", help="reference radiance, OpenEXR (linear RGB)")
    parser.add_argument("test", metavar="TEST", help="test radiance, OpenEXR, same resolution")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument("-o", "--out", metavar="DIR", help="write error maps and metrics.json into this folder")
    parser.add_argument("--exposure", type=float, default=0.0, metavar="E",
                        help="display exposure in stops for the LDR metrics and PNGs (default 0)")
    parser.add_argument("--variance", metavar="VAR.exr",
                        help="the reference's per-pixel variance of the mean (the reference store "
                             "writes it beside the image as <name>-var.exr): run the z-test")
    parser.add_argument("--alpha", type=float, default=0.01,
                        help="z-test significance level (default 0.01)")
    parser.add_argument("--correction", choices=CORRECTIONS, default="bonferroni",
                        help="z-test threshold: for the whole image (bonferroni, default) or per pixel")
    parser.add_argument("--floor-reference", metavar="REF_B.exr",
                        help="a second reference rendered with another seed: report noise floors")
    parser.add_argument("--metrics", metavar="LIST",
                        help=f"comma-separated subset of: {', '.join(METRICS)} (default: all)")


def _load_rgb(path: str, what: str) -> np.ndarray:
    """Read an EXR as (H, W, 3); RGBA drops alpha, anything else is an error naming the file."""
    from ..io import read_exr

    img = read_exr(path)
    if img.shape[2] == 4:
        img = img[..., :3]  # alpha (coverage) is not radiance
    if img.shape[2] != 3:
        raise UserError(f"{path}: the {what} has {img.shape[2]} channel(s); expected RGB or RGBA")
    return check_image(f"{path}", img, quantity="variance" if what == "variance" else "radiance")


def _number(x: float):
    """A JSON-safe number: ``inf`` (PSNR of identical images) becomes the string "inf"."""
    x = float(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if math.isnan(x):
        return None
    return x


def _write_maps(out: Path, ref: np.ndarray, test: np.ndarray, results: dict, ztest, exposure: float) -> dict:
    from ..io import write_exr, write_png

    written: dict[str, dict] = {}
    write_png(out / "reference.png", display_u8(ref, exposure=exposure))
    write_png(out / "test.png", display_u8(test, exposure=exposure))
    written["reference.png"] = written["test.png"] = {"exposure": exposure}
    for name in ("flip_ldr", "flip_hdr"):
        if name in results:
            write_png(out / f"{name}.png", colormap_u8(results[name].map, vmin=0.0, vmax=1.0, cmap="magma"))
            write_exr(out / f"{name}.exr", results[name].map)
            written[f"{name}.png"] = {"cmap": "magma", "vmin": 0.0, "vmax": 1.0}
            written[f"{name}.exr"] = {}
    if "delta_e2000" in results:
        write_png(out / "delta_e2000.png",
                  colormap_u8(results["delta_e2000"].map, vmin=0.0, vmax=DELTA_E_PNG_MAX, cmap="viridis"))
        write_exr(out / "delta_e2000.exr", results["delta_e2000"].map)
        written["delta_e2000.png"] = {"cmap": "viridis", "vmin": 0.0, "vmax": DELTA_E_PNG_MAX}
        written["delta_e2000.exr"] = {}
    diff = test - ref
    write_exr(out / "difference.exr", diff)
    mean_diff = diff.mean(axis=2)
    lim = float(np.percentile(np.abs(mean_diff), DIFFERENCE_PNG_PERCENTILE))
    lim = lim if lim > 0 else 1.0  # identical images: any symmetric range draws the neutral colour
    write_png(out / "difference.png", colormap_u8(mean_diff, vmin=-lim, vmax=lim, cmap="RdBu_r"))
    written["difference.exr"] = {"quantity": "test - reference, linear RGB"}
    written["difference.png"] = {"quantity": "mean over RGB of test - reference", "cmap": "RdBu_r",
                                 "vmin": -lim, "vmax": lim}
    if ztest is not None:
        # Significant pixels in red over a dimmed grey version of the reference.
        grey = display_u8(ref, exposure=exposure).mean(axis=2, keepdims=True) * 0.5
        img = np.repeat(grey, 3, axis=2).astype(np.uint8)
        img[ztest.significant] = (230, 30, 30)
        write_png(out / "significant.png", img)
        written["significant.png"] = {"red": "significant difference", "alpha": ztest.alpha,
                                      "correction": ztest.correction}
    return written


def run(args: argparse.Namespace) -> int:
    exposure = check_exposure(args.exposure, name="--exposure")
    if not 0.0 < args.alpha < 1.0:
        raise UserError(f"--alpha: expected a significance level strictly between 0 and 1 (e.g. 0.01), "
                        f"got {args.alpha:g}")
    if args.out:  # checked before any work, so a long comparison never ends in a write error
        from ..io import check_output_dir

        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise UserError(f"-o/--out {out}: exists and is not a folder")
        check_output_dir(out, name=f"-o/--out {out}")
    names = check_metric_names(None if args.metrics is None else [s.strip() for s in args.metrics.split(",") if s.strip()])
    ref = _load_rgb(args.reference, "reference")
    test = _load_rgb(args.test, "test")
    if ref.shape != test.shape:
        raise UserError(f"{args.test}: resolution {test.shape[1]}×{test.shape[0]} does not match the reference "
                        f"{args.reference} ({ref.shape[1]}×{ref.shape[0]})")
    variance = None
    if args.variance:
        variance = _load_rgb(args.variance, "variance")
        check_variance(args.variance, variance, ref.shape)
    ref_b = None
    if args.floor_reference:
        ref_b = _load_rgb(args.floor_reference, "reference")
        if ref_b.shape != ref.shape:
            raise UserError(f"{args.floor_reference}: resolution {ref_b.shape[1]}×{ref_b.shape[0]} does not "
                            f"match the reference {args.reference} ({ref.shape[1]}×{ref.shape[0]})")

    results = compare(ref, test, metrics=names, exposure=exposure)
    floors = noise_floor(ref, ref_b, metrics=names, exposure=exposure) if ref_b is not None else None
    ztest = (z_test(ref, test, reference_variance=variance, alpha=args.alpha, correction=args.correction)
             if variance is not None else None)

    data: dict = {"reference": str(args.reference), "test": str(args.test),
                  "height": int(ref.shape[0]), "width": int(ref.shape[1]), "exposure": exposure,
                  "display_transform": DISPLAY_TRANSFORM_TEXT, "metrics": {}}
    for name, row in summary(results, floors).items():
        row["value"] = _number(row["value"])
        if "floor" in row:
            row["floor"] = _number(row["floor"])
        data["metrics"][name] = row
    if floors is not None:
        data["floor_reference"] = str(args.floor_reference)
    if ztest is not None:
        data["z_test"] = {"variance": str(args.variance), "alpha": ztest.alpha, "correction": ztest.correction,
                          "threshold_abs_z": ztest.threshold, "significant_fraction": ztest.fraction,
                          "null_fraction_bound": ztest.null_fraction}
    if args.out:
        out = Path(args.out)
        data["maps"] = _write_maps(out, ref, test, results, ztest, exposure)
        from ..io import write_text

        write_text(out / "metrics.json", json.dumps(data, indent=2, allow_nan=False) + "\n")

    if args.json:
        print(json.dumps(data, indent=2, allow_nan=False))
        return 0
    _print_table(data)
    return 0


def _fmt(v) -> str:
    if v is None:
        return "nan"
    if isinstance(v, str):
        return v
    return f"{v:.6g}"


def _print_table(data: dict) -> None:
    has_floor = any("floor" in row for row in data["metrics"].values())
    head = f"{'metric':<10} {'value':>12}" + (f" {'noise floor':>12}  verdict" if has_floor else "")
    print(f"reference {data['reference']}  test {data['test']}  ({data['width']}×{data['height']})")
    print(head)
    print("-" * len(head))
    for row in data["metrics"].values():
        line = f"{row['label']:<10} {_fmt(row['value']):>12}"
        if has_floor:
            verdict = "below noise" if row["below_noise"] else "above noise"
            line += f" {_fmt(row['floor']):>12}  {verdict}"
        print(line + (f"  {row['unit']}" if row["unit"] and not has_floor else ""))
    if "z_test" in data:
        z = data["z_test"]
        print(f"z-test ({z['correction']}, alpha={z['alpha']:g}, |z| > {z['threshold_abs_z']:.3g}): "
              f"{100 * z['significant_fraction']:.3g}% of pixels differ significantly "
              f"(noise alone: <= {100 * z['null_fraction_bound']:.3g}%)")
    print(data["display_transform"])
    if "maps" in data:
        print(f"maps written: {', '.join(sorted(data['maps']))}")
