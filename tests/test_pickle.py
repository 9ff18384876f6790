"""Pickling the engine's values (issue 22): a configuration, a twin, a controller and the
estimators pickle to equal values that go on bit for bit as the originals, so that a sweep can
hand them to other processes (multiprocessing, Ray); a damaged state is refused, not misread."""

from __future__ import annotations

import copy
import multiprocessing
import pickle
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
import pytest

import antenna
from antenna import _engine, contact


def _same(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert sorted(a) == sorted(b)
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        # Bit for bit: equal values and equal NaNs (a float compared by its bytes).
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), k


def test_configurations_pickle_to_equal_configurations() -> None:
    lab = antenna.Config.paper_lab()
    touched = lab.updated({"beam": {"young_modulus_pa": 1.234567890123e11}, "objects": [contact.cylinder(60.0, 0.61)]})
    for config in (antenna.Config(), lab, touched):
        back = pickle.loads(pickle.dumps(config))
        assert back == config and back.to_toml() == config.to_toml()
    assert touched != lab and copy.deepcopy(touched) == touched


def _pushing_twin(plant: str) -> tuple[antenna.Twin, np.ndarray]:
    """A laboratory twin (noise, band noise, friction along the rod, sensor delay) whose beam
    sweeps into a cylinder and presses on it, with the prescribed azimuth of 1.5 s."""
    config = antenna.Config.paper_lab().updated(
        {"simulation": {"plant": plant}, "objects": [contact.cylinder(70.0, 0.6, azimuth_rad=0.25)]}
    )
    t = np.arange(1500) * config.tick_s
    theta = np.stack([0.4 * np.clip(t / 1.0, 0.0, 1.0) ** 2, np.zeros_like(t)], axis=1)
    return antenna.Twin(config), theta


# Where the tests pickle: the beam pressing on the cylinder since tick 800 or so.
SPLIT = 1100


@pytest.mark.parametrize("plant", ["modal", "finite_element"])
def test_a_twin_pickled_in_contact_goes_on_bit_for_bit_as_the_original(plant: str) -> None:
    twin, theta = _pushing_twin(plant)
    first = twin.run_prescribed(theta[:SPLIT])
    # Pickled while the beam presses on the object, its contact (and the friction's stuck
    # stretch) held: the twin's whole state, not its configuration only.
    assert first["contact_active"][-1]
    copied = pickle.loads(pickle.dumps(twin))
    assert copied.tick == twin.tick == SPLIT and copied.config == twin.config
    _same(twin.run_prescribed(theta[SPLIT:]), copied.run_prescribed(theta[SPLIT:]))
    # A fresh twin run to the same tick is the same twin too (the pickle is the state).
    fresh, _ = _pushing_twin(plant)
    fresh.run_prescribed(theta[:SPLIT])
    again = pickle.loads(pickle.dumps(fresh))
    _same(fresh.run_prescribed(theta[SPLIT:]), again.run_prescribed(theta[SPLIT:]))


def _controller_steps(controller: antenna.Controller, ticks: range) -> list[dict[str, Any]]:
    out = []
    for k in ticks:
        reference = np.array([[0.3 * np.sin(0.01 * k), 0.003 * np.cos(0.01 * k), 0.0]] * 2)
        encoder = np.array([0.29 * np.sin(0.01 * k), 0.001 * k % 0.01])
        torque = np.array([0.01 * np.sin(0.2 * k), -0.004])
        out.append(dict(controller.step(reference, encoder, torque)))
    return out


def test_a_pickled_controller_steps_as_the_original() -> None:
    controller = antenna.Controller(antenna.Config.paper_lab())
    controller.start_at(np.zeros(2))
    _controller_steps(controller, range(300))
    copied = pickle.loads(pickle.dumps(controller))
    assert (copied.mode, copied.fault, copied.tick_s) == (controller.mode, controller.fault, controller.tick_s)
    later = range(300, 600)
    for a, b in zip(_controller_steps(controller, later), _controller_steps(copied, later), strict=True):
        _same(a, b)


def test_pickled_detectors_observers_and_estimators_go_on_as_the_originals() -> None:
    twin, theta = _pushing_twin("modal")
    rec = twin.run_prescribed(theta)
    tick, enc = rec["tick"].astype(np.int64), rec["encoder_rad"]
    torque, force = rec["torque_nm"], rec["force_n"]
    detector = antenna.ContactDetector(twin.config)
    detector.run(tick[:SPLIT], enc[:SPLIT], torque[:SPLIT], force[:SPLIT])
    copied = pickle.loads(pickle.dumps(detector))
    assert copied.thresholds == detector.thresholds
    rest = (tick[SPLIT:], enc[SPLIT:], torque[SPLIT:], force[SPLIT:])
    _same(detector.run(*rest, start=False), copied.run(*rest, start=False))
    attitude = np.zeros(len(tick))
    last = (torque[-5:], force[-5:], attitude[-5:])
    _same(dict(copied.contact_point(*last)), dict(detector.contact_point(*last)))

    observer = antenna.BeamObserver(twin.config)
    volts = np.zeros((len(tick), 2))
    coupling = rec["coupling_torque_nm"]
    observer.run(enc[:SPLIT], volts[:SPLIT], coupling[:SPLIT], [0.5])
    copied_observer = pickle.loads(pickle.dumps(observer))
    _same(
        observer.run(enc[SPLIT:], volts[SPLIT:], coupling[SPLIT:], [0.5]),
        copied_observer.run(enc[SPLIT:], volts[SPLIT:], coupling[SPLIT:], [0.5]),
    )

    estimator = antenna.BeamPositionEstimator(twin.config, gravity_coefficient=0.1)
    copied_estimator = pickle.loads(pickle.dumps(estimator))
    assert copied_estimator.gravity_coefficient == estimator.gravity_coefficient
    inputs = (0.6, enc, coupling)
    _same(dict(estimator.estimate(*inputs)), dict(copied_estimator.estimate(*inputs)))


def _run_on(twin: antenna.Twin, theta: np.ndarray) -> dict[str, Any]:
    return dict(twin.run_prescribed(theta))


def test_a_twin_handed_to_another_process_runs_there_as_here() -> None:
    twin, theta = _pushing_twin("modal")
    twin.run_prescribed(theta[:SPLIT])
    # spawn: a new interpreter that receives the twin as bytes only.
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        there = pool.submit(_run_on, twin, theta[SPLIT:]).result(timeout=120)
    _same(_run_on(twin, theta[SPLIT:]), there)


def test_a_damaged_or_foreign_state_is_refused_with_the_reason() -> None:
    restore, (kind, state) = antenna.Twin().__reduce__()
    assert restore is _engine._restore and kind == "Twin"
    assert isinstance(restore(kind, state), antenna.Twin)
    flipped = bytearray(state)
    flipped[-3] ^= 0x10
    with pytest.raises(antenna.InputError, match="damaged"):
        restore(kind, bytes(flipped))
    for cut in (5, 12, len(state) - 1):
        with pytest.raises(antenna.InputError, match="Twin"):
            restore(kind, state[:cut])
    with pytest.raises(antenna.InputError, match="Controller's"):
        restore("Twin", antenna.Controller().__reduce__()[1][1])
    with pytest.raises(antenna.InputError, match="not an antenna"):
        restore("Twin", b"\x80\x04junk")
    version = _engine.__version__.encode()
    other = state.replace(bytes([len(version)]) + version, b"\x059.9.9", 1)
    with pytest.raises(antenna.InputError, match="9.9.9"):
        restore(kind, other)
    with pytest.raises(antenna.InputError, match="no engine value"):
        restore("Spaceship", state)
