"""``bench exploration``: the exploration task's throughput on the twin and the main demo's
wall time, every run through the robot's runner (``Twin.run(explore=True)``: the session, the
runner on a simulated clock, the engine's own task).

- ``points_per_sim_s``: contacted points per simulated second of the 10 mm exploration under
  complete control (every phase included: approach, press, the 4 s hold eq. 18 averages over,
  release, retract, step), with ``abs_err_mean_mm``, its mean |z - z^e|: the paper's accuracy
  (its Table 8 under complete control: 0.8 mm) is the bar the throughput is quoted at.
- Beside it, in the same run, the same exploration under motor control only: the same
  throughput by construction (the same task) and the accuracy it reaches, as the ratio
  ``motor_only_step_std_mm / step_std_mm``.
- ``demo_wall_s``: the wall time of the main demo (both explorations and the report), with the
  real-time factor of the twin and the engine together.

``bench exploration --fast`` (:func:`bench_fast`): the fast touch taps (``PROTOCOLS["fast"]``) of
the 10 mm exploration on the laboratory profile, 10 trials per mode: taps per simulated second
(the whole exploration, positioning included), |z - z^e| and the slot's count; under motor control
only the same, reported (the paper's experiment fails without the outer loop, and so does this).
"""

from __future__ import annotations

import tempfile
import time
from typing import Any

import numpy as np

from antenna import demo, exploration
from antenna._progress import progress


def bench(quick: bool = False) -> dict[str, Any]:
    """``bench exploration``: the 10 mm exploration's throughput and accuracy in both modes, and
    the main demo's wall time; print the report.

    Parameters
    ----------
    quick : bool, default False
        2 trials per mode instead of 5 (seeds 0 to trials - 1), for a smoke test; the demo
        runs whole either way.

    Returns
    -------
    dict of str to Any
        ``points_per_sim_s`` (contacted points per simulated second under complete control),
        ``abs_err_mean_mm`` and ``step_std_mm`` (mm; None when no tap was usable), the same
        under motor control only (``motor_only_abs_err_mean_mm``,
        ``motor_only_step_std_mm``), ``step_std_ratio`` (motor only over complete),
        ``demo_wall_s`` (s), ``demo_real_time_factor`` (simulated over wall seconds) and
        ``trials`` (per mode).
    """
    trials = 2 if quick else 5
    with progress(2 * trials, "bench exploration", unit="explorations") as bar:
        complete: list[exploration.Trial] = []
        motor: list[exploration.Trial] = []
        for mode, trials_of_mode in (("complete", complete), ("motor_only", motor)):
            for s in range(trials):
                trials_of_mode.append(exploration.explore("10mm", mode, s))
                bar.update()
    c, m = exploration.summarise(complete), exploration.summarise(motor)
    points = sum(int(np.isfinite(t.ze_mm).sum()) for t in complete)
    simulated = sum(t.simulated_s for t in complete)
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        summary = demo.main(out)
        demo_wall = time.perf_counter() - start
    demo_simulated = sum(summary[mode]["simulated_s"] for mode in exploration.MODES)
    result: dict[str, Any] = {
        "points_per_sim_s": points / simulated,
        "abs_err_mean_mm": c["abs_err_mean_mm"],
        "step_std_mm": c["step_std_mm"],
        "motor_only_abs_err_mean_mm": m["abs_err_mean_mm"],
        "motor_only_step_std_mm": m["step_std_mm"],
        "step_std_ratio": m["step_std_mm"] / c["step_std_mm"],
        "demo_wall_s": demo_wall,
        "demo_real_time_factor": demo_simulated / demo_wall,
        "trials": trials,
    }
    print(f"bench exploration: the 10 mm exploration of the slotted cylinder, {trials} trials per mode")
    print(
        f"  complete control: {result['points_per_sim_s']:.3f} points per simulated s at "
        f"|z - z^e| {c['abs_err_mean_mm']:.2f} mm (the paper: 0.8 mm), step std {c['step_std_mm']:.2f} mm"
    )
    print(
        f"  motor control only (same task): |z - z^e| {m['abs_err_mean_mm']:.2f} mm, step std "
        f"{m['step_std_mm']:.2f} mm: {result['step_std_ratio']:.1f}x the step irregularity"
    )
    print(f"  main demo: {demo_wall:.1f} s wall ({result['demo_real_time_factor']:.0f}x real time)")
    return result


