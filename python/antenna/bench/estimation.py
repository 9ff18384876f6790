"""``bench estimation``: the cost of one estimation tick (the beam position estimator at the tip
and at l/2, and the four contact detectors), in the engine and in a per-sample NumPy/SciPy
implementation from the engine's own coefficients (a test checks that it computes the same
signals), measured in the same run; and the wall time of ``reproduce table5`` with 10 trials."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import signal

import antenna
from antenna import control
from antenna._engine import BeamObserver, BeamPositionEstimator, ContactDetector


class _Sections:
    def __init__(self, gain: float, sections: list[list[float]]) -> None:
        self.sos = np.array([[b0, b1, b2, 1.0, a1, a2] for b0, b1, b2, a1, a2 in sections])
        self.gain = gain
        self.zi = np.zeros((len(sections), 2))

    def settle(self, u: float) -> None:
        self.zi = signal.sosfilt_zi(self.sos) * self.gain * u

    def step(self, u: float) -> float:
        y, self.zi = signal.sosfilt(self.sos, np.array([self.gain * u]), zi=self.zi)
        return float(y[0])


class NumpyEstimation:
    """ContactDetector.step and two BeamPositionEstimator estimates, per sample in NumPy.

    The estimates are at the tip and at l/2; the detectors latch at their thresholds (this
    version does not re-arm them).

    Parameters
    ----------
    detector : antenna.ContactDetector
        The engine's detectors, whose coefficients (observer, filters, gravity torque, sample
        time) and thresholds are used.
    estimator : antenna.BeamPositionEstimator
        The engine's position estimator, whose deflection and shape terms at the tip and at l/2
        are used.
    length_m : float
        The beam's length l (m).
    """

    def __init__(self, detector: ContactDetector, estimator: BeamPositionEstimator, length_m: float) -> None:
        c = detector.coefficients()
        self.observer = [_Sections(*c["observer"]) for _ in range(2)]
        self.residual = [_Sections(*c["filter"]) for _ in range(3)]
        self.sensor = [_Sections(*c["filter"]) for _ in range(3)]
        self.gravity = c["gravity_torque_nm"]
        self.dt = c["sample_time_s"]
        self.thresholds = np.array(detector.thresholds)
        self.latched = np.zeros(4, dtype=bool)
        self.terms = [estimator.deflection_terms(x) for x in (length_m, 0.5 * length_m)]
        self.shapes = [estimator.shape_terms(x) for x in (length_m, 0.5 * length_m)]
        self.arcs = (length_m, 0.5 * length_m)
        self.last = np.zeros(2)

    def start(self, encoder: np.ndarray, torque: np.ndarray) -> None:
        """Settle every filter at rest on a first sample, as the engine starts.

        Parameters
        ----------
        encoder : numpy.ndarray
            The motor angles (azimuth, attitude; rad), shape (2,).
        torque : numpy.ndarray
            The sensor's torques about X', Y', Z' (N m), shape (3,).
        """
        for o, t in zip(self.observer, encoder, strict=True):
            o.settle(t)
        s = torque - np.array([0.0, self.gravity * np.cos(encoder[1]), 0.0])
        for f, r, x in zip(self.residual, self.sensor, s, strict=True):
            f.settle(x)
            r.settle(x)
        self.last = np.array([np.linalg.norm(s), np.linalg.norm(s)])

    def step(self, encoder: np.ndarray, torque: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """One estimation tick: the four detectors' signals and the two estimated positions.

        Parameters
        ----------
        encoder : numpy.ndarray
            The motor angles (azimuth, attitude; rad), shape (2,).
        torque : numpy.ndarray
            The sensor's torques about X', Y', Z' (N m), shape (3,).

        Returns
        -------
        signals : numpy.ndarray
            The detectors' signals r (N m), dr (N m/s), s (N m) and ds (N m/s), shape (4,).
        fired : numpy.ndarray
            Which detector fired at this tick (first crossing of its threshold), bool,
            shape (4,).
        positions : list of numpy.ndarray
            The estimated world positions (m) of the tip and of the point at l/2, each
            shape (3,).
        """
        c2 = np.cos(encoder[1])
        psi = np.array([self.observer[0].step(encoder[0]) * c2, self.observer[1].step(encoder[1])])
        s = torque - np.array([0.0, self.gravity * c2, 0.0])
        r = s - np.array([0.0, psi[1], -psi[0]])
        rf = np.array([f.step(x) for f, x in zip(self.residual, r, strict=True)])
        sf = np.array([f.step(x) for f, x in zip(self.sensor, s, strict=True)])
        m = np.array([np.linalg.norm(rf), np.linalg.norm(sf)])
        signals = np.array([m[0], abs(m[0] - self.last[0]) / self.dt, m[1], abs(m[1] - self.last[1]) / self.dt])
        self.last = m
        fired = (signals > self.thresholds) & ~self.latched
        self.latched |= fired
        gamma = np.array([-torque[2], torque[1]])
        positions = []
        for (c, g), (phi, phi2, c_l), x in zip(self.terms, self.shapes, self.arcs, strict=True):
            w = np.array([-c * gamma[0], -c * gamma[1] + g * c2])
            # Foreshortening of the estimated shape, as the engine computes it.
            a1, a2 = -c_l * gamma[0], -c_l * gamma[1]
            b = (w[1] - (-c_l * phi * gamma[1])) / x
            u = 0.5 * ((a1 * a1 + a2 * a2) * phi2 + 2.0 * a2 * b * phi + b * b * x)
            s1, k1, s2, k2 = np.sin(encoder[0]), np.cos(encoder[0]), np.sin(encoder[1]), np.cos(encoder[1])
            rot = np.array([[k2 * k1, -s1, -s2 * k1], [k2 * s1, k1, -s2 * s1], [s2, 0.0, k2]])
            positions.append(rot @ np.array([x - u, w[0], w[1]]))
        return signals, fired, positions


def recorded_run(seconds: float = 3.0) -> npt.NDArray[Any]:
    """A free 45 degree combined move under complete control: the states, whose sensor fields
    are the samples the estimators read.

    Parameters
    ----------
    seconds : float, default 3.0
        How long the run is (s): 0.2 s at rest, the 1.2 s move (:func:`antenna.control.move`),
        the rest held; more than 1.7 s, as the move's residual vibration is read from 0.3 s
        after its end.

    Returns
    -------
    numpy.ndarray
        Every tick's state, a structured array of :func:`antenna.logs.state_dtype`.
    """
    return control.move("combined", "complete", hold_s=seconds - 1.4).run.states


def bench(quick: bool = False) -> dict[str, Any]:
    """``bench estimation``: time the engine's estimation tick and the NumPy one, the observer
    and eq. (19) at the tip, and ``reproduce table5``; print the report.

    Parameters
    ----------
    quick : bool, default False
        A short run (5 repeats of the engine's ticks instead of 50, 500 NumPy ticks instead of
        2000, Table 5 with 2 trials instead of 10), for a smoke test.

    Returns
    -------
    dict of str to Any
        ``tick_ns_p50`` and ``tick_ns_p999`` (the engine's estimation tick, median and 99.9th
        percentile, ns), ``numpy_tick_ns_p50`` (ns), ``ratio`` (NumPy's median over the
        engine's), ``observer_tick_ns_p50`` and ``observer_tick_ns_p999`` (the beam
        observer's tick, ns), ``eq19_tip_ns_p50`` (eq. (19) at the tip, ns),
        ``table5_wall_s`` (s) and ``table5_trials``.
    """
    config = antenna.Config()
    length = config.to_dict()["beam"]["length_m"]
    run = recorded_run()
    inputs = (run["tick"], run["encoder_rad"], run["torque_nm"], run["force_n"])
    estimator = BeamPositionEstimator(config)
    repeats = 5 if quick else 50
    rust = np.concatenate([ContactDetector(config).time_ticks(estimator, *inputs) for _ in range(repeats)])
    baseline = NumpyEstimation(ContactDetector(config), estimator, length)
    baseline.start(run["encoder_rad"][0], run["torque_nm"][0])
    n = 500 if quick else 2000
    numpy_ns = np.empty(n)
    for k in range(1, n + 1):
        start = time.perf_counter_ns()
        baseline.step(run["encoder_rad"][k], run["torque_nm"][k])
        numpy_ns[k - 1] = time.perf_counter_ns() - start
    # The observer's tick (filter, tip and tip velocity) beside eq. (19)'s at the tip, in Rust.
    gamma = run["coupling_torque_nm"]
    observer_ns = np.concatenate(
        [BeamObserver(config).time_ticks(run["encoder_rad"], run["voltage_v"], gamma) for _ in range(repeats)]
    )
    eq19_ns = np.concatenate([estimator.time_ticks(run["encoder_rad"], gamma) for _ in range(repeats)])
    from antenna.reproduce import contact_tables

    start_s = time.perf_counter()
    contact_tables.table5(out=None, trials=2 if quick else 10)
    table5_wall = time.perf_counter() - start_s
    result: dict[str, Any] = {
        "tick_ns_p50": float(np.percentile(rust, 50)),
        "tick_ns_p999": float(np.percentile(rust, 99.9)),
        "numpy_tick_ns_p50": float(np.percentile(numpy_ns, 50)),
        "observer_tick_ns_p50": float(np.percentile(observer_ns, 50)),
        "observer_tick_ns_p999": float(np.percentile(observer_ns, 99.9)),
        "eq19_tip_ns_p50": float(np.percentile(eq19_ns, 50)),
        "table5_wall_s": table5_wall,
        "table5_trials": 2 if quick else 10,
    }
    result["ratio"] = result["numpy_tick_ns_p50"] / result["tick_ns_p50"]
    print("bench estimation: one tick of the position estimator (tip and l/2) and the four detectors")
    print(f"  engine:      p50 {result['tick_ns_p50']:8.0f} ns, p99.9 {result['tick_ns_p999']:8.0f} ns")
    print(f"  NumPy/SciPy: p50 {result['numpy_tick_ns_p50']:8.0f} ns")
    print(f"  ratio NumPy / engine: {result['ratio']:.0f}x")
    print(
        f"  the observer's tick: p50 {result['observer_tick_ns_p50']:8.0f} ns, p99.9"
        f" {result['observer_tick_ns_p999']:8.0f} ns (goal: at most 5000 ns median); eq. (19) at the tip:"
        f" p50 {result['eq19_tip_ns_p50']:.0f} ns,"
        f" ratio {result['observer_tick_ns_p50'] / result['eq19_tip_ns_p50']:.0f}x"
    )
    print(
        f"  reproduce table5 with {result['table5_trials']} trials: {table5_wall:.1f} s (goal: under 30 s on 2 cores)"
    )
    return result
