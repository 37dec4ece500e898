"""What each test costs in CPU seconds, for keeping the ``slow`` marker honest on a shared machine.

``--durations`` reports wall time, which on a busy machine says more about the other processes than
about the test. ``pytest --cost-report FILE.csv`` also writes, per test (setup, call and teardown
together), the wall seconds, the CPU seconds of the test process (all its threads: Dr.Jit's workers
too) and the CPU seconds of the child processes it waited for (``brdfkit ...`` subprocesses), and
whether it is marked ``slow``. The threshold the marker follows is in pyproject.toml's marker text.
"""

from __future__ import annotations

import csv
import io
import resource
import time
from pathlib import Path

import pytest

from brdfkit.io import write_text

_ROWS_KEY = pytest.StashKey[list]()


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def pytest_addoption(parser):
    parser.addoption("--cost-report", metavar="FILE.csv", default=None,
                     help="write each test's wall, CPU and child-process CPU seconds to FILE.csv")


def pytest_configure(config):
    if config.getoption("--cost-report"):
        config.stash[_ROWS_KEY] = []


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    rows = item.config.stash.get(_ROWS_KEY, None)
    if rows is None:
        yield
        return
    wall, cpu, children = time.perf_counter(), time.process_time(), _children_cpu()
    yield
    rows.append((item.nodeid, round(time.perf_counter() - wall, 3), round(time.process_time() - cpu, 3),
                 round(_children_cpu() - children, 3), int(item.get_closest_marker("slow") is not None)))


def pytest_unconfigure(config):
    rows = config.stash.get(_ROWS_KEY, None)
    if rows is None:
        return
    out = Path(config.getoption("--cost-report"))
    header = ["test", "wall_s", "cpu_s", "children_cpu_s", "slow"]
    worker = getattr(config, "workerinput", {}).get("workerid")
    if worker is not None:  # a pytest-xdist worker: its rows beside the file, for the controller to gather
        _write(out.with_name(f".{out.name}.{worker}"), header, rows)
        return
    for part in sorted(out.parent.glob(f".{out.name}.gw*")):  # the workers are done before the controller
        with open(part, newline="") as f:
            rows += [tuple(r) for r in list(csv.reader(f))[1:]]
        part.unlink()
    _write(out, header, sorted(rows))


def _write(path: Path, header: list[str], rows) -> None:
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    write_text(path, text.getvalue())
