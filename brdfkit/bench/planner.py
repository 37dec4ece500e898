"""``brdfkit bench planner``: the planner's predictions against ablation, and its time against keeping
everything (issue 9, section 4), over the built-in suite, in one run.

Prints, per scene and effect: the prediction ± σ, the measured contribution at reference quality
and its noise floor, whether they agree (factor 2, or both below noise) and whether an effect left
out missed the target; then the three goals: 0 misses, ≥ 90 % agreement, and the planned reference
configurations' summed time ≤ 0.5 × the unplanned ones' at the measured errors shown; and the
planner's own cost: its pilots against the committed 4096-spp references they plan.
"""

from __future__ import annotations

NAME = "planner"
HELP = "the planner's predictions against ablation, and planned vs unplanned time, on the suite"


def configure(parser) -> None:
    from brdfkit.cli import add_json, add_progress

    parser.add_argument("--scenes", default=None, help="comma-separated built-in scenes (default: all)")
    parser.add_argument("--target", default="flip=0.02", help="the error budget (default flip=0.02)")
    add_json(parser)
    add_progress(parser)


def run(args) -> int:
    from dataclasses import asdict

    from brdfkit.cli import print_json
    from brdfkit.errors import UserError, did_you_mean, quote
    from brdfkit.plan.ablation import run_suite
    from brdfkit.plan.decide import parse_target
    from brdfkit.scene import builtin_names

    target = parse_target(args.target)
    from brdfkit.scene import reference_names

    # The planner predicts errors against global illumination: NPR scenes have none to predict.
    names = [s.strip() for s in args.scenes.split(",") if s.strip()] if args.scenes else reference_names()
    unknown = [n for n in names if n not in builtin_names()]
    if unknown:
        raise UserError(f"--scenes: {quote(unknown[0])} is not a built-in scene; built-ins: {', '.join(builtin_names())}"
                        f"{did_you_mean(unknown[0], builtin_names())}")
    plans, rows, timings = run_suite(names, target=target, progress=args.progress)
    measured = [r for r in rows if r.evidence != "proof"]
    agree = sum(r.agrees for r in measured)
    misses = [r for r in rows if r.miss(target[1])]
    planned = sum(t.planned_seconds for t in timings)
    unplanned = sum(t.unplanned_seconds for t in timings)
    equal = sum(t.equal_noise_seconds for t in timings)
    from brdfkit.render.references import suite_reference
    from brdfkit.scene import load_scene

    suite_refs = {n: suite_reference(load_scene(n), progress=False) for n in names}
    reference_seconds = sum(float(r.meta.get("render_time_s", 0.0)) for r in suite_refs.values())
    pilots = sum(p.seconds["pilots"] for p in plans.values())
    summary = {"target": {"metric": target[0], "value": target[1]}, "effects_measured": len(measured),
               "agreeing": agree, "agreement_share": agree / max(len(measured), 1), "misses": len(misses),
               "planned_seconds": planned, "unplanned_seconds": unplanned,
               "time_ratio": planned / unplanned if unplanned else float("nan"),
               "equal_noise_seconds": equal, "time_ratio_equal_noise": planned / equal if equal else float("nan"),
               "pilot_seconds": pilots, "reference_seconds": reference_seconds,
               "pilot_share": pilots / reference_seconds if reference_seconds else float("nan"),
               "reference_spp": {n: int(r.meta["spp"]) for n, r in suite_refs.items()},
               "planner_warm_seconds": {n: p.seconds["planner"] for n, p in plans.items()}}
    if args.json:
        print_json({"summary": summary, "rows": [dict(asdict(r), agrees=r.agrees, miss=r.miss(target[1]))
                                                 for r in rows], "timings": [asdict(t) for t in timings],
                    "plans": {n: p.to_json() for n, p in plans.items()}})
        return 0
    m = target[0]
    print(f"{'scene':17} {'effect':26} {'plan':8} {'predicted ± σ':>17} {'measured':>9} {'noise':>8}  agrees  evidence")
    for r in rows:
        if r.evidence == "proof" and r.measured == 0:
            continue
        print(f"{r.scene:17} {r.effect:26} {'left out' if r.left_out else 'kept':8} "
              f"{r.predicted:8.4f} ± {r.sigma:6.4f} {r.measured:9.4f} {r.noise_floor:8.4f}  "
              f"{'yes' if r.agrees else 'NO':6}  {r.evidence}" + ("  MISS" if r.miss(target[1]) else ""))
    print(f"\n{'scene':17} {'planned config':34} {'s':>7} {m:>8} | {'unplanned config':34} {'s':>7} {m:>8} | "
          f"{'unplanned, equal noise':>22} {'s':>7} {m:>8}")
    for t in timings:
        def cfg(c):
            return (f"depth {'∞' if c['max_depth'] == -1 else c['max_depth']}, {c['spp']} spp, "
                    f"{'spectral' if c['spectral'] else 'RGB'}")
        print(f"{t.scene:17} {cfg(t.planned):34} {t.planned_seconds:7.2f} {t.planned_error:8.4f} | "
              f"{cfg(t.unplanned):34} {t.unplanned_seconds:7.2f} {t.unplanned_error:8.4f} | "
              f"{str(t.unplanned['spp_equal_noise']) + ' spp':>22} {t.equal_noise_seconds:7.2f} {t.equal_noise_error:8.4f}")
    print(f"\nmisses (left out, measured > {target[1]:g}): {len(misses)} (goal 0)")
    print(f"predicted within ×2 of measured, or both below noise: {agree}/{len(measured)} = "
          f"{100 * summary['agreement_share']:.0f} % (goal ≥ 90 %)")
    print(f"planned / unplanned reference time, summed: {planned:.2f} s / {unplanned:.2f} s = "
          f"{summary['time_ratio']:.2f} (goal ≤ 0.5)")
    print(f"planned / unplanned at equal noise, summed: {planned:.2f} s / {equal:.2f} s = "
          f"{summary['time_ratio_equal_noise']:.2f} (the saving from depth, ambient, glossy lobes and transport alone)")
    warm = {n: p.seconds["planner"] for n, p in plans.items()}
    slowest = max(warm, key=warm.get)
    print(f"planner, warm: {', '.join(f'{n} {t:.2f} s' for n, t in warm.items())}; slowest {slowest} "
          f"{warm[slowest]:.2f} s (goal ≤ 5 s)")
    print(f"pilots: {pilots:.2f} s against {reference_seconds:.1f} s for the committed references "
          f"(rendered to their convergence criterion, {min(summary['reference_spp'].values())}–"
          f"{max(summary['reference_spp'].values())} spp) "
          f"= {100 * summary['pilot_share']:.1f} % (goal ≤ 10 %)")
    return 0
