"""The walk over an MCAP file's records that survives damage, as the Rust reader walks it.

This is ``crates/antenna-hw/src/logging/read.rs`` in Python, step for step, so that both readers
recover the same chunks of the same file (``tests/test_logs.py`` holds them to it): a change
there is a change here. Every chunk's size is checked against a bound before anything is
decompressed, its data is decompressed into a buffer that never grows past the size it claims,
its CRC is checked, and its records are parsed with every length checked against the bytes there
are. A damaged record is reported and skipped; the walk goes on at the next chunk the summary's
chunk index names (when the summary's CRC holds), else at the next offset where a chunk that
verifies (or the data-end record) starts, looking from the end of the last chunk that verified.

Why not the official ``mcap`` reader: ``zstandard.decompress(data, uncompressed_size)`` allocates
the size a chunk's header claims before its CRC is checked (one flipped bit: 2.8e14 bytes, a
MemoryError or OverflowError), a damaged chunk ends its ``StreamReader``, and its record parsers
read a string's claimed length as whatever is there (a short read passes unnoticed).
"""

from __future__ import annotations

import bisect
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass

import zstandard
from mcap.records import Channel, Message, Metadata, Schema

MAGIC = b"\x89MCAP0\r\n"
# The most a chunk may decompress to: the Rust writer closes a chunk past 16 MiB (and every
# second), the ``mcap`` writers' default is 1 MiB; a larger claim is damage.
MAX_CHUNK_BYTES = 64 << 20
# The most zstd can expand: a block gives at most 128 KiB and takes at least 4 bytes.
ZSTD_MAX_RATIO = 32 * 1024
RECORD_HEADER = 9
FOOTER_RECORD = RECORD_HEADER + 8 + 8 + 4
DATA_END_RECORD = RECORD_HEADER + 4
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
CHUNK_INDEX, METADATA, DATA_END = 0x08, 0x0C, 0x0F
# Records the reader has no use for (0x80 and up: private ones MCAP allows).
SKIPPED = {HEADER, 0x07, CHUNK_INDEX, 0x09, 0x0A, 0x0B, 0x0D, 0x0E}
# The damage inside a chunk whose framing held (its record's length and compressed size agree).
FRAMED = {"unsupported_compression", "implausible_size", "undecodable", "size_mismatch", "bad_crc", "bad_inner_record"}
_DATA_END_FRAME = bytes([DATA_END]) + (4).to_bytes(8, "little")
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_FRAME = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HIQQ")

Record = Schema | Channel | Message | Metadata


@dataclass(frozen=True)
class DamagedRecord:
    """A record of a log that was skipped, and why (``kind``: as the Rust reader names it)."""

    offset: int
    #: None: the file's magic (at 0), or its end.
    opcode: int | None
    kind: str
    reason: str
    #: Where the reading went on (None: after this record, or nothing followed).
    resumed_at: int | None = None

    def __str__(self) -> str:
        names = {CHUNK: "a chunk", METADATA: "a metadata record", SCHEMA: "a schema record"}
        names |= {CHANNEL: "a channel record", MESSAGE: "a message record", FOOTER: "the summary"}
        names |= {DATA_END: "the data section"}
        if self.kind == "misplaced_footer":
            names[FOOTER] = f"a record of opcode {FOOTER:#04x}"
        if self.opcode is None:
            what = "the magic" if self.offset == 0 else "the end of the file"
        else:
            what = names.get(self.opcode, f"a record of opcode {self.opcode:#04x}")
        text = f"{what} at byte {self.offset}: {self.reason}"
        return text if self.resumed_at is None else f"{text}; read on from byte {self.resumed_at}"


class RecordError(Exception):
    """What a record's bytes lack."""


class Damage(Exception):
    """Why a record is skipped: ``kind`` and the reason in words."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(reason)
        self.kind = kind
        self.reason = reason


class _Fields:
    """Reads a record's fields, each length checked against the bytes there are."""

    def __init__(self, body: bytes) -> None:
        self.body = body
        self.at = 0

    def take(self, field: str, n: int) -> bytes:
        available = len(self.body) - self.at
        if n > available:
            raise RecordError(f"its {field} needs {n} bytes at byte {self.at} of it; {available} remain")
        s = self.body[self.at : self.at + n]
        self.at += n
        return s

    def u16(self, field: str) -> int:
        return int(_U16.unpack(self.take(field, 2))[0])

    def u32(self, field: str) -> int:
        return int(_U32.unpack(self.take(field, 4))[0])

    def u64(self, field: str) -> int:
        return int(_U64.unpack(self.take(field, 8))[0])

    def string(self, field: str) -> str:
        raw = self.take(field, self.u32(field))
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError:
            raise RecordError(f"its {field} is not UTF-8") from None

    def map(self, field: str) -> _Fields:
        return _Fields(self.take(field, self.u32(field)))

    def string_map(self, field: str) -> dict[str, str]:
        entries = self.map(field)
        out = {}
        while not entries.done():
            key = entries.string(field)
            out[key] = entries.string(field)
        return out

    def done(self) -> bool:
        return self.at == len(self.body)

    def rest(self) -> bytes:
        s = self.body[self.at :]
        self.at = len(self.body)
        return s


