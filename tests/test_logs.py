"""MCAP logs read back with the official ``mcap`` reader: every tick of a ten-minute run, the
schemas decoding, a log cut anywhere read up to its last whole chunk, and recovery."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import antenna
from antenna import exploration
from antenna.logs import EVENTS_TOPIC, STATE_TOPIC, read_log, state_message_definition


@pytest.fixture(scope="module")
def ten_minutes(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("logs") / "ten-minutes.mcap"
    # The robot's runner on the twin, simulated clock; nothing kept in memory but the log.
    run = antenna.Twin().run(600.0, truth=[], log=path)
    assert run.report["ticks"] == 600_000 and run.report["fault"] is None
    assert run.log is not None and run.log["states"] == 600_000 and run.log["lost_samples"] == 0
    return path


def test_a_ten_minute_run_has_every_tick_in_the_official_reader(ten_minutes: Path) -> None:
    decoder = DecoderFactory()
    count, sequences, decoded = 0, [], []
    with ten_minutes.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        for schema, channel, message in reader.iter_messages(topics=[STATE_TOPIC]):
            assert channel.message_encoding == "cdr" and schema is not None and schema.encoding == "ros2msg"
            if count % 1000 == 0:
                decode = decoder.decoder_for(channel.message_encoding, schema)
                assert decode is not None
                decoded.append(decode(message.data))
            sequences.append(message.sequence)
            count += 1
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert count == 600_000
    assert sequences == list(range(600_000))
    assert metadata["antenna"]["state_version"] == str(antenna.ipc.STATE_VERSION)
    assert antenna.Config.from_toml(metadata["antenna"]["config_toml"]).to_dict() == antenna.Config().to_dict()
    # The ROS 2 decoding of the schema agrees with the numpy reading of the same bytes.
    log = read_log(ten_minutes)
    state = log[STATE_TOPIC]
    assert log.truncated is None and len(state["tick"]) == 600_000
    assert np.array_equal(state["tick"], np.arange(600_000))
    for k, m in enumerate(decoded):
        assert m.tick == state["tick"][1000 * k]
        assert list(m.encoder_rad) == list(state["encoder_rad"][1000 * k])
        assert list(m.detector_latched_tick) == list(state["detector_latched_tick"][1000 * k])
    # Chunks at least every second: a crash loses at most one.
    assert log.whole_chunks >= 599


def test_a_log_cut_anywhere_is_read_to_its_last_whole_chunk_and_recovered(tmp_path: Path) -> None:
    full = tmp_path / "explore.mcap"
    exploration.explore("20mm", "complete", seed=0, log=full)
    whole = read_log(full)
    n = len(whole.states)
    data = full.read_bytes()
    rng = np.random.default_rng(7)
    counts = []
    for cut in sorted(rng.integers(8, len(data), 40)):
        part = tmp_path / "part.mcap"
        part.write_bytes(data[:cut])
        log = read_log(part)
        assert log.truncated is not None
        got = len(log.states)
        assert log.states.tobytes() == whole.states[:got].tobytes()
        counts.append(got)
        if cut % 3 == 0 and got:
            out = tmp_path / "recovered.mcap"
            report = antenna._engine.recover_log(part, out)
            assert report["states"] == got
            back = read_log(out)
            assert back.truncated is None and back.states.tobytes() == log.states.tobytes()
            with out.open("rb") as f:  # and the official reader takes it whole, with its summary
                assert make_reader(f).get_summary() is not None
    # The reading stops at the last whole chunk: a cut anywhere inside a chunk reads as a cut at
    # its start, and no chunk holds more than a second (1001 ticks).
    ends = _chunk_ends(data)
    at_ends = [len(read_log_bytes(data[:e], tmp_path).states) for e in ends]
    assert all(0 < b - a <= 1001 for a, b in zip([0, *at_ends], at_ends, strict=False))
    for k in range(1, min(6, len(ends))):
        middle = (ends[k - 1] + ends[k]) // 2
        assert len(read_log_bytes(data[:middle], tmp_path).states) == at_ends[k - 1]
    assert max(counts) <= n
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(antenna.LogError):
        read_log(tmp_path / "junk.mcap")


def read_log_bytes(data: bytes, folder: Path) -> antenna.logs.Log:
    path = folder / "prefix.mcap"
    path.write_bytes(data)
    return read_log(path)


def _chunk_ends(data: bytes) -> list[int]:
    """The end offsets of the chunk records, walking MCAP's opcode / length framing."""
    ends, at = [], 8
    while at + 9 <= len(data):
        opcode, length = data[at], int.from_bytes(data[at + 1 : at + 9], "little")
        at += 9 + length
        if opcode == 0x06:
            ends.append(at)
        if opcode == 0x0F:
            break
    return ends


