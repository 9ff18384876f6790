"""Reading the antenna's MCAP logs (and writing the twin's runs to MCAP).

A log (written by ``antenna run --record``, ``antenna record`` or ``Twin.run(log=...)``) holds
the channel ``/antenna/state`` (one :class:`AntennaState` per tick behind a ``std_msgs/Header``,
CDR with a ``ros2msg`` schema), the standard ROS 2 messages ``/joint_states``,
``/antenna/wrench``, ``/tf`` and ``/tf_static`` (the same values; :func:`read_log` gives their
log times), the 3D scene ``/antenna/scene`` (``foxglove_msgs/msg/SceneUpdate`` at 50 Hz: the
beam of eq. (19) and, on the twin, the true beam, the contact and the objects, for Foxglove's 3D
panel), ``/antenna/events`` (JSON with a JSON Schema), the same events as ROS 2 log lines on
``/rosout`` (``rcl_interfaces/msg/Log``: a bag's only events) and the metadata ``antenna``
(software version, configuration TOML, backend, start time).

:func:`read_log` reads every chunk of a log that verifies, as the Rust reader does (see
``antenna._mcap_walk``): a file cut short (a crash, a full disk) is read up to its last whole
chunk (chunks are closed every second, so at most the last second is lost), and a damaged chunk
is skipped and reported in ``Log.damaged`` while every chunk after it is read.

Examples
--------
>>> log = read_log("run.mcap")  # doctest: +SKIP
>>> log["/antenna/state"]["tip_angles_rad"].shape  # doctest: +SKIP
(600000, 2)
"""

from __future__ import annotations

import ctypes
import json
import os
import re
import stat
import struct
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from antenna.extras import MissingExtra, require

try:
    # The official reader's records; zstandard decompresses the chunks (in _mcap_walk).
    import zstandard  # noqa: F401
    from mcap.records import Channel, Message, Metadata, Schema
except ModuleNotFoundError as _missing:
    raise MissingExtra("analysis", _missing.name or "mcap", "reading and writing logs in Python") from _missing

from antenna import _engine
from antenna import _mcap_walk as _walk
from antenna._engine import Config
from antenna._mcap_walk import DamagedRecord
from antenna.ipc import STATE_VERSION, AntennaState, LayoutMismatch

__all__ = [
    "Log",
    "DamagedRecord",
    "read_log",
    "write_runs",
    "state_dtype",
    "state_message_definition",
    "STATE_TOPIC",
    "EVENTS_TOPIC",
    "ROSOUT_TOPIC",
]

STATE_TOPIC = "/antenna/state"
EVENTS_TOPIC = "/antenna/events"
#: The events again, as ROS 2 log lines (``rcl_interfaces/msg/Log``, ``KIND: DETAIL``): a bag's
#: only events (it has no JSON channel).
ROSOUT_TOPIC = "/rosout"
ROSOUT_SCHEMA_NAME = "rcl_interfaces/msg/Log"
STATE_SCHEMA_NAME = "antenna_msgs/msg/AntennaState"
CDR_HEADER = b"\x00\x01\x00\x00"
#: The standard messages beside the state, and the 3D scene drawn from it: their values are the
#: state's, so only their log times are kept (decode them with ``mcap-ros2-support``).
STANDARD_TOPICS = frozenset({"/joint_states", "/antenna/wrench", "/tf", "/tf_static", "/antenna/scene"})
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
    """The numpy structured dtype of one state (the ctypes structure's layout).

    Returns
    -------
    numpy.dtype
        A structured dtype, field for field :class:`antenna.ipc.AntennaState`.
    """
    return np.dtype(AntennaState)


def state_message_definition() -> str:
    """The ROS 2 schema a log of this version carries for its states.

    Returns
    -------
    str
        ``antenna_msgs/msg/AntennaState`` as shipped in ``ros2/antenna_msgs`` (its codes as
        constants, a ``std_msgs/Header``, then one line per field of
        :class:`antenna.ipc.AntennaState`), followed by its dependencies as rosbag2 writes them.
    """
    return str(_engine.layouts()["AntennaState"]["ros2_schema"])


def _legacy_definition() -> str:
    """The definition logs of version 1 carry: the fields alone, without a header."""
    lines = []
    for name, ctype in AntennaState._fields_:
        if issubclass(ctype, ctypes.Array):
            lines.append(f"{_ROS2[ctype._type_]}[{ctype._length_}] {name}")
        else:
            lines.append(f"{_ROS2[ctype]} {name}")
    return "\n".join(lines) + "\n"


