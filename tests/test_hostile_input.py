"""What a hostile caller gives the engine from Python: data nested without end, sizes past
memory, numbers past 64 bits, arrays where lists go, the wrong type under a key. Each gets a
typed error naming the argument or the key, before anything is allocated; none crashes the
interpreter (each case that once did runs in a child process, so a crash fails the test
instead of ending the suite)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import antenna


def _in_a_child(call: str, catch: str, report: str) -> subprocess.CompletedProcess[str]:
    """Run `call` in a fresh interpreter, catching `catch` as `e` and printing `report`: the
    exit status tells a crash from an exception."""
    code = (
        "import antenna\nimport numpy as np\ntry:\n"
        + textwrap.indent(call, "    ")
        + f"\nexcept {catch} as e:\n"
        + textwrap.indent(report, "    ")
    )
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize(
    "call",
    [
        "d = {}; d['beam'] = d; antenna.Config.from_dict(d)",
        "d = {}\nfor _ in range(100_000): d = {'a': d}\nantenna.Config().updated(d)",
        "d = {}; d['kind'] = d; antenna.Twin().add_object(d)",
        "l = []; l.append(l); antenna.Config.from_dict({'objects': l})",
    ],
)
def test_data_nested_without_end_is_a_config_error_not_a_crash(call: str) -> None:
    done = _in_a_child(call, "antenna.ConfigError", 'print("refused:", e.key)')
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.startswith("refused:"), done.stdout


@pytest.mark.parametrize(
    ("call", "argument"),
    [
        ("antenna.joint_move([0, 0], [0.1, 0.1], 1.0, ticks=10**12)", "ticks"),
        ("antenna.Twin().beam_shape(10**10)", "n"),
        ("antenna.Twin().beam_shape(2**62)", "n"),
        ("antenna.frequency_grid(1.0, 10.0, 10**12)", "points"),
        ("antenna.beam_theory(antenna.Config(), 10**12)", "modes"),
        (
            "antenna.Twin().run_voltages(np.zeros((1000, 2)), points=np.linspace(0, 0.5, 10**6))",
            "voltages",
        ),
        ("antenna.Twin().run_voltages(np.broadcast_to(np.zeros(2), (10**8, 2)))", "voltages"),
        ("antenna.Twin().run(reference=np.broadcast_to(np.zeros((2, 3)), (10**9, 2, 3)))", "reference"),
        ("antenna.open_loop_response(np.broadcast_to(1.0, (10**12,)))", "omegas"),
        ("antenna.coupling_torques(np.broadcast_to(np.zeros(3), (10**12, 3)))", "torque_nm"),
    ],
)
def test_sizes_past_memory_are_refused_naming_the_argument_before_anything_is_made(call: str, argument: str) -> None:
    done = _in_a_child(
        call,
        "antenna.TooLargeError",
        'assert isinstance(e, MemoryError) and isinstance(e, antenna.InputError)\nprint("refused:", e)',
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.startswith(f"refused: {argument}"), done.stdout


def test_a_timing_of_more_samples_than_any_benchmark_takes_is_refused() -> None:
    with pytest.raises(antenna.InputError, match="time_samples"):
        antenna.fractional_discretisation("oustaloup", time_samples=10**15)


def test_a_model_of_a_degree_no_double_holds_is_refused() -> None:
    with pytest.raises(antenna.InputError, match="degree"):
        antenna.tustin([1.0], [1.0] * 100_000, 1e-3)


def test_an_axis_that_is_not_there_is_refused_not_answered_for_another() -> None:
    controller = antenna.Controller()
    for call in (controller.inner_gains, controller.inner_discrete):
        with pytest.raises(antenna.InputError, match="axis"):
            call(5)
    assert controller.inner_gains(1) == antenna.inner_loop_gains(antenna.Config(), 1)


def test_an_integer_past_64_bits_names_its_key() -> None:
    with pytest.raises(antenna.ConfigError) as e:
        antenna.Config.from_dict({"simulation": {"elements": 2**64}})
    assert e.value.key == "simulation.elements"
    # Past TOML's largest integer, which every configuration must be written as.
    with pytest.raises(antenna.ConfigError) as e:
        antenna.Config.from_dict({"sensors": {"force_torque": {"seed": 2**63 + 1}}})
    assert e.value.key == "sensors.force_torque.seed"
    seeded = antenna.Config.from_dict({"sensors": {"force_torque": {"seed": 2**63 - 1}}})
    assert antenna.Config.from_toml(seeded.to_toml()) == seeded


def test_a_wrong_type_names_its_key_not_a_column_of_an_internal_document() -> None:
    with pytest.raises(antenna.ConfigError) as e:
        antenna.Config.from_dict({"beam": {"length_m": "long"}})
    assert e.value.key == "beam.length_m" and "column" not in str(e.value)
    with pytest.raises(antenna.ConfigError) as e:
        antenna.Config().updated({"motors": {"azimuth": [0.003]}})
    assert e.value.key == "motors.azimuth"


def test_a_numpy_array_is_taken_where_a_list_goes_and_its_length_is_checked() -> None:
    c = antenna.Config.from_dict({"simulation": {"initial_theta_rad": np.array([0.1, 0.0])}})
    assert c.to_dict()["simulation"]["initial_theta_rad"] == [0.1, 0.0]
    with pytest.raises(antenna.ConfigError) as e:
        antenna.Config.from_dict({"simulation": {"initial_theta_rad": np.array([0.0, 0.0, 5.0])}})
    assert e.value.key == "simulation.initial_theta_rad"
    # numpy's scalars are numbers.
    c = antenna.Config.from_dict({"beam": {"length_m": np.float32(0.9)}})
    assert abs(c.to_dict()["beam"]["length_m"] - 0.9) < 1e-6


def test_check_refuses_what_a_run_would_refuse_with_the_key() -> None:
    # The tester's cases that `antenna check` once called valid.
    for overrides, key in [
        ({"control": {"inner_pole_rad_s": 1e300}}, "control.inner_pole_rad_s"),
        ({"simulation": {"tick_s": 1e-10}}, "simulation.tick_s"),
        ({"beam": {"young_modulus_pa": 1e300}}, "beam.young_modulus_pa"),
        ({"beam": {"density_kg_per_m": 1e-300}}, "beam.density_kg_per_m"),
        ({"control": {"outer_gain_rad_per_nm": 1e-6}}, "control"),
    ]:
        with pytest.raises(antenna.ConfigError) as e:
            antenna.Config().updated(overrides)
        assert e.value.key == key, (overrides, e.value)


@pytest.mark.parametrize(
    ("call", "argument"),
    [
        # numpy's PyArrayLike copied a 1-D argument of another dtype through a Vec of its length.
        ("antenna.ContactDetector().run(np.broadcast_to(1.0, (10**12,)), *[np.zeros((1, 2))] * 3)", "tick"),
        ("antenna.zoh(np.broadcast_to(1.0, (10**12,)), [1.0, 3.0], 1e-3)", "num"),
        ("antenna.Twin().run(seconds=0.01, mode_switches=np.broadcast_to(1, (10**12,)))", "mode_switches"),
    ],
)
def test_a_huge_argument_to_convert_is_refused_by_its_count_not_copied(call: str, argument: str) -> None:
    done = _in_a_child(
        call,
        "antenna.AntennaError",
        'print("refused:", type(e).__name__, " ".join(getattr(e, "__notes__", [])), e)',
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.startswith("refused:"), done.stdout
    assert f"while processing '{argument}'" in done.stdout, done.stdout


def test_a_refusal_names_the_argument_it_stems_from() -> None:
    twin = antenna.Twin()
    cases = [
        (lambda: twin.point_position(float("nan")), "s"),
        (lambda: twin.apply_impulse(0, 7.0, 1e-4), "arc_length_m"),
        (lambda: twin.tip_load_deflection(3, 0.01), "plane"),
        (lambda: antenna.design_eq7(0.55, float("inf"), 20.0), "phase_margin_deg"),
        (lambda: antenna.tustin([1.0], [1.0, 3.0], 1e-3, prewarp_rad_s=1e9), "prewarp_rad_s"),
        (lambda: antenna.tustin([1.0, 2.0, 3.0], [1.0, 3.0], 1e-3), "num, den"),
        (lambda: antenna.coupling_torques(np.zeros(0)), "torque_nm"),
        (lambda: antenna.joint_move([0, 0], [0.1, float("nan")], 1.0, ticks=3), "end"),
        (lambda: twin.run_voltages(np.array([[0.0, 0.0], [np.nan, 0.0]])), "voltages"),
    ]
    for call, argument in cases:
        with pytest.raises(antenna.InputError) as e:
            call()
        said = " ".join([str(e.value), *getattr(e.value, "__notes__", [])])
        assert argument in said, (argument, said)


def test_a_zero_order_hold_longer_than_its_exponential_takes_is_refused_not_looped() -> None:
    done = _in_a_child(
        "antenna.zoh([1.0], [1.0, 3.0], 2.5e41)", "antenna.InputError", 'print("refused:", e.__notes__, e)'
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "sample_time_s" in done.stdout and "too long" in done.stdout, done.stdout
