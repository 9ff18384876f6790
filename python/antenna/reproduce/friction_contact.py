"""Beyond the paper: the contact point from the whole wrench and the beam's deflection, robust to
friction, beside eq. (18), on the laboratory profile (friction 0.3).

The taps are the engine's (the exploration task's one tap, as in Table 6's hits) on Table 6's
cylinders (tilted 90 to 45 degrees) at 0.4 to 0.95 of the length, made slowly so that the press
slides the contact along the rod and the hold keeps the friction it locked in: the approach turns
at about 0.09 rad/s, the ``s`` detector (the rate detectors do not fire on so slow a contact)
starts a press at 0.05 rad/s, and the hold averages 3 s of wrench after 0.5 s. As the beam bends
over the object its points near the contact move toward the base (its foreshortening, some
millimetres); friction resists that slide with up to mu N along the rod, force without torque that
eq. (18) reads as a shorter lever. The task reads both estimators on the same mean wrench:
eq. (18) and ``estimation::wrench_contact`` (the point where one force on the sagging, bent beam
explains the whole wrench, with the normal force, the friction along the rod, a standard deviation
and a "cannot tell"). Both are also evaluated on the twin's noise-free wrench over the same
window, which separates what the estimators' physics gets wrong from the sensor's noise.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import antenna
from antenna import contact
from antenna._progress import progress as progress_bar
from antenna.reproduce._result import Reproduction, check_arguments

NAME = "friction_contact"
TITLE = "Beyond the paper: the contact point from the whole wrench and deflection, beside eq. (18)"

ORIENTATIONS = (90, 75, 60, 45)
ARCS_M = (0.4, 0.56, 0.74, 0.95)
SEEDS = (0, 1, 2)
SLIDING_FRICTION_RATIO = 0.1
# The slow tap: from 0.06 rad before the cylinder's azimuth, a 6 s approach (about 0.09 rad/s
# at the contact), the level detector, a press at 0.05 rad/s, 0.5 s of settling, 3 s averaged.
SLOW_TAP: dict[str, Any] = {
    "start_azimuth_rad": float(contact.CONTACT_AZIMUTH_RAD - 0.06),
    "end_azimuth_rad": float(contact.CONTACT_AZIMUTH_RAD + 0.25),
    "approach_duration_s": 6.0,
    "detector": "s",
    "press_rate_rad_s": 0.05,
    "hold_settle_s": 0.5,
    "hold_average_s": 3.0,
}


def tap(orientation_deg: float, arc_m: float, seed: int, config: antenna.Config) -> dict[str, Any] | None:
    """One slow tap: both estimates' errors on the sensor's mean wrench and on the twin's
    noise-free one, the located contact's standard deviation, friction and verdict.

    Parameters
    ----------
    orientation_deg
        The cylinder's tilt from the horizontal (deg).
    arc_m
        Where along the beam it is met (m).
    seed
        Sensor noise and the object's shift.
    config
        The antenna.

    Returns
    -------
    dict[str, Any] or None
        The tap's figures (errors in mm); None when the beam slid off the object.
    """
    hit = contact.hit(orientation_deg, arc_m, "complete", seed=seed, config=config, protocol=SLOW_TAP)
    taps = [t for t in hit.run.taps if t["outcome"] == "touched"]
    if not taps or hit.true_contact_point_m is None or taps[0]["located"] is None:
        return None
    t, located, true = taps[0], taps[0]["located"], hit.true_contact_point_m
    window = contact.hold_window(hit.run, contact.hit_config(config, seed, "complete", protocol=SLOW_TAP))
    truth = hit.run.truth
    detector = antenna.ContactDetector(config)
    mean = {k: truth[k][window].mean(axis=0)[None] for k in ("true_torque_nm", "true_force_n")}
    attitude = truth["theta_rad"][window, 1].mean()[None]
    noise_free_eq18 = detector.contact_point(mean["true_torque_nm"], mean["true_force_n"], attitude, 0.005)
    noise_free = detector.locate_contact(
        mean["true_torque_nm"], mean["true_force_n"], attitude, samples=int(window.sum())
    )
    # The twin's contact force in the sensor's frame, split along the beam's tangent at the true
    # point (the cantilever's slope under that force, and the sag's) and across it: the friction
    # locked along the rod over the normal force.
    force = antenna.world_to_rotated(truth["theta_rad"][window], truth["contact_force_n"][window]).mean(axis=0)
    tangent = beam_tangent(config, true, force, float(attitude[0]))
    along = float(force @ tangent)
    across = float(np.linalg.norm(force - along * tangent))
    return {
        "orientation_deg": orientation_deg,
        "arc_m": arc_m,
        "seed": seed,
        "true_arc_m": true,
        "eq18_error_mm": 1e3 * (t["arc_length_m"] - true),
        "robust_error_mm": 1e3 * (located["arc_length_m"] - true),
        "robust_std_mm": 1e3 * located["arc_std_m"],
        "robust_confident": bool(located["confident"]),
        "robust_cannot_tell": located["cannot_tell"],
        "friction_ratio": located["friction_force_n"] / located["normal_force_n"],
        "true_friction_ratio": along / across,
        "noise_free_eq18_error_mm": float(1e3 * (noise_free_eq18["arc_length_m"][0] - true)),
        "noise_free_robust_error_mm": float(1e3 * (noise_free["arc_length_m"][0] - true)),
    }


def beam_tangent(config: antenna.Config, arc_m: float, force_n: np.ndarray, attitude_rad: float) -> np.ndarray:
    """The unit tangent, in X', Y', Z', of the beam at ``arc_m`` under a point force there and its
    weight: slopes F a^2 / (2 EI) along the force and the static sag's q x (3 l^2 - 3 l x + x^2) /
    (6 EI) down.

    Parameters
    ----------
    config
        The beam.
    arc_m
        Where along the beam (m).
    force_n
        The force in X', Y', Z' (N).
    attitude_rad
        The attitude angle, which turns gravity in the rotated frame (rad).

    Returns
    -------
    numpy.ndarray
        The unit tangent (3).
    """
    b = config.to_dict()["beam"]
    ei = b["young_modulus_pa"] * b["second_moment_m4"]
    length, q = b["length_m"], b["density_kg_per_m"] * config.to_dict()["simulation"]["gravity_m_s2"]
    bend = arc_m**2 / (2 * ei)
    sag = q * arc_m * (3 * length**2 - 3 * length * arc_m + arc_m**2) / (6 * ei)
    t = np.array([1.0, force_n[1] * bend, force_n[2] * bend - sag * np.cos(attitude_rad)])
    unit: np.ndarray = t / np.linalg.norm(t)
    return unit


def _stats(errors: list[float]) -> dict[str, float]:
    e = np.abs(np.asarray(errors))
    return {"median_mm": float(np.median(e)), "p90_mm": float(np.percentile(e, 90))}


def reproduce(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 1,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """Slow taps on Table 6's cylinders: the wrench-and-deflection contact point beside eq. (18).

    Parameters
    ----------
    out
        Unused: it draws no figure and writes no log (kept for the common signature).
    seed
        The first of the three seeds.
    trials
        Unused (three seeds, fixed); checked like every reproduction's.
    formats
        Unused: no figure.
    progress
        Report progress on stderr (48 slow taps).

    Returns
    -------
    Reproduction
        No ``paper`` (the paper has no such estimator); ``ours``: both estimators' median and
        p90 errors on the sliding taps and the friction; details: all taps, the noise-free
        wrench's figures, every tap, what is not reached.

    Raises
    ------
    ValueError
        When ``trials`` is below 1 or ``seed`` below 0.
    """
    check_arguments(seed=seed, trials=trials)
    config = antenna.Config.paper_lab()
    friction = config.to_dict()["contact"]["friction_coefficient"]
    seeds = [seed + s for s in SEEDS]
    cases = [(o, a, s) for s in seeds for o in ORIENTATIONS for a in ARCS_M]
    results = []
    with progress_bar(len(cases), "friction_contact, slow taps", unit="taps", enabled=progress) as bar:
        for o, a, s in cases:
            results.append(tap(o, a, s, config))
            bar.update()
    taps = [r for r in results if r is not None]
    # Sliding contacts: the taps whose press slid the contact along the rod and locked a friction
    # of more than a tenth of the normal force there (the twin's contact force says so).
    sliding = [r for r in taps if abs(r["true_friction_ratio"]) > SLIDING_FRICTION_RATIO]

    def compared(rs: list[dict[str, Any]], prefix: str = "") -> dict[str, Any]:
        return {
            "eq18": _stats([r[prefix + "eq18_error_mm"] for r in rs]),
            "robust": _stats([r[prefix + "robust_error_mm"] for r in rs]),
            "taps": len(rs),
        }

    ours = {**compared(sliding), "friction": friction}
    result: dict[str, Any] = {
        "all_taps": compared(taps),
        "noise_free_wrench": compared(taps, "noise_free_"),
        "slid_off": len(results) - len(taps),
        "robust_confident": sum(r["robust_confident"] for r in taps),
        "taps": taps,
        "seeds": seeds,
        "protocol": SLOW_TAP,
    }
    result["not_reproduced"] = not_reproduced(ours)
    print(f"Contact point, slow taps on Table 6's cylinders, laboratory profile (friction {friction}), seeds {seeds}")
    print(f"{'':>44}{'median':>10}{'p90':>10}")
    rows = [
        (f"sliding taps ({ours['taps']}): eq. (18)", ours["eq18"]),
        ("wrench and deflection", ours["robust"]),
        (f"all taps ({len(taps)}): eq. (18)", result["all_taps"]["eq18"]),
        ("wrench and deflection", result["all_taps"]["robust"]),
        ("noise-free wrench, all taps: eq. (18)", result["noise_free_wrench"]["eq18"]),
        ("wrench and deflection", result["noise_free_wrench"]["robust"]),
    ]
    for name, s in rows:
        print(f"{name:>44}{s['median_mm']:>8.2f} mm{s['p90_mm']:>7.2f} mm")
    print(
        f"(sliding: friction along the rod above {SLIDING_FRICTION_RATIO} of the normal force in the hold; "
        f"{result['robust_confident']} of {len(taps)} located confidently; {result['slid_off']} taps slid off)"
    )
    print(
        "(over all the taps both estimates are limited by the force's noise, 0.015 N a sample: over the 3 s"
        " hold the mean force is known to about 1 %, so is x_c, 4-10 mm at 0.4-0.95 m)"
    )
    for line in result["not_reproduced"]:
        print(f"not reached: {line}")
    return Reproduction(NAME, TITLE, None, ours, result)


def not_reproduced(ours: dict[str, Any]) -> list[str]:
    """The issue's figures on the sliding taps this physics does not reach.

    Parameters
    ----------
    ours
        The sliding taps' figures.

    Returns
    -------
    list[str]
        One sentence per figure not reached.
    """
    lines = []
    if not ours["robust"]["median_mm"] <= 5.0:
        lines.append(f"the robust median within 5 mm: {ours['robust']['median_mm']:.2f} mm")
    if not ours["robust"]["median_mm"] <= 0.5 * ours["eq18"]["median_mm"]:
        lines.append(
            f"the robust median at most half of eq. (18)'s: {ours['robust']['median_mm']:.2f} against"
            f" {ours['eq18']['median_mm']:.2f} mm"
        )
    return lines
