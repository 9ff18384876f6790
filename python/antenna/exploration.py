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

import functools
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
    """The resting beam's height at ``CONTACT_ARC_M`` and attitude 0 (the first tap's).

    Parameters
    ----------
    config : antenna.Config, optional
        The antenna (the paper's when None); its objects are left out.

    Returns
    -------
    float
        The height (m): the *ground* of the heights z and z^e of Tables 7-8.
    """
    twin = antenna.Twin((config or antenna.Config()).updated({"objects": []}))
    return float(twin.point_position(CONTACT_ARC_M)[2])


def slotted_cylinder(ground_m: float, shift_m: float = 0.0) -> dict[str, Any]:
    """The object of Fig. 10b, standing where the sweeps meet it.

    Vertical, its surface where the beam's line meets it at ``CONTACT_ARC_M`` and
    ``CONTACT_AZIMUTH_RAD``, the slot 57-67 mm above the ground.

    Parameters
    ----------
    ground_m : float
        The ground's height (m), :func:`ground_height_m`.
    shift_m : float, default 0.0
        How far it is moved along the sweep (m).

    Returns
    -------
    dict
        The object, as :func:`antenna.objects.slotted_cylinder` makes it.
    """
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
    """Where a trial's object stands: moved by up to 5 mm along the sweep, set by the seed.

    Parameters
    ----------
    seed : int
        The trial's seed.

    Returns
    -------
    float
        The shift along the sweep (m), uniform in [-5, 5] mm.
    """
    return float(np.random.default_rng(seed + 104729).uniform(-0.005, 0.005))


@dataclass
class Trial:
    """One exploration of the slotted cylinder (:func:`explore`): what the task found.

    Parameters
    ----------
    step : str
        The height step, ``"20mm"`` or ``"10mm"``.
    mode : str
        The control mode.
    seed : int
        The trial's seed (sensor noise and the object's shift).
    z_mm, ze_mm : numpy.ndarray
        Per tap (touched or lost), the true and the estimated heights above the ground (mm;
        NaN when unknown).
    arc_m, true_arc_m : numpy.ndarray
        Per tap, eq. (18)'s x_c and the twin's arc length of the contact (m).
    points_m, true_points_m : numpy.ndarray
        The contacted points, estimated and true (world, m), shape (taps, 3).
    missed : list of int
        The taps that met nothing.
    stop_reason : str or None
        Why the task stopped early, or None.
    finished : bool
        Whether the task ran to its end.
    simulated_s : float
        The simulated time the exploration took (s).
    grooves_mm : list of tuple of float
        The grooves the profile found, (bottom, top) above the ground (mm).
    slot_found : bool
        Exactly one groove, at the slot's heights (:func:`slot_found`).
    tip_m : numpy.ndarray
        The true tip's trajectory, every ``TRAJECTORY_EVERY`` ticks (world, m), shape (n, 3).
    ground_m : float
        The object's ground (m).
    run : antenna.Run, optional
        The whole run (the engine's states and the twin's truth), when asked for.
    """

    step: str
    mode: str
    seed: int
    z_mm: FloatArray
    ze_mm: FloatArray
    arc_m: FloatArray
    true_arc_m: FloatArray
    points_m: FloatArray
    true_points_m: FloatArray
    missed: list[int]
    stop_reason: str | None
    finished: bool
    simulated_s: float
    grooves_mm: list[tuple[float, float]]
    slot_found: bool
    tip_m: FloatArray
    ground_m: float
    run: antenna.Run | None = field(default=None, repr=False)

    @property
    def step_differences_mm(self) -> FloatArray:
        """Height differences of consecutive taps that both touched (a lost or missed tap
        between two others leaves two steps, not one step of twice the size)."""
        d = np.diff(self.z_mm)
        return d[np.isfinite(d)]

    @property
    def abs_errors_mm(self) -> FloatArray:
        """|z - z^e| of the taps whose both heights are known (mm)."""
        e = np.abs(self.z_mm - self.ze_mm)
        return e[np.isfinite(e)]


