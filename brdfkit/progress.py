"""One progress bar for everything in brdfkit that takes a while.

A bar appears only for work that is still running after
:data:`PROGRESS_DELAY_S` seconds (a bar that flashes for half a second is
noise), on stderr, and only when stderr is a terminal — unless the caller or
the ``BRDFKIT_PROGRESS`` environment variable asks for it explicitly.  Logs
and CI output therefore stay clean by default.

Usage::

    with progress(total=passes, desc="mitsuba scene-3", unit="pass") as bar:
        for k in range(passes):
            render_one_pass(k)
            bar.update(1)
"""

from __future__ import annotations

import contextlib
import os
import sys
from typing import Iterator, Protocol

#: Seconds a piece of work must run before its bar is drawn: shorter work finishes before a bar helps.
PROGRESS_DELAY_S = 1.0
#: ``1``/``on`` forces bars on (even when stderr is not a terminal), ``0``/``off`` forces them off.
PROGRESS_ENV = "BRDFKIT_PROGRESS"

_ON = ("1", "on", "true", "yes")
_OFF = ("0", "off", "false", "no")


class Bar(Protocol):
    """What :func:`progress` yields: a tqdm bar, or a silent stand-in with the same calls."""

    def update(self, n: float = 1) -> object: ...

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> object: ...


class _Silent:
    """A bar that draws nothing (disabled progress costs nothing but a method call)."""

    def update(self, n: float = 1) -> None:
        pass

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        pass


def progress_enabled(enabled: bool | None = None, stream=None) -> bool:
    """Whether a bar may be drawn.

    ``enabled`` True/False is the caller's explicit choice (e.g. a ``--progress``
    flag) and wins; ``None`` defers to ``BRDFKIT_PROGRESS``, and without it to
    whether ``stream`` (default stderr) is a terminal.
    """
    if enabled is not None:
        return bool(enabled)
    env = os.environ.get(PROGRESS_ENV, "").strip().lower()
    if env in _ON:
        return True
    if env in _OFF:
        return False
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or exotic streams are not terminals
        return False


@contextlib.contextmanager
def progress(total: int, desc: str, *, unit: str = "it", enabled: bool | None = None,
             delay_s: float = PROGRESS_DELAY_S, stream=None) -> Iterator[Bar]:
    """A progress bar over ``total`` steps that shows up only after ``delay_s`` seconds.

    ``enabled``: see :func:`progress_enabled`.  ``stream`` defaults to stderr.
    """
    stream = sys.stderr if stream is None else stream
    if not progress_enabled(enabled, stream):
        yield _Silent()
        return
    from tqdm import tqdm

    # tqdm's own `delay` holds the bar back until the work has run for delay_s seconds.
    bar = tqdm(total=total, desc=desc, unit=unit, file=stream, delay=delay_s, leave=False,
               dynamic_ncols=True)
    try:
        yield bar
    finally:
        bar.close()
