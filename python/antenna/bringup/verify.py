"""Verify an antenna's configuration on its twin: the paper's checks, each against a limit.

On the twin built from the configuration (the identified and designed antenna):

- the motors' voltage: the moves' inverse dynamics (eq. 1 with the rigid beam's inertia and
  weight) within a share of each motor's saturation, which also sets how fast the moves are;
- the 45 degree moves (azimuthal, attitude, combined) under complete control: the residual
  vibration of the true tip (:func:`antenna.control.tip_peak_to_peak_mm`, 0.3 s to 2 s after the
  move) below a limit, and that many times smaller than under motor control only on the same
  move (Fig. 7); each run stable (the twin did not stop, no fault);
- no false detection in those free moves at the configuration's thresholds;
- contact detection: a hit of a cylinder at mid-beam (:func:`antenna.contact.hit`, its place
  scaled with the beam's length) detected within a delay;
- a tap: that hit's press, whose eq. (18) contact point is within a distance of the twin's.

A run that stops is a failed check, not an exception: verifying is for configurations that
may be wrong.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import antenna
from antenna import contact, control
from antenna._engine import joint_move

__all__ = ["Check", "Limits", "Verification", "fastest_move_s", "move_voltage_v", "verify"]

#: The motors, in the order of the joints.
AXES = ("azimuth", "attitude")
# The residual window's end is 2 s after the move: the run goes on a little longer.
HOLD_S = 2.1


@dataclass(frozen=True)
class Limits:
    """The limits the checks hold a configuration to; the defaults are the paper's results.

    Parameters
    ----------
    max_residual_mm : float, default 2.0
        The true tip's residual vibration after each move under complete control (mm).
    min_residual_ratio : float, default 10.0
        How many times smaller it must be than under motor control only (the paper: ten).
    max_detection_delay_ms : float, default 30.0
        The detection delay of ``detector`` in the hit (ms); Table 9 has 7 ms for ds.
    detector : str, default "ds"
        The detector checked (``"r"``, ``"dr"``, ``"s"`` or ``"ds"``): its delay, its false
        detections, and the one that stops the hit's approach.
    max_contact_point_error_mm : float, default 10.0
        The tap's contact point of eq. (18) against the twin's (mm, along the beam).
    contact_arc_fraction : float, default 0.5
        Where along the beam the hit's cylinder stands, as a fraction of the length.
    movements : tuple of str, default ("azimuthal", "attitude", "combined")
        The 45 degree moves checked (:data:`antenna.control.MOVEMENTS`).
    move_duration_s : float or None, default None
        How long each move takes (s). None: the paper's 1.2 s scaled by the first mode,
        ``1.2 * 16.4 / control.first_mode_rad_s``: the same number of the first mode's periods,
        so the move excites the beam as the paper's excites its own (a slow move of a stiff
        beam leaves it nothing to damp, and its residual is the sensor's noise alone); longer
        if the motors carry that move only past ``motor_headroom`` (:func:`fastest_move_s`).
    motor_headroom : float, default 0.75
        The share of each motor's saturation voltage that the moves' inverse dynamics may take
        (:func:`move_voltage_v`); the rest is left to the outer loop's corrections and the
        beam's vibration. The paper's 1.2 s moves take 53 % of its motors' 1.2 V.
    """

    max_residual_mm: float = 2.0
    min_residual_ratio: float = 10.0
    max_detection_delay_ms: float = 30.0
    detector: str = "ds"
    max_contact_point_error_mm: float = 10.0
    contact_arc_fraction: float = 0.5
    movements: tuple[str, ...] = tuple(control.MOVEMENTS)
    move_duration_s: float | None = None
    motor_headroom: float = 0.75

    def __post_init__(self) -> None:
        headroom = self.motor_headroom
        if not (isinstance(headroom, int | float) and 0.0 < headroom <= 1.0):
            raise antenna.InputError(f"limit motor_headroom must be in (0, 1], got {headroom!r}")
        duration = self.move_duration_s
        if duration is not None and not (isinstance(duration, int | float) and 0.01 <= duration <= 60.0):
            raise antenna.InputError(f"limit move_duration_s must be 0.01 to 60 s, got {duration!r}")
        for name in (
            "max_residual_mm",
            "min_residual_ratio",
            "max_detection_delay_ms",
            "max_contact_point_error_mm",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise antenna.InputError(f"limit {name} must be a number >= 0, got {value!r}")
        if self.detector not in contact.DETECTORS:
            known = contact.DETECTORS
            raise antenna.InputError(f"limit detector must be one of {known}: {self.detector!r}")
        fraction = self.contact_arc_fraction
        if not (0.0 < fraction <= 1.0):
            raise antenna.InputError(f"limit contact_arc_fraction must be in (0, 1]: {fraction}")
        unknown = [m for m in self.movements if m not in control.MOVEMENTS]
        if unknown or not self.movements:
            known_moves = sorted(control.MOVEMENTS)
            raise antenna.InputError(f"limit movements must be some of {known_moves}: {unknown}")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Limits:
        """Limits from a dict (a TOML table, say); missing keys keep their defaults.

        Parameters
        ----------
        data : mapping
            Any of the fields, by name.

        Returns
        -------
        Limits
            The limits.

        Raises
        ------
        antenna.InputError
            On an unknown key or a value out of range.
        """
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise antenna.InputError(f"unknown limits {unknown}; the limits are {sorted(known)}")
        values = dict(data)
        if "movements" in values:
            values["movements"] = tuple(values["movements"])
        return cls(**values)


@dataclass(frozen=True)
class Check:
    """One check: what was measured, against which limit, and whether it passed.

    Parameters
    ----------
    name : str
        What is checked.
    value : float
        What was measured (infinite or NaN when it could not be: see ``detail``).
    limit : float
        The limit.
    comparison : str
        How ``value`` must stand to ``limit``: ``"<="`` or ``">="``.
    unit : str
        The unit of both.
    passed : bool
        Whether it passed.
    detail : str, default ""
        Why it failed, or what else was seen.
    """

    name: str
    value: float
    limit: float
    comparison: str
    unit: str
    passed: bool
    detail: str = ""


def _check(
    name: str,
    value: float,
    comparison: str,
    limit: float,
    unit: str,
    detail: str = "",
) -> Check:
    """A check of ``value`` against ``limit``; a value that could not be measured fails."""
    met = value <= limit if comparison == "<=" else value >= limit
    passed = bool(met and math.isfinite(value))
    return Check(name, float(value), float(limit), comparison, unit, passed, detail)


@dataclass
class Verification:
    """The checks of :func:`verify`.

    Parameters
    ----------
    checks : list of Check
        Every check, in the order run.
    limits : Limits
        The limits they were held to.
    config : antenna.Config
        The configuration verified.
    """

    checks: list[Check]
    limits: Limits = field(default_factory=Limits)
    config: antenna.Config = field(default_factory=antenna.Config)

    @property
    def passed(self) -> bool:
        """Whether every check passed."""
        return all(c.passed for c in self.checks)

    @property
    def failed(self) -> list[Check]:
        """The checks that failed."""
        return [c for c in self.checks if not c.passed]

    def report(self) -> str:
        """The checks as a table, then the details of those that have one.

        Returns
        -------
        str
            Plain text (Markdown-friendly).
        """
        width = max(len(c.name) for c in self.checks) + 2
        lines = [f"{'check':<{width}}{'value':>12}  {'limit':<14}result", "-" * (width + 34)]
        for c in self.checks:
            limit = f"{c.comparison} {c.limit:g} {c.unit}"
            result = "pass" if c.passed else "FAIL"
            lines.append(f"{c.name:<{width}}{c.value:>12.4g}  {limit:<14}{result}")
        verdict = "verified" if self.passed else "NOT verified"
        passed = len(self.checks) - len(self.failed)
        lines.append(f"{verdict}: {passed} of {len(self.checks)} checks passed")
        details = [f"  {c.name}: {c.detail}" for c in self.checks if c.detail]
        if details:
            lines += ["", "details:", *details]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The checks as plain values.

        Returns
        -------
        dict
            ``passed``, ``limits`` and ``checks`` (each a dict of its fields).
        """
        return {
            "passed": self.passed,
            "limits": dataclasses.asdict(self.limits),
            "checks": [dataclasses.asdict(c) for c in self.checks],
        }