def _frame(data: bytes, at: int, end: int | None = None) -> tuple[int, int, int]:
    """(opcode, length, available) of the record at ``at`` in ``data[:end]`` (not copied);
    opcode -1: not even its header."""
    end = len(data) if end is None else end
    if end - at < RECORD_HEADER:
        return -1, 0, end - at
    opcode, length = _FRAME.unpack_from(data, at)
    return int(opcode), int(length), end - at - RECORD_HEADER


def parse(opcode: int, body: bytes) -> Record | None:
    """One of the records the reader takes (schemas, channels, messages, metadata), parsed."""
    f = _Fields(body)
    if opcode == SCHEMA:
        sid, name, encoding = f.u16("schema id"), f.string("schema name"), f.string("schema encoding")
        return Schema(id=sid, name=name, encoding=encoding, data=f.take("schema data", f.u32("schema data")))
    if opcode == CHANNEL:
        cid, schema_id = f.u16("channel id"), f.u16("channel schema id")
        topic, encoding = f.string("channel topic"), f.string("channel message encoding")
        return Channel(
            id=cid,
            schema_id=schema_id,
            topic=topic,
            message_encoding=encoding,
            metadata=f.string_map("channel metadata"),
        )
    if opcode == MESSAGE:
        channel_id, sequence = f.u16("message channel id"), f.u32("message sequence")
        log_time, publish_time = f.u64("message log time"), f.u64("message publish time")
        return Message(
            channel_id=channel_id,
            sequence=sequence,
            log_time=log_time,
            publish_time=publish_time,
            data=f.rest(),
        )
    if opcode == METADATA:
        name = f.string("metadata name")
        return Metadata(name=name, metadata=f.string_map("metadata"))
    return None


def chunk_records(data: bytes) -> list[Record]:
    """The records a chunk's decompressed data holds (those the reader takes; others skipped)."""
    out: list[Record] = []
    at = 0
    n = len(data)
    while at < n:
        opcode, length, available = _frame(data, at)
        if opcode < 0:
            raise RecordError(f"its record opcode and length needs 9 bytes at byte {at} of it; {available} remain")
        if length > available:
            raise RecordError(
                f"a record (opcode {opcode:#04x}) at byte {at} of the chunk's data claims {length} bytes; "
                f"{available} remain"
            )
        start = at + RECORD_HEADER
        if opcode == MESSAGE and length >= _MESSAGE.size:  # the common case, without _Fields
            channel_id, sequence, log_time, publish_time = _MESSAGE.unpack_from(data, start)
            body = data[start + _MESSAGE.size : start + length]
            out.append(Message(channel_id, log_time, body, publish_time, sequence))
        else:
            record = parse(opcode, data[start : start + length])
            if record is not None:
                out.append(record)
        at = start + length
    return out


def _decompress(compression: str, compressed: bytes, declared: int) -> bytes:
    """A chunk's data, decompressed into a buffer that grows only with what comes out and stops
    one byte past the size the chunk claims (itself bounded first)."""
    n = len(compressed)
    if compression == "":
        ratio = 1
    elif compression == "zstd":
        ratio = ZSTD_MAX_RATIO
    else:
        raise Damage("unsupported_compression", f"its compression `{compression}` is not zstd or none")
    limit = min(n * ratio, MAX_CHUNK_BYTES)
    if declared > limit:
        raise Damage(
            "implausible_size",
            f"it claims {declared} bytes from {n} compressed; at most {limit} are possible",
        )
    if not compression:
        if declared != n:
            raise Damage("size_mismatch", f"it decompresses to {n} bytes, not the {declared} it claims")
        return compressed
    try:
        frame = zstandard.frame_content_size(compressed)
    except zstandard.ZstdError:
        frame = -1
    if frame >= 0 and frame != declared:
        raise Damage("size_mismatch", f"it decompresses to {frame} bytes, not the {declared} it claims")
    out = bytearray()
    try:
        reader = zstandard.ZstdDecompressor().stream_reader(compressed, read_across_frames=True)
        while len(out) <= declared:
            piece = reader.read(declared + 1 - len(out))
            if not piece:
                break
            out += piece
    except zstandard.ZstdError as e:
        raise Damage("undecodable", f"its data does not decompress: {e}") from None
    if len(out) != declared:
        raise Damage("size_mismatch", f"it decompresses to {len(out)} bytes, not the {declared} it claims")
    return bytes(out)


