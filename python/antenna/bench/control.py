"""``bench control``: the cost of one complete control tick (both axes: inner loops, outer
loops with the fractional-order operator, feedforward), in the Rust engine and in a per-sample
NumPy/SciPy implementation of the very same controller, measured in the same run.

The NumPy version is built from the engine's own coefficients (``Controller.coefficients()``)
and a test checks that it commands the same voltages, so the ratio compares implementations of
one computation, not two designs."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from scipy import signal

import antenna
from antenna._engine import Controller

MODES = {"motor_only": 0, "complete": 1, "integer": 2}


def _sos(gain: float, sections: list[list[float]]) -> tuple[np.ndarray, float]:
    """SciPy's (b0, b1, b2, 1, a1, a2) rows, with the gain folded into the first section."""
    rows = np.array([[b0, b1, b2, 1.0, a1, a2] for b0, b1, b2, a1, a2 in sections], dtype=np.float64)
    return rows, gain


class _Filter:
    """A cascade of biquads stepped one sample at a time with ``scipy.signal.sosfilt``."""

    def __init__(self, gain: float, sections: list[list[float]]) -> None:
        self.sos, self.gain = _sos(gain, sections)
        self.zi = np.zeros((len(sections), 2))

    def step(self, u: float) -> float:
        y, self.zi = signal.sosfilt(self.sos, np.array([self.gain * u]), zi=self.zi)
        return float(y[0])


class _Fir:
    def __init__(self, taps: list[float]) -> None:
        self.taps = np.asarray(taps, dtype=np.float64)
        self.history = np.zeros_like(self.taps)

    def step(self, u: float) -> float:
        self.history = np.roll(self.history, 1)
        self.history[0] = u
        return float(self.taps @ self.history)