@dataclass(repr=False)
class Log(Mapping[str, dict[str, npt.NDArray[Any]]]):
    """A log read back: each channel (by topic) as a dict of numpy arrays.

    ``/antenna/state`` has one array per field of :class:`AntennaState` (shape (n,) or (n, k))
    and ``log_time_ns``; ``/antenna/events`` has ``log_time_ns``, ``tick``, ``time_s``,
    ``kind``, ``detail`` and ``values`` (dicts); ``/rosout`` has ``log_time_ns``, ``level``,
    ``name`` and ``msg`` (``KIND: DETAIL``); any other channel has ``log_time_ns`` and
    ``data`` (the raw bytes, or the decoded JSON for a JSON channel). A channel of CDR messages
    with a ROS 2 schema of fixed-size fields (the twin's recordings :func:`write_runs` writes)
    has one array per field and ``log_time_ns``.

    Parameters
    ----------
    channels : dict of str to dict of str to numpy.ndarray
        Per topic, its arrays by name, one entry per message; ``log_time_ns`` is each
        message's log time (ns, uint64).
    metadata : dict of str to dict of str to str
        The log's metadata records by name: ``antenna`` holds ``software_version`` and
        ``config_toml``, among others.
    schemas : dict of str to tuple of (str, str)
        Per topic, its schema's name and encoding (empty strings for a channel without one).
    whole_chunks : int
        How many chunks were read whole (their CRCs verified).
    truncated : str, optional
        How the file was cut short (it ends before its data-end record, or within a record);
        None when its data section is whole.
    damaged : list of DamagedRecord, optional
        The records skipped as damaged (most are chunks), by their offset in the file.

    Other Parameters
    ----------------
    _raw_states : numpy.ndarray, optional
        Private: the states as one structured array of :func:`state_dtype`, which
        :attr:`states` returns (empty when the log has none). :func:`read_log` fills it.
    """

    channels: dict[str, dict[str, npt.NDArray[Any]]]
    metadata: dict[str, dict[str, str]]
    schemas: dict[str, tuple[str, str]]
    whole_chunks: int
    truncated: str | None = None
    #: The records skipped as damaged (most are chunks), by their offset in the file.
    damaged: list[DamagedRecord] = field(default_factory=list)
    _raw_states: npt.NDArray[Any] = field(default_factory=lambda: np.zeros(0, dtype=state_dtype()), repr=False)

    def __getitem__(self, topic: str) -> dict[str, npt.NDArray[Any]]:
        return self.channels[topic]

    def __iter__(self) -> Iterator[str]:
        return iter(self.channels)

    def __len__(self) -> int:
        return len(self.channels)

    @property
    def states(self) -> npt.NDArray[Any]:
        """The states as one structured array (:func:`state_dtype`), one row per tick; empty when the
        log has no ``/antenna/state`` channel."""
        return self._raw_states

    @property
    def config(self) -> Config:
        """The run's configuration, from the log's metadata."""
        return Config.from_toml(self.metadata["antenna"]["config_toml"])

    def to_pandas(self, topic: str = STATE_TOPIC) -> Any:
        """A channel as a pandas DataFrame indexed by its time.

        Parameters
        ----------
        topic
            The channel (default the states, ``/antenna/state``).

        Returns
        -------
        pandas.DataFrame
            One row per message, indexed by ``time_s`` where the channel has it (the states,
            the events, the twin's recordings), else by ``log_time_ns``; array fields become
            columns (``NAME_0``, ``NAME_1``, ...; a position's ``NAME_x``, ``_y``, ``_z``).

        Raises
        ------
        KeyError
            When the log has no channel ``topic``.
        antenna.MissingExtra
            When pandas is not installed.
        """
        from antenna.recording import columns_of

        pd = require("pandas", extra="analysis", feature="Log.to_pandas")
        channel = self.channels[topic]
        rows = len(channel["log_time_ns"])
        columns: dict[str, Any] = columns_of(channel, rows)
        for name, values in channel.items():
            if values.dtype == object and len(values) == rows:
                columns[name] = values  # the events' texts and values, the raw payloads
        key = "time_s" if "time_s" in columns else "log_time_ns"
        index = columns.pop(key)
        return pd.DataFrame(columns, index=pd.Index(index, name=key))

    def frame(self, topic: str = STATE_TOPIC) -> Any:
        """The same as :meth:`to_pandas` (its earlier name).

        Parameters
        ----------
        topic : str, default "/antenna/state"
            The channel.

        Returns
        -------
        pandas.DataFrame
            The channel, as :meth:`to_pandas` returns it.

        Raises
        ------
        KeyError
            When the log has no channel ``topic``.
        antenna.MissingExtra
            When pandas is not installed.
        """
        return self.to_pandas(topic)

    def __repr__(self) -> str:
        parts = [f"{topic}: {len(c.get('log_time_ns', ()))}" for topic, c in self.channels.items()]
        states = self._raw_states
        span = ""
        if len(states):
            span = f", {float(states['time_s'][0]):.3f}-{float(states['time_s'][-1]):.3f} s"
        problems = ""
        if self.damaged:
            problems += f", {len(self.damaged)} damaged records skipped"
        if self.truncated:
            problems += ", cut short"
        return f"Log({', '.join(parts)}{span}; {self.whole_chunks} whole chunks{problems})"

    def _repr_html_(self) -> str:
        import html

        rows = "".join(
            f"<tr><td><code>{html.escape(topic)}</code></td><td>{len(c.get('log_time_ns', ()))}</td>"
            f"<td>{html.escape(self.schemas.get(topic, ('', ''))[0])}</td></tr>"
            for topic, c in self.channels.items()
        )
        return f"<p><b>Log</b>: {html.escape(repr(self))}</p><table><tr><th>channel</th><th>messages</th>" + (
            f"<th>schema</th></tr>{rows}</table>"
        )


