"""Frequency-response identification of the coupling torque, as in the paper's section 3.1.2.

A chirp of the base rotation excites the beam; the ratio of the transforms of the measured
coupling torque and the motor angle gives Gamma(j w) / theta(j w), which is fitted with the
modal form of eq. (2) plus a residual inertia for the modes above the band:

    G(s) = sum_k r_k s^2 / (s^2 + 2 zeta_k w_k s + w_k^2) + J_res s^2.

The fit is a variable projection: the residues enter linearly and are solved exactly for each
trial of the frequencies and damping ratios, which a nonlinear least-squares search adjusts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from antenna._engine import InputError
from antenna.extras import MissingExtra

try:
    from scipy import optimize, signal
except ModuleNotFoundError as _missing:
    raise MissingExtra("analysis", _missing.name or "scipy", "identifying the plant") from _missing

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]


@dataclass(frozen=True)
class Chirp:
    """A logarithmic chirp of the motor angle with a smooth amplitude envelope.

    The amplitude is ``max_amplitude_rad / (1 + w / w_c)`` with ``w_c`` chosen so that the
    angular rate stays near ``max_rate_rad_s`` at high frequency: the angle stays well above the
    encoder's resolution up to 80 Hz while the torque stays in the sensor's range and the beam
    in its linear range. It fades in and out over ``taper_s`` at both ends.

    Parameters
    ----------
    duration_s : float, default 80.0
        The chirp's length (s).
    f0_hz, f1_hz : float, default 0.2, 80.0
        The frequencies it sweeps from and to (Hz).
    max_amplitude_rad : float, default 0.008
        The amplitude at low frequency (rad).
    max_rate_rad_s : float, default 0.17
        The angular rate the amplitude is held near at high frequency (rad/s).
    taper_s : float, default 2.0
        How long it fades in and out (s).
    """

    duration_s: float = 80.0
    f0_hz: float = 0.2
    f1_hz: float = 80.0
    # Small enough that the tip stays within 10 % of the length while the sweep crosses the
    # first resonance (about 9 cm on the paper's beam), large enough for the encoder's 7e-5 rad.
    max_amplitude_rad: float = 0.008
    max_rate_rad_s: float = 0.17
    taper_s: float = 2.0

    def angle(self, t: FloatArray) -> FloatArray:
        """The motor angle of the chirp.

        Parameters
        ----------
        t : numpy.ndarray
            Times from the chirp's start (s).

        Returns
        -------
        numpy.ndarray
            The angle (rad) at each time.
        """
        k = self.f1_hz / self.f0_hz
        big_t = self.duration_s
        phase = 2.0 * np.pi * self.f0_hz * big_t / np.log(k) * (k ** (t / big_t) - 1.0)
        omega = 2.0 * np.pi * self.f0_hz * k ** (t / big_t)
        w_c = self.max_rate_rad_s / self.max_amplitude_rad
        amplitude = self.max_amplitude_rad / (1.0 + omega / w_c)
        ramp = np.clip(np.minimum(t, big_t - t) / self.taper_s, 0.0, 1.0)
        window = 0.5 - 0.5 * np.cos(np.pi * ramp)
        return np.asarray(amplitude * window * np.sin(phase), dtype=np.float64)

    def motion(self, tick_s: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Angle, rate and acceleration at every tick, for ``Twin.run_prescribed``.

        Parameters
        ----------
        tick_s : float
            The tick (s).

        Returns
        -------
        tuple of numpy.ndarray
            Angle (rad), rate (rad/s) and acceleration (rad/s^2) at ticks 1, 2, ...; the
            derivatives are fine central differences of the analytic angle.
        """
        t = np.arange(1, int(round(self.duration_s / tick_s)) + 1, dtype=np.float64) * tick_s
        h = 1e-5
        a, b, c = self.angle(t - h), self.angle(t), self.angle(t + h)
        return b, (c - a) / (2 * h), (c - 2 * b + a) / (h * h)


def frequency_response(
    tick_s: float, u: FloatArray, y: FloatArray, band_rad_s: tuple[float, float], pad: int = 4
) -> tuple[FloatArray, ComplexArray]:
    """Y(jw) / U(jw) from whole-record transforms, restricted to a band.

    The record starts and ends at rest (the chirp's taper), so zero padding by ``pad`` only
    interpolates the transforms: it resolves the lightly damped peaks with more bins.

    Parameters
    ----------
    tick_s : float
        The sampling period (s).
    u, y : numpy.ndarray
        The input (the motor angle) and the output (the coupling torque), sampled alike.
    band_rad_s : tuple of float
        The band kept (rad/s).
    pad : int, default 4
        The zero padding, as a multiple of the record's length.

    Returns
    -------
    tuple of numpy.ndarray
        The frequencies (rad/s) and the complex response at each.
    """
    n = pad * len(u)
    omega = np.asarray(2.0 * np.pi * np.fft.rfftfreq(n, tick_s), dtype=np.float64)
    h = np.fft.rfft(y, n) / np.fft.rfft(u, n)
    keep = (omega >= band_rad_s[0]) & (omega <= band_rad_s[1])
    return omega[keep], np.asarray(h[keep], dtype=np.complex128)