class NumpyController:
    """Controller.step, written per sample with NumPy and SciPy (no fault or switch logic is
    exercised by the benchmark, but saturation and anti-windup are).

    Parameters
    ----------
    coefficients : dict
        Every coefficient and state of an engine's controller, as
        :meth:`antenna.Controller.coefficients` returns them (its mode among them); the
        controller starts from that state.
    """

    def __init__(self, coefficients: dict[str, Any]) -> None:
        c = coefficients
        self.mode = MODES[c["mode"]]
        self.gravity = c["gravity_torque_nm"]
        self.min_cos = c["min_attitude_cosine"]
        self.axes = []
        for a in c["axes"]:
            o = a["outer"]
            fractional: _Filter | _Fir = (
                _Fir(o["fractional_fir_taps"])
                if o["fractional_fir_taps"]
                else _Filter(o["fractional_gain"], o["fractional_sections"])
            )
            self.axes.append(
                {
                    "inner": dict(a["inner"]),
                    "w2": o["first_mode_rad_s"] ** 2,
                    "ffc": o["feedforward_torque_nm_s2_per_rad"],
                    "expected": _Filter(o["expected_acceleration_gain"], o["expected_acceleration_sections"]),
                    "fractional": fractional,
                    "integer": _Filter(o["integer_gain"], o["integer_sections"]),
                    "a": np.array(a["reference_model_a"], dtype=np.float64).reshape(2, 2),
                    "b": np.array(a["reference_model_b"], dtype=np.float64),
                    "x": np.array(a["reference_model_state"], dtype=np.float64),
                    "friction": a["friction_v"],
                    "scale": a["friction_velocity_scale_rad_s"],
                    "learn": a["friction_learning_per_tick"],
                    "max_friction": a["friction_max_v"],
                    "moving": a["friction_moving_rad_s"],
                }
            )

    def step(self, reference: np.ndarray, encoder: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """One control tick of both axes: the outer loops, the reference model, the friction
        compensation and the inner loops, with saturation and anti-windup.

        Parameters
        ----------
        reference : numpy.ndarray
            This tick's reference, shape (2, 3..5): per axis the tip angle phi* (rad), its rate
            (rad/s) and its acceleration (rad/s^2), and any higher derivatives (unused), one
            tick of :func:`antenna.joint_move`.
        encoder : numpy.ndarray
            The motor angles (azimuth, attitude; rad), shape (2,).
        torque : numpy.ndarray
            The coupling torques Gamma_1, Gamma_2 (N m), shape (2,).

        Returns
        -------
        numpy.ndarray
            The motor voltages commanded (V), shape (2,), within the saturation.
        """
        c2 = max(np.cos(encoder[1]), self.min_cos)
        load = np.array([c2 * torque[0], torque[1]])
        loop_torque = np.array([torque[0] / c2, torque[1] - self.gravity * np.cos(encoder[1])])
        volts = np.zeros(2)
        for i, ax in enumerate(self.axes):
            pos, vel, acc = reference[i, 0], reference[i, 1], reference[i, 2]
            feedforward = pos + acc / ax["w2"]
            error = loop_torque[i] - ax["ffc"] * ax["expected"].step(acc)
            fractional = ax["fractional"].step(error)
            integer = ax["integer"].step(error)
            theta_ref = (pos, feedforward - fractional, feedforward - integer)[self.mode]
            ax["x"] = ax["a"] @ ax["x"] + ax["b"] * theta_ref
            model_velocity = ax["x"][1]
            n = ax["inner"]
            angle = encoder[i]
            # Friction learning during moves (uses the previous tick's error, as the engine).
            if abs(vel) >= ax["moving"] and abs(model_velocity) >= ax["moving"] and ax["max_friction"] > 0.0:
                excess = (
                    n["k1"] * n["integral"]
                    - n["c2_dc"] * angle
                    - n["ramp_coefficient"] * model_velocity
                    + n["error_dc"] * n["last_error"]
                )
                direction = np.sign(model_velocity)
                before = ax["friction"]
                ax["friction"] = float(np.clip(before + ax["learn"] * direction * excess, 0.0, ax["max_friction"]))
                n["integral"] -= direction * (ax["friction"] - before) / n["k1"]
            friction = ax["friction"] * np.tanh(model_velocity / ax["scale"])
            e = theta_ref - angle
            n["last_error"] = e
            n["integral"] += e
            n["filter"] = n["eta"] * n["filter"] + n["k2"] * e - n["l2"] * angle
            rest = n["k0"] * e + n["filter"] - n["l0"] * angle + n["volts_per_coupling_nm"] * load[i] + friction
            v = rest + n["k1"] * n["integral"]
            if abs(v) > n["saturation_v"] and e * n["k1"] * v > 0.0:
                n["integral"] -= e
                v = rest + n["k1"] * n["integral"]
            volts[i] = np.clip(v, -n["saturation_v"], n["saturation_v"])
        return volts


def inputs(seconds: float = 4.0, config: antenna.Config | None = None) -> tuple[np.ndarray, ...]:
    """What the controller reads in a real run: the twin, under complete control, makes a
    45 degree move of both axes and holds; returns the reference, the encoder angles and the
    coupling torques the controller saw at each tick, and the voltages it commanded.

    Parameters
    ----------
    seconds : float, default 4.0
        How long the run is (s); the move starts at 0.1 s and takes 1.2 s.
    config : antenna.Config, optional
        The antenna (the paper's when None); its control mode is the configuration's own
        (complete by default).

    Returns
    -------
    reference : numpy.ndarray
        The tip's reference, shape (ticks, 2, 5), as :func:`antenna.joint_move` makes it (rad,
        rad/s, rad/s^2, ...).
    encoder_rad : numpy.ndarray
        The motor angles the engine read (rad), shape (ticks, 2).
    coupling_torque_nm : numpy.ndarray
        The coupling torques it read (N m), shape (ticks, 2).
    voltage_v : numpy.ndarray
        The voltages it commanded (V), shape (ticks, 2).
    """
    config = config or antenna.Config()
    twin = antenna.Twin(config)
    ticks = int(round(seconds / twin.tick_s))
    reference = antenna.joint_move([0.0, 0.0], [0.785, 0.785], 1.2, ticks, 0.1, twin.tick_s)
    # Each tick's state holds what the engine read (encoders, coupling torques) and commanded.
    states = twin.run(reference=reference).states
    return reference, states["encoder_rad"], states["coupling_torque_nm"], states["voltage_v"]


def time_numpy(config: antenna.Config, reference: np.ndarray, encoder: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """Time each tick of :class:`NumpyController` over recorded inputs, in Python.

    The controller is built from a new engine controller's coefficients, then stepped once per
    tick, each step timed with ``time.perf_counter_ns``.

    Parameters
    ----------
    config : antenna.Config
        The antenna whose controller is run.
    reference : numpy.ndarray
        The tip's reference, shape (ticks, 2, 3..5), as :func:`inputs` returns it.
    encoder : numpy.ndarray
        The motor angles (rad), shape (ticks, 2).
    torque : numpy.ndarray
        The coupling torques (N m), shape (ticks, 2).

    Returns
    -------
    numpy.ndarray
        The nanoseconds each tick took, shape (ticks,).
    """
    controller = NumpyController(Controller(config).coefficients())
    out = np.empty(len(reference))
    for k in range(len(reference)):
        start = time.perf_counter_ns()
        controller.step(reference[k], encoder[k], torque[k])
        out[k] = time.perf_counter_ns() - start
    return out


def bench(quick: bool = False) -> dict[str, Any]:
    """``bench control``: time the engine's control tick and the NumPy one; print the report.

    The engine runs the 4 s of :func:`inputs` (Oustaloup and Gruenwald-Letnikov fractional
    operators), the NumPy version the first ticks of them; and the fractional operator alone
    is timed and its error reported, per discretisation method.

    Parameters
    ----------
    quick : bool, default False
        A short run (5 repeats of the engine's ticks instead of 50, 1000 NumPy ticks instead of
        4000, 20 000 operator samples instead of 200 000), for a smoke test.

    Returns
    -------
    dict of str to Any
        ``tick_ns_p50`` and ``tick_ns_p999`` (the engine's tick, median and 99.9th percentile,
        ns), ``numpy_tick_ns_p50`` and ``grunwald_letnikov_tick_ns_p50`` (ns), ``ratio``
        (NumPy's median over the engine's) and ``fractional_operator``: per method
        (``oustaloup``, ``grunwald_letnikov``) ``ns_per_sample``,
        ``multiply_adds_per_sample``, ``max_magnitude_db`` and ``max_phase_deg``.
    """
    config = antenna.Config()
    reference, encoder, torque, _ = inputs(4.0, config)
    repeats = 5 if quick else 50
    rust = np.concatenate([Controller(config).time_ticks(reference, encoder, torque)[0] for _ in range(repeats)])
    numpy_ticks = 1_000 if quick else 4_000
    numpy_ns = time_numpy(config, reference[:numpy_ticks], encoder[:numpy_ticks], torque[:numpy_ticks])
    gl_config = config.updated({"control": {"fractional_method": "grunwald_letnikov"}})
    gl = np.concatenate([Controller(gl_config).time_ticks(reference, encoder, torque)[0] for _ in range(repeats)])
    result: dict[str, Any] = {
        "tick_ns_p50": float(np.percentile(rust, 50)),
        "tick_ns_p999": float(np.percentile(rust, 99.9)),
        "numpy_tick_ns_p50": float(np.percentile(numpy_ns, 50)),
        "grunwald_letnikov_tick_ns_p50": float(np.percentile(gl, 50)),
    }
    result["ratio"] = result["numpy_tick_ns_p50"] / result["tick_ns_p50"]
    operator: dict[str, Any] = {}
    for method in ("oustaloup", "grunwald_letnikov"):
        d = antenna.fractional_discretisation(method, time_samples=20_000 if quick else 200_000)
        operator[method] = {
            k: d[k] for k in ("ns_per_sample", "multiply_adds_per_sample", "max_magnitude_db", "max_phase_deg")
        }
    result["fractional_operator"] = operator
    print("bench control: one complete control tick, both axes (inner + outer loops, feedforward),")
    print("on the inputs of a recorded 45 degree move of both axes under complete control")
    p50, p999 = result["tick_ns_p50"], result["tick_ns_p999"]
    print(f"  engine (Oustaloup R(s)):          p50 {p50:8.0f} ns, p99.9 {p999:8.0f} ns")
    print(f"  engine (Gruenwald-Letnikov R(s)): p50 {result['grunwald_letnikov_tick_ns_p50']:8.0f} ns")
    print(f"  NumPy/SciPy per sample:           p50 {result['numpy_tick_ns_p50']:8.0f} ns")
    print(f"  ratio NumPy / engine: {result['ratio']:.0f}x (goal: under 2000 ns and at least 100x)")
    print("  the fractional operator R(s) alone, per sample (error against the exact one, 0.1-300 rad/s):")
    for method, d in operator.items():
        print(
            f"    {method:>18}: {d['ns_per_sample']:6.1f} ns, {d['multiply_adds_per_sample']:5d} multiply-adds, "
            f"{d['max_magnitude_db']:.3f} dB, {d['max_phase_deg']:.2f} deg"
        )
    return result
