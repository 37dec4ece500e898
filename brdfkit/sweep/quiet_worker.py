"""Dask worker preload of the sweep's LocalCluster (:data:`brdfkit.sweep.execute.QUIET_WORKER`): the worker
ignores SIGINT.  Ctrl-C in a terminal signals every process of its group; the sweep (the client)
handles it and closes its cluster, which ends the workers, instead of each worker printing its own
KeyboardInterrupt traceback."""

from __future__ import annotations

import signal


def dask_setup(worker) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