@dataclass
class ModalFit:
    """A modal fit of the coupling torque's response (:func:`fit_modes`), eq. (2)'s form.

    Parameters
    ----------
    natural_frequencies_rad_s : numpy.ndarray
        Each mode's natural frequency (rad/s).
    damping_ratios : numpy.ndarray
        Each mode's damping ratio.
    residues_nm_per_rad : numpy.ndarray
        Each mode's residue (N m/rad).
    residual_inertia_kg_m2 : float
        The s^2 coefficient of the modes above the band (kg m^2).
    residual_quartic : float
        The s^4 coefficient of the modes above the band.
    peak_guesses_rad_s : numpy.ndarray
        The peaks picked before the fit (rad/s).
    extra : dict, optional
        The fit's cost, bins and passes.
    """

    natural_frequencies_rad_s: FloatArray
    damping_ratios: FloatArray
    residues_nm_per_rad: FloatArray
    residual_inertia_kg_m2: float
    residual_quartic: float
    peak_guesses_rad_s: FloatArray
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def inertia_kg_m2(self) -> float:
        """Low-frequency inertia, lim G(s) / s^2 as s -> 0."""
        w = self.natural_frequencies_rad_s
        return float(np.sum(self.residues_nm_per_rad / w**2) + self.residual_inertia_kg_m2)

    def response(self, omega: FloatArray) -> ComplexArray:
        """The fitted model's response.

        Parameters
        ----------
        omega : numpy.ndarray
            Frequencies (rad/s).

        Returns
        -------
        numpy.ndarray
            G(j omega), complex.
        """
        return modal_response(
            omega,
            self.natural_frequencies_rad_s,
            self.damping_ratios,
            self.residues_nm_per_rad,
            self.residual_inertia_kg_m2,
            self.residual_quartic,
        )


def modal_response(
    omega: FloatArray, w: FloatArray, zeta: FloatArray, r: FloatArray, j_res: float = 0.0, quartic: float = 0.0
) -> ComplexArray:
    """The modal form sum_k r_k s^2 / (s^2 + 2 zeta_k w_k s + w_k^2) + J_res s^2 + c s^4.

    Parameters
    ----------
    omega : numpy.ndarray
        Frequencies (rad/s), shape (n,).
    w, zeta, r : numpy.ndarray
        Each mode's natural frequency (rad/s), damping ratio and residue (N m/rad).
    j_res : float, default 0.0
        The residual inertia J_res (kg m^2).
    quartic : float, default 0.0
        The s^4 coefficient c.

    Returns
    -------
    numpy.ndarray
        G(j omega), complex, shape (n,).
    """
    s = 1j * omega[:, None]
    g = (r * s**2 / (s**2 + 2 * zeta * w * s + w**2)).sum(axis=1)
    s1 = 1j * omega
    return np.asarray(g + j_res * s1**2 + quartic * s1**4, dtype=np.complex128)


def _basis(omega: FloatArray, w: FloatArray, zeta: FloatArray) -> ComplexArray:
    s = 1j * omega[:, None]
    modes = s**2 / (s**2 + 2 * zeta * w * s + w**2)
    # The modes above the band: s^2 (J_res + c s^2), the first two terms of their series.
    return np.asarray(np.hstack([modes, s**2, s**4 / omega.max() ** 2]), dtype=np.complex128)


