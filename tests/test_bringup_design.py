"""Bringing up an antenna (issue 23): design its controllers, calibrate it from a log of free
movements, verify it on its twin."""

from __future__ import annotations

import math

import numpy as np
import pytest

import antenna
from antenna import _engine, contact, control
from antenna._engine import joint_move
from antenna.bringup.calibrate import Calibration, CalibrationRefused, calibrate, run_free_moves
from antenna.bringup.design import Design, DesignError, design
from antenna.bringup.verify import Limits, fastest_move_s, move_duration_s, move_voltage_v, verify
from antenna.bringup.verify import _move_checks as verify_moves_and_free
from antenna.reproduce.table3 import PAPER as TABLE3

EQ8 = {"gain": 2.16, "zero_time_constant_s": 0.0, "pole_time_constant_s": 0.14, "order": 0.55}
# PAPER-NOTES' margins of eq. (8) on eq. (2).
EQ8_MARGINS = {
    "first_pm_deg": 61.6,
    "first_rad_s": 13.35,
    "mode2_pm_deg": 21.2,
    "min_return_difference": 0.345,
}
YOUNG_MODULUS_PA = antenna.Config().to_dict()["beam"]["young_modulus_pa"]
PAPER_MOTORS = antenna.Config().to_dict()["motors"]


def first_mode_rad_s(config: antenna.Config) -> float:
    return float(antenna.beam_theory(config, 1)[0][0])


# Other antennas than the paper's, each designed with the defaults (and why a key differs).
OTHER_ANTENNAS = {
    # Its first mode (44 rad/s) is near the paper's inner pole (60 rad/s): the design moves the
    # pole to the paper's ratio, 3.66 times the first mode (161 rad/s).
    "beam 0.6 m": ({"beam": {"length_m": 0.6}}, None),
    # The beam sags 125 mm under gravity, past the safety's 10 % of its length; and the
    # motor-only baseline of the move bends it 120 mm more: the limit is raised to measure it.
    "beam 1.2 m": ({"beam": {"length_m": 1.2}, "exploration": {"max_deflection": 0.3}}, None),
    "Young modulus x2": ({"beam": {"young_modulus_pa": 2.0 * YOUNG_MODULUS_PA}}, None),
    # Its plant is beam theory with the tip mass (9.9, 80.1, 243.5 rad/s); the motor-only
    # baseline of the move swings it past the safety's 10 %: the limit is raised to measure it.
    "tip mass 2 g": ({"beam": {"tip_mass_kg": 0.002}, "exploration": {"max_deflection": 0.3}}, None),
    "motors, twice the friction": (
        {
            "motors": {
                name: {
                    key: 2.0 * PAPER_MOTORS[name][key]
                    for key in ("coulomb_friction_v", "viscous_friction_nm_s_per_rad")
                }
                for name in PAPER_MOTORS
            }
        },
        None,
    ),
}


def other_antenna_design(name: str) -> Design:
    overrides, crossover_ratio = OTHER_ANTENNAS[name]
    config = antenna.Config().updated(overrides)
    crossover = None if crossover_ratio is None else crossover_ratio * first_mode_rad_s(config)
    return design(config, crossover_rad_s=crossover)


def test_design_places_the_inner_loops_of_table3_on_the_papers_antenna() -> None:
    result = design(antenna.Config())
    for gains, motor in zip(result.inner_gains, ("theta1", "theta2"), strict=True):
        for key, value in TABLE3[motor].items():
            assert gains[key] == pytest.approx(value, rel=5e-3), (motor, key)
    # M(s) = 1 / (1 + s/60)^2, eq. (5).
    assert result.inner_closed_loop.num == (3600.0,)
    assert result.inner_closed_loop.den == (1.0, 120.0, 3600.0)
    assert result.analysis["stable"] and result.analysis["spillover_free"]
    assert "beam theory" in result.plant