ChunkKey = tuple[int, int]


def check_chunk(body: bytes) -> tuple[ChunkKey, list[Record], bool]:
    """A chunk record's body, checked and decompressed: (what identifies its contents, its
    records, whether its CRC vouched for them)."""
    f = _Fields(body)
    try:
        f.u64("chunk start time")
        f.u64("chunk end time")
        declared = f.u64("chunk uncompressed size")
        saved = f.u32("chunk CRC")
        compression = f.string("chunk compression")
        compressed_size = f.u64("chunk compressed size")
    except RecordError as e:
        raise Damage("bad_record", f"it does not parse: {e}") from None
    compressed = f.rest()
    if compressed_size != len(compressed):
        raise Damage(
            "chunk_length",
            f"its header claims {compressed_size} compressed bytes; the record holds {len(compressed)}",
        )
    data = _decompress(compression, compressed, declared)
    if saved != 0:
        calculated = zlib.crc32(data)
        if calculated != saved:
            raise Damage("bad_crc", f"its CRC is {saved:#010x} but its data's is {calculated:#010x}")
    try:
        records = chunk_records(data)
    except RecordError as e:
        raise Damage("bad_inner_record", f"a record inside it does not parse: {e}") from None
    return (len(data), saved if saved else zlib.crc32(data)), records, saved != 0


@dataclass
class Summary:
    """The summary's schemas and channels, and its chunk index (the chunks' offsets, in order)."""

    records: list[Record]
    chunks: list[int]


NO_FOOTER = "no footer"
NO_SUMMARY = "no summary"


def summary(data: bytes) -> Summary | str:
    """The summary, when the file ends in a footer whose summary verifies; else NO_FOOTER (the
    file was cut, or its end is damaged) or NO_SUMMARY (the footer says there is none). Raises
    a DamagedRecord (as the exception's argument) for a footer whose summary does not verify."""
    n = len(data)
    if n < len(MAGIC) * 2 + FOOTER_RECORD or data[n - len(MAGIC) :] != MAGIC:
        return NO_FOOTER
    footer_at = n - len(MAGIC) - FOOTER_RECORD
    opcode, length, available = _frame(data, footer_at, n - len(MAGIC))
    if opcode != FOOTER or length > available:
        return NO_FOOTER
    f = _Fields(data[footer_at + RECORD_HEADER : footer_at + RECORD_HEADER + length])
    try:
        start, _, saved = f.u64("summary start"), f.u64("summary offset start"), f.u32("summary CRC")
    except RecordError:
        return NO_FOOTER

    def damaged(kind: str, reason: str) -> SummaryDamaged:
        return SummaryDamaged(DamagedRecord(footer_at, FOOTER, kind, reason))

    if start == 0:
        return NO_SUMMARY
    if start < len(MAGIC) or start > footer_at:
        raise damaged("bad_summary", f"the summary does not parse: its summary start is {start}, past {footer_at}")
    if saved != 0:
        calculated = zlib.crc32(data[start : n - len(MAGIC) - 4])
        if calculated != saved:
            raise damaged("summary_crc", f"the summary's CRC is {saved:#010x} but its bytes' is {calculated:#010x}")
    out = Summary([], [])
    at = start
    while at < footer_at:
        opcode, length, available = _frame(data, at, footer_at)
        if opcode < 0 or length > available:
            raise damaged(
                "bad_summary",
                f"the summary does not parse: its summary record needs 9 bytes at byte {at} of it; "
                f"{footer_at - at} remain",
            )
        body = data[at + RECORD_HEADER : at + RECORD_HEADER + length]
        try:
            if opcode == CHUNK_INDEX:
                out.chunks.append(_chunk_start(body))
            elif opcode in (SCHEMA, CHANNEL):
                record = parse(opcode, body)
                assert record is not None
                out.records.append(record)
        except RecordError as e:
            raise damaged("bad_summary", f"the summary does not parse: {e}") from None
        at += RECORD_HEADER + length
    out.chunks.sort()
    return out


class SummaryDamaged(Exception):
    """A footer whose summary does not verify (the damaged record is the argument)."""

    def __init__(self, record: DamagedRecord) -> None:
        super().__init__(str(record))
        self.record = record


