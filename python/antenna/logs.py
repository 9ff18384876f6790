"""Reading the antenna's MCAP logs with the official ``mcap`` reader.

A log (written by ``antenna run --record``, ``antenna record`` or ``Twin.run(log=...)``) holds
the channel ``/antenna/state`` (one :class:`AntennaState` per tick, CDR with a ``ros2msg``
schema), ``/antenna/events`` (JSON with a JSON Schema) and the metadata ``antenna`` (software
version, configuration TOML, backend, start time).

:func:`read_log` reads a log linearly, so a file cut short (a crash, a full disk) is read up
to its last whole chunk; chunks are closed every second, so at most the last second is lost.

>>> log = read_log("run.mcap")  # doctest: +SKIP
>>> log["/antenna/state"]["tip_angles_rad"].shape  # doctest: +SKIP
(600000, 2)
"""

from __future__ import annotations

import ctypes
import json
import re
import struct
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from mcap.exceptions import McapError
from mcap.reader import breakup_chunk  # type: ignore[attr-defined]
from mcap.records import Channel, Chunk, DataEnd, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from antenna import _engine
from antenna._engine import Config
from antenna.ipc import STATE_VERSION, AntennaState, LayoutMismatch

__all__ = [
    "Log",
    "read_log",
    "write_runs",
    "state_dtype",
    "state_message_definition",
    "STATE_TOPIC",
    "EVENTS_TOPIC",
]

STATE_TOPIC = "/antenna/state"
EVENTS_TOPIC = "/antenna/events"
STATE_SCHEMA_NAME = "antenna_msgs/msg/AntennaState"
CDR_HEADER = b"\x00\x01\x00\x00"
_ROS2 = {ctypes.c_double: "float64", ctypes.c_uint64: "uint64", ctypes.c_uint32: "uint32"}
# ROS 2 primitives <-> numpy, for the twin's recordings (``write_runs``).
_ROS2_NUMPY = {
    "float64": "<f8",
    "int64": "<i8",
    "uint64": "<u8",
    "uint32": "<u4",
    "int32": "<i4",
    "bool": "u1",
    "uint8": "u1",
}
_NUMPY_ROS2 = {"f": "float64", "i": "int64", "u": "uint64", "b": "bool"}


def state_dtype() -> np.dtype[Any]:
    """The numpy structured dtype of one state (the ctypes structure's layout)."""
    return np.dtype(AntennaState)


def state_message_definition() -> str:
    """The ROS 2 message definition a log of this version carries for its states."""
    lines = []
    for name, ctype in AntennaState._fields_:
        if issubclass(ctype, ctypes.Array):
            lines.append(f"{_ROS2[ctype._type_]}[{ctype._length_}] {name}")
        else:
            lines.append(f"{_ROS2[ctype]} {name}")
    return "\n".join(lines) + "\n"


@dataclass
class Log(Mapping[str, dict[str, npt.NDArray[Any]]]):
    """A log read back: each channel (by topic) as a dict of numpy arrays.

    ``/antenna/state`` has one array per field of :class:`AntennaState` (shape (n,) or (n, k))
    and ``log_time_ns``; ``/antenna/events`` has ``log_time_ns``, ``tick``, ``time_s``,
    ``kind``, ``detail`` and ``values`` (dicts); any other channel has ``log_time_ns`` and
    ``data`` (the raw bytes, or the decoded JSON for a JSON channel).
    """

    channels: dict[str, dict[str, npt.NDArray[Any]]]
    metadata: dict[str, dict[str, str]]
    schemas: dict[str, tuple[str, str]]
    whole_chunks: int
    truncated: str | None = None
    _raw_states: npt.NDArray[Any] = field(default_factory=lambda: np.zeros(0, dtype=state_dtype()))

    def __getitem__(self, topic: str) -> dict[str, npt.NDArray[Any]]:
        return self.channels[topic]

    def __iter__(self) -> Iterator[str]:
        return iter(self.channels)

    def __len__(self) -> int:
        return len(self.channels)

    @property
    def states(self) -> npt.NDArray[Any]:
        """The states as one structured array."""
        return self._raw_states

    @property
    def config(self) -> Config:
        """The run's configuration, from the log's metadata."""
        return Config.from_toml(self.metadata["antenna"]["config_toml"])

    def frame(self, topic: str = STATE_TOPIC) -> Any:
        """The channel as a pandas DataFrame (array fields become columns NAME_0, NAME_1, ...).
        Needs pandas."""
        try:
            import pandas as pd  # type: ignore[import-untyped]
        except ImportError as e:
            raise ImportError("Log.frame needs pandas: pip install pandas") from e
        columns: dict[str, Any] = {}
        for name, values in self.channels[topic].items():
            if values.ndim == 2:
                for k in range(values.shape[1]):
                    columns[f"{name}_{k}"] = values[:, k]
            else:
                columns[name] = values
        return pd.DataFrame(columns)