@dataclass
class _Move:
    residual_mm: float
    ran_s: float
    planned_s: float
    stopped: str | None
    signals: np.ndarray[Any, np.dtype[np.float64]]


#: The paper's first mode (rad/s), whose 45 degree moves take :data:`antenna.control.MOVE_DURATION_S`.
PAPER_FIRST_MODE_RAD_S = 16.4


def move_voltage_v(config: antenna.Config, movement: str, duration_s: float) -> tuple[float, float]:
    """The peak voltage of each motor (azimuth, attitude) that the 45 degree ``movement`` in
    ``duration_s`` takes, by eq. (1) inverted with the rigid beam as the load.

    u = (n^2 J theta'' + n^2 v theta' + Gamma) / (n K) + u_c sign(theta'), with Gamma the rigid
    beam's inertia (its tip mass's included) times theta'' on both axes, the azimuthal one's
    times cos^2(theta2), and the beam's weight on the attitude's, as the controller compensates
    it. The beam's vibration and the outer loop's corrections come on top.

    Parameters
    ----------
    config : antenna.Config
        The antenna: its motors and its beam.
    movement : str
        One of :data:`antenna.control.MOVEMENTS`.
    duration_s : float
        How long the move takes (s).

    Returns
    -------
    tuple of float
        The largest |u| over the move of each motor (V); for a motor that does not move, what
        holding the beam's weight takes.
    """
    settings = config.to_dict()
    beam = settings["beam"]
    length, tip = float(beam["length_m"]), float(beam["tip_mass_kg"])
    beam_inertia = float(beam["density_kg_per_m"]) * length**3 / 3.0 + tip * length**2
    gravity = float(settings["simulation"]["gravity_m_s2"])
    weight = gravity * length * (0.5 * float(beam["density_kg_per_m"]) * length + tip)
    tau = np.linspace(0.0, 1.0, 2001)
    # The quintic's shape and its derivatives in tau = t / duration (antenna.point_to_point's).
    shape = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    speed = 30.0 * tau**2 * (1.0 - tau) ** 2
    accel = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    target = control.MOVEMENTS[movement]
    attitude = target[1] * shape
    peaks = []
    for axis, name in enumerate(AXES):
        amplitude = float(target[axis])
        m = settings["motors"][name]
        n, gain = float(m["gear_ratio"]), float(m["gain_nm_per_v"])
        if amplitude == 0.0:
            # At rest it holds the beam's weight only (friction holds as much as it can).
            held = weight * np.cos(attitude) if axis == 1 else np.zeros_like(tau)
            peaks.append(float(np.max(np.abs(held))) / (n * gain))
            continue
        load = beam_inertia * (np.cos(attitude) ** 2 if axis == 0 else 1.0)
        torque = (n * n * float(m["rotor_inertia_kg_m2"]) + load) * amplitude * accel / duration_s**2
        torque = torque + n * n * float(m["viscous_friction_nm_s_per_rad"]) * amplitude * speed / duration_s
        if axis == 1:
            torque = torque + weight * np.cos(attitude)
        voltage = torque / (n * gain) + float(m["coulomb_friction_v"]) * np.sign(amplitude)
        peaks.append(float(np.max(np.abs(voltage))))
    return peaks[0], peaks[1]


