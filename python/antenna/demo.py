"""The main demo: a 45 degree azimuthal move of the antenna in 1.2 s on the twin.

For now the motors follow a smooth reference exactly (the closed-loop controllers come next);
the demo shows what the beam does meanwhile, what the force/torque sensor reads, and where the
tip goes, and writes a figure and a summary.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

import antenna
from antenna import plots

MOVE_DEG = 45.0
MOVE_S = 1.2
RUN_S = 3.0


def run(plant: str = "finite_element") -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    config = antenna.Config().updated({"simulation": {"plant": plant}})
    twin = antenna.Twin(config)
    t = np.arange(1, int(round(RUN_S / twin.tick_s)) + 1) * twin.tick_s
    ref = antenna.point_to_point(0.0, np.radians(MOVE_DEG), MOVE_S, t)
    zeros = np.zeros(len(t))
    start = time.perf_counter()
    rec = twin.run_prescribed(
        np.column_stack([ref[:, 0], zeros]),
        np.column_stack([ref[:, 1], zeros]),
        np.column_stack([ref[:, 2], zeros]),
        points=np.array([config.to_dict()["beam"]["length_m"] / 2]),
    )
    wall = time.perf_counter() - start
    deflection = rec["tip_deflection_m"][:, 0]
    after = t > MOVE_S
    summary = {
        "plant": plant,
        "move_deg": MOVE_DEG,
        "move_s": MOVE_S,
        "simulated_s": RUN_S,
        "wall_s": wall,
        "real_time_factor": RUN_S / wall,
        "max_tip_deflection_mm": float(1e3 * np.abs(deflection).max()),
        "residual_vibration_mm": float(1e3 * np.abs(deflection[after]).max()),
        "max_coupling_torque_nm": float(np.abs(rec["coupling_torque_nm"][:, 0]).max()),
        "final_tip_azimuth_deg": float(np.degrees(rec["tip_angles_rad"][-1, 0])),
        "natural_frequencies_rad_s": twin.natural_frequencies()[:3].tolist(),
    }
    return summary, rec


def draw(rec: dict[str, np.ndarray], path: Path) -> Path:
    t = rec["time_s"]
    fig, axes = plots.new_figure(2, 2, size=(11, 7))
    ax = axes[0][0]
    ax.plot(t, np.degrees(rec["theta_rad"][:, 0]), label="motor theta_1")
    ax.plot(t, np.degrees(rec["tip_angles_rad"][:, 0]), label="tip phi_1")
    ax.set_ylabel("azimuth (deg)")
    ax.set_title("45 degree azimuthal move in 1.2 s")
    ax.legend()
    ax = axes[0][1]
    ax.plot(t, 1e3 * rec["tip_deflection_m"][:, 0], label="tip (x = l)")
    ax.plot(t, 1e3 * _mid_deflection(rec), label="mid-beam (x = l/2)")
    ax.set_ylabel("azimuthal deflection (mm)")
    ax.set_title("Beam vibration, motor control only")
    ax.legend()
    ax = axes[1][0]
    ax.plot(t, -rec["torque_nm"][:, 2], lw=0.6, label="sensor, -Gamma_z'")
    ax.plot(t, rec["coupling_torque_nm"][:, 0], lw=1.2, label="true Gamma_1")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("coupling torque (N m)")
    ax.legend()
    ax = axes[1][1]
    tip = rec["tip_position_m"]
    ax.plot(tip[:, 0], tip[:, 1])
    ax.set_aspect("equal")
    ax.set_xlabel("world X (m)")
    ax.set_ylabel("world Y (m)")
    ax.set_title("Tip path, seen from above")
    for row in axes:
        for a in row:
            a.grid(True, alpha=0.3)
    return plots.save(fig, path)


def _mid_deflection(rec: dict[str, np.ndarray]) -> np.ndarray:
    """Azimuthal deflection of the mid-beam point: its offset from the motors' rigid line."""
    p = rec["point_positions_m"][:, 0, :]
    theta = rec["theta_rad"][:, 0]
    return np.asarray(-np.sin(theta) * p[:, 0] + np.cos(theta) * p[:, 1])


def main(out: str | Path, plant: str = "finite_element") -> dict[str, Any]:
    out = Path(out)
    print(f"antenna {antenna.__version__}: simulating a {MOVE_DEG:.0f} degree move in {MOVE_S} s ({plant})")
    summary, rec = run(plant)
    figure = draw(rec, out / "demo.png")
    summary["figure"] = str(figure)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"  beam modes        {', '.join(f'{w:.1f}' for w in summary['natural_frequencies_rad_s'])} rad/s")
    print(f"  max tip deflection {summary['max_tip_deflection_mm']:.1f} mm during the move")
    print(f"  residual vibration {summary['residual_vibration_mm']:.1f} mm after it (no vibration control yet)")
    print(f"  peak coupling torque {summary['max_coupling_torque_nm']:.4f} N m")
    print(f"  {RUN_S} s simulated in {summary['wall_s']:.3f} s ({summary['real_time_factor']:.0f} x real time)")
    print(f"  wrote {figure} and {out / 'summary.json'}")
    return summary
