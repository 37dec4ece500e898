"""``brdfkit compare REFERENCE TEST``: metrics between two EXR images, their error maps, and a verdict for CI.

Prints a table (or JSON with ``--json``) of every metric; with ``--floor-reference`` (a second,
independent reference) each metric's noise floor and whether the difference is below it.  The
per-pixel z-test runs whenever a variance of the pixel mean is known: the ``variance`` layer of
brdfkit's one render layout (:func:`brdfkit.io.read_render`: ``brdfkit render -o X.exr`` and the
reference store write it), read from both the reference and the test automatically — a reference
stored in the older two-file layout gets its variance from the ``-var.exr`` its sidecar names — or
``--variance`` / ``--test-variance`` files (EXRs of each image's variance of its pixel mean, for
images from elsewhere).  With a variance the
command gives a **verdict**, "agrees within noise" or "differs", by the estimator the report and
:mod:`brdfkit.testing` use (:func:`brdfkit.compare.noise.noise_verdict`: both variances, Šidák α over
the pixels, Student's t with Welch's degrees of freedom when ``--reference-spp``/``--test-spp`` say
how many samples each variance was estimated from, pass when ≥ 99.75 % of pixel-channels pass).
An EXR that brdfkit wrote records in its header (an older stored reference: in its sidecar) the spp
its variance was estimated from (the default of ``--reference-spp``/``--test-spp``) and its pixel sampling, which must agree with
``--pixel-sampling`` (``box``, or ``centre`` for a rasterizer); ``--edges exclude --scene SCENE``
leaves out the pixels whose footprint covers more than one surface of that scene.
``-o/--out DIR`` writes the error maps (PNG for viewing, EXR for numbers) and ``metrics.json``,
each file atomically.

``--fail-on 'NAME OP VALUE'`` (repeatable; OP one of ``>``, ``>=``, ``<``, ``<=``) states when the
comparison fails, e.g. ``--fail-on 'significant>0.0025' --fail-on 'flip>0.05'``: NAME is
``significant`` (the fraction of pixel-channels beyond the z-test threshold, so
``significant>0.0025`` is Mitsuba's render-test rule with the default Šidák correction) or a
metric (``brdfkit compare --help`` lists them; ``flip`` is LDR-FLIP); ``--fail-on verdict`` alone fails
when the verdict is "differs".  Exit status: 0 when every
criterion passes (or none is given), 1 when one fails, 2 on bad input (one line naming it).
"""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path

import numpy as np

from brdfkit.errors import UserError, quote
from brdfkit.compare.checks import check_image, check_variance
from brdfkit.display import DISPLAY_TRANSFORM_TEXT, check_exposure, colormap_u8, display_u8
from brdfkit.compare.metrics import check_metric_names, compare, metric_name, spellings
from brdfkit.compare.noise import CORRECTIONS, noise_floor, summary, z_test
from brdfkit.compare.noise import noise_verdict, sidak_threshold