def _header_tail() -> bytes:
    """A state header's bytes after its stamp: the frame id's length, its text, the padding."""
    layout = _engine.layouts()["AntennaState"]
    frame = str(layout["ros2_frame_id"]).encode() + b"\0"
    return (len(frame).to_bytes(4, "little") + frame).ljust(int(layout["ros2_header_bytes"]) - 8, b"\0")


def _header_bytes() -> int:
    return int(_engine.layouts()["AntennaState"]["ros2_header_bytes"])


def _decode_states(payloads: list[bytes], path: str, prefix: int) -> npt.NDArray[Any]:
    dtype = state_dtype()
    start = len(CDR_HEADER) + prefix
    expected = start + dtype.itemsize
    for p in payloads[:1]:
        if len(p) != expected or not p.startswith(CDR_HEADER):
            raise LayoutMismatch(f"{path}: a state of {len(p)} bytes; this package reads {expected}")
    if prefix:
        tail = _header_tail()
        if any(p[len(CDR_HEADER) + 8 : start] != tail for p in payloads):
            raise LayoutMismatch(f"{path}: a state whose header is not in the frame a state's is")
    body = b"".join(p[start:] for p in payloads)
    if len(body) != dtype.itemsize * len(payloads):
        raise LayoutMismatch(f"{path}: states of differing sizes")
    states = np.frombuffer(body, dtype=dtype)
    if len(states) and np.any(states["version"] != STATE_VERSION):
        raise LayoutMismatch(f"{path}: state version {states['version'][0]}, this package reads {STATE_VERSION}")
    torn = np.flatnonzero(states["sequence"] != states["sequence_check"])
    if len(torn):
        raise LayoutMismatch(f"{path}: {len(torn)} torn states, the first at index {torn[0]}")
    return states


#: The largest log read (it is read whole into memory), as the Rust reader's ``MAX_LOG_BYTES``.
MAX_LOG_BYTES = 4 << 30


def _log_bytes(path: str) -> bytes:
    """The bytes of the log at ``path``: a device, a pipe or a directory is refused before it is
    read (``/dev/zero`` has no end, a FIFO blocks whoever opens it), and so is a file larger than
    ``MAX_LOG_BYTES``."""
    try:
        # Non-blocking, so that opening a FIFO returns at once; it is refused below.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as e:
        raise _engine.StorageError(f"{path}: {e.strerror or e}") from e
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise _engine.LogError(f"{path}: not a regular file (a device, a pipe or a directory)")
        if info.st_size > MAX_LOG_BYTES:
            raise _engine.LogError(f"{path}: more than the {MAX_LOG_BYTES} bytes a log can be")
        with os.fdopen(os.dup(fd), "rb") as f:
            return f.read(MAX_LOG_BYTES + 1)
    except OSError as e:
        raise _engine.StorageError(f"{path}: {e.strerror or e}") from e
    finally:
        os.close(fd)