def fit_modes(omega: FloatArray, h: ComplexArray, modes: int = 3) -> ModalFit:
    """Fit modes to a measured response: peak picking, then variable projection.

    Parameters
    ----------
    omega : numpy.ndarray
        Frequencies (rad/s).
    h : numpy.ndarray
        The measured complex response at each.
    modes : int, default 3
        How many modes to fit.

    Returns
    -------
    ModalFit
        The fitted modes and the residual terms.

    Raises
    ------
    antenna.InputError
        When the response shows fewer resonances than ``modes``.
    """
    magnitude = np.abs(h)
    # Peaks stand out of the s^2 trend in log magnitude; smooth over a few bins first.
    log_mag = np.log(np.convolve(magnitude, np.ones(5) / 5, mode="same") + 1e-300)
    peaks, props = signal.find_peaks(log_mag, prominence=0.5)
    if len(peaks) < modes:
        raise InputError(f"found {len(peaks)} resonances in the response, need {modes}")
    strongest = np.sort(peaks[np.argsort(props["prominences"])[-modes:]])
    w0 = omega[strongest]
    # Relative error, and equal weight per decade of frequency (bins are uniform in frequency,
    # so without it the many high-frequency bins would drown the first mode). The relative
    # error is taken against the model of the previous pass: weighting by the noisy data itself
    # would favour flattened peaks.
    reference = magnitude

    def linear_part(w: FloatArray, zeta: FloatArray) -> tuple[FloatArray, FloatArray]:
        weight = 1.0 / (np.maximum(reference, 1e-12) * np.sqrt(omega))
        basis = _basis(omega, w, zeta) * weight[:, None]
        target = h * weight
        a = np.vstack([basis.real, basis.imag])
        b = np.concatenate([target.real, target.imag])
        coef, *_ = np.linalg.lstsq(a, b, rcond=None)
        return coef, a @ coef - b

    def residual(p: FloatArray) -> FloatArray:
        return linear_part(np.exp(p[:modes]), np.exp(p[modes:]))[1]

    p = np.concatenate([np.log(w0), np.log(np.full(modes, 0.01))])
    lo = np.concatenate([np.log(w0 * 0.8), np.full(modes, np.log(1e-5))])
    hi = np.concatenate([np.log(w0 * 1.2), np.full(modes, np.log(0.5))])
    passes = 3
    for _ in range(passes):
        result = optimize.least_squares(residual, p, bounds=(lo, hi), x_scale="jac")
        p = result.x
        w, zeta = np.exp(p[:modes]), np.exp(p[modes:])
        coef, _ = linear_part(w, zeta)
        quartic = float(coef[modes + 1]) / omega.max() ** 2
        reference = np.abs(modal_response(omega, w, zeta, coef[:modes], float(coef[modes]), quartic))
    return ModalFit(
        natural_frequencies_rad_s=w,
        damping_ratios=zeta,
        residues_nm_per_rad=coef[:modes],
        residual_inertia_kg_m2=float(coef[modes]),
        residual_quartic=float(coef[modes + 1]) / omega.max() ** 2,
        peak_guesses_rad_s=w0,
        extra={"cost": float(result.cost), "bins": int(len(omega)), "passes": passes},
    )


def damped_mode(
    x: FloatArray, tick_s: float, band_rad_s: tuple[float, float], window_s: tuple[float, float]
) -> tuple[float, float]:
    """Natural frequency (rad/s) and damping ratio of the dominant mode of a free decay ``x``.

    The signal is band-passed to ``band_rad_s`` (zero phase, so the decay rate is kept), then a
    matrix pencil (the signal's Hankel matrix reduced to its two leading singular directions)
    gives the mode's pole from the samples in ``window_s`` (seconds from the start of ``x``),
    decimated to about 20 samples per period of the band's top frequency.

    Parameters
    ----------
    x : numpy.ndarray
        The free decay, one sample per tick.
    tick_s : float
        The sampling period (s).
    band_rad_s : tuple of float
        The band-pass around the mode (rad/s).
    window_s : tuple of float
        The part of the record read (s from its start).

    Returns
    -------
    tuple of float
        The natural frequency (rad/s) and the damping ratio.

    Raises
    ------
    antenna.InputError
        When the window holds too few samples.
    """
    low, high = band_rad_s
    nyquist = np.pi / tick_s
    sos = signal.butter(2, [low / nyquist, high / nyquist], btype="bandpass", output="sos")
    y = signal.sosfiltfilt(sos, np.asarray(x, dtype=np.float64))
    step = max(1, int(2.0 * np.pi / high / 20.0 / tick_s))
    a, b = (int(round(t / tick_s)) for t in window_s)
    y = y[a:b:step]
    dt = tick_s * step
    n = len(y)
    if n < 12:
        raise InputError("the window holds too few samples for a matrix pencil")
    rows = n // 3
    hankel = np.lib.stride_tricks.sliding_window_view(y, n - rows)[: rows + 1].T
    _, _, vt = np.linalg.svd(hankel, full_matrices=False)
    v = vt[:2].T
    z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    s = np.log(z.astype(np.complex128)) / dt
    pole = s[np.argmax(np.abs(s.imag))]
    wn = float(abs(pole))
    return wn, float(-pole.real / wn)
