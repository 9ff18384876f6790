"""The exploration task (Tables 7-8): what the issue's "done when" asks, each asserted."""

from __future__ import annotations

import numpy as np
import pytest

import antenna
from antenna import exploration
from antenna._engine import InputError, profile

SEEDS = range(10)
LENGTH_M = antenna.Config().to_dict()["beam"]["length_m"]
PHASES = antenna.Twin(antenna.Config()).run(0.01, explore=True).report["phase_names"]


def _phases(run: antenna.Run) -> np.ndarray:
    """Each tick's task phase as an index of PHASES (the state's code is that plus one)."""
    return run.states["task_phase"].astype(np.int64) - 1


@pytest.fixture(scope="module")
def trials() -> dict[tuple[str, str], list[exploration.Trial]]:
    from concurrent.futures import ThreadPoolExecutor

    jobs = [(step, mode, s) for step in exploration.STEPS_MM for mode in exploration.MODES for s in SEEDS]
    with ThreadPoolExecutor() as pool:
        done = list(pool.map(lambda j: exploration.explore(*j), jobs))
    out: dict[tuple[str, str], list[exploration.Trial]] = {}
    for (step, mode, _), t in zip(jobs, done, strict=True):
        out.setdefault((step, mode), []).append(t)
    return out


@pytest.mark.parametrize("step", ["20mm", "10mm"])
def test_complete_control_finds_the_slot_every_time_at_the_papers_accuracy(trials, step) -> None:
    ts = trials[(step, "complete")]
    s = exploration.summarise(ts)
    assert s["slot_found_trials"] == 10, [t.grooves_mm for t in ts]
    assert s["abs_err_mean_mm"] <= 1.0
    assert s["step_std_mm"] <= 1.5
    assert abs(s["step_mean_mm"] - exploration.STEPS_MM[step]) < 0.5
    for t in ts:
        assert t.finished and t.stop_reason is None and not t.missed
        assert len(t.z_mm) == exploration.POINTS[step]
        # The one groove is where the slot is, and the tap in it touched the slot's floor.
        ((lo, hi),) = t.grooves_mm
        assert exploration.SLOT_MM[0] - 2 <= lo <= hi <= exploration.SLOT_MM[1] + 2


@pytest.mark.parametrize("step", ["20mm", "10mm"])
def test_motor_control_only_degrades_the_same_exploration(trials, step) -> None:
    c = exploration.summarise(trials[(step, "complete")])
    m = exploration.summarise(trials[(step, "motor_only")])
    # The vibration the outer loop would have damped scatters the taps' heights...
    assert m["step_std_mm"] > 5 * c["step_std_mm"]
    assert m["step_std_mm"] > 1.5
    # ...and the estimate of where the beam touched is worse.
    assert m["abs_err_mean_mm"] > c["abs_err_mean_mm"]
    assert m["slot_found_trials"] < 10


def _contact_deflection(run: antenna.Run) -> np.ndarray:
    """The true tip deflection beyond gravity's sag at rest (m)."""
    tip = run.truth["tip_deflection_m"]
    return np.linalg.norm(tip - tip[0], axis=1)


def _ticks_beyond_before(deflection: np.ndarray, stop: int, limit: float) -> int:
    """The longest run of consecutive ticks beyond `limit` before tick `stop`."""
    longest = run = 0
    for beyond in deflection[:stop] > limit:
        run = run + 1 if beyond else 0
        longest = max(longest, run)
    return longest


@pytest.mark.parametrize("mode", exploration.MODES)
def test_an_exploration_keeps_the_beam_within_its_linear_range(mode) -> None:
    t = exploration.explore("10mm", mode, seed=3, keep_run=True)
    assert t.run is not None
    d = _contact_deflection(t.run)
    assert _ticks_beyond_before(d, len(d), 0.1 * LENGTH_M) == 0
    # The task's bound is above the truth wherever the beam is loaded quasi-statically: in the
    # holds, at the ticks whose contact force has varied by less than a tenth over the last
    # 100 ms (a beam pinned on the object by a held motor rings at about 16 Hz for seconds, the
    # force by +-40 %, and the bound's lags pass a sixth of that). There the bound is l^2 / (3 EI)
    # times the base torque F a, the truth the tip deflection of a cantilever loaded at a,
    # F a^2 (3 l - a) / (6 EI): their ratio is a (3 l - a) / (2 l^2).
    force = np.linalg.norm(t.run.truth["contact_force_n"], axis=1)
    last = np.lib.stride_tricks.sliding_window_view(force, 100)
    steady = np.zeros(len(force), dtype=bool)
    steady[99:] = (last.min(axis=1) > 0) & (np.ptp(last, axis=1) < 0.1 * last.mean(axis=1))
    quasi_static = (_phases(t.run) == PHASES.index("hold")) & steady
    bound = t.run.states["deflection_bound_m"]
    assert quasi_static.sum() > 100
    assert (bound[quasi_static] >= d[quasi_static]).all()
    a = t.run.truth["contact_arc_length_m"][quasi_static]
    cantilever = a * (3 * LENGTH_M - a) / (2 * LENGTH_M**2)
    np.testing.assert_allclose(d[quasi_static] / bound[quasi_static], cantilever, rtol=0.05)


