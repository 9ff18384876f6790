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
    states = run.states
    gamma = states["coupling_torque_nm"]
    truth = run.truth["tip_deflection_m"][:, 0]
    first = antenna.BeamPositionEstimator(config).estimate(0.98, states["encoder_rad"], gamma)
    lumped = antenna.BeamPositionEstimator(config, "lumped").estimate(0.98, states["encoder_rad"], gamma)
    # The engine's own estimate in each state is eq. (19) on what it read at that tick (in the
    # azimuthal plane: the attitude plane's gravity term takes the configuration's mu, not the
    # one calibrated here).
    assert np.array_equal(states["tip_deflection_m"][:, 0], first["deflection_m"][:, 0])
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


def test_table4_estimator_19_is_within_one_and_a_half_times_the_papers_errors() -> None:
    from antenna.reproduce import table4

    quiet = antenna.Config().updated({"sensors": {"force_torque": {"noise_enabled": False}}})
    ours, _ = table4.evaluate(quiet, antenna.BeamPositionEstimator(quiet))
    for movement in ("azimuthal", "attitude", "combined"):
        for point in ("l", "l/2"):
            for key in ("E_m_mm", "E_max_mm"):
                assert ours[movement][point][key] <= 1.5 * table4.PAPER[movement][point][key], (movement, point, key)
    lumped = ours["lumped"]["azimuthal"]["l"]["E_m_mm"]
    assert lumped >= 3 * ours["azimuthal"]["l"]["E_m_mm"]


@pytest.fixture(scope="module")
def thresholds() -> list[float]:
    from antenna import contact

    return contact.calibrate_thresholds()


def test_table9_derivative_detectors_are_fastest_and_s_is_slowest(thresholds) -> None:
    from antenna import contact

    hit = contact.hit(90, 0.74, "complete", seed=0, thresholds=thresholds, estimate_point=False)
    d = hit.delays_ms
    assert d["dr"] is not None and d["dr"] <= 10 and d["ds"] is not None and d["ds"] <= 10, d
    assert d["r"] is not None and 10 <= d["r"] <= 30, d
    assert d["s"] is not None and d["s"] > d["r"], d
    assert all(n == 0 for n in hit.false_detections.values())


def test_table5_dr_detects_within_10_ms_at_every_orientation(thresholds) -> None:
    from antenna.reproduce import contact_tables

    jobs = [(o, 0.74, "complete", s, thresholds, False) for o in contact_tables.ORIENTATIONS for s in range(10)]
    hits = contact_tables._run_all(jobs, "table5 test")
    for o in contact_tables.ORIENTATIONS:
        delays = [h.delays_ms["dr"] for h in hits if h.orientation_deg == o]
        assert all(x is not None for x in delays)
        assert np.mean(delays) <= 10.0, (o, delays)
        assert all(h.false_detections["dr"] == 0 for h in hits if h.orientation_deg == o)


def test_no_false_detection_in_50_free_movements_on_seeds_kept_from_calibration(thresholds) -> None:
    from antenna import contact

    seeds = range(17)  # 17 seeds x 3 movements = 51 free movements
    assert not set(seeds) & set(contact.CALIBRATION_SEEDS)
    counts = contact.false_detections(thresholds, seeds)
    assert counts == {"r": 0, "dr": 0, "s": 0, "ds": 0}


def test_free_movements_fire_no_detector_under_complete_control_and_vibrate_more_without_it() -> None:
    from antenna.reproduce import contact_tables

    result = contact_tables.false_detections(trials=10)
    # The laboratory profile (ours) and the ideal one, each against its own thresholds.
    for ours in (result.ours, result.details["ours_ideal"]):
        complete, motor_only = ours["complete"], ours["motor_only"]
        assert complete["free_moves"] == motor_only["free_moves"] == 30
        # The thresholds are complete control's largest free signal plus half of it, on other seeds.
        assert complete["moves_with_any"] == 0 and max(complete["peak_over_threshold"].values()) < 1.0
        # Undamped, the beam's vibration raises the residual and the sensor's torque.
        for d in ("r", "s", "ds"):
            assert motor_only["peak_over_threshold"][d] > 1.05 * complete["peak_over_threshold"][d], d
        fired = motor_only["false_detections"]
        assert motor_only["moves_with_any"] <= sum(fired.values())
        assert all((n > 0) == (motor_only["peak_over_threshold"][d] > 1.0) for d, n in fired.items())
    # The structure's noise raises the laboratory's derivative thresholds above the beam's own.
    lab, ideal = result.details["thresholds"], result.details["thresholds_ideal"]
    assert lab["dr"] > 1.5 * ideal["dr"] and lab["ds"] == lab["dr"]


