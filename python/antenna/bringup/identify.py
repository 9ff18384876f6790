"""Identify an antenna from a log of its identification experiment (issue 23).

The experiment (``antenna run --experiment identify --record LOG`` on the robot,
:func:`run_identification_experiment` on the twin, ``antenna._engine.experiment(config,
"identify")`` for its reference) runs each motor in turn under motor control only: a rest, a
chirp of section 3.1.2, a rest, then point-to-point moves. From its log, :func:`identify` fits:

1. Each motor's eq. (1) seen from the beam side of the gear, as the twin models it::

       n K (u - u_c sign(theta')) = n^2 J theta'' + n^2 v theta' + Gamma

   by linear least squares on the moves and the chirp, ``u = a theta'' + b theta' + c Gamma +
   u_c sign(theta') + u_0`` (u_0 an offset of the drive or the torque sensor), with the gear
   ratio n from the configuration (a datasheet value): ``K = 1 / (n c)``, ``J = a K / n``,
   ``v = b K / n``. Every signal goes through one zero-phase smoother and the derivatives are
   differences of the smoothed encoder angle, so that the smoothed signals obey the model
   exactly where the raw ones do (:data:`SMOOTHING_S`).
2. Each axis's modes of Gamma/theta from its chirp and the rest after it, in eq. (2)'s form
   plus a residual inertia (:mod:`antenna.identification`), fitted by output error: the
   residual is
   ``Gamma(jw) - G(jw) theta(jw)`` over the whole record's transform, which weighs each
   frequency by how far the motor moved there. (Fitting the ratio itself, as
   :func:`antenna.identification.fit_modes` does for a prescribed motion, lets the bins where
   the motor barely moves under motor control only, a fraction of an encoder count above the
   inner loops' bandwidth, drown the third mode.) The resonances are found one at a time: of
   the candidates where a matched filter of the residual left peaks, the one that stands out
   most once fitted, refined with those found and kept if it stands out of the noise.
3. The beam: its length and radius as measured (the log's configuration: a ruler measures
   them), and E (through EI, the second moment staying), the density and a tip mass, fitted so
   that the finite-element twin's natural frequencies and its rigid inertia
   ``rho l^3 / 3 + m_tip l^2`` match the identified modes and low-frequency inertia
   (``sum r_k / w_k^2 + J_res``, as :mod:`antenna.reproduce.fig4` counts it), and its weight's
   moment ``g l (rho l / 2 + m_tip)`` the torque Gamma_2 at the first rest (without it a small
   tip mass and a heavier rod cannot be told apart: see :func:`_beam_fit`). The damping ratios
   become ``beam.damping.mode_damping_ratios``, the first mode the observer's of eq. (15).

Each value comes with a standard deviation: the motors' from the regression's covariance with
the smoothing's correlated residuals allowed for (Newey-West over the kernel's length), the
modes' from the output-error fit's Jacobian with the residual's own level at each frequency (a
heteroscedasticity-consistent sandwich), the beam's from its fit's Jacobian widened by its
misfit. They are the noise's, not systematic errors' (the twin's second mode reads 4 to 9 %
less damped than configured even from its true motion and torque).

A log whose identification cannot be trusted is refused with :class:`IdentificationRefused`,
which says why: too little motion or torque, an ill-conditioned regression, a resonance outside
the chirp's band or not standing out of the noise, a fit that leaves too much unexplained, a
log of another run, a missing axis. A file that cannot be read as a log raises the reader's own
typed errors (:func:`antenna.read_log`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

import antenna
from antenna import _engine, identification, plots
from antenna.extras import MissingExtra

try:
    from scipy import optimize, signal
except ModuleNotFoundError as _missing:
    raise MissingExtra("analysis", _missing.name or "scipy", "identifying an antenna") from _missing

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "BeamFit",
    "Estimate",
    "Identification",
    "IdentificationRefused",
    "ModalFit",
    "MotorFit",
    "identify",
    "run_identification_experiment",
]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
#: What :func:`identify` reads: a log's path, an ``antenna.logs.Log`` or an ``antenna.Run``.
Source = str | PathLike[str] | antenna.Run | Any

#: The motors' names in the configuration, by axis.
AXES = ("azimuth", "attitude")
#: ``AntennaState.control_mode`` under motor control only.
MOTOR_ONLY_CODE = 0
#: The experiment's name for ``antenna._engine.experiment``.
EXPERIMENT = "identify"

#: The smoothing (s): a Gaussian kernel of this standard deviation, cut at four of them. One
#: smoother goes over the voltage, the torque, the friction's sign and the angle, and the rate
#: and the acceleration are central differences of the smoothed angle: differences and a
#: convolution commute, so the smoothed signals obey eq. (1) exactly where the raw ones do.
#: (Smoothing differentiators such as Savitzky-Golay's are not the derivatives of their own
#: smoothing: in the band the beam's vibration lives in, the torque and the acceleration would
#: be filtered differently, and the gain comes out tens of percent off.) 10 ms keeps the first
#: mode's vibration of the torque (up to 7 Hz, on a 0.6 m beam), which is what tells the gain
#: (the torque's share of the voltage) from the inertia's, and leaves an acceleration noise of
#: 0.04 rad/s^2 from the encoder's steps, against moves of about 1 rad/s^2.
SMOOTHING_S = 0.010
#: The window of the rate whose sign Coulomb friction follows (s): short enough to follow the
#: beam's first mode, long enough to see through the encoder's steps.
QUICK_RATE_WINDOW_S = 0.011
#: Samples whose smoothing window holds a rate below this fraction of the segment's largest are
#: left out: there the motor sticks, and Coulomb friction is not u_c sign(theta').
MIN_RATE_FRACTION = 0.05
#: Voltages at or beyond this fraction of the saturation are left out (the command is clipped).
SATURATION_FRACTION = 0.99
#: The latency between a state's voltage and the motion it drives (ticks): the voltage of tick k
#: is applied until tick k + 1, whose reading is the first it moves (the twin's integrator
#: balances it there, and the residual is smallest there; through a zero-order hold its mean
#: acts half a tick earlier, which moves the fitted inertia by 0.4 to 1 %).
COMMAND_DELAY_TICKS = 1.0
#: The regression's condition number (columns scaled to unit norm) beyond which its
#: parameters cannot be told apart.
MAX_CONDITION = 1e3
#: The motor fit's residual RMS, as a fraction of the smoothed voltage's RMS, beyond which eq.
#: (1) does not describe the motor.
MAX_MOTOR_RESIDUAL_FRACTION = 0.1
#: The largest share of the sensor's (smoothed) noise in the variance of the torque's part that
#: the motion does not explain: beyond, the gain's estimate is biased by more than about a
#: percent (2 % noise share: -1 % on the twin).
MAX_TORQUE_NOISE_SHARE = 0.05
#: The fewest samples of motion a motor fit takes.
MIN_MOTOR_SAMPLES = 500
#: The least motion (encoder counts, peak to peak) of a chirp or of the moves.
MIN_MOTION_COUNTS = 5.0
#: The least torque of a chirp: its standard deviation over the sensor's noise (measured on the
#: first rest).
MIN_TORQUE_TO_NOISE = 5.0

#: How many modes each axis's fit has (eq. 2's three).
MODES = 3
#: The chirp's band that is fitted, as fig. 4 takes it: above 1.5 f0 (the fade-in's leakage
#: below) and up to f1 / 1.1 (the fade-out).
FIT_BAND = (1.5, 1.0 / 1.1)
#: A fitted mode is trusted between f0 and this fraction of f1: above it the chirp fades out
#: before the resonance is crossed.
TRUSTED_BAND_TOP = 0.8
#: The samples at the chirp's start whose mean is the rest the response is taken from.
REST_SAMPLES = 100
#: The damping ratios the resonance search tries, and the grid step of each (a fraction of it:
#: a peak is resolved to a few tenths of its half-power width).
SEARCH_DAMPING = (0.002, 0.006, 0.02)
SEARCH_STEP = 0.5
#: The matched filter looks this many half-power widths on either side of a candidate.
SEARCH_WIDTHS = 10.0
#: Candidates closer than this (relative) to a mode already found are not tried.
MODE_SEPARATION = 0.02
#: The fewest bins a candidate's neighbourhood holds: fewer make its F statistic a lottery.
MIN_SEARCH_BINS = 16
#: How many times the search adds a resonance or sets a candidate aside, and how many of the
#: strongest candidates it weighs each time.
MAX_SEARCH_ATTEMPTS = 8
SEARCH_CANDIDATES = 12
#: A resonance's significance: the square root of the residual energy its mode removes over the
#: residual's variance near it. A mode fitted to noise scores about sqrt(3), the strongest of
#: the search's candidates up to about 7 on the twin; its modes score 30 and more.
MIN_MODE_SIGNIFICANCE = 8.0
#: The largest damping ratio a resonance is fitted with: a broader peak is the background's
#: shape, not a mode of a lightly damped rod (the paper's are below 0.01).
MAX_DAMPING = 0.1
#: The modal fit's unexplained part (RMS of Gamma - G theta over that of Gamma) beyond which the
#: modal form does not describe the beam.
MAX_MODAL_RESIDUAL_FRACTION = 0.5

#: How far one mode's frequency may differ between the two planes (relative). A round rod has
#: the same modes in both (its sag stiffens the azimuthal first mode by about 0.1 %), and the
#: engine's plant holds one list for both: a larger difference is a mode missed in one plane
#: and a spurious one found in its place.
MAX_PLANE_MISMATCH = 0.03

#: The finite-element twin the beam is fitted with: 30 elements put its first three modes
#: within 1e-5 of the 100 elements' at a tenth of the cost.
BEAM_FIT_ELEMENTS = 30
#: The beam model's own accuracy (relative): the floor of each identified value's standard
#: deviation in the beam fit, so that a mode known to 1e-5 does not ask the model for more.
BEAM_FIT_FLOOR = 1e-3


class IdentificationRefused(antenna.InputError):
    """A log whose identification cannot be trusted: the message says why."""


@dataclass(frozen=True)
class Estimate:
    """An identified value and its standard deviation.

    Parameters
    ----------
    value : float
        The value.
    std : float
        Its standard deviation (the same unit).
    """

    value: float
    std: float

    @property
    def relative_std(self) -> float:
        """The standard deviation over the value's magnitude (inf for a zero value)."""
        return self.std / abs(self.value) if self.value else math.inf

    def __str__(self) -> str:
        return f"{self.value:.5g} +- {self.std:.2g}"