def test_an_overpress_is_stopped_at_the_deflection_limit_within_a_tick() -> None:
    # A press that would never stop by itself: only the 10 % limit ends it.
    overpress = {"press_torque_nm": 1.0, "press_max_deflection": 0.5, "max_press_rad": 0.5}
    base = antenna.Config().updated({"exploration": overpress})
    t = exploration.explore("10mm", "complete", seed=1, config=base, keep_run=True)
    assert t.stop_reason == "deflection_limit"
    assert t.run is not None
    run = t.run
    names = PHASES
    phases = _phases(run)
    pressing = np.flatnonzero(phases == names.index("press"))
    stop = int(pressing[-1]) + 1
    assert names[phases[stop]] == "release"
    d = _contact_deflection(run)
    assert _ticks_beyond_before(d, stop, 0.1 * LENGTH_M) <= 1
    # It did push far: within 2 cm of the limit.
    assert d[:stop].max() > 0.1 * LENGTH_M - 0.02
    # And it backed away: the beam unloads and the task ends stopped at the start azimuth.
    assert d[-1] < 0.01
    assert names[phases[-1]] == "stopped"
    assert abs(run.states["encoder_rad"][-1, 0]) < 5e-3
    # The runner's safety monitor saw the same limit and let the task back away.
    assert run.report["fault"]["name"] == "deflection" and run.report["end"] == "source_done"


@pytest.fixture(scope="module")
def lab_run() -> antenna.Run:
    """One exploration on the laboratory profile with the paper's short readings, whose x_c
    scatters by centimetres from tap to tap, aimed with those readings (no measured distance)."""
    quick = {k: v for k, v in exploration.PROTOCOLS["paper"].items() if k != "aim_arc_m"}
    lab = exploration.exploration_config("lab").updated({"exploration": quick})
    t = exploration.explore("10mm", "complete", seed=3, config=lab, keep_run=True, protocol="careful")
    assert t.run is not None
    return t.run


def test_the_papers_protocol_aims_the_jumps_with_the_measured_distance() -> None:
    lab = exploration.exploration_config("lab")
    t = exploration.explore("20mm", "complete", seed=3, config=lab, keep_run=True, protocol="paper")
    assert t.run is not None
    phases = _phases(t.run)
    starts = np.flatnonzero(np.diff((phases == PHASES.index("approach")).astype(int)) == 1) + 1
    attitudes = t.run.states["reference_rad"][starts, 1]
    aimed = np.arcsin(np.arange(len(attitudes)) * 0.02 / exploration.CONTACT_ARC_M)
    np.testing.assert_allclose(attitudes, aimed, atol=1e-12)
    # And the jumps are regular at the contact, as the paper's (0.8 mm about 20 mm).
    assert np.all(np.abs(t.step_differences_mm - 20.0) < 1.0), t.z_mm


def test_each_approach_is_aimed_from_the_first_height_with_the_mean_x_c_so_far(lab_run) -> None:
    run, h = lab_run, 0.01
    phases = _phases(run)
    starts = np.flatnonzero(np.diff((phases == PHASES.index("approach")).astype(int)) == 1) + 1
    attitudes = run.states["reference_rad"][starts, 1]
    first = attitudes[0]
    read: list[float] = []
    last_rule = [first]
    for k, tap in enumerate(run.taps):
        if k:
            mean = float(np.mean(read)) if read else LENGTH_M
            aimed = np.arcsin(np.sin(first) + k * h / mean)
            assert attitudes[k] == pytest.approx(aimed, abs=1e-12), k
            last = read[-1] if read else LENGTH_M
            last_rule.append(last_rule[-1] + h / (last * np.cos(last_rule[-1])))
        if tap["outcome"] == "touched" and tap["confident"]:
            read.append(tap["arc_length_m"])
    # The readings do scatter, so stepping from each last one would have aimed elsewhere (by
    # about 0.1 mrad, 0.06 mm at the contact: the rule matters little on a vertical surface).
    assert np.ptp(read) > 0.03
    assert np.max(np.abs(np.array(last_rule) - attitudes[: len(last_rule)])) > 3e-5


