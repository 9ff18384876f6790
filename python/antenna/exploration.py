"""Exploring the slotted cylinder of the paper's Fig. 10b by tapping it (section 6.4).

The engine's exploration task (``antenna_core::exploration``) runs on the twin in the robot's
1 kHz loop (``Twin.run(explore=True)``): it sweeps the beam horizontally toward the object,
stops at the contact detection, presses a little, reads eq. (18) from the averaged wrench,
backs away, steps up by a height step and taps again. Everything here sets up the experiment
and reads what the task found.

The setup (the paper gives no distances): the cylinder (radius 30 mm, the 10 mm deep slot
57-67 mm above its ground) stands so that the beam touches it 0.74 m from the base (Table 6's
middle position) about 23 degrees into a 34 degree sweep. Its *ground*, the origin of the
heights z and z^e as in Tables 7-8, is the height of the resting, sagging beam there at
attitude 0, the first tap's; the solid reaches 20 mm below it. A trial's seed sets the sensor
noise and moves the object by up to 5 mm along the sweep, as the paper's ten experiments
differed.

A trial finds the slot when the profile (``antenna._engine.profile``, built from the estimated
points) reports exactly one groove, and the estimated heights of its points lie within the true
slot (57-67 mm) give or take ``SLOT_TOLERANCE_MM``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

import antenna
from antenna import objects
from antenna._engine import profile

FloatArray = npt.NDArray[np.float64]

STEPS_MM = {"20mm": 20.0, "10mm": 10.0}
POINTS = {"20mm": 5, "10mm": 10}
MODES = ("complete", "motor_only")
CONTACT_ARC_M = 0.74
CONTACT_AZIMUTH_RAD = 0.4
CYLINDER_RADIUS_M = 0.03
SLOT_MM = (57.0, 67.0)
SLOT_DEPTH_M = 0.01
# The solid below the ground (m): a tap at the ground must not hit the cylinder's bottom edge.
BELOW_GROUND_M = 0.02
SLOT_TOLERANCE_MM = 2.0
MAX_SECONDS = 300.0
# Decimation of the tip's trajectory kept for the figures.
TRAJECTORY_EVERY = 10


def ground_height_m(config: antenna.Config | None = None) -> float:
    """The resting beam's height at ``CONTACT_ARC_M`` and attitude 0 (the first tap's)."""
    twin = antenna.Twin((config or antenna.Config()).updated({"objects": []}))
    return float(twin.point_position(CONTACT_ARC_M)[2])


def slotted_cylinder(ground_m: float, shift_m: float = 0.0) -> dict[str, Any]:
    """The object of Fig. 10b, vertical, its surface where the beam's line meets it at
    ``CONTACT_ARC_M`` and ``CONTACT_AZIMUTH_RAD`` (moved ``shift_m`` along the sweep)."""
    az = CONTACT_AZIMUTH_RAD
    radial = np.array([np.cos(az), np.sin(az)])
    tangential = np.array([-np.sin(az), np.cos(az)])
    centre = CONTACT_ARC_M * radial + (CYLINDER_RADIUS_M + shift_m) * tangential
    bottom, top = (s / 1e3 + BELOW_GROUND_M for s in SLOT_MM)
    return objects.slotted_cylinder(
        [float(centre[0]), float(centre[1]), ground_m - BELOW_GROUND_M],
        radius_m=CYLINDER_RADIUS_M,
        length_m=0.16,
        slot_bottom_m=bottom,
        slot_top_m=top,
        slot_depth_m=SLOT_DEPTH_M,
    )


def trial_shift_m(seed: int) -> float:
    return float(np.random.default_rng(seed + 104729).uniform(-0.005, 0.005))


@dataclass
class Trial:
    step: str
    mode: str
    seed: int
    #: Per tap (touched or lost): true and estimated heights above the ground (mm; NaN when
    #: unknown), the estimated x_c and the true arc length (m).
    z_mm: FloatArray
    ze_mm: FloatArray
    arc_m: FloatArray
    true_arc_m: FloatArray
    #: World points, estimated and true (taps x 3, m).
    points_m: FloatArray
    true_points_m: FloatArray
    missed: list[int]
    stop_reason: str | None
    finished: bool
    simulated_s: float
    grooves_mm: list[tuple[float, float]]
    slot_found: bool
    #: Tip trajectory (every TRAJECTORY_EVERY ticks, n x 3, m) and the object's ground (m).
    tip_m: FloatArray
    ground_m: float
    #: The whole run (the engine's states and the twin's truth), when asked for.
    run: antenna.Run | None = field(default=None, repr=False)

    @property
    def step_differences_mm(self) -> FloatArray:
        z = self.z_mm[np.isfinite(self.z_mm)]
        return np.diff(z)

    @property
    def abs_errors_mm(self) -> FloatArray:
        e = np.abs(self.z_mm - self.ze_mm)
        return e[np.isfinite(e)]


def config_for(step: str, mode: str, seed: int, base: antenna.Config | None = None) -> antenna.Config:
    return (base or antenna.Config()).updated(
        {
            "control": {"mode": mode},
            "sensors": {"force_torque": {"seed": seed}},
            "exploration": {"height_step_m": STEPS_MM[step] / 1e3, "points": POINTS[step]},
        }
    )


def slot_found(grooves_mm: list[tuple[float, float]]) -> bool:
    """Exactly one groove, whose estimated heights lie within the true slot +- the tolerance."""
    lo, hi = SLOT_MM[0] - SLOT_TOLERANCE_MM, SLOT_MM[1] + SLOT_TOLERANCE_MM
    return len(grooves_mm) == 1 and lo <= grooves_mm[0][0] and grooves_mm[0][1] <= hi


def explore(
    step: str = "10mm",
    mode: str = "complete",
    seed: int = 0,
    config: antenna.Config | None = None,
    keep_run: bool = False,
    log: str | Path | None = None,
) -> Trial:
    """One exploration of the slotted cylinder (see the module's docs); with ``log``, every
    tick's state is written to that MCAP file (read it with :func:`antenna.read_log`)."""
    if step not in STEPS_MM:
        raise antenna.InputError(f"step must be one of {sorted(STEPS_MM)}, got {step!r}")
    cfg = config_for(step, mode, seed, config)
    ground = ground_height_m(cfg)
    twin = antenna.Twin(cfg)
    twin.add_object(slotted_cylinder(ground, trial_shift_m(seed)))
    run = twin.run(MAX_SECONDS, explore=True, log=log)
    report = run.report
    taps = run.taps
    nan3 = [np.nan] * 3
    points = np.array([p["position_m"] for p in taps], dtype=float).reshape(-1, 3)
    truth = np.array([p["truth"]["point_m"] if p["truth"] else nan3 for p in taps], dtype=float).reshape(-1, 3)
    arc = np.array([p["arc_length_m"] for p in taps], dtype=float)
    true_arc = np.array([p["truth"]["arc_length_m"] if p["truth"] else np.nan for p in taps], dtype=float)
    usable = np.array([p["outcome"] == "touched" and p["confident"] for p in taps], dtype=bool)
    usable &= np.isfinite(points).all(axis=1)
    prof = profile(points[usable], report["sweep_direction"], cfg.to_dict()["exploration"]["slot_min_depth_m"])
    grooves = [(1e3 * (g["bottom_m"] - ground), 1e3 * (g["top_m"] - ground)) for g in prof["grooves"]]
    return Trial(
        step=step,
        mode=mode,
        seed=seed,
        z_mm=1e3 * (truth[:, 2] - ground),
        ze_mm=1e3 * (points[:, 2] - ground),
        arc_m=arc,
        true_arc_m=true_arc,
        points_m=points,
        true_points_m=truth,
        missed=list(report["missed"]),
        stop_reason=report["stop_reason"],
        finished=bool(report["task_finished"]),
        simulated_s=report["ticks"] * twin.tick_s,
        grooves_mm=grooves,
        slot_found=slot_found(grooves),
        tip_m=np.asarray(run.truth["tip_position_m"][::TRAJECTORY_EVERY], dtype=float),
        ground_m=ground,
        run=run if keep_run else None,
    )


def summarise(trials: list[Trial]) -> dict[str, Any]:
    """The figures of Tables 7-8 over trials of one step and mode: the first trial's heights,
    and over all trials the step differences' mean and standard deviation (about the nominal
    step, as the paper), |z - z^e|'s mean and standard deviation, and the slot's count."""
    if not trials:
        raise antenna.InputError("no trials to summarise")
    step = STEPS_MM[trials[0].step]
    diffs = np.concatenate([t.step_differences_mm for t in trials])
    errs = np.concatenate([t.abs_errors_mm for t in trials])
    first = trials[0]
    return {
        "z_mm": [float(x) for x in first.z_mm],
        "ze_mm": [float(x) for x in first.ze_mm],
        "step_mean_mm": float(diffs.mean()) if diffs.size else None,
        "step_std_mm": float(np.sqrt(np.mean((diffs - step) ** 2))) if diffs.size else None,
        "abs_err_mean_mm": float(errs.mean()) if errs.size else None,
        "abs_err_std_mm": float(errs.std()) if errs.size else None,
        "slot_found_trials": int(sum(t.slot_found for t in trials)),
        "trials": len(trials),
    }
