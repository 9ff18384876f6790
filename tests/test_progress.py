"""The progress reporter (antenna._progress): one rewritten line on a terminal, a few plain lines
in a log, nothing when disabled."""

from __future__ import annotations

import io
import os
import pty
import subprocess
import sys

import pytest

from antenna._progress import progress


class FakeClock:
    """Seconds that pass only when the test says so: no test depends on the machine's speed."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_in_a_log_progress_is_at_most_a_dozen_plain_lines_without_carriage_returns() -> None:
    stream, clock = io.StringIO(), FakeClock()
    with progress(1000, "table5", unit="hits", stream=stream, clock=clock) as bar:
        for _ in range(1000):
            clock.now += 0.005  # 5 s in all: only the tenths of the work make lines
            bar.update()
    text = stream.getvalue()
    lines = text.splitlines()
    assert "\r" not in text
    # The first line, one per tenth (the tenth tenth is the last line), the last line.
    assert 2 <= len(lines) <= 11, lines
    assert lines[0] == "table5: 0/1000 hits"
    assert lines[-1].startswith("table5: 1000/1000 hits, ") and "took 5s" in lines[-1]
    assert all(line.startswith("table5: ") for line in lines)


def test_in_a_log_a_slow_run_writes_a_line_every_ten_seconds_with_the_time_left() -> None:
    stream, clock = io.StringIO(), FakeClock()
    with progress(100, "fig7", unit="runs", stream=stream, clock=clock) as bar:
        for _ in range(6):
            clock.now += 4.0  # a step every 4 s: 6 % of the work, a line every 10 s at most
            bar.update()
    lines = stream.getvalue().splitlines()
    # 24 s: the first line, lines at 12 s and 24 s (3 steps of 4 s reach 10 s), the last line.
    assert lines[1] == "fig7: 3/100 runs, 0.25/s, 6m28s left"
    assert len(lines) == 4, lines


def test_on_a_terminal_progress_rewrites_one_line_and_ends_it_once() -> None:
    master, slave = pty.openpty()
    clock = FakeClock()
    with os.fdopen(slave, "w") as stream:
        with progress(3, "demo", unit="runs", stream=stream, clock=clock) as bar:
            for _ in range(3):
                clock.now += 2.0
                bar.update()
    text = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # the other end is closed: all was read
            break
        if not chunk:
            break
        text += chunk
    os.close(master)
    out = text.decode()
    # The terminal turns the one newline into \r\n; every other \r starts a rewrite.
    assert out.count("\n") == 1 and out.endswith("\r\n"), repr(out)
    rewrites = out.split("\r")
    assert [r for r in rewrites if r.strip()][0].startswith("demo: 0/3 runs")
    assert "demo: 2/3 runs, 0.5/s, 2s left" in out
    assert "demo: 3/3 runs, 0.5/s, took 6s" in out


def test_progress_that_counts_failures_shows_them_beside_the_steps_done() -> None:
    stream, clock = io.StringIO(), FakeClock()
    with progress(10, "sweep move", unit="runs", stream=stream, clock=clock, failed=True) as bar:
        for _ in range(5):
            clock.now += 11.0  # a line per step: more than 10 s apart
            bar.update(2, failed=1)
    lines = stream.getvalue().splitlines()
    assert lines[0] == "sweep move: 0/10 runs, 0 failed"
    assert lines[1] == "sweep move: 2/10 runs, 1 failed, 0.18/s, 44s left"
    assert lines[-1] == "sweep move: 10/10 runs, 5 failed, 0.18/s, took 55s"


def test_disabled_progress_writes_nothing() -> None:
    stream = io.StringIO()
    with progress(10, "quiet", stream=stream, enabled=False) as bar:
        for _ in range(10):
            bar.update()
    assert stream.getvalue() == ""


def test_a_negative_total_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="at least 0"):
        progress(-1, "x")


def test_a_reproduction_run_into_a_log_reports_progress_in_plain_lines() -> None:
    # table5's progress used to be \r-rewritten into one 2,000-character line of a log.
    code = "from antenna.reproduce import load; load('table5')(trials=1)"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=600)
    assert "\r" not in run.stderr
    lines = [line for line in run.stderr.splitlines() if line.startswith("table5, complete control: ")]
    assert lines[0] == "table5, complete control: 0/4 hits"
    assert lines[-1].startswith("table5, complete control: 4/4 hits")