def test_evaluation_on_calibration_seeds_is_refused(thresholds) -> None:
    from antenna import contact

    with pytest.raises(ValueError, match="calibration"):
        contact.false_detections(thresholds, [3, 1004])
    assert thresholds[3] == thresholds[1]  # ds takes dr's threshold (section 6.3)


def test_table6_contact_point_within_2_cm_at_90_75_and_60_degrees(thresholds) -> None:
    from antenna import contact

    for orientation in (90, 75, 60):
        for arc in (0.95, 0.74, 0.56):
            hit = contact.hit(orientation, arc, "complete", seed=0, thresholds=thresholds)
            assert hit.contact_point_m is not None and hit.contact_point_confident, (orientation, arc)
            assert hit.true_contact_point_m is not None
            assert abs(hit.contact_point_m - hit.true_contact_point_m) < 0.02, (orientation, arc, hit.contact_point_m)


def test_a_non_finite_or_stale_sample_raises_a_fault_and_never_a_detection() -> None:
    det = antenna.ContactDetector()
    ticks = np.arange(6)
    enc = np.zeros((6, 2))
    torque = np.tile([0.0, 0.0221, 0.0], (6, 1))
    force = np.tile([0.0, 0.0, -0.045], (6, 1))
    torque[2, 2] = np.nan  # NaN from the sensor
    torque[4, 2] = -1.0  # a huge reading, but on a repeated (stale) tick
    ticks[4] = 3
    out = det.run(ticks, enc, torque, force)
    assert list(out["fault"]) == [False, False, True, False, True, False]
    assert not out["fired"].any()
    cp = det.contact_point([[np.nan, 0.0, 0.0]], [[0.0, 0.1, 0.0]], [0.0])
    assert np.isnan(cp["arc_length_m"][0]) and not cp["confident"][0]


def test_the_estimation_baseline_computes_the_engines_signals() -> None:
    from antenna.bench.estimation import NumpyEstimation, recorded_run

    config = antenna.Config()
    run = recorded_run(2.0)
    est = antenna.BeamPositionEstimator(config)
    engine = antenna.ContactDetector(config).run(run["tick"], run["encoder_rad"], run["torque_nm"], run["force_n"])
    baseline = NumpyEstimation(antenna.ContactDetector(config), est, 0.98)
    baseline.start(run["encoder_rad"][0], run["torque_nm"][0])
    gamma = np.column_stack([-run["torque_nm"][:, 2], run["torque_nm"][:, 1]])
    tip = est.estimate(0.98, run["encoder_rad"], gamma)["position_m"]
    for k in range(1, 600):
        signals, _, positions = baseline.step(run["encoder_rad"][k], run["torque_nm"][k])
        assert np.allclose(signals, engine["signals"][k], rtol=1e-9, atol=1e-12)
        assert np.allclose(positions[0], tip[k], atol=1e-12)


def test_reproduce_and_bench_estimation_write_their_json(tmp_path) -> None:
    import json
    import subprocess
    import sys

    def cli(*args: str) -> dict:
        path = tmp_path / f"{args[1]}.json"
        subprocess.run([sys.executable, "-m", "antenna", *args, "--json", str(path)], check=True, capture_output=True)
        return json.loads(path.read_text())

    t4 = cli("reproduce", "table4", "--out", str(tmp_path))
    assert set(t4["ours"]["azimuthal"]["l/2"]) == {"E_m_mm", "E_max_mm"} and "ours_with_noise" in t4
    t5 = cli("reproduce", "table5", "--trials", "2")
    assert set(t5["ours"]["dr"]["45"]) == {"mean_ms", "std_ms", "trials", "false_detections"}
    assert "false_detections" in t5["ours"]["motor_only"]["ds"]
    t6 = cli("reproduce", "table6")
    assert "estimated_cm" in t6["ours"]["60"]["56"]
    for mu in ("mu_0", "mu_0_3"):
        assert t6["friction"][mu]["mean_abs_err_cm"] >= 0 and set(t6["friction"][mu]["by_orientation_cm"]) == set(
            t6["ours"]
        )
    t9 = cli("reproduce", "table9")
    assert set(t9["ours"]) == {"r", "dr", "s", "ds"}
    fd = cli("reproduce", "false_detections", "--trials", "2")
    assert set(fd["ours"]) == set(fd["paper"]) == {"complete", "motor_only"}
    assert fd["ours"]["motor_only"]["free_moves"] == 6
    bench = cli("bench", "estimation", "--quick")
    for key in ("tick_ns_p50", "numpy_tick_ns_p50", "ratio", "table5_wall_s"):
        assert bench[key] > 0
