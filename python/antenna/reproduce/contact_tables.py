"""Tables 5, 6 and 9 and Figs. 12, 13 and 16: contact detection and the point of contact.

Every hit is :func:`antenna.contact.hit`: the engine's exploration task with one tap, whose
approach is a 45 degree azimuthal move in 1.2 s in the horizontal plane into a cylinder tilted 90,
75, 60 or 45 degrees from the horizontal, the four detectors on the sensor stream, a stop and a
guarded press at the first ``dr`` detection, and eq. (18) in the quasi-static hold. The
thresholds are calibrated first, as the paper did: the largest signal of free movements under
complete control plus 50 %, on seeds (1000-1009) that no evaluation uses.
A trial's seed sets the sensor noise and moves the cylinder by up to 5 mm, so trials differ as
the paper's ten experiments did.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import antenna
from antenna import contact, control, exploration, plots
from antenna._progress import progress as progress_bar
from antenna.logs import write_runs
from antenna.reproduce._result import Reproduction, check_arguments, drawn

if TYPE_CHECKING:
    from matplotlib.figure import Figure

TITLES = {
    "table5": "Table 5: contact detection times of r and dr by orientation, complete control (Figs. 12-13)",
    "table6": "Table 6: the contact point by eq. (18) at three points of the beam and four orientations",
    "table9": "Table 9 and Fig. 16: delays of the four detectors r, dr, s, ds in one hit",
    "false_detections": "Figs. 12b and 13b: false detections in free movements, by control mode",
}

ORIENTATIONS = (90, 75, 60, 45)
POSITIONS_CM = (95, 74, 56)
TABLE5_ARC_M = 0.74

PAPER5 = {
    "r": {"90": (21.2, 3.5), "75": (41.4, 1.5), "60": (42.0, 3.4), "45": (46.2, 2.2)},
    "dr": {"90": (6.6, 1.9), "75": (4.8, 1.9), "60": (6.4, 1.9), "45": (6.5, 3.8)},
}
PAPER6 = {
    "90": {"95": 94.9, "74": 73.7, "56": 55.8},
    "75": {"95": 94.0, "74": 73.5, "56": 55.7},
    "60": {"95": 93.9, "74": 73.9, "56": 55.9},
    "45": {"95": 93.7, "74": 74.7, "56": 56.4},
}
PAPER9 = {"r": 17.0, "s": 53.0, "dr": 7.0, "ds": 7.0}


def _trial_azimuth(seed: int, arc_m: float) -> float:
    """The contact azimuth of a trial: the nominal one moved by up to 5 mm at the contact."""
    rng = np.random.default_rng(seed + 7919)
    return float(contact.CONTACT_AZIMUTH_RAD + rng.uniform(-0.005, 0.005) / arc_m)


def _hit(
    args: tuple[int, float, str, int, list[float], bool],
    config: antenna.Config | None = None,
    protocol: dict[str, Any] | None = None,
) -> contact.HitResult:
    orientation, arc, mode, seed, thresholds, estimate_point = args
    return contact.hit(
        orientation,
        arc,
        mode,
        seed,
        config=config,
        thresholds=thresholds,
        contact_azimuth_rad=_trial_azimuth(seed, arc),
        estimate_point=estimate_point,
        protocol=protocol,
    )


def _run_all(
    jobs: list[tuple[int, float, str, int, list[float], bool]],
    label: str,
    config: antenna.Config | None = None,
    protocol: dict[str, Any] | None = None,
    progress: bool = True,
) -> list[contact.HitResult]:
    """Every hit of ``jobs`` (orientation, arc, mode, seed, thresholds, estimate the point), in
    threads, in order; progress on stderr under ``label``."""
    results: list[contact.HitResult] = []
    with ThreadPoolExecutor() as pool, progress_bar(len(jobs), label, unit="hits", enabled=progress) as bar:
        for r in pool.map(lambda job: _hit(job, config, protocol), jobs):
            results.append(r)
            bar.update()
    return results


def _within(ours: float | None, paper: float, factor: float) -> bool:
    return ours is not None and paper / factor <= ours <= paper * factor


def thresholds_and_print(profile: str = "ideal") -> list[float]:
    """The detectors' thresholds calibrated on ``profile``, printed beside the paper's.

    Parameters
    ----------
    profile
        ``"ideal"`` or ``"lab"``.

    Returns
    -------
    list[float]
        r, dr, s, ds thresholds.
    """
    thresholds = list(exploration.profile_config(profile).to_dict()["detection"]["thresholds"])
    names = ", ".join(f"{n} {t:.4g}" for n, t in zip(contact.DETECTORS, thresholds, strict=True))
    print(f"thresholds, {profile} profile (free movements, complete control, seeds 1000-1009, +50 %; ds = dr): {names}")
    print("(the paper's: r 0.0045 N m, dr and ds 0.25 N m/s)")
    return thresholds


def table5(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 10,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """The paper's experiments (Table 5), on the laboratory profile.

    Parameters
    ----------
    out
        Folder for the figures and MCAP logs; nothing is written when None.
    seed
        The first evaluation seed (sensor noise and the object's shift); not a calibration seed.
    trials
        Hits per orientation (the paper's ten).
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Report progress on stderr.

    Returns
    -------
    Reproduction
        ``paper`` and ``ours``: mean_ms and std_ms of r and dr by orientation (ours also s, ds,
        trials, false detections, and motor control only's false detections); details:
        thresholds, seeds, what is not reproduced; the figure ``fig12_13``.

    Raises
    ------
    ValueError
        When ``trials`` is below 1, ``seed`` below 0 or a seed is a calibration seed.
    """
    check_arguments(seed=seed, trials=trials)
    seeds = list(range(seed, seed + trials))
    contact.check_evaluation_seeds(seeds)
    lab = exploration.profile_config("lab")
    thresholds = thresholds_and_print("lab")
    jobs = [(o, TABLE5_ARC_M, "complete", s, thresholds, False) for o in ORIENTATIONS for s in seeds]
    complete = _run_all(jobs, "table5, complete control", lab, progress=progress)
    motor_jobs = [(o, TABLE5_ARC_M, "motor_only", s, thresholds, False) for o in ORIENTATIONS for s in seeds]
    motor = _run_all(motor_jobs, "table5, motor control only", lab, progress=progress)
    ours: dict[str, Any] = {}
    for d in contact.DETECTORS:
        ours[d] = {}
        for o in ORIENTATIONS:
            rs = [r for r in complete if r.orientation_deg == o]
            delays = [x for x in (r.delays_ms[d] for r in rs) if x is not None]
            ours[d][str(o)] = {
                "mean_ms": float(np.mean(delays)) if delays else None,
                "std_ms": float(np.std(delays)) if delays else None,
                "trials": len(delays),
                "false_detections": int(sum(r.false_detections[d] for r in rs)),
            }
    ours["motor_only"] = {
        d: {"false_detections": int(sum(r.false_detections[d] for r in motor))} for d in contact.DETECTORS
    }
    paper = {d: {o: {"mean_ms": m, "std_ms": sd} for o, (m, sd) in PAPER5[d].items()} for d in ("r", "dr")}
    rates = [r.approach_rate_rad_s for r in complete if r.approach_rate_rad_s is not None]
    result: dict[str, Any] = {
        "thresholds": dict(zip(contact.DETECTORS, thresholds, strict=True)),
        "approach_rate_rad_s": float(np.mean(rates)) if rates else None,
        "seeds": seeds,
        "calibration_seeds": list(contact.CALIBRATION_SEEDS),
        "arc_m": TABLE5_ARC_M,
        "profile": "lab",
        "config": lab.to_dict(),
    }
    print(
        f"Table 5: detection delays, {trials} hits per orientation at {100 * TABLE5_ARC_M:.0f} cm, complete control,"
        " laboratory profile"
    )
    print(f"{'':>6}" + "".join(f"{o:>22}" for o in ORIENTATIONS))
    for d in contact.DETECTORS:
        cells = ""
        for o in ORIENTATIONS:
            c = ours[d][str(o)]
            p = PAPER5.get(d, {}).get(str(o))
            ptxt = f"{p[0]:.1f}/" if p else "   -/"
            mean = c["mean_ms"] if c["mean_ms"] is not None else float("nan")
            std = c["std_ms"] if c["std_ms"] is not None else float("nan")
            cells += f"{ptxt:>8}{mean:>6.1f} +-{std:>4.1f}"
        print(f"{d:>6}{cells}   (paper mean / ours mean +- std, ms)")
    print(
        "false detections before contact: complete "
        + ", ".join(f"{d} {sum(ours[d][str(o)]['false_detections'] for o in ORIENTATIONS)}" for d in contact.DETECTORS)
        + "; motor only "
        + ", ".join(f"{d} {ours['motor_only'][d]['false_detections']}" for d in contact.DETECTORS)
    )
    off = [o for o in ORIENTATIONS if not _within(ours["r"][str(o)]["mean_ms"], PAPER5["r"][str(o)][0], 1.5)]
    result["not_reproduced"] = (
        [
            f"r within 1.5 times the paper's at {', '.join(f'{o}' for o in off)} degrees: on this twin r"
            " crosses its threshold on the flank of the impact's first torque hump at the base, whose timing"
            " the orientation barely moves (it scales the hump); the paper's growth, 21 to 41 ms from 90 to 75"
            " degrees where the push's normal component falls by 3 %, is not what that component would do"
        ]
        if off
        else []
    )
    for note in result["not_reproduced"]:
        print(f"not reproduced: {note}")
    figures = drawn(lambda: {"fig12_13": draw_hits(complete[0], motor[0], thresholds)}, "table5")
    reproduction = Reproduction("table5", TITLES["table5"], paper, ours, result, figures)
    if out is not None:
        runs = {"complete_first": complete[0].run, "motor_only_first": motor[0].run}
        log = write_runs(Path(out) / "table5.mcap", runs, lab, "Table 5: first trials")
        result["log"] = str(log)
        reproduction.files.append(log)
        paths = reproduction.save(out, formats)
        result["figures"] = [str(p) for p in paths[:1]]
        print(f"figures: {', '.join(map(str, paths)) or 'none'}")
    return reproduction


def table6(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 1,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """Table 6: eq. (18)'s contact point in hits at 95, 74 and 56 cm, four orientations, without
    and with friction, with the careful protocol and the paper's.

    Parameters
    ----------
    out
        Folder for the figures and MCAP logs; nothing is written when None.
    seed
        The first evaluation seed (sensor noise and the object's shift); not a calibration seed.
    trials
        Unused (one hit per cell, as the paper); checked like every reproduction's.
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Report progress on stderr.

    Returns
    -------
    Reproduction
        ``paper`` and ``ours``: estimated_cm by orientation and position (ours also the true
        point and the confidence); details: ``friction`` (eq. 18's mean error by friction and
        protocol), the seed, the thresholds.

    Raises
    ------
    ValueError
        When ``trials`` is below 1, ``seed`` below 0 or a seed is a calibration seed.
    """
    check_arguments(seed=seed, trials=trials)
    contact.check_evaluation_seeds([seed])
    thresholds = thresholds_and_print()
    jobs = [(o, p / 100.0, "complete", seed, thresholds, True) for o in ORIENTATIONS for p in POSITIONS_CM]
    hits = _run_all(jobs, "table6, hits", progress=progress)
    ours: dict[str, Any] = {str(o): {} for o in ORIENTATIONS}
    for r in hits:
        ours[str(r.orientation_deg)][str(round(100 * r.arc_m))] = {
            "estimated_cm": None if r.contact_point_m is None else 100 * r.contact_point_m,
            "true_cm": None if r.true_contact_point_m is None else 100 * r.true_contact_point_m,
            "confident": r.contact_point_confident,
        }
    paper = {o: {p: {"estimated_cm": v} for p, v in row.items()} for o, row in PAPER6.items()}
    print("Table 6: contact point by eq. (18) (cm), paper's FEM / ours (true point on the twin)")
    print(f"{'':>6}" + "".join(f"{p:>24}" for p in POSITIONS_CM))
    for o in ORIENTATIONS:
        cells = ""
        for p in POSITIONS_CM:
            c = ours[str(o)][str(p)]
            est = c["estimated_cm"] if c["estimated_cm"] is not None else float("nan")
            true = c["true_cm"] if c["true_cm"] is not None else float("nan")
            cells += f"{PAPER6[str(o)][str(p)]:>8.1f} / {est:>5.1f} ({true:>5.1f})"
        print(f"{o:>5}d{cells}")
    # The same taps with friction: the configuration's coefficient (0 by default) and 0.3; and
    # both again with the paper's protocol (eq. 18 read over the press and one first-mode period).
    rough = antenna.Config().updated({"contact": {"friction_coefficient": 0.3}})
    with_friction = _run_all(jobs, "table6, hits, mu 0.3", rough, progress=progress)
    quick = exploration.PROTOCOLS["paper"]
    by_friction = {
        "mu_0": (hits, _run_all(jobs, "table6, hits, paper's protocol", None, quick, progress)),
        "mu_0_3": (with_friction, _run_all(jobs, "table6, hits, mu 0.3, paper's protocol", rough, quick, progress)),
    }

    def by_orientation(rs: list[contact.HitResult]) -> dict[str, float | None]:
        return {str(o): _mean_abs_err_cm([r for r in rs if r.orientation_deg == o]) for o in ORIENTATIONS}

    friction: dict[str, dict[str, Any]] = {
        name: {
            "mean_abs_err_cm": _mean_abs_err_cm(careful),
            "by_orientation_cm": by_orientation(careful),
            "paper_protocol": {"mean_abs_err_cm": _mean_abs_err_cm(paper), "by_orientation_cm": by_orientation(paper)},
        }
        for name, (careful, paper) in by_friction.items()
    }
    for protocol in ("careful", "paper"):

        def entry(name: str, protocol: str = protocol) -> dict[str, Any]:
            return friction[name] if protocol == "careful" else friction[name]["paper_protocol"]

        print(
            f"eq. (18)'s mean |error| over these taps, {protocol} protocol: friction 0 "
            + f"{_cm(entry('mu_0')['mean_abs_err_cm'])}, friction 0.3 {_cm(entry('mu_0_3')['mean_abs_err_cm'])}"
        )
        for name, label in (("mu_0", "friction 0  "), ("mu_0_3", "friction 0.3")):
            cells = ", ".join(f"{o}d {_cm(entry(name)['by_orientation_cm'][str(o)])}" for o in ORIENTATIONS)
            print(f"  {label}: {cells}")
    print(
        "(the paper's error is largest at 45 degrees. Friction within the beam's cross-section acts"
        " perpendicular to the beam like the normal force and cannot bias eq. (18); friction along the"
        " rod pulls the beam's point as the beam bends over the object, adds force without torque and"
        " shortens x_c by up to 1 / sqrt(1 + mu^2) while the contact slides. In the careful hold the"
        " beam's ringing slides the stuck point back and forth and relaxes that pull; in the paper's"
        " quicker reading the beam's own ringing moves x_c by more than the pull's 4 %. Either way"
        " eq. (18)'s error barely moves with friction, and nothing makes it grow toward 45 degrees:"
        " this physics does not reproduce the paper's trend)"
    )
    result: dict[str, Any] = {
        "friction": friction,
        "seed": seed,
        "thresholds": dict(zip(contact.DETECTORS, thresholds, strict=True)),
    }
    reproduction = Reproduction("table6", TITLES["table6"], paper, ours, result)
    if out is not None:
        runs = {f"hit_{r.orientation_deg}deg_{round(100 * r.arc_m)}cm": r.run for r in hits}
        log = write_runs(Path(out) / "table6.mcap", runs, antenna.Config(), "Table 6: the hits")
        result["log"] = str(log)
        reproduction.files.append(log)
    return reproduction


def _cm(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2f} cm"


def _mean_abs_err_cm(hits: list[contact.HitResult]) -> float | None:
    """Eq. (18)'s mean |estimated - true| contact arc length over the hits that have both (cm)."""
    errors = [
        abs(r.contact_point_m - r.true_contact_point_m)
        for r in hits
        if r.contact_point_m is not None and r.true_contact_point_m is not None
    ]
    return float(100 * np.mean(errors)) if errors else None


# Figs. 12b and 13b: under motor control only the residual of free movements crosses the
# thresholds set under complete control; the paper gives no counts.
PAPER_FALSE: dict[str, dict[str, Any]] = {
    "complete": {"false_detections": 0},
    "motor_only": {"false_detections": "some (Figs. 12b and 13b)"},
}


def _free_move_counts(profile: str, seeds: list[int], bar: Any) -> tuple[dict[str, Any], list[float]]:
    """Each mode's free moves on ``profile`` against its thresholds (calibrated under complete
    control): the counts by detector, the moves with any, the largest signal over threshold."""
    config = exploration.profile_config(profile)
    thresholds = thresholds_and_print(profile)
    counts: dict[str, Any] = {}
    for mode in ("complete", "motor_only"):
        # Seed by seed for the progress: the peaks are each move's own, the same in one call.
        rows = []
        for s in seeds:
            rows.append(contact.free_movement_peaks([s], mode, config))
            bar.update()
        over = np.vstack(rows) / np.asarray(thresholds)
        counts[mode] = {
            "free_moves": len(over),
            "false_detections": {d: int((over[:, i] > 1.0).sum()) for i, d in enumerate(contact.DETECTORS)},
            "moves_with_any": int((over > 1.0).any(axis=1).sum()),
            "peak_over_threshold": {d: float(over[:, i].max()) for i, d in enumerate(contact.DETECTORS)},
        }
    return counts, thresholds


def false_detections(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 10,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """Free movements (the three 45 degree moves of Fig. 7, no object) under complete control
    and under motor control only, on ``trials`` evaluation seeds, against the thresholds
    calibrated under complete control: how many moves each detector fires in, and its largest
    signal over its threshold. ``ours`` is the laboratory profile (the paper's experiments);
    ``ours_ideal`` the ideal one (its finite-element model), each with its own thresholds.

    Parameters
    ----------
    out
        Folder for the figures and MCAP logs; nothing is written when None.
    seed
        The first evaluation seed (sensor noise and the object's shift); not a calibration seed.
    trials
        Evaluation seeds (each runs the three moves).
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Report progress on stderr.

    Returns
    -------
    Reproduction
        ``paper`` and ``ours`` by mode: false_detections (ours by detector, with the moves,
        the moves with any, the largest signal over its threshold); details: ``ours_ideal`` in
        the same shape, what is not reproduced, seeds, thresholds.

    Raises
    ------
    ValueError
        When ``trials`` is below 1, ``seed`` below 0 or a seed is a calibration seed.
    """
    check_arguments(seed=seed, trials=trials)
    seeds = list(range(seed, seed + trials))
    contact.check_evaluation_seeds(seeds)
    label = "false_detections, free movements"
    columns: dict[str, dict[str, Any]] = {}
    thresholds: dict[str, list[float]] = {}
    with progress_bar(4 * len(seeds), label, unit="seeds", enabled=progress) as bar:
        for key, profile in (("ours", "lab"), ("ours_ideal", "ideal")):
            columns[key], thresholds[profile] = _free_move_counts(profile, seeds, bar)
    ours = columns["ours"]
    moves = f"{len(seeds)} seeds x {len(control.MOVEMENTS)} moves, no object"
    for key, name in (("ours", "laboratory"), ("ours_ideal", "ideal")):
        print(f"False detections in free movements ({moves}), {name} profile")
        for mode, row in columns[key].items():
            counts = ", ".join(f"{d} {n}" for d, n in row["false_detections"].items())
            largest = ", ".join(f"{d} {x:.2f}" for d, x in row["peak_over_threshold"].items())
            paper = PAPER_FALSE[mode]["false_detections"]
            print(
                f"{mode:>11}: {row['moves_with_any']}/{row['free_moves']} moves fire ({counts}); largest signal"
                f" over its threshold: {largest}   (paper: {paper})"
            )
    notes = []
    if ours["motor_only"]["moves_with_any"] == 0:
        ideal = columns["ours_ideal"]["motor_only"]
        notes.append(
            "false detections under motor control only on the laboratory profile: the structure's noise, which"
            " sets the derivative detectors' thresholds, is the same under either control, and r's first-mode"
            " observer follows the undamped beam's first mode, so the larger vibration stays below thresholds"
            f" with a 50 % margin (the ideal profile, whose thresholds the beam alone sets, fires in"
            f" {ideal['moves_with_any']}/{ideal['free_moves']})"
        )
    for note in notes:
        print(f"not reproduced: {note}")
    details = {
        "ours_ideal": columns["ours_ideal"],
        "not_reproduced": notes,
        "profile": "lab",
        "seeds": seeds,
        "calibration_seeds": list(contact.CALIBRATION_SEEDS),
        "thresholds": dict(zip(contact.DETECTORS, thresholds["lab"], strict=True)),
        "thresholds_ideal": dict(zip(contact.DETECTORS, thresholds["ideal"], strict=True)),
    }
    return Reproduction("false_detections", TITLES["false_detections"], PAPER_FALSE, ours, details)


def table9(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 1,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """Table 9: one hit under complete control, on the laboratory profile (``ours``, the paper's
    experimental column) and on the ideal one (``ours_ideal``, its finite-element column), each
    with the thresholds calibrated on it.

    Parameters
    ----------
    out
        Folder for the figures and MCAP logs; nothing is written when None.
    seed
        The first evaluation seed (sensor noise and the object's shift); not a calibration seed.
    trials
        Unused (one hit, as the paper); checked like every reproduction's.
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Report progress on stderr.

    Returns
    -------
    Reproduction
        ``paper`` and ``ours``: delay_ms of r, dr, s, ds; details: ``ours_ideal``, the
        approach rate, seeds, thresholds, configuration; the figure ``fig16``.

    Raises
    ------
    ValueError
        When ``trials`` is below 1, ``seed`` below 0 or a seed is a calibration seed.
    """
    check_arguments(seed=seed, trials=trials)
    contact.check_evaluation_seeds([seed])
    hits: dict[str, contact.HitResult] = {}
    thresholds: dict[str, list[float]] = {}
    with progress_bar(2, "table9, a hit on each profile", unit="hits", enabled=progress) as bar:
        for key, profile in (("ours", "lab"), ("ours_ideal", "ideal")):
            thresholds[key] = thresholds_and_print(profile)
            hits[key] = contact.hit(
                90,
                TABLE5_ARC_M,
                "complete",
                seed,
                config=exploration.profile_config(profile),
                thresholds=thresholds[key],
                estimate_point=False,
            )
            bar.update()
    columns = {key: {d: {"delay_ms": r.delays_ms[d]} for d in contact.DETECTORS} for key, r in hits.items()}
    print("Table 9: delays of the four detectors in one hit under complete control (ms)")
    print("      paper (exp. = sim.)   ours, lab   ours, ideal")

    def ms(x: float | None) -> str:
        return f"{x if x is not None else float('nan'):5.1f}"

    for d in contact.DETECTORS:
        lab, ideal = columns["ours"][d]["delay_ms"], columns["ours_ideal"][d]["delay_ms"]
        print(f"{d:>4}: {PAPER9[d]:5.1f}                 {ms(lab)}        {ms(ideal)}")
    result: dict[str, Any] = {
        "ours_ideal": columns["ours_ideal"],
        "approach_rate_rad_s": hits["ours"].approach_rate_rad_s,
        "calibration_seeds": list(contact.CALIBRATION_SEEDS),
        "config": exploration.profile_config("lab").to_dict(),
        "seed": seed,
        "thresholds": {k: dict(zip(contact.DETECTORS, t, strict=True)) for k, t in thresholds.items()},
    }
    shown = {"laboratory profile": hits["ours"], "ideal profile": hits["ours_ideal"]}
    # Each column with the thresholds calibrated on its profile.
    by_column = {"laboratory profile": thresholds["ours"], "ideal profile": thresholds["ours_ideal"]}
    figures = drawn(lambda: {"fig16": draw_signals(shown, by_column, "Fig. 16, one hit")}, "table9")
    paper = {d: {"delay_ms": v} for d, v in PAPER9.items()}
    reproduction = Reproduction("table9", TITLES["table9"], paper, columns["ours"], result, figures)
    if out is not None:
        runs = {"lab": hits["ours"].run, "ideal": hits["ours_ideal"].run}
        log = write_runs(Path(out) / "table9.mcap", runs, antenna.Config(), "Table 9")
        result["log"] = str(log)
        reproduction.files.append(log)
        paths = reproduction.save(out, formats)
        if paths:
            result["figure"] = str(paths[0])
        print(f"figure: {', '.join(map(str, paths)) or 'none'}")
    return reproduction


# Each detector's firing instant, in its own colour and style (r, dr: the residual's; s, ds: the
# sensor torque's).
DETECTOR_STYLE = {
    "r": ("tab:green", "-"),
    "dr": ("tab:purple", "--"),
    "s": ("tab:orange", "-."),
    "ds": ("tab:brown", ":"),
}


def draw_signals(
    hits: dict[str, contact.HitResult], thresholds: list[float] | dict[str, list[float]], title: str
) -> Figure:
    """The residual of eq. (16) filtered by F(s) and its derivative around the contact of each
    hit, with the thresholds, the true contact and each detector's first firing.

    Parameters
    ----------
    hits
        By label (a column each).
    thresholds
        r, dr, s, ds thresholds (r's and dr's are drawn), for all hits or by label.
    title
        What the figure reproduces, the start of each column's title.

    Returns
    -------
    Figure
        Two rows (the residual, its derivative) of one column per hit; time from the true
        contact in ms.
    """
    fig, axes = plots.new_figure(2, len(hits), size=(5.5 * len(hits) + 1.5, 6.5))
    rows = (
        (0, "residual $r_m^f$ of eq. (16), filtered (N m)"),
        (1, "$|d r_m^f / dt|$, its filtered derivative (N m/s)"),
    )
    for col, (label, r) in enumerate(hits.items()):
        ticks = r.run.states["tick"]
        t = r.run.states["time_s"]
        onset = float(np.interp(r.onset_tick or 0, ticks, t))
        window = (t > onset - 0.15) & (t < onset + 0.12)
        for row, (i, name) in enumerate(rows):
            ax = axes[row][col]
            ax.plot(1e3 * (t[window] - onset), r.signals[window, i], lw=1.0, color="tab:blue", label="signal")
            levels = thresholds[label] if isinstance(thresholds, dict) else thresholds
            ax.axhline(levels[i], color="r", ls=":", lw=1.0, label="threshold")
            ax.axvline(0.0, color="k", ls="-", lw=1.4, label="true contact")
            for detector, (colour, style) in DETECTOR_STYLE.items():
                fired = r.fired_ticks.get(detector) or []
                if fired:
                    at = 1e3 * (float(np.interp(fired[0], ticks, t)) - onset)
                    ax.axvline(at, color=colour, ls=style, lw=1.3, label=f"{detector} fires, {at:.0f} ms")
            ax.set_ylabel(name)
            ax.grid(True, alpha=0.3)
            if row == 0:
                ax.set_title(f"{title}: {label}")
            ax.set_xlabel("time from the true contact (ms)")
            ax.legend(fontsize=7, loc="upper left")
    return fig


def draw_hits(complete: contact.HitResult, motor: contact.HitResult, thresholds: list[float]) -> Figure:
    """Figs. 12-13: the first hit under complete control beside the first under motor control.

    Parameters
    ----------
    complete, motor
        The hits.
    thresholds
        The detectors' thresholds.

    Returns
    -------
    Figure
        :func:`draw_signals`'s figure.
    """
    hits = {"complete control": complete, "motor control only": motor}
    return draw_signals(hits, thresholds, "Figs. 12-13, the residual")