def test_a_press_that_is_enough_holds_the_motor_where_it_is(lab_run) -> None:
    run = lab_run
    phases = _phases(run)
    holds = np.flatnonzero(np.diff((phases == PHASES.index("hold")).astype(int)) == 1) + 1
    assert len(holds) >= 5
    azimuth = run.states["encoder_rad"][:, 0]
    for start in holds:
        end = start + np.flatnonzero(phases[start:] != PHASES.index("hold"))[0]
        # The reference stops on the encoder's angle at the decision, and the motor brakes within
        # about a milliradian; the ramp's reference led the motor by its tracking lag, about
        # 6.6 mrad at 0.2 rad/s, which a hold there would have pressed on by.
        assert run.states["reference_rad"][start, 0] == pytest.approx(azimuth[start], abs=2e-5)
        assert np.ptp(azimuth[start:end]) < 2e-3, start


def test_an_approach_that_never_touches_ends_in_a_clean_time_out() -> None:
    config = exploration.config_for("20mm", "complete", 0)
    run = antenna.Twin(config).run(explore=True)
    report = run.report
    assert report["task_finished"] and report["stop_reason"] is None and report["fault"] is None
    assert run.taps == [] and report["missed"] == list(range(5))
    assert abs(run.states["encoder_rad"][-1, 0]) < 5e-3


def test_the_same_seed_reproduces_the_same_points_exactly() -> None:
    a = exploration.explore("20mm", "motor_only", seed=4)
    b = exploration.explore("20mm", "motor_only", seed=4)
    c = exploration.explore("20mm", "motor_only", seed=5)
    assert np.array_equal(a.points_m, b.points_m) and np.array_equal(a.true_points_m, b.true_points_m)
    assert np.array_equal(a.tip_m, b.tip_m)
    assert not np.array_equal(a.points_m, c.points_m)


def test_the_profile_refuses_bad_points() -> None:
    with pytest.raises(InputError, match="not finite"):
        profile(np.array([[0.7, 0.0, np.nan]]), 1.0, 0.004)
    with pytest.raises(InputError, match="shape"):
        profile(np.zeros((3, 2)), 1.0, 0.004)
    with pytest.raises(InputError, match="direction"):
        profile(np.zeros((3, 3)), 0.0, 0.004)


def test_a_bad_exploration_configuration_names_its_key() -> None:
    with pytest.raises(antenna.ConfigError, match="exploration.press_max_deflection"):
        antenna.Config().updated({"exploration": {"press_max_deflection": 0.9}})
    for arc in (0.0, -0.5, 2.0, float("nan")):
        with pytest.raises(antenna.ConfigError, match="exploration.aim_arc_m"):
            antenna.Config().updated({"exploration": {"aim_arc_m": arc}})
    with pytest.raises(antenna.ConfigError, match="exploration.height_step_m"):
        antenna.Config().updated({"exploration": {"height_step_m": 0.2, "points": 10}})
    with pytest.raises(antenna.ConfigError, match="exploration.end_azimuth_rad"):
        antenna.Config().updated({"exploration": {"end_azimuth_rad": 0.0}})


def test_a_lost_tap_between_two_others_leaves_two_steps_out_not_one_double_step() -> None:
    empty = np.zeros(0)
    trial = exploration.Trial(
        step="10mm",
        mode="complete",
        seed=0,
        z_mm=np.array([0.0, 10.2, np.nan, 29.9, 40.0]),
        ze_mm=empty,
        arc_m=empty,
        true_arc_m=empty,
        points_m=empty,
        true_points_m=empty,
        missed=[],
        stop_reason=None,
        finished=True,
        simulated_s=0.0,
        grooves_mm=[],
        slot_found=False,
        tip_m=empty,
        ground_m=0.0,
    )
    np.testing.assert_allclose(trial.step_differences_mm, [10.2, 10.1])
