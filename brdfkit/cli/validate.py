"""``brdfkit validate``: every cross-model check on every named case, as a table and a CSV.

Each row is one measurement — case × check (× view angle for the sampling checks) → the
measured value, the bound, and a status:

- ``pass`` / ``FAIL`` for a check the case claims (every model claims the plugin, sampling
  and furnace checks; every form but the classic ones claims reciprocity; physically based
  forms with kd + ks ≤ 1 claim albedo ≤ 1);
- ``not claimed`` for a check a classic (or approximate) form does not claim: its value is
  reported so that the violation is visible, and it never fails the run.

The exit status is 1 when any claimed check fails, 0 otherwise (2 for bad arguments).
The measurements are the modules of :mod:`brdfkit.validate`; the cases :mod:`brdfkit.validate.cases`.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

from brdfkit.errors import UserError

# Only the tolerances at import time: ``brdfkit --help`` imports every command's module, and the
# measurements (Mitsuba, Dr.Jit) load when a run starts.
from brdfkit.validate.tolerances import FLOAT32_WELL_CONDITIONED, SIZES, TOLERANCES, Size, builtin_tolerance, chi2_level

DEFAULT_CSV = Path("reports") / "validate.csv"
#: CSV columns, in order (the tests check them).
COLUMNS = ("case", "model", "check", "view_deg", "value", "bound", "tolerance", "claimed", "status", "detail")


@dataclass
class Row:
    case: str
    model: str
    check: str
    view_deg: float  # NaN for checks that are not per view
    value: float
    bound: str  # "<=" (value must not exceed tolerance) or ">=" (p-value must reach it)
    tolerance: float
    claimed: bool
    status: str = ""
    detail: str = ""

    def judge(self) -> "Row":
        ok = (self.value <= self.tolerance) if self.bound == "<=" else (self.value >= self.tolerance)
        ok = ok and not math.isnan(self.value)
        self.status = ("pass" if ok else "FAIL") if self.claimed else "not claimed"
        return self


def configure(parser) -> None:
    from brdfkit.cli import add_json, add_out

    add_out(parser, f"where to write the table as CSV (default: {DEFAULT_CSV})")
    parser.add_argument("--case", action="append", metavar="NAME", default=None,
                        help="run exactly this case (--list names them), every case of a model (lambert, phong, "
                             "blinn-phong, microfacet), a distribution check (ggx-distribution, "
                             "beckmann-distribution) or a model spec such as 'ggx:alpha=0.5' (repeatable); "
                             "default: every case")
    add_json(parser)
    parser.add_argument("--size", choices=tuple(SIZES), default="quick",
                        help="quick (default, well under a minute) or full (the test suite's sample counts)")
    parser.add_argument("--no-render", action="store_true", help="skip the white-furnace renders")
    parser.add_argument("--list", action="store_true", help="list the cases and exit")


def work_units(cases, size: Size, *, render: bool = True,
               distributions=("ggx-distribution", "beckmann-distribution")) -> list[tuple[str, Callable[[], list[Row]]]]:
    """(label, thunk) per unit of work, in order; each thunk measures and returns its rows (not yet judged).
    ``distributions``: the weak-white-furnace checks to run (:data:`.cases.DISTRIBUTION_CHECKS`)."""
    from brdfkit.validate import builtin, physics, plugin, sampling
    from brdfkit.validate.mitsuba_calls import load_plugin

    n_chi2 = sum(len(c.views_deg) for c in cases)
    # Every χ² test runs at the Šidák level that keeps the whole run's false-alarm rate at the tolerance.
    level = chi2_level(n_chi2)
    work: list[tuple[str, Callable[[], list[Row]]]] = []

    for case in cases:
        def row(check, view_deg, value, bound, tolerance, claimed, detail="", case=case):
            return Row(case.name, case.model_name, check, view_deg, value, bound, tolerance, claimed, detail=detail)

        def rows_plugin(case=case, row=row):
            r = plugin.plugin_vs_formula(case.build(), size=size)
            return [row("plugin_vs_formula", math.nan, r.value, "<=", TOLERANCES["plugin_vs_formula"], True,
                        detail=f"conversion {r.conversion_rel:.1e}; vs float64: eval {r.eval_rel:.1e}, "
                               f"pdf {r.pdf_rel:.1e} on the {r.compared} of {r.significant} values where "
                               f"float32 rounding is estimated below {FLOAT32_WELL_CONDITIONED:g}"),
                    row("float32_rounding", math.nan, r.rounding_ratio, "<=", TOLERANCES["float32_rounding"], True,
                        detail=f"the other {r.ill_conditioned} values: deviation from float64 (up to "
                               f"{r.float32_max_rel:.1e}) in units of the estimated float32 rounding error")]

        def rows_sampling(case=case, row=row):
            model = case.build()
            bsdf = load_plugin(model)
            out = []
            for deg in case.views_deg:
                th = math.radians(deg)
                test = sampling.chi2_test(model, theta_v=th, size=size, plugin=bsdf)
                out.append(row("chi2_pvalue", deg, sampling.chi2_pvalue(test), ">=", level, True,
                               detail=sampling.chi2_verdict(test)))
                w = sampling.weight_error(model, theta_v=th, size=size, plugin=bsdf)
                out.append(row("weight_error", deg, w, "<=", TOLERANCES["weight_error"], True))
                pi = sampling.pdf_integral(model, theta_v=th, size=size)
                out.append(row("pdf_integral", deg, pi.value, "<=", TOLERANCES["pdf_integral"], True,
                               detail=f"∫pdf = {pi.integral:.6f}, P(rejected) = {pi.rejected:.6f}"))
            return out

        def rows_physics(case=case, row=row):
            model = case.build()
            rec = physics.reciprocity_error(model, size=size)
            alb, where = physics.max_albedo(model, size=size)
            return [
                row("reciprocity", math.nan, rec, "<=", TOLERANCES["reciprocity"], case.reciprocal,
                    detail="" if case.reciprocal else case.note),
                row("albedo", where, alb, "<=", TOLERANCES["albedo"], case.claims_albedo(),
                    detail=f"max over θv ≤ {physics.ALBEDO_THETA_MAX_DEG}°, at θv = {where:.1f}°"
                           + ("" if case.claims_albedo() else f"; {case.note or 'not claimed'}")),
            ]

        def rows_builtin(case=case, row=row):
            model = case.build()
            r = builtin.builtin_agreement(model, size=size)
            return [row("mitsuba_builtin", math.nan, r.value, "<=", builtin_tolerance(model), True,
                        detail=f"vs Mitsuba's {builtin.mitsuba_builtin(model)['type']}: f·cos {r.eval_rel:.1e}, "
                               f"pdf {r.pdf_rel:.1e}, plugin {r.plugin_rel:.1e} over {r.compared} pairs "
                               f"({r.grazing} grazing)")]

        def rows_furnace(case=case, row=row):
            model = case.build()
            r = physics.furnace_render(model, size=size)
            pred = physics.furnace_predicted_bias(model, size=size)
            return [row("furnace_render", math.nan, r.mean_abs, "<=", TOLERANCES["furnace_render"],
                        case.furnace_claimed,
                        detail=f"mean signed {r.mean_signed:+.2e} (the formula's own albedo predicts "
                               f"{pred:+.2e}) over {r.pixels} px, {size.furnace_spp} spp"
                               + ("" if case.furnace_claimed else f"; {case.note}"))]

        work += [(f"{case.name}: plugin", rows_plugin), (f"{case.name}: sampling", rows_sampling),
                 (f"{case.name}: reciprocity/albedo", rows_physics)]
        if builtin.mitsuba_builtin(case.build()) is not None:
            work.append((f"{case.name}: Mitsuba built-in", rows_builtin))
        if case.lossless and render:
            work.append((f"{case.name}: furnace render", rows_furnace))
    if distributions:
        from brdfkit.brdf.microfacet import GGX, Beckmann

        for label, cls in (("ggx", GGX), ("beckmann", Beckmann)):
            if f"{label}-distribution" not in distributions:
                continue
            def rows_weak_furnace(label=label, cls=cls):
                err = builtin.weak_furnace_error(cls)
                return [Row(f"{label}-distribution", "microfacet", "weak_furnace", math.nan, err, "<=",
                            TOLERANCES["weak_furnace"], True,
                            detail=f"max |∫G1·D·(v·m)/cosθv − 1| over alpha {builtin.FURNACE_ALPHAS[0]}…"
                                   f"{builtin.FURNACE_ALPHAS[-1]}, θv ≤ {builtin.FURNACE_THETAS_DEG[-1]:g}° "
                                   "(quadrature)")]
            work.append((f"{label}: weak white furnace", rows_weak_furnace))
    return work


def measure(cases, size: Size, *, render: bool = True, progress: bool | None = None,
            distributions=("ggx-distribution", "beckmann-distribution")) -> list[Row]:
    """Run every unit of :func:`work_units` under brdfkit's progress bar; return the judged rows."""
    from brdfkit.progress import progress as progress_bar

    rows: list[Row] = []
    work = work_units(cases, size, render=render, distributions=distributions)
    with progress_bar(total=len(work), desc="validate", unit="check", enabled=progress) as bar:
        for label, thunk in work:
            bar.set_postfix_str(label, refresh=False)
            rows += [r.judge() for r in thunk()]
            bar.update(1)
    return rows


