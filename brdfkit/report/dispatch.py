"""``brdfkit report --scheduler ADDRESS``: the suite's scenes spread over a Dask cluster, one task per scene.

The report's cost columns compare methods timed on one machine, so a scene's whole work — its renders,
timings and scores (:func:`~brdfkit.report.suite.run_scene`) — is one task, on one worker, while the
scenes spread over the cluster.  The references come first, on the client: the stored ones are read,
the missing ones rendered as tasks and stored here (:mod:`brdfkit.render.dispatch`), and each scene's
task gets its two references with it, so the workers need no store.  The metrics equal a one-process
run's (the same code on the same references and seeds); the timings are the worker's, and the page's
environment table says which worker timed which scene.
"""

from __future__ import annotations

import dataclasses
import time


def scene_task(scene, opts, references):
    """On a worker: :func:`~brdfkit.report.suite.run_scene` (rendered, timed and scored there)."""
    from brdfkit.cluster import worker_name

    from .suite import run_scene

    return dataclasses.replace(run_scene(scene, opts, score=True, references=references), timed_on=worker_name())


def local_only_task(scene, opts):
    """On a worker: :func:`~brdfkit.report.suite.run_local_only` (a scene without a GI counterpart)."""
    from brdfkit.cluster import worker_name

    from .suite import run_local_only

    return dataclasses.replace(run_local_only(scene, opts), timed_on=worker_name())


def run_suite(scenes: list, opts, client, *, log=print) -> tuple[list, list]:
    """(scene results, local-only results), each in the order of ``scenes``, computed on ``client``'s
    cluster; ``log`` gets one line per scene as it finishes."""
    from brdfkit import cluster
    from brdfkit.render.dispatch import ReferenceRequest, ensure_references

    from .suite import REFERENCE_SEEDS, reference_settings

    task_opts = dataclasses.replace(opts, progress=False)  # a worker has no terminal to draw a bar on
    gi = [s for s in scenes if s.gi_counterpart]
    requests = [ReferenceRequest(s, reference_settings(s, opts, seed), f"{s.name} seed {seed}")
                for s in gi for seed in REFERENCE_SEEDS]

    def reference_ready(i: int, ref, where: str) -> None:
        if where != "store":
            log(f"reference {requests[i].label}: {ref.meta['render_time_s']:.1f} s on {where}")

    refs = ensure_references(requests, client, store=opts.store, on_ready=reference_ready)
    n = len(REFERENCE_SEEDS)
    by_scene = {id(s): refs[i * n:(i + 1) * n] for i, s in enumerate(gi)}
    futures = {}
    for i, scene in enumerate(scenes):
        tag = f"scene {scene.name}" + (f" ({i + 1})" if any(s.name == scene.name for s in scenes[:i]) else "")
        if scene.gi_counterpart:
            f = client.submit(scene_task, scene, task_opts, by_scene[id(scene)], pure=False)
        else:
            f = client.submit(local_only_task, scene, task_opts, pure=False)
        futures[f] = tag
    order = {tag: i for i, tag in enumerate(futures.values())}
    done: dict[int, object] = {}
    t0 = time.perf_counter()

    def finished(tag: str, result) -> None:
        done[order[tag]] = result
        log(f"[{len(done)}/{len(scenes)}] {result.scene.name} on {result.timed_on} "
            f"({time.perf_counter() - t0:.0f} s)" + ("" if result.scene.gi_counterpart else " (local render only)"))

    cluster.collect(client, futures, finished)
    results = [done[i] for i in range(len(scenes))]
    return ([r for r in results if r.scene.gi_counterpart], [r for r in results if not r.scene.gi_counterpart])


def timed_on(results: list, local_only: list, address: str) -> str:
    """The environment table's line: which worker timed which scene."""
    per = "; ".join(f"{r.scene.name}: {r.timed_on}" for r in [*results, *local_only])
    return (f"Dask scheduler {address}, one task per scene (its renders, timings and scores on one worker; "
            f"the cost columns compare methods within a scene): {per}")
