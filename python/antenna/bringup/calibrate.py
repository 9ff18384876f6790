"""Calibrate an antenna from a log of free movements under complete control (sections 4.1, 6.3).

Two numbers the robot cannot be told, only measure:

- the contact detectors' thresholds, by the paper's rule: the largest signal of each detector
  (r, dr, s, ds) over free movements under complete control, plus 50 %, ds taking dr's
  (:func:`antenna.contact.thresholds_from_peaks`);
- mu of eq. (13), the gravity correction of the tip estimate. On the twin it is fitted against
  the true tip (:func:`antenna.calibrate_gravity_coefficient`); on a robot no tip truth exists, so
  it is derived from what the log measures: at rest, Gamma_2 against cos(theta_2) is the beam's
  gravity moment ``M cos(theta_2)``, which a uniform beam of the identified rigidity EI (the
  configuration's) turns into its sag; eq. (13)'s definition ``w_2 + c(l) Gamma_2 = mu l
  cos(theta_2)`` then gives ``mu = M (c(l) - l^2 / (4 EI)) / l`` (a uniform load q = 2 M / l^2
  sags the tip by q l^4 / (8 EI), against the sensor's first-mode image c(l) M). On the paper's
  twin it lands 2 % below :func:`antenna.calibrate_gravity_coefficient`, whose noise-free reads
  are rounded to the sensor's 0.25 mN m (a mean of noisy samples is not); with the rounding
  removed the two agree within 0.1 %.

The log is a run's record: the movements and the rests are read from its reference (a
movement is a stretch where the reference moves; each one's detector peaks are taken from its
start to the next movement's, the rest after it included, where its residual vibration rings).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

import antenna
from antenna import _engine, contact

__all__ = [
    "CONTACT_FACTOR",
    "CalibrationRefused",
    "Calibration",
    "MovementPeaks",
    "Rest",
    "calibrate",
    "run_free_moves",
]

#: A free movement under complete control lifts the derivative detectors (dr, ds) to at most
#: about twice their level at rest (the twin: 1.7 times the median rest's peak); a contact lifts
#: them thirty times (2.5 N m/s against 0.08). Above this factor a movement is taken for a contact.
CONTACT_FACTOR = 4.0
#: A rest's first second is left out: the move's residual vibration and the first mode's
#: settling (1.3 s to 2 %, mostly gone in 1 s and averaged out over the rest of the rest).
REST_SETTLE_S = 1.0
#: The shortest stretch of a rest that is averaged (s).
MIN_REST_WINDOW_S = 0.5
#: The state's control mode codes (``AntennaState.control_mode``).
MODE_NAMES = {0: "motor_only", 1: "complete", 2: "integer"}
#: Below this |cos(theta_2)|, summed in squares over the rests, gravity moves nothing to fit.
MIN_GRAVITY_INFORMATION = 0.01

Source = str | PathLike[str] | antenna.Run | Any  # Any: an antenna.logs.Log (the analysis extra)


class CalibrationRefused(antenna.InputError):
    """A log the calibration cannot use: the message says why."""


@dataclass(frozen=True)
class MovementPeaks:
    """One movement of the log and its detectors' largest signals.

    Parameters
    ----------
    index : int
        Its place among the log's movements, from 0.
    start_s, end_s : float
        Its window (s, the states' time): from the reference's first move to the next
        movement's (or the log's end).
    start_rad, end_rad : tuple of float
        The reference tip angles (azimuth, attitude; rad) it moves from and to.
    mode : str
        Its control mode: ``"complete"``, ``"motor_only"`` or ``"integer"`` (mixed modes read
        as the first).
    peaks : tuple of float
        The largest r (N m), dr (N m/s), s (N m) and ds (N m/s) in the window.
    latched : tuple of bool
        Which detectors latched in the window at the log's own thresholds.
    """

    index: int
    start_s: float
    end_s: float
    start_rad: tuple[float, float]
    end_rad: tuple[float, float]
    mode: str
    peaks: tuple[float, float, float, float]
    latched: tuple[bool, bool, bool, bool]

    @property
    def name(self) -> str:
        """The move in degrees: ``"(0, 0) -> (45, 0) deg"``."""

        def deg(angles: tuple[float, float]) -> str:
            return "(" + ", ".join(f"{math.degrees(a):.0f}" for a in angles) + ")"

        return f"{deg(self.start_rad)} -> {deg(self.end_rad)} deg"


@dataclass(frozen=True)
class Rest:
    """A rest of the log: the part averaged for mu.

    Parameters
    ----------
    start_s, end_s : float
        The averaged window (s): the rest less its first :data:`REST_SETTLE_S`.
    attitude_rad : float
        The attitude motor's mean angle theta_2 (rad).
    coupling_torque_nm : float
        The mean coupling torque Gamma_2 (N m).
    derivative_peaks_nm_s : tuple of float
        The largest dr and ds in the window (N m/s): the detectors' level at rest.
    """

    start_s: float
    end_s: float
    attitude_rad: float
    coupling_torque_nm: float
    derivative_peaks_nm_s: tuple[float, float]


@dataclass
class Calibration:
    """What :func:`calibrate` measured, and the configuration with it written in.

    Parameters
    ----------
    thresholds : list of float
        The detectors' thresholds r (N m), dr (N m/s), s (N m), ds (N m/s): the largest signal
        of the complete-control movements times (1 + ``margin``), ds taking dr's.
    gravity_coefficient : float
        mu of eq. (13).
    margin : float
        The thresholds' margin over the largest signals (0.5: plus 50 %).
    gravity_moment_nm : float
        The beam's gravity moment M at theta_2 = 0 (N m): Gamma_2 = M cos(theta_2) at rest,
        fitted by least squares.
    tip_sag_m : float
        The sag at theta_2 = 0 that M implies for a uniform beam of the configured EI (m).
    weight_per_length_n_m : float
        The weight per unit length q = 2 M / l^2 the sensor sees (N/m), to set beside the
        configured density times g.
    movements : list of MovementPeaks
        Every movement of the log (those not under complete control are listed, not used).
    rests : list of Rest
        The rests averaged for mu.
    config : antenna.Config
        The configuration given, with ``detection.thresholds`` and
        ``estimation.gravity_coefficient`` written in.
    """

    thresholds: list[float]
    gravity_coefficient: float
    margin: float
    gravity_moment_nm: float
    tip_sag_m: float
    weight_per_length_n_m: float
    movements: list[MovementPeaks] = field(default_factory=list)
    rests: list[Rest] = field(default_factory=list)
    config: antenna.Config = field(default_factory=antenna.Config)

    @property
    def used_movements(self) -> list[MovementPeaks]:
        """The movements under complete control, which set the thresholds."""
        return [m for m in self.movements if m.mode == "complete"]

    def report(self) -> str:
        """The calibration in words and tables: each movement's peaks, the thresholds, the rests
        and mu.

        Returns
        -------
        str
            Plain text (Markdown-friendly).
        """
        settings = self.config.to_dict()
        length = settings["beam"]["length_m"]
        configured_q = settings["beam"]["density_kg_per_m"] * settings["simulation"]["gravity_m_s2"]
        detectors = "".join(f"{name:>10}" for name in contact.DETECTORS)
        lines = [
            "Calibration from free movements under complete control",
            f"{'movement':<28}{'mode':<12}{'window (s)':<16}{detectors}",
        ]
        for m in self.movements:
            window = f"{m.start_s:.2f}-{m.end_s:.2f}"
            peaks = "".join(f"{p:>10.4g}" for p in m.peaks)
            lines.append(f"{m.name:<28}{m.mode:<12}{window:<16}{peaks}")
        rule = f"thresholds (+{100 * self.margin:.0f} %, ds = dr)"
        lines.append(f"{rule:<56}" + "".join(f"{t:>10.4g}" for t in self.thresholds))
        lines += ["", f"{'rest (s)':<16}{'theta2 (deg)':>14}{'Gamma2 (N m)':>14}"]
        for r in self.rests:
            window = f"{r.start_s:.2f}-{r.end_s:.2f}"
            theta = math.degrees(r.attitude_rad)
            lines.append(f"{window:<16}{theta:>14.2f}{r.coupling_torque_nm:>14.5f}")
        mu_l_mm = 1e3 * self.gravity_coefficient * length
        lines += [
            f"gravity moment M = {self.gravity_moment_nm:.5f} N m (Gamma2 = M cos theta2): weight "
            f"{self.weight_per_length_n_m:.5f} N/m against the configured {configured_q:.5f}",
            f"sag at theta2 = 0 with the configured EI: {1e3 * self.tip_sag_m:.2f} mm",
            f"mu of eq. (13) = {self.gravity_coefficient:.6f} (mu l = {mu_l_mm:.3f} mm)",
        ]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The calibration's numbers as plain JSON values.

        Returns
        -------
        dict
            Thresholds, mu and what they came from.
        """
        return {
            "thresholds": self.thresholds,
            "gravity_coefficient": self.gravity_coefficient,
            "margin": self.margin,
            "gravity_moment_nm": self.gravity_moment_nm,
            "tip_sag_m": self.tip_sag_m,
            "weight_per_length_n_m": self.weight_per_length_n_m,
            "movements": [
                {
                    "name": m.name,
                    "mode": m.mode,
                    "start_s": m.start_s,
                    "end_s": m.end_s,
                    "peaks": dict(zip(contact.DETECTORS, m.peaks, strict=True)),
                }
                for m in self.movements
            ],
            "rests": [
                {
                    "start_s": r.start_s,
                    "end_s": r.end_s,
                    "attitude_rad": r.attitude_rad,
                    "coupling_torque_nm": r.coupling_torque_nm,
                }
                for r in self.rests
            ],
        }

    def write(self, path: str | Path) -> list[Path]:
        """Write the calibration into a folder: ``calibration.toml`` (the configuration to run),
        ``calibration.json`` (the numbers) and ``calibration.md`` (the report).

        Parameters
        ----------
        path : str or pathlib.Path
            The folder; made when missing.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        folder = Path(path)
        folder.mkdir(parents=True, exist_ok=True)
        written = [
            folder / "calibration.toml",
            folder / "calibration.json",
            folder / "calibration.md",
        ]
        written[0].write_text(self.config.to_toml())
        written[1].write_text(json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n")
        written[2].write_text("```\n" + self.report() + "\n```\n")
        return written


def run_free_moves(config: antenna.Config, log: str | PathLike[str] | None = None) -> antenna.Run:
    """Run the engine's ``free_moves`` experiment on the twin of ``config``: the paper's three 45
    degree moves out and back with rests, and rests at several attitudes, under complete control.

    Parameters
    ----------
    config : antenna.Config
        The antenna.
    log : str or os.PathLike, optional
        Write the run to this MCAP log as well.

    Returns
    -------
    antenna.Run
        The run, for :func:`calibrate`.

    Raises
    ------
    antenna.InputError
        When this engine has no ``free_moves`` experiment yet.
    """
    experiment = getattr(_engine, "experiment", None)
    if experiment is None:
        raise antenna.InputError("this engine has no experiments yet (antenna._engine.experiment)")
    plan = experiment(config, "free_moves")
    switches = [(0, plan["mode"])]
    run: antenna.Run = antenna.Twin(config).run(
        reference=plan["reference"],
        mode_switches=switches,
        log=log,
    )
    return run


def _states_and_config(
    source: Source,
    config: antenna.Config | None,
) -> tuple[npt.NDArray[Any], antenna.Config]:
    if isinstance(source, str | PathLike):
        source = antenna.read_log(source)
    if isinstance(source, antenna.Run):
        if config is None:
            raise antenna.InputError("a Run carries no configuration: pass config= (its antenna)")
        return source.states, config
    states = getattr(source, "states", None)
    if states is None or not hasattr(source, "config"):
        what = "a log's path, an antenna.logs.Log or an antenna.Run"
        raise antenna.InputError(f"source must be {what}, got {source!r}")
    return states, config if config is not None else source.config


def _stretches(flags: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """The [start, stop) index ranges where ``flags`` holds."""
    padded = np.concatenate(([False], flags, [False]))
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _movements(states: npt.NDArray[Any]) -> list[MovementPeaks]:
    rate = np.abs(states["reference_rate_rad_s"]).max(axis=1)
    accel = np.abs(states["reference_accel_rad_s2"]).max(axis=1)
    moving = _stretches((rate > 1e-9) | (accel > 1e-9))
    time = states["time_s"]
    signals = np.asarray(states["detector_signals"], dtype=np.float64)
    latched_bits = states["detector_latched"].astype(np.uint32)
    out = []
    for k, (start, stop) in enumerate(moving):
        window_end = moving[k + 1][0] if k + 1 < len(moving) else len(states)
        modes = states["control_mode"][start:stop]
        peaks = signals[start:window_end].max(axis=0)
        bits = int(np.bitwise_or.reduce(latched_bits[start:window_end]))
        out.append(
            MovementPeaks(
                index=k,
                start_s=float(time[start]),
                end_s=float(time[window_end - 1]),
                start_rad=(
                    float(states["reference_rad"][start, 0]),
                    float(states["reference_rad"][start, 1]),
                ),
                end_rad=(
                    float(states["reference_rad"][stop - 1, 0]),
                    float(states["reference_rad"][stop - 1, 1]),
                ),
                mode=MODE_NAMES.get(int(modes[0]), f"mode {int(modes[0])}"),
                peaks=(float(peaks[0]), float(peaks[1]), float(peaks[2]), float(peaks[3])),
                latched=(bool(bits & 1), bool(bits & 2), bool(bits & 4), bool(bits & 8)),
            )
        )
    return out


def _rests(states: npt.NDArray[Any], tick_s: float) -> list[Rest]:
    rate = np.abs(states["reference_rate_rad_s"]).max(axis=1)
    accel = np.abs(states["reference_accel_rad_s2"]).max(axis=1)
    settle = int(round(REST_SETTLE_S / tick_s))
    shortest = int(round(MIN_REST_WINDOW_S / tick_s))
    coupling = np.asarray(states["coupling_torque_nm"], dtype=np.float64)
    signals = np.asarray(states["detector_signals"], dtype=np.float64)
    out = []
    for start, stop in _stretches((rate <= 1e-9) & (accel <= 1e-9)):
        first = start + settle
        if stop - first < shortest:
            continue
        window = slice(first, stop)
        out.append(
            Rest(
                start_s=float(states["time_s"][first]),
                end_s=float(states["time_s"][stop - 1]),
                attitude_rad=float(np.mean(states["encoder_rad"][window, 1])),
                coupling_torque_nm=float(np.mean(coupling[window, 1])),
                derivative_peaks_nm_s=(
                    float(signals[window, 1].max()),
                    float(signals[window, 3].max()),
                ),
            )
        )
    return out


def _refuse_contacts(movements: Sequence[MovementPeaks], rests: Sequence[Rest]) -> None:
    # The median rest: a contact held through the rest after it lifts that rest's level too.
    rest_level = [float(np.median([r.derivative_peaks_nm_s[i] for r in rests])) for i in (0, 1)]
    for m in movements:
        for level, detector in zip(rest_level, (1, 3), strict=True):
            peak = m.peaks[detector]
            if peak <= CONTACT_FACTOR * level:
                continue
            name = contact.DETECTORS[detector]
            latched = " and latched" if m.latched[detector] else ""
            where = f"movement {m.index} ({m.name}, {m.start_s:.2f}-{m.end_s:.2f} s)"
            raise CalibrationRefused(
                f"{where}: {name} peaks at {peak:.3g} N m/s{latched}, {peak / level:.0f} times "
                f"its level at rest ({level:.3g}): a contact, not a free movement; calibrate on "
                "a log with nothing in the antenna's way"
            )


def calibrate(
    source: Source,
    *,
    config: antenna.Config | None = None,
    margin: float = 0.5,
) -> Calibration:
    """The detectors' thresholds and mu of eq. (13) from a log of free movements.

    Parameters
    ----------
    source : str, os.PathLike, antenna.logs.Log or antenna.Run
        The log (an MCAP file or one read by :func:`antenna.read_log`) or the run of free
        movements under complete control with rests at several attitudes, as
        :func:`run_free_moves` records them.
    config : antenna.Config, optional
        The antenna whose beam (l, EI) turns the gravity moment into mu, and into which the
        results are written; the log's own configuration when None (a Run needs it given).
    margin : float, default 0.5
        The thresholds' margin over the largest signals (0.5: plus 50 %, the paper's).

    Returns
    -------
    Calibration
        Thresholds, mu, each movement's peaks, the rests, and the configuration with them.

    Raises
    ------
    CalibrationRefused
        When the log has no movement under complete control, a movement that touched
        something (a derivative detector far above its level at rest), or no rest (or only
        rests with the beam vertical) to fit mu.
    antenna.InputError
        On a source that is not a log or a run, a Run without ``config``, or a negative margin.
    """
    if not (math.isfinite(margin) and margin >= 0.0):
        raise antenna.InputError(f"margin must be at least 0, got {margin}")
    states, config = _states_and_config(source, config)
    movements = _movements(states)
    used = [m for m in movements if m.mode == "complete"]
    if not used:
        modes = ", ".join(sorted({m.mode for m in movements})) or "none"
        raise CalibrationRefused(
            f"no movement under complete control in the log ({len(movements)} movements, "
            f"modes: {modes}): the paper's thresholds come from free movements under complete "
            "control"
        )
    rests = _rests(states, config.tick_s)
    if not rests:
        shortest = REST_SETTLE_S + MIN_REST_WINDOW_S
        why = "mu of eq. (13) is fitted on the gravity moment at rest"
        raise CalibrationRefused(f"no rest of at least {shortest:g} s in the log: {why}")
    _refuse_contacts(used, rests)
    cosines = np.cos([r.attitude_rad for r in rests])
    torques = np.array([r.coupling_torque_nm for r in rests])
    information = float(cosines @ cosines)
    if information < MIN_GRAVITY_INFORMATION:
        why = "gravity bends nothing to fit mu on"
        raise CalibrationRefused(f"the rests all hold the beam vertical (cos theta2 near 0): {why}")
    moment = float(cosines @ torques) / information
    beam = config.to_dict()["beam"]
    length = float(beam["length_m"])
    rigidity = float(beam["young_modulus_pa"]) * float(beam["second_moment_m4"])
    # c(l) of eq. (19); mu does not enter it.
    estimator = antenna.BeamPositionEstimator(config, gravity_coefficient=0.0)
    tip_coefficient = estimator.shape_terms(length)[2]
    mu = moment * (tip_coefficient - length**2 / (4.0 * rigidity)) / length
    thresholds = contact.thresholds_from_peaks(np.array([m.peaks for m in used]), margin)
    calibrated = config.updated(
        {
            "detection": {"thresholds": thresholds},
            "estimation": {"gravity_coefficient": mu},
        }
    )
    return Calibration(
        thresholds=thresholds,
        gravity_coefficient=mu,
        margin=margin,
        gravity_moment_nm=moment,
        tip_sag_m=abs(moment) * length**2 / (4.0 * rigidity),
        weight_per_length_n_m=2.0 * abs(moment) / length**2,
        movements=movements,
        rests=rests,
        config=calibrated,
    )
