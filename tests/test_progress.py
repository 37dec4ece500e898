"""brdfkit.progress: bars only when asked or on a terminal, and only after the delay."""

from __future__ import annotations

import io
import time

import pytest

from brdfkit.progress import PROGRESS_ENV, progress, progress_enabled


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_quiet_when_stream_is_not_a_terminal(monkeypatch):
    monkeypatch.delenv(PROGRESS_ENV, raising=False)
    stream = io.StringIO()
    with progress(total=3, desc="work", stream=stream, delay_s=0.0) as bar:
        for _ in range(3):
            bar.update(1)
    assert stream.getvalue() == ""


def test_terminal_gets_a_bar_and_env_can_silence_it(monkeypatch):
    monkeypatch.delenv(PROGRESS_ENV, raising=False)
    assert progress_enabled(stream=_Tty()) is True
    monkeypatch.setenv(PROGRESS_ENV, "0")
    assert progress_enabled(stream=_Tty()) is False
    monkeypatch.setenv(PROGRESS_ENV, "1")
    assert progress_enabled(stream=io.StringIO()) is True
    # The caller's explicit choice wins over the environment.
    assert progress_enabled(False, stream=_Tty()) is False


def test_forced_bar_draws_only_after_the_delay(monkeypatch):
    monkeypatch.delenv(PROGRESS_ENV, raising=False)
    quick = io.StringIO()
    with progress(total=2, desc="quick", enabled=True, stream=quick, delay_s=5.0) as bar:
        bar.update(2)
    assert quick.getvalue() == "", "work shorter than the delay must not flash a bar"

    slow = io.StringIO()
    with progress(total=2, desc="slow", enabled=True, stream=slow, delay_s=0.05) as bar:
        time.sleep(0.15)
        bar.update(1)
        bar.update(1)
    assert "slow" in slow.getvalue()


@pytest.mark.parametrize("value", ["on", "yes", "TRUE"])
def test_env_spellings(monkeypatch, value):
    monkeypatch.setenv(PROGRESS_ENV, value)
    assert progress_enabled(stream=io.StringIO()) is True