@dataclass(frozen=True, eq=False)
class MotorFit:
    """One motor's eq. (1), identified from its moves.

    Parameters
    ----------
    axis : int
        0 for the azimuth motor, 1 for the attitude motor.
    gear_ratio : float
        n, from the configuration.
    gain_nm_per_v : Estimate
        K (N m/V at the motor shaft).
    rotor_inertia_kg_m2 : Estimate
        J (kg m^2 at the motor shaft).
    viscous_friction_nm_s_per_rad : Estimate
        v (N m s/rad at the motor shaft).
    coulomb_friction_v : Estimate
        u_c (V).
    offset_v : Estimate
        u_0 (V), fitted beside: the drive's offset, or the torque sensor's bias seen in volts.
    command_delay_ticks : float
        The latency between a state's voltage and the motion it drives (ticks).
    residual_rms_v : float
        The fit's residual RMS (V, on the smoothed voltage).
    voltage_rms_v : float
        The smoothed voltage's RMS over the samples fitted (V).
    condition_number : float
        The regression's condition number, its columns scaled to unit norm.
    samples : int
        The samples fitted.
    effective_samples : float
        The independent samples they are worth: the samples times the ratio of the ordinary
        least squares' variances to the ones that allow for the smoothing's correlation.
    time_s : numpy.ndarray
        The fitted samples' times (s).
    measured_v, fitted_v : numpy.ndarray
        The smoothed voltage there and the model's (V).
    """

    axis: int
    gear_ratio: float
    gain_nm_per_v: Estimate
    rotor_inertia_kg_m2: Estimate
    viscous_friction_nm_s_per_rad: Estimate
    coulomb_friction_v: Estimate
    offset_v: Estimate
    command_delay_ticks: float
    residual_rms_v: float
    voltage_rms_v: float
    condition_number: float
    samples: int
    effective_samples: float
    time_s: FloatArray
    measured_v: FloatArray
    fitted_v: FloatArray

    @property
    def name(self) -> str:
        """The motor's name in the configuration: ``"azimuth"`` or ``"attitude"``."""
        return AXES[self.axis]

    def config_values(self) -> dict[str, float]:
        """The identified values under the configuration's keys of ``motors.NAME``.

        Returns
        -------
        dict of str to float
            ``gain_nm_per_v``, ``rotor_inertia_kg_m2``, ``viscous_friction_nm_s_per_rad`` and
            ``coulomb_friction_v``.
        """
        return {
            "gain_nm_per_v": self.gain_nm_per_v.value,
            "rotor_inertia_kg_m2": self.rotor_inertia_kg_m2.value,
            "viscous_friction_nm_s_per_rad": self.viscous_friction_nm_s_per_rad.value,
            "coulomb_friction_v": self.coulomb_friction_v.value,
        }


@dataclass(frozen=True, eq=False)
class ModalFit:
    """One axis's modes of Gamma/theta, identified from its chirp.

    Parameters
    ----------
    axis : int
        0 for the azimuthal plane (Gamma_1/theta_1), 1 for the attitude plane.
    natural_frequencies_rad_s : tuple of Estimate
        Each mode's natural frequency (rad/s), increasing.
    damping_ratios : tuple of Estimate
        Each mode's damping ratio.
    residues_nm_per_rad : tuple of Estimate
        Each mode's residue r_k (N m/rad).
    residual_inertia_kg_m2 : float
        The s^2 coefficient of the modes above the band (kg m^2).
    residual_quartic : float
        The s^4 coefficient of the modes above the band.
    inertia_kg_m2 : Estimate
        The low-frequency inertia, lim G(s) / s^2 = sum r_k / w_k^2 + J_res (kg m^2).
    residual_fraction : float
        The part of the torque's transform the fit leaves: RMS of Gamma - G theta over the RMS
        of Gamma, over the band.
    significance : tuple of float
        Each resonance's significance (:data:`MIN_MODE_SIGNIFICANCE`).
    band_rad_s : tuple of float
        The band fitted (rad/s).
    omega_rad_s : numpy.ndarray
        The frequencies of the measured response (rad/s).
    response : numpy.ndarray
        The measured Gamma/theta there (N m/rad, complex), as
        :func:`antenna.identification.frequency_response` gives it.
    """

    axis: int
    natural_frequencies_rad_s: tuple[Estimate, ...]
    damping_ratios: tuple[Estimate, ...]
    residues_nm_per_rad: tuple[Estimate, ...]
    residual_inertia_kg_m2: float
    residual_quartic: float
    inertia_kg_m2: Estimate
    residual_fraction: float
    significance: tuple[float, ...]
    band_rad_s: tuple[float, float]
    omega_rad_s: FloatArray
    response: ComplexArray

    def fitted_response(self, omega: FloatArray) -> ComplexArray:
        """The fitted modal form's response.

        Parameters
        ----------
        omega : numpy.ndarray
            Frequencies (rad/s).

        Returns
        -------
        numpy.ndarray
            G(j omega) (N m/rad, complex).
        """
        return identification.modal_response(
            omega,
            np.array([e.value for e in self.natural_frequencies_rad_s]),
            np.array([e.value for e in self.damping_ratios]),
            np.array([e.value for e in self.residues_nm_per_rad]),
            self.residual_inertia_kg_m2,
            self.residual_quartic,
        )


@dataclass(frozen=True, eq=False)
class BeamFit:
    """The beam's physical parameters that the identified modes determine.

    Parameters
    ----------
    length_m, radius_m, second_moment_m4 : float
        As measured (the log's configuration), not fitted.
    young_modulus_pa : Estimate
        E (Pa), through the flexural rigidity E I.
    density_kg_per_m : Estimate
        rho (kg/m).
    tip_mass_kg : Estimate or None
        The tip mass (kg, at least 0); None with an engine whose twin has none.
    natural_frequencies_rad_s : tuple of Estimate
        The modes' frequencies of both axes together (inverse-variance means, rad/s).
    damping_ratios : tuple of Estimate
        Their damping ratios, likewise.
    inertia_kg_m2 : Estimate
        The low-frequency inertia, likewise (kg m^2).
    weight_moment_nm : Estimate
        The beam's weight moment about the base at theta_2 = 0 (N m), Gamma_2 at the first rest.
    model_frequencies_rad_s : tuple of float
        The fitted beam's twin's natural frequencies (rad/s).
    model_inertia_kg_m2 : float
        Its rigid inertia rho l^3 / 3 + m_tip l^2 (kg m^2).
    model_weight_moment_nm : float
        Its weight moment g l (rho l / 2 + m_tip) (N m).
    """

    length_m: float
    radius_m: float
    second_moment_m4: float
    young_modulus_pa: Estimate
    density_kg_per_m: Estimate
    tip_mass_kg: Estimate | None
    natural_frequencies_rad_s: tuple[Estimate, ...]
    damping_ratios: tuple[Estimate, ...]
    inertia_kg_m2: Estimate
    weight_moment_nm: Estimate
    model_frequencies_rad_s: tuple[float, ...]
    model_inertia_kg_m2: float
    model_weight_moment_nm: float

    @property
    def frequency_misfit(self) -> tuple[float, ...]:
        """The model's frequencies against the identified ones, relative."""
        return tuple(
            m / e.value - 1.0 for m, e in zip(self.model_frequencies_rad_s, self.natural_frequencies_rad_s, strict=True)
        )

    @property
    def inertia_misfit(self) -> float:
        """The model's rigid inertia against the identified one, relative."""
        return self.model_inertia_kg_m2 / self.inertia_kg_m2.value - 1.0


