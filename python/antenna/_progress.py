"""Progress of a long run, on stderr: ``with progress(total, "table5") as bar: bar.update()``.

On a terminal it is one line rewritten with ``\\r``: done/total, the rate and the time left (and,
when asked, how many of the steps failed).
Elsewhere (a log, a pipe, CI) it writes plain lines, at most one per tenth of the work or per
10 s, never ``\\r``, so a log stays readable. Disabled, it writes nothing.

Hand-written, not tqdm: the core wheel depends on numpy only, and this needs some 60 lines.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from types import TracebackType
from typing import TextIO

__all__ = ["Progress", "progress"]

# Plain lines: one whenever this fraction of the work or this many seconds passed since the last.
LINE_FRACTION = 0.1
LINE_SECONDS = 10.0
# A terminal's line is rewritten at most this often, so a fast loop does not flood it.
REWRITE_SECONDS = 0.1


def _duration(seconds: float) -> str:
    seconds = max(0, round(seconds))
    minutes, s = divmod(seconds, 60)
    return f"{minutes}m{s:02d}s" if minutes else f"{s}s"


class Progress:
    """A progress reporter; make one with :func:`progress`.

    Parameters
    ----------
    total
        How many steps the work has (at least 0).
    label
        What is running, the start of every line (for example ``"table5, complete control"``).
    unit
        What a step is, after the counts (for example ``"hits"``).
    enabled
        False writes nothing.
    stream
        Where to write; ``sys.stderr`` when None. Rewritten in place when it is a terminal.
    clock
        Seconds, monotonic; ``time.monotonic`` when None (tests pass their own).
    failed
        Count the steps that failed too (``update(failed=...)``), shown after the counts.

    Raises
    ------
    ValueError
        When ``total`` is negative.
    """

    def __init__(
        self,
        total: int,
        label: str,
        *,
        unit: str = "",
        enabled: bool = True,
        stream: TextIO | None = None,
        clock: Callable[[], float] | None = None,
        failed: bool = False,
    ) -> None:
        if total < 0:
            raise ValueError(f"a progress total must be at least 0, got {total}")
        self.total = total
        self.label = label
        self.unit = unit
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock or time.monotonic
        self.done = 0
        self.count_failed = failed
        self.failed = 0
        isatty = getattr(self.stream, "isatty", None)
        self.terminal = bool(isatty is not None and isatty())
        self._start = self.clock()
        self._last_time = self._start
        self._last_done = 0
        self._width = 0
        self._closed = False

    def text(self) -> str:
        """The current line: label, done/total, and once a step is done, the rate and time left.

        Returns
        -------
        str
            For example ``"table5: 12/40 hits, 0.8/s, 35s left"``, or counting failures
            ``"sweep: 12/40 runs, 1 failed, 0.8/s, 35s left"``.
        """
        unit = f" {self.unit}" if self.unit else ""
        line = f"{self.label}: {self.done}/{self.total}{unit}"
        if self.count_failed:
            line += f", {self.failed} failed"
        elapsed = self.clock() - self._start
        if self.done and elapsed > 0:
            rate = self.done / elapsed
            line += f", {rate:.2g}/s" if rate < 10 else f", {rate:.0f}/s"
            if self.done < self.total:
                line += f", {_duration((self.total - self.done) / rate)} left"
            else:
                line += f", took {_duration(elapsed)}"
        return line

    def _write(self, final: bool = False) -> None:
        line = self.text()
        if self.terminal:
            # Pad over the longer line it rewrites.
            self.stream.write("\r" + line.ljust(self._width) + ("\n" if final else ""))
            self._width = len(line)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        self._last_time, self._last_done = self.clock(), self.done

    def start(self) -> Progress:
        """Write the first line (nothing done yet).

        Returns
        -------
        Progress
            Itself, for ``with``.
        """
        if self.enabled:
            self._write()
        return self

    def update(self, steps: int = 1, failed: int = 0) -> None:
        """Count ``steps`` more steps done and write the line when it is time to.

        Parameters
        ----------
        steps
            Steps finished since the last call.
        failed
            How many of them failed (counted when the reporter counts failures).
        """
        self.done = min(self.total, self.done + steps)
        self.failed += failed
        if not self.enabled or self._closed or self.done == self.total:
            return
        since = self.clock() - self._last_time
        if self.terminal:
            due = since >= REWRITE_SECONDS
        else:
            due = self.done - self._last_done >= LINE_FRACTION * self.total or since >= LINE_SECONDS
        if due:
            self._write()

    def close(self) -> None:
        """Write the last line (on a terminal, end it) once; later calls do nothing."""
        if self.enabled and not self._closed:
            self._write(final=True)
        self._closed = True

    def __enter__(self) -> Progress:
        return self.start()

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, traceback: TracebackType | None
    ) -> None:
        self.close()


def progress(
    total: int,
    label: str,
    *,
    unit: str = "",
    enabled: bool = True,
    stream: TextIO | None = None,
    clock: Callable[[], float] | None = None,
    failed: bool = False,
) -> Progress:
    """A progress reporter for ``total`` steps, used as ``with progress(...) as bar: bar.update()``.

    Parameters
    ----------
    total
        How many steps the work has.
    label
        What is running, the start of every line.
    unit
        What a step is (``"hits"``, ``"runs"``), shown after the counts.
    enabled
        False makes it silent (a reproduction's ``progress=False``).
    stream
        Where to write; stderr when None.
    clock
        Seconds, monotonic; for tests.
    failed
        Count failed steps too: ``update(steps, failed=n)``, shown as ``"n failed"``.

    Returns
    -------
    Progress
        The reporter; entering it writes the first line, leaving it the last.

    Raises
    ------
    ValueError
        When ``total`` is negative.
    """
    return Progress(total, label, unit=unit, enabled=enabled, stream=stream, clock=clock, failed=failed)