def test_design_on_eq2_with_eq8s_own_specs_lands_within_ten_percent_of_eq8s_margins() -> None:
    # The paper gives eq. (8), not its specifications: "reproduce" is the procedure choosing the
    # order for eq. (8)'s own first-crossover margin and frequency (and settling, the default).
    first = antenna.outer_loop_analysis(EQ8)["crossovers"][0]
    result = design(
        antenna.Config(),
        phase_margin_deg=first["phase_margin_deg"],
        crossover_rad_s=first["omega_rad_s"],
        modes="paper",
    )
    crossovers = result.analysis["crossovers"]
    print(f"alpha picked {result.order:.4f}; controller {result.controller}")
    assert crossovers[0]["phase_margin_deg"] == pytest.approx(EQ8_MARGINS["first_pm_deg"], rel=0.1)
    assert crossovers[0]["omega_rad_s"] == pytest.approx(EQ8_MARGINS["first_rad_s"], rel=0.1)
    assert crossovers[-1]["phase_margin_deg"] == pytest.approx(EQ8_MARGINS["mode2_pm_deg"], rel=0.1)
    min_return_difference = result.analysis["min_return_difference"]
    assert min_return_difference == pytest.approx(EQ8_MARGINS["min_return_difference"], rel=0.1)
    assert result.order == pytest.approx(0.55, abs=0.01)
    # The paper's comparison: the integer-order equivalent does not damp mode 2.
    assert not result.integer_analysis["stable"]
    mode2 = result.closed_loop_modes[1]
    assert mode2["damping_ratio"] > mode2["open_loop_damping_ratio"]


def test_the_designed_configuration_runs_the_designed_controllers() -> None:
    result = design(antenna.Config())
    controller = antenna.Controller(result.config)
    assert controller.fractional_controller() == result.controller
    assert controller.integer_controller() == pytest.approx(result.integer_controller)
    written = result.config.to_dict()["control"]
    assert written["first_mode_rad_s"] == pytest.approx(first_mode_rad_s(result.config))
    assert antenna.Config.from_toml(result.config.to_toml()) == result.config


def test_the_chosen_order_is_the_feasible_one_that_damps_the_weaker_mode_most() -> None:
    result = design(antenna.Config())
    feasible = [c for c in result.candidates if c.feasible]
    assert result.order in result.feasible_orders
    assert max(feasible, key=lambda c: min(c.damping[:2])).order == result.order
    for c in feasible:
        assert c.settling_s < result.settling_limit_s and c.damping[1] > result.plant_modes[1][1]
    # Beyond the region: below it the first mode settles too slowly, above it mode 2 is not damped.
    lowest = min(result.feasible_orders)
    below = [c for c in result.candidates if c.order < lowest and c.controller is not None]
    above = [c for c in result.candidates if c.order > max(result.feasible_orders)]
    assert below and all(any("settles" in f for f in c.failures) for c in below)
    assert above and all(any("mode 2" in f or "unstable" in f for f in c.failures) for c in above)


@pytest.mark.parametrize("name", list(OTHER_ANTENNAS))
def test_designs_for_other_antennas_are_stable_and_spillover_free(name: str) -> None:
    result = other_antenna_design(name)
    assert result.analysis["stable"], result.report()
    assert result.analysis["spillover_free"], result.report()
    assert antenna.Controller(result.config).fractional_controller() == result.controller


def test_a_tip_masss_design_plant_has_the_modes_its_twin_rings_at() -> None:
    config = antenna.Config().updated({"beam": {"tip_mass_kg": 0.002}})
    result = design(config)
    assert "tip mass" in result.plant
    fem = antenna.Twin(config.updated({"simulation": {"elements": 100}})).natural_frequencies()[:3]
    np.testing.assert_allclose([w for w, _, _ in result.plant_modes], fem, rtol=1e-6)
    # The tip's mass moves the first mode's share of the beam's inertia (the residue over
    # omega^2) past the bare rod's: rho l^3 / 3 + m_tip l^2 in all.
    bare = antenna.beam_theory(antenna.Config(), 1)[0]
    first = antenna.beam_theory(config, 1)[0]
    length, rod = config.to_dict()["beam"]["length_m"], antenna.Config().to_dict()["beam"]
    total = rod["density_kg_per_m"] * length**3 / 3.0 + 0.002 * length**2
    assert first[2] / total > bare[2] / (rod["density_kg_per_m"] * length**3 / 3.0)
    assert result.controller != design(antenna.Config()).controller