@dataclass(frozen=True, eq=False)
class Identification:
    """What :func:`identify` found, and the configuration with it written in.

    Parameters
    ----------
    motors : tuple of MotorFit
        The azimuth and attitude motors.
    modes : tuple of ModalFit
        The azimuthal and attitude planes' modes.
    beam : BeamFit
        The beam's fitted parameters.
    config : antenna.Config
        The log's configuration with the identified values written in: ``motors.*`` (gain,
        rotor inertia, viscous and Coulomb friction), ``beam`` (Young's modulus, density, tip
        mass, ``damping.mode_damping_ratios``), ``control.plant_modes`` (the outer loop's
        plant) and the observer's first mode of ``[detection]``.
    source_config : antenna.Config
        The log's configuration as it was.
    """

    motors: tuple[MotorFit, MotorFit]
    modes: tuple[ModalFit, ModalFit]
    beam: BeamFit
    config: antenna.Config
    source_config: antenna.Config

    def report(self) -> str:
        """The identification in words and tables, each value with its standard deviation.

        Returns
        -------
        str
            Plain text: the motors, each axis's modes, the beam, and the fits' residuals.
        """
        configured = self.source_config.to_dict()
        lines = ["Identification from the identify experiment (motor control only)", ""]
        lines.append(f"{'motor (beam side of the gear)':<34}{'identified':>26}{'configured':>14}")
        rows = [
            ("gain K (N m/V)", "gain_nm_per_v"),
            ("rotor inertia J (kg m^2)", "rotor_inertia_kg_m2"),
            ("viscous friction v (N m s/rad)", "viscous_friction_nm_s_per_rad"),
            ("Coulomb friction u_c (V)", "coulomb_friction_v"),
        ]
        for motor in self.motors:
            lines.append(f"{motor.name} (gear ratio {motor.gear_ratio:g})")
            for label, key in rows:
                estimate: Estimate = getattr(motor, key)
                before = configured["motors"][motor.name][key]
                lines.append(f"  {label:<32}{estimate!s:>26}{before:>14.5g}")
            lines.append(f"  {'offset u_0 (V, not configured)':<32}{motor.offset_v!s:>26}")
            lines.append(
                f"  residual {1e3 * motor.residual_rms_v:.2f} mV RMS of {1e3 * motor.voltage_rms_v:.0f} mV, "
                f"{motor.samples} samples (worth {motor.effective_samples:.0f}), condition "
                f"{motor.condition_number:.3g}, command latency {motor.command_delay_ticks:g} ticks"
            )
        lines.append("")
        for modes in self.modes:
            plane = ("azimuthal plane, Gamma_1/theta_1", "attitude plane, Gamma_2/theta_2")[modes.axis]
            low, high = modes.band_rad_s
            lines.append(f"{plane} (chirp band fitted {low:.3g}-{high:.4g} rad/s)")
            lines.append(f"  {'mode':<6}{'w (rad/s)':>24}{'zeta':>24}{'r (N m/rad)':>24}{'signif.':>10}")
            for k in range(len(modes.natural_frequencies_rad_s)):
                w, z, r = (
                    modes.natural_frequencies_rad_s[k],
                    modes.damping_ratios[k],
                    modes.residues_nm_per_rad[k],
                )
                lines.append(f"  {k + 1:<6}{w!s:>24}{z!s:>24}{r!s:>24}{modes.significance[k]:>10.0f}")
            lines.append(
                f"  low-frequency inertia {modes.inertia_kg_m2!s} kg m^2 (J_res "
                f"{modes.residual_inertia_kg_m2:.3g}); unexplained {100 * modes.residual_fraction:.2f} %"
            )
        beam = self.beam
        lines += ["", f"beam (l = {beam.length_m:g} m, radius {beam.radius_m:g} m as measured)"]
        beam_rows = [
            ("Young's modulus E (Pa)", beam.young_modulus_pa, configured["beam"]["young_modulus_pa"]),
            ("density rho (kg/m)", beam.density_kg_per_m, configured["beam"]["density_kg_per_m"]),
        ]
        if beam.tip_mass_kg is not None:
            beam_rows.append(("tip mass (kg)", beam.tip_mass_kg, configured["beam"].get("tip_mass_kg", 0.0)))
        for label, estimate, before in beam_rows:
            lines.append(f"  {label:<32}{estimate!s:>26}{before:>14.5g}")
        for k, (e, m) in enumerate(zip(beam.natural_frequencies_rad_s, beam.model_frequencies_rad_s, strict=True)):
            lines.append(
                f"  mode {k + 1}: identified {e!s} rad/s, the fitted beam's twin {m:.5g} "
                f"({100 * beam.frequency_misfit[k]:+.3f} %); damping {beam.damping_ratios[k]!s}"
            )
        lines.append(
            f"  inertia: identified {beam.inertia_kg_m2!s} kg m^2, rho l^3/3 + m l^2 = "
            f"{beam.model_inertia_kg_m2:.5g} ({100 * beam.inertia_misfit:+.2f} %)"
        )
        weight_misfit = beam.model_weight_moment_nm / beam.weight_moment_nm.value - 1.0
        lines.append(
            f"  weight moment: Gamma_2 at rest {beam.weight_moment_nm!s} N m, g l (rho l/2 + m) = "
            f"{beam.model_weight_moment_nm:.5g} ({100 * weight_misfit:+.2f} %)"
        )
        return "\n".join(lines)

    def figure(self) -> Figure:
        """The measured and fitted Gamma/theta of each axis (magnitude and phase), and each motor
        fit's residual.

        Returns
        -------
        matplotlib.figure.Figure
            Three rows (|G|, its phase, the motor residual) of two columns (the axes).
        """
        fig, axes = plots.new_figure(3, 2, size=(12.0, 10.0))
        for modes in self.modes:
            column = modes.axis
            omega, measured = modes.omega_rad_s, modes.response
            fitted = modes.fitted_response(omega)
            magnitude, phase = axes[0][column], axes[1][column]
            magnitude.loglog(omega, np.abs(measured), lw=0.4, color="0.6", label="measured")
            magnitude.loglog(omega, np.abs(fitted), lw=1.2, color="tab:blue", label="fitted")
            for k, w in enumerate(modes.natural_frequencies_rad_s):
                magnitude.axvline(w.value, color="tab:blue", ls=":", lw=0.8, label="modes" if k == 0 else None)
            magnitude.set_ylabel(rf"$|\Gamma_{column + 1} / \theta_{column + 1}|$ (N m/rad)")
            magnitude.set_title(f"{AXES[column]}: Gamma/theta from the chirp")
            magnitude.grid(True, which="both", alpha=0.3)
            magnitude.legend(loc="upper left", fontsize=8)
            phase.semilogx(omega, np.degrees(np.angle(measured)), lw=0.4, color="0.6")
            phase.semilogx(omega, np.degrees(np.angle(fitted)), lw=1.2, color="tab:blue")
            phase.set_ylabel("phase (deg)")
            phase.set_xlabel(r"frequency $\omega$ (rad/s)")
            phase.grid(True, which="both", alpha=0.3)
        for motor in self.motors:
            ax = axes[2][motor.axis]
            ax.plot(motor.time_s, 1e3 * (motor.measured_v - motor.fitted_v), ".", ms=1.0, color="tab:red")
            ax.set_xlabel("time (s)")
            ax.set_ylabel("voltage residual (mV)")
            ax.set_title(f"{motor.name} motor: eq. (1) fit, residual {1e3 * motor.residual_rms_v:.2f} mV RMS")
            ax.grid(True, alpha=0.3)
        return fig

    def write(self, path: str | PathLike[str]) -> Path:
        """Write the identified configuration as TOML.

        Parameters
        ----------
        path : str or os.PathLike
            The file (replaced if it exists); its folder is made first.

        Returns
        -------
        pathlib.Path
            The path written.

        Raises
        ------
        antenna.StorageError
            When the file does not read back as the same configuration.
        """
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(self.config.to_toml())
        if antenna.Config.load(out) != self.config:
            raise antenna.StorageError(f"{out}: the configuration written does not read back equal")
        return out


def run_identification_experiment(config: antenna.Config, log: str | PathLike[str] | None = None) -> antenna.Run:
    """Run the engine's identify experiment on the twin of ``config``, as the robot runs it.

    Parameters
    ----------
    config : antenna.Config
        The antenna and its ``[identification]`` section.
    log : str or os.PathLike, optional
        Write the run to this MCAP log as well.

    Returns
    -------
    antenna.Run
        The run, for :func:`identify` (with ``config=``).

    Raises
    ------
    IdentificationRefused
        When the configuration's ``[identification]`` makes no experiment.
    """
    plan = _experiment(config)
    # The experiment's own configuration (the friction compensation's learning off), as the
    # robot's binary runs it.
    twin = antenna.Twin(plan["config"])
    run: antenna.Run = twin.run(reference=plan["reference"], mode_switches=[(0, plan["mode"])], log=log)
    return run