# The first vibration mode's period (s): 2 pi / 16.4 rad/s (eq. 2).
FIRST_MODE_PERIOD_S = 2.0 * np.pi / 16.4

#: How a tap is made and read (the `exploration` section's keys over the configuration's own).
#: - ``careful`` (the task's defaults): after the detection and the press, 1 s for the impact's
#:   ringing to fade, then 3 s of wrench averaged for eq. (18); about 7 s a tap.
#: - ``paper`` (section 6.4): the antenna taps, and eq. (18) reads the measurements around the
#:   detected contact, here the press and the one period of the first mode right after it
#:   (the ringing of that mode averages out over its period); then it retracts and jumps the
#:   next height step. About 3.5 s a tap: a beam left ringing by a move keeps ringing into the
#:   next approach, as on the bench. The jumps are aimed with the object's distance measured
#:   before the experiment, as the paper measured its setup ("the ground of the object, the
#:   position of the slot and its thickness are measured before doing the experiments"): eq.
#:   (18) from one period scatters by centimetres (the paper: "about 2 cm"), and jumps aimed with
#:   its readings drift by some per cent of their rise, where the paper's stayed regular.
#: - ``fast`` (beyond the paper): touch taps (the task's ``tapping = "touch"``): the point is read
#:   from the dynamic observer during the brief contact, at the object's measured distance, and
#:   the antenna retracts at once, stepping to the next height in the same move. The sweep starts
#:   0.2 rad short of the object and meets it two thirds into a 0.5 s sweep (about 1 rad/s, as
#:   the paper's approach); the retract takes 0.35 s; the next approach waits only for the
#:   detector to re-arm, so the rate is what the beam's damping allows.
PROTOCOLS: dict[str, dict[str, Any]] = {
    "careful": {},
    "paper": {"hold_settle_s": 0.0, "hold_average_s": FIRST_MODE_PERIOD_S, "aim_arc_m": CONTACT_ARC_M},
    "fast": {
        "tapping": "touch",
        "aim_arc_m": CONTACT_ARC_M,
        "start_azimuth_rad": CONTACT_AZIMUTH_RAD - 0.2,
        "end_azimuth_rad": CONTACT_AZIMUTH_RAD + 0.1,
        "approach_duration_s": 0.5,
        "retract_duration_s": 0.35,
        "settle_s": 0.3,
    },
}
#: The twin's physics: ``ideal`` (the paper's finite-element model, the default configuration)
#: and ``lab`` (``config/paper-lab.toml``: friction, Hertzian contact, the structure's band noise,
#: the acquisition's delay; each value with its source in the file).
PROFILES = ("ideal", "lab")


def profile_config(profile: str) -> antenna.Config:
    """A profile's configuration, its detectors' thresholds calibrated on it.

    As the paper calibrated its own on its bench (:func:`antenna.contact.calibrate_thresholds`).

    Parameters
    ----------
    profile : {"ideal", "lab"}
        The twin's physics (:data:`PROFILES`).

    Returns
    -------
    antenna.Config
        The calibrated configuration (computed once per profile, then cached).

    Raises
    ------
    antenna.InputError
        On an unknown profile.
    """
    _check_profile(profile)
    return _calibrated(profile)


def _check_profile(profile: str) -> None:
    if profile not in PROFILES:
        raise antenna.InputError(f"profile must be one of {PROFILES}, got {profile!r}")


@functools.cache
def _calibrated(profile: str) -> antenna.Config:
    from antenna import contact

    base = antenna.Config.paper_lab() if profile == "lab" else antenna.Config()
    return base.updated({"detection": {"thresholds": contact.calibrate_thresholds(base)}})


