"""The paper's 45 degree azimuthal move in 1.2 s on the twin, in closed loop (``python -m antenna move``).

The engine's controller drives the twin twice: with motor control only (the paper's standard
baseline) and with complete control (inner loops plus the fractional-order vibration-damping
loop). It shows what the beam does, what the force/torque sensor reads and where the tip
goes, and writes a figure and a summary.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import antenna
from antenna import plots
from antenna.reproduce._result import drawn

if TYPE_CHECKING:
    from matplotlib.figure import Figure

MOVE_DEG = 45.0
MOVE_S = 1.2
START_S = 0.2
RUN_S = 3.5
MODES = ("motor_only", "complete")


def run(plant: str = "finite_element") -> tuple[dict[str, Any], dict[str, antenna.Run]]:
    """The move under motor control only and under complete control.

    Parameters
    ----------
    plant
        The twin's beam: ``"finite_element"`` or ``"modal"``.

    Returns
    -------
    tuple[dict[str, Any], dict[str, antenna.Run]]
        The summary (by mode: deflections in mm, torque, final azimuth, voltage; the beam's
        modes, wall time) and each mode's run.
    """
    config = antenna.Config().updated({"simulation": {"plant": plant}})
    runs: dict[str, antenna.Run] = {}
    wall = 0.0
    end_s = START_S + MOVE_S
    summary: dict[str, Any] = {"plant": plant, "move_deg": MOVE_DEG, "move_s": MOVE_S, "simulated_s": RUN_S}
    for mode in MODES:
        c = config.updated({"control": {"mode": mode}})
        twin = antenna.Twin(c)
        ticks = int(round(RUN_S / twin.tick_s))
        reference = antenna.joint_move([0.0, 0.0], [np.radians(MOVE_DEG), 0.0], MOVE_S, ticks, START_S, twin.tick_s)
        start = time.perf_counter()
        runs[mode] = r = twin.run(reference=reference)
        wall += time.perf_counter() - start
        truth, states = r.truth, r.states
        deflection = truth["tip_deflection_m"][:, 0]
        after = truth["time_s"] > end_s + 0.3
        summary[mode] = {
            "max_tip_deflection_mm": float(1e3 * np.abs(deflection).max()),
            "residual_vibration_mm": float(1e3 * np.abs(deflection[after]).max()),
            "max_coupling_torque_nm": float(np.abs(truth["coupling_torque_nm"][:, 0]).max()),
            "final_tip_azimuth_deg": float(np.degrees(truth["tip_angles_rad"][-1, 0])),
            "max_voltage_v": float(np.abs(states["voltage_v"]).max()),
        }
        summary["natural_frequencies_rad_s"] = twin.natural_frequencies()[:3].tolist()
    summary["wall_s"] = wall
    summary["real_time_factor"] = len(MODES) * RUN_S / wall
    return summary, runs


# Each mode its colour and line style in every panel.
STYLE = {"motor_only": {"color": "tab:red", "ls": "--"}, "complete": {"color": "tab:blue", "ls": "-"}}


def draw(runs: dict[str, antenna.Run]) -> Figure:
    """The move's tip azimuth, beam vibration, coupling torque and motor voltage by mode.

    Parameters
    ----------
    runs
        Each mode's run.

    Returns
    -------
    Figure
        The figure.
    """
    fig, axes = plots.new_figure(2, 2, size=(12, 7.5))
    for mode, r in runs.items():
        truth, states = r.truth, r.states
        t = truth["time_s"]
        label = mode.replace("_", " ")
        style = STYLE[mode]
        axes[0][0].plot(t, np.degrees(truth["tip_angles_rad"][:, 0]), label=f"tip azimuth, {label}", **style)
        axes[0][1].plot(t, 1e3 * truth["tip_deflection_m"][:, 0], lw=0.9, label=label, **style)
        axes[1][0].plot(t, states["coupling_torque_nm"][:, 0], lw=0.7, label=f"sensor, {label}", **style)
        axes[1][1].plot(t, states["voltage_v"][:, 0], lw=0.8, label=label, **style)
    complete = runs["complete"].truth
    motor = np.degrees(complete["theta_rad"][:, 0])
    axes[0][0].plot(complete["time_s"], motor, ":", color="k", label="motor angle, complete")
    axes[0][0].set_ylabel("azimuth (deg)")
    axes[0][0].set_title("A 45 degree azimuthal move in 1.2 s on the twin")
    axes[0][1].set_ylabel("tip deflection, azimuthal plane (mm)")
    axes[0][1].set_title("Beam vibration")
    axes[1][0].set_ylabel(r"coupling torque $\Gamma_1$ (N m)")
    axes[1][0].set_title("What the force/torque sensor reads")
    axes[1][1].set_ylabel("motor 1 voltage (V)")
    axes[1][1].set_title("The azimuth motor's command")
    for row in axes:
        for a in row:
            a.set_xlabel("time (s)")
            a.grid(True, alpha=0.3)
            a.legend(fontsize=8)
    return fig


def main(out: str | Path, plant: str = "finite_element", formats: Sequence[str] = ("png",)) -> dict[str, Any]:
    """``python -m antenna move``: the move in both modes, a figure and ``summary.json``.

    Parameters
    ----------
    out
        The folder; made first, so an unwritable one fails before the runs.
    plant
        The twin's beam: ``"finite_element"`` or ``"modal"``.
    formats
        Formats of ``move`` (png, pdf, svg).

    Returns
    -------
    dict[str, Any]
        :func:`run`'s summary with ``figure``, the figure's path (when drawn).

    Raises
    ------
    OSError
        When the folder or a file in it cannot be written.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"antenna {antenna.__version__}: a {MOVE_DEG:.0f} degree move in {MOVE_S} s, closed loop ({plant})")
    summary, runs = run(plant)
    figures = drawn(lambda: {"move": draw(runs)}, "move")
    written = [p for stem, f in figures.items() for p in plots.save(f, out / stem, formats)]
    figure = written[0] if written else None
    if figure is not None:
        summary["figure"] = str(figure)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"  beam modes        {', '.join(f'{w:.1f}' for w in summary['natural_frequencies_rad_s'])} rad/s")
    for mode in MODES:
        s = summary[mode]
        print(
            f"  {mode:>10}: max tip deflection {s['max_tip_deflection_mm']:5.1f} mm, "
            f"residual vibration {s['residual_vibration_mm']:5.2f} mm (0.3 s after the move on), "
            f"final tip azimuth {s['final_tip_azimuth_deg']:.2f} deg"
        )
    print(f"  {2 * RUN_S} s simulated in {summary['wall_s']:.3f} s ({summary['real_time_factor']:.0f} x real time)")
    print(f"  wrote {', '.join(map(str, written)) or 'no figure'} and {out / 'summary.json'}")
    return summary