def _chunk_start(body: bytes) -> int:
    """A chunk index's chunk offset, the whole record parsed (as the Rust reader parses it)."""
    f = _Fields(body)
    f.u64("chunk index start time")
    f.u64("chunk index end time")
    start = f.u64("chunk start offset")
    f.u64("chunk length")
    offsets = f.map("message index offsets")
    while not offsets.done():
        offsets.u16("message index offsets")
        offsets.u64("message index offsets")
    f.u64("message index length")
    f.string("chunk index compression")
    f.u64("chunk index compressed size")
    f.u64("chunk index uncompressed size")
    return start


@dataclass(frozen=True)
class RecordItem:
    """A schema, channel, message or metadata record outside the chunks."""

    offset: int
    opcode: int
    record: Record


@dataclass(frozen=True)
class ChunkItem:
    """A chunk that verified: its records, and whether its CRC vouched for them."""

    offset: int
    records: list[Record]
    verified: bool


# What the walk meets, in the file's order.
Item = RecordItem | ChunkItem | DamagedRecord


class Walk:
    """The walk over the data section. Only a chunk's CRC vouches for its record's length: after
    damage, the next chunk is looked for from the end of the last chunk that verified."""

    def __init__(self, data: bytes, index: list[int] | None) -> None:
        self.data = data
        self.pos: int | None = len(MAGIC)
        self.trusted = len(MAGIC)
        self.failed: set[int] = set()
        self.tried: set[int] = set()
        # The damaged chunks whose framing held, and where each ends; those a scan met, to report.
        self.damaged_chunks: dict[int, int] = {}
        self.pending: list[DamagedRecord] = []
        self.index = index
        self.seen: dict[ChunkKey, int] = {}
        self.scanned: tuple[int, ChunkKey, list[Record], bool] | None = None
        self.truncated: str | None = None
        self.data_end: tuple[int, int] | None = None
        self.bad_magic: DamagedRecord | None = None

    def start(self) -> bool:
        """False when the file neither starts with the magic nor holds a chunk."""
        if self.data.startswith(MAGIC):
            return True
        chunk = self.find_next(0, False)
        if chunk is None:
            return False
        opcode, length, available = _frame(self.data, len(MAGIC))
        at = len(MAGIC) if opcode == HEADER and length <= available else chunk
        self.pos = self.trusted = at
        self.bad_magic = DamagedRecord(0, None, "bad_magic", "no MCAP magic at the file's start", at)
        return True

    def resync(self, data_end: bool) -> int | None:
        if self.index is not None:
            starts = sorted(self.damaged_chunks)
            for c in self.index:
                # Not inside a damaged chunk either: no chunk is inside another.
                k = bisect.bisect_left(starts, c) - 1
                inside = k >= 0 and c < self.damaged_chunks[starts[k]]
                if c >= self.trusted and c < len(self.data) and c not in self.tried and not inside:
                    self.tried.add(c)
                    return c
            return None
        return self.find_next(self.trusted, data_end)

    def find_next(self, start: int, data_end: bool) -> int | None:
        """The next offset from ``start`` where a chunk that verifies starts (or, with
        ``data_end``, a data-end record). A damaged chunk met on the way is reported (its framing
        held, so it is one) and stepped over whole: no chunk is inside another, and looking inside
        each of many nested false ones would take quadratic time."""
        data = self.data
        # The candidates' opcodes by bytes.find (a byte at a time in Python would be slow).
        next_chunk = data.find(b"\x06", start)
        next_end = data.find(_DATA_END_FRAME, start) if data_end else -1
        while next_chunk >= 0 or next_end >= 0:
            if next_end >= 0 and (next_chunk < 0 or next_end < next_chunk):
                at = next_end
                next_end = data.find(_DATA_END_FRAME, at + 1)
                if at not in self.failed and len(data) - at >= DATA_END_RECORD:
                    return at
                continue
            at = next_chunk
            next_chunk = data.find(b"\x06", at + 1)
            end = self.damaged_chunks.get(at)
            if end is not None:  # stepped over whole
                next_chunk = data.find(b"\x06", end)
                if 0 <= next_end < end:
                    next_end = data.find(_DATA_END_FRAME, end)
                continue
            if at in self.failed:
                continue
            opcode, length, available = _frame(data, at)
            if opcode < 0 or length > available:
                continue
            try:
                key, records, verified = check_chunk(data[at + RECORD_HEADER : at + RECORD_HEADER + length])
            except Damage as d:
                if d.kind in FRAMED:
                    end = at + RECORD_HEADER + length
                    self.failed.add(at)
                    self.damaged_chunks[at] = end
                    self.pending.append(DamagedRecord(at, CHUNK, d.kind, d.reason))
                    next_chunk = data.find(b"\x06", end)
                    if 0 <= next_end < end:
                        next_end = data.find(_DATA_END_FRAME, end)
                continue
            self.scanned = (at, key, records, verified)
            return at
        return None

    def damaged(self, at: int, opcode: int | None, kind: str, reason: str) -> Item | None:
        first = at not in self.failed
        self.failed.add(at)
        self.tried.add(at)
        nxt = self.resync(True)
        self.pos = nxt
        if nxt is None and self.index is None:
            self.truncated = "the file ends before its data-end record"
        return DamagedRecord(at, opcode, kind, reason, nxt) if first else None

    def end(self, at: int, opcode: int | None, cut: str, length: int) -> Item | None:
        available = len(self.data) - at
        item = self.damaged(at, opcode, "past_the_end", f"it claims {length} bytes; {available} remain in the file")
        if self.pos is None and self.index is None:
            self.truncated = cut
            return None
        return item

    def __iter__(self) -> Iterator[Item]:
        data = self.data
        while True:
            if self.pending:
                yield self.pending.pop(0)
                continue
            if self.pos is None:
                return
            at = self.pos
            opcode, length, available = _frame(data, at)
            if opcode < 0:
                if at == len(data):
                    item = self.end(at, None, "the file ends before its data-end record", RECORD_HEADER)
                else:
                    cut = f"the file ends inside a record's opcode and length at byte {at}"
                    item = self.end(at, data[at], cut, RECORD_HEADER)
                if item is not None:
                    yield item
                continue
            if length > available:
                cut = (
                    f"the file ends inside a record (opcode {opcode:#04x}) at byte {at}: it claims {length} bytes, "
                    f"{available} remain"
                )
                item = self.end(at, opcode, cut, length)
                if item is not None:
                    yield item
                continue
            start = at + RECORD_HEADER
            body = data[start : start + length]
            nxt = start + length
            if opcode == CHUNK:
                try:
                    if self.scanned is not None and self.scanned[0] == at:
                        _, key, records, verified = self.scanned
                    else:
                        key, records, verified = check_chunk(body)
                except Damage as d:
                    self.scanned = None
                    if d.kind in FRAMED:
                        self.damaged_chunks[at] = nxt
                    item = self.damaged(at, opcode, d.kind, d.reason)
                    if item is not None:
                        yield item
                    continue
                self.scanned = None
                self.pos = self.trusted = nxt
                if key in self.seen:
                    of = self.seen[key]
                    yield DamagedRecord(at, opcode, "duplicate", f"it is a copy of the chunk at byte {of}")
                    continue
                self.seen[key] = at
                yield ChunkItem(at, records, verified)
            elif opcode == DATA_END:
                if length < 4:
                    reason = f"it does not parse: its data section CRC needs 4 bytes at byte 0 of it; {length} remain"
                    item = self.damaged(at, opcode, "bad_record", reason)
                    if item is not None:
                        yield item
                    continue
                # A chunk not yet read says the lengths that led here were damaged.
                chunk_at = self.resync(False)
                if chunk_at is not None:
                    self.pos = chunk_at
                    continue
                self.data_end = (at, int(_U32.unpack_from(body)[0]))
                self.pos = None
            elif opcode == FOOTER and nxt + len(MAGIC) == len(self.data):
                # The file's footer where the data section should go on: it ended unclosed.
                self.pos = None
                self.truncated = "the file ends before its data-end record"
            elif opcode == FOOTER:
                # Anywhere else, a damaged record (a chunk's opcode with a flipped bit, say).
                reason = "a footer where the data section goes on (the file's is at its end)"
                item = self.damaged(at, opcode, "misplaced_footer", reason)
                if item is not None:
                    yield item
            elif opcode in (SCHEMA, CHANNEL, MESSAGE, METADATA):
                try:
                    record = parse(opcode, body)
                except RecordError as e:
                    item = self.damaged(at, opcode, "bad_record", f"it does not parse: {e}")
                    if item is not None:
                        yield item
                    continue
                assert record is not None
                self.pos = nxt
                yield RecordItem(at, opcode, record)
            elif opcode in SKIPPED or opcode >= 0x80:
                self.pos = nxt
            else:
                item = self.damaged(at, opcode, "unknown_opcode", "its opcode is not an MCAP record's")
                if item is not None:
                    yield item
