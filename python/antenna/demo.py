"""The main demo: the antenna maps the slotted cylinder of the paper's Fig. 10b by tapping it.

The engine's exploration task runs on the twin at 1 kHz, taps the object every 10 mm of height
(the paper's Table 8 experiment) once under complete control and once under motor control only,
and the demo writes a folder with the report: ``report.md`` (a table like Table 8 and what each
run found), ``report.json`` (the same figures), ``fig15.png`` (the tip's trajectories and the
contacted points over the true profile) and ``taps.csv`` (every tap, estimated and true).
Then the recogniser (``antenna.recognition``) explores the same object on its own, on the
laboratory profile, and the report gains the shape it recognised beside the truth.
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import antenna
from antenna import exploration, plots, recognition
from antenna._progress import progress as progress_bar
from antenna.reproduce import exploration_tables
from antenna.reproduce._result import drawn

STEP = "10mm"


def _row(values: list[float]) -> str:
    return " | ".join("-" if not np.isfinite(v) else f"{v:.1f}" for v in values)


def report_markdown(trials: dict[str, exploration.Trial], summary: dict[str, Any]) -> str:
    """The demo's ``report.md``: a table like Table 8, what each run found, the recognised shape.

    Parameters
    ----------
    trials
        The exploration of each mode.
    summary
        :func:`main`'s summary (figures by mode, and ``recognition``).

    Returns
    -------
    str
        Markdown.
    """
    n = exploration.POINTS[STEP]
    head = "| Point | " + " | ".join(str(i + 1) for i in range(n)) + " |\n|---|" + "---|" * n + "\n"
    lines = [
        f"# Exploration of the slotted cylinder, {STEP} steps (antenna {antenna.__version__})",
        "",
        "Heights above the object's ground (mm): z is the twin's truth, z^e the engine's estimate",
        "(eqs. 18-19). The paper's Table 8 is beside it in `report.json`.",
        "",
        head.rstrip("\n"),
    ]
    for mode, t in trials.items():
        pad = [float("nan")] * (n - len(t.z_mm))
        lines.append(f"| z, {mode} | {_row(list(t.z_mm) + pad)} |")
    for mode, t in trials.items():
        pad = [float("nan")] * (n - len(t.ze_mm))
        lines.append(f"| z^e, {mode} | {_row(list(t.ze_mm) + pad)} |")
    lines.append("")
    for mode, t in trials.items():
        s = summary[mode]
        found = ", ".join(f"{a:.1f}-{b:.1f} mm" for a, b in t.grooves_mm) or "none"
        lines.append(
            f"- {mode}: step mean {s['step_mean_mm']:.2f} mm, step std (about 10 mm) {s['step_std_mm']:.2f} mm, "
            f"mean |z - z^e| {s['abs_err_mean_mm']:.2f} mm; grooves reported: {found}; "
            f"slot {'found' if t.slot_found else 'not found'}"
            + (f"; stopped: {t.stop_reason}" if t.stop_reason else "")
        )
    r = summary.get("recognition")
    if r:
        lines += [
            "",
            "## Recognised by touch",
            "",
            f"The recogniser (laboratory profile, active) explored the same object on its own: it found a "
            f"**{r['class']}** (truth: {r['truth_class']}) after {r['taps']} taps in {r['approaches']} approaches "
            f"({r['sim_s']:.0f} s simulated, {'converged' if r['converged'] else 'not converged'}).",
            "",
            "| quantity | found | truth |",
            "|---|---|---|",
        ]
        for key, scale, unit in [("radius_m", 1e3, "mm"), ("slot_width_m", 1e3, "mm"), ("slot_depth_m", 1e3, "mm")]:
            f, t = r["parameters"].get(key, float("nan")), r["truth_parameters"].get(key, float("nan"))
            lines.append(f"| {key[:-2]} ({unit}) | {scale * f:.1f} | {scale * t:.1f} |")
        lines.append("")
        lines.append("Errors: " + ", ".join(f"{k} {v:.2f}" for k, v in r["errors"].items()))
    return "\n".join(lines) + "\n"


def main(
    out: str | Path = "out/demo", seed: int = 0, formats: Sequence[str] = ("png",), progress: bool = True
) -> dict[str, Any]:
    """``python -m antenna demo``: explore the slotted cylinder in both modes, recognise it, report.

    Parameters
    ----------
    out
        The report's folder; made first, so an unwritable one fails before the runs.
    seed
        Sensor noise and the object's shift.
    formats
        Formats of ``fig15`` (png, pdf, svg).
    progress
        Report progress on stderr.

    Returns
    -------
    dict[str, Any]
        What ``report.json`` holds: by mode the step and error figures, grooves, slot found,
        stop reason, simulated and wall seconds; ``recognition``; the paper's Table 8.

    Raises
    ------
    OSError
        When the folder or a file in it cannot be written.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"antenna {antenna.__version__}: exploring the slotted cylinder (Fig. 10b) by tapping it every 10 mm")
    trials: dict[str, exploration.Trial] = {}
    summary: dict[str, Any] = {"step": STEP, "seed": seed}
    start = time.perf_counter()
    label = "demo: explore (complete, motor only), then recognise"
    with progress_bar(len(exploration.MODES) + 1, label, unit="runs", enabled=progress) as bar:
        for mode in exploration.MODES:
            t0 = time.perf_counter()
            trials[mode] = t = exploration.explore(STEP, mode, seed, log=out / f"exploration-{mode}.mcap")
            wall = time.perf_counter() - t0
            summary[mode] = exploration.summarise([t]) | {
                "grooves_mm": t.grooves_mm,
                "slot_found": t.slot_found,
                "stop_reason": t.stop_reason,
                "simulated_s": t.simulated_s,
                "wall_s": wall,
            }
            bar.update()
        t0 = time.perf_counter()
        shape = exploration.slotted_cylinder(exploration.ground_height_m(), exploration.trial_shift_m(seed))
        recognised = recognition.recognize(shape, recognition.truth_of(shape), "active", seed)
        recognition_wall = time.perf_counter() - t0
        bar.update()
    for mode, t in trials.items():
        print(
            f"  {mode.replace('_', ' ')}: {len(t.z_mm)} taps in {t.simulated_s:.0f} s simulated"
            f" ({summary[mode]['wall_s']:.1f} s)"
        )
    print(f"  recognised: {recognised.cls} after {recognised.taps} taps ({recognition_wall:.1f} s)")
    summary["recognition"] = {
        k: v for k, v in recognised.to_json().items() if k not in ("tapped_points_m", "incidence_deg", "eq18_error_m")
    }
    summary["wall_s"] = time.perf_counter() - start
    summary["paper"] = {m: exploration_tables.paper_entry(STEP, m) for m in exploration.MODES}
    figures = drawn(lambda: {"fig15": exploration_tables.draw(STEP, trials)}, "demo")
    written = [p for stem, f in figures.items() for p in plots.save(f, out / stem, formats)]
    (out / "report.md").write_text(report_markdown(trials, summary))
    (out / "report.json").write_text(json.dumps(summary, indent=2) + "\n")
    with (out / "taps.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["mode", "tap", "z_mm", "ze_mm", "arc_m", "true_arc_m", "x_m", "y_m", "true_x_m", "true_y_m"])
        for mode, t in trials.items():
            for i in range(len(t.z_mm)):
                w.writerow(
                    [mode, i, t.z_mm[i], t.ze_mm[i], t.arc_m[i], t.true_arc_m[i]]
                    + [t.points_m[i, 0], t.points_m[i, 1], t.true_points_m[i, 0], t.true_points_m[i, 1]]
                )
    for mode in exploration.MODES:
        s, t = summary[mode], trials[mode]
        found = ", ".join(f"{a:.0f} mm" for a, _ in t.grooves_mm) or "none"
        print(
            f"  {mode:>10}: steps {s['step_mean_mm']:.1f} +- {s['step_std_mm']:.1f} mm, "
            f"|z - z^e| {s['abs_err_mean_mm']:.2f} mm, groove at {found}: "
            f"slot {'FOUND' if t.slot_found else 'not found'}"
        )
    print("  the paper: slot found with complete control in 10/10 trials, with motor control only in 0/10")
    files = ", ".join(str(p) for p in [out / "report.md", out / "report.json", *written, out / "taps.csv"])
    print(f"  wrote {files} ({summary['wall_s']:.1f} s)")
    return summary