def identify(source: Source, *, config: antenna.Config | None = None) -> Identification:
    """Identify an antenna's motors, modes and beam from a log of its identify experiment.

    Parameters
    ----------
    source : str, os.PathLike, antenna.logs.Log or antenna.Run
        The MCAP log (a path, or read by :func:`antenna.read_log`), or the run of
        :func:`run_identification_experiment`.
    config : antenna.Config, optional
        The antenna the experiment ran on; the log's own when None (a Run needs it).

    Returns
    -------
    Identification
        The fits, their uncertainties, and the configuration with them written in.

    Raises
    ------
    IdentificationRefused
        When the log is not of the identify experiment (or carries no states or no
        configuration), misses an axis, or its identification cannot be trusted (the message
        says which and why).
    antenna.StorageError
        When the log's file cannot be opened or read.
    antenna.LogError
        When the file is not an MCAP log (nor a regular file).
    antenna.ipc.LayoutMismatch
        When its states are of another version than this package's.
    antenna.InputError
        On a source that is not a log or a run, or a Run without ``config``.
    """
    states, config = _states_and_config(source, config)
    plan = _experiment(config)
    segments = _segments(states, plan)
    tick_s = config.tick_s
    settings = config.to_dict()
    noise_nm = _torque_noise_nm(states, segments, settings)
    motors = []
    modes = []
    for axis in (0, 1):
        moves = segments[("moves", axis)]
        chirp = segments[("chirp", axis)]
        _check_motion(states, moves, axis, "moves", settings)
        _check_motion(states, chirp, axis, "chirp", settings)
        ring_down = segments.get(("ring-down", axis))
        _check_torque(states, chirp, axis, float(noise_nm[axis]))
        # The chirp too: its resonances ring the beam, which tells the gain from the inertia.
        motors.append(_motor_fit(states, [moves, chirp], axis, tick_s, settings, float(noise_nm[axis])))
        # The chirp and the rest after it: the record ends with the beam at rest.
        record = chirp if ring_down is None else slice(chirp.start, ring_down.stop)
        modes.append(_modal_fit(states, record, axis, tick_s, settings["identification"]))
    _check_planes_agree(modes)
    weight = _gravity_moment(states, segments[("settle", None)], settings)
    beam = _beam_fit(config, modes, weight)
    identified = _identified_config(config, motors, beam, modes)
    return Identification(
        motors=(motors[0], motors[1]),
        modes=(modes[0], modes[1]),
        beam=beam,
        config=identified,
        source_config=config,
    )


# --- the log and the experiment ---------------------------------------------------------------


def _experiment(config: antenna.Config) -> dict[str, Any]:
    try:
        return _engine.experiment(config, EXPERIMENT)
    except antenna.ConfigError as e:
        raise IdentificationRefused(f"the configuration's identify experiment cannot be built: {e}") from e


def _states_and_config(source: Source, config: antenna.Config | None) -> tuple[npt.NDArray[Any], antenna.Config]:
    if isinstance(source, str | PathLike):
        source = _read(source)
    if isinstance(source, antenna.Run):
        if config is None:
            raise antenna.InputError("a Run carries no configuration: pass config= (its antenna)")
        return source.states, config
    states = getattr(source, "states", None)
    # On the class: a log's configuration is a property that reads its metadata.
    if states is None or not hasattr(type(source), "config"):
        what = "a log's path, an antenna.logs.Log or an antenna.Run"
        raise antenna.InputError(f"source must be {what}, got {type(source).__name__}")
    if config is None:
        try:
            config = source.config
        except KeyError as e:
            raise IdentificationRefused("the log carries no configuration (its metadata 'antenna')") from e
        except antenna.ConfigError as e:
            raise IdentificationRefused(f"the log's configuration cannot be read: {e}") from e
    assert config is not None
    return states, config


def _read(path: str | PathLike[str]) -> Any:
    # A file that cannot be read raises the reader's own errors (StorageError, LogError,
    # LayoutMismatch: the command line's exit statuses 4 and 5); one that reads but holds no
    # identification is refused below.
    from antenna.logs import read_log

    return read_log(path)


#: A segment's slice of the states, by (name, axis).
_Segments = dict[tuple[str, int | None], slice]


def _segments(states: npt.NDArray[Any], plan: dict[str, Any]) -> _Segments:
    """Where each of the plan's segments lies among the states, after checking that the log
    followed the plan's reference under motor control only."""
    if len(states) == 0:
        raise IdentificationRefused("the log has no states (no /antenna/state channel)")
    reference = np.asarray(plan["reference"], dtype=np.float64)[:, :, 0]
    ticks = np.asarray(states["tick"], dtype=np.int64)
    # Reference row k is followed at the run's tick k (its first state's tick is 0).
    rows = ticks - ticks[0]
    followed = np.asarray(states["reference_rad"], dtype=np.float64)
    inside = rows < len(reference)
    mismatch = np.abs(followed[inside] - reference[rows[inside]]).max(axis=1)
    # Bit for bit on the same engine; a little slack for a reference that crossed a text format.
    wrong = mismatch > 1e-9 + 1e-9 * np.abs(reference[rows[inside]]).max(axis=1)
    if wrong.any():
        at = int(np.flatnonzero(wrong)[0])
        raise IdentificationRefused(
            "the log is not of the identify experiment of its configuration: its reference "
            f"differs from the experiment's at tick {int(ticks[inside][at])} by "
            f"{float(mismatch[at]):.3g} rad (a log of another run?)"
        )
    found: _Segments = {}
    previous: tuple[str, int | None] | None = None
    for segment in plan["segments"]:
        name, axis = str(segment["name"]), segment["axis"]
        start, end = int(segment["start_tick"]), int(segment["end_tick"])
        where = f"the {name} of axis {axis} ({AXES[axis]})" if axis is not None else f"a {name}"
        first, last = (int(i) for i in np.searchsorted(rows, [start, end]))
        whole = last - first == end - start and (last == first or rows[last - 1] == end - 1)
        if not whole:
            raise IdentificationRefused(
                f"{where} is missing from the log: {last - first} of its {end - start} ticks "
                f"({start}-{end}) are there (the log's last tick is {int(ticks[-1])})"
            )
        modes = np.asarray(states["control_mode"][first:last])
        if np.any(modes != MOTOR_ONLY_CODE):
            codes = sorted({int(m) for m in modes})
            raise IdentificationRefused(f"{where} did not run under motor control only (control mode codes {codes})")
        if name == "settle":
            # The first rest is where the sensor's noise and the beam's weight are read; the
            # rest after a chirp is where the beam rings down.
            found.setdefault(("settle", None), slice(first, last))
            if previous is not None and previous[0] == "chirp":
                found[("ring-down", previous[1])] = slice(first, last)
        elif name in ("chirp", "moves"):
            found.setdefault((name, axis), slice(first, last))
        previous = (name, axis)
    for axis in (0, 1):
        for name in ("chirp", "moves"):
            if (name, axis) not in found:
                raise IdentificationRefused(f"the experiment has no {name} of axis {axis} ({AXES[axis]})")
    return found


def _torque_noise_nm(states: npt.NDArray[Any], segments: _Segments, settings: dict[str, Any]) -> FloatArray:
    """The torque sensor's noise per axis (N m), from the first rest: first differences remove
    what the beam still does there, their spread over sqrt(2) is a white noise's."""
    rest = segments.get(("settle", None))
    resolution = np.asarray(settings["sensors"]["force_torque"]["torque_resolution_nm"][:2], dtype=np.float64)
    floor = resolution / math.sqrt(12.0)
    if rest is None or rest.stop - rest.start < 10:
        return floor
    torque = np.asarray(states["coupling_torque_nm"][rest], dtype=np.float64)
    measured = np.diff(torque, axis=0).std(axis=0) / math.sqrt(2.0)
    return np.asarray(np.maximum(measured, floor), dtype=np.float64)


def _check_motion(states: npt.NDArray[Any], where: slice, axis: int, name: str, settings: dict[str, Any]) -> None:
    resolution = float(settings["sensors"]["encoder"]["resolution_rad"])
    counts = float(np.ptp(np.asarray(states["encoder_rad"][where, axis], dtype=np.float64))) / resolution
    if counts < MIN_MOTION_COUNTS:
        key = "chirp_amplitude_rad" if name == "chirp" else "step_rad"
        raise IdentificationRefused(
            f"too little excitation: the {name} of axis {axis} ({AXES[axis]}) moved the motor by "
            f"{counts:.1f} encoder counts, fewer than {MIN_MOTION_COUNTS:g} (identification.{key})"
        )


