"""``brdfkit validate``: every cross-model check on every named case, as a table and a CSV.

Each row is one measurement — case × check (× view angle for the sampling checks) → the
measured value, the bound, and a status:

- ``pass`` / ``FAIL`` for a check the case claims (every model claims the plugin, sampling
  and furnace checks; physically based forms also claim reciprocity and, with kd + ks ≤ 1,
  albedo ≤ 1);
- ``not claimed`` for a check a classic (or approximate) form does not claim: its value is
  reported so that the violation is visible, and it never fails the run.

The exit status is 1 when any claimed check fails, 0 otherwise (2 for bad arguments).
The measurements are :mod:`brdfkit.brdf.checks`; the cases :mod:`brdfkit.brdf.cases`.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

from .errors import UserError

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
    parser.add_argument("--csv", type=Path, default=DEFAULT_CSV,
                        help=f"where to write the table as CSV (default: {DEFAULT_CSV})")
    parser.add_argument("--case", action="append", metavar="NAME", default=None,
                        help="run only this case or model (repeatable); default: every case of every registered model")
    parser.add_argument("--size", choices=("quick", "full"), default="quick",
                        help="quick (default, well under a minute) or full (the test suite's sample counts)")
    parser.add_argument("--no-render", action="store_true", help="skip the white-furnace renders")
    parser.add_argument("--list", action="store_true", help="list the cases and exit")


def plan(cases, size, *, render: bool = True) -> list[tuple[str, Callable[[], list[Row]]]]:
    """(label, thunk) per unit of work; each thunk returns its judged rows."""
    from .brdf import checks as C

    n_chi2 = sum(len(c.views_deg) for c in cases)
    # Šidák: every χ² test runs at this level so that the whole run's false-alarm rate is 1 %.
    level = 1.0 - (1.0 - C.TOLERANCES["chi2_pvalue"]) ** (1.0 / max(n_chi2, 1))
    work: list[tuple[str, Callable[[], list[Row]]]] = []

    for case in cases:
        def _unit(case=case):
            model = case.build()
            pb = bool(getattr(model, "physically_based", True))
            return case, model, pb

        def rows_plugin(case=case):
            _, model, _ = _unit(case)
            r = C.plugin_vs_formula(model, size=size)
            return [Row(case.name, case.model_name, "plugin_vs_formula", math.nan, r.value, "<=",
                        C.TOLERANCES["plugin_vs_formula"], True,
                        detail=f"conversion {r.conversion_rel:.1e}; vs float64: eval {r.eval_rel:.1e}, "
                               f"pdf {r.pdf_rel:.1e} on {r.compared} values; {r.ill_conditioned} values where "
                               f"float32 rounding exceeds {C.FLOAT32_WELL_CONDITIONED:g} set apart "
                               f"(float32 there: up to {r.float32_max_rel:.1e})")]

        def rows_sampling(case=case):
            _, model, _ = _unit(case)
            plugin = C.load_plugin(model)
            out = []
            for deg in case.views_deg:
                th = math.radians(deg)
                test = C.chi2_test(model, theta_v=th, size=size, plugin=plugin)
                p = 0.0 if test.fail or not math.isfinite(test.p_value or math.nan) else float(test.p_value)
                out.append(Row(case.name, case.model_name, "chi2_pvalue", deg, p, ">=", level, True,
                               detail=_last_message(test.messages)))
                w = C.weight_error(model, theta_v=th, size=size, plugin=plugin)
                out.append(Row(case.name, case.model_name, "weight_error", deg, w, "<=",
                               C.TOLERANCES["weight_error"], True))
                pi = C.pdf_integral(model, theta_v=th, size=size)
                out.append(Row(case.name, case.model_name, "pdf_integral", deg, pi.value, "<=",
                               C.TOLERANCES["pdf_integral"], True,
                               detail=f"∫pdf = {pi.integral:.6f}, P(rejected) = {pi.rejected:.6f}"))
            return out

        def rows_physics(case=case):
            _, model, pb = _unit(case)
            rec = C.reciprocity_error(model, size=size)
            alb, where = C.max_albedo(model, size=size)
            why = "" if pb else "not physically based: reported, not claimed"
            return [
                Row(case.name, case.model_name, "reciprocity", math.nan, rec, "<=", C.TOLERANCES["reciprocity"],
                    pb, detail=why),
                Row(case.name, case.model_name, "albedo", where, alb, "<=", C.TOLERANCES["albedo"],
                    pb and case.energy_conserving,
                    detail=f"max over θv ≤ {C.ALBEDO_THETA_MAX_DEG}°, at θv = {where:.1f}°"
                           + ("" if pb and case.energy_conserving else f"; {case.note or 'not claimed'}")),
            ]

        def rows_builtin(case=case):
            _, model, _ = _unit(case)
            r = C.builtin_agreement(model, size=size)
            return [Row(case.name, case.model_name, "mitsuba_builtin", math.nan, r.value, "<=",
                        C.builtin_tolerance(model), True,
                        detail=f"vs Mitsuba's {C.mitsuba_builtin(model)['type']}: f·cos {r.eval_rel:.1e}, "
                               f"pdf {r.pdf_rel:.1e} over {r.compared} pairs ({r.grazing} grazing)")]

        work += [(f"{case.name}: plugin", rows_plugin), (f"{case.name}: sampling", rows_sampling),
                 (f"{case.name}: reciprocity/albedo", rows_physics)]
        if C.mitsuba_builtin(case.build()) is not None:
            work.append((f"{case.name}: Mitsuba built-in", rows_builtin))
        if case.lossless and render:
            def rows_furnace(case=case):
                _, model, _ = _unit(case)
                r = C.furnace_render(model, size=size)
                pred = C.furnace_predicted_bias(model, size=size)
                return [Row(case.name, case.model_name, "furnace_render", math.nan, r.mean_abs, "<=",
                            C.TOLERANCES["furnace_render"], case.furnace_claimed,
                            detail=f"mean signed {r.mean_signed:+.2e} (the formula's own albedo predicts "
                                   f"{pred:+.2e}) over {r.pixels} px, "
                                   f"{size.furnace_spp} spp" + ("" if case.furnace_claimed else f"; {case.note}"))]
            work.append((f"{case.name}: furnace render", rows_furnace))
    if any(c.model_name == "microfacet" for c in cases):
        from .brdf.microfacet import GGX, Beckmann

        for label, cls in (("ggx", GGX), ("beckmann", Beckmann)):
            def rows_weak_furnace(label=label, cls=cls):
                err = C.weak_furnace_error(cls)
                return [Row(f"{label}-distribution", "microfacet", "weak_furnace", math.nan, err, "<=",
                            C.TOLERANCES["weak_furnace"], True,
                            detail=f"max |∫G1·D·(v·m)/cosθv − 1| over alpha {C.FURNACE_ALPHAS[0]}…"
                                   f"{C.FURNACE_ALPHAS[-1]}, θv ≤ {C.FURNACE_THETAS_DEG[-1]:g}° (quadrature)")]
            work.append((f"{label}: weak white furnace", rows_weak_furnace))
    return work


def _last_message(messages: str) -> str:
    """The χ² test's verdict and, if it refused to run, why (Mitsuba's own words, trimmed)."""
    lines = [ln.split(" Target density")[0].strip() for ln in (messages or "").splitlines() if ln.strip()]
    keep = [ln for ln in lines if ln.startswith(("Failure", "Encountered", "Sample weights", "*****", "Accepted"))]
    return "; ".join(keep)[:200]


def measure(cases, size, *, render: bool = True, progress: bool | None = None) -> list[Row]:
    """Run every unit of :func:`plan` under brdfkit's progress bar; return the judged rows."""
    from brdfkit.progress import progress as progress_bar

    rows: list[Row] = []
    work = plan(cases, size, render=render)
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
    from .brdf import checks as C
    from .brdf.cases import available_cases
    from .io import atomic_write

    try:
        cases = available_cases(args.case)
    except ValueError as err:
        raise UserError(f"--case: {str(err)}") from None
    if args.list:
        for c in cases:
            print(f"{c.name:28s} {C.spec_label(c.build())}")
        return 0
    if not cases:
        raise UserError("no cases to run (no registered model has a case)")
    if args.csv.exists() and args.csv.is_dir():
        raise UserError(f"--csv {args.csv}: is a directory; give a file path such as {DEFAULT_CSV}")
    size = C.QUICK if args.size == "quick" else C.FULL

    t0 = time.perf_counter()
    rows = measure(cases, size, render=not args.no_render)
    df = to_frame(rows)
    with atomic_write(args.csv, ".csv") as tmp:
        df.to_csv(tmp, index=False)

    show = df.drop(columns=["detail", "bound", "claimed"]).copy()
    show["view_deg"] = show["view_deg"].map(lambda x: "" if math.isnan(x) else f"{x:g}")
    show["value"] = show["value"].map(lambda x: f"{x:.3e}")
    show["tolerance"] = [("≥ " if b == ">=" else "≤ ") + f"{t:.3g}" for b, t in zip(df["bound"], df["tolerance"])]
    import pandas as pd

    with pd.option_context("display.max_rows", None, "display.width", 200):
        print(show.to_string(index=False))
    failed = df[df["status"] == "FAIL"]
    not_claimed = df[df["status"] == "not claimed"]
    print(f"\n{len(df)} measurements on {len(cases)} cases in {time.perf_counter() - t0:.1f} s: "
          f"{int((df['status'] == 'pass').sum())} pass, {len(failed)} FAIL, "
          f"{len(not_claimed)} not claimed (reported only). CSV: {args.csv}")
    for _, r in failed.iterrows():
        print(f"FAIL {r['case']} {r['check']}"
              + ("" if math.isnan(r["view_deg"]) else f" at θv={r['view_deg']:g}°")
              + f": {r['value']:.3e} (needs {r['bound']} {r['tolerance']:.3g}) {r['detail']}", file=sys.stderr)
    return 1 if len(failed) else 0
