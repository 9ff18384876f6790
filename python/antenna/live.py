"""A live view of a running engine: ``python -m antenna view [--prefix NAME] [--plot]``.

It subscribes to ``PREFIX/state`` over iceoryx2 and shows, ten times a second, a one-line
readout in the terminal (tick, mode, task phase, motor and tip angles, force, contact,
faults, samples lost), and with ``--plot`` a matplotlib window of the last seconds of the
tip angles, the motor angles and the four detector signals.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from typing import Any

import numpy as np

from antenna.ipc import AntennaState, StateSubscriber

__all__ = ["LiveHistory", "readout", "LivePlot", "main"]

_MODES = {0: "motor-only", 1: "complete", 2: "integer"}
_PHASES = [
    "none",
    "position",
    "settle",
    "arm",
    "approach",
    "press",
    "hold",
    "release",
    "retract",
    "step_up",
    "abort",
    "done",
    "stopped",
]
_CONTACT = {0: "free", 1: "detected", 2: "pressing"}


def readout(s: AntennaState, lost: int = 0) -> str:
    """One line describing a state, for the terminal readout.

    Parameters
    ----------
    s : AntennaState
        The state.
    lost : int, default 0
        The samples lost so far, shown at the end.

    Returns
    -------
    str
        Tick, time, mode, task phase, motor and tip angles, force, contact, taps and faults.
    """
    force = math.sqrt(sum(float(s.force_n[i]) ** 2 for i in range(3)))
    phase = _PHASES[s.task_phase] if s.task_phase < len(_PHASES) else f"phase {s.task_phase}"
    faults = []
    if s.fault_flags & 1:
        faults.append("controller")
    if s.fault_flags & 6:
        faults.append("saturated")
    if s.safety_fault:
        faults.append(f"safety {s.safety_fault}")
    if s.fault_flags & 16:
        faults.append("CUT")
    return (
        f"tick {s.tick:>8}  t {s.time_s:8.3f} s  {_MODES.get(s.control_mode, '?'):>10}  {phase:>8}  "
        f"theta [{math.degrees(s.encoder_rad[0]):7.2f} {math.degrees(s.encoder_rad[1]):7.2f}] deg  "
        f"tip [{math.degrees(s.tip_angles_rad[0]):7.2f} {math.degrees(s.tip_angles_rad[1]):7.2f}] deg  "
        f"|F| {1e3 * force:6.1f} mN  {_CONTACT.get(s.contact_state, '?'):>8}  taps {s.taps}  "
        f"faults {','.join(faults) or 'none'}  lost {lost}"
    )


class LiveHistory:
    """The last seconds of the signals the plot draws, as rings.

    Parameters
    ----------
    seconds : float, default 5.0
        How much history to keep (s).
    rate_hz : float, default 1000.0
        The states' rate (Hz).
    """

    def __init__(self, seconds: float = 5.0, rate_hz: float = 1000.0) -> None:
        n = max(1, int(seconds * rate_hz))
        self.time_s: deque[float] = deque(maxlen=n)
        self.tip_deg: deque[tuple[float, float]] = deque(maxlen=n)
        self.theta_deg: deque[tuple[float, float]] = deque(maxlen=n)
        self.detectors: deque[tuple[float, float, float, float]] = deque(maxlen=n)

    def add(self, s: AntennaState) -> None:
        """Append a state, dropping the oldest beyond the history's length.

        Parameters
        ----------
        s : AntennaState
            The state.
        """
        self.time_s.append(s.time_s)
        self.tip_deg.append((math.degrees(s.tip_angles_rad[0]), math.degrees(s.tip_angles_rad[1])))
        self.theta_deg.append((math.degrees(s.encoder_rad[0]), math.degrees(s.encoder_rad[1])))
        d = s.detector_signals
        self.detectors.append((d[0], d[1], d[2], d[3]))

    def arrays(self) -> dict[str, np.ndarray[Any, Any]]:
        """The history as arrays.

        Returns
        -------
        dict of str to numpy.ndarray
            ``time_s`` (n,), ``tip_deg`` and ``theta_deg`` (n, 2), ``detectors`` (n, 4).
        """
        return {
            "time_s": np.array(self.time_s),
            "tip_deg": np.array(self.tip_deg).reshape(-1, 2),
            "theta_deg": np.array(self.theta_deg).reshape(-1, 2),
            "detectors": np.array(self.detectors).reshape(-1, 4),
        }


class LivePlot:
    """A figure that redraws a :class:`LiveHistory`."""

    def __init__(self) -> None:
        from antenna.extras import require

        # A window of its own (the user asked for --plot): pyplot, on the user's backend.
        plt = require("matplotlib.pyplot", extra="plots", feature="view --plot")

        self.figure, (self.angles, self.signals) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        self.tip_lines = self.angles.plot([], [], "-", [], [], "-")
        self.theta_lines = self.angles.plot([], [], "--", [], [], "--")
        self.angles.set_ylabel("angle (deg)")
        self.angles.legend(["tip phi1", "tip phi2", "theta1", "theta2"], loc="upper left", fontsize=8)
        self.detector_lines = self.signals.plot(*([[], []] * 4))
        self.signals.set_ylabel("detector signal")
        self.signals.set_xlabel("time (s)")
        self.signals.legend(["|r|", "d|r|/dt", "|s|", "d|s|/dt"], loc="upper left", fontsize=8)

    def update(self, history: LiveHistory) -> None:
        """Redraw the figure from a history.

        Parameters
        ----------
        history : LiveHistory
            The signals to draw.
        """
        a = history.arrays()
        t = a["time_s"]
        if len(t) == 0:
            return
        for k, line in enumerate(self.tip_lines):
            line.set_data(t, a["tip_deg"][:, k])
        for k, line in enumerate(self.theta_lines):
            line.set_data(t, a["theta_deg"][:, k])
        for k, line in enumerate(self.detector_lines):
            line.set_data(t, a["detectors"][:, k])
        for ax in (self.angles, self.signals):
            ax.relim()
            ax.autoscale_view()
        self.angles.set_xlim(t[0], max(t[-1], t[0] + 1e-3))


def main(prefix: str = "antenna", plot: bool = False, seconds: float | None = None, wait_s: float = 10.0) -> int:
    """Show the engine under ``prefix`` until it stops publishing (or ``seconds`` pass).

    Parameters
    ----------
    prefix : str, default "antenna"
        The services' prefix.
    plot : bool, default False
        Also draw a matplotlib window of the last seconds.
    seconds : float, optional
        Stop after this long (s); without it, when the engine stops publishing.
    wait_s : float, default 10.0
        How long to wait for an engine to appear (s).

    Returns
    -------
    int
        The exit status: 0, or 2 when no engine was found.
    """
    # The window first: a missing plots extra is said before the wait for an engine.
    figure = LivePlot() if plot else None
    try:
        subscriber = StateSubscriber.open(prefix, buffer=4096, wait_s=wait_s)
    except TimeoutError as e:
        print(f"antenna view: {e}", file=sys.stderr)
        return 2
    history = LiveHistory()
    if figure is not None:
        import matplotlib.pyplot as plt

        plt.ion()
    start = time.monotonic()
    last: AntennaState | None = None
    quiet_since = time.monotonic()
    tty = sys.stdout.isatty()
    with subscriber:
        while seconds is None or time.monotonic() - start < seconds:
            states = subscriber.drain()
            for s in states:
                history.add(s)
            if states:
                last = states[-1]
                quiet_since = time.monotonic()
                line = readout(last, subscriber.lost)
                print(("\r" + line) if tty else line, end="" if tty else "\n", flush=True)
            elif time.monotonic() - quiet_since > 2.0 and not subscriber.publisher_connected():
                break
            if figure is not None:
                import matplotlib.pyplot as plt

                figure.update(history)
                plt.pause(0.1)
            else:
                time.sleep(0.1)
    if tty:
        print()
    print(f"antenna view: {subscriber.received} states, {subscriber.lost} lost")
    return 0