def _decode_states(payloads: list[bytes], path: str) -> npt.NDArray[Any]:
    dtype = state_dtype()
    expected = len(CDR_HEADER) + dtype.itemsize
    for p in payloads[:1]:
        if len(p) != expected or not p.startswith(CDR_HEADER):
            raise LayoutMismatch(f"{path}: a state of {len(p)} bytes; this package reads {expected}")
    body = b"".join(p[len(CDR_HEADER) :] for p in payloads)
    if len(body) != dtype.itemsize * len(payloads):
        raise LayoutMismatch(f"{path}: states of differing sizes")
    states = np.frombuffer(body, dtype=dtype)
    if len(states) and np.any(states["version"] != STATE_VERSION):
        raise LayoutMismatch(f"{path}: state version {states['version'][0]}, this package reads {STATE_VERSION}")
    torn = np.flatnonzero(states["sequence"] != states["sequence_check"])
    if len(torn):
        raise LayoutMismatch(f"{path}: {len(torn)} torn states, the first at index {torn[0]}")
    return states


def read_log(path: str | PathLike[str]) -> Log:
    """Read an antenna log (whole, or up to the last whole chunk of a truncated one).

    Raises LayoutMismatch if its states are of another version than this package's, and
    LogError if the file is not MCAP at all."""
    path = str(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    metadata: dict[str, dict[str, str]] = {}
    payloads: dict[int, list[bytes]] = {}
    times: dict[int, list[int]] = {}
    whole_chunks = 0
    truncated: str | None = "the file ends before its data-end record"
    with open(path, "rb") as f:
        try:
            reader = StreamReader(f, skip_magic=False, emit_chunks=True, validate_crcs=True)
            records = reader.records
            for record in records:
                if isinstance(record, Chunk):
                    # A chunk is taken whole or not at all (its records arrive only once it is).
                    inner = breakup_chunk(record, validate_crc=True)
                    whole_chunks += 1
                    for r in inner:
                        _take(r, schemas, channels, metadata, payloads, times)
                elif isinstance(record, DataEnd):
                    truncated = None
                    break
                else:
                    _take(record, schemas, channels, metadata, payloads, times)
        except McapError as e:
            if not whole_chunks and not metadata:
                raise _engine.LogError(f"{path}: not a readable MCAP file: {e}") from e
            truncated = f"{type(e).__name__}: {e}"
        except (EOFError, ValueError, OSError, struct.error) as e:
            # The reader meets the cut inside a record.
            truncated = f"{type(e).__name__}: {e}"
    out: dict[str, dict[str, npt.NDArray[Any]]] = {}
    raw_states = np.zeros(0, dtype=state_dtype())
    schema_of: dict[str, tuple[str, str]] = {}
    for cid, channel in channels.items():
        schema = schemas.get(channel.schema_id)
        schema_of[channel.topic] = (schema.name, schema.encoding) if schema else ("", "")
        data = payloads.get(cid, [])
        log_time = np.array(times.get(cid, []), dtype=np.uint64)
        if channel.topic == STATE_TOPIC:
            if schema is None or schema.name != STATE_SCHEMA_NAME:
                raise LayoutMismatch(f"{path}: {STATE_TOPIC} has schema {schema and schema.name!r}")
            if schema.data.decode() != state_message_definition():
                version = metadata.get("antenna", {}).get("state_version", "?")
                raise LayoutMismatch(
                    f"{path}: its states are version {version} with another layout; this package reads "
                    f"version {STATE_VERSION}"
                )
            raw_states = _decode_states(data, path)
            columns: dict[str, npt.NDArray[Any]] = {"log_time_ns": log_time}
            for name in raw_states.dtype.names or ():
                columns[name] = np.ascontiguousarray(raw_states[name])
            out[channel.topic] = columns
        elif channel.message_encoding == "cdr" and schema is not None and schema.encoding == "ros2msg":
            layout = _dtype_of_definition(schema.data.decode())
            if layout is None:
                out[channel.topic] = {"log_time_ns": log_time, "data": np.array(data, dtype=object)}
                continue
            dtype, bools = layout
            rows = np.frombuffer(b"".join(d[len(CDR_HEADER) : len(CDR_HEADER) + dtype.itemsize] for d in data), dtype)
            columns = {"log_time_ns": log_time}
            for name in dtype.names or ():
                values = np.ascontiguousarray(rows[name])
                columns[name] = values.astype(bool) if name in bools else values
            out[channel.topic] = columns
        elif channel.message_encoding == "json":
            decoded = [json.loads(d) for d in data]
            if channel.topic == EVENTS_TOPIC:
                out[channel.topic] = {
                    "log_time_ns": log_time,
                    "tick": np.array([e["tick"] for e in decoded], dtype=np.uint64),
                    "time_s": np.array([e["time_s"] for e in decoded], dtype=np.float64),
                    "kind": np.array([e["kind"] for e in decoded], dtype=object),
                    "detail": np.array([e["detail"] for e in decoded], dtype=object),
                    "values": np.array([e.get("values", {}) for e in decoded], dtype=object),
                }
            else:
                out[channel.topic] = {"log_time_ns": log_time, "data": np.array(decoded, dtype=object)}
        else:
            out[channel.topic] = {"log_time_ns": log_time, "data": np.array(data, dtype=object)}
    return Log(out, metadata, schema_of, whole_chunks, truncated, raw_states)


def _dtype_of_definition(definition: str) -> tuple[np.dtype[Any], set[str]] | None:
    """The numpy dtype of a ROS 2 message of fixed-size primitives, naturally aligned without
    padding (as ``write_runs`` lays it out), and its bool fields; None for anything else."""
    fields: list[tuple[str, str, tuple[int, ...]]] = []
    bools: set[str] = set()
    offset = 0
    for line in definition.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        kind, name = line.split()[:2]
        count = 1
        if kind.endswith("]"):
            kind, _, n = kind[:-1].partition("[")
            if not n.isdigit():
                return None
            count = int(n)
        if kind not in _ROS2_NUMPY:
            return None
        if kind == "bool":
            bools.add(name)
        size = np.dtype(_ROS2_NUMPY[kind]).itemsize
        if offset % size:
            return None  # CDR would pad here: not one of ours
        fields.append((name, _ROS2_NUMPY[kind], (count,) if count > 1 else ()))
        offset += size * count
    return (np.dtype(fields), bools) if fields else None


def _columns(run: Mapping[str, Any], prefix: str = "") -> dict[str, npt.NDArray[Any]]:
    flat: dict[str, npt.NDArray[Any]] = {}
    for key, value in run.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat |= _columns(value, f"{name}_")
        elif isinstance(value, np.ndarray) and value.dtype.kind in _NUMPY_ROS2 and value.ndim in (1, 2):
            flat[name] = value
    return flat


def _write_columns(
    writer: Any, topic: str, message: str, columns: dict[str, npt.NDArray[Any]], times_s: npt.NDArray[Any]
) -> None:
    """One message per row of ``columns`` on ``topic``, CDR with a ROS 2 schema made from them."""
    n = len(times_s)
    columns = {k: v for k, v in columns.items() if len(v) == n and (v.ndim == 1 or v.shape[1] > 0)}
    # 8-byte fields first, then the bytes: no padding, so the rows are their CDR bodies.
    order = sorted(columns, key=lambda k: -columns[k].dtype.itemsize)
    fields, lines = [], []
    for k in order:
        v = columns[k]
        ros = _NUMPY_ROS2[v.dtype.kind]
        base = _ROS2_NUMPY[ros]
        shape = (v.shape[1],) if v.ndim == 2 else ()
        fields.append((k, base, shape))
        lines.append(f"{ros}[{shape[0]}] {k}" if shape else f"{ros} {k}")
    dtype = np.dtype(fields)
    rows = np.zeros(n, dtype)
    for k in order:
        rows[k] = columns[k]
    definition = ("\n".join(lines) + "\n").encode()
    schema = writer.register_schema(f"antenna_msgs/msg/{message}", "ros2msg", definition)
    channel = writer.register_channel(topic, "cdr", schema)
    _write_rows(writer, channel, rows.tobytes(), dtype.itemsize, times_s)


def _write_rows(writer: Any, channel: int, raw: bytes, size: int, times_s: npt.NDArray[Any]) -> None:
    for i in range(len(times_s)):
        t = int(round(float(times_s[i]) * 1e9))
        writer.add_message(channel, log_time=t, data=CDR_HEADER + raw[i * size : (i + 1) * size], publish_time=t)


def _message_name(name: str) -> str:
    # ROS 2 message names are CamelCase letters and digits.
    return "".join(part.capitalize() for part in re.split(r"[^A-Za-z0-9]+", name) if part)


def write_runs(
    path: str | PathLike[str],
    runs: Mapping[str, _engine.Run | Mapping[str, Any]],
    config: Config | None = None,
    description: str = "",
) -> Path:
    """Write runs to one MCAP log, one message per tick, with the configuration as metadata.

    An engine's run (a :class:`antenna.Run`) goes on ``/NAME/state`` (its ``AntennaState``
    sequence, with the schema the robot's logs carry) and ``/NAME/truth`` (the twin's truth
    beside it); a twin's open-loop recording (the dict ``Twin.run_voltages`` and
    ``Twin.run_prescribed`` return, which has ``time_s``) on ``/twin/NAME``. Both are CDR with a
    ROS 2 schema (Foxglove plots them); :func:`read_log` reads them back as the same arrays.
    Returns the path."""
    from mcap.writer import CompressionType, Writer

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        writer = Writer(f, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        writer.start(profile="", library=f"antenna {_engine.__version__}")
        meta = {"software_version": _engine.__version__, "description": description}
        if config is not None:
            meta["config_toml"] = config.to_toml()
        writer.add_metadata("antenna", meta)
        definition = state_message_definition().encode()
        state_schema = None
        for name, run in runs.items():
            if isinstance(run, _engine.Run):
                states = run.states
                if state_schema is None:
                    state_schema = writer.register_schema(STATE_SCHEMA_NAME, "ros2msg", definition)
                channel = writer.register_channel(f"/{name}/state", "cdr", state_schema)
                _write_rows(writer, channel, states.tobytes(), states.dtype.itemsize, states["time_s"])
                if run.truth is not None and "time_s" in run.truth:
                    truth = _columns(run.truth)
                    _write_columns(writer, f"/{name}/truth", "Truth" + _message_name(name), truth, run.truth["time_s"])
                continue
            columns = _columns(run)
            if "time_s" not in columns:
                raise _engine.InputError(f"the recording {name!r} has no time_s to stamp its messages with")
            _write_columns(writer, f"/twin/{name}", "Twin" + _message_name(name), columns, columns["time_s"])
        writer.finish()  # type: ignore[no-untyped-call]
    return Path(path)


def _take(
    record: Any,
    schemas: dict[int, Schema],
    channels: dict[int, Channel],
    metadata: dict[str, dict[str, str]],
    payloads: dict[int, list[bytes]],
    times: dict[int, list[int]],
) -> None:
    if isinstance(record, Schema):
        schemas[record.id] = record
    elif isinstance(record, Channel):
        channels[record.id] = record
    elif isinstance(record, Message):
        payloads.setdefault(record.channel_id, []).append(record.data)
        times.setdefault(record.channel_id, []).append(record.log_time)
    elif isinstance(record, Metadata):
        metadata[record.name] = dict(record.metadata)
