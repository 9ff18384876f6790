"""Closed-loop experiments with the engine's controller on the twin (section 3.2).

The engine drives the twin through the robot's runner (``Twin.run`` with a reference to
follow); this module sets up the paper's experiments and measures them from the run's record
(the engine's states and the twin's truth beside them):

- :func:`move`: a 45 degree tip move in 1.2 s (azimuthal, attitude or combined) under one
  control mode, with the residual vibration of the tip after it (Fig. 7's experiment);
- :func:`free_decay_damping`: the closed-loop damping ratios of the first two modes, from the
  free decay after a blow at the tip (the beam's deflection plays the optotrack).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

import antenna
from antenna import identification
from antenna._engine import joint_move

FloatArray = npt.NDArray[np.float64]

MODES = ("complete", "motor_only", "integer")
MOVEMENTS: dict[str, tuple[float, float]] = {
    "azimuthal": (np.pi / 4, 0.0),
    "attitude": (0.0, np.pi / 4),
    "combined": (np.pi / 4, np.pi / 4),
}
MOVE_START_S = 0.2
MOVE_DURATION_S = 1.2


@dataclass
class MoveResult:
    """One controlled move: its run and its residual vibration."""

    movement: str
    mode: str
    run: antenna.Run
    end_s: float
    residual_pp_mm: float
    settling_s: float | None


def tip_peak_to_peak_mm(run: antenna.Run, start_s: float, stop_s: float) -> float:
    """Largest peak-to-peak excursion of any world coordinate of the true tip in [start, stop] s."""
    t = run.truth["time_s"]
    window = (t >= start_s) & (t <= stop_s)
    tip = run.truth["tip_position_m"][window]
    return float(1e3 * (tip.max(axis=0) - tip.min(axis=0)).max())


def settling_time_s(run: antenna.Run, end_s: float, band_mm: float = 1.0) -> float | None:
    """Time after ``end_s`` from which the true tip stays within ``band_mm`` of where it ends (the
    mean of the last 0.2 s); None when it is still outside in that last 0.2 s."""
    t = run.truth["time_s"]
    tip = run.truth["tip_position_m"]
    final = tip[-200:].mean(axis=0)
    distance = 1e3 * np.linalg.norm(tip - final, axis=1)
    outside = np.nonzero((distance > band_mm) & (t >= end_s))[0]
    if len(outside) == 0:
        return 0.0
    if t[outside[-1]] >= t[-200]:
        return None
    return float(t[outside[-1]] - end_s)


def move(
    movement: str,
    mode: str,
    config: antenna.Config | None = None,
    hold_s: float = 2.1,
) -> MoveResult:
    """The paper's 45 degree move in 1.2 s under ``mode`` (complete, motor_only, integer)."""
    if movement not in MOVEMENTS:
        raise antenna.InputError(f"movement must be one of {sorted(MOVEMENTS)}, got {movement!r}")
    if mode not in MODES:
        raise antenna.InputError(f"mode must be one of {MODES}, got {mode!r}")
    config = (config or antenna.Config()).updated({"control": {"mode": mode}})
    twin = antenna.Twin(config)
    end_s = MOVE_START_S + MOVE_DURATION_S
    ticks = int(round((end_s + hold_s) / twin.tick_s))
    reference = joint_move([0.0, 0.0], MOVEMENTS[movement], MOVE_DURATION_S, ticks, MOVE_START_S, twin.tick_s)
    run = twin.run(reference=reference)
    return MoveResult(
        movement=movement,
        mode=mode,
        run=run,
        end_s=end_s,
        residual_pp_mm=tip_peak_to_peak_mm(run, end_s + 0.3, end_s + 2.0),
        settling_s=settling_time_s(run, end_s),
    )


def blow_and_hold(
    mode: str, plane: int = 0, config: antenna.Config | None = None, impulse_n_s: float = 4e-4, seconds: float = 4.0
) -> tuple[antenna.Run, float, float]:
    """A blow at the tip in ``plane`` after 0.2 s at rest, the engine holding the antenna still in
    ``mode`` for ``seconds`` after it (one engine through the rest, the blow and the hold): the run
    after the blow, the tip's deflection in ``plane`` at rest before it (m), and the tick (s)."""
    config = (config or antenna.Config()).updated({"control": {"mode": mode}})
    twin = antenna.Twin(config)
    engine = antenna.Engine(config)
    rest = float(twin.run(0.2, engine=engine).truth["tip_deflection_m"][-1, plane])
    twin.apply_impulse(plane, config.to_dict()["beam"]["length_m"], impulse_n_s)
    return twin.run(seconds, engine=engine), rest, twin.tick_s


def free_decay(
    mode: str, plane: int = 0, config: antenna.Config | None = None, impulse_n_s: float = 4e-4, seconds: float = 4.0
) -> tuple[FloatArray, float]:
    """The tip deflection in ``plane`` (m, from rest) after a blow at the tip, the engine
    holding the antenna still in ``mode`` (one engine through the rest, the blow and the decay);
    and the tick."""
    run, rest, tick_s = blow_and_hold(mode, plane, config, impulse_n_s, seconds)
    return run.truth["tip_deflection_m"][:, plane] - rest, tick_s


def free_decay_damping(mode: str, plane: int = 0, config: antenna.Config | None = None) -> dict[str, float]:
    """Closed-loop natural frequencies and damping ratios of modes 1 and 2, identified from the
    free decay after a blow at the tip.

    Mode 1 is read from the first 1.2 s (with complete control it is gone after that; a lightly
    damped one over the whole record), mode 2 from 0.3 s on (after the blow's highest modes
    have died out)."""
    seconds = 4.0
    x, tick = free_decay(mode, plane, config, seconds=seconds)
    w1, z1 = identification.damped_mode(x, tick, (6.0, 40.0), (0.05, 1.2))
    if z1 < 0.05:
        # A lightly damped first mode hardly decays in 1.2 s: read it over the whole record.
        w1, z1 = identification.damped_mode(x, tick, (6.0, 40.0), (0.05, seconds - 0.2))
    w2, z2 = identification.damped_mode(x, tick, (60.0, 160.0), (0.3, seconds - 0.2))
    return {"omega1": w1, "zeta1": z1, "omega2": w2, "zeta2": z2}
