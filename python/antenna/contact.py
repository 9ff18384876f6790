"""Contact experiments on the twin (sections 4.2-4.3, 5.2-5.3 and 6.3 of the paper).

- :func:`hit`: the antenna moves 45 degrees in azimuth in 1.2 s, in the horizontal plane, and
  hits a cylinder whose axis is tilted ``orientation_deg`` from the horizontal (90: vertical,
  hit square on); the engine's four detectors run on the sensor stream as they would on the
  robot; at the first ``dr`` detection the move stops, the control switches to the motor loops
  and the antenna presses a little further, and in the quasi-static phase that follows eq. (18)
  estimates where along the beam the contact is.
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
from antenna._engine import ContactDetector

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
CHUNK_TICKS = 5
# After a detection the antenna presses on at this rate until the contact's torque exceeds
# PRESS_TORQUE_NM (120 times the sensor's resolution) or the deflection the contact force implies
# reaches PRESS_MAX_DEFLECTION of the length (the paper's linear range is 10 %).
PRESS_RATE_RAD_S = 0.1
PRESS_TORQUE_NM = 0.03
PRESS_MAX_DEFLECTION = 0.08
GUARD_TICKS = 100
# The smallest mean contact force eq. (18) is trusted with: half the Mini40's resolution, read
# through the average of a window of noisy samples.
AVERAGED_MIN_FORCE_N = 0.005
# After the press stops: 1 s for the impact's vibration to fade, then 3 s of wrench averaged (the
# force noise of 0.015 N per sample falls to 0.3 mN, about 1 % of a contact force at 95 cm).
QUASI_STATIC_WINDOW_S = (1.0, 4.0)


def _seeded(config: antenna.Config, seed: int, mode: str) -> antenna.Config:
    return config.updated({"sensors": {"force_torque": {"seed": seed}}, "control": {"mode": mode}})


def _detector_inputs(run: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return run["tick"], run["encoder_rad"], run["torque_nm"], run["force_n"]


def cylinder(orientation_deg: float, arc_m: float, azimuth_rad: float | None = None) -> dict[str, Any]:
    """A cylinder whose axis passes through the point at ``arc_m`` from the base at
    ``azimuth_rad`` (height of the sagging beam there), tilted from the horizontal by
    ``orientation_deg`` about the radial line, so that its surface normal where the beam hits
    turns away from the beam's motion as the orientation drops from 90 degrees."""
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
    run: dict[str, Any]
    signals: FloatArray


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
) -> HitResult:
    """One hit (see the module docs). Without ``estimate_point`` the run ends 0.4 s after the
    move would have (enough for the detectors), else it lasts 7 s: the press, then the 3 s
    quasi-static window whose mean wrench eq. (18) reads."""
    if seconds is None:
        seconds = 7.0 if estimate_point else control.MOVE_START_S + control.MOVE_DURATION_S + 0.4
    config = _seeded(config or antenna.Config(), seed, mode)
    twin = antenna.Twin(config)
    twin.add_object(cylinder(orientation_deg, arc_m, contact_azimuth_rad))
    controller = antenna.Controller(config)
    detector = ContactDetector(config, list(thresholds) if thresholds is not None else None)
    estimator = antenna.BeamPositionEstimator(config, gravity_coefficient=0.0)
    length = config.to_dict()["beam"]["length_m"]
    tick_s = twin.tick_s
    ticks = int(round(seconds / tick_s))
    reference = antenna.joint_move(
        [0.0, 0.0], [np.pi / 4, 0.0], control.MOVE_DURATION_S, ticks, control.MOVE_START_S, tick_s
    )
    chunks: list[dict[str, Any]] = []
    outputs: list[dict[str, Any]] = []
    stopped_at: int | None = None
    pressed_at: int | None = None
    k = 0
    first = True
    while k < ticks:
        run = twin.run_closed_loop(controller, reference[k : k + CHUNK_TICKS])
        tick, encoder, torque_in, force = _detector_inputs(run)
        out = detector.run(tick, encoder, torque_in, force, start=first)
        first = False
        chunks.append(run)
        outputs.append(out)
        k += len(run["tick"])
        if stopped_at is None and out["fired"][:, 1].any():
            # Stop the move. The outer loop would read the contact's torque as vibration and
            # back away from the object, so the control switches to the motor loops (as the
            # paper says it must), which turn to where the tip is (eq. 19: a decelerating beam
            # leads its motor) and then press on at PRESS_RATE_RAD_S.
            stopped_at = k
            controller.mode = "motor_only"
            torque = run["torque_nm"][-1:]
            gamma = np.column_stack([-torque[:, 2], torque[:, 1]])
            tip = estimator.estimate(length, run["encoder_rad"][-1:], gamma)["deflection_m"][0, 0]
            start = run["encoder_rad"][-1, 0] + tip / length
            rest = np.arange(1, ticks - k + 1) * tick_s
            reference[k:, :, :] = 0.0
            reference[k:, 0, 0] = start + PRESS_RATE_RAD_S * rest
            reference[k:, 0, 1] = PRESS_RATE_RAD_S
            reference[k:, 1, 0] = run["encoder_rad"][-1, 1]
        elif stopped_at is not None and pressed_at is None and k - stopped_at >= GUARD_TICKS:
            # A guarded press: until the contact's torque (from the mean wrench of the last
            # GUARD_TICKS, past the impact's transient) is well above the sensor's resolution,
            # or the deflection it implies reaches PRESS_MAX_DEFLECTION of the length; then hold.
            recent = chunks[-GUARD_TICKS // CHUNK_TICKS :]
            mean_torque = np.concatenate([c["torque_nm"] for c in recent]).mean(axis=0, keepdims=True)
            mean_force = np.concatenate([c["force_n"] for c in recent]).mean(axis=0, keepdims=True)
            attitude = run["encoder_rad"][-1:, 1]
            cp = detector.contact_point(mean_torque, mean_force, attitude, min_force_n=AVERAGED_MIN_FORCE_N)
            contact_torque = cp["force_n"][0] * np.nan_to_num(cp["arc_length_m"][0])
            implied = np.nan_to_num(cp["deflection_m"][0])
            if contact_torque > PRESS_TORQUE_NM or implied > PRESS_MAX_DEFLECTION * length:
                pressed_at = k
                reference[k:, 0, 0] = reference[k - 1, 0, 0]
                reference[k:, 0, 1] = 0.0
    run = {key: np.concatenate([c[key] for c in chunks]) for key in chunks[0] if key not in ("control",)}
    signals = np.concatenate([o["signals"] for o in outputs])
    fired = np.concatenate([o["fired"] for o in outputs])
    onset_ticks = run["contact_onset_tick"][run["contact_onset_tick"] >= 0]
    onset = int(onset_ticks[0]) if len(onset_ticks) else None
    fired_ticks = {name: [int(t) for t in run["tick"][fired[:, i]]] for i, name in enumerate(DETECTORS)}
    delays: dict[str, float | None] = {}
    false: dict[str, int] = {}
    for name, ts in fired_ticks.items():
        before = [t for t in ts if onset is None or t < onset]
        after = [t for t in ts if onset is not None and t >= onset]
        false[name] = len(before)
        delays[name] = (after[0] - onset) * tick_s * 1e3 if after and onset is not None else None
    point, confident, true_point = None, False, None
    if pressed_at is not None:
        t = run["time_s"]
        t0 = t[pressed_at - 1]
        window = (t >= t0 + QUASI_STATIC_WINDOW_S[0]) & (t <= t0 + QUASI_STATIC_WINDOW_S[1])
        if window.sum() > 10:
            # Eq. (18) on the window's mean wrench: the sensor's noise averages out, and its
            # resolution with it (the contact forces of this slender beam are a few 10 mN).
            cp = detector.contact_point(
                run["torque_nm"][window].mean(axis=0, keepdims=True),
                run["force_n"][window].mean(axis=0, keepdims=True),
                run["encoder_rad"][window, 1].mean(keepdims=True),
                min_force_n=AVERAGED_MIN_FORCE_N,
            )
            if np.isfinite(cp["arc_length_m"][0]):
                point = float(cp["arc_length_m"][0])
            in_contact = run["contact_active"][window].mean()
            confident = bool(cp["confident"][0] and in_contact > 0.9)
            arcs = run["contact_arc_length_m"][window]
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
        else float(run["theta_rate_rad_s"][max(onset - int(run["tick"][0]), 0), 0]),
        true_contact_point_m=true_point,
        run=run,
        signals=signals,
    )


