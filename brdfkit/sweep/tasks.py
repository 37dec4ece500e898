"""What runs on a Dask worker (or, with ``--serial``, in the sweep's own process).

Every task first calls :func:`setup_worker`: Mitsuba through :func:`brdfkit.backend.mitsuba`
(which probes and picks the libLLVM before Dr.Jit loads), then Dr.Jit's thread count.  A worker
whose backend cannot be set up raises :class:`WorkerSetupError` naming the worker and why, at
once; the sweep retires that worker and carries on with the others (or stops, when none is
left), so a broken machine never hangs a sweep.  A worker that *dies* (a crash inside Dr.Jit, the
kernel's OOM killer) is Dask's to notice: its nanny restarts it, the scheduler reruns the task
elsewhere and gives up with ``KilledWorker`` after ``distributed.scheduler.allowed-failures``.
"""

from __future__ import annotations

import os
import socket
import time

import numpy as np

from brdfkit.backend import choose, mitsuba
from brdfkit.cluster import worker_address

#: Variants a sweep can render with (the local renderer is a vectorised Dr.Jit integrator).
VECTOR_VARIANTS = ("llvm_ad_rgb", "cuda_ad_rgb")


class WorkerSetupError(RuntimeError):
    """This worker cannot render: its message names the worker, the host and the reason."""

    def __init__(self, message: str, worker: str = ""):
        super().__init__(message)
        self.worker = worker

    def __reduce__(self):
        return (WorkerSetupError, (str(self), self.worker))


_state: dict = {}


def setup_worker(threads: int | None, address: str | None = None) -> dict:
    """Set up Mitsuba and Dr.Jit's thread pool in this process once (again if ``threads`` changes)."""
    address = address or worker_address()
    if _state.get("threads", object()) == threads and "info" in _state:
        return {**_state["info"], "worker": address}
    where = f"worker {address} on {socket.gethostname()}"
    try:
        choice = choose()
        mitsuba()
    except Exception as err:  # the backend's own errors say what to install or set
        raise WorkerSetupError(f"{where}: cannot set up Mitsuba: {type(err).__name__}: "
                               f"{str(err).strip().splitlines()[0] if str(err).strip() else ''}",
                               address) from None
    if choice.variant not in VECTOR_VARIANTS:
        raise WorkerSetupError(f"{where}: Mitsuba runs as {choice.variant}, but a sweep needs a vectorised "
                               f"variant ({', '.join(VECTOR_VARIANTS)}): no usable libLLVM "
                               f"({'; '.join(choice.reasons)}); install karellen-llvm-core (pip) there",
                               address)
    import drjit as dr  # loaded by mitsuba() above, with the libLLVM it chose

    if threads is not None:
        dr.set_thread_count(int(threads))
    used = int(dr.thread_count())
    info = {"worker": address, "host": socket.gethostname(), "pid": os.getpid(),
            "variant": choice.variant, "libllvm": choice.libllvm or "", "threads": used}
    _state.update(threads=threads, info=info)
    return info


def warm_task(threads: int | None, dask_worker=None) -> dict:
    """Set the worker up (imports, backend) while the client is still planning (``Client.run``
    passes ``dask_worker``: it runs outside a task, where :func:`worker_address` cannot see it)."""
    address = str(dask_worker.address) if dask_worker is not None else None
    try:
        return setup_worker(threads, address)
    except WorkerSetupError as err:
        raise WorkerSetupError(str(err), address or err.worker) from None


def reference_task(job, threads: int | None):
    """Render one reference (not stored: the client stores what comes back)."""
    info = setup_worker(threads)
    t0 = time.time()
    from brdfkit.render.references import render_reference

    # The store keeps these float32 pixels as they are, so a point compares with the same numbers on a rerun.
    ref = render_reference(job.scene, spp=job.spp, max_depth=job.max_depth, seed=job.seed, effects=job.effects(),
                           progress=False)
    ref.meta["sweep_task"] = {**info, "key": job.key, "started_unix": t0, "finished_unix": time.time()}
    return ref


def point_task(job, threads: int | None, reference, floor_reference=None) -> dict:
    """Render the point locally and compare it with its reference: the metrics, their floors, times."""
    info = setup_worker(threads)
    t0 = time.time()
    local = dict(job.local)
    spp, seed = local.pop("spp"), local.pop("seed")
    from brdfkit.compare import compare, is_below_noise, noise_floor
    from brdfkit.display import auto_exposure
    from brdfkit.effects import Effects
    from brdfkit.render.service import Method, render as render_scene
    from brdfkit.report.suite import COVERAGE_MIN

    # Timed as the report times a local render: its renderer built inside the timed call, compilation apart.
    render = render_scene(job.scene, Method.local(Effects(**local)), spp=spp, seed=seed, timed=True)
    c0 = time.perf_counter()
    cmp = job.compare
    mask = (render.mask >= COVERAGE_MIN) if cmp["mask"] == "coverage" else None
    if mask is not None and not mask.any():
        mask = None  # nothing covered (a camera that sees only background): compare every pixel
    full = np.ones(reference.image.shape[:2], dtype=bool) if mask is None else mask
    exposure = float(auto_exposure(reference.image, full)) if cmp["exposure"] == "auto" else float(cmp["exposure"])
    values = {k: float(r.value) for k, r in compare(reference.image, render.image, metrics=cmp["metrics"],
                                                    exposure=exposure, mask=mask).items()}
    floors = ({k: float(r.value) for k, r in noise_floor(reference.image, floor_reference.image, metrics=cmp["metrics"],
                                                         exposure=exposure, mask=mask).items()}
              if floor_reference is not None else {})
    # The floor of a noise-free test (a local render is one wherever pixel jitter does not matter):
    # lower than the two-reference floor, which carries two references' noise.
    if floor_reference is not None:
        from brdfkit.compare.noise import noise_free_floor

        free = {k: float(r.value) for k, r in noise_free_floor(reference.image, floor_reference.image,
                                                                metrics=cmp["metrics"], exposure=exposure,
                                                                mask=mask).items()}
    else:
        free = {}
    compare_s = time.perf_counter() - c0
    out: dict = {}
    for m in cmp["metrics"]:
        v = values.get(m, float("nan"))
        f = floors.get(m, float("nan"))
        out[m] = v
        out[f"{m}_floor"] = f
        out[f"{m}_floor_noise_free"] = free.get(m, float("nan"))
        out[f"{m}_below_noise"] = None if v != v or f != f else bool(is_below_noise(m, v, f))
    out.update({
        "exposure": exposure,
        "covered_fraction": float(full.mean()),
        "local_seconds": render.seconds,
        "local_compile_seconds": render.compile_seconds,
        "compare_seconds": compare_s,
        "reference_seconds": _render_seconds(reference),
        "floor_reference_seconds": (_render_seconds(floor_reference)
                                    if floor_reference is not None else float("nan")),
        "started_unix": t0,
        "finished_unix": time.time(),
        "task_seconds": time.time() - t0,
        **{k: info[k] for k in ("worker", "host", "variant", "threads")},
    })
    return out


def hold(value):
    """A stored reference, handed to the points that need it (the value travels in the task)."""
    return value


def _render_seconds(ref) -> float:
    return float(ref.meta.get("render_time_s", float("nan")))