def _check_torque(states: npt.NDArray[Any], chirp: slice, axis: int, noise_nm: float) -> None:
    # The moves' torque is judged in the motor fit, against what the motion explains of it.
    torque = np.asarray(states["coupling_torque_nm"][chirp, axis], dtype=np.float64)
    ratio = float(torque.std()) / noise_nm
    if ratio < MIN_TORQUE_TO_NOISE:
        raise IdentificationRefused(
            f"too little excitation: the chirp of axis {axis} ({AXES[axis]}) moved the coupling "
            f"torque by {ratio:.1f} times the sensor's noise ({noise_nm:.2g} N m), fewer than "
            f"{MIN_TORQUE_TO_NOISE:g} (identification.chirp_amplitude_rad / chirp_rate_rad_s)"
        )


# --- the motors ---------------------------------------------------------------------------------


def _kernel(tick_s: float) -> FloatArray:
    """The smoothing's Gaussian kernel, unit sum."""
    sigma = SMOOTHING_S / tick_s
    half = int(math.ceil(4.0 * sigma))
    g = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma) ** 2)
    return np.asarray(g / g.sum(), dtype=np.float64)


def _quick_window(tick_s: float) -> int:
    return max(5, 2 * int(round(QUICK_RATE_WINDOW_S / tick_s / 2.0)) + 1)


def _delayed(u: FloatArray, ticks: float) -> FloatArray:
    """``u`` a fractional number of ticks later (linear interpolation; the first value held)."""
    index = np.arange(len(u), dtype=np.float64) - ticks
    return np.asarray(np.interp(index, np.arange(len(u), dtype=np.float64), u), dtype=np.float64)


@dataclass(frozen=True)
class _MotorRows:
    """One segment's samples for eq. (1): the regressors (theta'', theta', Gamma, the friction's
    sign, 1), the voltage, each sample's index among the states, and its time."""

    regressors: FloatArray
    target: FloatArray
    index: npt.NDArray[np.intp]
    time_s: FloatArray


def _motor_rows(states: npt.NDArray[Any], where: slice, axis: int, tick_s: float, motor: dict[str, Any]) -> _MotorRows:
    kernel = _kernel(tick_s)
    window = len(kernel)
    theta = np.asarray(states["encoder_rad"][where, axis], dtype=np.float64)
    voltage = np.asarray(states["voltage_v"][where, axis], dtype=np.float64)
    torque = np.asarray(states["coupling_torque_nm"][where, axis], dtype=np.float64)
    if axis == 0:
        # The azimuth motor carries cos(theta_2) of the azimuthal plane's moment (as the
        # controller takes it; theta_2 stays near 0 while the azimuth moves).
        torque = torque * np.cos(np.asarray(states["encoder_rad"][where, 1], dtype=np.float64))

    def smooth(x: FloatArray) -> FloatArray:
        return np.asarray(np.convolve(x, kernel, mode="same"), dtype=np.float64)

    angle = smooth(theta - theta[0])
    rate = np.gradient(angle, tick_s)
    accel = np.zeros_like(angle)
    accel[1:-1] = (angle[2:] - 2.0 * angle[1:-1] + angle[:-2]) / tick_s**2
    # Friction follows the sign of the motor's own rate, which the beam's vibration can flip
    # within the smoothing: the sign is taken from a lightly smoothed rate, then smoothed like
    # everything else.
    quick = np.asarray(signal.savgol_filter(theta, _quick_window(tick_s), 2, deriv=1, delta=tick_s), dtype=np.float64)
    direction = smooth(np.sign(quick))
    sticking = np.abs(quick) < MIN_RATE_FRACTION * float(np.abs(quick).max())
    saturated = np.abs(voltage) >= SATURATION_FRACTION * float(motor["saturation_v"])
    # A sample is used when nothing within its kernel sticks or saturates, away from the ends.
    spoilt = np.convolve((sticking | saturated).astype(np.float64), np.ones(window), mode="same") > 0.0
    spoilt[:window] = True
    spoilt[-window:] = True
    keep = ~spoilt
    # The offset u_0: the drive's, or the torque sensor's bias seen in volts (0 on the twin).
    columns = np.column_stack([accel, rate, smooth(torque), direction, np.ones(len(theta))])
    start = where.start or 0
    return _MotorRows(
        regressors=columns[keep],
        target=smooth(_delayed(voltage, COMMAND_DELAY_TICKS))[keep],
        index=np.flatnonzero(keep) + start,
        time_s=np.asarray(states["time_s"][where], dtype=np.float64)[keep],
    )


def _motor_fit(
    states: npt.NDArray[Any],
    segments: Sequence[slice],
    axis: int,
    tick_s: float,
    settings: dict[str, Any],
    noise_nm: float,
) -> MotorFit:
    motor = settings["motors"][AXES[axis]]
    n = float(motor["gear_ratio"])
    kernel = _kernel(tick_s)
    window = len(kernel)
    parts = [_motor_rows(states, where, axis, tick_s, motor) for where in segments]
    regressors = np.vstack([p.regressors for p in parts])
    target = np.concatenate([p.target for p in parts])
    index = np.concatenate([p.index for p in parts])
    samples = len(target)
    what = f"the moves and the chirp of axis {axis} ({AXES[axis]})"
    if samples < MIN_MOTOR_SAMPLES:
        raise IdentificationRefused(
            f"too little excitation: {what} leave {samples} samples of steady motion, fewer than "
            f"{MIN_MOTOR_SAMPLES} (longer or more moves: identification.step_durations_s)"
        )
    scale = np.linalg.norm(regressors, axis=0)
    condition = float(np.linalg.cond(regressors / scale))
    if not condition < MAX_CONDITION:
        raise IdentificationRefused(
            f"{what} cannot tell eq. (1)'s terms apart: the regression's condition number is "
            f"{condition:.3g}, above {MAX_CONDITION:g} (moves of more than one speed are needed)"
        )
    # The gain is told from the inertia by the part of Gamma that the motion does not explain
    # (the beam's vibration): the sensor's noise must be small against it, or it takes the
    # torque's coefficient with it (through the errors in the regressor, and through the inner
    # loop, whose voltage answers the measured torque).
    others = np.delete(regressors, 2, axis=1)
    unexplained = regressors[:, 2] - others @ np.linalg.lstsq(others, regressors[:, 2], rcond=None)[0]
    noise_share = noise_nm**2 * float(np.sum(kernel**2)) / float(np.var(unexplained))
    if noise_share > MAX_TORQUE_NOISE_SHARE:
        raise IdentificationRefused(
            f"{what} cannot tell the motor's gain from its inertia: the coupling torque's part "
            f"that the motion does not explain is {math.sqrt(1.0 / noise_share):.2g} times the "
            f"sensor's noise (smoothed), fewer than {math.sqrt(1.0 / MAX_TORQUE_NOISE_SHARE):.2g}: the "
            "beam's torque is too small against the motor's (faster moves, a lower-noise sensor, "
            "or the datasheet's gain)"
        )
    coef, *_ = np.linalg.lstsq(regressors, target, rcond=None)
    residual = target - regressors @ coef
    rms = float(np.sqrt(np.mean(residual**2)))
    voltage_rms = float(np.sqrt(np.mean(target**2)))
    if rms > MAX_MOTOR_RESIDUAL_FRACTION * voltage_rms:
        raise IdentificationRefused(
            f"eq. (1) does not describe the motor of axis {axis} ({AXES[axis]}): its fit leaves "
            f"{1e3 * rms:.3g} mV RMS of {1e3 * voltage_rms:.3g} mV, more than "
            f"{100 * MAX_MOTOR_RESIDUAL_FRACTION:g} %"
        )
    covariance, ols_covariance = _hac_covariance(regressors, residual, index, window)
    a, b, c, coulomb, bias = (float(x) for x in coef)
    if not c > 0.0:
        raise IdentificationRefused(
            f"the motor of axis {axis} ({AXES[axis]}) fits a gain that is not positive (c = {c:.3g} V/(N m))"
        )
    gain = 1.0 / (n * c)
    # K = 1 / (n c), J = a / (n^2 c), v = b / (n^2 c): their gradients in (a, b, c, u_c, u_0).
    jacobian = np.array(
        [
            [0.0, 0.0, -1.0 / (n * c * c), 0.0, 0.0],
            [1.0 / (n * n * c), 0.0, -a / (n * n * c * c), 0.0, 0.0],
            [0.0, 1.0 / (n * n * c), -b / (n * n * c * c), 0.0, 0.0],
            [0.0, 0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 1.0],
        ]
    )
    std = np.sqrt(np.diag(jacobian @ covariance @ jacobian.T))
    inflation = float(np.mean(np.diag(covariance) / np.diag(ols_covariance)))
    time = np.concatenate([p.time_s for p in parts])
    return MotorFit(
        axis=axis,
        gear_ratio=n,
        gain_nm_per_v=Estimate(gain, float(std[0])),
        rotor_inertia_kg_m2=Estimate(a / (n * n * c), float(std[1])),
        viscous_friction_nm_s_per_rad=Estimate(b / (n * n * c), float(std[2])),
        coulomb_friction_v=Estimate(coulomb, float(std[3])),
        offset_v=Estimate(bias, float(std[4])),
        command_delay_ticks=COMMAND_DELAY_TICKS,
        residual_rms_v=rms,
        voltage_rms_v=voltage_rms,
        condition_number=condition,
        samples=samples,
        effective_samples=samples / max(inflation, 1.0),
        time_s=time,
        measured_v=target,
        fitted_v=regressors @ coef,
    )


