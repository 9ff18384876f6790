"""The beam position estimator (eqs. 14, 19, 20) from Python, against the twin."""

from __future__ import annotations

import numpy as np
import pytest

import antenna
from antenna import control


def test_mu_is_calibrated_on_the_twin_and_matches_the_static_closed_form() -> None:
    config = antenna.Config()
    beam = config.to_dict()["beam"]
    q = beam["density_kg_per_m"] * 9.81
    length = beam["length_m"]
    ei = beam["young_modulus_pa"] * beam["second_moment_m4"]
    est = antenna.BeamPositionEstimator(config)
    c = est.coefficient(length)
    # mu l = c(l) q l^2 / 2 - q l^4 / (8 EI). The calibration reads the sensor, whose torque
    # resolution of 1/4000 N m moves c(l) Gamma_2 by up to 0.36 mm, about 4 % of mu l.
    closed = (c * q * length**2 / 2 - q * length**4 / (8 * ei)) / length
    assert antenna.calibrate_gravity_coefficient(config) == pytest.approx(closed, rel=0.04)
    assert est.gravity_coefficient == antenna.calibrate_gravity_coefficient(config)


def test_the_tip_estimate_follows_the_twin_in_an_azimuthal_move_and_beats_the_lumped_one() -> None:
    config = antenna.Config().updated(
        {"sensors": {"force_torque": {"noise_enabled": False}}, "control": {"mode": "motor_only"}}
    )
    run = control.move("azimuthal", "motor_only", config).run
    torque = run["torque_nm"]
    gamma = np.column_stack([-torque[:, 2], torque[:, 1]])
    truth = run["tip_deflection_m"][:, 0]
    first = antenna.BeamPositionEstimator(config).estimate(0.98, run["encoder_rad"], gamma)
    lumped = antenna.BeamPositionEstimator(config, "lumped").estimate(0.98, run["encoder_rad"], gamma)
    e19 = np.abs(first["deflection_m"][:, 0] - truth)
    e20 = np.abs(lumped["deflection_m"][:, 0] - truth)
    assert np.abs(truth).max() > 0.02  # the beam really swings
    # Table 4's azimuthal tip errors of eq. (19): E_m 0.33 mm, E_max 1.3 mm (at most 1.5 times).
    assert e19.mean() < 1.5 * 0.33e-3 and e19.max() < 1.5 * 1.3e-3
    assert e20.mean() > 3 * e19.mean()


def test_non_finite_samples_give_no_estimate() -> None:
    est = antenna.BeamPositionEstimator(antenna.Config(), gravity_coefficient=0.008)
    out = est.estimate(0.98, [[0.0, 0.0], [np.nan, 0.0]], [[0.0, 0.02], [0.0, 0.02]])
    assert list(out["valid"]) == [True, False]
    assert np.all(np.isnan(out["position_m"][1]))
    with pytest.raises(antenna.InputError):
        antenna.BeamPositionEstimator(antenna.Config(), model="rigid")
    with pytest.raises(antenna.InputError):
        est.estimate(0.98, [[0.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]])