def exploration_config(profile: str, protocol: str = "paper") -> antenna.Config:
    """The configuration the explorations of a profile run on.

    The laboratory's thresholds are calibrated as the paper's were, on free movements under
    complete control plus half, but on the free movements of this task: its approaches,
    retracts and steps with no object (the approach sweeps faster than Fig. 7's moves, and the
    structure's noise rides on it). The ideal twin keeps the configuration's thresholds, the
    paper's (its finite-element runs used the experiments' own, section 6.3), except for the
    fast taps, which sweep faster and leave more ringing.

    Parameters
    ----------
    profile : {"ideal", "lab"}
        The twin's physics (:data:`PROFILES`).
    protocol : str, default "paper"
        The protocol whose approaches calibrate the thresholds (:data:`PROTOCOLS`).

    Returns
    -------
    antenna.Config
        The configuration (computed once, then cached).

    Raises
    ------
    antenna.InputError
        On an unknown profile or protocol.
    """
    _check_profile(profile)
    if protocol not in PROTOCOLS:
        raise antenna.InputError(f"protocol must be one of {sorted(PROTOCOLS)}, got {protocol!r}")
    # The careful and the paper's protocols sweep alike: both take the paper's calibration.
    return _exploration_calibrated(profile, "fast" if protocol == "fast" else "paper")


@functools.cache
def _exploration_calibrated(profile: str, protocol: str) -> antenna.Config:
    if profile == "ideal" and protocol != "fast":
        return antenna.Config()
    base = antenna.Config.paper_lab() if profile == "lab" else antenna.Config()
    return base.updated({"detection": {"thresholds": calibrate_thresholds(base, protocol=protocol)}})


def free_approach_peaks(config: antenna.Config, step: str, seed: int, protocol: str = "paper") -> FloatArray:
    """The detectors' largest signals over the approaches of an exploration with no object.

    Under complete control; every approach sweeps to its end and times out.

    Parameters
    ----------
    config : antenna.Config
        The antenna.
    step : str
        The height step, ``"20mm"`` or ``"10mm"``.
    seed : int
        The sensor noise's seed.
    protocol : str, default "paper"
        How the taps are made (:data:`PROTOCOLS`).

    Returns
    -------
    numpy.ndarray
        The largest r, dr, s and ds, shape (4,).
    """
    cfg = config_for(step, "complete", seed, config, protocol)
    run = antenna.Twin(cfg).run(MAX_SECONDS, explore=True)
    phase = run.states["task_phase"].astype(np.int64) - 1
    approach = phase == run.report["phase_names"].index("approach")
    peaks: FloatArray = np.asarray(run.states["detector_signals"][approach], dtype=np.float64).max(axis=0)
    return peaks


def calibrate_thresholds(
    config: antenna.Config, seeds: tuple[int, ...] | None = None, margin: float = 0.5, protocol: str = "paper"
) -> list[float]:
    """Thresholds from this task's free approaches: the largest signal plus a margin.

    Over both height steps under complete control, on the calibration seeds that no
    evaluation uses; ds takes dr's threshold (section 6.3).

    Parameters
    ----------
    config : antenna.Config
        The antenna.
    seeds : tuple of int, optional
        The seeds (:data:`antenna.contact.CALIBRATION_SEEDS` when None).
    margin : float, default 0.5
        The margin over the largest signal (0.5: plus 50 %).
    protocol : str, default "paper"
        How the taps are made (:data:`PROTOCOLS`).

    Returns
    -------
    list of float
        The thresholds of r, dr, s and ds.
    """
    from concurrent.futures import ThreadPoolExecutor

    from antenna import contact

    seeds = contact.CALIBRATION_SEEDS if seeds is None else seeds
    jobs = [(step, s) for step in STEPS_MM for s in seeds]
    with ThreadPoolExecutor() as pool:
        peaks = np.array(list(pool.map(lambda j: free_approach_peaks(config, j[0], j[1], protocol), jobs)))
    return contact.thresholds_from_peaks(peaks, margin)


