"""The laboratory profile (``config/paper-lab.toml``) and the paper's protocol (issue 17): the
paper's experiments on the twin with the bench's physics, each figure asserted where that
physics reproduces it (what it does not reproduce is said in docs/reproductions.md and the reproductions'
output)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import antenna
from antenna import contact, exploration
from antenna.reproduce import contact_tables

PAPER_TABLE9_R_MS = 17.0


@pytest.fixture(scope="module")
def lab() -> antenna.Config:
    return exploration.profile_config("lab")


def test_the_laboratorys_thresholds_are_calibrated_on_its_own_free_movements(lab) -> None:
    ideal = exploration.profile_config("ideal")
    lab_th = lab.to_dict()["detection"]["thresholds"]
    ideal_th = ideal.to_dict()["detection"]["thresholds"]
    # The structure's 50-80 Hz noise raises the derivative detectors' free-movement peaks, and
    # with them their thresholds; ds keeps dr's (section 6.3).
    assert lab_th[1] > 1.2 * ideal_th[1] and lab_th[3] == lab_th[1]
    assert lab_th == pytest.approx(contact.calibrate_thresholds(antenna.Config.paper_lab()))


def test_on_the_laboratory_one_hit_gives_table_9s_delays(lab) -> None:
    thresholds = lab.to_dict()["detection"]["thresholds"]
    hit = contact.hit(90, 0.74, "complete", seed=0, config=lab, thresholds=thresholds, estimate_point=False)
    d = hit.delays_ms
    assert all(d[k] is not None for k in contact.DETECTORS), d
    for k in ("dr", "ds"):
        assert 3.0 <= d[k] <= 12.0, d
    assert PAPER_TABLE9_R_MS / 1.5 <= d["r"] <= 1.5 * PAPER_TABLE9_R_MS, d
    assert d["s"] > d["r"], d
    assert all(n == 0 for n in hit.false_detections.values())


@pytest.fixture(scope="module")
def table5_hits(lab) -> list[contact.HitResult]:
    thresholds = lab.to_dict()["detection"]["thresholds"]
    jobs = [(o, 0.74, "complete", s, thresholds, False) for o in contact_tables.ORIENTATIONS for s in range(4)]
    return contact_tables._run_all(jobs, "lab table5 test", lab)


def test_a_hit_that_times_the_detectors_moves_on_until_the_slowest_fires(table5_hits) -> None:
    for h in table5_hits:
        phases = h.run.states["task_phase"].astype(np.int64) - 1
        names = h.run.report["phase_names"]
        ticks = h.run.states["tick"]
        for k in ("r", "dr", "ds"):
            at = int(np.flatnonzero(ticks == h.fired_ticks[k][0])[0])
            assert names[phases[at]] == "approach", (h.orientation_deg, h.seed, k)
        # s ends the approach: the press begins at its detection.
        at = int(np.flatnonzero(ticks == h.fired_ticks["s"][0])[0])
        assert names[phases[at + 1]] == "press", (h.orientation_deg, h.seed)


@pytest.mark.xfail(
    strict=True,
    reason="not reproduced: r is 22 ms at every orientation (paper 21-46 ms), docs/reproductions.md",
)
def test_on_the_laboratory_r_is_within_1_5x_of_table_5_at_every_orientation(table5_hits) -> None:
    for o, (paper, _) in contact_tables.PAPER5["r"].items():
        r = np.mean([h.delays_ms["r"] for h in table5_hits if h.orientation_deg == int(o)])
        assert paper / 1.5 <= r <= 1.5 * paper, (o, r, paper)


def test_on_the_laboratory_the_derivative_detectors_fire_within_3_to_12_ms_at_every_orientation(
    table5_hits,
) -> None:
    hits = table5_hits
    for o in contact_tables.ORIENTATIONS:
        rs = [h for h in hits if h.orientation_deg == o]
        for k in ("dr", "ds"):
            delays = [h.delays_ms[k] for h in rs]
            assert all(x is not None for x in delays), (o, k)
            assert 3.0 <= np.mean(delays) <= 12.0, (o, k, delays)
        # The residual's own magnitude is slower than its derivative, and the sensor's torque
        # (s, whose threshold must clear the free movement's torques) slower still.
        assert np.mean([h.delays_ms["r"] for h in rs]) > np.mean([h.delays_ms["dr"] for h in rs])
        assert np.mean([h.delays_ms["s"] for h in rs]) > np.mean([h.delays_ms["r"] for h in rs])
        assert all(n == 0 for h in rs for n in h.false_detections.values())


@pytest.fixture(scope="module")
def explorations() -> dict[tuple[str, str], list[exploration.Trial]]:
    from concurrent.futures import ThreadPoolExecutor

    config = exploration.exploration_config("lab")
    jobs = [(step, mode, s) for step in exploration.STEPS_MM for mode in exploration.MODES for s in range(10)]
    with ThreadPoolExecutor() as pool:
        done = list(pool.map(lambda j: exploration.explore(*j, config=config, protocol="paper"), jobs))
    out: dict[tuple[str, str], list[exploration.Trial]] = {}
    for (step, mode, _), t in zip(jobs, done, strict=True):
        out.setdefault((step, mode), []).append(t)
    return out


def test_the_explorations_thresholds_are_calibrated_on_the_tasks_own_free_approaches() -> None:
    lab = exploration.exploration_config("lab").to_dict()["detection"]["thresholds"]
    assert lab == pytest.approx(exploration.calibrate_thresholds(antenna.Config.paper_lab()))
    # The approach sweeps faster than Fig. 7's moves: its derivative detectors see more.
    assert lab[3] > exploration.profile_config("lab").to_dict()["detection"]["thresholds"][3]
    assert exploration.exploration_config("ideal") == antenna.Config()


def _not_reproduced(step: str, why: str) -> Any:
    return pytest.param(
        step, marks=pytest.mark.xfail(strict=True, reason=f"not reproduced: {why}, docs/reproductions.md")
    )


@pytest.mark.parametrize(
    "step", ["20mm", _not_reproduced("10mm", "motor control only finds the slot in 4/10 at 10 mm (paper 0/10)")]
)
def test_on_the_laboratory_with_the_papers_protocol_motor_control_only_loses_the_slot(explorations, step) -> None:
    assert exploration.summarise(explorations[(step, "motor_only")])["slot_found_trials"] <= 2


@pytest.mark.xfail(
    strict=True,
    reason="not reproduced: motor-only steps scatter 3.5 / 1.9 mm (paper 22.9 / 13.2), docs/reproductions.md",
)
@pytest.mark.parametrize("step", ["20mm", "10mm"])
def test_on_the_laboratory_motor_control_only_scatters_the_steps_by_5_mm_or_more(explorations, step) -> None:
    # Tables 7-8's done-when: the vibration the outer loop would damp scatters the heights.
    assert exploration.summarise(explorations[(step, "motor_only")])["step_std_mm"] >= 5.0


@pytest.mark.xfail(
    strict=True, reason="not reproduced: complete control finds the slot in 8/10 at both steps, docs/reproductions.md"
)
@pytest.mark.parametrize("step", ["20mm", "10mm"])
def test_on_the_laboratory_with_the_papers_protocol_complete_control_finds_the_slot_9_times_in_10(
    explorations, step
) -> None:
    assert exploration.summarise(explorations[(step, "complete")])["slot_found_trials"] >= 9


@pytest.mark.parametrize(
    "step",
    [_not_reproduced("20mm", "|z - z^e| is 1.15 mm at 20 mm on the table's seeds (0.91 on seeds 100-129)"), "10mm"],
)
def test_on_the_laboratory_with_the_papers_protocol_complete_control_reads_z_within_1_mm(explorations, step) -> None:
    assert exploration.summarise(explorations[(step, "complete")])["abs_err_mean_mm"] <= 1.0


@pytest.mark.parametrize("step", ["20mm", "10mm"])
def test_on_the_laboratory_with_the_papers_protocol_complete_control_taps_better(explorations, step) -> None:
    c = exploration.summarise(explorations[(step, "complete")])
    m = exploration.summarise(explorations[(step, "motor_only")])
    # The steps are regular at the paper's accuracy (Tables 7-8: within 0.8-1.2 mm)...
    assert c["step_std_mm"] <= 1.5
    assert abs(c["step_mean_mm"] - exploration.STEPS_MM[step]) < 1.0
    # ...and the damped beam scatters its taps less and finds the slot more often.
    assert c["step_std_mm"] < m["step_std_mm"]
    assert c["slot_found_trials"] > m["slot_found_trials"]


def test_the_papers_protocol_taps_faster_and_reads_one_first_mode_period() -> None:
    paper = exploration.PROTOCOLS["paper"]
    assert paper["hold_settle_s"] == 0.0
    assert paper["hold_average_s"] == pytest.approx(2 * np.pi / 16.4)
    with pytest.raises(antenna.InputError, match="protocol"):
        exploration.config_for("20mm", "complete", 0, protocol="hasty")
    with pytest.raises(antenna.InputError, match="profile"):
        exploration.profile_config("space")


def test_tables_7_8_say_what_they_do_not_reproduce_from_the_figures_of_the_run() -> None:
    from antenna.reproduce import exploration_tables

    def column(slot: int, motor_std: float) -> dict[str, dict[str, Any]]:
        return {
            "complete": {"slot_found_trials": slot, "trials": 10, "step_std_mm": 0.5},
            "motor_only": {"slot_found_trials": 0, "trials": 10, "step_std_mm": motor_std},
        }

    assert exploration_tables.not_reproduced(column(10, 13.2)) == []
    assert exploration_tables.not_reproduced(column(9, 5.0)) == []
    (slot,) = exploration_tables.not_reproduced(column(6, 7.0))
    assert "6/10" in slot
    (scatter,) = exploration_tables.not_reproduced(column(9, 3.8))
    assert "3.8 mm" in scatter
