"""``brdfkit plan SCENE [--target flip=0.02] [--json]``: which effects the scene calls for, and why.

For each effect: kept or left out, its predicted contribution ± σ in the target metric, the
evidence (proof, closed form, local render pair, pilot) and the time leaving it out saves; then the
configuration chosen for the reference (path depth, spp for the target noise, RGB or spectral) and
for the local renderer, with the planner's own cost.
"""

from __future__ import annotations

import argparse

from brdfkit.cli import add_json, print_json


def configure(parser: argparse.ArgumentParser) -> None:
    from brdfkit.compare.metrics import spellings
    from brdfkit.plan.decide import DEFAULT_TARGET
    from brdfkit.plan.predict import PLAN_METRICS

    parser.add_argument("scene", metavar="SCENE", help="a scene file (.toml) or a built-in scene name")
    parser.add_argument("--target", default=f"flip={DEFAULT_TARGET[1]:g}",
                        help=f"the error budget, METRIC=VALUE with METRIC one of "
                             f"{spellings(PLAN_METRICS)} (default flip={DEFAULT_TARGET[1]:g}: "
                             "LDR-FLIP 0.02, barely noticeable, above the references' noise floors)")
    parser.add_argument("--reference-spp", default=None,
                        help="plan a reference of this many samples per pixel (default: as many as the "
                             "target's noise needs)")
    add_json(parser)


def run(args: argparse.Namespace) -> int:
    from brdfkit.errors import UserError
    from brdfkit.params import parse_int
    from brdfkit.cli.render import _load_scene

    from brdfkit.plan.decide import make_plan, parse_target

    target = parse_target(args.target)
    spp = None
    if args.reference_spp is not None:
        try:
            spp = parse_int("--reference-spp", args.reference_spp, 2)
        except ValueError as err:
            raise UserError(str(err)) from None
    scene = _load_scene(args.scene)
    result = make_plan(scene, target=target, reference_spp=spp)
    if args.json:
        print_json(result.to_json())
        return 0
    print_plan(result)
    return 0


def print_plan(p) -> None:
    metric, value = p.target
    print(f"{p.scene}: target {metric} ≤ {value:g} over the covered pixels")
    head = f"{'effect':28} {'decision':9} {'predicted ± σ':>18}  {'evidence':17} {'saves s':>8}  why"
    print(head)
    print("-" * len(head))
    for d in p.decisions:
        pr = d.prediction
        shown = f"{pr.value[metric]:.4f} ± {pr.sigma[metric]:.4f}"
        print(f"{pr.effect:28} {'kept' if d.kept else 'left out':9} {shown:>18}  {pr.evidence:17} "
              f"{pr.seconds_saved:8.2f}  {d.why}; {pr.reason}")
    r, u = p.reference, p.unplanned
    depth = "∞" if r["max_depth"] == -1 else r["max_depth"]
    print(f"reference: depth {depth}, {r['spp']} spp, {'spectral' if r['spectral'] else 'RGB'}"
          + ("" if r["ambient"] else ", no ambient") + ("" if r["specular"] else ", no glossy lobes")
          + f" — about {p.seconds['reference_estimate']:.2f} s; keeping everything (depth ∞, {u['spp']} spp, "
          f"{'spectral' if u['spectral'] else 'RGB'}): about {p.seconds['unplanned_estimate']:.2f} s")
    loc = p.local
    print(f"local renderer: {'shadows' if loc['shadows'] else 'no shadows'}, "
          f"{'ambient' if loc['ambient'] else 'no ambient'}, {'glossy' if loc['specular'] else 'no glossy lobes'}, "
          f"{loc['area_samples']} area-light samples, {loc['shading']} shading")
    n = p.noise["spectral" if r["spectral"] and p.noise.get("spectral") else "rgb"]
    print(f"noise model ({'spectral' if r['spectral'] and p.noise.get('spectral') else 'RGB'}, measured at "
          f"{'/'.join(map(str, n['evidence'].get('pilot_spp', [])))} spp): {metric} = {n['a'][metric]:.4g} · "
          f"spp^−{n['beta'][metric]:.3f} (β ± {n['sigma_beta'][metric]:.3f}; textbook {n['textbook_beta'][metric]:g}); "
          f"at {r['spp']} spp: {r['noise']['predicted']:.4f} (bound {r['noise']['upper']:.4f})")
    c = p.choice
    if c:
        meets = c["bound"] <= c["target"]
        print(("cheapest to meet the target: " if meets else
               f"no configuration meets the target within the spp cap (bounds above {c['target']:g}); closest: ")
              + f"{c['renderer']} (predicted {c['predicted']:.4f}, bound {c['bound']:.4f}, "
              f"about {c['seconds']:.3g} s; {c['alternative']['renderer']}: bound {c['alternative']['bound']:.4f}) — "
              "brdfkit render SCENE --target renders it")
    print(f"planner: {p.seconds['planner']:.2f} s ({p.seconds['pilots']:.2f} s of Mitsuba pilots, "
          f"{p.seconds['local_renders']:.2f} s of local renders)")
