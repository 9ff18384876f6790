"""The bring-up experiments (issue 23): the references that ``antenna run --experiment KIND``
follows on the robot, the same from Python, and identified modes as the outer loop's plant."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

import antenna
from antenna import _engine
from antenna.identification import Chirp
from antenna.logs import read_log


def _short() -> antenna.Config:
    """A short identification on a coarse twin, on the simulated clock."""
    return antenna.Config().updated(
        {
            "runtime": {"paced": False},
            "simulation": {"elements": 20},
            "identification": {
                "chirp_duration_s": 3.0,
                "chirp_taper_s": 1.0,
                "step_durations_s": [0.8],
                "step_hold_s": 0.5,
            },
        }
    )


def test_the_identify_experiments_chirp_is_the_chirp_law_of_the_analysis() -> None:
    config = antenna.Config()
    exp = _engine.experiment(config, "identify")
    c = config.to_dict()["identification"]
    chirp = Chirp(
        c["chirp_duration_s"],
        c["chirp_f0_hz"],
        c["chirp_f1_hz"],
        c["chirp_amplitude_rad"],
        c["chirp_rate_rad_s"],
        c["chirp_taper_s"],
    )
    assert exp["mode"] == "motor_only"
    for axis in (0, 1):
        (seg,) = [s for s in exp["segments"] if s["name"] == "chirp" and s["axis"] == axis]
        k = np.arange(seg["start_tick"], seg["end_tick"])
        t = (k - seg["start_tick"] + 1) * config.tick_s
        got = exp["reference"][k, axis, 0]
        np.testing.assert_allclose(got, chirp.angle(t), rtol=0, atol=1e-15)
        assert np.all(exp["reference"][k, 1 - axis] == 0.0)
    # The moves reach the step on the moving axis, in both directions.
    (moves,) = [s for s in exp["segments"] if s["name"] == "moves" and s["axis"] == 1]
    angles = exp["reference"][moves["start_tick"] : moves["end_tick"], 1, 0]
    # The quintic's rounding near its end is 1e-14 of the step.
    assert angles.max() == pytest.approx(c["step_rad"], abs=1e-12)
    assert angles.min() == pytest.approx(-c["step_rad"], abs=1e-12)


def test_the_free_moves_rest_at_each_attitude_under_complete_control() -> None:
    config = antenna.Config()
    exp = _engine.experiment(config, "free_moves")
    assert exp["mode"] == "complete"
    rests = [s for s in exp["segments"] if s["name"] == "rest"]
    attitudes = [exp["reference"][s["start_tick"], 1, 0] for s in rests]
    assert attitudes == config.to_dict()["identification"]["rest_attitudes_rad"]
    moves = [s for s in exp["segments"] if s["name"] == "free_move"]
    peaks = [np.abs(exp["reference"][s["start_tick"] : s["end_tick"], :, 0]).max(axis=0) for s in moves]
    np.testing.assert_allclose(peaks, [[np.pi / 4, 0.0], [0.0, np.pi / 4], [np.pi / 4, np.pi / 4]])


def test_the_binarys_identification_run_is_the_python_twins_state_for_state(
    antenna_binary: Path, tmp_path: Path
) -> None:
    config = _short()
    path = tmp_path / "identify.toml"
    path.write_text(config.to_toml())
    log = tmp_path / "binary.mcap"
    subprocess.run(
        [
            str(antenna_binary),
            "run",
            "--experiment",
            "identify",
            "--no-publish",
            "--config",
            str(path),
            "--record",
            str(log),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    exp = _engine.experiment(config, "identify")
    assert exp["config"] == config.updated({"control": {"friction_learning_rate_per_s": 0.0}})
    run = antenna.Twin(exp["config"]).run(reference=exp["reference"], mode_switches=[(0, exp["mode"])])
    assert run.report["end"] == "source_done"
    from_binary = read_log(log).states
    assert len(from_binary) == len(exp["reference"])
    assert from_binary.tobytes() == run.states.tobytes()
    # The motors moved as the experiment says: motor control only, the chirp on each axis.
    assert set(run.states["control_mode"]) == {0}
    np.testing.assert_allclose(run.states["reference_rad"], exp["reference"][:, :, 0], atol=0)


def test_a_bad_experiment_is_refused_with_its_reason(antenna_binary: Path, tmp_path: Path) -> None:
    with pytest.raises(antenna.InputError, match='unknown experiment "chirp"'):
        _engine.experiment(antenna.Config(), "chirp")
    bad = antenna.Config().to_dict()
    bad["identification"]["chirp_f1_hz"] = 600.0
    with pytest.raises(antenna.ConfigError, match=r"identification\.chirp_f1_hz"):
        antenna.Config.from_dict(bad)
    # A rest beyond the travel: the configuration runs everything else, the experiment is refused.
    beyond = antenna.Config().updated({"identification": {"rest_attitudes_rad": [0.0, 1.7]}})
    with pytest.raises(antenna.ConfigError, match=r"identification\.rest_attitudes_rad\[1\]"):
        _engine.experiment(beyond, "free_moves")
    done = subprocess.run(
        [str(antenna_binary), "run", "--experiment", "chirp", "--no-publish"], capture_output=True, text=True
    )
    assert done.returncode == 2 and "unknown experiment" in done.stderr


def test_identified_modes_are_the_same_plant_as_the_beam_theory_they_equal() -> None:
    config = antenna.Config()
    modes = antenna.beam_theory(config, 3)
    zetas = config.to_dict()["beam"]["damping"]["mode_damping_ratios"]
    plant = {"modes": [(w, z, r) for (w, r, _), z in zip(modes, zetas, strict=True)], "inner_pole_rad_s": 60.0}
    a = _engine.outer_loop_analysis(plant=plant)
    b = _engine.outer_loop_analysis(plant=config)
    assert a["stable"] == b["stable"]
    for x, y in zip(a["crossovers"], b["crossovers"], strict=True):
        assert x["omega_rad_s"] == pytest.approx(y["omega_rad_s"], rel=1e-9)
        assert x["phase_margin_deg"] == pytest.approx(y["phase_margin_deg"], rel=1e-9)
    for wrong, why in [
        ({"modes": []}, "inner_pole_rad_s|1 to 12 modes"),
        ({"modes": [(16.4, 1.5, 0.3)], "inner_pole_rad_s": 60.0}, "zeta in"),
        ({"modes": [(16.4, 0.01, 0.3)], "inner_pole_rad_s": 60.0, "gain": 1.0}, "unknown key"),
        ({"modes": "many", "inner_pole_rad_s": 60.0}, "list of 3-tuples"),
    ]:
        with pytest.raises(antenna.InputError, match=why):
            _engine.outer_loop_analysis(plant=wrong)


def test_a_configurations_identified_modes_are_its_outer_loops_plant() -> None:
    config = antenna.Config()
    modes = antenna.beam_theory(config, 3)
    zetas = config.to_dict()["beam"]["damping"]["mode_damping_ratios"]
    listed = [[w, z, r] for (w, r, _), z in zip(modes, zetas, strict=True)]
    identified = config.updated({"control": {"plant_modes": listed}})
    a = _engine.outer_loop_analysis(plant=identified)
    b = _engine.outer_loop_analysis(plant=config)
    assert [c["omega_rad_s"] for c in a["crossovers"]] == pytest.approx([c["omega_rad_s"] for c in b["crossovers"]])
    # The integer-order equivalent is designed on them, not on eq. (2).
    shifted = config.updated({"control": {"plant_modes": [[w * 1.2, z, r] for w, z, r in listed]}})
    on_modes = antenna.Controller(shifted).integer_controller()
    plant = {"modes": [tuple(m) for m in shifted.to_dict()["control"]["plant_modes"]], "inner_pole_rad_s": 60.0}
    expected = _engine.integer_equivalent(plant=plant)
    assert on_modes["gain"] == pytest.approx(expected["gain"], rel=1e-12)
    assert on_modes["gain"] != pytest.approx(antenna.Controller(config).integer_controller()["gain"], rel=1e-3)
    with pytest.raises(antenna.ConfigError, match=r"control\.plant_modes\[0\]\[1\]"):
        config.updated({"control": {"plant_modes": [[16.4, 1.2, 0.37]]}})
