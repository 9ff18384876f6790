"""Tables 7 and 8 and Figs. 14 and 15: mapping the slotted cylinder by tapping it.

Each table runs :func:`antenna.exploration.explore` with one height step (20 mm, 5 taps:
Table 7; 10 mm, 10 taps: Table 8) under complete control and under motor control only,
``trials`` times each with different seeds: ``ours`` on the laboratory profile with the paper's
protocol (quick taps, eq. (18) read around the detection), ``ours_careful`` on the ideal profile
with the careful protocol (1 s to settle and 3 s averaged at every tap), each with the
detectors' thresholds calibrated on its profile. It prints beside the paper's values the first
trial's contacted heights z (the twin's truth, where the paper used its optical tracker) and z^e
(the engine's estimate, eqs. 18-19), then over all trials the mean of the differences between
consecutive contacted points, their standard deviation about the nominal step (the paper's
figure), the mean and standard deviation of |z - z^e|, and in how many trials the slot was
found. The figure (Fig. 14 or 15) shows the first trial's tip trajectories in both modes and the
contacted points over the object's true profile.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import antenna
from antenna import exploration, plots
from antenna._progress import progress as progress_bar
from antenna.reproduce._result import Reproduction, check_arguments, drawn

if TYPE_CHECKING:
    from matplotlib.figure import Figure

TITLES = {
    "20mm": "Table 7 and Fig. 14: mapping the slotted cylinder by tapping it every 20 mm",
    "10mm": "Table 8 and Fig. 15: mapping the slotted cylinder by tapping it every 10 mm",
}

PAPER = {
    "20mm": {
        "complete": {"z_mm": [0.1, 20.8, 40.8, 59.7, 80.5], "ze_mm": [0.0, 21.5, 42.5, 60.0, 80.0]},
        "motor_only": {"z_mm": [-3.0, 55.7, 74.7, 73.2, 81.6], "ze_mm": [-18.0, 67.5, 75.5, 76.0, 73.5]},
    },
    "10mm": {
        "complete": {
            "z_mm": [0.1, 9.8, 21.5, 30.1, 41.1, 51.2, 59.6, 69.8, 81.3, 89.6],
            "ze_mm": [0.0, 10.5, 21.0, 28.5, 39.5, 52.0, 59.0, 70.0, 80.0, 88.5],
        },
        "motor_only": {
            "z_mm": [-1.1, 40.0, 52.6, 53.1, 54.2, 71.0, 84.5, 84.7, 80.5, 81.3],
            "ze_mm": [1.0, 41.0, 54.0, 51.0, 42.5, 62.0, 79.0, 74.5, 84.0, 91.0],
        },
    },
}
# Section 6.4's figures (the step's mean and its standard deviation about the nominal step) and
# the trials that found the slot, out of ten.
PAPER_SUMMARY = {
    "20mm": {"complete": (20.1, 0.8, 10), "motor_only": (21.2, 22.9, 0)},
    "10mm": {"complete": (10.0, 1.2, 10), "motor_only": (9.2, 13.2, 0)},
}


def paper_entry(step: str, mode: str) -> dict[str, Any]:
    """The paper's Table 7 or 8 column and section 6.4's figures for one step and mode.

    Parameters
    ----------
    step
        ``"20mm"`` or ``"10mm"``.
    mode
        ``"complete"`` or ``"motor_only"``.

    Returns
    -------
    dict[str, Any]
        z_mm, ze_mm, step_mean_mm, step_std_mm, abs_err_mean_mm, abs_err_std_mm,
        slot_found_trials, trials.
    """
    z, ze = PAPER[step][mode]["z_mm"], PAPER[step][mode]["ze_mm"]
    mean, std, found = PAPER_SUMMARY[step][mode]
    errs = np.abs(np.subtract(z, ze))
    return {
        "z_mm": z,
        "ze_mm": ze,
        "step_mean_mm": mean,
        "step_std_mm": std,
        "abs_err_mean_mm": float(errs.mean()),
        "abs_err_std_mm": float(errs.std()),
        "slot_found_trials": found,
        "trials": 10,
    }


def run_trials(
    step: str,
    mode: str,
    seeds: list[int],
    label: str = "",
    first_log: Path | None = None,
    profile: str = "ideal",
    protocol: str = "careful",
    progress: bool = True,
) -> list[exploration.Trial]:
    """The explorations of ``seeds`` on ``profile`` with ``protocol``, in threads.

    Parameters
    ----------
    step, mode
        The height step and the control mode.
    seeds
        One exploration per seed.
    label
        What the progress says; no progress when empty.
    first_log
        When given, the first exploration's run is written there as MCAP.
    profile, protocol
        The profile (``"ideal"``, ``"lab"``) and protocol (``"careful"``, ``"paper"``).
    progress
        Report progress on stderr.

    Returns
    -------
    list[exploration.Trial]
        The explorations, in the order of ``seeds``.
    """
    trials: list[exploration.Trial] = []
    config = column_config(profile)

    def one(seed: int) -> exploration.Trial:
        log = first_log if seed == seeds[0] else None
        return exploration.explore(step, mode, seed, config=config, log=log, protocol=protocol)

    bar = progress_bar(len(seeds), label, unit="explorations", enabled=progress and bool(label))
    with ThreadPoolExecutor() as pool, bar:
        for t in pool.map(one, seeds):
            trials.append(t)
            bar.update()
    return trials


# Each mode its colour, line style and marker, so that neither hides the other.
MODE_STYLE = {
    "complete": {"color": "tab:blue", "ls": "-", "marker": "o", "label": "complete control"},
    "motor_only": {"color": "tab:red", "ls": "--", "marker": "^", "label": "motor control only"},
}


def draw(step: str, firsts: dict[str, exploration.Trial]) -> Figure:
    """Fig. 14/15: the tip's trajectories and the contacted points over the true profile, in mm.

    Parameters
    ----------
    step
        ``"20mm"`` (Fig. 14) or ``"10mm"`` (Fig. 15).
    firsts
        One exploration per mode.

    Returns
    -------
    Figure
        The figure.
    """
    number = "14" if step == "20mm" else "15"
    fig, axes = plots.new_figure(1, 2, size=(13, 5.5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    axes[0][0].remove()
    for mode, t in firsts.items():
        tip, style = 1e3 * t.tip_m, MODE_STYLE[mode]
        height = tip[:, 2] - 1e3 * t.ground_m
        ax3.plot(tip[:, 0], tip[:, 1], height, color=style["color"], ls=style["ls"], lw=0.7, label=style["label"])
    ax3.set_xlabel("X (mm)")
    ax3.set_ylabel("Y (mm)")
    ax3.set_zlabel("height above the object's ground (mm)")
    ax3.set_title(f"Fig. {number}: tip trajectories, {step[:-2]} mm steps")
    ax3.legend(loc="upper left")
    ax = axes[0][1]
    # The true profile: the cylinder's side along the sweep, the slot 10 mm deep.
    depth = np.array([0.0, 0.0, 10.0, 10.0, 0.0, 0.0])
    lo, hi = exploration.SLOT_MM
    height = np.array([-20.0, lo, lo, hi, hi, 140.0])
    ax.plot(depth, height, color="0.4", lw=2, label="object (true profile)")
    for mode, t in firsts.items():
        ok = np.isfinite(t.points_m).all(axis=1)
        if not ok.any():
            continue
        p = antenna._engine.profile(t.points_m[ok], 1.0, 0.004)
        order = np.argsort(p["index"])
        # Depth beyond the object's surface line, taken from the truth's points at the surface.
        tp = antenna._engine.profile(t.true_points_m[ok], 1.0, 0.004)
        surface = np.asarray(tp["depth_m"])[~np.asarray(tp["in_groove"])]
        offset = float(np.median(surface)) if surface.size else 0.0
        d = 1e3 * (np.asarray(p["depth_m"])[order] - offset)
        style = MODE_STYLE[mode]
        ax.plot(
            d,
            t.ze_mm[ok],
            style["marker"],
            ms=7,
            mfc="none",
            mew=1.4,
            color=style["color"],
            label=f"{style['label']}: estimated points",
        )
    ax.set_xlabel("depth along the sweep beyond the surface (mm)")
    ax.set_ylabel("height above the object's ground (mm)")
    ax.set_title(f"Fig. {number}: contacted points over the object's profile")
    ax.set_xlim(-8, 16)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    return fig


# What each column of ours is: the profile, the protocol.
COLUMNS = {"ours": ("lab", "paper"), "ours_careful": ("ideal", "careful")}


def column_config(profile: str) -> antenna.Config:
    """The profile with the thresholds its explorations use (:func:`exploration.exploration_config`).

    Parameters
    ----------
    profile
        ``"ideal"`` or ``"lab"``.

    Returns
    -------
    antenna.Config
        The configuration.
    """
    return exploration.exploration_config(profile)


def _column(
    step: str, seeds: list[int], profile: str, protocol: str, log_prefix: Path | None, progress: bool = True
) -> dict[str, Any]:
    summary: dict[str, dict[str, Any]] = {}
    firsts: dict[str, exploration.Trial] = {}
    stops: dict[str, list[str]] = {}
    for mode in exploration.MODES:
        log = Path(f"{log_prefix}-{mode}.mcap") if log_prefix else None
        label = f"table{'7' if step == '20mm' else '8'}, {profile} profile, {protocol} protocol, {mode}"
        ts = run_trials(step, mode, seeds, label, log, profile, protocol, progress)
        summary[mode] = exploration.summarise(ts)
        firsts[mode] = ts[0]
        stops[mode] = [f"seed {t.seed}: {t.stop_reason}" for t in ts if t.stop_reason]
    return {"summary": summary, "firsts": firsts, "stops": stops}


def _print(step: str, name: str, paper: dict[str, Any], ours: dict[str, Any], stops: dict[str, list[str]]) -> None:
    profile, protocol = COLUMNS[name]
    table = "7" if step == "20mm" else "8"
    print(f"Table {table}, {name} ({profile} profile, {protocol} protocol): first trial's heights (mm; paper / ours)")
    for mode in exploration.MODES:
        for key, label in (("z_mm", "z"), ("ze_mm", "z^e")):
            cells = "".join(
                f"{p:>7.1f}/{o:<6.1f}" for p, o in zip(paper[mode][key], ours[mode][key] + [np.nan] * 10, strict=False)
            )
            print(f"  {label:>3} {mode:>10}: {cells}")
    trials = ours[exploration.MODES[0]]["trials"]
    print(f"  over {trials} trials (paper / ours):")
    for mode in exploration.MODES:
        p, o = paper[mode], ours[mode]

        def f(x: float | None) -> str:
            return "nan" if x is None else f"{x:.2f}"

        print(
            f"  {mode:>10}: step mean {p['step_mean_mm']:.1f}/{f(o['step_mean_mm'])} mm, "
            f"step std {p['step_std_mm']:.1f}/{f(o['step_std_mm'])} mm, "
            f"|z - z^e| {p['abs_err_mean_mm']:.2f}/{f(o['abs_err_mean_mm'])} "
            f"+- {p['abs_err_std_mm']:.2f}/{f(o['abs_err_std_mm'])} mm, "
            f"slot found {p['slot_found_trials']}/10 / {o['slot_found_trials']}/{o['trials']}"
        )
        if stops[mode]:
            print(f"    stopped early: {', '.join(stops[mode])}")


def not_reproduced(ours: dict[str, dict[str, Any]]) -> list[str]:
    """What of the issue's figures for the laboratory with the paper's protocol this run does not
    reach, each with the cause measured (docs/reproductions.md, Tables 7-8).

    Parameters
    ----------
    ours
        The ``ours`` column's summary by mode.

    Returns
    -------
    list[str]
        One sentence per figure not reached; empty when all are.
    """
    notes = []
    c, m = ours["complete"], ours["motor_only"]
    if c["slot_found_trials"] < 0.9 * c["trials"]:
        notes.append(
            f"complete control finds the slot in {c['slot_found_trials']}/{c['trials']} (paper 10/10): the"
            " vibration each quick tap leaves in the beam (the pinned beam's ring near 100 rad/s, which the"
            " motor loops of the press and release do not damp) scatters the points' depth, read by eq. (19)"
            " as the beam meets the object, by about 2 mm against the profile's 4 mm groove test, and now and"
            " then fires ds in an approach before the contact"
        )
    if m["step_std_mm"] is not None and m["step_std_mm"] < 5.0:
        notes.append(
            f"motor control only scatters the steps by {m['step_std_mm']:.1f} mm (paper 22.9 and 13.2 mm):"
            " the task's smooth steps and approaches leave a few millimetres of vibration at the contact,"
            " and the paper does not give its own moves"
        )
    return notes


def _table(
    step: str, figure: str, out: Path | None, seed: int, trials: int, formats: Sequence[str], progress: bool
) -> Reproduction:
    check_arguments(seed=seed, trials=trials)
    seeds = list(range(seed, seed + trials))
    table = "7" if step == "20mm" else "8"
    paper = {mode: paper_entry(step, mode) for mode in exploration.MODES}
    result: dict[str, Any] = {"seeds": seeds, "stopped": {}, "columns": {}}
    firsts: dict[str, exploration.Trial] = {}
    ours: dict[str, Any] = {}
    for name, (profile, protocol) in COLUMNS.items():
        prefix = out / f"table{table}-{name}" if out else None
        column = _column(step, seeds, profile, protocol, prefix, progress)
        result[name] = {step: column["summary"]}
        if name == "ours":
            ours = result.pop(name)
        result["stopped"][name] = column["stops"]
        result["columns"][name] = {
            "profile": profile,
            "protocol": protocol,
            "exploration": exploration.PROTOCOLS[protocol],
            "thresholds": column_config(profile).to_dict()["detection"]["thresholds"],
        }
        _print(step, name, paper, column["summary"], column["stops"])
        if name == "ours":
            firsts = column["firsts"]
            result["not_reproduced"] = not_reproduced(column["summary"])
            for note in result["not_reproduced"]:
                print(f"  not reproduced: {note}")
    result["setup"] = {
        "contact_arc_m": exploration.CONTACT_ARC_M,
        "contact_azimuth_rad": exploration.CONTACT_AZIMUTH_RAD,
        "slot_mm": list(exploration.SLOT_MM),
        "slot_tolerance_mm": exploration.SLOT_TOLERANCE_MM,
        "step_std_about": "the nominal step, as the paper",
    }
    result["config"] = exploration.config_for(
        step, "complete", seed, exploration.profile_config("lab"), "paper"
    ).to_dict()
    figures = drawn(lambda: {figure: draw(step, firsts)}, f"table{table}")
    reproduction = Reproduction(f"table{table}", TITLES[step], {step: paper}, ours, result, figures)
    if out is not None:
        paths = reproduction.save(out, formats)
        reproduction.files += [Path(out) / f"table{table}-{n}-{m}.mcap" for n in COLUMNS for m in exploration.MODES]
        if paths:
            result["figure"] = str(paths[0])
        print(f"wrote {', '.join(map(str, paths)) or 'no figure'}")
    return reproduction


def table7(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 10,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """Table 7 and Fig. 14: the slotted cylinder explored in 20 mm steps, ``trials`` times per mode.

    Parameters
    ----------
    out
        Folder for the figure and the first explorations' MCAP logs; nothing is written when None.
    seed
        The first seed (sensor noise and the object's shift).
    trials
        Explorations per mode and column (the paper's ten).
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Report progress on stderr.

    Returns
    -------
    Reproduction
        ``paper`` and ``ours`` (laboratory profile, paper's protocol): by step and mode the
        first trial's z_mm and ze_mm and the step, error and slot figures; details:
        ``ours_careful`` (ideal profile, careful protocol), seeds, early stops, columns, setup,
        configuration, what is not reproduced; the figure ``fig14``.

    Raises
    ------
    ValueError
        When ``trials`` is below 1 or ``seed`` below 0.
    """
    return _table("20mm", "fig14", out, seed, trials, formats, progress)


def table8(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 10,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """Table 8 and Fig. 15: the slotted cylinder explored in 10 mm steps, ``trials`` times per mode.

    Parameters
    ----------
    out
        Folder for the figure and the first explorations' MCAP logs; nothing is written when None.
    seed
        The first seed (sensor noise and the object's shift).
    trials
        Explorations per mode and column (the paper's ten).
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Report progress on stderr.

    Returns
    -------
    Reproduction
        ``paper`` and ``ours`` (laboratory profile, paper's protocol): by step and mode the
        first trial's z_mm and ze_mm and the step, error and slot figures; details:
        ``ours_careful`` (ideal profile, careful protocol), seeds, early stops, columns, setup,
        configuration, what is not reproduced; the figure ``fig15``.

    Raises
    ------
    ValueError
        When ``trials`` is below 1 or ``seed`` below 0.
    """
    return _table("10mm", "fig15", out, seed, trials, formats, progress)