def config_for(
    step: str, mode: str, seed: int, base: antenna.Config | None = None, protocol: str = "careful"
) -> antenna.Config:
    """The configuration of one exploration: the step, the mode, the seed and the protocol.

    Parameters
    ----------
    step : str
        The height step, ``"20mm"`` (5 taps) or ``"10mm"`` (10 taps).
    mode : str
        The control mode.
    seed : int
        The sensor noise's seed.
    base : antenna.Config, optional
        The antenna (the paper's, ideal profile, when None).
    protocol : str, default "careful"
        How the taps are made (:data:`PROTOCOLS`).

    Returns
    -------
    antenna.Config
        The configuration.

    Raises
    ------
    antenna.InputError
        On an unknown protocol.
    """
    if protocol not in PROTOCOLS:
        raise antenna.InputError(f"protocol must be one of {sorted(PROTOCOLS)}, got {protocol!r}")
    return (base or antenna.Config()).updated(
        {
            "control": {"mode": mode},
            "sensors": {"force_torque": {"seed": seed}},
            "exploration": {"height_step_m": STEPS_MM[step] / 1e3, "points": POINTS[step], **PROTOCOLS[protocol]},
        }
    )


def slot_found(grooves_mm: list[tuple[float, float]]) -> bool:
    """Whether the profile found the slot: one groove, within the true slot +- the tolerance.

    Parameters
    ----------
    grooves_mm : list of tuple of float
        The grooves found, (bottom, top) above the ground (mm).

    Returns
    -------
    bool
        True for exactly one groove within ``SLOT_MM`` +- ``SLOT_TOLERANCE_MM``.
    """
    lo, hi = SLOT_MM[0] - SLOT_TOLERANCE_MM, SLOT_MM[1] + SLOT_TOLERANCE_MM
    return len(grooves_mm) == 1 and lo <= grooves_mm[0][0] and grooves_mm[0][1] <= hi


def explore(
    step: str = "10mm",
    mode: str = "complete",
    seed: int = 0,
    config: antenna.Config | None = None,
    keep_run: bool = False,
    log: str | Path | None = None,
    protocol: str = "careful",
) -> Trial:
    """One exploration of the slotted cylinder by the engine's task (see the module's docs).

    Parameters
    ----------
    step : str, default "10mm"
        The height step, ``"20mm"`` (5 taps) or ``"10mm"`` (10 taps).
    mode : str, default "complete"
        The control mode.
    seed : int, default 0
        The sensor noise's seed; it also moves the object (:func:`trial_shift_m`).
    config : antenna.Config, optional
        The antenna (the ideal profile when None).
    keep_run : bool, default False
        Keep the whole run in the result.
    log : str or pathlib.Path, optional
        Write every tick's state to this MCAP file (read it with :func:`antenna.read_log`).
    protocol : str, default "careful"
        How the taps are made (:data:`PROTOCOLS`).

    Returns
    -------
    Trial
        The taps, the profile's grooves and whether the slot was found.

    Raises
    ------
    antenna.InputError
        On an unknown step or protocol.
    """
    if step not in STEPS_MM:
        raise antenna.InputError(f"step must be one of {sorted(STEPS_MM)}, got {step!r}")
    cfg = config_for(step, mode, seed, config, protocol)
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
    # No sweep direction only when the task never swept (a fault at the start): then no point is
    # usable, and either direction profiles none.
    direction = report["sweep_direction"]
    min_depth_m = cfg.to_dict()["exploration"]["slot_min_depth_m"]
    prof = profile(points[usable], direction if direction is not None else 1.0, min_depth_m)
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
    """The figures of Tables 7-8 over trials of one step and mode.

    Parameters
    ----------
    trials : list of Trial
        Trials of one step and mode.

    Returns
    -------
    dict
        The first trial's heights (``z_mm``, ``ze_mm``); over all trials the step
        differences' mean and standard deviation about the nominal step (as the paper),
        |z - z^e|'s mean and standard deviation, ``slot_found_trials`` and ``trials``.

    Raises
    ------
    antenna.InputError
        When there are no trials.
    """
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