def to_frame(rows: list[Row]):
    import pandas as pd

    return pd.DataFrame([asdict(r) for r in rows], columns=list(COLUMNS))


def run(args) -> int:
    from brdfkit.cli import print_json
    from brdfkit.io import atomic_write, check_output_file

    from brdfkit.validate.cases import select_cases, selected_distributions

    try:
        cases = select_cases(args.case)
    except ValueError as err:
        raise UserError(f"--case: {str(err)}") from None
    distributions = selected_distributions(args.case)
    if args.list:
        for c in cases:
            print(f"{c.name:28s} {json.dumps(c.build().to_spec(), sort_keys=True)}")
        for name in distributions:
            print(f"{name:28s} the weak white furnace of the distribution, over alpha and view angle")
        return 0
    out = check_output_file(args.out if args.out is not None else DEFAULT_CSV, name="-o/--out", suffixes=(".csv",))
    size = SIZES[args.size]

    t0 = time.perf_counter()
    rows = measure(cases, size, render=not args.no_render, distributions=distributions)
    df = to_frame(rows)
    with atomic_write(out, ".csv") as tmp:
        df.to_csv(tmp, index=False)
    seconds = time.perf_counter() - t0
    failed = df[df["status"] == "FAIL"]
    not_claimed = df[df["status"] == "not claimed"]
    if args.json:
        print_json({"cases": [c.name for c in cases] + list(distributions), "seconds": seconds, "csv": str(out),
                    "passed": int((df["status"] == "pass").sum()), "failed": len(failed),
                    "not_claimed": len(not_claimed), "rows": [asdict(r) for r in rows]})
        return 1 if len(failed) else 0

    show = df.drop(columns=["detail", "bound", "claimed"]).copy()
    show["view_deg"] = show["view_deg"].map(lambda x: "" if math.isnan(x) else f"{x:g}")
    show["value"] = show["value"].map(lambda x: f"{x:.3e}")
    show["tolerance"] = [("≥ " if b == ">=" else "≤ ") + f"{t:.3g}" for b, t in zip(df["bound"], df["tolerance"])]
    import pandas as pd

    with pd.option_context("display.max_rows", None, "display.width", 200):
        print(show.to_string(index=False))
    n = len(cases) + len(distributions)
    print(f"\n{len(df)} measurements on {n} case{'s' if n != 1 else ''} in {seconds:.1f} s: "
          f"{int((df['status'] == 'pass').sum())} pass, {len(failed)} FAIL, "
          f"{len(not_claimed)} not claimed (reported only). CSV: {out}")
    for _, r in failed.iterrows():
        print(f"FAIL {r['case']} {r['check']}"
              + ("" if math.isnan(r["view_deg"]) else f" at θv={r['view_deg']:g}°")
              + f": {r['value']:.3e} (needs {r['bound']} {r['tolerance']:.3g}) {r['detail']}", file=sys.stderr)
    return 1 if len(failed) else 0