#: The z-test corrections this command offers: Šidák (the regression tests' and Mitsuba's) and noise.py's.
CLI_CORRECTIONS = ("sidak",) + tuple(CORRECTIONS)
#: A --fail-on criterion: NAME OP VALUE.
_CRITERION = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(>=|<=|>|<)\s*([^\s]+)\s*$")
_OPS = {"==": lambda a, b: a == b, ">": lambda a, b: a > b, ">=": lambda a, b: a >= b, "<": lambda a, b: a < b, "<=": lambda a, b: a <= b}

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
                        help="the reference's per-pixel variance of the mean (default: the reference's own "
                             "'variance' layer, as brdfkit render and the reference store write it)")
    parser.add_argument("--test-variance", metavar="VAR.exr",
                        help="the test's per-pixel variance of the mean, an EXR like the reference's (default: the "
                             "test's own 'variance' layer, if it has one; none: the test is taken as noise-free)")
    parser.add_argument("--reference-spp", metavar="N",
                        help="samples per pixel the reference's variance was estimated from (gives the verdict's "
                             "t-test its degrees of freedom; default: the variance taken as exact)")
    parser.add_argument("--test-spp", metavar="N",
                        help="the same for the test's variance (per-sample moments: its spp; independent passes: "
                             "their number)")
    parser.add_argument("--alpha", type=float, default=0.01,
                        help="z-test significance level (default 0.01)")
    parser.add_argument("--correction", choices=CLI_CORRECTIONS, default="sidak",
                        help="z-test threshold per pixel-channel: sidak (default; 1-(1-alpha)^(1/pixels), "
                             "Mitsuba's render tests), bonferroni (alpha/(3 pixels)) or per-pixel (alpha/3)")
    parser.add_argument("--fail-on", action="append", default=[], metavar="CRITERION",
                        help="fail (exit 1) when this holds, e.g. 'significant>0.0025' or 'flip>0.05', or 'verdict' "
                             "alone (fail when the verdict is 'differs'); "
                             f"names: significant, {spellings()}; repeatable")
    parser.add_argument("--floor-reference", metavar="REF_B.exr",
                        help="a second reference rendered with another seed: report noise floors")
    parser.add_argument("--metrics", metavar="LIST",
                        help=f"comma-separated subset of: {spellings()} (default: all)")
    parser.add_argument("--pixel-sampling", choices=("box", "centre"), default="box",
                        help="what the test's pixels estimate: box (default: the pixel's average, a path tracer or a "
                             "supersampled renderer) or centre (the pixel centre, a rasterizer); a reference EXR "
                             "brdfkit wrote says its own, and must agree (docs/regression-testing.md)")
    parser.add_argument("--edges", choices=("include", "exclude"), default="include",
                        help="exclude: leave out the pixels whose footprint covers more than one surface, from the "
                             "coverage of --scene")
    parser.add_argument("--scene", metavar="SCENE",
                        help="the scene both images show (file or built-in name): its coverage for --edges exclude")


def _load_layers(path: str, what: str):
    """Read an EXR as (H, W, 3), its variance of the pixel mean if it has one (None) and the
    :class:`~brdfkit.io.RenderFile` they came from; RGBA drops alpha, anything else is an error naming
    the file."""
    from brdfkit.io import read_render

    stored = read_render(path)
    img = stored.image
    if img.shape[2] == 4:
        img = img[..., :3]  # alpha (coverage) is not radiance
    if img.shape[2] != 3:
        raise UserError(f"{path}: the {what} has {img.shape[2]} channel(s); expected RGB or RGBA")
    img = check_image(f"{path}", img, quantity="variance" if what == "variance" else "radiance")
    var = stored.variance
    if var is not None:
        var = check_image(stored.variance_from, var, quantity="variance")
        check_variance(stored.variance_from, var, img.shape)
    return img, var, stored


def _load_rgb(path: str, what: str) -> np.ndarray:
    return _load_layers(path, what)[0]


def _load_variance(option: str, path: str, shape: tuple[int, ...]) -> np.ndarray:
    """A variance-of-the-mean EXR given by ``option``: RGB, finite, ≥ 0 and of the images' shape, or one
    line naming the option, the file and what is wrong."""
    try:
        return check_variance(str(path), _load_rgb(path, "variance"), shape)
    except UserError as err:
        raise UserError(f"{option} {err}") from None


def _spp_option(option: str, text) -> int | None:
    """``--reference-spp``/``--test-spp``: None, or an integer ≥ 2 (a variance needs two samples)."""
    if text is None:
        return None
    from brdfkit.params import parse_int

    try:
        return parse_int(option, text, 2)
    except ValueError as err:
        raise UserError(f"{err} (a variance is estimated from at least 2 samples)") from None