def verify_moves(config: antenna.Config, limits: Limits) -> list:
    checks, _ = verify_moves_and_free(config, limits)
    return checks


# Measured with the moves scaled to the first mode (motor only / complete, mm).
RESIDUAL_FAILURES = {
    "beam 0.6 m": "moves of 0.60 s (0.45 s by its first mode take 95 % of the motors' voltage): "
    "the azimuth motor still saturates under complete control (its inner pole, 161 rad/s) in the "
    "azimuthal and combined moves; attitude 1.31 / 0.59 mm, 2.2 times",
    "beam 1.2 m": "azimuthal 13.9 and attitude 10.7 times, but combined 18.3 / 2.4 mm, 7.6 times: "
    "the 125 mm sag couples the axes, which the planar design leaves out",
    "tip mass 2 g": "attitude 21 times, but azimuthal 10.6 / 1.27 mm, 8.4 times, and combined "
    "14.8 / 2.08 mm, 7.1 times (moves of 1.99 s on its 9.9 rad/s first mode)",
    "motors, twice the friction": "Coulomb friction of 0.96 V against a saturation of 1.2 V: no "
    "move fits the motors' headroom; in 1.2 s the azimuth motor saturates under motor control "
    "only (no baseline), and under complete control the azimuthal move leaves 35.6 mm",
}


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=RESIDUAL_FAILURES[n]))
        if n in RESIDUAL_FAILURES
        else n
        for n in OTHER_ANTENNAS
    ],
)
def test_designed_controllers_leave_a_tenth_of_the_motor_only_residual(name: str) -> None:
    # The moves last as many periods of the first mode as the paper's 1.2 s on its 16.4 rad/s
    # (verify's default): a 1.2 s move hardly rings a stiff beam (motor only 0.06 mm on the
    # 0.6 m one), and what is left to compare is the sensor's noise fed back through R.
    result = other_antenna_design(name)
    limits = Limits()
    duration = move_duration_s(result.config, limits)
    scaled = 1.2 * 16.4 / result.plant_modes[0][0]
    fastest = fastest_move_s(result.config, limits)
    assert duration == pytest.approx(max(scaled, fastest) if math.isfinite(fastest) else scaled)
    checks = verify_moves(result.config, limits)
    ratios = {c.name: c.value for c in checks if "motor only / complete" in c.name}
    print(name, f"alpha {result.order:.4f}, moves of {duration:.2f} s", ratios)
    assert len(ratios) == 3 and all(r >= 10.0 for r in ratios.values()), ratios


def test_design_refuses_specifications_no_order_meets_and_names_the_constraint() -> None:
    short = antenna.Config().updated({"beam": {"length_m": 0.6}})
    # Its first mode (44 rad/s) against the paper's inner pole (60 rad/s) kept as it is.
    with pytest.raises(DesignError, match="unreachable.*lower the crossover"):
        design(short, inner_pole_rad_s=60.0)
    with pytest.raises(DesignError, match="settles in") as refused:
        design(antenna.Config(), settling_limit_s=1.0)
    assert isinstance(refused.value, antenna.InputError)
    with pytest.raises(antenna.InputError, match="phase_margin_deg"):
        design(antenna.Config(), phase_margin_deg=200.0)
    with pytest.raises(antenna.InputError, match="inner pole"):
        design(antenna.Config().updated({"control": {"inner_pole_rad_s": 80.0}}), modes="paper")


