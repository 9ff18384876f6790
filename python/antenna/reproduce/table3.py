"""Table 3: the inner loops' controllers of eq. (4), designed from Table 2 and p = -60.

The algebraic pole placement (see ``antenna_core::control::inner``) puts the four closed-loop
poles of each motor loop and the two zeros of C1 at -60 rad/s, which also gives the closed loop
M(s) = 1 / (1 + s/60)^2 of eq. (5)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import antenna
from antenna import plots
from antenna._engine import inner_loop_gains
from antenna.logs import write_runs
from antenna.reproduce._result import Reproduction, check_arguments, drawn

if TYPE_CHECKING:
    from matplotlib.figure import Figure

NAME = "table3"
TITLE = "Table 3: the inner loops' controllers of eq. (4), from Table 2 and p = -60 rad/s"

KEYS = ("a0", "a1", "a2", "b0", "b1", "h")
MOTORS = ("theta1", "theta2")

# Table 3 of the paper; its "26,7000" for a0 of theta1 is read as 267,000.
PAPER = {
    "theta1": {"a0": 267_000.0, "a1": 8900.0, "a2": 74.2, "b0": 8900.0, "b1": 347.0, "h": 235.1},
    "theta2": {"a0": 79_920.0, "a1": 2664.0, "a2": 22.2, "b0": 2664.0, "b1": 89.7, "h": 224.6},
}


def step_response(
    axis: int, config: antenna.Config, step_rad: float = 0.008, runs: dict[str, Any] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The motor's response on the twin (motor-only mode, Coulomb friction on) to a reference
    step at t = 10 ms.

    Parameters
    ----------
    axis
        0 for theta1 (azimuth), 1 for theta2 (attitude).
    config
        The antenna.
    step_rad
        The step's size (rad).
    runs
        When given, the run is put in it (to be logged).

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray]
        Times from the step (s) and the motor's angle (rad).
    """
    config = config.updated({"control": {"mode": "motor_only"}})
    twin = antenna.Twin(config)
    reference = np.zeros((400, 2, 3))
    reference[10:, axis, 0] = step_rad
    run = twin.run(reference=reference)
    if runs is not None:
        runs[f"step_{MOTORS[axis]}"] = run
    # The step is the reference of tick 10: the motor answers from the tick after.
    t = run.truth["time_s"] - 10 * twin.tick_s
    return t[11:], run.truth["theta_rad"][11:, axis]


def reproduce(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 1,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """Table 3's gains from the pole placement, and each motor loop's step on the twin.

    Parameters
    ----------
    out
        Folder for the step figure and the steps' MCAP log; nothing is written when None.
    seed, trials
        Unused (no noise in the gains, one step each); checked like every reproduction's.
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Unused: it takes a second.

    Returns
    -------
    Reproduction
        ``paper`` and ``ours``: a0, a1, a2, b0, b1, h of each motor; details:
        ``step_error_fraction`` and the configuration; the figure ``table3_step``.

    Raises
    ------
    ValueError
        When ``trials`` is below 1 or ``seed`` below 0.
    """
    check_arguments(seed=seed, trials=trials)
    config = antenna.Config()
    gains: list[dict[str, Any]] = [dict(inner_loop_gains(config, i)) for i in range(len(MOTORS))]
    ours = {m: {k: gains[i][k] for k in KEYS} for i, m in enumerate(MOTORS)}
    details: dict[str, Any] = {"config": config.to_dict()}
    print("Table 3: inner-loop controllers from Table 2 and p = -60 (closed loop 1/(1 + s/60)^2)")
    print(f"{'':>10}" + "".join(f"{k:>22}" for k in KEYS))
    for m in MOTORS:
        row = "".join(f"{PAPER[m][k]:>10.5g} /{ours[m][k]:>10.5g}" for k in KEYS)
        print(f"{m:>10}{row}   (paper / ours)")
    worst = max(abs(ours[m][k] - PAPER[m][k]) / PAPER[m][k] for m in MOTORS for k in KEYS)
    print(f"largest difference: {100 * worst:.2f} % (the paper rounds to 3-4 digits)")
    step_errors = {}
    runs: dict[str, Any] = {}
    responses = {}
    for i, m in enumerate(MOTORS):
        t, theta = step_response(i, config, runs=runs)
        model = 0.008 * (1.0 - (1.0 + 60.0 * t) * np.exp(-60.0 * t))
        step_errors[m] = float(np.abs(theta - model).max() / 0.008)
        responses[m] = (t, theta, model)
    details["step_error_fraction"] = step_errors
    print(
        "twin step response vs 1/(1 + s/60)^2 (8 mrad, Coulomb friction on): "
        + ", ".join(f"{m} {100 * e:.2f} %" for m, e in step_errors.items())
    )
    result = Reproduction(NAME, TITLE, PAPER, ours, details, drawn(lambda: {"table3_step": draw(responses)}, NAME))
    if out is not None:
        log = write_runs(Path(out) / "table3.mcap", runs, config, "Table 3: inner-loop steps")
        details["log"] = str(log)
        result.files.append(log)
        paths = result.save(out, formats)
        if paths:
            details["figure"] = str(paths[0])
        print(f"figure: {', '.join(map(str, paths)) or 'none'}")
    return result


def draw(responses: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]) -> Figure:
    """Each motor's step on the twin beside the closed loop M(s) of eq. (5).

    Parameters
    ----------
    responses
        By motor: times from the step (s), the twin's angle and the model's (rad).

    Returns
    -------
    Figure
        The figure.
    """
    fig, axes = plots.new_figure(1, 2, size=(10, 4))
    for ax, m in zip(axes[0], MOTORS, strict=True):
        t, theta, model = responses[m]
        ax.plot(1e3 * t, 1e3 * theta, lw=1.6, label="twin (Coulomb friction on)")
        ax.plot(1e3 * t, 1e3 * model, "--", lw=1.2, label="M(s) = 1/(1 + s/60)^2, eq. (5)")
        ax.set_xlabel("time from the step (ms)")
        ax.set_ylabel(f"{m} (mrad)")
        ax.set_title(f"Table 3's {m} loop: an 8 mrad reference step")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="lower right")
    return fig