def test_events_decode_with_their_schema_and_the_frame_has_every_field(tmp_path: Path) -> None:
    path = tmp_path / "explore.mcap"
    trial = exploration.explore("20mm", "complete", seed=1, log=path)
    log = read_log(path)
    events = log[EVENTS_TOPIC]
    assert log.schemas[EVENTS_TOPIC] == ("antenna.Event", "jsonschema")
    with path.open("rb") as f:
        reader = make_reader(f)
        for schema, _, message in reader.iter_messages(topics=[EVENTS_TOPIC]):
            required = json.loads(schema.data)["required"]
            event = json.loads(message.data)
            assert all(key in event for key in required)
    taps = [v for k, v in zip(events["kind"], events["values"], strict=True) if k == "tap"]
    assert len(taps) == len(trial.z_mm)
    # Each tap event carries the engine's point, as the exploration reported it.
    for event, point in zip(taps, trial.points_m, strict=True):
        assert np.allclose(event["point_m"], point, equal_nan=True)
    assert log[STATE_TOPIC]["taps"][-1] == len(trial.z_mm)
    pd = pytest.importorskip("pandas")
    frame = log.frame()
    assert isinstance(frame, pd.DataFrame) and len(frame) == len(log.states)
    assert {"tick", "encoder_rad_0", "encoder_rad_1", "tip_position_m_2"} <= set(frame.columns)
    assert log.config.to_dict()["exploration"]["height_step_m"] == pytest.approx(0.02)


def test_a_log_of_another_state_layout_is_refused(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "older.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        schema = w.register_schema("antenna_msgs/msg/AntennaState", "ros2msg", b"uint32 version\nuint64 tick\n")
        channel = w.register_channel(STATE_TOPIC, "cdr", schema)
        w.add_message(channel, log_time=0, data=b"\x00\x01\x00\x00" + bytes(16), publish_time=0)
        w.finish()
    with pytest.raises(antenna.ipc.LayoutMismatch, match="layout"):
        read_log(path)
    assert state_message_definition().startswith("uint32 version\nuint32 control_mode\nuint32 reference_source\n")


def test_runs_are_logged_and_read_back_as_the_same_arrays(tmp_path: Path) -> None:
    from antenna import control
    from antenna.logs import write_runs

    run = control.move("azimuthal", "complete").run
    twin = antenna.Twin()
    chirp = twin.run_voltages(np.full((50, 2), 0.3))
    runs = {"azimuthal complete": run, "open loop": chirp}
    path = write_runs(tmp_path / "runs" / "move.mcap", runs, antenna.Config(), "a move")
    log = read_log(path)
    # The engine's states, with the robot's schema, and the twin's truth beside them.
    states = log["/azimuthal complete/state"]
    for key in ("time_s", "encoder_rad", "voltage_v", "tick", "detector_fired"):
        assert np.array_equal(states[key], run.states[key]) and states[key].dtype == run.states[key].dtype, key
    truth = log["/azimuthal complete/truth"]
    for key in ("time_s", "tip_position_m", "tick", "contact_active"):
        assert np.array_equal(truth[key], run.truth[key]) and truth[key].dtype == run.truth[key].dtype, key
    back = log["/twin/open loop"]
    for key in ("time_s", "encoder_rad", "tick"):
        assert np.array_equal(back[key], chirp[key]), key
    assert log.truncated is None and log.metadata["antenna"]["description"] == "a move"
    with path.open("rb") as f:  # Foxglove's decoder reads the same values
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, _, m in reader.iter_decoded_messages(topics=["/azimuthal complete/state"]):
            assert list(m.encoder_rad) == list(run.states["encoder_rad"][0]) and m.tick == run.states["tick"][0]
            break