def read_log(path: str | PathLike[str]) -> Log:
    """Read an antenna log: all of it, or every chunk that verifies of a cut or damaged one.

    The damaged records skipped are in ``Log.damaged`` and a cut file's end in
    ``Log.truncated``; the Rust reader (``antenna info``) reads the same chunks.

    Parameters
    ----------
    path : str or os.PathLike
        The MCAP file: a regular file of at most :data:`MAX_LOG_BYTES` (4 GiB), read whole into
        memory.

    Returns
    -------
    Log
        Every channel's messages as numpy arrays, the metadata, the schemas, and what was
        skipped as damaged or lost to a cut.

    Raises
    ------
    antenna.ipc.LayoutMismatch
        When its states are of another version or layout than this package's, or torn.
    antenna.LogError
        When the file is not MCAP at all, is not a regular file (a device, a pipe, a directory)
        or is larger than :data:`MAX_LOG_BYTES`.
    antenna.StorageError
        When it cannot be opened or read.
    """
    path = str(path)
    raw = _log_bytes(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    metadata: dict[str, dict[str, str]] = {}
    payloads: dict[int, list[bytes]] = {}
    times: dict[int, list[int]] = {}
    damaged: list[DamagedRecord] = []
    whole_chunks = 0
    try:
        tail = _walk.summary(raw)
    except _walk.SummaryDamaged as e:
        damaged.append(e.record)
        tail = _walk.NO_SUMMARY
    summary = tail if isinstance(tail, _walk.Summary) else None
    walk = _walk.Walk(raw, summary.chunks if summary else None)
    if not walk.start():
        raise _engine.LogError(f"{path}: not an antenna log: no MCAP magic at its start, and no chunk in it")
    if walk.bad_magic is not None:
        damaged.append(walk.bad_magic)
    # The summary's schemas and channels first: the first chunk holds them too, but it may be the
    # damaged one.
    for record in summary.records if summary else []:
        _take(record, schemas, channels, metadata, payloads, times)
    for item in walk:
        if isinstance(item, DamagedRecord):
            damaged.append(item)
            continue
        if isinstance(item, _walk.RecordItem):
            offset, opcode, records = item.offset, item.opcode, [item.record]
            verified = False  # nothing vouches for a record outside the chunks
        else:
            offset, opcode, records, verified = item.offset, _walk.CHUNK, item.records, item.verified
        problem = _vet(records, verified, channels, bool(damaged), path)
        if problem is not None:
            damaged.append(DamagedRecord(offset, opcode, *problem))
            continue
        for r in records:
            _take(r, schemas, channels, metadata, payloads, times)
        if opcode == _walk.CHUNK:
            whole_chunks += 1
    if walk.data_end is not None and tail == _walk.NO_FOOTER:
        # The data section is whole, but what should follow it is not.
        reason = "the file does not end in a footer and the MCAP magic"
        damaged.append(DamagedRecord(walk.data_end[0] + _walk.DATA_END_RECORD, _walk.FOOTER, "no_footer", reason))
    if walk.data_end is not None and walk.data_end[1] != 0 and all(d.offset >= walk.data_end[0] for d in damaged):
        # Damage the chunks' CRCs cannot see: in the metadata, say.
        at, saved = walk.data_end
        calculated = zlib.crc32(raw[:at])
        if calculated != saved:
            reason = (
                f"the data section's CRC is {saved:#010x} but its bytes' is {calculated:#010x} "
                "(damage outside the chunks)"
            )
            damaged.append(DamagedRecord(at, _walk.DATA_END, "data_section_crc", reason))
    damaged.sort(key=lambda d: d.offset)
    truncated = walk.truncated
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
            if schema.data == state_message_definition().encode():
                prefix = _header_bytes()
            elif schema.data == _legacy_definition().encode():
                prefix = 0  # a log of version 1: the state's bytes alone
            else:
                version = metadata.get("antenna", {}).get("state_version", "?")
                raise LayoutMismatch(
                    f"{path}: its states are version {version} with another layout; this package reads "
                    f"version {STATE_VERSION}"
                )
            raw_states = _decode_states(data, path, prefix)
            columns: dict[str, npt.NDArray[Any]] = {"log_time_ns": log_time}
            for name in raw_states.dtype.names or ():
                columns[name] = np.ascontiguousarray(raw_states[name])
            out[channel.topic] = columns
        elif channel.topic in STANDARD_TOPICS:
            out[channel.topic] = {"log_time_ns": log_time}
        elif channel.topic == ROSOUT_TOPIC and schema is not None and schema.name == ROSOUT_SCHEMA_NAME:
            lines = [_rosout(d) for d in data]
            out[channel.topic] = {
                "log_time_ns": log_time,
                "level": np.array([line[0] for line in lines], dtype=np.uint8),
                "name": np.array([line[1] for line in lines], dtype=object),
                "msg": np.array([line[2] for line in lines], dtype=object),
            }
        elif channel.message_encoding == "cdr" and schema is not None and schema.encoding == "ros2msg":
            layout = _dtype_of_definition(schema.data.decode("utf-8", "replace"))
            size = len(CDR_HEADER) + layout[0].itemsize if layout else 0
            if layout is None or any(len(d) < size for d in data):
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
            decoded = [_json(d) for d in data]
            if channel.topic == EVENTS_TOPIC:
                decoded = [_event(e, d) for e, d in zip(decoded, data, strict=True)]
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
    # The state first and the events second, then the rest in the log's order (a stable sort):
    # what a reader looks for first, whatever order the chunks defined the channels in.
    order = sorted(out, key=lambda topic: (topic != STATE_TOPIC, topic != EVENTS_TOPIC))
    return Log({t: out[t] for t in order}, metadata, schema_of, whole_chunks, truncated, damaged, raw_states)


def _json(data: bytes) -> Any:
    """A JSON message decoded, or its bytes when they are not JSON."""
    try:
        return json.loads(data)
    except ValueError:  # JSONDecodeError and UnicodeDecodeError both
        return data


def _event(event: Any, data: bytes) -> dict[str, Any]:
    """An event as written, or one of kind "undecodable" holding its text."""
    if (
        isinstance(event, dict)
        and isinstance(event.get("tick"), int)
        and 0 <= event["tick"] < 1 << 64
        and isinstance(event.get("time_s"), int | float)
        and isinstance(event.get("kind"), str)
        and isinstance(event.get("detail"), str)
    ):
        return event
    text = data.decode("utf-8", "replace")
    return {"tick": 0, "time_s": float("nan"), "kind": "undecodable", "detail": text, "values": {}}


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
        words = line.split()
        if len(words) < 2:
            return None
        kind, name = words[:2]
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
    try:
        return (np.dtype(fields), bools) if fields else None
    except (TypeError, ValueError):  # names numpy refuses (repeated, say): not one of ours
        return None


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
    sequence, with the schema the robot's logs carry), ``/NAME/truth`` (the twin's truth
    beside it) and, with a ``config``, ``/NAME/scene`` (its 3D scene as the logs draw it:
    ``foxglove_msgs/msg/SceneUpdate`` at 50 Hz of the run's time); a twin's open-loop recording
    (the dict ``Twin.run_voltages`` and ``Twin.run_prescribed`` return, which has ``time_s``) on
    ``/twin/NAME``. Both are CDR with a ROS 2 schema (Foxglove plots them); :func:`read_log` reads
    them back as the same arrays. The messages are stamped with the runs' ``time_s`` (ns, as log and publish time).

    Parameters
    ----------
    path : str or os.PathLike
        The MCAP file to write (replaced if it exists); its folder is made first.
    runs : mapping of str to antenna.Run or mapping
        The runs by name: an engine's :class:`antenna.Run`, or a twin's recording (a mapping of
        signal names to arrays, with ``time_s``; nested mappings are flattened into
        ``OUTER_INNER`` names, and only numeric and bool arrays of one or two dimensions are
        written).
    config : antenna.Config, optional
        The configuration, written as the metadata's ``config_toml`` and drawn in the runs'
        scenes (neither when None).
    description : str, default ""
        The metadata's ``description``.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    antenna.InputError
        When a recording has no ``time_s``.
    """
    from mcap.writer import CompressionType, Writer

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        writer = Writer(f, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        writer.start(profile="", library=f"antenna {_engine.__version__}")
        meta = {"software_version": _engine.__version__, "description": description}
        if config is not None:
            meta["config_toml"] = config.to_toml()
        writer.add_metadata("antenna", meta)
        # The states' bytes alone, as in a log of version 1 (the twin's recordings are read as
        # arrays of fixed-size fields, and no ROS 2 tool needs their headers).
        definition = _legacy_definition().encode()
        state_schema = scene_schema = None
        for name, run in runs.items():
            if isinstance(run, _engine.Run):
                states = run.states
                if state_schema is None:
                    state_schema = writer.register_schema(STATE_SCHEMA_NAME, "ros2msg", definition)
                channel = writer.register_channel(f"/{name}/state", "cdr", state_schema)
                _write_rows(writer, channel, states.tobytes(), states.dtype.itemsize, states["time_s"])
                if config is not None:
                    schema_text, scenes = _engine.scene_messages(config, states.tobytes())
                    if scene_schema is None:
                        scene_schema = writer.register_schema(
                            "foxglove_msgs/msg/SceneUpdate", "ros2msg", schema_text.encode()
                        )
                    scene_channel = writer.register_channel(f"/{name}/scene", "cdr", scene_schema)
                    for t, data in scenes:
                        writer.add_message(scene_channel, log_time=t, data=data, publish_time=t)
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


def _rosout(payload: bytes) -> tuple[int, str, str]:
    """A ``rcl_interfaces/msg/Log`` line's level, node name and text (its CDR: the stamp, the
    level, then strings as a 4-aligned length with the NUL and the bytes); a line that does not
    decode is level 0 with its problem as its text, so that one bad line loses no other."""
    body = payload[len(CDR_HEADER) :]
    if not payload.startswith(CDR_HEADER) or len(body) < 9:
        return 0, "", f"a /rosout message of {len(payload)} bytes is no log line"
    level = body[8]
    at, strings = 9, []
    for _ in range(2):
        at = (at + 3) // 4 * 4
        if at + 4 > len(body):
            return 0, "", "a /rosout message cut inside its strings"
        (n,) = struct.unpack_from("<I", body, at)
        if n == 0 or at + 4 + n > len(body):
            return 0, "", f"a /rosout string of {n} bytes past the message's end"
        strings.append(body[at + 4 : at + 3 + n].decode("utf-8", "replace"))
        at += 4 + n
    return level, strings[0], strings[1]


def _state_problem(payload: bytes) -> str | None:
    """What makes a state message no state, in the Rust reader's words (None: it is one)."""
    dtype = state_dtype()
    # Before its channel is read, a state's layout is its size's (as in the Rust reader).
    prefix = 0 if len(payload) == len(CDR_HEADER) + dtype.itemsize else _header_bytes()
    expected = len(CDR_HEADER) + prefix + dtype.itemsize
    if len(payload) != expected or not payload.startswith(CDR_HEADER):
        return f"a state message of {len(payload)} bytes; a state is {expected}"
    if prefix and payload[len(CDR_HEADER) + 8 : len(CDR_HEADER) + prefix] != _header_tail():
        return "a state message whose header is not in the frame a state's is"
    state = np.frombuffer(payload, dtype=dtype, offset=len(CDR_HEADER) + prefix)[0]
    if state["version"] != STATE_VERSION:
        return f"state version {state['version']}, this build reads version {STATE_VERSION}"
    if state["sequence"] != state["sequence_check"]:
        return f"torn sample: sequence {state['sequence']} but check {state['sequence_check']}"
    return None


