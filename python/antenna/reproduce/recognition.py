"""Recognition over random poses of every library class (beyond the paper, its section 7).

``python -m antenna reproduce recognition [--trials N] [--json PATH]`` recognises ``N`` random
poses (default 20) of each class of :data:`antenna.recognition.KINDS` with the active strategy,
and the first :data:`UNIFORM_POSES` of them with uniform tapping as well, on the laboratory
profile (noise on). It writes, per class, the accuracy, the errors against the tolerances, the
taps of both strategies on the same poses, the angle at which the taps met the surface and eq.
(18)'s error. The paper has no figures for any of it: ``paper`` holds the issue's targets.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from antenna import recognition as rec
from antenna._progress import progress as progress_bar
from antenna.reproduce._result import Reproduction, check_arguments, drawn

if TYPE_CHECKING:
    from matplotlib.figure import Figure

NAME = "recognition"
TITLE = "Beyond the paper (its section 7): recognising random poses of every object class by touch"

UNIFORM_POSES = 5
DEFAULT_POSES = 20


def _mean(values: list[float]) -> float | None:
    finite = [v for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else None


def _worst(values: list[float]) -> float | None:
    finite = [v for v in values if np.isfinite(v)]
    return float(np.max(finite)) if finite else None


def _taps_to_tolerance(r: rec.Recognition, cap: int) -> float:
    """The taps a run took to reach the tolerances; one that stopped short of them (at the cap,
    or earlier at a safety stop) counts the cap, a lower bound of what it would need."""
    return float(r.taps if r.converged else max(r.taps, cap))


def summary(active: list[rec.Recognition], uniform: list[rec.Recognition]) -> dict[str, Any]:
    """One class's figures from its active runs and the uniform runs of its first poses.

    Parameters
    ----------
    active
        The class's active recognitions.
    uniform
        The uniform recognitions of its first poses.

    Returns
    -------
    dict[str, Any]
        Accuracy, runs, taps of both strategies, incidence (deg), eq. (18)'s error (cm) and
        the shape errors (mm, deg) with their worst.
    """
    cap = int(rec.recognition_config().to_dict()["recognition"]["max_taps"])
    right = [r for r in active if r.correct]
    out: dict[str, Any] = {
        "accuracy": len(right) / len(active) if active else None,
        "runs": len(active),
        "within_tolerance": sum(r.correct and r.within_tolerance() for r in active),
        "converged": sum(r.converged for r in active),
        "taps_active": _mean([_taps_to_tolerance(r, cap) for r in active[: len(uniform)]]),
        "taps_uniform": _mean([_taps_to_tolerance(r, cap) for r in uniform]),
        "taps_active_all": _mean([float(r.taps) for r in active]),
        "uniform_within_tolerance": sum(r.correct and r.within_tolerance() for r in uniform),
        "incidence_active_deg": _mean([float(np.mean(r.incidence_deg)) for r in active if r.incidence_deg]),
        "incidence_uniform_deg": _mean([float(np.mean(r.incidence_deg)) for r in uniform if r.incidence_deg]),
        "eq18_error_active_cm": _mean([100 * float(np.mean(r.eq18_error_m)) for r in active if r.eq18_error_m]),
        "eq18_error_uniform_cm": _mean([100 * float(np.mean(r.eq18_error_m)) for r in uniform if r.eq18_error_m]),
        "sim_s_active": _mean([r.sim_s for r in active]),
    }
    for key, name in [
        ("radius_mm", "radius_err_mm"),
        ("axis_deg", "axis_err_deg"),
        ("normal_deg", "normal_err_deg"),
        ("slot_position_mm", "slot_position_err_mm"),
        ("slot_width_mm", "slot_width_err_mm"),
        ("half_width_mm", "half_width_err_mm"),
        ("position_mm", "position_err_mm"),
    ]:
        values = [r.errors[key] for r in right if key in r.errors]
        if values:
            out[name] = _mean(values)
            out[name.replace("_err_", "_worst_")] = _worst(values)
    return out


def run(
    poses: int = DEFAULT_POSES, seed: int = 0, uniform_poses: int = UNIFORM_POSES, progress: bool = True
) -> dict[str, Any]:
    """Every class's active runs over ``poses`` seeds from ``seed`` and uniform runs over the
    first ``uniform_poses`` of them.

    Parameters
    ----------
    poses
        Random poses per class.
    seed
        The first pose's seed.
    uniform_poses
        How many of the first poses are also recognised with uniform tapping.
    progress
        Report progress on stderr.

    Returns
    -------
    dict[str, Any]
        ``ours`` (:func:`summary` by class) and ``runs`` (every recognition's JSON by
        ``class/strategy``).
    """
    rec.recognition_config()  # calibrate the thresholds once, before the threads
    jobs = [(k, seed + i, "active") for k in rec.KINDS for i in range(poses)]
    jobs += [(k, seed + i, "uniform") for k in rec.KINDS for i in range(min(uniform_poses, poses))]
    results = []
    label = "recognition, random poses"
    with ThreadPoolExecutor() as pool, progress_bar(len(jobs), label, unit="runs", enabled=progress) as bar:
        for r in pool.map(lambda j: rec.recognize_random(*j), jobs):
            results.append(r)
            bar.update()
    by: dict[tuple[str, str], list[rec.Recognition]] = {}
    for (kind, _, strategy), r in zip(jobs, results, strict=True):
        by.setdefault((kind, strategy), []).append(r)
    ours = {k: summary(by.get((k, "active"), []), by.get((k, "uniform"), [])) for k in rec.KINDS}
    return {"ours": ours, "runs": {f"{k}/{s}": [r.to_json() for r in v] for (k, s), v in by.items()}}


def reproduce(
    out: Path | None = None,
    seed: int = 0,
    trials: int = DEFAULT_POSES,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """Recognise ``trials`` random poses of every class, active, and the first ones uniform too.

    Parameters
    ----------
    out
        Folder for the figure; nothing is written when None.
    seed
        The first pose's seed.
    trials
        Random poses per class.
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Report progress on stderr (minutes).

    Returns
    -------
    Reproduction
        ``paper``: the issue's targets by class (the paper has none); ``ours``: :func:`summary`
        by class; details: ``runs``, every recognition; the figure ``recognition``.

    Raises
    ------
    ValueError
        When ``trials`` is below 1 or ``seed`` below 0.
    """
    check_arguments(seed=seed, trials=trials)
    result = run(poses=trials, seed=seed, progress=progress)
    targets = {k: {"accuracy": 0.95, "taps_active_over_uniform": 0.5} for k in rec.KINDS}
    print(f"recognition over {trials} random poses per class (laboratory profile, noise on):")
    print(
        f"{'class':18s} {'right':>6s} {'in tol':>6s} {'taps act/unif':>14s} {'radius mm':>10s} "
        f"{'axis deg':>9s} {'normal deg':>10s} {'incid. act/unif deg':>20s}"
    )
    for k, s in result["ours"].items():

        def f(x: Any, fmt: str = ".2f") -> str:
            return format(x, fmt) if isinstance(x, float) else "-"

        print(
            f"{k:18s} {f(s['accuracy'], '.0%'):>6s} {s['within_tolerance']:>6d} "
            f"{f(s['taps_active'], '.1f'):>6s}/{f(s['taps_uniform'], '.1f'):<7s} {f(s.get('radius_err_mm')):>10s} "
            f"{f(s.get('axis_err_deg')):>9s} {f(s.get('normal_err_deg')):>10s} "
            f"{f(s['incidence_active_deg'], '.1f'):>9s}/{f(s['incidence_uniform_deg'], '.1f'):<10s}"
        )
    details = {"runs": result["runs"]}
    figures = drawn(lambda: {"recognition": _figure(result)}, NAME)
    reproduction = Reproduction(NAME, TITLE, targets, result["ours"], details, figures)
    if out is not None:
        reproduction.save(out, formats)
    return reproduction


def _figure(result: dict[str, Any]) -> Figure:
    from antenna import plots

    kinds = list(result["ours"])
    fig, axes = plots.new_figure(1, 2, size=(10, 3.6))
    acc = [100 * (result["ours"][k]["accuracy"] or 0.0) for k in kinds]
    axes[0, 0].bar(kinds, acc, color="tab:blue")
    axes[0, 0].axhline(95, color="k", ls="--", lw=1, label="target 95 %")
    axes[0, 0].set_ylabel("recognised right (% of the poses)")
    axes[0, 0].set_title("Class recognised, active strategy")
    axes[0, 0].set_ylim(0, 105)
    axes[0, 0].tick_params(axis="x", rotation=30)
    x = np.arange(len(kinds))
    act = [result["ours"][k]["taps_active"] or 0.0 for k in kinds]
    uni = [result["ours"][k]["taps_uniform"] or 0.0 for k in kinds]
    axes[0, 1].bar(x - 0.2, act, 0.4, label="active")
    axes[0, 1].bar(x + 0.2, uni, 0.4, label="uniform")
    axes[0, 1].set_xticks(x, kinds, rotation=30)
    axes[0, 1].set_ylabel("taps to the tolerances (count)")
    axes[0, 1].set_title("Taps: active against uniform tapping")
    # Below the panels: inside, the legends would cover bars that reach the top.
    handles = [h for ax in axes[0] for h in ax.get_legend_handles_labels()[0]]
    fig.legend(handles=handles, loc="outside lower center", ncols=3)
    fig.suptitle("Recognition by touch over random poses (beyond the paper)")
    return fig
