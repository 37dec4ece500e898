"""What a command started from a terminal has: Ctrl-C's SIGINT at its default action.

A test run started in the background of a non-interactive shell (``cmd &``) inherits SIGINT ignored,
and so would every command it starts; the tests that press Ctrl-C start their command with this as its
``preexec_fn``, so they test brdfkit's handling rather than how the test run was launched."""

from __future__ import annotations

import signal


def default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
