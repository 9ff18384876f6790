"""Contact experiments on the twin (sections 4.2-4.3, 5.2-5.3 and 6.3 of the paper).

- :func:`hit`: the antenna moves 45 degrees in azimuth in 1.2 s, in the horizontal plane, and
  hits a cylinder whose axis is tilted ``orientation_deg`` from the horizontal (90: vertical,
  hit square on). The hit is the engine's exploration task with one tap and the press settings
  of :data:`PRESS` (the robot's code path, on the twin): its approach is the 45 degree move; at
  the first ``dr`` detection the move stops, the control switches to the motor loops and the
  antenna presses a little further; in the quasi-static hold that follows, eq. (18) reads where
  along the beam the contact is from the mean wrench; then the task backs away and ends. The
  four detectors run on the sensor stream throughout, as on the robot. A hit that only times
  the detectors (``estimate_point=False``, Tables 5 and 9) is stopped by
  :data:`DELAY_STOP_DETECTOR` instead, so that every detector is timed on the same move.
- :func:`calibrate_thresholds`: the paper's rule, the largest value of each detector's signal
  in free movements under complete control plus 50 %, on seeds kept for calibration.
- :func:`free_movement_signals`: a free movement's detector signals, for the calibration and
  for counting false detections.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

import antenna
from antenna import control, objects

FloatArray = npt.NDArray[np.float64]

DETECTORS = ("r", "dr", "s", "ds")
CALIBRATION_SEEDS = tuple(range(1000, 1010))
# The azimuth at which the rigid beam would reach the cylinder's axis (rad): 40 degrees into the
# 45 degree move, as the antenna decelerates (the motor at about 0.9 rad/s). The paper does not
# give its approach speed; the residual detector's delay grows as the approach slows (7 ms at
# 1.2 rad/s, 12 ms at 0.9 rad/s, 40 ms at 0.6 rad/s, square on), the derivative detectors'
# stays within a few milliseconds.
CONTACT_AZIMUTH_RAD = np.radians(40.0)
CYLINDER_RADIUS_M = 0.02
# The detector that stops a hit timing the detectors: the slowest, so that r, dr and ds fire on
# the move itself (as the paper's hits moved on through the contact), not on the slow press that
# a first detection would start; s then stops the move at its own detection.
DELAY_STOP_DETECTOR = "s"
# The task's settings for a hit (the `exploration` section of the configuration): one tap, the
# approach being the 45 degree move in 1.2 s, stopped at the first dr detection. After the
# detection the antenna presses on at 0.1 rad/s until the contact's torque exceeds the task's
# `press_torque_nm` (0.022 N m, 90 times the sensor's resolution) or the deflection the contact
# force implies reaches 8 % of the length (the paper's linear range is 10 %), reading the mean
# wrench of 100 ms windows; then it holds: 1 s for the impact's vibration to fade, then 3 s of
# wrench averaged for eq. (18) (the force noise of 0.015 N per sample falls to 0.3 mN, about 1 %
# of a contact force at 95 cm), reading forces down to 5 mN (half the Mini40's resolution,
# through the average). The torque is the task's: 0.03 N m, which an earlier Python loop pressed
# to, lies beyond the runtime's 10 % deflection limit (its bound, l^2/(3 EI) = 3.4 m per N m of
# base torque, reaches 98 mm at 0.029 N m), so on the robot's path a hit at 74 cm would abort.
PRESS: dict[str, Any] = {
    "start_azimuth_rad": 0.0,
    "end_azimuth_rad": np.pi / 4,
    "approach_duration_s": control.MOVE_DURATION_S,
    "first_attitude_rad": 0.0,
    "points": 1,
    "detector": "dr",
    "press_rate_rad_s": 0.1,
    "press_max_deflection": 0.08,
    "guard_window_s": 0.1,
    "hold_settle_s": 1.0,
    "hold_average_s": 3.0,
    "min_force_n": 0.005,
}


def _seeded(config: antenna.Config, seed: int, mode: str) -> antenna.Config:
    return config.updated({"sensors": {"force_torque": {"seed": seed}}, "control": {"mode": mode}})


def hit_config(
    config: antenna.Config | None,
    seed: int,
    mode: str,
    thresholds: Sequence[float] | None = None,
    protocol: dict[str, Any] | None = None,
) -> antenna.Config:
    """The configuration of a hit: the task's settings of :data:`PRESS`, the seed and the mode.

    Parameters
    ----------
    config : antenna.Config or None
        The antenna (the paper's, ideal profile, when None).
    seed : int
        The force/torque sensor's noise seed.
    mode : str
        The control mode: ``"complete"``, ``"motor_only"`` or ``"integer"``.
    thresholds : sequence of float, optional
        The detectors' thresholds (r, dr, s, ds); the configuration's own when None.
    protocol : dict, optional
        Exploration keys over :data:`PRESS`, such as a protocol of
        :data:`antenna.exploration.PROTOCOLS`.

    Returns
    -------
    antenna.Config
        The configuration to run the hit on.
    """
    overrides: dict[str, Any] = {"exploration": {**PRESS, **(protocol or {})}}
    if thresholds is not None:
        overrides["detection"] = {"thresholds": [float(t) for t in thresholds]}
    return _seeded(config or antenna.Config(), seed, mode).updated(overrides)


def cylinder(orientation_deg: float, arc_m: float, azimuth_rad: float | None = None) -> dict[str, Any]:
    """The cylinder of a hit, tilted ``orientation_deg`` from the horizontal (90: vertical).

    Its axis passes through the point at ``arc_m`` from the base at ``azimuth_rad`` (at the
    sagging beam's height there), tilted about the radial line, so that its surface normal
    where the beam hits turns away from the beam's motion as the orientation drops from 90.

    Parameters
    ----------
    orientation_deg : float
        The axis's tilt from the horizontal (degrees): 90, 75, 60 or 45 in Tables 5-6.
    arc_m : float
        Where along the beam it is hit (m): 0.56, 0.74 or 0.95 in Table 6.
    azimuth_rad : float, optional
        The azimuth at which the rigid beam would reach the axis (:data:`CONTACT_AZIMUTH_RAD`
        when None).

    Returns
    -------
    dict
        The object, as :func:`antenna.objects.cylinder` makes it.
    """
    azimuth_rad = CONTACT_AZIMUTH_RAD if azimuth_rad is None else azimuth_rad
    tilt = np.radians(orientation_deg)
    radial = np.array([np.cos(azimuth_rad), np.sin(azimuth_rad), 0.0])
    tangential = np.array([-np.sin(azimuth_rad), np.cos(azimuth_rad), 0.0])
    axis = np.cos(tilt) * tangential + np.sin(tilt) * np.array([0.0, 0.0, 1.0])
    # Back off by the radius along the motion so the surface, not the axis, meets the beam line.
    centre = arc_m * radial + CYLINDER_RADIUS_M * tangential / max(np.sin(tilt), 0.2)
    length = 0.4
    base = centre - 0.5 * length * axis + np.array([0.0, 0.0, -0.03])
    return objects.cylinder(base.tolist(), axis.tolist(), radius_m=CYLINDER_RADIUS_M, length_m=length)


@dataclass
class HitResult:
    """What one hit measured (:func:`hit`).

    Parameters
    ----------
    orientation_deg : float
        The cylinder's tilt from the horizontal (degrees).
    arc_m : float
        Where along the beam the cylinder stands (m).
    mode : str
        The control mode of the move.
    seed : int
        The sensor noise's seed.
    onset_tick : int or None
        The tick at which the twin's contact began; None when the beam never touched.
    fired_ticks : dict of str to list of int
        Per detector (r, dr, s, ds), the ticks at which it fired.
    delays_ms : dict of str to float or None
        Per detector, its first firing after the onset (ms); None when it did not fire.
    false_detections : dict of str to int
        Per detector, how often it fired before the onset.
    contact_point_m : float or None
        Eq. (18)'s arc length of the contact (m), from the hold's mean wrench.
    contact_point_confident : bool
        Eq. (18) was confident and the beam stayed in contact through the averaged hold.
    approach_rate_rad_s : float or None
        The azimuth motor's rate at the onset (rad/s).
    true_contact_point_m : float or None
        The twin's contact arc length over the hold (median, m).
    run : antenna.Run
        The whole run: states, truth, taps.
    signals : numpy.ndarray
        The detectors' signals at every tick, shape (ticks, 4).
    """

    orientation_deg: float
    arc_m: float
    mode: str
    seed: int
    onset_tick: int | None
    fired_ticks: dict[str, list[int]]
    delays_ms: dict[str, float | None]
    false_detections: dict[str, int]
    contact_point_m: float | None
    contact_point_confident: bool
    approach_rate_rad_s: float | None
    true_contact_point_m: float | None
    run: antenna.Run
    signals: FloatArray


def fired(states: npt.NDArray[Any]) -> npt.NDArray[np.bool_]:
    """Which detector fired at each tick of a run.

    Parameters
    ----------
    states : numpy.ndarray
        The run's states (:attr:`antenna.Run.states`).

    Returns
    -------
    numpy.ndarray
        Booleans, shape (ticks, 4): r, dr, s, ds.
    """
    bits = states["detector_fired"].astype(np.uint32)
    return np.column_stack([(bits >> i) & 1 for i in range(len(DETECTORS))]).astype(bool)


def hold_window(run: antenna.Run, config: antenna.Config) -> npt.NDArray[np.bool_]:
    """The ticks of the hold whose wrench eq. (18) averaged.

    Parameters
    ----------
    run : antenna.Run
        A hit's run.
    config : antenna.Config
        Its configuration (for ``exploration.hold_average_s``).

    Returns
    -------
    numpy.ndarray
        Booleans, shape (ticks,): the last ``hold_average_s`` of the task's hold phase.
    """
    phase = run.states["task_phase"]
    hold = np.flatnonzero(phase == run.report["phase_names"].index("hold") + 1)
    window = np.zeros(len(phase), dtype=bool)
    if len(hold):
        average_ticks = int(round(config.to_dict()["exploration"]["hold_average_s"] / config.tick_s))
        window[hold[-average_ticks:]] = True
    return window


def hit(
    orientation_deg: float = 90.0,
    arc_m: float = 0.74,
    mode: str = "complete",
    seed: int = 0,
    config: antenna.Config | None = None,
    thresholds: Sequence[float] | None = None,
    seconds: float | None = None,
    contact_azimuth_rad: float | None = None,
    estimate_point: bool = True,
    protocol: dict[str, Any] | None = None,
) -> HitResult:
    """One hit of a tilted cylinder during the 45 degree azimuthal move (see the module's docs).

    Parameters
    ----------
    orientation_deg : float, default 90.0
        The cylinder's tilt from the horizontal (degrees).
    arc_m : float, default 0.74
        Where along the beam it stands (m).
    mode : str, default "complete"
        The control mode of the move.
    seed : int, default 0
        The sensor noise's seed.
    config : antenna.Config, optional
        The antenna (the ideal profile when None).
    thresholds : sequence of float, optional
        The detectors' thresholds (r, dr, s, ds); the configuration's own when None.
    seconds : float, optional
        How long to run; without it, until the task ends (or 0.4 s after the move would
        have, when only the detectors are timed).
    contact_azimuth_rad : float, optional
        Where in the move the beam meets the axis (:data:`CONTACT_AZIMUTH_RAD` when None).
    estimate_point : bool, default True
        Stop at the first dr detection, press and read eq. (18) in the hold; False times
        the detectors instead, the move going on to :data:`DELAY_STOP_DETECTOR`.
    protocol : dict, optional
        Exploration keys over :data:`PRESS`.

    Returns
    -------
    HitResult
        The detections, their delays, the contact point and the run.
    """
    if not estimate_point:
        protocol = {"detector": DELAY_STOP_DETECTOR, **(protocol or {})}
    config = hit_config(config, seed, mode, thresholds, protocol)
    plan = config.to_dict()["exploration"]
    tick_s = config.tick_s
    if seconds is None and not estimate_point:
        # The task first positions (a move as long as a retract) and settles, then arms.
        seconds = plan["retract_duration_s"] + plan["settle_s"] + plan["approach_duration_s"] + 0.4
    twin = antenna.Twin(config)
    twin.add_object(cylinder(orientation_deg, arc_m, contact_azimuth_rad))
    run = twin.run(seconds, explore=True)
    states, truth = run.states, run.truth
    onset_ticks = truth["contact_onset_tick"][truth["contact_onset_tick"] >= 0]
    onset = int(onset_ticks[0]) if len(onset_ticks) else None
    ticks = states["tick"]
    hits = fired(states)
    fired_ticks = {name: [int(t) for t in ticks[hits[:, i]]] for i, name in enumerate(DETECTORS)}
    delays: dict[str, float | None] = {}
    false: dict[str, int] = {}
    for name, ts in fired_ticks.items():
        before = [t for t in ts if onset is None or t < onset]
        after = [t for t in ts if onset is not None and t >= onset]
        false[name] = len(before)
        delays[name] = (after[0] - onset) * tick_s * 1e3 if after and onset is not None else None
    point, confident, true_point = None, False, None
    taps = [t for t in run.taps if t["outcome"] == "touched"]
    if estimate_point and taps:
        tap = taps[0]
        if np.isfinite(tap["arc_length_m"]):
            point = float(tap["arc_length_m"])
        window = hold_window(run, config)
        in_contact = truth["contact_active"][window].mean() if window.any() else 0.0
        confident = bool(tap["confident"] and in_contact > 0.9)
        arcs = truth["contact_arc_length_m"][window]
        true_point = float(np.nanmedian(arcs)) if np.isfinite(arcs).any() else None
    return HitResult(
        orientation_deg=orientation_deg,
        arc_m=arc_m,
        mode=mode,
        seed=seed,
        onset_tick=onset,
        fired_ticks=fired_ticks,
        delays_ms=delays,
        false_detections=false,
        contact_point_m=point,
        contact_point_confident=confident,
        approach_rate_rad_s=None
        if onset is None
        else float(truth["theta_rate_rad_s"][max(onset - int(ticks[0]), 0), 0]),
        true_contact_point_m=true_point,
        run=run,
        signals=np.asarray(states["detector_signals"], dtype=np.float64),
    )


def free_movement_signals(
    movement: str, seed: int, mode: str = "complete", config: antenna.Config | None = None
) -> FloatArray:
    """The detectors' signals during a free 45 degree move (no object) and 2 s of rest after it.

    From the move's start: before it the engine's detectors settle from their first sample (a
    start-up transient of d|r|/dt up to 0.1 N m/s on the first sample's noise, which the
    exploration task avoids by restarting them when it arms), and nothing moves.

    Parameters
    ----------
    movement : str
        ``"azimuthal"``, ``"attitude"`` or ``"combined"`` (:data:`antenna.control.MOVEMENTS`).
    seed : int
        The sensor noise's seed.
    mode : str, default "complete"
        The control mode.
    config : antenna.Config, optional
        The antenna (the ideal profile when None).

    Returns
    -------
    numpy.ndarray
        The signals of r, dr, s and ds, shape (ticks, 4).
    """
    seeded = _seeded(config or antenna.Config(), seed, mode)
    states = control.move(movement, mode, seeded).run.states
    moving = states["time_s"] >= control.MOVE_START_S
    signals: FloatArray = np.asarray(states["detector_signals"][moving], dtype=np.float64)
    return signals


def _peaks(args: tuple[str, int, str, antenna.Config | None]) -> FloatArray:
    movement, seed, mode, config = args
    peaks: FloatArray = free_movement_signals(movement, seed, mode, config).max(axis=0)
    return peaks


def calibrate_thresholds(
    config: antenna.Config | None = None, seeds: Iterable[int] = CALIBRATION_SEEDS, margin: float = 0.5
) -> list[float]:
    """The paper's thresholds: the largest signal of free movements plus a margin.

    Over the azimuthal, attitude and combined moves of every seed, under complete control; as
    in section 6.3, ds takes dr's threshold (s gets its own, higher one).

    Parameters
    ----------
    config : antenna.Config, optional
        The antenna (the ideal profile when None).
    seeds : iterable of int, default CALIBRATION_SEEDS
        The noise seeds of the calibration moves, which no evaluation uses.
    margin : float, default 0.5
        The margin over the largest signal (0.5: plus 50 %).

    Returns
    -------
    list of float
        The thresholds of r, dr, s and ds.
    """
    jobs = [(mv, s, "complete", config) for s in seeds for mv in control.MOVEMENTS]
    with ThreadPoolExecutor() as pool:
        peaks = np.array(list(pool.map(_peaks, jobs)))
    return thresholds_from_peaks(peaks, margin)


def thresholds_from_peaks(peaks: FloatArray, margin: float) -> list[float]:
    """The paper's rule on free movements' peaks: the largest of each detector plus a margin.

    Parameters
    ----------
    peaks : numpy.ndarray
        Each free movement's largest signals, shape (movements, 4).
    margin : float
        The margin over the largest (0.5: plus 50 %).

    Returns
    -------
    list of float
        The thresholds of r, dr, s and ds; ds takes dr's (section 6.3).
    """
    thresholds = [float(x) for x in (1.0 + margin) * np.asarray(peaks).max(axis=0)]
    thresholds[3] = thresholds[1]
    return thresholds


def check_evaluation_seeds(seeds: Iterable[int]) -> None:
    """Refuse evaluation seeds that the threshold calibration uses.

    Parameters
    ----------
    seeds : iterable of int
        The seeds an evaluation would run.

    Raises
    ------
    antenna.InputError
        When one of them is a calibration seed.
    """
    shared = sorted(set(seeds) & set(CALIBRATION_SEEDS))
    if shared:
        raise antenna.InputError(f"seeds {shared} are the threshold calibration's; evaluate on others")


def free_movement_peaks(
    seeds: Iterable[int], mode: str = "complete", config: antenna.Config | None = None
) -> FloatArray:
    """Each detector's largest signal in the free movements (no object) of every move and seed.

    Parameters
    ----------
    seeds : iterable of int
        Evaluation seeds (not the calibration's).
    mode : str, default "complete"
        The control mode.
    config : antenna.Config, optional
        The antenna (the ideal profile when None).

    Returns
    -------
    numpy.ndarray
        Shape (moves, 4): per move of :data:`antenna.control.MOVEMENTS` and seed, the largest
        r, dr, s and ds.

    Raises
    ------
    antenna.InputError
        When a seed is a calibration seed.
    """
    seeds = list(seeds)
    check_evaluation_seeds(seeds)
    jobs = [(mv, s, mode, config) for s in seeds for mv in control.MOVEMENTS]
    with ThreadPoolExecutor() as pool:
        peaks: FloatArray = np.array(list(pool.map(_peaks, jobs)), dtype=np.float64).reshape(-1, len(DETECTORS))
    return peaks


def false_detections(
    thresholds: Sequence[float], seeds: Iterable[int], mode: str = "complete", config: antenna.Config | None = None
) -> dict[str, int]:
    """Count the free movements (no object) in which each detector fired.

    Parameters
    ----------
    thresholds : sequence of float
        The thresholds of r, dr, s and ds.
    seeds : iterable of int
        Evaluation seeds (not the calibration's).
    mode : str, default "complete"
        The control mode.
    config : antenna.Config, optional
        The antenna (the ideal profile when None).

    Returns
    -------
    dict of str to int
        Per detector, the moves in which its signal crossed its threshold.

    Raises
    ------
    antenna.InputError
        When a seed is a calibration seed.
    """
    peaks = free_movement_peaks(seeds, mode, config)
    return {name: int((peaks[:, i] > thresholds[i]).sum()) for i, name in enumerate(DETECTORS)}