def parse_criterion(text: str) -> tuple[str, str, float]:
    """``'flip>0.05'`` → ("flip_ldr", ">", 0.05); ``'verdict'`` → ("verdict", "==", 0) (fails when the
    verdict is "differs"); a UserError naming the option otherwise."""
    if str(text).strip().lower() == "verdict":
        return "verdict", "==", 0.0
    m = _CRITERION.match(str(text))
    if not m:
        raise UserError(f"--fail-on {quote(text)}: expected NAME OP VALUE with OP one of >, >=, <, <= "
                        "(e.g. 'significant>0.0025' or 'flip>0.05'), or 'verdict'")
    name, op, value = m.groups()
    try:
        limit = float(value)
    except ValueError:
        limit = math.nan
    if not math.isfinite(limit):
        raise UserError(f"--fail-on {quote(text)}: {quote(value)} is not a finite number")
    name = metric_name(name, option=f"--fail-on {quote(text)}", also=("significant",))
    if name == "significant" and not 0.0 <= limit <= 1.0:
        raise UserError(f"--fail-on {quote(text)}: significant is a fraction of pixel-channels, in [0, 1]")
    return name, op, limit


def _number(x: float):
    """A JSON-safe number: ``inf`` (PSNR of identical images) becomes the string "inf"."""
    x = float(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if math.isnan(x):
        return None
    return x


def _write_maps(out: Path, ref: np.ndarray, test: np.ndarray, results: dict, ztest, exposure: float) -> dict:
    from brdfkit.io import write_exr, write_png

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


def _pixels_and_spp(args, shape, reference_spp, test_spp, ref_header, test_header):
    """(reference_spp, test_spp, mask of the pixels tested or None): the spp a render brdfkit wrote records
    (:class:`~brdfkit.io.RenderHeader`) where the option is not given; the reference's pixel sampling
    checked against --pixel-sampling; --edges exclude's mask from --scene's coverage."""
    if reference_spp is None and ref_header.spp is not None and ref_header.spp >= 2:
        reference_spp = ref_header.spp
    if test_spp is None and test_header.spp is not None and test_header.spp >= 2:
        test_spp = test_header.spp
    stored = ref_header.pixel_sampling
    if stored and stored != args.pixel_sampling:
        raise UserError(f"{args.reference}: estimates {stored!r} pixels (its header), but --pixel-sampling is "
                        f"{args.pixel_sampling!r}; compare with a reference of {args.pixel_sampling!r} pixels "
                        f"(brdfkit render --renderer mitsuba --pixel-sampling {args.pixel_sampling})")
    if args.edges == "include":
        return reference_spp, test_spp, None
    if not args.scene:
        raise UserError("--edges exclude: needs --scene SCENE (the coverage the edge pixels are found from)")
    from brdfkit.render.pixels import scene_edge_pixels
    from brdfkit.scene import load_scene

    edges = scene_edge_pixels(load_scene(args.scene))
    if edges.shape != tuple(shape[:2]):
        raise UserError(f"--scene {args.scene}: renders {edges.shape[1]}×{edges.shape[0]} pixels, the images have "
                        f"{shape[1]}×{shape[0]}")
    return reference_spp, test_spp, ~edges


def run(args: argparse.Namespace) -> int:
    exposure = check_exposure(args.exposure, name="--exposure")
    if not 0.0 < args.alpha < 1.0:
        raise UserError(f"--alpha: expected a significance level strictly between 0 and 1 (e.g. 0.01), "
                        f"got {args.alpha:g}")
    if args.out:  # checked before any work, so a long comparison never ends in a write error
        from brdfkit.io import check_output_folder

        check_output_folder(args.out)
    reference_spp = _spp_option("--reference-spp", args.reference_spp)
    test_spp = _spp_option("--test-spp", args.test_spp)
    names = check_metric_names(None if args.metrics is None else [s.strip() for s in args.metrics.split(",")
                                                                  if s.strip()], name="--metrics")
    criteria = [(text, *parse_criterion(text)) for text in args.fail_on]
    names += [name for _, name, _, _ in criteria if name not in ("significant", "verdict") and name not in names]
    ref, ref_layer, ref_file = _load_layers(args.reference, "reference")
    test, test_layer, test_file = _load_layers(args.test, "test")
    reference_spp, test_spp, mask = _pixels_and_spp(args, ref.shape, reference_spp, test_spp, ref_file.header,
                                                    test_file.header)
    if ref.shape != test.shape:
        raise UserError(f"{args.test}: resolution {test.shape[1]}×{test.shape[0]} does not match the reference "
                        f"{args.reference} ({ref.shape[1]}×{ref.shape[0]})")
    variance, variance_from = ref_layer, ref_file.variance_from
    if args.variance:
        variance, variance_from = _load_variance("--variance", args.variance, ref.shape), str(args.variance)
    test_variance, test_variance_from = test_layer, test_file.variance_from
    if args.test_variance:
        test_variance = _load_variance("--test-variance", args.test_variance, ref.shape)
        test_variance_from = str(args.test_variance)
    for name in ("significant", "verdict"):
        if any(n == name for _, n, _, _ in criteria) and variance is None and test_variance is None:
            raise UserError(f"--fail-on {name}: needs a variance of the pixel mean (a 'variance' layer in the "
                            "reference or test EXR, --variance or --test-variance)")
    ref_b = None
    if args.floor_reference:
        try:
            ref_b = _load_rgb(args.floor_reference, "reference")
        except UserError as err:
            raise UserError(f"--floor-reference {err}") from None
        if ref_b.shape != ref.shape:
            raise UserError(f"{args.floor_reference}: resolution {ref_b.shape[1]}×{ref_b.shape[0]} does not "
                            f"match the reference {args.reference} ({ref.shape[1]}×{ref.shape[0]})")
        if np.array_equal(ref_b, ref):
            raise UserError(f"--floor-reference {args.floor_reference}: identical to the reference "
                            f"{args.reference}; the noise floor needs a second reference rendered with another seed")

    try:
        results = compare(ref, test, metrics=names, exposure=exposure, mask=mask)
    except UserError as err:  # e.g. an image too small for SSIM's window: name the file, not "reference"
        raise UserError(f"{args.reference}: {str(err).removeprefix('reference: ')}") from None
    floors = noise_floor(ref, ref_b, metrics=names, exposure=exposure) if ref_b is not None else None
    ztest = verdict = None
    if variance is not None or test_variance is not None:
        verdict = noise_verdict(ref, test, reference_variance=variance, test_variance=test_variance,
                                reference_spp=reference_spp if variance is not None else None,
                                test_spp=test_spp if test_variance is not None else None, alpha=args.alpha,
                                mask=mask)
        ztest = _z_test(ref, test, variance, test_variance, alpha=args.alpha, correction=args.correction,
                        verdict=verdict)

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
        data["z_test"] = {"variance": variance_from, "test_variance": test_variance_from, "alpha": ztest.alpha,
                          "correction": ztest.correction, "threshold_abs_z": ztest.threshold,
                          "significant_fraction": ztest.fraction,
                          "significant_channel_fraction": ztest.channel_fraction,
                          "null_fraction_bound": ztest.null_fraction}
        data["verdict"] = {"verdict": verdict.text, "passed": verdict.passed,
                           "failed_fraction": verdict.failed_fraction,
                           "allowed_fraction": verdict.allowed / verdict.tested,
                           "failed": verdict.failed, "allowed": verdict.allowed, "alpha": verdict.alpha,
                           "pass_fraction": verdict.pass_fraction, "threshold_abs_z": verdict.threshold,
                           "reference_spp": reference_spp, "test_spp": test_spp,
                           "pixel_sampling": args.pixel_sampling, "edges": args.edges,
                           "edge_pixels_left_out": 0 if mask is None else int((~mask).sum()),
                           "min_dof": _number(verdict.dof_min) if verdict.dof_min is not None else None}
    if criteria:
        rows = []
        for text, name, op, limit in criteria:
            if name == "verdict":
                value = 0.0 if verdict.passed else 1.0  # fails (== 0 is false) when it differs
                rows.append({"criterion": "verdict", "name": name, "op": op, "limit": limit, "value": verdict.text,
                             "failed": not verdict.passed})
                continue
            value = ztest.channel_fraction if name == "significant" else float(results[name].value)
            rows.append({"criterion": text.strip(), "name": name, "op": op, "limit": limit, "value": _number(value),
                         "failed": bool(_OPS[op](value, limit))})
        data["criteria"] = rows
        data["passed"] = not any(r["failed"] for r in rows)
    if args.out:
        out = Path(args.out)
        data["maps"] = _write_maps(out, ref, test, results, ztest, exposure)
        from brdfkit.io import write_text

        write_text(out / "metrics.json", json.dumps(data, indent=2, allow_nan=False) + "\n")

    status = 1 if criteria and not data["passed"] else 0
    if args.json:
        print(json.dumps(data, indent=2, allow_nan=False))
        return status
    _print_table(data)
    return status


class _CliZTest:
    """The z-test as this command reports it (noise.py's fields, plus the pixel-channel fraction)."""

    def __init__(self, z, significant, fraction, channel_fraction, alpha, correction, threshold, null_fraction):
        self.z, self.significant, self.fraction = z, significant, fraction
        self.channel_fraction, self.alpha, self.correction = channel_fraction, alpha, correction
        self.threshold, self.null_fraction = threshold, null_fraction


def _z_test(ref, test, variance, test_variance, *, alpha: float, correction: str, verdict) -> _CliZTest:
    """z from :func:`brdfkit.compare.z_test` (both variances), thresholded by ``correction``; with the
    default ``sidak``, the pixel-channels beyond it are the verdict's own (Student's t where spp are given)."""
    from scipy.stats import norm

    n = int(ref.shape[0] * ref.shape[1])
    if correction == "sidak":
        threshold = sidak_threshold(alpha, n)
        null = 3 * float(norm.sf(threshold)) * 2  # per pixel: three channels, two-sided
        beyond = verdict.failing
        return _CliZTest(verdict.z, beyond.any(axis=2), float(beyond.any(axis=2).mean()), float(beyond.mean()),
                         float(alpha), correction, threshold, min(1.0, null))
    zt = z_test(ref, test, reference_variance=np.zeros_like(ref) if variance is None else variance,
                test_variance=test_variance, alpha=alpha, correction="per-pixel")
    if correction == "bonferroni":
        threshold, null = float(norm.isf(alpha / (3 * n) / 2)), alpha / n
    else:
        threshold, null = float(norm.isf(alpha / 3 / 2)), alpha
    beyond = np.abs(zt.z) > threshold
    significant = beyond.any(axis=2)
    return _CliZTest(zt.z, significant, float(significant.mean()), float(beyond.mean()), float(alpha), correction,
                     threshold, min(1.0, null))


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
        against = " and ".join(f"{who} {src}" for who, src in (("reference variance", z["variance"]),
                                                              ("test variance", z["test_variance"])) if src)
        print(f"z-test ({z['correction']}, alpha={z['alpha']:g}, |z| > {z['threshold_abs_z']:.3g}; {against}): "
              f"{100 * z['significant_fraction']:.3g}% of pixels, {100 * z['significant_channel_fraction']:.3g}% "
              f"of pixel-channels differ significantly (noise alone: <= {100 * z['null_fraction_bound']:.3g}% of pixels)")
    if "verdict" in data:
        v = data["verdict"]
        t_text = (f", Student's t from {v['reference_spp'] or '∞'} and {v['test_spp'] or '∞'} spp"
                  if v["min_dof"] is not None else "")
        print(f"verdict: {v['verdict']} ({100 * v['failed_fraction']:.3g}% of pixel-channels beyond the Šidák "
              f"threshold{t_text}, allowed {100 * v['allowed_fraction']:.3g}%)")
    for row in data.get("criteria", []):
        print(f"{'FAIL' if row['failed'] else 'pass'}  {row['criterion']}: {row['name']} = {_fmt(row['value'])}")
    print(data["display_transform"])
    if "maps" in data:
        print(f"maps written: {', '.join(sorted(data['maps']))}")
