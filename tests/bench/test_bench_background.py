"""``brdfkit bench background`` and the report's background workers (brdfkit/report/background.py)."""

from __future__ import annotations

import json
import os

import pytest


def _nice_and_sigint():
    import signal

    return os.nice(0), signal.getsignal(signal.SIGINT) == signal.SIG_IGN, os.getpid()


def _loaded(name):
    import sys

    return name in sys.modules


def _fail():
    raise ValueError("from a worker")


@pytest.mark.slow
def test_background_workers_are_niced_separate_processes_that_leave_ctrl_c_to_the_report():
    from brdfkit.report.background import NICE, Background

    with Background(workers=1) as bg:
        nice, ignores_sigint, pid = bg.submit(_nice_and_sigint).result(timeout=120)
        with pytest.raises(ValueError, match="from a worker"):
            bg.submit(_fail).result(timeout=120)
    assert pid != os.getpid() and ignores_sigint
    assert nice >= min(19, os.nice(0) + NICE)


@pytest.mark.slow
def test_workers_import_what_the_caller_names_while_they_wait():
    # The pool knows nothing of the report: the report names its scoring and figure code to preload.
    from brdfkit.report.background import Background

    with Background(workers=1, preload=("brdfkit.report.write",)) as bg:
        assert bg.submit(_loaded, "brdfkit.report.write").result(timeout=120)
    with Background(workers=1) as bg:
        assert not bg.submit(_loaded, "brdfkit.report.write").result(timeout=120)


def test_without_workers_the_work_runs_here_in_order():
    from brdfkit.report.background import Background

    bg = Background(workers=0)
    assert bg.submit(os.getpid).result() == os.getpid()
    with pytest.raises(ValueError, match="from a worker"):
        bg.submit(_fail).result()


@pytest.mark.slow
def test_bench_background_times_both_states(capsys):
    from brdfkit.cli import main

    assert main(["bench", "background", "--size", "16", "--spp", "4", "--repeat", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for name, states in out["times"].items():
        assert len(states["quiet"]) == len(states["loaded"]) == 2
        assert out["ratio"][name] > 0


def _die_in_a_worker(parent: int) -> str:
    if os.getpid() != parent:
        os._exit(1)  # a worker killed (out of memory, say)
    return "done here"


def test_work_a_dead_worker_took_is_done_in_this_process(capsys):
    from brdfkit.report.background import Background

    with Background(workers=1) as bg:
        task = bg.submit(_die_in_a_worker, os.getpid())
        assert task.result(timeout=120) == "done here"
        assert bg.workers == 0 and bg.submit(os.getpid).result() == os.getpid()
    assert "runs in this process" in capsys.readouterr().err