def _voltage_share(config: antenna.Config, movements: Sequence[str], duration_s: float) -> float:
    """The largest share of a motor's saturation that the movements take in ``duration_s``."""
    motors = config.to_dict()["motors"]
    saturation = [float(motors[name]["saturation_v"]) for name in AXES]
    return max(v / s for m in movements for v, s in zip(move_voltage_v(config, m, duration_s), saturation, strict=True))


#: The longest move :func:`fastest_move_s` looks for (s).
SLOWEST_MOVE_S = 60.0


def fastest_move_s(config: antenna.Config, limits: Limits) -> float:
    """The shortest duration in which the motors carry every checked move within
    ``limits.motor_headroom`` of their saturation (:func:`move_voltage_v`).

    Parameters
    ----------
    config : antenna.Config
        The antenna.
    limits : Limits
        Its movements and its headroom.

    Returns
    -------
    float
        The duration (s), to 1 ms; infinite if not even a move of :data:`SLOWEST_MOVE_S` fits
        (the friction and the beam's weight alone take more than the headroom).
    """
    headroom = limits.motor_headroom
    if _voltage_share(config, limits.movements, SLOWEST_MOVE_S) > headroom:
        return math.inf
    # The share falls as the move lengthens (its inertia and viscous terms go as 1/T^2, 1/T).
    fast, slow = 1e-3, SLOWEST_MOVE_S
    while slow - fast > 1e-3:
        middle = 0.5 * (fast + slow)
        if _voltage_share(config, limits.movements, middle) > headroom:
            fast = middle
        else:
            slow = middle
    return slow


