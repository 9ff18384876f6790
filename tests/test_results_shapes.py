"""The engine's dict results have exactly the keys their types in ``antenna.results`` name (the
stubs promise them to a type checker; nothing else would notice a key renamed in Rust)."""

from __future__ import annotations

import types
import typing
from typing import Any, get_type_hints, is_typeddict

import numpy as np
import pytest
from mcap.reader import make_reader

import antenna
from antenna import _engine, results
from antenna.exploration import explore


def assert_shape(value: Any, kind: Any, where: str) -> None:
    """``value`` has the keys of the TypedDict ``kind`` (all required ones, no others), and so
    does every nested dict whose key's type is a TypedDict (or a list or an Optional of one)."""
    assert isinstance(value, dict), where
    keys = set(kind.__required_keys__) | set(kind.__optional_keys__)
    assert set(kind.__required_keys__) <= set(value) <= keys, (where, sorted(set(value) ^ keys))
    hints = get_type_hints(kind)
    for key, item in value.items():
        hint = hints[key]
        union = typing.get_origin(hint) in (typing.Union, types.UnionType)
        options = typing.get_args(hint) if union else (hint,)
        for option in options:
            if is_typeddict(option) and isinstance(item, dict):
                assert_shape(item, option, f"{where}.{key}")
            elif typing.get_origin(option) is list and item:
                (inner,) = typing.get_args(option)
                if is_typeddict(inner):
                    for k, each in enumerate(item):
                        assert_shape(each, inner, f"{where}.{key}[{k}]")


def test_the_controllers_and_designs_results_have_their_types_keys() -> None:
    twin = antenna.Twin(antenna.Config().updated({"simulation": {"elements": 20}}))
    assert_shape(twin.frame(), results.SensorFrame, "frame")
    controller = antenna.Controller()
    assert_shape(controller.step(np.zeros((2, 3)), [0.0, 0.0], [0.0, 0.0]), results.ControlStep, "step")
    assert_shape(controller.fractional_controller(), results.Lag, "fractional_controller")
    assert_shape(controller.integer_controller(), results.Lag, "integer_controller")
    assert_shape(controller.inner_gains(0), results.InnerGains, "inner_gains")
    assert_shape(antenna.inner_loop_gains(antenna.Config(), 1), results.InnerGains, "inner_loop_gains")
    assert_shape(controller.inner_discrete(1), results.InnerDiscrete, "inner_discrete")
    assert_shape(antenna.design_eq7(0.55, 60.0, 13.0), results.Design, "design_eq7")
    analysis = antenna.outer_loop_analysis()
    assert analysis["crossovers"] and analysis["closed_loop_modes"]
    assert_shape(analysis, results.LoopAnalysis, "outer_loop_analysis")
    assert_shape(antenna.fractional_discretisation("oustaloup"), results.Discretisation, "discretisation")
    both = antenna.fractional_discretisation("oustaloup", omegas=np.array([1.0, 10.0]), time_samples=10)
    assert {"ns_per_sample", "discrete", "exact"} <= set(both)
    assert_shape(both, results.Discretisation, "discretisation with responses")


def test_a_profile_with_a_groove_has_its_types_keys() -> None:
    points = np.array([[0.7, 0.0, 0.10 + 0.005 * k] for k in range(21)])
    points[9:12, 1] += 0.008  # a groove 8 mm deep along the sweep
    profile = _engine.profile(points, 1.0, 0.002)
    assert len(profile["grooves"]) == 1
    assert_shape(profile, results.Profile, "profile")


@pytest.fixture(scope="module")
def exploration(tmp_path_factory: pytest.TempPathFactory) -> tuple[antenna.Run, Any]:
    path = tmp_path_factory.mktemp("shapes") / "explore.mcap"
    trial = explore("20mm", keep_run=True, log=path)
    assert trial.run is not None
    return trial.run, path


def test_a_runs_report_taps_and_log_have_their_types_keys(exploration) -> None:
    run, _ = exploration
    assert_shape(run.report, results.RunReport, "report")
    assert run.taps and all(t["located"] is not None and t["truth"] is not None for t in run.taps)
    for k, tap in enumerate(run.taps):
        assert_shape(tap, results.Tap, f"taps[{k}]")
    assert_shape(run.log, results.LogSummary, "log")


def test_reading_recovering_and_replaying_a_damaged_log_have_their_types_keys(exploration, tmp_path) -> None:
    _, path = exploration
    raw = bytearray(path.read_bytes())
    # Inside the second chunk's compressed records (damage between chunks, in the message
    # indexes, costs no state and so stops no replay).
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) > 2
    chunk = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[1]
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    raw[middle : middle + 64] = b"\xff" * 64
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(raw)
    recovered = antenna.recover_log(damaged, tmp_path / "recovered.mcap")
    assert recovered["damaged"]
    assert_shape(recovered, results.RecoverReport, "recover_log")
    assert_shape(_engine.log_contents(damaged), results.LogContents, "log_contents")
    replayed = antenna.replay_log(damaged)
    assert replayed["stopped_at_gap"] is not None
    assert_shape(replayed, results.ReplayReport, "replay_log")
