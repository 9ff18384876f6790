"""Reading the antenna's MCAP logs with the official ``mcap`` reader.

A log (written by ``antenna run --record``, ``antenna record``, ``Twin.explore(log=...)`` or
:func:`antenna.run_engine`) holds the channel ``/antenna/state`` (one :class:`AntennaState`
per tick, CDR with a ``ros2msg`` schema), ``/antenna/events`` (JSON with a JSON Schema) and
the metadata ``antenna`` (software version, configuration TOML, backend, start time).

:func:`read_log` reads a log linearly, so a file cut short (a crash, a full disk) is read up
to its last whole chunk; chunks are closed every second, so at most the last second is lost.

>>> log = read_log("run.mcap")  # doctest: +SKIP
>>> log["/antenna/state"]["tip_angles_rad"].shape  # doctest: +SKIP
(600000, 2)
"""

from __future__ import annotations

import ctypes
import json
import struct
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from os import PathLike
from typing import Any

import numpy as np
import numpy.typing as npt
from mcap.exceptions import McapError
from mcap.reader import breakup_chunk  # type: ignore[attr-defined]
from mcap.records import Channel, Chunk, DataEnd, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from antenna._engine import Config
from antenna.ipc import STATE_VERSION, AntennaState, LayoutMismatch

__all__ = ["Log", "read_log", "state_dtype", "state_message_definition", "STATE_TOPIC", "EVENTS_TOPIC"]

STATE_TOPIC = "/antenna/state"
EVENTS_TOPIC = "/antenna/events"
STATE_SCHEMA_NAME = "antenna_msgs/msg/AntennaState"
CDR_HEADER = b"\x00\x01\x00\x00"
_ROS2 = {ctypes.c_double: "float64", ctypes.c_uint64: "uint64", ctypes.c_uint32: "uint32"}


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
    ValueError if the file is not MCAP at all."""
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
                raise ValueError(f"{path}: not a readable MCAP file: {e}") from e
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