def _hac_covariance(
    x: FloatArray, residual: FloatArray, index: npt.NDArray[np.intp], lags: int
) -> tuple[FloatArray, FloatArray]:
    """The regression's covariance allowing for residuals correlated over ``lags`` samples (the
    smoothing window): Newey-West's, with a Bartlett kernel, pairs taken only within the
    stretches of consecutive samples. Also the ordinary least squares' one."""
    bread = np.linalg.inv(x.T @ x)
    dof = max(len(residual) - x.shape[1], 1)
    ols = bread * float(residual @ residual) / dof
    scores = x * residual[:, None]
    meat = scores.T @ scores
    for lag in range(1, lags + 1):
        together = index[lag:] - index[:-lag] == lag
        if not together.any():
            continue
        cross = scores[lag:][together].T @ scores[:-lag][together]
        meat += (1.0 - lag / (lags + 1.0)) * (cross + cross.T)
    hac = bread @ meat @ bread * len(residual) / dof
    return hac, ols


# --- the modes ----------------------------------------------------------------------------------


def _mode_columns(omega: FloatArray, w: FloatArray, zeta: FloatArray) -> ComplexArray:
    s = 1j * omega[:, None]
    return np.asarray(s**2 / (s**2 + 2.0 * zeta * w * s + w**2), dtype=np.complex128)


def _background_columns(omega: FloatArray) -> ComplexArray:
    # The modes above the band, s^2 (J_res + c s^2), as identification's basis has them.
    s = 1j * omega
    return np.column_stack([s**2, s**4 / omega.max() ** 2]).astype(np.complex128)


def _stacked(a: ComplexArray) -> FloatArray:
    return np.asarray(np.concatenate([a.real, a.imag]), dtype=np.float64)


