"""A log's events mean what they say, held to the twin's truth: one "contact" event for each
detection the exploration task acted on, at that detection's tick, just after the beam truly
touched; none in free space, where the detectors' latches on a ringing beam are logged as
"detector_latched" (fired, not acted on)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import antenna
from antenna import exploration
from antenna.logs import EVENTS_TOPIC, read_log

# How long after the true onset a detection may come (ticks of 1 ms): Table 9's delay of ds/dt,
# the task's default detector, 7 ms simulated and measured on the paper's beam. The touch taps'
# observer confirms its detection within a few ms as well (TOUCH_CONFIRM_TICKS is 3).
DETECTION_LATENCY_TICKS = 7
# The paper's 45 degree azimuthal move in 1.2 s (``python -m antenna move``), rung out for 2 s.
MOVE_RAD, MOVE_S, MOVE_START_S, MOVE_RUN_S = np.radians(45.0), 1.2, 0.2, 3.5


def events_of(path: Path, kind: str) -> list[tuple[int, dict[str, Any]]]:
    """The ticks and values of the log's events of one kind."""
    events = read_log(path)[EVENTS_TOPIC]
    return [
        (int(tick), values)
        for k, tick, values in zip(events["kind"], events["tick"], events["values"], strict=True)
        if k == kind
    ]


def true_onsets(run: antenna.Run) -> np.ndarray:
    """Every tick at which the twin's beam began touching an object."""
    onsets = np.asarray(run.truth["contact_onset_tick"])
    return np.unique(onsets[onsets >= 0])


def assert_contacts_are_the_taps(path: Path, run: antenna.Run, by: str) -> None:
    detections = [tap["detection_tick"] for tap in run.taps]
    assert detections, "the task tapped"
    contacts = events_of(path, "contact")
    assert [tick for tick, _ in contacts] == detections, "one contact event per tap, at its detection"
    onsets = true_onsets(run)
    for tick, values in contacts:
        assert values["detection_tick"] == tick
        assert values["by"] == by
        before = onsets[onsets <= tick]
        assert before.size, f"no true contact before the detection at {tick}"
        assert tick - before[-1] <= DETECTION_LATENCY_TICKS, f"detected {tick - before[-1]} ms after the onset"
    assert [values["detection_tick"] for _, values in events_of(path, "tap")] == detections


@pytest.mark.parametrize("mode", exploration.MODES)
def test_each_tap_of_the_demos_exploration_has_one_contact_event_just_after_the_true_onset(
    tmp_path: Path, mode: str
) -> None:
    path = tmp_path / f"exploration-{mode}.mcap"
    trial = exploration.explore("10mm", mode, seed=0, keep_run=True, log=path)
    assert trial.run is not None
    assert_contacts_are_the_taps(path, trial.run, by="detectors")
    # Every press of these runs starts on the watched detector (ds, bit 3) as it fires.
    assert all(values["detectors_fired"] & 0b1000 for _, values in events_of(path, "contact"))


def test_touch_taps_have_one_contact_event_each_detected_by_the_observer(tmp_path: Path) -> None:
    path = tmp_path / "fast.mcap"
    trial = exploration.explore("20mm", "complete", seed=0, keep_run=True, log=path, protocol="fast")
    assert trial.run is not None
    assert_contacts_are_the_taps(path, trial.run, by="observer")


def test_an_exploration_without_an_object_logs_no_contact(tmp_path: Path) -> None:
    path = tmp_path / "free.mcap"
    config = exploration.config_for("20mm", "complete", seed=0).updated({"exploration": {"points": 2}})
    run = antenna.Twin(config).run(60.0, explore=True, log=path)
    assert not np.asarray(run.truth["contact_active"]).any(), "nothing to touch"
    assert run.report["missed"] == [0, 1] and not run.taps
    assert events_of(path, "contact") == []
    # The detectors fire on the swinging beam all the same, and are logged as what they are.
    assert np.asarray(run.states["detector_latched"]).any()
    assert events_of(path, "detector_latched")


def test_a_45_degree_move_under_motor_control_only_logs_no_contact(tmp_path: Path) -> None:
    path = tmp_path / "move.mcap"
    twin = antenna.Twin(antenna.Config().updated({"control": {"mode": "motor_only"}}))
    ticks = round(MOVE_RUN_S / twin.tick_s)
    reference = antenna.joint_move([0.0, 0.0], [MOVE_RAD, 0.0], MOVE_S, ticks, MOVE_START_S, twin.tick_s)
    run = twin.run(reference=reference, log=path)
    assert not np.asarray(run.truth["contact_active"]).any(), "nothing to touch"
    assert np.asarray(run.states["detector_latched"]).any(), "the ringing beam latches a detector"
    assert events_of(path, "contact") == []
    assert events_of(path, "detector_latched")