def move_duration_s(config: antenna.Config, limits: Limits) -> float:
    """How long the checked moves take: the limit's; or the paper's scaled by the first mode,
    made longer when the motors carry it only past their headroom (:func:`fastest_move_s`)."""
    if limits.move_duration_s is not None:
        return float(limits.move_duration_s)
    first_mode = float(config.to_dict()["control"]["first_mode_rad_s"])
    scaled = control.MOVE_DURATION_S * PAPER_FIRST_MODE_RAD_S / first_mode
    fastest = fastest_move_s(config, limits)
    return scaled if not math.isfinite(fastest) else max(scaled, fastest)


def _move(movement: str, mode: str, config: antenna.Config, duration_s: float) -> _Move:
    """The 45 degree move of :func:`antenna.control.move` in ``duration_s``, its stop or fault
    caught."""
    config = config.updated({"control": {"mode": mode}})
    twin = antenna.Twin(config)
    end_s = control.MOVE_START_S + duration_s
    ticks = int(round((end_s + HOLD_S) / twin.tick_s))
    reference = joint_move(
        [0.0, 0.0],
        control.MOVEMENTS[movement],
        duration_s,
        ticks,
        control.MOVE_START_S,
        twin.tick_s,
    )
    planned = ticks * twin.tick_s
    try:
        run = twin.run(reference=reference)
    except antenna.TwinStopped as stop:
        ran = 0.0 if stop.run is None else len(stop.run) * twin.tick_s
        return _Move(math.inf, ran, planned, f"the twin stopped: {stop}", np.zeros((0, 4)))
    ran = len(run) * twin.tick_s
    fault = run.report["fault"]
    stopped = None
    if fault is not None:
        stopped = f"{fault['name']} fault at tick {run.report['fault_tick']}: {fault['detail']}"
    elif np.any(run.states["controller_fault"] != 0):
        stopped = f"controller fault code {int(run.states['controller_fault'].max())}"
    elif len(run) < ticks:
        stopped = f"the run ended after {ran:.3f} s ({run.report['end']})"
    residual = math.inf
    if stopped is None:
        residual = control.tip_peak_to_peak_mm(run, end_s + 0.3, end_s + 2.0)
    # From the move's start: before it the detectors settle from their first sample.
    moving = run.states["time_s"] >= control.MOVE_START_S
    return _Move(
        residual,
        ran,
        planned,
        stopped,
        np.asarray(run.states["detector_signals"][moving], dtype=np.float64),
    )


Moves = list[tuple[str, _Move]]


def _motor_check(config: antenna.Config, limits: Limits, duration_s: float) -> Check:
    share = _voltage_share(config, limits.movements, duration_s)
    detail = f"moves of {duration_s:.3g} s"
    if share > limits.motor_headroom:
        slowest = _voltage_share(config, limits.movements, SLOWEST_MOVE_S)
        detail += (
            f"; even moves of {SLOWEST_MOVE_S:g} s take {100 * slowest:.0f} % (friction and the beam's weight)"
            if slowest > limits.motor_headroom
            else f"; the motors carry them within the headroom from {fastest_move_s(config, limits):.3g} s"
        )
    return _check("motors: peak voltage of the moves", share, "<=", limits.motor_headroom, "of saturation", detail)


def _move_checks(config: antenna.Config, limits: Limits) -> tuple[list[Check], Moves]:
    duration = move_duration_s(config, limits)
    checks = [_motor_check(config, limits, duration)]
    free = []
    for movement in limits.movements:
        complete = _move(movement, "complete", config, duration)
        motor = _move(movement, "motor_only", config, duration)
        free.append((movement, complete))
        stable = complete.stopped is None
        checks.append(
            Check(
                f"{movement}: stable under complete control",
                complete.ran_s,
                complete.planned_s,
                ">=",
                "s",
                stable,
                complete.stopped or "",
            )
        )
        checks.append(
            _check(
                f"{movement}: residual vibration, complete control",
                complete.residual_mm,
                "<=",
                limits.max_residual_mm,
                "mm",
                complete.stopped or "",
            )
        )
        ratio = math.nan
        if complete.stopped:
            why = f"complete control: {complete.stopped}"
        elif motor.stopped:
            why = f"motor only: {motor.stopped}"
        else:
            ratio = motor.residual_mm / complete.residual_mm if complete.residual_mm else math.inf
            why = f"motor only {motor.residual_mm:.3g} mm, complete {complete.residual_mm:.3g} mm"
        checks.append(
            _check(
                f"{movement}: residual, motor only / complete",
                ratio,
                ">=",
                limits.min_residual_ratio,
                "x",
                why,
            )
        )
    return checks, free