def free_movement_signals(
    movement: str, seed: int, mode: str = "complete", config: antenna.Config | None = None
) -> FloatArray:
    """The detectors' signals (ticks, 4) during a free 45 degree move and 2 s of rest."""
    seeded = _seeded(config or antenna.Config(), seed, mode)
    result = control.move(movement, mode, seeded)
    detector = ContactDetector(seeded)
    tick, encoder, torque, force = _detector_inputs(result.run)
    signals: FloatArray = np.asarray(detector.run(tick, encoder, torque, force)["signals"], dtype=np.float64)
    return signals


def _peaks(args: tuple[str, int, str, antenna.Config | None]) -> FloatArray:
    movement, seed, mode, config = args
    peaks: FloatArray = free_movement_signals(movement, seed, mode, config).max(axis=0)
    return peaks


def calibrate_thresholds(
    config: antenna.Config | None = None, seeds: Iterable[int] = CALIBRATION_SEEDS, margin: float = 0.5
) -> list[float]:
    """The paper's thresholds: the largest signal of free movements under complete control,
    plus ``margin``, over the azimuthal, attitude and combined moves of every seed; as in
    section 6.3, ds takes dr's threshold (s gets its own, higher one)."""
    jobs = [(mv, s, "complete", config) for s in seeds for mv in control.MOVEMENTS]
    with ThreadPoolExecutor() as pool:
        peaks = np.array(list(pool.map(_peaks, jobs)))
    thresholds = [float(x) for x in (1.0 + margin) * peaks.max(axis=0)]
    thresholds[3] = thresholds[1]
    return thresholds


def check_evaluation_seeds(seeds: Iterable[int]) -> None:
    """Refuse evaluation seeds that the threshold calibration uses."""
    shared = sorted(set(seeds) & set(CALIBRATION_SEEDS))
    if shared:
        raise ValueError(f"seeds {shared} are the threshold calibration's; evaluate on others")


def false_detections(
    thresholds: Sequence[float], seeds: Iterable[int], mode: str = "complete", config: antenna.Config | None = None
) -> dict[str, int]:
    """Free movements (no object) in which each detector fired, over every move and seed."""
    seeds = list(seeds)
    check_evaluation_seeds(seeds)
    jobs = [(mv, s, mode, config) for s in seeds for mv in control.MOVEMENTS]
    with ThreadPoolExecutor() as pool:
        peaks = np.array(list(pool.map(_peaks, jobs)))
    return {name: int((peaks[:, i] > thresholds[i]).sum()) for i, name in enumerate(DETECTORS)}
