"""Fig. 4 and eq. (2): identification of Gamma_1 / theta_1 with a chirp of the base rotation.

The paper drove its antenna with a chirp from 0.2 to 80 Hz in 80 s and fitted eq. (2) to the
measured coupling torque. Here the twin's motor angle follows the chirp, its force/torque
sensor (with its default noise) measures the torque, and the same modal form is fitted.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import antenna
from antenna import identification, plots
from antenna._progress import progress as progress_bar
from antenna.logs import write_runs
from antenna.reproduce._result import Reproduction, check_arguments, drawn

if TYPE_CHECKING:
    from matplotlib.figure import Figure

NAME = "fig4"
TITLE = "Fig. 4 and eq. (2): Gamma_1/theta_1 identified from a 0.2-80 Hz chirp of the base"


def paper_values() -> dict[str, Any]:
    """Eq. (2)'s modes: peaks (rad/s), residues and the inertia they add up to.

    Returns
    -------
    dict[str, Any]
        ``peaks_rad_s``, ``residues`` (eq. (2)'s, in its units) and ``inertia_kg_m2``.
    """
    modes = antenna.paper_eq2_modes()
    return {
        "peaks_rad_s": [m[0] for m in modes],
        "residues": [m[2] for m in modes],
        "inertia_kg_m2": sum(m[2] / m[0] ** 2 for m in modes),
    }


def theory_values(config: antenna.Config) -> dict[str, Any]:
    """Euler-Bernoulli theory for the configured beam (what an ideal identification would find).

    Parameters
    ----------
    config
        The beam.

    Returns
    -------
    dict[str, Any]
        The same keys as :func:`paper_values`.
    """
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
    on_step: Callable[[], None] | None = None,
) -> tuple[identification.ModalFit, np.ndarray, np.ndarray]:
    """Run the chirp on the twin and fit the modes.

    The fit's ``extra["max_tip_deflection_m"]`` says whether the beam stayed in its linear
    range during the sweep (the paper keeps it under 10 % of the length).

    Parameters
    ----------
    config
        The twin's configuration; the paper's antenna when None.
    seed
        The force/torque sensor's noise seed.
    chirp
        The sweep; the paper's 0.2-80 Hz in 80 s when None.
    runs
        When given, the chirp's run is put in it under ``"chirp"`` (to be logged).
    on_step
        Called once the twin has run the chirp (a progress bar's ``update``).

    Returns
    -------
    tuple[identification.ModalFit, numpy.ndarray, numpy.ndarray]
        The fit, the frequencies (rad/s) and the measured response there (N m/rad).
    """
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
    if on_step is not None:
        on_step()
    band = (2 * np.pi * chirp.f0_hz * 1.5, 2 * np.pi * chirp.f1_hz / 1.1)
    omega, h = identification.frequency_response(twin.tick_s, theta1, gamma1, band)
    fit = identification.fit_modes(omega, h)
    fit.extra["max_tip_deflection_m"] = float(np.abs(run["tip_deflection_m"][:, 0]).max())
    if runs is not None:
        runs["chirp"] = run
    return fit, omega, h


def reproduce(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 1,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """Identify the twin's Gamma_1/theta_1 from the paper's chirp and compare with eq. (2).

    Parameters
    ----------
    out
        Folder for the figure and the chirp's MCAP log; nothing is written when None.
    seed
        The force/torque sensor's noise seed.
    trials
        Unused (one chirp); checked to be at least 1 like every reproduction's.
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Report progress on stderr (the chirp takes some 20 s).

    Returns
    -------
    Reproduction
        ``ours`` and ``paper``: ``peaks_rad_s``, ``residues``, ``inertia_kg_m2``; details:
        ``theory``, ``ours_detail``, the seed and the configuration; the figure ``fig4``.

    Raises
    ------
    ValueError
        When ``trials`` is below 1 or ``seed`` below 0.
    """
    check_arguments(seed=seed, trials=trials)
    config = antenna.Config()
    runs: dict[str, Any] = {}
    with progress_bar(2, "fig4: the chirp on the twin, the fit", unit="steps", enabled=progress) as bar:
        fit, omega, h = identify(config, seed=seed, runs=runs, on_step=bar.update)
        bar.update()
    beam = config.to_dict()["beam"]
    length, density = beam["length_m"], beam["density_kg_per_m"]
    ours = {
        "peaks_rad_s": fit.natural_frequencies_rad_s.tolist(),
        "residues": fit.residues_nm_per_rad.tolist(),
        "inertia_kg_m2": fit.inertia_kg_m2,
    }
    paper = paper_values()
    theory = theory_values(config)
    details: dict[str, Any] = {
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
    result = Reproduction(NAME, TITLE, paper, ours, details, drawn(lambda: {"fig4": draw(omega, h, fit)}, NAME))
    if out is not None:
        log = write_runs(Path(out) / "fig4.mcap", runs, config, "Fig. 4: the chirp of section 3.1.2")
        result.files.append(log)
        paths = result.save(out, formats)
        details["log"] = str(log)
        if paths:
            details["figure"] = str(paths[0])
        print(f"figure: {', '.join(map(str, paths)) or 'none'}; run: {log}")
    return result


def draw(omega: np.ndarray, h: np.ndarray, fit: identification.ModalFit) -> Figure:
    """Fig. 4: the measured |Gamma_1/theta_1|, the fitted modal model and eq. (2), over rad/s.

    Parameters
    ----------
    omega
        Frequencies (rad/s).
    h
        The measured response there (N m/rad).
    fit
        The fitted modal model.

    Returns
    -------
    Figure
        The figure, in rad/s like eq. (2) and Table 1, with each fitted peak marked.
    """
    modes = antenna.paper_eq2_modes()
    w = np.array([m[0] for m in modes])
    zeta = np.array([m[1] for m in modes])
    r = np.array([m[2] for m in modes])
    fig, axes = plots.new_figure(size=(8, 5))
    ax = axes[0][0]
    ax.loglog(omega, np.abs(h), lw=0.5, color="0.6", label="twin, measured (chirp)")
    ax.loglog(omega, np.abs(fit.response(omega)), lw=1.5, color="tab:blue", label="fitted modal model")
    ax.loglog(
        omega,
        np.abs(identification.modal_response(omega, w, zeta, r)),
        "--",
        lw=1.2,
        color="tab:orange",
        label="paper, eq. (2)",
    )
    for k, peak in enumerate(fit.natural_frequencies_rad_s):
        ax.axvline(peak, color="tab:blue", ls=":", lw=0.8, label="fitted peaks" if k == 0 else None)
        ax.annotate(
            f"{peak:.1f} rad/s",
            (peak, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(3, -12),
            textcoords="offset points",
            fontsize=8,
            color="tab:blue",
        )
    ax.set_xlabel(r"frequency $\omega$ (rad/s)")
    ax.set_ylabel(r"$|\Gamma_1 / \theta_1|$ (N m/rad)")
    ax.set_title(r"Fig. 4: identification of $\Gamma_1/\theta_1$ from a 0.2-80 Hz chirp")
    ax.grid(True, which="both", alpha=0.3)
    # Below the axes: inside, any corner hides the measured response or a peak.
    fig.legend(loc="outside lower center", ncols=4)
    return fig
