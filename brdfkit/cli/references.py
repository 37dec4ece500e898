"""``brdfkit references [--check] [NAME ...]``: the built-in suite's committed references.

Without ``--check``, renders (and stores) every reference of the named built-in scenes (default: all;
an NPR scene, which has no global-illumination counterpart, has only its direct-light one) that is missing or stale, and removes the stale files it replaces; with it, only lists each
stored reference as current or STALE (and why), exiting 1 when any is stale or missing.  Besides the
suite's full-transport references (4096 spp, two seeds) it keeps one direct-light reference per
built-in scene (1024 spp, max_depth 2, NPR scenes included: :func:`~brdfkit.render.references.direct_reference`),
which ``render_regression.check_render(scene, renderer="local")`` checks the local renderer against.
With ``--scheduler ADDRESS`` each missing reference is one task on that Dask cluster, stored here as it
finishes (:mod:`brdfkit.render.dispatch`; the same images as in one process).

The default folder is the checkout's ``references/`` (what the package ships as
``brdfkit.references``).  In an installed wheel there is no checkout: ``--check`` reads the
shipped store, and rendering needs ``--store DIR`` (nothing is written into site-packages).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from brdfkit.errors import UserError, did_you_mean, quote


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("names", nargs="*", metavar="NAME", help="built-in scenes (default: all; an NPR "
                        "scene, with no GI counterpart, has only its direct-light reference)")
    parser.add_argument("--check", action="store_true", help="only report current / stale / missing")
    parser.add_argument("--store", default=None,
                        help="the reference store folder (default: the checkout's references/; "
                             "--check without a checkout: the references shipped with brdfkit)")
    parser.add_argument("--max-spp", metavar="N", default=None,
                        help="the sample budget of the full-transport references: an integer at least their first "
                             "round's 4096 spp (default: the suite criterion's 16384, "
                             "brdfkit.render.references.SUITE_CRITERION, which the direct-light ones also have); a "
                             "reference that reaches it unconverged is stored marked NOT converged")
    from brdfkit.cli import add_json

    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="render the missing references as tasks on this Dask scheduler (tcp://host:8786); "
                             "stored here as they finish (docs/references.md)")
    add_json(parser)


def dask_log() -> Path:
    """Where ``--scheduler`` sends Dask's own log lines: brdfkit's user cache folder, never a reference store."""
    from brdfkit.render.references import cache_dir

    return cache_dir() / "dask-references.log"


def _store(args) -> Path:
    from brdfkit.render.references import REPO_STORE, check_writable_store, package_store

    if args.store is not None:
        store = Path(args.store)
        if store.exists() and not store.is_dir():
            raise UserError(f"--store {store}: exists and is not a folder")
        if not args.check and store.resolve() != REPO_STORE.resolve():
            check_writable_store(store, name="--store")  # never into site-packages or the shipped store
        return store
    if REPO_STORE.is_dir():
        return REPO_STORE
    if args.check and package_store() is not None:
        return package_store()
    raise UserError("no checkout to write references into (brdfkit is installed from a wheel, whose shipped "
                    "references are read-only); give --store DIR")


def _convergence(sidecar: Path):
    from brdfkit.render.references import read_sidecar

    return read_sidecar(sidecar).get("convergence")


def run(args: argparse.Namespace) -> int:
    if args.scheduler and args.check:
        raise UserError("--check and --scheduler: choose one (--check renders nothing)")
    if args.scheduler:
        from brdfkit.cluster import check_address

        check_address(args.scheduler)  # before any scene is loaded
    from brdfkit.scene import builtin_names, load_scene, reference_names

    from brdfkit.render.dispatch import ReferenceRequest
    from brdfkit.render.references import (DIRECT_MAX_DEPTH, SUITE_SEEDS, check_store, converged, convergence_line,
                                           direct_settings, find_reference, find_sidecars, get_reference,
                                           read_sidecar, remove_reference, stale_candidates, suite_settings)

    budget = None
    if args.max_spp is not None:
        from dataclasses import replace

        from brdfkit.params import parse_int
        from brdfkit.render.references import SUITE_CRITERION

        try:
            n = parse_int("--max-spp", args.max_spp, SUITE_CRITERION.start_spp)
            budget = replace(SUITE_CRITERION, max_spp=n)  # its checks: a multiple of two batches, within MAX_BATCHES
        except (ValueError, UserError) as err:
            raise UserError(f"--max-spp: {str(err).split(': ', 1)[-1]}") from None
    unknown = [n for n in args.names or () if n not in builtin_names()]
    if unknown:
        raise UserError(f"{quote(unknown[0])}: not a built-in scene; built-ins: {', '.join(builtin_names())}"
                        f"{did_you_mean(unknown[0], builtin_names())}")
    # The full-transport references: the named scenes that have a GI counterpart (a named NPR scene has
    # only its direct-light one).
    names = [n for n in args.names if n in reference_names()] if args.names else reference_names()
    # The direct-light references (check_render(renderer="local")): every built-in scene, NPR ones included.
    direct_names = args.names or builtin_names()
    store = _store(args)
    if args.check:
        state = check_store(store, names=args.names or None)  # named: those scenes' references only
        missing = []
        wanted = [(load_scene(n), suite_settings(load_scene(n), seed), f"{n} seed {seed}")
                  for n in names for seed in SUITE_SEEDS]
        wanted += [(load_scene(n), direct_settings(load_scene(n)), f"{n} direct light") for n in direct_names]
        for scene, settings, what in wanted:
            # A reference counts only when rendered to the convergence criterion (converged or budget spent).
            if find_reference(scene, store=store, **settings) is None:
                c = settings["converge"]
                missing.append(f"{what} (max_depth {settings['max_depth']}, to the convergence criterion: {c.text()})")
        ok = not any(state.values()) and not missing
        if args.json:
            from brdfkit.cli import print_json

            print_json({"store": str(store), "current": ok,
                        "references": [{"sidecar": str(k), "state": "STALE" if v else "current", "reasons": v,
                                        "convergence": _convergence(store / k) if not v else None}
                                       for k, v in state.items()],
                        "missing": [{"what": m} for m in missing]})
            return 0 if ok else 1
        unconverged = 0
        for sidecar, reasons in state.items():
            if reasons:
                why = "; ".join(reasons)
            else:
                meta = read_sidecar(store / sidecar)
                kind = "direct light" if meta.get("max_depth") == DIRECT_MAX_DEPTH else "full transport"
                why = f"{kind}, {convergence_line(meta)}"
                unconverged += converged(meta) is False
            print(f"{'current' if not reasons else 'STALE'}  {sidecar}  {why}")
        for what in missing:
            print(f"MISSING  {what}")
        stale = sum(bool(v) for v in state.values())
        # Not converged is not stale: such a reference is what the criterion's budget allows (exit 0).
        print(f"{len(state)} stored: {len(state) - stale} current ({unconverged} of them NOT converged within their "
              f"budget), {stale} stale, {len(missing)} missing")
        return 0 if ok else 1
    # Every reference this command keeps: the suite's (each seed), then the direct-light ones.
    todo = []
    for name in names:
        scene = load_scene(name)
        for seed in SUITE_SEEDS:
            settings = suite_settings(scene, seed)
            if budget is not None:
                settings["converge"] = budget
            todo.append(ReferenceRequest(scene, settings, f"{name} seed {seed}"))
    for name in direct_names:
        scene = load_scene(name)
        todo.append(ReferenceRequest(scene, direct_settings(scene), f"{name} direct light"))
    rendered: list = [None] * len(todo)

    def ready(i: int, ref, where: str = "") -> None:
        req = todo[i]
        entry = {"sidecar": str(ref.path), "render_time_s": ref.meta["render_time_s"], "passes": ref.meta["passes"],
                 "spp": ref.meta["spp"], "convergence": ref.meta.get("convergence")}
        if where and where != "store":
            entry["worker"] = where
        rendered[i] = entry
        if not args.json:
            direct = " (direct light)" if req.settings["max_depth"] == DIRECT_MAX_DEPTH else ""
            on = f" on {where}" if where and where != "store" else ""
            print(f"{ref.path.name}: {ref.meta['render_time_s']:.1f} s render{on}, {ref.meta['passes']} passes{direct}; "
                  f"{convergence_line(ref.meta)}", flush=True)
        fx = req.settings["effects"]
        # What this reference replaces: the scene's references of other content keys (stale), and those of its
        # own key and seed at another spp or not rendered to the criterion (superseded).
        old = [(s, "stale") for s, _ in stale_candidates([store], req.scene, max_depth=req.settings["max_depth"],
                                                         effects=fx, seed=req.settings["seed"], key=ref.meta["key"])]
        old += [(s, "superseded") for s in find_sidecars(store, ref.meta["key"], seed=req.settings["seed"])
                if s.resolve() != Path(ref.path).resolve()]
        for sidecar, why in old:
            remove_reference(sidecar)
            entry.setdefault("removed_stale", []).append(str(sidecar))
            if not args.json:
                print(f"removed {why} {sidecar.name}", flush=True)

    if args.scheduler:
        import sys

        from brdfkit import cluster

        from brdfkit.render.dispatch import ensure_references

        log = cluster.route_dask_logs(dask_log())
        client = cluster.connect(args.scheduler)  # before anything renders
        try:
            ensure_references(todo, client, store=store, on_ready=ready)
        except cluster.ClusterAborted as err:  # what finished is stored; the same command renders the rest
            print(f"brdfkit references: stopped: {err} (Dask's log: {log})", file=sys.stderr)
            return 1
        finally:
            cluster.close_later(client)
            cluster.wait_closed()
    else:
        for i, req in enumerate(todo):
            ready(i, get_reference(req.scene, store=store, **req.settings))
    if args.json:
        from brdfkit.cli import print_json

        print_json({"store": str(store), "references": rendered})
    return 0
