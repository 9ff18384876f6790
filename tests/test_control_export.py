"""The engine's controllers handed to scipy.signal and python-control are the engine's own."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

import antenna
from antenna.control import SecondOrderSections, TransferFunction, inner_loop, outer_loop


def _torque_errors(ticks: int) -> np.ndarray:
    # A torque error the loop could see: a decaying 16 rad/s ring plus broadband noise (N m).
    rng = np.random.default_rng(7)
    t = np.arange(ticks) * 1e-3
    return 0.02 * np.exp(-t) * np.sin(16.4 * t) + 1e-3 * rng.standard_normal(ticks)


def _engine_corrections(config: antenna.Config, errors: np.ndarray) -> np.ndarray:
    """-R(z) applied by the engine: the azimuth's motor reference with a zero reference (no
    feedforward), the encoders at rest and the coupling torque as the error (no gravity about
    the azimuth)."""
    controller = antenna.Controller(config)
    controller.start_at([0.0, 0.0])
    out = np.empty(len(errors))
    for k, e in enumerate(errors):
        step = controller.step(np.zeros((2, 3)), [0.0, 0.0], [e, 0.0])
        assert step["fault"] is None
        out[k] = -step["motor_reference_rad"][0]
    return out


@pytest.mark.parametrize(
    ("mode", "method", "kind"),
    [
        ("complete", "oustaloup", "fractional"),
        ("complete", "grunwald_letnikov", "fractional"),
        ("integer", "oustaloup", "integer"),
    ],
)
def test_the_exported_outer_loop_filters_a_torque_error_as_the_engine_does(mode: str, method: str, kind: str) -> None:
    config = antenna.Config().updated({"control": {"mode": mode, "fractional_method": method}})
    # Fewer ticks than the controller's saturation limit (0.25 s): the encoders at rest do not
    # follow the reference, so the inner loop saturates and would latch a fault after that.
    errors = _torque_errors(240)
    exported = outer_loop(antenna.Controller(config), 0, kind)
    if isinstance(exported, SecondOrderSections):
        ours = exported.filter(errors)
    else:
        ours = signal.lfilter(exported.num, [1.0], errors)  # FIR: taps newest first
    engine = _engine_corrections(config, errors)
    np.testing.assert_allclose(ours, engine, rtol=1e-9, atol=1e-12 * np.abs(engine).max())


def test_the_inner_loop_closed_on_scipys_zero_order_hold_motor_has_every_pole_at_the_design() -> None:
    controller = antenna.Controller()
    for axis in (0, 1):
        loop = inner_loop(controller, axis)
        dt = loop.c1.dt
        assert dt is not None
        num, den, _ = signal.cont2discrete((loop.plant.num, loop.plant.den), dt, method="zoh")
        plant_num, plant_den = np.trim_zeros(np.ravel(num), "f"), np.ravel(den)
        n1, d1 = np.array(loop.c1.num), np.array(loop.c1.den)
        n2, d2 = np.array(loop.c2.num), np.array(loop.c2.den)
        # u = C1 (r - y) - C2 y closes into plant_den d1 d2 + plant_num (n1 d2 + n2 d1).
        characteristic = np.polyadd(
            np.polymul(plant_den, np.polymul(d1, d2)),
            np.polymul(plant_num, np.polyadd(np.polymul(n1, d2), np.polymul(n2, d1))),
        )
        zp = np.exp(-loop.pole_rad_s * dt)
        eta = -d2[1] / d2[0]
        # C1 and C2 share the pole eta, which the common denominator counts twice.
        expected = np.polymul(np.poly([zp] * 4), [1.0, -eta])
        np.testing.assert_allclose(characteristic / characteristic[0], expected, atol=1e-9)


def test_scipy_and_python_control_answer_with_the_exported_frequency_response() -> None:
    control = pytest.importorskip("control")
    controller = antenna.Controller()
    omega = np.logspace(-1, np.log10(3000.0), 60)
    for system in (outer_loop(controller, 1), outer_loop(controller, 1, "integer"), inner_loop(controller, 0).c1):
        ours = system.frequency_response(omega)
        _, scipy_response = signal.dfreqresp(system.to_scipy(), w=omega * controller.tick_s)
        np.testing.assert_allclose(scipy_response, ours, rtol=1e-7)
        python_control = control.frequency_response(system.to_control(), omega).complex
        np.testing.assert_allclose(np.ravel(python_control), ours, rtol=1e-6)
    plant = inner_loop(controller, 0).plant
    _, continuous = signal.freqresp(plant.to_scipy(), w=omega)
    np.testing.assert_allclose(continuous, plant.frequency_response(omega), rtol=1e-12)


def test_an_exported_system_prints_its_coefficients_and_what_it_is() -> None:
    text = repr(inner_loop(antenna.Controller(), 0).c2)
    assert text.startswith("TransferFunction(C2 of motor 0: num=[") and "dt=0.001 s" in text
    sections = outer_loop(antenna.Controller(), 0)
    assert repr(sections).startswith("SecondOrderSections(R(z) of axis 0 (fractional): gain=")
    assert isinstance(sections, SecondOrderSections)
    assert f"{len(sections.sections)} sections; z, dt=0.001 s" in repr(sections)
    with pytest.raises(antenna.InputError, match="kind"):
        outer_loop(antenna.Controller(), 0, "derivative")
    assert TransferFunction((1.0,), (1.0, 1.0)).frequency_response([0.0])[0] == 1.0
