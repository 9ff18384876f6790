"""MCAP logs read back: every tick of a ten-minute run in the official ``mcap`` reader, the
schemas decoding, a log cut anywhere read up to its last whole chunk, recovery, and damaged logs
(bits flipped, bytes overwritten, chunks copied or removed) read as the Rust reader reads them,
every intact chunk kept and nothing raised but LogError."""

from __future__ import annotations

import json
import os
import subprocess
import sys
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
    for cut in sorted(rng.integers(8, len(data), 20)):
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
    # its start, and no chunk holds more than a second (1001 ticks). Every chunk's span from its
    # header; the cuts at the first chunks' ends read back (each a whole read of the prefix).
    ends = _chunk_ends(data)
    assert len(ends) > 20 and all(last - first <= 10**9 for first, last in _chunk_spans_ns(data))
    at_ends = [len(read_log_bytes(data[:e], tmp_path).states) for e in ends[:10]]
    assert all(0 < b - a <= 1001 for a, b in zip([0, *at_ends], at_ends, strict=False))
    assert len(read_log_bytes(data[: ends[-1]], tmp_path).states) == n
    for k in range(1, 6):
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


def _chunk_spans_ns(data: bytes) -> list[tuple[int, int]]:
    """Each chunk's first and last message log time, from its record's header."""
    spans, at = [], 8
    while at + 9 <= len(data):
        opcode, length = data[at], int.from_bytes(data[at + 1 : at + 9], "little")
        if opcode == 0x06:
            first, last = (int.from_bytes(data[at + 9 + 8 * i : at + 17 + 8 * i], "little") for i in (0, 1))
            spans.append((first, last))
        if opcode == 0x0F:
            break
        at += 9 + length
    return spans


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
    assert {"tick", "encoder_rad_0", "encoder_rad_1", "tip_position_m_z"} <= set(frame.columns)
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
    fields = "std_msgs/Header header\nuint32 version\nuint32 control_mode\nuint32 reference_source\n"
    assert fields in state_message_definition()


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
        # The run's 3D scene, at 50 Hz of its time and at its last state, as the logs draw it.
        scenes = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/azimuthal complete/scene"])]
    n = len(run.states)
    assert len(scenes) == -(-n // 20) + (1 if (n - 1) % 20 else 0)
    by_tick = {int(t): k for k, t in enumerate(run.states["tick"])}
    for m in scenes:
        beam = m.entities[0]
        assert beam.id == "beam" and [e.id for e in m.entities][-1] == "objects"
        k = by_tick[int({kv.key: kv.value for kv in beam.metadata}["tick"])]
        tip = beam.lines[0].points[-1]
        assert np.allclose([tip.x, tip.y, tip.z], run.states["tip_position_m"][k], atol=1e-9)
    assert int({kv.key: kv.value for kv in scenes[-1].entities[0].metadata}["tick"]) == run.states["tick"][-1]


@pytest.fixture(scope="module")
def twelve_chunks(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("damaged") / "twelve-seconds.mcap"
    antenna.Twin().run(12.0, truth=[], log=path)
    return path


def _chunk_spans(data: bytes) -> list[tuple[int, int]]:
    """The chunk records' (start, end), walking MCAP's opcode / length framing."""
    spans, at = [], 8
    while at + 9 <= len(data):
        opcode, length = data[at], int.from_bytes(data[at + 1 : at + 9], "little")
        if opcode == 0x06:
            spans.append((at, at + 9 + length))
        if opcode == 0x0F:
            break
        at += 9 + length
    return spans


def _same_reading(path: Path) -> antenna.logs.Log | None:
    """Python's reading of ``path``, held to the Rust reader's: the same states, chunks, damaged
    records and cut; None when both refuse it (Python with LogError and nothing else)."""
    try:
        rust = antenna._engine.log_contents(path)
    except antenna.LogError:
        with pytest.raises(antenna.LogError):
            read_log(path)
        return None
    log = read_log(path)
    assert log.states.tobytes() == rust["states"]
    assert log.whole_chunks == rust["whole_chunks"]
    assert (len(log[EVENTS_TOPIC]["tick"]) if EVENTS_TOPIC in log else 0) == rust["events"]
    assert [d.offset for d in log.damaged] == [d["offset"] for d in rust["damaged"]]
    # The decompressors' words differ (and which of their checks fails first); the rest agree.
    decompression = {"undecodable", "size_mismatch", "bad_crc"}
    for mine, theirs in zip(log.damaged, rust["damaged"], strict=True):
        assert (mine.opcode, mine.resumed_at) == (theirs["opcode"], theirs["resumed_at"])
        if mine.kind not in decompression or theirs["kind"] not in decompression:
            assert (mine.kind, mine.reason) == (theirs["kind"], theirs["reason"])
    assert log.truncated == rust["truncated"]
    return log


def _mutated(data: bytes, spans: list[tuple[int, int]], rng: np.random.Generator) -> tuple[bytes, set[int]]:
    """A damaged copy of ``data`` and the chunks (by index) whose bytes it leaves as they were."""
    out = bytearray(data)
    touched: set[int] = set()

    def hit(at: int, n: int = 1) -> None:
        touched.update(k for k, (a, b) in enumerate(spans) if at < b and at + n > a)

    kind = rng.integers(0, 6)
    if kind == 0:  # 1-8 flipped bits
        for at in rng.integers(0, len(out), rng.integers(1, 9)):
            out[at] ^= 1 << int(rng.integers(0, 8))
            hit(int(at))
    elif kind == 1:  # a run of bytes overwritten
        at, n = int(rng.integers(0, len(out))), int(rng.integers(1, 2048))
        out[at : at + n] = rng.integers(0, 256, len(out[at : at + n]), dtype=np.uint8).tobytes()
        hit(at, n)
    elif kind == 2:  # a chunk's header hit (its length, sizes, CRC)
        a, b = spans[int(rng.integers(0, len(spans)))]
        at = a + int(rng.integers(1, 53))
        out[at] ^= 1 << int(rng.integers(0, 8))
        hit(at)
    elif kind == 3:  # cut, with a bit flipped before the cut
        cut = int(rng.integers(8, len(out)))
        at = int(rng.integers(0, cut))
        out[at] ^= 0x10
        hit(at)
        del out[cut:]
        touched.update(k for k, (a, b) in enumerate(spans) if b > cut)
    else:  # a chunk copied after itself or removed (offsets shift: only the copy rule is checked)
        k = int(rng.integers(0, len(spans)))
        a, b = spans[k]
        out[b:b] = out[a:b] if kind == 4 else b""
        if kind == 5:
            del out[a:b]
            touched.add(k)
        touched.add(-1)  # the summary's offsets no longer hold
    return bytes(out), touched


def test_a_damaged_log_is_read_by_python_as_by_rust_and_keeps_every_intact_chunk(
    twelve_chunks: Path, tmp_path: Path
) -> None:
    data = twelve_chunks.read_bytes()
    spans = _chunk_spans(data)
    assert len(spans) >= 12
    whole = read_log(twelve_chunks)
    per_chunk = []
    for _, b in spans:  # the states each chunk holds: those of the file cut at its end, minus before
        per_chunk.append(len(read_log_bytes(data[:b], tmp_path).states))
    per_chunk = np.diff([0, *per_chunk]).tolist()
    rng = np.random.default_rng(16)
    damaged = 0
    for _ in range(40):
        mutated, touched = _mutated(data, spans, rng)
        path = tmp_path / "damaged.mcap"
        path.write_bytes(mutated)
        log = _same_reading(path)
        assert log is not None, "a damaged log with intact chunks is read, not refused"
        damaged += len(log.damaged)
        # The states read are the ones written, each once, and every intact chunk's are there.
        sequences = log["/antenna/state"]["sequence"] if len(log.states) else np.zeros(0, np.uint64)
        assert np.all(np.diff(sequences.astype(np.int64)) > 0)
        assert log.states.tobytes() == whole.states[sequences.astype(np.int64)].tobytes()
        summary_lost = -1 in touched or len(mutated) < len(data)
        if 0 not in touched or not summary_lost:  # the channels' definitions survived
            intact = sum(n for k, n in enumerate(per_chunk) if k not in touched)
            assert len(log.states) >= intact, (len(log.states), intact)
        assert mutated == data or log.damaged or log.truncated is not None
    assert damaged >= 30


def test_a_chunk_whose_opcode_reads_as_a_footer_is_skipped_by_python_as_by_rust(
    twelve_chunks: Path, tmp_path: Path
) -> None:
    data = bytearray(twelve_chunks.read_bytes())
    spans = _chunk_spans(bytes(data))
    data[spans[3][0] + 153] ^= 0x10  # a chunk damaged
    data[spans[4][0]] ^= 0x04  # the next one's opcode, 0x06, now a footer's 0x02
    data[spans[-1][1] + 40] ^= 0x01  # and the summary lost
    path = tmp_path / "footer-opcode.mcap"
    path.write_bytes(bytes(data))
    log = _same_reading(path)
    assert log is not None and "misplaced_footer" in [d.kind for d in log.damaged]
    later = read_log_bytes(bytes(twelve_chunks.read_bytes()[: spans[-1][1]]), tmp_path).states
    assert log.states[-1].tobytes() == later[-1].tobytes(), "the chunks after it are read"


def test_a_chunk_claiming_an_impossible_size_is_skipped_not_allocated(twelve_chunks: Path, tmp_path: Path) -> None:
    data = bytearray(twelve_chunks.read_bytes())
    a, _ = _chunk_spans(bytes(data))[2]
    data[a + 25 + 6] ^= 0x01  # the chunk's uncompressed size: one bit, 2.8e14 bytes
    path = tmp_path / "huge-claim.mcap"
    path.write_bytes(bytes(data))
    log = _same_reading(path)
    assert log is not None and [d.kind for d in log.damaged] == ["implausible_size"]
    assert log.damaged[0].offset == a and log.damaged[0].reason.startswith("it claims 2814749")
    assert "a chunk at byte" in antenna.describe_log(path)
    out = tmp_path / "recovered.mcap"
    report = antenna.recover_log(path, out)
    assert report["states"] == len(log.states) and report["damaged"][0]["kind"] == "implausible_size"
    assert read_log(out).states.tobytes() == log.states.tobytes()


def test_files_that_are_not_logs_raise_log_errors_and_absent_ones_storage_errors(tmp_path: Path) -> None:
    for name, junk in [("empty", b""), ("text", b"not a log"), ("opcodes", bytes([6]) * 5000)]:
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(junk)
        assert _same_reading(path) is None
    with pytest.raises(antenna.StorageError):
        read_log(tmp_path / "absent.mcap")


def test_a_device_or_a_fifo_is_refused_as_no_log_without_reading_or_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo.mcap"
    os.mkfifo(fifo)
    # /dev/zero has no end and a FIFO blocks whoever opens it: each would hang the reader.
    for path in [Path("/dev/zero"), fifo, tmp_path]:
        with pytest.raises(antenna.LogError, match="not a regular file"):
            read_log(path)
        with pytest.raises(antenna.LogError, match="not a regular file"):
            antenna.describe_log(path)


def test_a_run_whose_log_fails_keeps_its_results_and_says_why(tmp_path: Path) -> None:
    # A disk that fills during the run: the file may not grow past 64 KiB (in a child, with
    # SIGXFSZ ignored so that the write fails with EFBIG instead of killing it).
    code = f"""
import resource, signal, antenna
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (64 << 10, 64 << 10))
try:
    antenna.Twin().run(5.0, log={str(tmp_path / "full.mcap")!r})
except antenna.StorageError as e:
    print(len(e.run.states), e.run.log["error"], "|", e)
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    # The run went on to its end; the error carries it, and says where the log stopped and why.
    states, said = done.stdout.split(" ", 1)
    assert int(states) == 5000, done.stdout
    log, error = said.split(" | ")
    assert "the log stopped at tick" in error and "File too large" in error, error
    assert log in error, (log, error)