def _false_detection_check(config: antenna.Config, limits: Limits, free: Moves) -> Check:
    index = contact.DETECTORS.index(limits.detector)
    threshold = float(config.to_dict()["detection"]["thresholds"][index])
    peaks = {m: float(r.signals[:, index].max()) if len(r.signals) else math.nan for m, r in free}
    crossed = [m for m, p in peaks.items() if not p <= threshold]
    listed = ", ".join(f"{m} {p:.3g}" for m, p in peaks.items())
    return Check(
        f"free moves: false {limits.detector} detections",
        float(len(crossed)),
        0.0,
        "<=",
        "moves",
        not crossed,
        f"{limits.detector} peaks: {listed} against {threshold:.3g}",
    )


def _contact_checks(config: antenna.Config, limits: Limits) -> list[Check]:
    length = float(config.to_dict()["beam"]["length_m"])
    arc = limits.contact_arc_fraction * length
    where = f"{100 * limits.contact_arc_fraction:.0f} % of the beam"
    delay_name = f"hit at {where}: {limits.detector} delay"
    tap_name = "tap: eq. (18) contact point error"
    max_delay, max_error = limits.max_detection_delay_ms, limits.max_contact_point_error_mm
    protocol = {"detector": limits.detector}
    try:
        hit = contact.hit(90.0, arc, "complete", config=config, protocol=protocol)
    except antenna.TwinStopped as stop:
        why = f"the twin stopped: {stop}"
        return [
            _check(delay_name, math.inf, "<=", max_delay, "ms", why),
            _check(tap_name, math.inf, "<=", max_error, "mm", why),
        ]
    delay = hit.delays_ms[limits.detector]
    fault = hit.run.report["fault"]
    stopped = f"; the run ended on a {fault['name']} fault: {fault['detail']}" if fault else ""
    if hit.onset_tick is None:
        delay_detail = "the beam never touched the cylinder" + stopped
    elif delay is None:
        delay_detail = "not detected" + stopped
    else:
        delay_detail = stopped.lstrip("; ")
    measured = math.inf if delay is None else delay
    checks = [_check(delay_name, measured, "<=", max_delay, "ms", delay_detail)]
    estimated, true = hit.contact_point_m, hit.true_contact_point_m
    if estimated is None or true is None:
        error = math.inf
        tap_detail = "no contact point: the tap did not press and hold" + stopped
    else:
        error = 1e3 * abs(estimated - true)
        doubt = "" if hit.contact_point_confident else " (not confident: the contact came and went)"
        tap_detail = f"estimated {1e3 * estimated:.1f} mm, twin {1e3 * true:.1f} mm{doubt}{stopped}"
    checks.append(_check(tap_name, error, "<=", max_error, "mm", tap_detail))
    return checks


def verify(
    config: antenna.Config,
    *,
    limits: Limits | Mapping[str, Any] | None = None,
) -> Verification:
    """Run the paper's checks on the twin of ``config``, each against its limit.

    Parameters
    ----------
    config : antenna.Config
        The antenna to verify (its identified beam, its designed controllers, its thresholds).
    limits : Limits or mapping, optional
        The limits (:class:`Limits`, or a dict for :meth:`Limits.from_dict`); the defaults when
        None.

    Returns
    -------
    Verification
        Every check, whether it passed, and a report. A stop or a fault of the twin is a failed
        check.

    Raises
    ------
    antenna.InputError
        On limits that are not known or out of range.
    """
    if limits is None:
        limits = Limits()
    elif not isinstance(limits, Limits):
        limits = Limits.from_dict(limits)
    checks, free = _move_checks(config, limits)
    checks.append(_false_detection_check(config, limits, free))
    checks += _contact_checks(config, limits)
    return Verification(checks, limits, config)
