"""Closed-loop experiments with the engine's controller on the twin (section 3.2).

The engine drives the twin through the robot's runner (``Twin.run`` with a reference to
follow); this module sets up the paper's experiments and measures them from the run's record
(the engine's states and the twin's truth beside them):

- :func:`move`: a 45 degree tip move in 1.2 s (azimuthal, attitude or combined) under one
  control mode, with the residual vibration of the tip after it (Fig. 7's experiment);
- :func:`free_decay_damping`: the closed-loop damping ratios of the first two modes, from the
  free decay after a blow at the tip (the beam's deflection plays the optotrack).

And it hands the engine's controllers to the tools of the field: :func:`inner_loop` (the motor
model and the discrete C1(z), C2(z) each inner loop runs) and :func:`outer_loop` (the discrete
R(z) of the vibration-damping loop, fractional or integer-order), as
:class:`TransferFunction` and :class:`SecondOrderSections` values that become
``scipy.signal`` systems (``to_scipy``) or python-control ones (``to_control``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

import antenna
from antenna._engine import joint_move
from antenna.extras import require

FloatArray = npt.NDArray[np.float64]

MODES = ("complete", "motor_only", "integer")
MOVEMENTS: dict[str, tuple[float, float]] = {
    "azimuthal": (np.pi / 4, 0.0),
    "attitude": (0.0, np.pi / 4),
    "combined": (np.pi / 4, np.pi / 4),
}
MOVE_START_S = 0.2
MOVE_DURATION_S = 1.2


@dataclass
class MoveResult:
    """One controlled move (:func:`move`): its run and its residual vibration.

    Parameters
    ----------
    movement : str
        The move: ``"azimuthal"``, ``"attitude"`` or ``"combined"`` (:data:`MOVEMENTS`).
    mode : str
        The control mode: ``"complete"``, ``"motor_only"`` or ``"integer"``.
    run : antenna.Run
        The whole run: the engine's states and the twin's truth beside them.
    end_s : float
        When the move ends (s from the run's start): :data:`MOVE_START_S` +
        :data:`MOVE_DURATION_S`.
    residual_pp_mm : float
        The true tip's residual vibration: its largest peak-to-peak excursion (mm) from 0.3 s to
        2 s after the move's end (:func:`tip_peak_to_peak_mm`).
    settling_s : float or None
        How long after the move's end the true tip settles within 1 mm of where it ends (s);
        None when it has not settled by the run's last 0.2 s (:func:`settling_time_s`).
    """

    movement: str
    mode: str
    run: antenna.Run
    end_s: float
    residual_pp_mm: float
    settling_s: float | None


def tip_peak_to_peak_mm(run: antenna.Run, start_s: float, stop_s: float) -> float:
    """Largest peak-to-peak excursion of any world coordinate of the true tip in [start, stop] s.

    Parameters
    ----------
    run : antenna.Run
        A run whose truth holds ``time_s`` and ``tip_position_m``.
    start_s : float
        The window's start (s from the run's start, included).
    stop_s : float
        The window's end (s, included).

    Returns
    -------
    float
        The largest, over the world's x, y and z, of the true tip's max minus min in the
        window (mm).

    Raises
    ------
    ValueError
        When no tick of the run falls in the window.
    """
    t = run.truth["time_s"]
    window = (t >= start_s) & (t <= stop_s)
    tip = run.truth["tip_position_m"][window]
    return float(1e3 * (tip.max(axis=0) - tip.min(axis=0)).max())


def settling_time_s(run: antenna.Run, end_s: float, band_mm: float = 1.0) -> float | None:
    """Time after ``end_s`` from which the true tip stays within ``band_mm`` of where it ends (the
    mean of the last 0.2 s); None when it is still outside in that last 0.2 s.

    Parameters
    ----------
    run : antenna.Run
        A run whose truth holds ``time_s`` and ``tip_position_m``; where the tip ends is the
        mean of its last 200 ticks (0.2 s at the 1 ms tick).
    end_s : float
        When the move ends (s from the run's start); the tip before it is not looked at.
    band_mm : float, default 1.0
        The band's radius about the final position (mm, the distance in 3-D).

    Returns
    -------
    float or None
        The time of the last tick after ``end_s`` at which the tip is outside the band, less
        ``end_s`` (s); 0.0 when it never leaves the band after ``end_s``; None when it is
        outside the band during the last 200 ticks.
    """
    t = run.truth["time_s"]
    tip = run.truth["tip_position_m"]
    final = tip[-200:].mean(axis=0)
    distance = 1e3 * np.linalg.norm(tip - final, axis=1)
    outside = np.nonzero((distance > band_mm) & (t >= end_s))[0]
    if len(outside) == 0:
        return 0.0
    if t[outside[-1]] >= t[-200]:
        return None
    return float(t[outside[-1]] - end_s)


def move(
    movement: str,
    mode: str,
    config: antenna.Config | None = None,
    hold_s: float = 2.1,
) -> MoveResult:
    """The paper's 45 degree move in 1.2 s under ``mode`` (complete, motor_only, integer).

    The engine drives the twin through the robot's runner: at rest for :data:`MOVE_START_S`,
    the tip's move from (0, 0) to the angles of :data:`MOVEMENTS` in :data:`MOVE_DURATION_S`
    (:func:`antenna.joint_move`), then ``hold_s`` at the end.

    Parameters
    ----------
    movement : str
        ``"azimuthal"`` (45 degrees in azimuth), ``"attitude"`` (45 degrees in attitude) or
        ``"combined"`` (both).
    mode : str
        The control mode: ``"complete"``, ``"motor_only"`` or ``"integer"``.
    config : antenna.Config, optional
        The antenna (the paper's, ideal profile, when None); its control mode is replaced by
        ``mode``.
    hold_s : float, default 2.1
        How long the run goes on after the move's end (s); the residual vibration is read from
        0.3 s to 2 s after it, so at least 2 s.

    Returns
    -------
    MoveResult
        The run, when the move ends, the tip's residual vibration and its settling time.

    Raises
    ------
    antenna.InputError
        On an unknown ``movement`` or ``mode``.
    """
    if movement not in MOVEMENTS:
        raise antenna.InputError(f"movement must be one of {sorted(MOVEMENTS)}, got {movement!r}")
    if mode not in MODES:
        raise antenna.InputError(f"mode must be one of {MODES}, got {mode!r}")
    config = (config or antenna.Config()).updated({"control": {"mode": mode}})
    twin = antenna.Twin(config)
    end_s = MOVE_START_S + MOVE_DURATION_S
    ticks = int(round((end_s + hold_s) / twin.tick_s))
    reference = joint_move([0.0, 0.0], MOVEMENTS[movement], MOVE_DURATION_S, ticks, MOVE_START_S, twin.tick_s)
    run = twin.run(reference=reference)
    return MoveResult(
        movement=movement,
        mode=mode,
        run=run,
        end_s=end_s,
        residual_pp_mm=tip_peak_to_peak_mm(run, end_s + 0.3, end_s + 2.0),
        settling_s=settling_time_s(run, end_s),
    )


def blow_and_hold(
    mode: str, plane: int = 0, config: antenna.Config | None = None, impulse_n_s: float = 4e-4, seconds: float = 4.0
) -> tuple[antenna.Run, float, float]:
    """A blow at the tip in ``plane`` after 0.2 s at rest, the engine holding the antenna still in
    ``mode`` for ``seconds`` after it (one engine through the rest, the blow and the hold): the run
    after the blow, the tip's deflection in ``plane`` at rest before it (m), and the tick (s).

    Parameters
    ----------
    mode : str
        The control mode that holds the antenna: ``"complete"``, ``"motor_only"`` or
        ``"integer"``.
    plane : int, default 0
        The bending plane struck: 0 the azimuthal plane, 1 the attitude plane.
    config : antenna.Config, optional
        The antenna (the paper's, ideal profile, when None); its control mode is replaced by
        ``mode``.
    impulse_n_s : float, default 4e-4
        The blow's transverse impulse at the tip (N s), the damping identification's.
    seconds : float, default 4.0
        How long the hold after the blow is run (s).

    Returns
    -------
    run : antenna.Run
        The run after the blow.
    rest_m : float
        The true tip's deflection in ``plane`` at the end of the 0.2 s at rest, before the blow
        (m).
    tick_s : float
        The twin's tick (s).

    Raises
    ------
    antenna.ConfigError
        On an unknown ``mode``.
    antenna.InputError
        On a non-finite impulse.
    """
    config = (config or antenna.Config()).updated({"control": {"mode": mode}})
    twin = antenna.Twin(config)
    engine = antenna.Engine(config)
    rest = float(twin.run(0.2, engine=engine).truth["tip_deflection_m"][-1, plane])
    twin.apply_impulse(plane, config.to_dict()["beam"]["length_m"], impulse_n_s)
    return twin.run(seconds, engine=engine), rest, twin.tick_s


def free_decay(
    mode: str, plane: int = 0, config: antenna.Config | None = None, impulse_n_s: float = 4e-4, seconds: float = 4.0
) -> tuple[FloatArray, float]:
    """The tip deflection in ``plane`` (m, from rest) after a blow at the tip, the engine
    holding the antenna still in ``mode`` (one engine through the rest, the blow and the decay);
    and the tick.

    Parameters
    ----------
    mode : str
        The control mode that holds the antenna: ``"complete"``, ``"motor_only"`` or
        ``"integer"``.
    plane : int, default 0
        The bending plane struck and read: 0 the azimuthal plane, 1 the attitude plane.
    config : antenna.Config, optional
        The antenna (the paper's, ideal profile, when None).
    impulse_n_s : float, default 4e-4
        The blow's transverse impulse at the tip (N s).
    seconds : float, default 4.0
        How long the decay is recorded (s).

    Returns
    -------
    deflection_m : numpy.ndarray
        The true tip's deflection in ``plane`` less its deflection at rest before the blow (m),
        one sample per tick after the blow, shape (ticks,).
    tick_s : float
        The twin's tick (s), the samples' period.

    Raises
    ------
    antenna.ConfigError
        On an unknown ``mode``.
    antenna.InputError
        On a non-finite impulse.
    """
    run, rest, tick_s = blow_and_hold(mode, plane, config, impulse_n_s, seconds)
    return run.truth["tip_deflection_m"][:, plane] - rest, tick_s


def free_decay_damping(mode: str, plane: int = 0, config: antenna.Config | None = None) -> dict[str, float]:
    """Closed-loop natural frequencies and damping ratios of modes 1 and 2, identified from the
    free decay after a blow at the tip.

    Mode 1 is read from the first 1.2 s (with complete control it is gone after that; a lightly
    damped one over the whole record), mode 2 from 0.3 s on (after the blow's highest modes
    have died out).

    Parameters
    ----------
    mode : str
        The control mode that holds the antenna: ``"complete"``, ``"motor_only"`` or
        ``"integer"``.
    plane : int, default 0
        The bending plane struck and read: 0 the azimuthal plane, 1 the attitude plane.
    config : antenna.Config, optional
        The antenna (the paper's, ideal profile, when None).

    Returns
    -------
    dict of str to float
        ``omega1`` and ``omega2``, the natural frequencies of modes 1 and 2 (rad/s), and
        ``zeta1`` and ``zeta2``, their damping ratios, from 4 s of free decay after the blow
        (:func:`antenna.identification.damped_mode`).

    Raises
    ------
    antenna.MissingExtra
        When scipy is not installed (``pip install 'antenna[analysis]'``).
    antenna.ConfigError
        On an unknown ``mode``.
    """
    from antenna import identification  # scipy: the analysis extra

    seconds = 4.0
    x, tick = free_decay(mode, plane, config, seconds=seconds)
    w1, z1 = identification.damped_mode(x, tick, (6.0, 40.0), (0.05, 1.2))
    if z1 < 0.05:
        # A lightly damped first mode hardly decays in 1.2 s: read it over the whole record.
        w1, z1 = identification.damped_mode(x, tick, (6.0, 40.0), (0.05, seconds - 0.2))
    w2, z2 = identification.damped_mode(x, tick, (60.0, 160.0), (0.3, seconds - 0.2))
    return {"omega1": w1, "zeta1": z1, "omega2": w2, "zeta2": z2}


def _polynomial(coefficients: Sequence[float]) -> str:
    return "[" + ", ".join(f"{c:.6g}" for c in coefficients) + "]"


@dataclass(frozen=True)
class TransferFunction:
    """A rational transfer function ``num / den`` in s (``dt`` None) or in z (``dt`` seconds).

    The coefficients are in descending powers, as ``scipy.signal`` and python-control take
    them.

    Parameters
    ----------
    num : tuple of float
        The numerator's coefficients, in descending powers of s or z.
    den : tuple of float
        The denominator's coefficients, in descending powers of s or z.
    dt : float, optional
        The sample time (s) of a discrete system; None for a continuous one.
    name : str, default ""
        What the system is, for its printout.
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    #: The sample time (s) of a discrete system; None for a continuous one.
    dt: float | None = None
    #: What the system is, for its printout.
    name: str = ""

    def frequency_response(self, omega_rad_s: npt.ArrayLike) -> npt.NDArray[np.complex128]:
        """The response at the angular frequencies ``omega_rad_s``.

        Parameters
        ----------
        omega_rad_s
            Angular frequencies (rad/s).

        Returns
        -------
        ndarray of complex
            ``H(j omega)``, or ``H(exp(j omega dt))`` for a discrete system.
        """
        w = np.asarray(omega_rad_s, dtype=np.float64)
        x = np.exp(1j * w * self.dt) if self.dt is not None else 1j * w
        return np.asarray(np.polyval(self.num, x) / np.polyval(self.den, x), dtype=np.complex128)

    def to_scipy(self) -> Any:
        """The system as ``scipy.signal.TransferFunction`` (with ``dt`` when discrete).

        Returns
        -------
        scipy.signal.TransferFunction
            The same numerator and denominator.

        Raises
        ------
        antenna.MissingExtra
            When scipy is not installed (``pip install 'antenna[analysis]'``).
        """
        signal = require("scipy.signal", extra="analysis", feature="TransferFunction.to_scipy")
        if self.dt is None:
            return signal.TransferFunction(self.num, self.den)
        return signal.TransferFunction(self.num, self.den, dt=self.dt)

    def to_control(self) -> Any:
        """The system as a python-control ``TransferFunction`` (``pip install control``).

        Returns
        -------
        control.TransferFunction
            The same numerator and denominator, with ``dt`` when discrete.

        Raises
        ------
        antenna.MissingExtra
            When python-control is not installed.
        """
        control = require("control", extra="analysis", feature="TransferFunction.to_control")
        return control.tf(list(self.num), list(self.den), self.dt if self.dt is not None else 0)

    def __repr__(self) -> str:
        variable = "s" if self.dt is None else f"z, dt={self.dt:g} s"
        label = f"{self.name}: " if self.name else ""
        return f"TransferFunction({label}num={_polynomial(self.num)}, den={_polynomial(self.den)}; {variable})"


@dataclass(frozen=True)
class SecondOrderSections:
    """A discrete filter as the engine runs it: ``gain`` times a cascade of biquads.

    Each section is ``[b0, b1, b2, a1, a2]``: ``(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2
    z^-2)``. A high-order filter (the Oustaloup approximation of a fractional operator has ten
    sections) is better kept in sections: multiplied out, its polynomials lose digits.

    Parameters
    ----------
    gain : float
        The gain the cascade is multiplied by.
    sections : tuple of tuple of float
        The biquads, each ``(b0, b1, b2, a1, a2)``, applied in order.
    dt : float
        The sample time (s).
    name : str, default ""
        What the filter is, for its printout.
    """

    gain: float
    sections: tuple[tuple[float, float, float, float, float], ...]
    #: The sample time (s).
    dt: float
    name: str = ""

    @property
    def sos(self) -> npt.NDArray[np.float64]:
        """The sections in ``scipy.signal``'s layout (n, 6), the gain in the first.

        Returns
        -------
        ndarray
            Rows ``[b0, b1, b2, 1, a1, a2]``, for ``scipy.signal.sosfilt`` and friends.
        """
        rows = np.array([[b0, b1, b2, 1.0, a1, a2] for b0, b1, b2, a1, a2 in self.sections], dtype=np.float64)
        if len(rows) == 0:
            return np.array([[self.gain, 0.0, 0.0, 1.0, 0.0, 0.0]])
        rows[0, :3] *= self.gain
        return rows

    def frequency_response(self, omega_rad_s: npt.ArrayLike) -> npt.NDArray[np.complex128]:
        """The response at ``exp(j omega dt)``.

        Parameters
        ----------
        omega_rad_s
            Angular frequencies (rad/s).

        Returns
        -------
        ndarray of complex
            The filter's response, section by section.
        """
        w = np.asarray(omega_rad_s, dtype=np.float64)
        zi = np.exp(-1j * w * self.dt)
        response = np.full(w.shape, self.gain, dtype=np.complex128)
        for b0, b1, b2, a1, a2 in self.sections:
            response *= (b0 + b1 * zi + b2 * zi**2) / (1.0 + a1 * zi + a2 * zi**2)
        return response

    def filter(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The filter run from rest over the samples ``x`` (``scipy.signal.sosfilt``).

        Parameters
        ----------
        x
            The input samples.

        Returns
        -------
        ndarray
            The output samples.
        """
        signal = require("scipy.signal", extra="analysis", feature="SecondOrderSections.filter")
        return np.asarray(signal.sosfilt(self.sos, np.asarray(x, dtype=np.float64)), dtype=np.float64)

    def to_transfer_function(self) -> TransferFunction:
        """The cascade multiplied out into one numerator and denominator in z.

        Returns
        -------
        TransferFunction
            The same filter (fewer digits for many sections: prefer :attr:`sos`).
        """
        num, den = np.array([self.gain]), np.array([1.0])
        for b0, b1, b2, a1, a2 in self.sections:
            num, den = np.polymul(num, [b0, b1, b2]), np.polymul(den, [1.0, a1, a2])
        return TransferFunction(tuple(num.tolist()), tuple(den.tolist()), self.dt, self.name)

    def to_scipy(self) -> Any:
        """The filter as a discrete ``scipy.signal.ZerosPolesGain`` (from its sections).

        Returns
        -------
        scipy.signal.ZerosPolesGain
            Zeros, poles and gain with ``dt``.

        Raises
        ------
        antenna.MissingExtra
            When scipy is not installed.
        """
        signal = require("scipy.signal", extra="analysis", feature="SecondOrderSections.to_scipy")
        zeros, poles, gain = signal.sos2zpk(self.sos)
        return signal.ZerosPolesGain(zeros, poles, gain, dt=self.dt)

    def to_control(self) -> Any:
        """The filter as a python-control state-space system: the sections in series, each a
        state-space biquad (one transfer function multiplied out would lose digits to poles
        close to z = 1).

        Returns
        -------
        control.StateSpace
            The filter with ``dt``.

        Raises
        ------
        antenna.MissingExtra
            When python-control is not installed.
        """
        control = require("control", extra="analysis", feature="SecondOrderSections.to_control")
        system = control.ss([], [], [], [[self.gain]], dt=self.dt)
        for b0, b1, b2, a1, a2 in self.sections:
            system = control.series(system, control.ss(control.tf([b0, b1, b2], [1.0, a1, a2], self.dt)))
        return system

    def __repr__(self) -> str:
        label = f"{self.name}: " if self.name else ""
        return f"SecondOrderSections({label}gain={self.gain:.6g}, {len(self.sections)} sections; z, dt={self.dt:g} s)"


@dataclass(frozen=True)
class InnerLoop:
    """One motor's inner position loop (eqs. 3-5) as the engine runs it.

    ``vartheta = C1 (theta* - theta) - C2 theta``: the closed loop of :attr:`plant` sampled with
    a zero-order hold, :attr:`c1` and :attr:`c2` has its poles at ``exp(-pole_rad_s dt)``.

    Parameters
    ----------
    plant : TransferFunction
        The motor seen from the beam side, ``k / (s (s + c))`` (rad per V), continuous.
    c1 : TransferFunction
        C1(z), on the position error (V per rad), discrete.
    c2 : TransferFunction
        C2(z), on the position (V per rad), discrete.
    pole_rad_s : float
        The designed closed-loop pole (rad/s).
    """

    #: The motor seen from the beam side, ``k / (s (s + c))`` (rad per V).
    plant: TransferFunction
    #: C1(z), on the position error (V per rad).
    c1: TransferFunction
    #: C2(z), on the position (V per rad).
    c2: TransferFunction
    #: The designed closed-loop pole (rad/s).
    pole_rad_s: float


def inner_loop(controller: antenna.Controller, axis: int) -> InnerLoop:
    """The inner loop of motor ``axis``: the motor model and the discrete C1(z), C2(z).

    Parameters
    ----------
    controller
        The engine's controller (``antenna.Controller(config)``).
    axis
        0 (azimuth) or 1 (attitude).

    Returns
    -------
    InnerLoop
        The plant and the controllers, each exportable with ``to_scipy`` / ``to_control``.
    """
    gains = controller.inner_gains(axis)
    discrete = controller.inner_discrete(axis)
    dt = float(discrete["sample_time_s"])
    k, c = float(gains["plant_gain"]), float(gains["plant_pole"])
    return InnerLoop(
        plant=TransferFunction((k,), (1.0, c, 0.0), None, f"motor {axis}"),
        c1=TransferFunction(tuple(discrete["c1_num"]), tuple(discrete["c1_den"]), dt, f"C1 of motor {axis}"),
        c2=TransferFunction(tuple(discrete["c2_num"]), tuple(discrete["c2_den"]), dt, f"C2 of motor {axis}"),
        pole_rad_s=float(gains["pole_rad_s"]),
    )


def outer_loop(
    controller: antenna.Controller, axis: int, kind: str = "fractional"
) -> SecondOrderSections | TransferFunction:
    """The discrete R(z) of the vibration-damping loop of ``axis``, as the engine runs it.

    It maps the coupling torque's error (N m) to the motor reference's correction (rad), which
    the loop subtracts: ``motor_reference = feedforward - R(z) torque_error``.

    Parameters
    ----------
    controller
        The engine's controller.
    axis
        0 (azimuth) or 1 (attitude).
    kind
        ``"fractional"`` (eq. 8 discretised, the complete-control mode) or ``"integer"`` (the
        integer-order equivalent of the integer mode).

    Returns
    -------
    SecondOrderSections or TransferFunction
        The filter in sections (Oustaloup, and the integer-order one); a Gruenwald-Letnikov
        fractional filter is FIR, and comes as a TransferFunction of its taps.

    Raises
    ------
    antenna.InputError
        For an unknown ``kind`` or ``axis``.
    """
    if kind not in ("fractional", "integer"):
        raise antenna.InputError(f"kind must be 'fractional' or 'integer', got {kind!r}")
    if axis not in (0, 1):
        raise antenna.InputError(f"axis must be 0 or 1, got {axis!r}")
    outer = controller.coefficients()["axes"][axis]["outer"]
    dt = controller.tick_s
    name = f"R(z) of axis {axis} ({kind})"
    if kind == "integer":
        return SecondOrderSections(float(outer["integer_gain"]), _sections(outer["integer_sections"]), dt, name)
    taps = tuple(float(t) for t in outer["fractional_fir_taps"])
    if taps:
        # Gruenwald-Letnikov: an FIR filter, sum_k taps[k] z^-k (taps newest first).
        return TransferFunction(taps, (1.0,) + (0.0,) * (len(taps) - 1), dt, name)
    return SecondOrderSections(float(outer["fractional_gain"]), _sections(outer["fractional_sections"]), dt, name)


def _sections(rows: Sequence[Sequence[float]]) -> tuple[tuple[float, float, float, float, float], ...]:
    return tuple((float(r[0]), float(r[1]), float(r[2]), float(r[3]), float(r[4])) for r in rows)
