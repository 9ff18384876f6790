"""The control system from Python: designs, discretisations, the closed loop with the twin,
and the paper's control results (Table 3, Figs. 6 and 7)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import antenna
from antenna import control
from antenna.bench.control import NumpyController, inputs

EQ8 = {"gain": 2.16, "zero_time_constant_s": 0.0, "pole_time_constant_s": 0.14, "order": 0.55}


def test_table3_comes_from_table2_and_the_pole() -> None:
    from antenna.reproduce.table3 import PAPER

    config = antenna.Config()
    for axis, motor in enumerate(("theta1", "theta2")):
        ours = antenna.inner_loop_gains(config, axis)
        for key, value in PAPER[motor].items():
            assert ours[key] == pytest.approx(value, rel=5e-3), (motor, key)
    # A faster pole: the closed form h = 4 p - v/J.
    fast = antenna.inner_loop_gains(config.updated({"control": {"inner_pole_rad_s": 80.0}}), 0)
    assert fast["h"] == pytest.approx(4 * 80.0 - fast["plant_pole"])
    with pytest.raises(antenna.InputError):
        antenna.inner_loop_gains(config, 2)


def test_the_discretisations_are_the_bilinear_and_hold_formulas() -> None:
    num, den = antenna.tustin([1.0], [0.14, 1.0], 1e-3)
    assert num == pytest.approx([1e-3 / 0.281, 1e-3 / 0.281])
    assert den == pytest.approx([1.0, (1e-3 - 0.28) / 0.281])
    num, den = antenna.zoh([60.0], [1.0, 60.0], 1e-3)
    p = np.exp(-60e-3)
    assert den == pytest.approx([1.0, -p]) and num[-1] == pytest.approx(1.0 - p)
    with pytest.raises(antenna.InputError):
        antenna.tustin([1.0, 0.0, 0.0], [1.0, 1.0], 1e-3)


def test_the_outer_loop_on_eq2_shows_the_margins_of_paper_notes() -> None:
    r = antenna.outer_loop_analysis(EQ8)
    w = [c["omega_rad_s"] for c in r["crossovers"]]
    assert w == pytest.approx([13.35, 20.8, 101.7, 106.4], rel=5e-3)
    assert r["crossovers"][0]["phase_margin_deg"] == pytest.approx(61.6, abs=0.1)
    assert r["crossovers"][3]["phase_margin_deg"] == pytest.approx(21.2, abs=0.1)
    assert r["min_return_difference"] == pytest.approx(0.345, abs=0.002)
    assert r["spillover_free"] and r["max_gain_above_spillover"] < 0.551
    assert r["spillover_frequency_rad_s"] == pytest.approx(211.4, abs=0.1)
    assert r["stable"] and r["encirclements"] == 0
    # The Nyquist data agree with the analysis: |L| = 1 at the first crossover.
    l1 = antenna.open_loop_response([w[0]], EQ8)[0]
    assert abs(l1) == pytest.approx(1.0, abs=1e-6)
    assert 180.0 - abs(np.degrees(np.angle(l1))) == pytest.approx(r["crossovers"][0]["phase_margin_deg"])


def test_the_design_tool_finds_eq8_and_its_integer_equivalent() -> None:
    first = antenna.outer_loop_analysis(EQ8)["crossovers"][0]
    again = antenna.design_eq7(0.55, first["phase_margin_deg"], first["omega_rad_s"])
    assert again["gain"] == pytest.approx(2.16, rel=1e-6)
    assert again["pole_time_constant_s"] == pytest.approx(0.14, rel=1e-6)
    assert again["eta"] == pytest.approx(0.14 * first["omega_rad_s"], rel=1e-6)
    integer = antenna.integer_equivalent(EQ8)
    assert integer["order"] == 1.0
    ri = antenna.outer_loop_analysis(integer)
    assert ri["crossovers"][0]["omega_rad_s"] == pytest.approx(first["omega_rad_s"], rel=1e-6)
    assert ri["crossovers"][0]["phase_margin_deg"] == pytest.approx(first["phase_margin_deg"], abs=1e-6)
    fractional_modes = antenna.outer_loop_analysis(EQ8)["closed_loop_modes"]
    assert fractional_modes[1]["damping_ratio"] > ri["closed_loop_modes"][1]["damping_ratio"]
    with pytest.raises(antenna.InputError, match="can only lag"):
        antenna.design_eq7(0.05, 10.0, 13.35)


@pytest.mark.parametrize("method", ["oustaloup", "grunwald_letnikov"])
def test_each_discretisation_of_eq8_is_within_0p2_db_and_2_degrees(method: str) -> None:
    d = antenna.fractional_discretisation(method, EQ8, band_low_rad_s=0.1, band_high_rad_s=300.0)
    assert d["max_magnitude_db"] < 0.2 and d["max_phase_deg"] < 2.0, d
    w = np.array([1.0, 30.0, 250.0])
    d = antenna.fractional_discretisation(method, EQ8, omegas=w)
    ratio = d["discrete"] / d["exact"]
    assert np.all(np.abs(20 * np.log10(np.abs(ratio))) < 0.2)


def test_the_classic_gruenwald_letnikov_states_its_band() -> None:
    # The backward difference lags by alpha omega Ts / 2: beyond 2 degrees above ~130 rad/s.
    d = antenna.fractional_discretisation("grunwald_letnikov_backward", EQ8, band_high_rad_s=300.0)
    assert d["max_phase_deg"] > 2.0
    d = antenna.fractional_discretisation("grunwald_letnikov_backward", EQ8, band_high_rad_s=100.0)
    assert d["max_phase_deg"] < 2.0 and d["max_magnitude_db"] < 0.2


def test_a_controller_faults_on_nan_and_commands_zero_volts() -> None:
    c = antenna.Controller()
    ok = c.step(np.zeros((2, 3)), [0.0, 0.0], [0.0, 0.02])
    assert ok["fault"] is None
    bad = c.step(np.zeros((2, 3)), [0.0, np.nan], [0.0, 0.02])
    assert bad["fault"] == "non_finite_input" and np.all(bad["voltage_v"] == 0.0)
    assert c.fault == "non_finite_input"
    c.start_at([0.0, 0.0])
    assert c.fault is None
    c.start_at([np.nan, 0.0])  # a bad start is a fault too, not a NaN voltage later
    out = c.step(np.zeros((2, 3)), [0.0, 0.0], [0.0, 0.02])
    assert out["fault"] == "non_finite_input" and np.all(out["voltage_v"] == 0.0)
    c.start_at([0.0, 0.0])
    with pytest.raises(antenna.InputError):
        c.mode = "fast"
    with pytest.raises(antenna.InputError):
        c.step(np.zeros((3, 3)), [0.0, 0.0], [0.0, 0.0])


def test_bad_closed_loop_requests_are_refused() -> None:
    twin = antenna.Twin()
    with pytest.raises(antenna.InputError, match="shape"):
        twin.run(reference=np.zeros((10, 3, 3)))
    with pytest.raises(antenna.InputError, match="mode"):
        twin.run(reference=np.zeros((10, 2, 3)), mode_switches=[(3, "turbo")])
    with pytest.raises(antenna.InputError):
        twin.apply_impulse(0, 5.0, 1e-3)
    with pytest.raises(antenna.InputError, match="beyond the reference"):
        twin.run(reference=np.zeros((10, 2, 3)), mode_switches=[(10, "integer")])
    with pytest.raises(antenna.InputError, match="two mode switches"):
        twin.run(reference=np.zeros((10, 2, 3)), mode_switches=[(3, "integer"), (3, "complete")])
    with pytest.raises(antenna.InputError, match="not both"):
        twin.run(reference=np.zeros((10, 2, 3)), explore=True)
    with pytest.raises(antenna.InputError, match="needs `seconds`"):
        twin.run()
    assert twin.tick == 0  # nothing ran


def test_modes_switch_at_run_time_without_a_bump() -> None:
    config = antenna.Config().updated({"control": {"mode": "motor_only"}})
    twin = antenna.Twin(config)
    reference = antenna.joint_move([0.0, 0.0], [np.pi / 4, 0.0], 1.2, 2500, 0.2, config.tick_s)
    run = twin.run(reference=reference, mode_switches=[(800, "complete"), (1600, "integer")])
    states = run.states
    mode = states["control_mode"]
    assert mode[799] == 0 and mode[800] == 1 and mode[1600] == 2
    # Each switch is the command its tick's state carries (a replay applies it again).
    assert states["command_kind"][[800, 1600]].tolist() == [1, 1]
    assert states["command_mode"][[800, 1600]].tolist() == [1, 2]
    assert np.count_nonzero(states["command_kind"]) == 2
    theta_ref = states["motor_reference_rad"][:, 0]
    steps = np.abs(np.diff(theta_ref))
    assert steps[799:805].max() < 2 * steps[700:799].max() + 2e-4
    assert np.all(np.abs(states["voltage_v"]) < 1.2)


def test_fig7_complete_control_damps_the_first_mode_and_the_fractional_one_the_second() -> None:
    damping = {mode: control.free_decay_damping(mode) for mode in control.MODES}
    assert damping["complete"]["zeta1"] >= 0.1
    # Motor control only leaves the beam's own damping (eq. 2: 0.0091 and 0.0038).
    assert damping["motor_only"]["zeta1"] == pytest.approx(0.0091, abs=0.002)
    assert damping["motor_only"]["zeta2"] == pytest.approx(0.0038, abs=0.001)
    assert damping["complete"]["zeta2"] > damping["integer"]["zeta2"]
    assert damping["complete"]["zeta2"] > damping["motor_only"]["zeta2"]
    # The identified closed loop agrees with the design tool's prediction on the twin's beam.
    predicted = antenna.outer_loop_analysis(EQ8, antenna.Config())["closed_loop_modes"]
    assert damping["complete"]["zeta1"] == pytest.approx(predicted[0]["damping_ratio"], rel=0.25)
    assert damping["complete"]["omega1"] == pytest.approx(predicted[0]["natural_frequency_rad_s"], rel=0.05)


def test_fig7_residual_vibration_is_ten_times_smaller_under_complete_control() -> None:
    for movement in control.MOVEMENTS:
        complete = control.move(movement, "complete")
        motor_only = control.move(movement, "motor_only")
        assert motor_only.residual_pp_mm > 10 * complete.residual_pp_mm, movement
        assert complete.settling_s is not None and complete.settling_s < 0.5


def test_fig7_held_after_a_blow_the_integer_loops_mode_2_grows_and_the_fractional_one_damps_it() -> None:
    from antenna.reproduce import fig7

    hold = fig7.long_hold(antenna.Config())
    blow = hold["after_blow"]
    integer, fractional = blow["integer_pp_mm_by_second"], blow["complete_pp_mm_by_second"]
    # The integer-order loop's mode 2 grows from the blow's second second on until the safety
    # cuts it at the deflection limit; the fractional loop's dies out.
    assert all(b > a for a, b in zip(integer[1:], integer[2:], strict=False)), integer
    assert blow["integer_fault"] is not None and "deflection" in blow["integer_fault"]
    assert len(fractional) == 10 and fractional[4] < 0.25 * fractional[1], fractional
    assert max(fractional[-3:]) < 1.0, fractional  # the floor the sensor's noise keeps
    assert hold["ratio"] == blow["ratio"] >= 10
    assert hold["ratio"] == pytest.approx(hold["integer_pp_mm"] / hold["complete_pp_mm"])


def test_fig7_held_after_the_move_the_motors_stick_and_neither_loop_grows() -> None:
    from antenna.reproduce import fig7

    move = fig7.long_hold(antenna.Config())["after_move"]
    assert move["integer_fault"] is None
    assert max(move["integer_pp_mm_by_second"][-3:]) < 1.0
    assert move["integer_pp_mm_by_second"][-1] < move["integer_pp_mm_by_second"][0]
    # Why: the residual after the smooth move is too small to break the motor free, so the
    # stuck motor leaves the outer loop open; after a blow the motor keeps moving.
    held = control.move("azimuthal", "integer", antenna.Config(), hold_s=10.0)
    late = held.run.truth["time_s"] >= held.end_s + 2.0
    assert held.run.truth["motor_stuck"][late, 0].mean() > 0.7
    blown, _, _ = control.blow_and_hold("integer", 0, antenna.Config(), seconds=5.0)
    assert blown.truth["motor_stuck"][1000:, 0].mean() < 0.1


def test_the_benchmark_baseline_commands_the_engines_voltages() -> None:
    for method in ("oustaloup", "grunwald_letnikov"):
        config = antenna.Config().updated({"control": {"fractional_method": method}})
        reference, encoder, torque, recorded = inputs(1.5, config)
        replay = antenna.Controller(config).time_ticks(reference, encoder, torque)[1]
        # Deterministic: the same inputs give the same voltages as in the closed-loop run.
        assert np.array_equal(replay, recorded)
        baseline = NumpyController(antenna.Controller(config).coefficients())
        volts = np.array([baseline.step(reference[k], encoder[k], torque[k]) for k in range(len(reference))])
        assert np.abs(volts - recorded).max() < 1e-9


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "antenna", *args], check=True, capture_output=True, text=True)


def test_reproduce_table3_and_fig7_write_paper_and_ours(tmp_path) -> None:
    path = tmp_path / "table3.json"
    run_cli("reproduce", "table3", "--json", str(path), "--out", str(tmp_path))
    data = json.loads(path.read_text())
    for motor in ("theta1", "theta2"):
        assert set(data["ours"][motor]) == {"a0", "a1", "a2", "b0", "b1", "h"} == set(data["paper"][motor])
    assert max(data["step_error_fraction"].values()) < 0.02
    path = tmp_path / "fig7.json"
    out = run_cli("reproduce", "fig7", "--json", str(path), "--out", str(tmp_path))
    data = json.loads(path.read_text())["ours"]
    for movement in ("azimuthal", "attitude", "combined"):
        for mode in ("complete", "motor_only", "integer"):
            assert set(data[movement][mode]) == {"residual_pp_mm", "settling_s"}
    assert {"seconds", "integer_pp_mm", "complete_pp_mm", "ratio"} <= set(data["long_hold"])
    assert data["long_hold"]["ratio"] >= 10
    for mode in ("complete", "motor_only", "integer"):
        assert set(data["damping"][mode]) == {"zeta1", "zeta2"}
    assert (tmp_path / "fig7.png").exists() and "zeta1" in out.stdout
    run_cli("reproduce", "fig6", "--out", str(tmp_path))
    assert (tmp_path / "fig6.png").exists()


def test_bench_control_writes_its_figures(tmp_path) -> None:
    path = tmp_path / "bench.json"
    run_cli("bench", "control", "--quick", "--json", str(path))
    data = json.loads(path.read_text())
    for key in ("tick_ns_p50", "tick_ns_p999", "numpy_tick_ns_p50", "ratio"):
        assert data[key] > 0, key
    assert data["ratio"] == data["numpy_tick_ns_p50"] / data["tick_ns_p50"]