def _vet(
    records: list[_walk.Record], verified: bool, channels: dict[int, Channel], damaged: bool, path: str
) -> tuple[str, str] | None:
    """Whether a chunk's records (or one outside the chunks) can be taken whole: the (kind,
    reason) that skips them when no CRC vouched for their bytes, or when they are on a channel
    whose definition was lost with a damaged record (as the Rust reader decides)."""
    defined: dict[int, str] = {}
    for r in records:
        if isinstance(r, Channel):
            defined[r.id] = r.topic
        elif isinstance(r, Message):
            channel = channels.get(r.channel_id)
            topic = defined.get(r.channel_id, channel.topic if channel else None)
            if topic is None:
                if damaged:
                    return "undefined_channel", f"its messages are on channel {r.channel_id}, whose definition was lost"
                raise _engine.LogError(f"{path}: not an antenna log: a message on unknown channel {r.channel_id}")
            if topic == STATE_TOPIC and not verified:
                problem = _state_problem(r.data)
                if problem is not None:
                    return "bad_state", problem
    return None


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
        channel = channels.get(record.channel_id)
        standard = channel is not None and channel.topic in STANDARD_TOPICS
        payloads.setdefault(record.channel_id, []).append(b"" if standard else record.data)
        times.setdefault(record.channel_id, []).append(record.log_time)
    elif isinstance(record, Metadata):
        metadata[record.name] = dict(record.metadata)