def test_design_on_identified_modes_is_the_design_on_the_theory_they_equal() -> None:
    config = antenna.Config()
    zetas = config.to_dict()["beam"]["damping"]["mode_damping_ratios"]
    modes = [(w, z, r) for (w, r, _), z in zip(antenna.beam_theory(config), zetas, strict=True)]
    identified = design(config, modes=modes)
    assert identified.controller == pytest.approx(design(config).controller)
    # The designed configuration carries them as its plant, and a design of it reads them back.
    carried = identified.config.to_dict()["control"]["plant_modes"]
    np.testing.assert_allclose(carried, sorted(modes), rtol=1e-15)
    assert design(identified.config).controller == pytest.approx(identified.controller)
    # Modes unlike the rod's (a tip mass's, say) give another controller.
    lowered = [(w * 0.9, z, r) for w, z, r in modes]
    assert design(config, modes=lowered).controller["gain"] != pytest.approx(identified.controller["gain"])


def test_a_design_reports_draws_and_writes_itself(tmp_path) -> None:
    result = design(antenna.Config())
    text = result.report()
    for words in (
        "theta1",
        "min |1 + L|",
        f"{result.order:.4f}",
        "integer-order equivalent",
        "min(zeta1, zeta2)",
    ):
        assert words in text
    figure = result.figure()
    assert len(figure.axes) == 3
    assert all(ax.get_xlabel() and ax.get_ylabel() for ax in figure.axes)
    files = result.write(tmp_path / "design", formats=("png",))
    assert {f.name for f in files} == {"design.toml", "design.json", "design.md", "design.png"}
    assert antenna.Config.load(tmp_path / "design" / "design.toml") == result.config


def free_moves_reference(tick_s: float, rest_s: float = 2.0) -> np.ndarray:
    """The paper's three 45 degree moves out and back, then steps of attitude, each followed by
    a rest: until the engine has its ``free_moves`` experiment."""
    plan: list[tuple[float, float]] = []
    for target in control.MOVEMENTS.values():
        plan += [target, (0.0, 0.0)]
    plan += [(0.0, 0.3), (0.0, 0.6), (0.0, 0.9), (0.0, -0.3), (0.0, 0.0)]
    first_s = 0.5
    ticks = int(round((first_s + len(plan) * (control.MOVE_DURATION_S + rest_s)) / tick_s))
    times = np.arange(ticks) * tick_s
    reference = np.zeros((ticks, 2, 5))
    start_s, here = first_s, (0.0, 0.0)
    for target in plan:
        later = times >= start_s
        move = antenna.joint_move(here, target, control.MOVE_DURATION_S, ticks, start_s, tick_s)
        reference[later] = move[later]
        start_s, here = start_s + control.MOVE_DURATION_S + rest_s, target
    return reference


def free_moves_plan(config: antenna.Config) -> np.ndarray:
    """The engine's ``free_moves`` reference when it has the experiment, else ours."""
    if hasattr(_engine, "experiment"):
        return np.asarray(_engine.experiment(config, "free_moves")["reference"])
    return free_moves_reference(config.tick_s)


def run_on_twin(twin: antenna.Twin, mode: str = "complete", log=None) -> antenna.Run:
    return twin.run(reference=free_moves_plan(twin.config), mode_switches=[(0, mode)], log=log)