class _OutputError:
    """The output-error fit of eq. (2)'s form: Gamma(jw) against G(jw) theta(jw)."""

    def __init__(self, omega: FloatArray, theta: ComplexArray, torque: ComplexArray) -> None:
        self.omega, self.theta, self.torque = omega, theta, torque
        self.background = _background_columns(omega) * theta[:, None]
        self.target = _stacked(torque)

    def design(self, w: FloatArray, zeta: FloatArray) -> FloatArray:
        columns = np.hstack([_mode_columns(self.omega, w, zeta) * self.theta[:, None], self.background])
        return _stacked(columns)

    def solve(self, w: FloatArray, zeta: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The linear coefficients (residues, J_res, the quartic's) and the residual."""
        a = self.design(w, zeta)
        coef = np.asarray(np.linalg.lstsq(a, self.target, rcond=None)[0], dtype=np.float64)
        return coef, np.asarray(a @ coef - self.target, dtype=np.float64)

    def refine(self, w: FloatArray, zeta: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Variable projection: the frequencies and damping ratios that leave the least residual,
        within 5 % of ``w``."""
        count = len(w)

        def residual(p: FloatArray) -> FloatArray:
            return self.solve(np.exp(p[:count]), np.exp(p[count:]))[1]

        # A half-power width of at least a bin: a narrower peak is one bin's noise.
        narrowest = np.maximum(0.5 * float(self.omega[1] - self.omega[0]) / w, 1e-4)
        start = np.concatenate([np.log(w), np.log(np.clip(zeta, 1.01 * narrowest, 0.99 * MAX_DAMPING))])
        lo = np.concatenate([np.log(w / 1.05), np.log(narrowest)])
        hi = np.concatenate([np.log(w * 1.05), np.full(count, np.log(MAX_DAMPING))])
        result = optimize.least_squares(residual, start, bounds=(lo, hi), x_scale="jac")
        return np.exp(result.x[:count]), np.exp(result.x[count:])

    def candidates(self, residual: FloatArray, avoid: FloatArray, keep_out: FloatArray) -> list[tuple[float, float]]:
        """The resonances that stand out most of ``residual``, strongest first, each at least
        :data:`MODE_SEPARATION` from the others and ``keep_out`` (relative) from those in
        ``avoid``: for each damping ratio tried, each candidate's column near its peak is
        correlated with the residual there, and the energy it would remove is set against what
        would be left around it (an F statistic, since the residual's level varies along the
        band: it follows |G| times the encoder's steps)."""
        half = len(self.omega)
        e = residual[:half] + 1j * residual[half:]
        energy = np.concatenate([[0.0], np.cumsum(np.abs(e) ** 2)])
        omega = self.omega
        low, high = float(omega[0]), float(omega[-1])
        spacing = float(omega[1] - omega[0])
        scored: list[tuple[float, float, float]] = []
        for zeta in SEARCH_DAMPING:
            grid = np.exp(np.arange(np.log(low), np.log(high), SEARCH_STEP * zeta))
            if len(avoid):
                far = np.all(np.abs(grid[:, None] / avoid[None, :] - 1.0) >= keep_out[None, :], axis=1)
                grid = grid[far]
            reach = SEARCH_WIDTHS * zeta
            starts = np.searchsorted(omega, grid * (1.0 - reach))
            stops = np.searchsorted(omega, grid * (1.0 + reach))
            # A peak narrower than a bin is no resonance the record resolves.
            resolved = 2.0 * zeta * grid >= spacing
            for w, a, b in zip(grid[resolved], starts[resolved], stops[resolved], strict=True):
                if b - a < MIN_SEARCH_BINS:
                    continue
                s = 1j * omega[a:b]
                column = self.theta[a:b] * s**2 / (s**2 + 2.0 * zeta * w * s + w * w)
                power = float(np.vdot(column, column).real)
                removed = float(np.vdot(column, e[a:b]).real) ** 2 / power
                left = (float(energy[b] - energy[a]) - removed) / (2 * (b - a) - 1)
                scored.append((removed / max(left, 1e-300), float(w), zeta))
        scored.sort(key=lambda item: -item[0])
        picked: list[tuple[float, float]] = []
        for _, w, zeta in scored:
            if all(abs(w / other - 1.0) >= MODE_SEPARATION for other, _ in picked):
                picked.append((w, zeta))
                if len(picked) == SEARCH_CANDIDATES:
                    break
        return picked


def _modal_fit(
    states: npt.NDArray[Any], where: slice, axis: int, tick_s: float, experiment: dict[str, Any]
) -> ModalFit:
    theta = np.asarray(states["encoder_rad"][where, axis], dtype=np.float64)
    torque = np.asarray(states["coupling_torque_nm"][where, axis], dtype=np.float64)
    theta = theta - theta[:REST_SAMPLES].mean()
    torque = torque - torque[:REST_SAMPLES].mean()
    f0, f1 = float(experiment["chirp_f0_hz"]), float(experiment["chirp_f1_hz"])
    band = (2.0 * np.pi * f0 * FIT_BAND[0], 2.0 * np.pi * f1 * FIT_BAND[1])
    # The whole record's transform, unpadded: its bins are independent for a white noise, which
    # the output-error fit and its covariance take them for.
    omega_all = np.asarray(2.0 * np.pi * np.fft.rfftfreq(len(theta), tick_s), dtype=np.float64)
    inside = (omega_all >= band[0]) & (omega_all <= band[1])
    fit = _OutputError(omega_all[inside], np.fft.rfft(theta)[inside], np.fft.rfft(torque)[inside])
    w, zeta, rejected = _resonances(fit)
    coef, residual = fit.solve(w, zeta)
    where_name = f"the chirp of axis {axis} ({AXES[axis]})"
    trusted = (2.0 * np.pi * f0, TRUSTED_BAND_TOP * 2.0 * np.pi * f1)
    significance = _significance(fit, w, zeta, residual)
    outside = [k for k in range(len(w)) if not trusted[0] <= w[k] <= trusted[1]]
    if len(w) < MODES or outside:
        problems = []
        if outside:
            listed = ", ".join(f"{w[k]:.4g} rad/s" for k in outside)
            problems.append(
                f"a resonance at {listed} outside the chirp's trusted band {trusted[0]:.3g}-"
                f"{trusted[1]:.4g} rad/s (f0 to {TRUSTED_BAND_TOP:g} f1 of identification.chirp_f0_hz "
                "/ chirp_f1_hz)"
            )
        if len(w) < MODES:
            found = ", ".join(f"{x:.4g}" for x in w) or "none"
            best = ", ".join(f"{x:.4g} rad/s ({z:.1f})" for x, z in rejected[:3])
            stand = "resonance stands" if len(w) == 1 else "resonances stand"
            problems.append(
                f"{len(w)} {stand} out of the noise ({found} rad/s), {MODES} are needed "
                f"(the strongest candidates left: {best}, significance below {MIN_MODE_SIGNIFICANCE:g})"
            )
        raise IdentificationRefused(
            f"{where_name} does not show {MODES} modes in its band: "
            + "; ".join(problems)
            + ": widen the chirp's band (identification.chirp_f1_hz) or excite more (a faster, longer "
            "chirp: identification.chirp_rate_rad_s, chirp_duration_s)"
        )
    unexplained = float(np.sqrt(residual @ residual / (fit.target @ fit.target)))
    if unexplained > MAX_MODAL_RESIDUAL_FRACTION:
        raise IdentificationRefused(
            f"{where_name}: the modal fit leaves {100 * unexplained:.1f} % of the torque unexplained, "
            f"more than {100 * MAX_MODAL_RESIDUAL_FRACTION:g} %"
        )
    covariance = _modal_covariance(fit, w, zeta, coef, residual)
    std = np.sqrt(np.diag(covariance))
    residues = coef[:MODES]
    # The low-frequency inertia sum r_k / w_k^2 + J_res, in (log w, log zeta, r, J_res, quartic).
    gradient = np.zeros(len(std))
    gradient[:MODES] = -2.0 * residues / w**2
    gradient[2 * MODES : 3 * MODES] = 1.0 / w**2
    gradient[3 * MODES] = 1.0
    inertia = float(np.sum(residues / w**2) + coef[MODES])
    omega_shown, response = identification.frequency_response(tick_s, theta, torque, band)
    quartic = float(coef[MODES + 1]) / float(fit.omega.max()) ** 2
    return ModalFit(
        axis=axis,
        natural_frequencies_rad_s=tuple(Estimate(float(w[k]), float(w[k] * std[k])) for k in range(MODES)),
        damping_ratios=tuple(Estimate(float(zeta[k]), float(zeta[k] * std[MODES + k])) for k in range(MODES)),
        residues_nm_per_rad=tuple(Estimate(float(residues[k]), float(std[2 * MODES + k])) for k in range(MODES)),
        residual_inertia_kg_m2=float(coef[MODES]),
        residual_quartic=quartic,
        inertia_kg_m2=Estimate(inertia, float(np.sqrt(gradient @ covariance @ gradient))),
        residual_fraction=unexplained,
        significance=tuple(float(x) for x in significance),
        band_rad_s=band,
        omega_rad_s=omega_shown,
        response=response,
    )


def _resonances(fit: _OutputError) -> tuple[FloatArray, FloatArray, list[tuple[float, float]]]:
    """The :data:`MODES` resonances of the response, increasing, found one at a time: the
    strongest candidate of the residual left, refined with those found, kept when it stands out
    of the noise (:data:`MIN_MODE_SIGNIFICANCE`) as a resonance (narrower than
    :data:`MAX_DAMPING`), else set aside and the next one tried. Also the candidates set aside,
    with their significance, strongest first (fewer than :data:`MODES` found: the reason)."""
    w, zeta = np.zeros(0), np.zeros(0)
    rejected: list[tuple[float, float]] = []
    for _ in range(MAX_SEARCH_ATTEMPTS):
        if len(w) == MODES:
            break
        _, residual = fit.solve(w, zeta)
        # Not within a few half-power widths of a mode found (its shape's small misfit is no
        # new mode), nor at a candidate set aside.
        avoid = np.concatenate([w, [x for x, _ in rejected]])
        keep_out = np.concatenate(
            [np.maximum(MODE_SEPARATION, SEARCH_WIDTHS * 0.5 * zeta), np.full(len(rejected), MODE_SEPARATION)]
        )
        # The candidate that stands out most once fitted with the modes found: the F statistic
        # ranks them, the significance (the residual it removes, refitted) chooses.
        best: tuple[float, float, float] | None = None
        for candidate, candidate_zeta in fit.candidates(residual, avoid, keep_out):
            trial_w, trial_zeta = np.append(w, candidate), np.append(zeta, candidate_zeta)
            _, trial_residual = fit.solve(trial_w, trial_zeta)
            strength = float(_significance(fit, trial_w, trial_zeta, trial_residual, only=-1)[-1])
            if best is None or strength > best[0]:
                best = (strength, candidate, candidate_zeta)
        if best is None:
            break
        _, candidate, candidate_zeta = best
        trial_w, trial_zeta = fit.refine(np.append(w, candidate), np.append(zeta, candidate_zeta))
        _, trial_residual = fit.solve(trial_w, trial_zeta)
        strength = float(_significance(fit, trial_w, trial_zeta, trial_residual, only=-1)[-1])
        if strength >= MIN_MODE_SIGNIFICANCE and trial_zeta[-1] < 0.95 * MAX_DAMPING:
            w, zeta = trial_w, trial_zeta
        else:
            rejected.append((candidate, strength))
    order = np.argsort(w)
    rejected.sort(key=lambda item: -item[1])
    return w[order], zeta[order], rejected


def _significance(
    fit: _OutputError, w: FloatArray, zeta: FloatArray, residual: FloatArray, only: int | None = None
) -> FloatArray:
    """Each mode's significance (or mode ``only``'s, the others 0): the residual energy it
    removes (the others kept, the linear coefficients refitted) over the residual's variance
    near it, square-rooted."""
    half = len(fit.omega)
    energy = residual[:half] ** 2 + residual[half:] ** 2
    total = float(residual @ residual)
    spacing = float(fit.omega[1] - fit.omega[0])
    out = np.zeros(len(w))
    for k in range(len(w)) if only is None else [only % len(w)]:
        others = np.arange(len(w)) != k
        _, without = fit.solve(w[others], zeta[others])
        removed = float(without @ without) - total
        reach = max(SEARCH_WIDTHS * float(zeta[k]) * w[k], MIN_SEARCH_BINS * spacing)
        near = np.abs(fit.omega - w[k]) < reach
        # Per real degree of freedom: a bin holds two (its real and imaginary parts).
        variance = float(energy[near].mean()) / 2.0 if near.any() else total / len(residual)
        out[k] = math.sqrt(max(removed, 0.0) / max(variance, 1e-300))
    return out


def _modal_covariance(
    fit: _OutputError, w: FloatArray, zeta: FloatArray, coef: FloatArray, residual: FloatArray
) -> FloatArray:
    """The covariance of (log w, log zeta, residues, J_res, quartic's coefficient): the
    heteroscedasticity-consistent sandwich of the residual's Jacobian, since the residual is
    larger near the resonances (the encoder's steps there, times G) than between them."""
    s = 1j * fit.omega[:, None]
    denominator = s**2 + 2.0 * zeta * w * s + w**2
    modes = s**2 / denominator
    theta = fit.theta[:, None]
    residues = coef[: len(w)]
    d_log_w = -theta * residues * modes * (2.0 * zeta * w * s + 2.0 * w**2) / denominator
    d_log_zeta = -theta * residues * modes * (2.0 * zeta * w * s) / denominator
    columns = np.hstack([d_log_w, d_log_zeta, modes * theta, fit.background])
    jacobian = _stacked(columns)
    bread = np.linalg.pinv(jacobian.T @ jacobian)
    scores = jacobian * residual[:, None]
    return np.asarray(bread @ (scores.T @ scores) @ bread, dtype=np.float64)


# --- the beam -----------------------------------------------------------------------------------


def _check_planes_agree(modes: Sequence[ModalFit]) -> None:
    """Refuse modes whose frequencies differ between the planes by more than
    :data:`MAX_PLANE_MISMATCH`: one plane's list has a spurious resonance for a missed mode."""
    for k in range(MODES):
        w = [m.natural_frequencies_rad_s[k].value for m in modes]
        if abs(w[0] - w[1]) > MAX_PLANE_MISMATCH * min(w):
            listed = "; ".join(
                f"{AXES[m.axis]} " + ", ".join(f"{x.value:.4g}" for x in m.natural_frequencies_rad_s) for m in modes
            )
            raise IdentificationRefused(
                f"mode {k + 1} is at {w[0]:.4g} rad/s in the azimuthal plane and {w[1]:.4g} in the "
                f"attitude's, more than {100 * MAX_PLANE_MISMATCH:g} % apart (rad/s: {listed}): a mode is "
                "missed in one plane and another resonance taken for it (excite more: "
                "identification.chirp_rate_rad_s, chirp_duration_s)"
            )


def _combined(estimates: Sequence[Estimate]) -> Estimate:
    """The inverse-variance mean of estimates of one quantity, its standard deviation widened by
    their scatter when they disagree beyond their own (Birge's ratio)."""
    values = np.array([e.value for e in estimates])
    std = np.maximum(np.array([e.std for e in estimates]), 1e-300)
    weights = 1.0 / std**2
    mean = float(np.sum(weights * values) / np.sum(weights))
    sigma = float(1.0 / np.sqrt(np.sum(weights)))
    if len(values) > 1:
        chi2 = float(np.sum(weights * (values - mean) ** 2)) / (len(values) - 1)
        sigma *= max(1.0, math.sqrt(chi2))
    return Estimate(mean, sigma)


def _gravity_moment(states: npt.NDArray[Any], rest: slice, settings: dict[str, Any]) -> Estimate:
    """The beam's weight moment about the base, g l (rho l / 2 + m_tip) (N m), from the first rest:
    Gamma_2 = M cos(theta_2) there. Its deviation allows for the sensor's noise and, without
    noise to dither it, for its resolution's steps."""
    torque = np.asarray(states["coupling_torque_nm"][rest, 1], dtype=np.float64)
    attitude = np.asarray(states["encoder_rad"][rest, 1], dtype=np.float64)
    moment = float(np.mean(torque / np.cos(attitude)))
    resolution = float(settings["sensors"]["force_torque"]["torque_resolution_nm"][1])
    std = math.sqrt(float(torque.var()) / len(torque) + resolution**2 / 12.0)
    return Estimate(moment, std)


def _beam_fit(config: antenna.Config, modes: Sequence[ModalFit], weight: Estimate) -> BeamFit:
    """E, rho and the tip mass that make the finite-element twin's modes, rigid inertia and weight
    moment those identified.

    To first order a small tip mass m lowers every mode of a uniform cantilever by the same
    fraction (each mass-normalised mode moves the tip by 2 / sqrt(rho l)), as a heavier rod
    does: the frequencies fix E I / rho (1 + 4 m / (rho l)) alone, and the rigid inertia
    rho l^3 (1 + 3 m / (rho l)) / 3 cannot part rho from m. The weight's moment g l^2 rho (1 +
    2 m / (rho l)) / 2 weighs them differently, and so parts them.
    """
    settings = config.to_dict()
    beam = settings["beam"]
    length = float(beam["length_m"])
    gravity = float(settings["simulation"]["gravity_m_s2"])
    frequencies = tuple(_combined([m.natural_frequencies_rad_s[k] for m in modes]) for k in range(MODES))
    damping = tuple(_combined([m.damping_ratios[k] for m in modes]) for k in range(MODES))
    inertia = _combined([m.inertia_kg_m2 for m in modes])
    has_tip_mass = "tip_mass_kg" in beam
    use_weight = gravity > 0.0 and weight.value > 0.0
    base = config.updated(
        {
            "simulation": {"elements": BEAM_FIT_ELEMENTS, "plant": "finite_element"},
            "beam": {"damping": {"enabled": False}},
        }
    )
    measured = np.array([f.value for f in frequencies])
    sigma = np.maximum([f.relative_std for f in frequencies], BEAM_FIT_FLOOR)
    inertia_sigma = max(inertia.relative_std, BEAM_FIT_FLOOR)
    weight_sigma = max(weight.relative_std, BEAM_FIT_FLOOR)
    # A start from the uniform rod: its density from the inertia, E from the first mode
    # (w ~ sqrt(E I / rho) at a given length).
    density0 = 3.0 * inertia.value / length**3
    first_configured = float(antenna.Twin(base).natural_frequencies()[0])
    modulus0 = (
        float(beam["young_modulus_pa"])
        * (measured[0] / first_configured) ** 2
        * density0
        / float(beam["density_kg_per_m"])
    )
    rod_mass0 = density0 * length

    def model(x: FloatArray) -> tuple[FloatArray, float, float] | None:
        modulus, density = math.exp(x[0]), math.exp(x[1])
        tip = float(x[2]) * rod_mass0 if has_tip_mass else 0.0
        update: dict[str, Any] = {"young_modulus_pa": modulus, "density_kg_per_m": density}
        if has_tip_mass:
            update["tip_mass_kg"] = tip
        try:
            twin = antenna.Twin(base.updated({"beam": update}))
        except antenna.AntennaError:
            return None  # a trial the configuration refuses (a sag beyond its bound, ...)
        rigid = density * length**3 / 3.0 + tip * length**2
        moment = gravity * length * (0.5 * density * length + tip)
        return twin.natural_frequencies()[:MODES], rigid, moment

    def residual(x: FloatArray) -> FloatArray:
        out = model(x)
        if out is None:
            return np.full(MODES + 2, 1e3)
        w, rigid, moment = out
        misfit = np.append((w / measured - 1.0) / sigma, (rigid / inertia.value - 1.0) / inertia_sigma)
        return np.append(misfit, (moment / weight.value - 1.0) / weight_sigma if use_weight else 0.0)

    start = [math.log(modulus0), math.log(density0)]
    lo, hi = [-np.inf, -np.inf], [np.inf, np.inf]
    # A start at the tip mass's bound (none) can stall there with the rod made heavier: start
    # from a few tip masses as fractions of the rod (each rod re-weighed from the inertia),
    # and keep the best fit.
    starts = [np.array(start)]
    if has_tip_mass:
        lo.append(0.0)
        hi.append(10.0)  # the configuration's bound: ten times the rod's mass
        starts = []
        for fraction in (1e-3, 0.1, 0.5):
            rod = math.log(density0 / (1.0 + 3.0 * fraction))
            starts.append(np.array([math.log(modulus0), rod, fraction]))
    fits = [optimize.least_squares(residual, x0, bounds=(lo, hi), x_scale="jac", diff_step=1e-4) for x0 in starts]
    result = min(fits, key=lambda fit: float(fit.cost))
    final = model(result.x)
    if final is None:
        raise IdentificationRefused("no beam of this length has the identified modes and inertia")
    data = MODES + 1 + int(use_weight)
    dof = data - len(result.x)
    chi2 = 2.0 * float(result.cost) / dof if dof > 0 else 1.0
    # The misfit beyond the data's own deviations (the model's, the twin's integrator's)
    # widens the parameters' deviations alike.
    covariance = np.linalg.pinv(result.jac.T @ result.jac) * max(1.0, chi2)
    std = np.sqrt(np.diag(covariance))
    w_model, rigid_model, _ = final
    modulus, density = math.exp(result.x[0]), math.exp(result.x[1])
    tip_mass = None
    if has_tip_mass:
        tip_mass = Estimate(float(result.x[2]) * rod_mass0, float(std[2]) * rod_mass0)
    return BeamFit(
        length_m=length,
        radius_m=float(beam["radius_m"]),
        second_moment_m4=float(beam["second_moment_m4"]),
        young_modulus_pa=Estimate(modulus, modulus * float(std[0])),
        density_kg_per_m=Estimate(density, density * float(std[1])),
        tip_mass_kg=tip_mass,
        natural_frequencies_rad_s=frequencies,
        damping_ratios=damping,
        inertia_kg_m2=inertia,
        weight_moment_nm=weight,
        model_frequencies_rad_s=tuple(float(x) for x in w_model),
        model_inertia_kg_m2=float(rigid_model),
        model_weight_moment_nm=float(final[2]),
    )


def _identified_config(
    config: antenna.Config, motors: Sequence[MotorFit], beam: BeamFit, modes: Sequence[ModalFit]
) -> antenna.Config:
    beam_update: dict[str, Any] = {
        "young_modulus_pa": beam.young_modulus_pa.value,
        "density_kg_per_m": beam.density_kg_per_m.value,
        "damping": {"mode_damping_ratios": [z.value for z in beam.damping_ratios]},
    }
    if beam.tip_mass_kg is not None:
        beam_update["tip_mass_kg"] = max(beam.tip_mass_kg.value, 0.0)
    update: dict[str, Any] = {
        "motors": {m.name: m.config_values() for m in motors},
        "beam": beam_update,
    }
    settings = config.to_dict()
    if "plant_modes" in settings["control"]:
        # The outer loop's plant for its design: [omega_n, damping ratio, residue] a mode; and
        # the friction compensation's learning, which the experiment turned off, the engine's
        # default again.
        update["control"] = {
            "friction_learning_rate_per_s": antenna.Config().to_dict()["control"]["friction_learning_rate_per_s"],
            "plant_modes": [
                [
                    beam.natural_frequencies_rad_s[k].value,
                    beam.damping_ratios[k].value,
                    _combined([m.residues_nm_per_rad[k] for m in modes]).value,
                ]
                for k in range(MODES)
            ],
        }
    if "observer_omega_rad_s" in settings["detection"]:
        # Eq. (15)'s first mode, which the observer predicts the free beam's torque with.
        first = beam.natural_frequencies_rad_s[0].value
        update["detection"] = {
            "observer_residue_nm_per_rad": _combined([m.residues_nm_per_rad[0] for m in modes]).value,
            "observer_two_sigma_per_s": 2.0 * beam.damping_ratios[0].value * first,
            "observer_omega_rad_s": first,
        }
    try:
        return config.updated(update)
    except antenna.ConfigError as e:
        raise IdentificationRefused(f"the identified values make no valid configuration: {e}") from e
