"""One loop for the robot and the twin: a run from Python goes through the robot's runner, so the
same configuration and seed give the same ``AntennaState`` sequence, bit for bit, from Python,
from ``antenna explore``, and replayed from the run's own log; the twin's truth lines up with the
states tick by tick."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

import antenna
from antenna import logs
from antenna.logs import read_log

TIMING = ("sequence", "publish_time_ns", "deadline_ns", "wake_ns", "sequence_check")


def _config() -> antenna.Config:
    """The twin on the simulated clock, two taps on a cylinder 0.74 m out, noise seeded."""
    azimuth, arc, r = 0.4, 0.74, 0.03
    centre = [arc * np.cos(azimuth) - r * np.sin(azimuth), arc * np.sin(azimuth) + r * np.cos(azimuth), -0.2]
    cylinder = antenna.objects.cylinder(centre, [0.0, 0.0, 1.0], radius_m=r, length_m=0.4)
    return antenna.Config().updated(
        {
            "runtime": {"paced": False},
            "exploration": {"points": 2},
            "sensors": {"force_torque": {"seed": 23}},
            "objects": [cylinder],
        }
    )


def test_an_exploration_from_python_is_the_binarys_state_for_state_and_replays_exactly(
    antenna_binary: Path, tmp_path: Path
) -> None:
    config = _config()
    path = tmp_path / "explore.toml"
    path.write_text(config.to_toml())
    binary_log = tmp_path / "binary.mcap"
    done = subprocess.run(
        [str(antenna_binary), "explore", "--no-publish", "--config", str(path), "--record", str(binary_log)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert done.stdout.count("tap ") == 2, done.stdout
    python_log = tmp_path / "python.mcap"
    run = antenna.Twin(config).run(explore=True, log=python_log)
    assert run.report["end"] == "source_done" and len(run.taps) == 2
    from_binary = read_log(binary_log).states
    # Every field of every tick, the timing ones included: both ran on the simulated clock.
    assert from_binary.tobytes() == run.states.tobytes()
    assert read_log(python_log).states.tobytes() == run.states.tobytes()
    replay = antenna.replay_log(python_log)
    assert replay["mismatched_ticks"] == 0 and replay["ticks"] == len(run.states)


def test_a_closed_loop_move_replays_from_its_log_with_its_mode_switches(tmp_path: Path) -> None:
    config = antenna.Config().updated({"control": {"mode": "motor_only"}})
    reference = antenna.joint_move([0.0, 0.0], [0.6, 0.3], 1.2, 2000, 0.2, config.tick_s)
    log = tmp_path / "move.mcap"
    run = antenna.Twin(config).run(reference=reference, mode_switches=[(700, "complete")], log=log)
    states = run.states
    # The followed reference is the state's (position, rate, acceleration), tick by tick.
    assert np.array_equal(states["reference_rad"], reference[:, :, 0])
    assert np.array_equal(states["reference_rate_rad_s"], reference[:, :, 1])
    assert np.array_equal(states["reference_accel_rad_s2"], reference[:, :, 2])
    assert np.all(states["reference_source"] == 3)
    assert read_log(log).states.tobytes() == states.tobytes()
    replay = antenna.replay_log(log)
    assert replay["mismatched_ticks"] == 0 and replay["ticks"] == 2000
    # Another configuration is seen, from the switch to complete control on.
    changed = config.updated({"control": {"outer_gain_rad_per_nm": 3.0}})
    replay = antenna.replay_log(log, changed)
    assert replay["mismatched_ticks"] > 0 and replay["first_mismatch_tick"] >= 700


def test_the_truth_lines_up_with_the_states_tick_by_tick() -> None:
    config = antenna.Config()
    reference = antenna.joint_move([0.0, 0.0], [0.4, 0.0], 0.8, 1500, 0.1, config.tick_s)
    run = antenna.Twin(config).run(reference=reference, points=[0.49, 0.98], truth=["tick", "time_s", "theta_rad"])
    states, truth = run.states, run.truth
    assert len(run) == len(states) == len(truth["tick"]) == 1500
    assert np.array_equal(truth["tick"], states["tick"].astype(np.int64))
    assert np.array_equal(truth["time_s"], states["time_s"])
    # The encoders read the true motor angles, within their resolution.
    assert np.abs(states["encoder_rad"] - truth["theta_rad"]).max() <= 0.5 * 7e-5 + 1e-12
    assert truth["point_positions_m"].shape == (1500, 2, 3)
    assert set(truth) == {"tick", "time_s", "theta_rad", "point_arc_lengths_m", "point_positions_m"}
    # By default the truth is what no sensor sees: the sensors are in the states.
    default = antenna.Twin(config).run(0.01).truth
    assert "encoder_rad" not in default and "torque_nm" not in default and "tip_position_m" in default


def test_one_engine_carried_through_two_runs_computes_what_one_run_does() -> None:
    config = antenna.Config()
    reference = antenna.joint_move([0.0, 0.0], [0.5, 0.2], 1.0, 2000, 0.1, config.tick_s)
    whole = antenna.Twin(config).run(reference=reference).states
    twin, engine = antenna.Twin(config), antenna.Engine(config)
    first = twin.run(reference=reference[:700], engine=engine).states
    second = twin.run(reference=reference[700:], engine=engine).states
    parts = np.concatenate([first, second])
    fields = [f for f in whole.dtype.names or () if f not in TIMING]
    for f in fields:
        assert np.array_equal(parts[f], whole[f], equal_nan=True), f
    assert engine.mode == "complete" and engine.controller_fault is None


def test_the_engines_dtype_is_the_logs_and_the_ctypes_mirrors() -> None:
    assert antenna._engine.state_dtype() == logs.state_dtype()
    assert antenna._engine.state_dtype().itemsize == antenna._engine.layouts()["AntennaState"]["size"]


def test_the_runtimes_safety_cuts_a_swinging_beam_before_the_twin_leaves_its_model() -> None:
    # A blow near the tip swings the beam past a deflection limit of 20 % of its length: the
    # runtime's bound sees it, short of the half length where the twin itself stops, and cuts
    # the motors.
    config = antenna.Config().updated({"exploration": {"max_deflection": 0.2}})
    twin = antenna.Twin(config)
    twin.apply_impulse(0, 0.9, 8e-3)
    run = twin.run(5.0)
    report = run.report
    assert report["end"] == "fault" and report["fault"]["name"] == "deflection"
    assert report["motors_stopped"] and len(run) == report["ticks"] + 1
    last = run.states[-1]
    assert last["fault_flags"] & 0b10000 and last["safety_fault"] == report["fault"]["code"]
    assert np.all(last["voltage_v"] == 0.0)
    # The truth of every tick run, up to the cut: the twin never left its model.
    assert np.abs(run.truth["tip_deflection_m"]).max() < 0.5 * 0.98
    held = antenna.Twin().run(0.5)
    assert held.report["end"] == "max_ticks" and held.report["fault"] is None and len(held) == 500
