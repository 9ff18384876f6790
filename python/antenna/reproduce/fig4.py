"""Fig. 4 and eq. (2): identification of Gamma_1 / theta_1 with a chirp of the base rotation.

The paper drove its antenna with a chirp from 0.2 to 80 Hz in 80 s and fitted eq. (2) to the
measured coupling torque. Here the twin's motor angle follows the chirp, its force/torque
sensor (with its default noise) measures the torque, and the same modal form is fitted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

import antenna
from antenna import identification, plots
from antenna.logs import write_runs


def paper_values() -> dict[str, Any]:
    modes = antenna.paper_eq2_modes()
    return {
        "peaks_rad_s": [m[0] for m in modes],
        "residues": [m[2] for m in modes],
        "inertia_kg_m2": sum(m[2] / m[0] ** 2 for m in modes),
    }


def theory_values(config: antenna.Config) -> dict[str, Any]:
    """Euler-Bernoulli theory for the configured beam (what an ideal identification would find)."""
    modes = antenna.beam_theory(config, 12)
    return {
        "peaks_rad_s": [m[0] for m in modes[:3]],
        "residues": [m[1] for m in modes[:3]],
        "inertia_kg_m2": sum(m[2] for m in modes),
    }


def identify(
    config: antenna.Config | None = None,
    seed: int = 0,
    chirp: identification.Chirp | None = None,
    runs: dict[str, Any] | None = None,
) -> tuple[identification.ModalFit, np.ndarray, np.ndarray]:
    """Run the chirp on the twin and fit the modes. Returns the fit and the measured response.

    The fit's ``extra["max_tip_deflection_m"]`` says whether the beam stayed in its linear
    range during the sweep (the paper keeps it under 10 % of the length)."""
    config = config or antenna.Config()
    config = config.updated({"sensors": {"force_torque": {"seed": seed}}})
    chirp = chirp or identification.Chirp()
    twin = antenna.Twin(config)
    theta, rate, accel = chirp.motion(twin.tick_s)
    zeros = np.zeros_like(theta)
    run = twin.run_prescribed(
        np.column_stack([theta, zeros]), np.column_stack([rate, zeros]), np.column_stack([accel, zeros])
    )
    # Gamma_1 as the engine reads it from the sensor's torques; remove the static part.
    gamma1 = antenna.coupling_torques(run["torque_nm"])[:, 0]
    gamma1 = gamma1 - gamma1[:100].mean()
    theta1 = run["encoder_rad"][:, 0]
    band = (2 * np.pi * chirp.f0_hz * 1.5, 2 * np.pi * chirp.f1_hz / 1.1)
    omega, h = identification.frequency_response(twin.tick_s, theta1, gamma1, band)
    fit = identification.fit_modes(omega, h)
    fit.extra["max_tip_deflection_m"] = float(np.abs(run["tip_deflection_m"][:, 0]).max())
    if runs is not None:
        runs["chirp"] = run
    return fit, omega, h


def reproduce(out: Path | None = None, seed: int = 0, **_: Any) -> dict[str, Any]:
    config = antenna.Config()
    runs: dict[str, Any] = {}
    fit, omega, h = identify(config, seed=seed, runs=runs)
    beam = config.to_dict()["beam"]
    length, density = beam["length_m"], beam["density_kg_per_m"]
    ours = {
        "peaks_rad_s": fit.natural_frequencies_rad_s.tolist(),
        "residues": fit.residues_nm_per_rad.tolist(),
        "inertia_kg_m2": fit.inertia_kg_m2,
    }
    paper = paper_values()
    theory = theory_values(config)
    result: dict[str, Any] = {
        "paper": paper,
        "ours": ours,
        "theory": theory,
        "ours_detail": {
            "damping_ratios": fit.damping_ratios.tolist(),
            "residual_inertia_kg_m2": fit.residual_inertia_kg_m2,
            "rigid_inertia_m_l2_over_3": density * length**3 / 3.0,
            "max_tip_deflection_m": fit.extra["max_tip_deflection_m"],
        },
        "seed": seed,
        "config": config.to_dict(),
    }
    print("Fig. 4 / eq. (2): Gamma_1/theta_1 identified from a 0.2-80 Hz chirp on the twin")
    print("(theory: Euler-Bernoulli for the configured beam, E calibrated to eq. 2)")
    print(f"{'':>22}{'paper':>12}{'ours':>12}{'vs paper %':>12}{'theory':>12}")
    rows = [
        (f"mode {k + 1} {n}", key, k) for k in range(3) for n, key in (("peak", "peaks_rad_s"), ("residue", "residues"))
    ]
    for label, key, k in rows:
        p, o, t = paper[key][k], ours[key][k], theory[key][k]
        print(f"{label:>22}{p:>12.4g}{o:>12.4g}{100 * (o - p) / p:>12.2f}{t:>12.4g}")
    p, o, t = paper["inertia_kg_m2"], ours["inertia_kg_m2"], theory["inertia_kg_m2"]
    print(f"{'inertia kg m^2':>22}{p:>12.4g}{o:>12.4g}{100 * (o - p) / p:>12.2f}{t:>12.4g}")
    print(f"max tip deflection during the sweep: {1e3 * fit.extra['max_tip_deflection_m']:.1f} mm")
    if out is not None:
        path = draw(omega, h, fit, Path(out) / "fig4.png")
        result["figure"] = str(path)
        result["log"] = str(write_runs(Path(out) / "fig4.mcap", runs, config, "Fig. 4: the chirp of section 3.1.2"))
        print(f"figure: {path}; run: {result['log']}")
    return result


def draw(omega: np.ndarray, h: np.ndarray, fit: identification.ModalFit, path: Path) -> Path:
    modes = antenna.paper_eq2_modes()
    w = np.array([m[0] for m in modes])
    zeta = np.array([m[1] for m in modes])
    r = np.array([m[2] for m in modes])
    fig, axes = plots.new_figure(size=(8, 5))
    ax = axes[0][0]
    hz = omega / (2 * np.pi)
    ax.loglog(hz, np.abs(h), lw=0.5, color="0.6", label="twin, measured (chirp)")
    ax.loglog(hz, np.abs(fit.response(omega)), lw=1.5, label="fitted modal model")
    ax.loglog(hz, np.abs(identification.modal_response(omega, w, zeta, r)), "--", lw=1.2, label="paper, eq. (2)")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|Gamma_1 / theta_1| (N m / rad)")
    ax.set_title("Identification of the model (Fig. 4)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return plots.save(fig, path)