@pytest.fixture(scope="module")
def free_moves_log(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("bringup") / "free_moves.mcap"
    config = antenna.Config()
    if hasattr(_engine, "experiment"):
        run_free_moves(config, log=path)
    else:
        run_on_twin(antenna.Twin(config), log=path)
    return str(path)


def test_calibration_from_a_free_moves_log_gives_the_papers_thresholds_and_the_twins_mu(
    free_moves_log,
) -> None:
    config = antenna.Config()
    result = calibrate(free_moves_log)
    assert isinstance(result, Calibration) and len(result.used_movements) >= 3
    by_rule = contact.calibrate_thresholds(config)
    print("thresholds from the log", result.thresholds, "by contact.calibrate_thresholds", by_rule)
    # The same rule on other movements and one seed (the log's moves back and its attitude steps
    # against ten seeds of the three moves out): the same order.
    for ours, theirs in zip(result.thresholds, by_rule, strict=True):
        assert theirs / 1.5 < ours < 1.5 * theirs
    assert result.thresholds[3] == result.thresholds[1]
    twin_mu = antenna.calibrate_gravity_coefficient(config)
    print(f"mu from the log {result.gravity_coefficient:.6f}, the twin's fit {twin_mu:.6f}")
    assert result.gravity_coefficient == pytest.approx(twin_mu, rel=0.03)
    # The 2 % between them is the twin fit's: it reads one noise-free Gamma_2 per attitude, rounded
    # to the sensor's 0.25 mN m (c(l) times half of it is 0.36 mm of mu l's 7.7 mm); the log's
    # means of a second of noisy samples dither the rounding away. With a finer sensor they agree.
    fine = config.updated({"sensors": {"force_torque": {"torque_resolution_nm": [1e-9] * 3}}})
    fine_mu = antenna.calibrate_gravity_coefficient(fine)
    assert result.gravity_coefficient == pytest.approx(fine_mu, rel=2e-3)
    # The sensor sees the configured beam's weight.
    density = config.to_dict()["beam"]["density_kg_per_m"]
    assert result.weight_per_length_n_m == pytest.approx(density * 9.81, rel=0.005)
    calibrated = result.config.to_dict()
    assert calibrated["detection"]["thresholds"] == result.thresholds
    assert calibrated["estimation"]["gravity_coefficient"] == result.gravity_coefficient
    assert "mu of eq. (13)" in result.report()


def test_calibration_reads_a_run_as_it_reads_its_log(free_moves_log, tmp_path) -> None:
    from_log = calibrate(free_moves_log)
    run = run_on_twin(antenna.Twin(antenna.Config()), log=tmp_path / "again.mcap")
    from_run = calibrate(run, config=antenna.Config())
    assert from_run.thresholds == pytest.approx(from_log.thresholds)
    assert from_run.gravity_coefficient == pytest.approx(from_log.gravity_coefficient)
    files = from_run.write(tmp_path / "calibration")
    assert antenna.Config.load(files[0]) == from_run.config
    with pytest.raises(antenna.InputError, match="config="):
        calibrate(run)


def test_calibration_refuses_a_log_with_a_contact_saying_so() -> None:
    twin = antenna.Twin(antenna.Config())
    twin.add_object(contact.cylinder(90.0, 0.74))
    with pytest.raises(CalibrationRefused, match="a contact") as refused:
        calibrate(run_on_twin(twin), config=antenna.Config())
    assert isinstance(refused.value, antenna.InputError)
    assert "dr peaks at" in str(refused.value) and "times its level at rest" in str(refused.value)


def test_calibration_refuses_a_log_without_complete_control_or_without_rests() -> None:
    config = antenna.Config()
    with pytest.raises(CalibrationRefused, match="no movement under complete control"):
        calibrate(run_on_twin(antenna.Twin(config), mode="motor_only"), config=config)
    twin = antenna.Twin(config)
    ticks = 1400
    # One move, straight into the log's end: nothing at rest long enough to average.
    restless = twin.run(
        reference=antenna.joint_move([0.0, 0.0], [0.5, 0.0], 1.2, ticks, 0.2),
        mode_switches=[(0, "complete")],
    )
    with pytest.raises(CalibrationRefused, match="no rest"):
        calibrate(restless, config=config)


def test_verification_passes_on_the_papers_configuration() -> None:
    result = verify(antenna.Config())
    print(result.report())
    assert result.passed, result.report()
    names = [c.name for c in result.checks]
    for movement in control.MOVEMENTS:
        assert any(n.startswith(movement) and "motor only / complete" in n for n in names)
    assert any("ds delay" in n for n in names) and any(n.startswith("tap") for n in names)
    assert "verified: 13 of 13" in result.report()


def test_verification_fails_five_times_the_outer_gain_on_the_residual_checks() -> None:
    wrong = antenna.Config().updated({"control": {"outer_gain_rad_per_nm": 5 * 2.16}})
    result = verify(wrong)
    assert not result.passed
    failed = {c.name for c in result.failed}
    assert {f"{m}: residual vibration, complete control" for m in control.MOVEMENTS} <= failed
    assert "NOT verified" in result.report()


def test_verification_takes_a_stop_of_the_twin_for_a_failed_check() -> None:
    # 200 times the gain saturates the motors: the controller faults and the run ends early.
    wrong = antenna.Config().updated({"control": {"outer_gain_rad_per_nm": 200 * 2.16}})
    result = verify(wrong, limits={"movements": ["azimuthal"]})
    stable = next(c for c in result.checks if c.name == "azimuthal: stable under complete control")
    assert not stable.passed and "fault" in stable.detail
    name = "azimuthal: residual vibration, complete control"
    residual = next(c for c in result.checks if c.name == name)
    assert not residual.passed and math.isinf(residual.value)


@pytest.mark.parametrize("movement", list(control.MOVEMENTS))
def test_a_moves_voltage_by_eq1_is_what_the_twins_inner_loop_takes_less_the_vibration(movement: str) -> None:
    # Eq. (1) inverted with the rigid beam: a lower bound of the voltage the twin's motors take
    # (the beam's vibration and the inner loop's tracking come on top, by 15 to 26 % here).
    config = antenna.Config().updated({"sensors": {"force_torque": {"noise_enabled": False}}})
    for duration in (1.2, 0.8):
        twin = antenna.Twin(config.updated({"control": {"mode": "complete"}}))
        ticks = int(round((control.MOVE_START_S + duration + 2.0) / twin.tick_s))
        reference = joint_move(
            [0.0, 0.0], control.MOVEMENTS[movement], duration, ticks, control.MOVE_START_S, twin.tick_s
        )
        measured = np.abs(twin.run(reference=reference).states["voltage_v"]).max(axis=0)
        predicted = move_voltage_v(config, movement, duration)
        for axis in range(2):
            assert predicted[axis] <= measured[axis], (duration, axis, predicted, measured)
            if control.MOVEMENTS[movement][axis] != 0.0:
                assert measured[axis] <= 1.3 * predicted[axis], (duration, axis, predicted, measured)


def test_verify_slows_moves_the_motors_cannot_carry_and_says_when_none_fits() -> None:
    short = antenna.Config().updated({"beam": {"length_m": 0.6}})
    limits = Limits()
    scaled = 1.2 * 16.4 / first_mode_rad_s(short)
    assert move_voltage_v(short, "azimuthal", scaled)[0] > 0.9 * 1.2
    fastest = fastest_move_s(short, limits)
    assert fastest > scaled and move_duration_s(design(short).config, limits) == fastest
    peak = max(max(move_voltage_v(short, m, fastest)) for m in control.MOVEMENTS)
    assert peak == pytest.approx(0.75 * 1.2, rel=2e-3)
    # The paper's moves fit in 1.2 s: verify keeps them.
    assert fastest_move_s(antenna.Config(), limits) < 1.2
    # Twice the friction: Coulomb's 0.96 V alone is past 75 % of 1.2 V.
    motors = antenna.Config().to_dict()["motors"]
    rough = antenna.Config().updated(
        {"motors": {n: {"coulomb_friction_v": 2.0 * m["coulomb_friction_v"]} for n, m in motors.items()}}
    )
    assert math.isinf(fastest_move_s(rough, limits))
    result = verify(rough, limits={"movements": ["azimuthal"]})
    check = result.checks[0]
    assert check.name == "motors: peak voltage of the moves" and not check.passed
    assert "friction and the beam's weight" in check.detail
    with pytest.raises(antenna.InputError, match="motor_headroom"):
        Limits(motor_headroom=1.5)


def test_limits_come_from_a_dict_and_refuse_unknown_keys() -> None:
    limits = Limits.from_dict({"max_residual_mm": 3.0, "movements": ["attitude"]})
    assert limits.max_residual_mm == 3.0 and limits.movements == ("attitude",)
    assert limits.min_residual_ratio == 10.0
    with pytest.raises(antenna.InputError, match="unknown limits"):
        Limits.from_dict({"max_residual": 3.0})
    with pytest.raises(antenna.InputError, match="detector"):
        Limits(detector="x")
