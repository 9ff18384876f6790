"""Table 4 and Figs. 8-9: the beam position estimator of eq. (19) against the twin's truth.

45 degree moves in 1.2 s (azimuthal, attitude, combined) under motor control only, as in the
paper's section 5.1; the estimator reads the encoders and the force/torque sensor, and its
estimates of the tip (x = l) and of the mid-beam point (x = l/2) are compared with the twin's,
tick by tick. For the single-plane moves the error is that of the deflection in the plane of
the move; for the combined move it is the 3D distance, as in Fig. 9b. At the tip the estimator
is eq. (19) with mu fitted on the twin; at l/2 its gravity correction has the static sag's shape
(see ``antenna_core::estimation::position``): eq. (14)'s linear term would miss the sag there by
2 mm. The lumped-mass estimator of eq. (20) is compared in the azimuthal move.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import antenna
from antenna import control, plots
from antenna._progress import progress as progress_bar
from antenna.logs import write_runs
from antenna.reproduce._result import Reproduction, check_arguments, drawn

if TYPE_CHECKING:
    from matplotlib.figure import Figure

NAME = "table4"
TITLE = "Table 4 and Figs. 8-9: errors of the beam position estimator of eq. (19)"

POINTS = {"l": 1.0, "l/2": 0.5}
PAPER: dict[str, Any] = {
    "azimuthal": {"l": {"E_m_mm": 0.33, "E_max_mm": 1.3}, "l/2": {"E_m_mm": 0.16, "E_max_mm": 0.47}},
    "attitude": {"l": {"E_m_mm": 0.63, "E_max_mm": 1.2}, "l/2": {"E_m_mm": 0.24, "E_max_mm": 0.62}},
    "combined": {"l": {"E_m_mm": 1.8, "E_max_mm": 4.0}, "l/2": {"E_m_mm": 0.55, "E_max_mm": 1.2}},
    "lumped": {"azimuthal": {"l": {"E_m_mm": 2.3, "E_max_mm": 6.0}}},
}
PLANE = {"azimuthal": 0, "attitude": 1, "combined": None}


def errors_mm(
    run: antenna.Run, estimate: dict[str, np.ndarray], point: int, plane: int | None
) -> tuple[np.ndarray, np.ndarray]:
    """Error of the estimate per tick (mm), and the truth it is compared with.

    Parameters
    ----------
    run
        The twin's run, with the point's truth.
    estimate
        The estimator's output (``position_m``, ``deflection_m``).
    point
        Which of the run's points.
    plane
        0 or 1 to compare the deflection in that plane, None for the 3D position.

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray]
        The error (mm) and the truth: the twin's point in the world, or (in one plane) its
        deflection in the rotated frame of the true motor angles (``antenna.world_to_rotated``).
    """
    truth = run.truth
    truth_world = truth["point_positions_m"][:, point, :]
    if plane is None:
        return 1e3 * np.linalg.norm(estimate["position_m"] - truth_world, axis=1), truth_world
    local = antenna.world_to_rotated(truth["theta_rad"], truth_world)[:, 1 + plane]
    return 1e3 * np.abs(estimate["deflection_m"][:, plane] - local), local


Traces = dict[tuple[str, str], tuple[antenna.Run, dict[str, np.ndarray], np.ndarray, np.ndarray]]


def evaluate(
    config: antenna.Config, estimator: antenna.BeamPositionEstimator, on_move: Any = None
) -> tuple[dict[str, Any], Traces]:
    """Table 4's three moves under motor control only, the estimator read at x = l and l/2.

    Parameters
    ----------
    config
        The antenna (noise on or off).
    estimator
        Eq. (19)'s estimator.
    on_move
        Called after each move (a progress bar's ``update``), or None.

    Returns
    -------
    tuple[dict[str, Any], Traces]
        E_m and E_max (mm) by movement and point (and the lumped estimator's), and the traces.
    """
    length = config.to_dict()["beam"]["length_m"]
    arcs = [length * f for f in POINTS.values()]
    lumped = antenna.BeamPositionEstimator(config, "lumped")
    ours: dict[str, Any] = {}
    traces: Traces = {}
    for movement, plane in PLANE.items():
        c = config.updated({"control": {"mode": "motor_only"}})
        twin = antenna.Twin(c)
        ticks = int(round((control.MOVE_START_S + control.MOVE_DURATION_S + 2.1) / twin.tick_s))
        reference = antenna.joint_move(
            [0.0, 0.0], control.MOVEMENTS[movement], control.MOVE_DURATION_S, ticks, control.MOVE_START_S, twin.tick_s
        )
        run = twin.run(reference=reference, points=arcs)
        # What the engine read at each tick: the encoders and the coupling torques.
        encoder, gamma = run.states["encoder_rad"], run.states["coupling_torque_nm"]
        ours[movement] = {}
        for j, (name, x) in enumerate(zip(POINTS, arcs, strict=True)):
            est = estimator.estimate(x, encoder, gamma)
            err, truth = errors_mm(run, est, j, plane)
            ours[movement][name] = {"E_m_mm": float(err.mean()), "E_max_mm": float(err.max())}
            traces[(movement, name)] = (run, est, truth, err)
        if movement == "azimuthal":
            est = lumped.estimate(arcs[0], encoder, gamma)
            err, truth = errors_mm(run, est, 0, 0)
            ours["lumped"] = {"azimuthal": {"l": {"E_m_mm": float(err.mean()), "E_max_mm": float(err.max())}}}
            traces[("lumped", "l")] = (run, est, truth, err)
        if on_move is not None:
            on_move()
    return ours, traces


def reproduce(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 1,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """Table 4: eq. (19)'s errors at the tip and mid-beam in three moves, without and with noise.

    Parameters
    ----------
    out
        Folder for Figs. 8 and 9 and the moves' MCAP log; nothing is written when None.
    seed
        The force/torque sensor's noise seed (the noisy column).
    trials
        Unused (one run per move); checked like every reproduction's.
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Report progress on stderr.

    Returns
    -------
    Reproduction
        ``paper`` and ``ours``: E_m_mm and E_max_mm by movement and point; details:
        ``ours_with_noise``, ``mu_l_m``, the tip coefficient, the seed, the configuration;
        the figures ``fig8`` and ``fig9``.

    Raises
    ------
    ValueError
        When ``trials`` is below 1 or ``seed`` below 0.
    """
    check_arguments(seed=seed, trials=trials)
    quiet = antenna.Config().updated({"sensors": {"force_torque": {"noise_enabled": False}}})
    noisy = antenna.Config().updated({"sensors": {"force_torque": {"seed": seed}}})
    estimator = antenna.BeamPositionEstimator(quiet)
    with progress_bar(2 * len(PLANE), "table4: moves, noise-free and noisy", unit="moves", enabled=progress) as bar:
        ours, traces = evaluate(quiet, estimator, bar.update)
        ours_noisy, _noisy_traces = evaluate(noisy, estimator, bar.update)
    mu_l = estimator.gravity_coefficient * quiet.to_dict()["beam"]["length_m"]
    details: dict[str, Any] = {
        "ours_with_noise": ours_noisy,
        "mu_l_m": mu_l,
        "tip_coefficient_m_per_nm": estimator.coefficient(quiet.to_dict()["beam"]["length_m"]),
        "seed": seed,
        "config": quiet.to_dict(),
    }
    print("Table 4: errors of the beam position estimator (19), motor control only, 45 degrees in 1.2 s")
    print(f"(noise-free as the paper's; mu l = {mu_l * 1e3:.2f} mm fitted on the twin, the paper's 9.8 mm)")
    print(f"{'':>22}{'paper E_m':>11}{'ours':>8}{'paper E_max':>13}{'ours':>8}{'with noise':>12}")
    rows = [(m, p) for m in PLANE for p in POINTS]
    for m, p in rows:
        a, b, n = PAPER[m][p], ours[m][p], ours_noisy[m][p]
        print(
            f"{m + ' x=' + p:>22}{a['E_m_mm']:>11.2f}{b['E_m_mm']:>8.2f}{a['E_max_mm']:>13.2f}{b['E_max_mm']:>8.2f}"
            f"{n['E_m_mm']:>7.2f} /{n['E_max_mm']:>5.2f}"
        )
    a, b = PAPER["lumped"]["azimuthal"]["l"], ours["lumped"]["azimuthal"]["l"]
    print(
        f"{'lumped (20), az x=l':>22}{a['E_m_mm']:>11.2f}{b['E_m_mm']:>8.2f}{a['E_max_mm']:>13.2f}{b['E_max_mm']:>8.2f}"
    )
    result = Reproduction(NAME, TITLE, PAPER, ours, details, drawn(lambda: draw(traces), NAME))
    if out is not None:
        runs = {f"{movement}_{point}": t[0] for (movement, point), t in traces.items()}
        log = write_runs(Path(out) / "table4.mcap", runs, quiet, "Table 4: motor control only")
        paths = result.save(out, formats)
        details["figures"] = [str(p) for p in paths if p.suffix == paths[0].suffix]
        details["log"] = str(log)
        result.files.append(log)
        print(f"figures: {', '.join(map(str, paths)) or 'none'}")
    return result


def draw(traces: Traces) -> dict[str, Figure]:
    """Fig. 8 (the tip's deflection in the azimuthal move, twin and both estimators) and Fig. 9
    (the combined move's tip trajectory and the estimator's error).

    Parameters
    ----------
    traces
        :func:`evaluate`'s traces.

    Returns
    -------
    dict[str, Figure]
        ``fig8`` and ``fig9``.
    """
    run, est, truth, _ = traces[("azimuthal", "l")]
    _, lumped, _, _ = traces[("lumped", "l")]
    t = run.truth["time_s"]
    fig8, axes = plots.new_figure(size=(8, 4.5))
    ax = axes[0][0]
    ax.plot(t, 1e3 * truth, lw=1.8, color="0.3", label="twin (100 finite elements)")
    ax.plot(t, 1e3 * est["deflection_m"][:, 0], "--", lw=1.3, color="tab:blue", label="distributed mass, eq. (19)")
    ax.plot(t, 1e3 * lumped["deflection_m"][:, 0], ":", lw=1.5, color="tab:red", label="lumped mass, eq. (20)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("tip deflection in the azimuthal plane (mm)")
    ax.set_title("Fig. 8: tip deflection in a 45 degree azimuthal move, motor control only")
    ax.grid(True, alpha=0.3)
    ax.legend()
    run, est, truth, err = traces[("combined", "l")]
    fig9, axes = plots.new_figure(1, 2, size=(12, 5))
    axes[0][0].remove()
    ax3 = fig9.add_subplot(1, 2, 1, projection="3d")
    ax3.plot(*(1e3 * truth.T), lw=1.8, color="0.3", label="twin")
    ax3.plot(*(1e3 * est["position_m"].T), "--", lw=1.2, color="tab:blue", label="estimator, eq. (19)")
    ax3.set_xlabel("X (mm)")
    ax3.set_ylabel("Y (mm)")
    ax3.set_zlabel("Z (mm)")
    ax3.set_title("Fig. 9a: tip trajectory, combined move")
    ax3.legend(loc="lower left")
    ax = axes[0][1]
    ax.plot(run.truth["time_s"], err, lw=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("E(t), distance of the estimate from the tip (mm)")
    ax.set_title("Fig. 9b: error of the estimator, combined move")
    ax.grid(True, alpha=0.3)
    return {"fig8": fig8, "fig9": fig9}
