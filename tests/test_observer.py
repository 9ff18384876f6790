"""The dynamic observer of the beam (antenna_core::estimation::observer) against eq. (19) and the
twin, on the laboratory profile with its sensor noise."""

from __future__ import annotations

import numpy as np
import pytest

import antenna
from antenna.reproduce import observer


@pytest.fixture(scope="module")
def combined() -> dict[int, dict[str, object]]:
    lab = antenna.Config.paper_lab()
    return {
        seed: observer.summary(
            observer.tip_errors(lab.updated({"sensors": {"force_torque": {"seed": seed}}}), "combined")
        )
        for seed in (0, 1, 2)
    }


def test_the_observer_halves_eq19s_worst_tip_error_in_the_combined_move(combined: dict[int, dict]) -> None:
    # Done when: E_max at most half of eq. (19)'s, E_m at most 0.5 mm (the paper's eq. 19:
    # 1.8 and 4 mm on its noise-free model), on the laboratory profile with noise on.
    for seed, s in combined.items():
        assert s["observer"]["E_max_mm"] <= 0.5 * s["eq19"]["E_max_mm"], (seed, s)
        assert s["observer"]["E_m_mm"] <= 0.5, (seed, s)


def test_the_observer_follows_the_tip_velocity_within_two_percent_of_its_peak(combined: dict[int, dict]) -> None:
    for seed, s in combined.items():
        assert s["velocity_error_mean_mm_s"] < 0.02 * s["peak_speed_mm_s"], (seed, s)


def test_the_observer_from_python_is_the_engines_bit_for_bit() -> None:
    # The engine ran the observer live; run offline over the states it published, the binding
    # must give the same tip.
    lab = antenna.Config.paper_lab()
    twin = antenna.Twin(lab.updated({"control": {"mode": "motor_only"}}))
    ticks = 2500
    reference = antenna.joint_move([0.0, 0.0], [0.6, 0.4], 1.2, ticks, 0.3, twin.tick_s)
    states = twin.run(reference=reference).states
    out = antenna.BeamObserver(lab).run(
        states["encoder_rad"], states["voltage_v"], states["coupling_torque_nm"], points=[0.98]
    )
    np.testing.assert_array_equal(out["position_m"][:, 0, :], states["observed_tip_position_m"])
    np.testing.assert_array_equal(out["velocity_m_s"][:, 0, :], states["observed_tip_velocity_m_s"])


def test_bad_observer_inputs_are_input_errors() -> None:
    o = antenna.BeamObserver(antenna.Config())
    with pytest.raises(antenna.InputError, match="shape"):
        o.run(np.zeros((5, 2)), np.zeros((4, 2)), np.zeros((5, 2)), points=[0.5])
    with pytest.raises(antenna.InputError, match="finite"):
        o.run(np.zeros((5, 2)), np.zeros((5, 2)), np.zeros((5, 2)), points=[float("nan")])
    with pytest.raises(antenna.ConfigError):
        antenna.BeamObserver(antenna.Config().updated({"sensors": {"encoder": {"resolution_rad": 0.0}}}))
    # A sample that is not finite is NaN in the result and the next ones go on.
    torque = np.zeros((5, 2))
    torque[2, 0] = np.nan
    out = o.run(np.zeros((5, 2)), np.zeros((5, 2)), torque, points=[0.98])
    assert np.isnan(out["position_m"][2]).all() and np.isfinite(out["position_m"][3]).all()
