"""The engine's objects and results answer in Python's own terms: they print what they are and
become pandas tables indexed by time."""

from __future__ import annotations

import numpy as np
import pytest

import antenna

pd = pytest.importorskip("pandas")


def test_the_engines_objects_print_what_they_are_not_an_address() -> None:
    twin = antenna.Twin(antenna.Config().updated({"simulation": {"elements": 20}}))
    twin.run_voltages(np.zeros((7, 2)))
    assert repr(twin) == "Twin(plant=FiniteElement, elements=20, objects=0, tick=7, time_s=0.007)"
    assert repr(antenna.Controller()) == 'Controller(mode="complete", fault=None, tick_s=0.001)'
    assert repr(antenna.ContactDetector()).startswith("ContactDetector(thresholds: r=0.0045 N m, dr=0.25 N m/s")
    estimator = antenna.BeamPositionEstimator(gravity_coefficient=0.25)
    assert repr(estimator) == 'BeamPositionEstimator(model="first_mode", gravity_coefficient=0.25)'
    assert "object at 0x" not in repr(antenna.BeamObserver())


def test_a_recording_prints_its_shapes_and_becomes_a_table_indexed_by_time() -> None:
    twin = antenna.Twin(antenna.Config().updated({"simulation": {"elements": 20}}))
    rec = twin.run_voltages(np.full((300, 2), 0.5), points=[0.2, 0.4])
    assert isinstance(rec, dict) and isinstance(rec, antenna.Recording)
    text = repr(rec)
    assert text.startswith("Recording(300 ticks, 0.001-0.300 s: ") and "tip_position_m (300, 3)" in text
    assert len(text) < 2000  # shapes, not values
    frame = rec.to_pandas()
    assert frame.index.name == "time_s" and len(frame) == 300
    np.testing.assert_array_equal(frame.index.to_numpy(), rec["time_s"])
    np.testing.assert_array_equal(frame["tip_position_m_z"].to_numpy(), rec["tip_position_m"][:, 2])
    np.testing.assert_array_equal(frame["encoder_rad_1"].to_numpy(), rec["encoder_rad"][:, 1])
    np.testing.assert_array_equal(frame["point_positions_m_1_x"].to_numpy(), rec["point_positions_m"][:, 1, 0])
    # The points' arc lengths describe the recording, not a tick.
    assert not any(c.startswith("point_arc_lengths_m") for c in frame.columns)


def test_a_run_and_its_log_become_tables_of_the_same_states(tmp_path) -> None:
    path = tmp_path / "hold.mcap"
    run = antenna.Twin().run(0.4, log=path)
    states = run.to_pandas()
    assert len(states) == len(run) == 400 and states.index.name == "time_s"
    np.testing.assert_array_equal(states["tick"].to_numpy(), run.states["tick"])
    np.testing.assert_array_equal(states["encoder_rad_1"].to_numpy(), run.states["encoder_rad"][:, 1])
    assert isinstance(run.truth, antenna.Recording)
    log = antenna.read_log(path)
    text = repr(log)
    assert text.startswith("Log(/antenna/state: 400, /antenna/events: ") and "0.000-0.399 s" in text
    assert len(text) < 300
    logged = log.to_pandas()
    np.testing.assert_array_equal(logged.index.to_numpy(), states.index.to_numpy())
    np.testing.assert_array_equal(logged["encoder_rad_0"].to_numpy(), states["encoder_rad_0"].to_numpy())
