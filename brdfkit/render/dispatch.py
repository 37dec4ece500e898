"""References rendered on a Dask cluster and stored here (``brdfkit references --scheduler``, and the
references ``brdfkit report --scheduler`` needs).

Each reference that the store lacks (scene × settings × seed) is one Dask task running
:func:`brdfkit.render.references.render_reference` — the very function :func:`get_reference` renders
with in one process, on the same arguments, so the image is the same.  The workers need not see the
store: the client (this process) looks up what is stored first, and stores what comes back with the
store's own lock and commit protocol (:func:`~brdfkit.render.references.keep_reference`) as each
task finishes, so a command stopped half-way keeps every reference that finished.  The waits are
:mod:`brdfkit.cluster`'s (bounded; a lost scheduler, no worker or dying workers stop the command
with one line).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable


@dataclass(frozen=True)
class ReferenceRequest:
    """One reference: the scene, the keyword arguments of :func:`~brdfkit.render.references.get_reference`
    that decide it (spp, max_depth, seed, effects, ...) and a label for messages."""

    scene: object
    settings: dict = field(hash=False)
    label: str = ""


def render_task(request: ReferenceRequest):
    """On a worker: (the reference, unstored; the worker that rendered it)."""
    from brdfkit.cluster import worker_name

    from .references import render_reference

    return render_reference(request.scene, progress=False, **request.settings), worker_name()


def ensure_references(requests: list[ReferenceRequest], client, *, store: Path | None = None,
                      on_ready: Callable[[int, object, str], None] | None = None,
                      wait_workers_s: float | None = None) -> list:
    """Each request's reference, in order: the stored one where the store has it current, else rendered
    as a Dask task on ``client``'s cluster and stored here.  ``store`` as for :func:`get_reference` (None:
    the default stores).  ``on_ready(index, reference, where)`` is called as each is ready (``where``: "store",
    or the worker that rendered it), in this thread."""
    from brdfkit import cluster

    from .references import find_reference, keep_reference

    out: list = [None] * len(requests)

    def ready(i: int, ref, where: str) -> None:
        out[i] = ref
        if on_ready is not None:
            on_ready(i, ref, where)

    futures: dict = {}  # future → its tag in messages
    index: dict[str, int] = {}
    for i, req in enumerate(requests):
        ref = find_reference(req.scene, store=store, **req.settings)
        if ref is not None:
            ready(i, ref, "store")
        else:
            tag = f"reference {req.label or i}"
            tag = tag if tag not in index else f"{tag} ({i})"
            index[tag] = i
            futures[client.submit(render_task, req, pure=False)] = tag

    def finished(tag: str, value) -> None:
        ref, worker = value
        i = index[tag]
        req = requests[i]
        ready(i, keep_reference(ref, req.scene, store=store, **req.settings), worker)

    def saved() -> str:
        done = sum(r is not None for r in out)
        return (f"{done} of {len(requests)} references are stored; run the same command again to render "
                f"the other {len(requests) - done}")

    if futures:
        cluster.collect(client, futures, finished, saved=saved, wait_workers_s=wait_workers_s)
    return out
