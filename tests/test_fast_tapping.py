"""Fast touch taps (the exploration task's ``tapping = "touch"``) of the slotted cylinder of
Fig. 10b on the laboratory profile: the observer detects the contact and reads the point, the
antenna retracts at once."""

from __future__ import annotations

import numpy as np
import pytest

import antenna
from antenna import contact, exploration
from antenna.bench import exploration as bench


@pytest.mark.parametrize("step", ["10mm", "20mm"])
def test_touch_taps_find_the_slot_every_time_at_more_than_a_tap_a_second(step: str) -> None:
    # Done when: complete control, at least 1 tap per simulated second, |z - z^e| at most 1 mm,
    # the slot found 10/10.
    s = bench.fast_summary(bench.fast_trials("complete", 10, step))
    assert s["taps_per_sim_s"] >= 1.0, s
    assert s["abs_err_mean_mm"] is not None and s["abs_err_mean_mm"] <= 1.0, s
    assert s["slot_found_trials"] == 10 and not s["stop_reasons"], s


def test_under_motor_control_only_the_fast_taps_stop_safely_at_the_deflection_limit() -> None:
    # Without the outer loop a move this fast rings the beam past the linear range: the task
    # stops and backs away (the paper's motor-only explorations failed too).
    s = bench.fast_summary(bench.fast_trials("motor_only", 3))
    assert s["slot_found_trials"] == 0 and s["stop_reasons"] == ["deflection_limit"], s


def test_the_touch_threshold_is_the_papers_rule_over_free_fast_approaches() -> None:
    # The task's TOUCH_CHI_SQUARE is 7.3^2: the largest normalised innovation over the fast
    # taps' free approaches (no object, calibration seeds) plus 50 %, as section 5.2 sets the
    # detectors' thresholds. Re-measured here; the constant must stay within 10 % of it.
    config = exploration.exploration_config("lab", "fast")
    largest = 0.0
    for seed in contact.CALIBRATION_SEEDS[:3]:
        c = exploration.config_for("10mm", "complete", seed, config, "fast")
        run = antenna.Twin(c).run(60, explore=True)
        assert not run.taps and len(run.report["missed"]) == 10  # no touch without an object
        states = run.states
        out = antenna.BeamObserver(c).run(
            states["encoder_rad"], states["voltage_v"], states["coupling_torque_nm"], [0.98]
        )
        approach = states["task_phase"] == run.report["phase_names"].index("approach") + 1
        chi = out["innovation_chi_square"][approach]
        assert 1.8 < chi.mean() < 2.2  # two degrees of freedom: the filter is consistent
        largest = max(largest, float(chi.max()))
    rule = 1.5 * np.sqrt(largest)
    assert abs(7.3 - rule) <= 0.1 * rule, rule