def fast_trials(mode: str, trials: int, step: str = "10mm") -> list[exploration.Trial]:
    """The fast touch taps on the laboratory profile (thresholds calibrated on their own free
    approaches), seeds 0 to ``trials`` - 1.

    Parameters
    ----------
    mode : str
        The control mode: ``"complete"`` or ``"motor_only"``.
    trials : int
        How many explorations, one per seed.
    step : str, default "10mm"
        The height step, ``"20mm"`` or ``"10mm"``.

    Returns
    -------
    list of antenna.exploration.Trial
        One exploration per seed, with the ``fast`` protocol
        (:data:`antenna.exploration.PROTOCOLS`).

    Raises
    ------
    antenna.InputError
        On an unknown ``step``.
    """
    config = exploration.exploration_config("lab", "fast")
    return [exploration.explore(step, mode, s, config, protocol="fast") for s in range(trials)]


def fast_summary(trials: list[exploration.Trial]) -> dict[str, Any]:
    """The figures of fast taps: their rate, their accuracy and whether the slot was found.

    Parameters
    ----------
    trials : list of antenna.exploration.Trial
        Explorations of one step and mode (:func:`fast_trials`).

    Returns
    -------
    dict of str to Any
        ``taps_per_sim_s`` (every tap, touched or lost, per simulated second of the whole
        explorations), ``abs_err_mean_mm`` and ``step_std_mm`` (mm; None when no tap was
        usable), ``slot_found_trials``, ``trials`` and ``stop_reasons`` (the distinct reasons
        the tasks stopped early, sorted).

    Raises
    ------
    antenna.InputError
        When there are no trials.
    """
    s = exploration.summarise(trials)
    taps = sum(len(t.z_mm) for t in trials)
    simulated = sum(t.simulated_s for t in trials)
    return {
        "taps_per_sim_s": taps / simulated,
        "abs_err_mean_mm": s["abs_err_mean_mm"],
        "step_std_mm": s["step_std_mm"],
        "slot_found_trials": s["slot_found_trials"],
        "trials": s["trials"],
        "stop_reasons": sorted({t.stop_reason for t in trials if t.stop_reason}),
    }


def bench_fast(quick: bool = False) -> dict[str, Any]:
    """``bench exploration --fast``: the fast touch taps of the 10 mm exploration on the
    laboratory profile, under complete control and under motor control only; print the report.

    Parameters
    ----------
    quick : bool, default False
        3 trials per mode instead of 10, for a smoke test.

    Returns
    -------
    dict of str to Any
        The complete control's figures as :func:`fast_summary` gives them, and under
        ``motor_only`` the same of motor control only.
    """
    trials = 3 if quick else 10
    result = fast_summary(fast_trials("complete", trials))
    result["motor_only"] = fast_summary(fast_trials("motor_only", trials))
    print(f"bench exploration --fast: touch taps of the slotted cylinder, 10 mm steps, laboratory, {trials} trials")

    def line(name: str, r: dict[str, Any]) -> str:
        err = "n/a" if r["abs_err_mean_mm"] is None else f"{r['abs_err_mean_mm']:.2f} mm"
        stops = f", stopped: {', '.join(r['stop_reasons'])}" if r["stop_reasons"] else ""
        return (
            f"  {name}: {r['taps_per_sim_s']:.2f} taps per simulated s, |z - z^e| {err}, slot found"
            f" {r['slot_found_trials']}/{r['trials']}{stops}"
        )

    print(line("complete control", result))
    print(line("motor control only", result["motor_only"]))
    return result
