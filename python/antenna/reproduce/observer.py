"""Beyond the paper: the dynamic observer against eq. (19), on the laboratory profile.

The paper's section 7 proposes "a dynamic observer [...] using also past measurements in
combination with a dynamic model of the link". The engine runs one beside eq. (19) at every tick
(``antenna_core::estimation::observer``: a Kalman filter on three modes of each plane, driven by
the encoders and the voltages, corrected by the coupling torques at the sensor's latency). Here
both are compared with the twin's tip in Table 4's experiment: the 45 degree moves in 1.2 s under
motor control only, on the laboratory profile with its sensor noise (``ours``); the same without
noise, and on the ideal profile, beside. The paper's own E_m and E_max are eq. (19)'s on its
noise-free finite-element model. The tip's velocity is compared too (the twin's, differentiated).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import antenna
from antenna import control, plots
from antenna._progress import progress as progress_bar
from antenna.reproduce._result import Reproduction, check_arguments, drawn
from antenna.reproduce.table4 import PAPER as TABLE4

if TYPE_CHECKING:
    from matplotlib.figure import Figure

NAME = "observer"
TITLE = "Beyond the paper (its section 7): a dynamic observer of the tip beside eq. (19)"

MOVEMENTS = ("azimuthal", "attitude", "combined")
PAPER = {m: TABLE4[m]["l"] for m in MOVEMENTS}


def tip_errors(config: antenna.Config, movement: str) -> dict[str, Any]:
    """One move under motor control only: per tick, the 3D error of eq. (19)'s and the observer's
    tip, and the error of the observer's tip velocity.

    Parameters
    ----------
    config
        The antenna (profile, noise).
    movement
        A key of ``control.MOVEMENTS``.

    Returns
    -------
    dict[str, Any]
        ``time_s``, ``eq19_mm``, ``observer_mm``, ``velocity_mm_s`` per tick and the tip's
        ``peak_speed_mm_s``.
    """
    c = config.updated({"control": {"mode": "motor_only"}})
    twin = antenna.Twin(c)
    ticks = int(round((control.MOVE_START_S + control.MOVE_DURATION_S + 2.1) / twin.tick_s))
    reference = antenna.joint_move(
        [0.0, 0.0], control.MOVEMENTS[movement], control.MOVE_DURATION_S, ticks, control.MOVE_START_S, twin.tick_s
    )
    length = c.to_dict()["beam"]["length_m"]
    run = twin.run(reference=reference, points=[length])
    truth = run.truth["point_positions_m"][:, 0, :]
    states = run.states
    velocity = np.gradient(truth, twin.tick_s, axis=0)
    return {
        "time_s": run.truth["time_s"],
        "eq19_mm": 1e3 * np.linalg.norm(states["tip_position_m"] - truth, axis=1),
        "observer_mm": 1e3 * np.linalg.norm(states["observed_tip_position_m"] - truth, axis=1),
        "velocity_mm_s": 1e3 * np.linalg.norm(states["observed_tip_velocity_m_s"] - velocity, axis=1),
        "peak_speed_mm_s": float(1e3 * np.linalg.norm(velocity, axis=1).max()),
    }


def summary(errors: dict[str, Any]) -> dict[str, Any]:
    """E_m and E_max of both estimators and the velocity error of one move.

    Parameters
    ----------
    errors
        :func:`tip_errors`'s result.

    Returns
    -------
    dict[str, Any]
        ``eq19`` and ``observer`` (E_m_mm, E_max_mm), the velocity error's mean and max (mm/s)
        and the peak speed.
    """

    def stats(e: np.ndarray) -> dict[str, float]:
        return {"E_m_mm": float(e.mean()), "E_max_mm": float(e.max())}

    return {
        "eq19": stats(errors["eq19_mm"]),
        "observer": stats(errors["observer_mm"]),
        "velocity_error_mean_mm_s": float(errors["velocity_mm_s"].mean()),
        "velocity_error_max_mm_s": float(errors["velocity_mm_s"].max()),
        "peak_speed_mm_s": errors["peak_speed_mm_s"],
    }


def reproduce(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 1,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """The observer and eq. (19) against the twin's tip in Table 4's moves, on three profiles.

    Parameters
    ----------
    out
        Folder for the figure; nothing is written when None.
    seed
        The force/torque sensor's noise seed.
    trials
        Unused (one run per move); checked like every reproduction's.
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Report progress on stderr.

    Returns
    -------
    Reproduction
        ``paper``: eq. (19)'s E_m and E_max in the combined move; ``ours``: eq. (19)'s and the
        observer's on the laboratory profile; details: every movement and profile; the figure
        ``observer``.

    Raises
    ------
    ValueError
        When ``trials`` is below 1 or ``seed`` below 0.
    """
    check_arguments(seed=seed, trials=trials)
    lab = antenna.Config.paper_lab().updated({"sensors": {"force_torque": {"seed": seed}}})
    profiles = {
        "laboratory": lab,
        "laboratory_noise_free": lab.updated({"sensors": {"force_torque": {"noise_enabled": False}}}),
        "ideal": antenna.Config().updated({"sensors": {"force_torque": {"seed": seed}}}),
    }
    traces: dict[tuple[str, str], dict[str, Any]] = {}
    with progress_bar(len(profiles) * len(MOVEMENTS), "observer", unit="moves", enabled=progress) as bar:
        for p, c in profiles.items():
            for m in MOVEMENTS:
                traces[(p, m)] = tip_errors(c, m)
                bar.update()
    by_profile = {p: {m: summary(traces[(p, m)]) for m in MOVEMENTS} for p in profiles}
    combined = by_profile["laboratory"]["combined"]
    paper = {"eq19": PAPER["combined"]}
    ours = {"eq19": combined["eq19"], "observer": combined["observer"]}
    details: dict[str, Any] = {
        "movements": by_profile,
        "paper_movements": PAPER,
        "seed": seed,
    }
    print("The dynamic observer beside eq. (19): the tip in Table 4's moves (45 degrees in 1.2 s, motor control only)")
    print(f"{'':>34}{'eq. (19) E_m / E_max':>24}{'observer E_m / E_max':>24}{'velocity error':>22}")
    for p in profiles:
        for m in MOVEMENTS:
            s = by_profile[p][m]
            print(
                f"{p + ', ' + m:>34}{s['eq19']['E_m_mm']:>14.2f} /{s['eq19']['E_max_mm']:>6.2f} mm"
                f"{s['observer']['E_m_mm']:>14.2f} /{s['observer']['E_max_mm']:>6.2f} mm"
                f"{s['velocity_error_mean_mm_s']:>10.1f} mm/s mean"
            )
    p = PAPER["combined"]
    print(f"(the paper's eq. (19), combined, on its noise-free FEM: {p['E_m_mm']} / {p['E_max_mm']} mm)")
    result = Reproduction(NAME, TITLE, paper, ours, details, drawn(lambda: {"observer": draw(traces)}, NAME))
    if out is not None:
        paths = result.save(out, formats)
        details["figures"] = [str(p) for p in paths[:1]]
        print(f"figure: {', '.join(map(str, paths)) or 'none'}")
    return result


def draw(traces: dict[tuple[str, str], dict[str, Any]]) -> Figure:
    """The tip error of eq. (19) and of the observer in the combined move, with and without noise.

    Parameters
    ----------
    traces
        :func:`tip_errors`'s results by (profile, movement).

    Returns
    -------
    Figure
        The figure.
    """
    fig, axes = plots.new_figure(rows=1, cols=2, size=(11, 4.2))
    for ax, profile in zip(axes[0], ("laboratory", "laboratory_noise_free"), strict=True):
        e = traces[(profile, "combined")]
        ax.plot(e["time_s"], e["eq19_mm"], lw=0.7, color="tab:blue", label="eq. (19)")
        ax.plot(e["time_s"], e["observer_mm"], lw=1.1, color="tab:red", label="dynamic observer")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("tip error E(t), 3D distance (mm)")
        ax.set_title(f"Observer vs eq. (19), combined move, {profile.replace('_', ' ')}")
        ax.grid(True, alpha=0.3)
    # One legend below both panels: inside, eq. (19)'s noise fills the whole height.
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2)
    return fig
