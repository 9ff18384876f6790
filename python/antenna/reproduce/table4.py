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

from pathlib import Path
from typing import Any

import numpy as np

import antenna
from antenna import control, plots
from antenna.logs import write_runs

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
    """Error of the estimate per tick (mm), and the truth it is compared with: the twin's point
    in the world, or (in one plane) its deflection in the rotated frame of the true motor
    angles (the engine's frames, ``antenna.world_to_rotated``)."""
    truth = run.truth
    truth_world = truth["point_positions_m"][:, point, :]
    if plane is None:
        return 1e3 * np.linalg.norm(estimate["position_m"] - truth_world, axis=1), truth_world
    local = antenna.world_to_rotated(truth["theta_rad"], truth_world)[:, 1 + plane]
    return 1e3 * np.abs(estimate["deflection_m"][:, plane] - local), local


Traces = dict[tuple[str, str], tuple[antenna.Run, dict[str, np.ndarray], np.ndarray, np.ndarray]]


def evaluate(config: antenna.Config, estimator: antenna.BeamPositionEstimator) -> tuple[dict[str, Any], Traces]:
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
    return ours, traces


def reproduce(out: Path | None = None, seed: int = 0, **_: Any) -> dict[str, Any]:
    quiet = antenna.Config().updated({"sensors": {"force_torque": {"noise_enabled": False}}})
    noisy = antenna.Config().updated({"sensors": {"force_torque": {"seed": seed}}})
    estimator = antenna.BeamPositionEstimator(quiet)
    ours, traces = evaluate(quiet, estimator)
    ours_noisy, _noisy_traces = evaluate(noisy, estimator)
    mu_l = estimator.gravity_coefficient * quiet.to_dict()["beam"]["length_m"]
    result: dict[str, Any] = {
        "paper": PAPER,
        "ours": ours,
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
    if out is not None:
        result["figures"] = [str(p) for p in draw(traces, Path(out))]
        runs = {f"{movement}_{point}": t[0] for (movement, point), t in traces.items()}
        result["log"] = str(write_runs(Path(out) / "table4.mcap", runs, quiet, "Table 4: motor control only"))
        print(f"figures: {', '.join(result['figures'])}")
    return result


def draw(traces: Traces, out: Path) -> list[Path]:
    run, est, truth, _ = traces[("azimuthal", "l")]
    _, lumped, _, _ = traces[("lumped", "l")]
    t = run.truth["time_s"]
    fig, axes = plots.new_figure(size=(8, 4.5))
    ax = axes[0][0]
    ax.plot(t, 1e3 * truth, label="twin (100 finite elements)")
    ax.plot(t, 1e3 * est["deflection_m"][:, 0], "--", label="distributed mass, eq. (19)")
    ax.plot(t, 1e3 * lumped["deflection_m"][:, 0], ":", label="lumped mass, eq. (20)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("tip deflection (mm)")
    ax.set_title("Tip deflection in an azimuthal movement (Fig. 8)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig8 = plots.save(fig, out / "fig8.png")
    run, est, truth, err = traces[("combined", "l")]
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 4.5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax3.plot(*(truth.T), label="twin")
    ax3.plot(*(est["position_m"].T), "--", label="estimator (19)")
    ax3.set_title("Tip trajectory, combined move (Fig. 9a)")
    ax3.legend()
    ax = fig.add_subplot(1, 2, 2)
    ax.plot(run.truth["time_s"], err)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("E(t) (mm)")
    ax.set_title("Absolute error of the estimator (Fig. 9b)")
    ax.grid(True, alpha=0.3)
    fig9 = plots.save(fig, out / "fig9.png")
    return [fig8, fig9]
