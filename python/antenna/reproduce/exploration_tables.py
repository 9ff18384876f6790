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

import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

import antenna
from antenna import exploration, plots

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
) -> list[exploration.Trial]:
    """The explorations of ``seeds`` on ``profile`` with ``protocol``; with ``first_log``, the
    first one's run is written there as MCAP."""
    trials: list[exploration.Trial] = []
    config = column_config(profile)

    def one(seed: int) -> exploration.Trial:
        log = first_log if seed == seeds[0] else None
        return exploration.explore(step, mode, seed, config=config, log=log, protocol=protocol)

    with ThreadPoolExecutor() as pool:
        for i, t in enumerate(pool.map(one, seeds)):
            trials.append(t)
            if label:
                print(f"\r  {label}: {i + 1}/{len(seeds)} explorations", end="", file=sys.stderr, flush=True)
    if label:
        print(file=sys.stderr)
    return trials


def draw(step: str, firsts: dict[str, exploration.Trial], path: Path) -> Path:
    """Fig. 14/15: the tip's trajectories and the contacted points over the true profile."""
    colours = {"complete": "tab:blue", "motor_only": "tab:red"}
    fig, axes = plots.new_figure(1, 2, size=(12, 5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    axes[0][0].remove()
    for mode, t in firsts.items():
        tip = t.tip_m
        ax3.plot(tip[:, 0], tip[:, 1], 1e3 * (tip[:, 2] - t.ground_m), color=colours[mode], lw=0.6, label=mode)
    ax3.set_xlabel("X (m)")
    ax3.set_ylabel("Y (m)")
    ax3.set_zlabel("height above the object's ground (mm)")
    ax3.set_title(f"tip trajectories, {step} steps")
    ax3.legend()
    ax = axes[0][1]
    # The true profile: the cylinder's side along the sweep, the slot 10 mm deep.
    depth = np.array([0.0, 0.0, 10.0, 10.0, 0.0, 0.0])
    lo, hi = exploration.SLOT_MM
    height = np.array([-20.0, lo, lo, hi, hi, 140.0])
    ax.plot(depth, height, color="0.4", lw=2, label="object (true)")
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
        ax.plot(d, t.ze_mm[ok], "o", mfc="none", color=colours[mode], label=f"{mode}: estimated")
    ax.set_xlabel("depth along the sweep beyond the surface (mm)")
    ax.set_ylabel("height above the object's ground (mm)")
    ax.set_title("contacted points")
    ax.set_xlim(-8, 16)
    ax.legend(fontsize=8)
    return plots.save(fig, path)


# What each column of ours is: the profile, the protocol.
COLUMNS = {"ours": ("lab", "paper"), "ours_careful": ("ideal", "careful")}


def column_config(profile: str) -> antenna.Config:
    """The profile with the thresholds its explorations use (:func:`exploration.exploration_config`)."""
    return exploration.exploration_config(profile)


def _column(step: str, seeds: list[int], profile: str, protocol: str, log_prefix: Path | None) -> dict[str, Any]:
    summary: dict[str, dict[str, Any]] = {}
    firsts: dict[str, exploration.Trial] = {}
    stops: dict[str, list[str]] = {}
    for mode in exploration.MODES:
        log = Path(f"{log_prefix}-{mode}.mcap") if log_prefix else None
        ts = run_trials(step, mode, seeds, f"{step}, {profile}, {protocol}, {mode}", log, profile, protocol)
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
    reach, each with the cause measured (README, Tables 7-8)."""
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


def _table(step: str, figure: str, out: Path | None, seed: int, trials: int) -> dict[str, Any]:
    seeds = list(range(seed, seed + trials))
    table = "7" if step == "20mm" else "8"
    paper = {mode: paper_entry(step, mode) for mode in exploration.MODES}
    result: dict[str, Any] = {"paper": {step: paper}, "seeds": seeds, "stopped": {}, "columns": {}}
    firsts: dict[str, exploration.Trial] = {}
    for name, (profile, protocol) in COLUMNS.items():
        prefix = out / f"table{table}-{name}" if out else None
        column = _column(step, seeds, profile, protocol, prefix)
        result[name] = {step: column["summary"]}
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
    if out is not None:
        path = draw(step, firsts, Path(out) / f"{figure}.png")
        print(f"wrote {path}")
        result["figure"] = str(path)
    return result


def table7(out: Path | None = None, seed: int = 0, trials: int = 10, **_: Any) -> dict[str, Any]:
    return _table("20mm", "fig14", out, seed, trials)


def table8(out: Path | None = None, seed: int = 0, trials: int = 10, **_: Any) -> dict[str, Any]:
    return _table("10mm", "fig15", out, seed, trials)
