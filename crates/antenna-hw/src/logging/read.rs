//! The walk over an MCAP file's records that survives damage: every chunk's size is checked
//! against a bound before anything is decompressed, its data is decompressed into a buffer that
//! never grows past the size it claims, its CRC is checked, and its records are parsed with
//! every length checked against the bytes there are. A damaged record is reported and skipped:
//! the walk goes on at the next chunk the summary's chunk index names (when the summary's CRC
//! holds), else at the next offset where a chunk that verifies (or the data-end record) starts.
//!
//! Why not the `mcap` crate's readers: its `ChunkReader` allocates the size a chunk's header
//! claims before the CRC is checked (one flipped bit asked for 2.8e14 bytes and aborted), its
//! `LinearReader` stops at the first damaged record, and its record parsers (binrw) reserve a
//! string's claimed length (up to 4 GiB) before reading it. The records parsed here are the
//! crate's own types, so the rest of the module (and `recover`'s writer) works with those.
//! `python/antenna/_mcap_walk.py` walks a file the same way, to the same chunks (a test holds
//! them to it): a change here is a change there.

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};
use std::io::Read;

use mcap::records::{self, Channel, ChunkIndex, MessageHeader, Metadata, Record, SchemaHeader, op};

/// The most a chunk may decompress to. The writer closes a chunk past 16 MiB (and every second,
/// about 0.5 MiB at 1 kHz); the `mcap` writers' default is 1 MiB. A larger claim is damage.
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;
/// The most zstd can expand: a block gives at most 128 KiB and takes at least 4 bytes (an RLE
/// block's header and its byte), so a claim beyond this ratio of the compressed size is false.
pub const ZSTD_MAX_RATIO: u64 = 32 * 1024;
/// The opcode, the length.
const RECORD_HEADER: usize = 1 + 8;
/// The footer record: its opcode, length and three fields.
const FOOTER_RECORD: usize = RECORD_HEADER + 8 + 8 + 4;
/// The data-end record: its opcode, length and CRC.
pub const DATA_END_RECORD: usize = RECORD_HEADER + 4;

/// What a record's bytes lack.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RecordError {
    #[error("its {field} needs {needed} bytes at byte {at} of it; {available} remain")]
    Short {
        field: &'static str,
        at: u64,
        needed: u64,
        available: u64,
    },
    #[error("its {field} is not UTF-8")]
    NotUtf8 { field: &'static str },
    #[error("its {field} is {value}, past {limit}")]
    OutOfRange {
        field: &'static str,
        value: u64,
        limit: u64,
    },
    #[error(
        "a record (opcode {opcode:#04x}) at byte {at} of the chunk's data claims {length} bytes; {available} remain"
    )]
    PastTheEnd {
        at: u64,
        opcode: u8,
        length: u64,
        available: u64,
    },
}

/// A state that is not one (in a chunk whose CRC could not vouch for its bytes).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BadState {
    #[error("a state message of {bytes} bytes; a state is {expected}")]
    Size { bytes: usize, expected: usize },
    #[error("a state message whose header is not in the frame a state's is")]
    Header,
    #[error(transparent)]
    Check(#[from] crate::protocol::state::StateCheckError),
}

/// Why a record of a log was skipped.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Damage {
    #[error("no MCAP magic at the file's start")]
    BadMagic,
    #[error("it claims {length} bytes; {available} remain in the file")]
    PastTheEnd { length: u64, available: u64 },
    #[error("its opcode is not an MCAP record's")]
    UnknownOpcode,
    #[error("it does not parse: {0}")]
    BadRecord(RecordError),
    #[error("its header claims {compressed_size} compressed bytes; the record holds {available}")]
    ChunkLength {
        compressed_size: u64,
        available: u64,
    },
    #[error("its compression `{0}` is not zstd or none")]
    UnsupportedCompression(String),
    #[error(
        "it claims {uncompressed_size} bytes from {compressed_size} compressed; at most {limit} are possible"
    )]
    ImplausibleSize {
        uncompressed_size: u64,
        compressed_size: u64,
        limit: u64,
    },
    #[error("its data does not decompress: {0}")]
    Undecodable(String),
    /// `actual` one past `declared`: at least that many (the decompression stops there).
    #[error("it decompresses to {actual} bytes, not the {declared} it claims")]
    SizeMismatch { declared: u64, actual: u64 },
    #[error("its CRC is {saved:#010x} but its data's is {calculated:#010x}")]
    BadCrc { saved: u32, calculated: u32 },
    #[error("a record inside it does not parse: {0}")]
    BadInnerRecord(RecordError),
    #[error("it is a copy of the chunk at byte {of}")]
    Duplicate { of: u64 },
    #[error("its messages are on channel {channel_id}, whose definition was lost")]
    UndefinedChannel { channel_id: u16 },
    #[error("{0}")]
    BadState(BadState),
    #[error("the summary's CRC is {saved:#010x} but its bytes' is {calculated:#010x}")]
    SummaryCrc { saved: u32, calculated: u32 },
    #[error("the summary does not parse: {0}")]
    BadSummary(RecordError),
    #[error("the file does not end in a footer and the MCAP magic")]
    NoFooter,
    #[error("a footer where the data section goes on (the file's is at its end)")]
    MisplacedFooter,
    #[error(
        "the data section's CRC is {saved:#010x} but its bytes' is {calculated:#010x} (damage outside the chunks)"
    )]
    DataSectionCrc { saved: u32, calculated: u32 },
}

impl Damage {
    /// Whether a chunk's framing held (its record's length and its compressed size agree): the
    /// damage is inside one chunk record.
    pub fn framed(&self) -> bool {
        matches!(
            self,
            Damage::UnsupportedCompression(_)
                | Damage::ImplausibleSize { .. }
                | Damage::Undecodable(_)
                | Damage::SizeMismatch { .. }
                | Damage::BadCrc { .. }
                | Damage::BadInnerRecord(_)
        )
    }

    /// A short name for the kind of damage (the same as Python's reader gives).
    pub fn kind(&self) -> &'static str {
        match self {
            Damage::BadMagic => "bad_magic",
            Damage::PastTheEnd { .. } => "past_the_end",
            Damage::UnknownOpcode => "unknown_opcode",
            Damage::BadRecord(_) => "bad_record",
            Damage::ChunkLength { .. } => "chunk_length",
            Damage::UnsupportedCompression(_) => "unsupported_compression",
            Damage::ImplausibleSize { .. } => "implausible_size",
            Damage::Undecodable(_) => "undecodable",
            Damage::SizeMismatch { .. } => "size_mismatch",
            Damage::BadCrc { .. } => "bad_crc",
            Damage::BadInnerRecord(_) => "bad_inner_record",
            Damage::Duplicate { .. } => "duplicate",
            Damage::UndefinedChannel { .. } => "undefined_channel",
            Damage::BadState(_) => "bad_state",
            Damage::SummaryCrc { .. } => "summary_crc",
            Damage::BadSummary(_) => "bad_summary",
            Damage::NoFooter => "no_footer",
            Damage::MisplacedFooter => "misplaced_footer",
            Damage::DataSectionCrc { .. } => "data_section_crc",
        }
    }
}

/// A record of a log that was skipped, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DamagedRecord {
    /// Where it starts in the file.
    pub offset: u64,
    /// Its opcode (None: the file's magic, or its end).
    pub opcode: Option<u8>,
    pub reason: Damage,
    /// Where the reading went on (None: it went on after this record, or nothing followed).
    pub resumed_at: Option<u64>,
}

impl DamagedRecord {
    /// What the record was, in words.
    pub fn what(&self) -> String {
        match self.opcode {
            None if self.offset == 0 => "the magic".into(),
            None => "the end of the file".into(),
            Some(op::CHUNK) => "a chunk".into(),
            Some(op::METADATA) => "a metadata record".into(),
            Some(op::SCHEMA) => "a schema record".into(),
            Some(op::CHANNEL) => "a channel record".into(),
            Some(op::MESSAGE) => "a message record".into(),
            Some(op::FOOTER) if self.reason == Damage::MisplacedFooter => {
                format!("a record of opcode {:#04x}", op::FOOTER)
            }
            Some(op::FOOTER) => "the summary".into(),
            Some(op::DATA_END) => "the data section".into(),
            Some(o) => format!("a record of opcode {o:#04x}"),
        }
    }
}

impl std::fmt::Display for DamagedRecord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} at byte {}: {}",
            self.what(),
            self.offset,
            self.reason
        )?;
        if let Some(at) = self.resumed_at {
            write!(f, "; read on from byte {at}")?;
        }
        Ok(())
    }
}

/// Why the reading of a log stopped before its summary.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Truncation {
    #[error("the file ends inside a record's opcode and length at byte {offset}")]
    InRecordHeader { offset: u64 },
    #[error(
        "the file ends inside a record (opcode {opcode:#04x}) at byte {offset}: it claims {length} bytes, {available} remain"
    )]
    InRecord {
        offset: u64,
        opcode: u8,
        length: u64,
        available: u64,
    },
    #[error("the file ends before its data-end record")]
    NoDataEnd,
}

/// Reads a record's fields, each length checked against the bytes there are.
struct Fields<'a> {
    body: &'a [u8],
    at: usize,
}

impl<'a> Fields<'a> {
    fn new(body: &'a [u8]) -> Self {
        Self { body, at: 0 }
    }
    fn take(&mut self, field: &'static str, n: u64) -> Result<&'a [u8], RecordError> {
        let available = (self.body.len() - self.at) as u64;
        if n > available {
            return Err(RecordError::Short {
                field,
                at: self.at as u64,
                needed: n,
                available,
            });
        }
        let s = &self.body[self.at..self.at + n as usize];
        self.at += n as usize;
        Ok(s)
    }
    fn array<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], RecordError> {
        let s = self.take(field, N as u64)?;
        Ok(s.try_into().expect("took N bytes"))
    }
    fn u16(&mut self, field: &'static str) -> Result<u16, RecordError> {
        self.array(field).map(u16::from_le_bytes)
    }
    fn u32(&mut self, field: &'static str) -> Result<u32, RecordError> {
        self.array(field).map(u32::from_le_bytes)
    }
    fn u64(&mut self, field: &'static str) -> Result<u64, RecordError> {
        self.array(field).map(u64::from_le_bytes)
    }
    fn string(&mut self, field: &'static str) -> Result<String, RecordError> {
        let n = self.u32(field)?;
        let s = self.take(field, n.into())?;
        String::from_utf8(s.to_vec()).map_err(|_| RecordError::NotUtf8 { field })
    }
    /// A map's bytes (their count first), as fields of their own.
    fn map(&mut self, field: &'static str) -> Result<Fields<'a>, RecordError> {
        let n = self.u32(field)?;
        self.take(field, n.into()).map(Fields::new)
    }
    fn string_map(&mut self, field: &'static str) -> Result<BTreeMap<String, String>, RecordError> {
        let mut entries = self.map(field)?;
        let mut map = BTreeMap::new();
        while !entries.done() {
            let k = entries.string(field)?;
            let v = entries.string(field)?;
            map.insert(k, v);
        }
        Ok(map)
    }
    fn done(&self) -> bool {
        self.at == self.body.len()
    }
    fn rest(&mut self) -> &'a [u8] {
        let s = &self.body[self.at..];
        self.at = self.body.len();
        s
    }
}

/// A record's opcode and body at `at`, or what is wrong with its framing.
enum Frame<'a> {
    Whole {
        opcode: u8,
        body: &'a [u8],
    },
    /// Fewer bytes than an opcode and a length.
    ShortHeader,
    PastTheEnd {
        opcode: u8,
        length: u64,
        available: u64,
    },
}

fn frame(bytes: &[u8], at: usize) -> Frame<'_> {
    let Some(head) = bytes.get(at..at + RECORD_HEADER) else {
        return Frame::ShortHeader;
    };
    let opcode = head[0];
    let length = u64::from_le_bytes(head[1..].try_into().expect("8 bytes"));
    let available = (bytes.len() - at - RECORD_HEADER) as u64;
    if length > available {
        return Frame::PastTheEnd {
            opcode,
            length,
            available,
        };
    }
    let start = at + RECORD_HEADER;
    Frame::Whole {
        opcode,
        body: &bytes[start..start + length as usize],
    }
}

/// One of the records the log's reader takes (schemas, channels, messages, metadata), parsed.
pub(super) fn parse(opcode: u8, body: &[u8]) -> Result<Option<Record<'_>>, RecordError> {
    let mut f = Fields::new(body);
    Ok(Some(match opcode {
        op::SCHEMA => {
            let header = SchemaHeader {
                id: f.u16("schema id")?,
                name: f.string("schema name")?,
                encoding: f.string("schema encoding")?,
            };
            let n = f.u32("schema data")?;
            let data = Cow::Borrowed(f.take("schema data", n.into())?);
            Record::Schema { header, data }
        }
        op::CHANNEL => Record::Channel(Channel {
            id: f.u16("channel id")?,
            schema_id: f.u16("channel schema id")?,
            topic: f.string("channel topic")?,
            message_encoding: f.string("channel message encoding")?,
            metadata: f.string_map("channel metadata")?,
        }),
        op::MESSAGE => {
            let header = MessageHeader {
                channel_id: f.u16("message channel id")?,
                sequence: f.u32("message sequence")?,
                log_time: f.u64("message log time")?,
                publish_time: f.u64("message publish time")?,
            };
            Record::Message {
                header,
                data: Cow::Borrowed(f.rest()),
            }
        }
        op::METADATA => Record::Metadata(Metadata {
            name: f.string("metadata name")?,
            metadata: f.string_map("metadata")?,
        }),
        _ => return Ok(None),
    }))
}

fn chunk_index(body: &[u8]) -> Result<ChunkIndex, RecordError> {
    let mut f = Fields::new(body);
    let message_start_time = f.u64("chunk index start time")?;
    let message_end_time = f.u64("chunk index end time")?;
    let chunk_start_offset = f.u64("chunk start offset")?;
    let chunk_length = f.u64("chunk length")?;
    let mut offsets = f.map("message index offsets")?;
    let mut message_index_offsets = BTreeMap::new();
    while !offsets.done() {
        let channel = offsets.u16("message index offsets")?;
        message_index_offsets.insert(channel, offsets.u64("message index offsets")?);
    }
    Ok(ChunkIndex {
        message_start_time,
        message_end_time,
        chunk_start_offset,
        chunk_length,
        message_index_offsets,
        message_index_length: f.u64("message index length")?,
        compression: f.string("chunk index compression")?,
        compressed_size: f.u64("chunk index compressed size")?,
        uncompressed_size: f.u64("chunk index uncompressed size")?,
    })
}

/// The records a chunk's decompressed data holds (those the reader takes; others skipped).
pub(super) fn chunk_records(data: &[u8]) -> Result<Vec<Record<'_>>, RecordError> {
    let mut out = Vec::new();
    let mut at = 0;
    while at < data.len() {
        match frame(data, at) {
            Frame::Whole { opcode, body } => {
                if let Some(r) = parse(opcode, body)? {
                    out.push(r);
                }
                at += RECORD_HEADER + body.len();
            }
            Frame::ShortHeader => {
                return Err(RecordError::Short {
                    field: "record opcode and length",
                    at: at as u64,
                    needed: RECORD_HEADER as u64,
                    available: (data.len() - at) as u64,
                });
            }
            Frame::PastTheEnd {
                opcode,
                length,
                available,
            } => {
                return Err(RecordError::PastTheEnd {
                    at: at as u64,
                    opcode,
                    length,
                    available,
                });
            }
        }
    }
    Ok(out)
}

/// A chunk that verified: its decompressed records' bytes.
pub(super) struct Chunk<'a> {
    pub offset: u64,
    pub data: Cow<'a, [u8]>,
    /// Its CRC vouched for its bytes (a CRC of 0 is "not computed").
    pub verified: bool,
}

/// What identifies a chunk's contents, to see a copy of one: its decompressed size and CRC,
/// both of what was checked (its times, which nothing checks, may differ in a damaged copy).
type ChunkKey = (usize, u32);

/// A chunk record's body, checked and decompressed (see the module's docs).
fn check_chunk(body: &[u8]) -> Result<(ChunkKey, Cow<'_, [u8]>, bool), Damage> {
    let mut f = Fields::new(body);
    let header = (|| {
        Ok::<_, RecordError>(records::ChunkHeader {
            message_start_time: f.u64("chunk start time")?,
            message_end_time: f.u64("chunk end time")?,
            uncompressed_size: f.u64("chunk uncompressed size")?,
            uncompressed_crc: f.u32("chunk CRC")?,
            compression: f.string("chunk compression")?,
            compressed_size: f.u64("chunk compressed size")?,
        })
    })()
    .map_err(Damage::BadRecord)?;
    let compressed = f.rest();
    if header.compressed_size != compressed.len() as u64 {
        return Err(Damage::ChunkLength {
            compressed_size: header.compressed_size,
            available: compressed.len() as u64,
        });
    }
    let declared = header.uncompressed_size;
    let data = decompress(&header.compression, compressed, declared)?;
    let saved = header.uncompressed_crc;
    if saved != 0 {
        let calculated = crc32fast::hash(&data);
        if calculated != saved {
            return Err(Damage::BadCrc { saved, calculated });
        }
    }
    chunk_records(&data).map_err(Damage::BadInnerRecord)?;
    let crc = if saved != 0 {
        saved
    } else {
        crc32fast::hash(&data)
    };
    Ok(((data.len(), crc), data, saved != 0))
}

/// A chunk's data, decompressed into a buffer that grows only with what comes out and stops one
/// byte past the size the chunk claims (itself bounded first).
fn decompress<'a>(
    compression: &str,
    compressed: &'a [u8],
    declared: u64,
) -> Result<Cow<'a, [u8]>, Damage> {
    let n = compressed.len() as u64;
    let ratio = match compression {
        "" => 1,
        "zstd" => ZSTD_MAX_RATIO,
        other => return Err(Damage::UnsupportedCompression(other.into())),
    };
    let limit = n.saturating_mul(ratio).min(MAX_CHUNK_BYTES);
    if declared > limit {
        return Err(Damage::ImplausibleSize {
            uncompressed_size: declared,
            compressed_size: n,
            limit,
        });
    }
    if compression.is_empty() {
        if declared != n {
            return Err(Damage::SizeMismatch {
                declared,
                actual: n,
            });
        }
        return Ok(Cow::Borrowed(compressed));
    }
    // The frame may say its size too (Python's writer puts it there): a disagreement is damage.
    if let Ok(Some(frame)) = zstd::zstd_safe::get_frame_content_size(compressed)
        && frame != declared
    {
        return Err(Damage::SizeMismatch {
            declared,
            actual: frame,
        });
    }
    let undecodable = |e: std::io::Error| Damage::Undecodable(e.to_string());
    let decoder = zstd::stream::read::Decoder::with_buffer(compressed).map_err(undecodable)?;
    let mut out = Vec::new();
    decoder
        .take(declared + 1)
        .read_to_end(&mut out)
        .map_err(undecodable)?;
    if out.len() as u64 != declared {
        return Err(Damage::SizeMismatch {
            declared,
            actual: out.len() as u64,
        });
    }
    Ok(Cow::Owned(out))
}

/// The summary's records the reader takes (schemas, channels) and its chunk index.
#[derive(Default)]
pub(super) struct Summary<'a> {
    pub records: Vec<Record<'a>>,
    /// The chunks' offsets, in order.
    pub chunks: Vec<u64>,
}

/// What follows the data section.
pub(super) enum Tail<'a> {
    Summary(Summary<'a>),
    /// A footer that says there is no summary.
    NoSummary,
    /// The file does not end in a footer and the magic (it was cut, or its end is damaged).
    NoFooter,
}

/// The summary, when the file ends in a footer whose summary verifies.
pub(super) fn summary(bytes: &[u8]) -> Result<Tail<'_>, DamagedRecord> {
    let n = bytes.len();
    if n < mcap::MAGIC.len() * 2 + FOOTER_RECORD || bytes[n - mcap::MAGIC.len()..] != *mcap::MAGIC {
        return Ok(Tail::NoFooter);
    }
    let footer_at = n - mcap::MAGIC.len() - FOOTER_RECORD;
    let Frame::Whole {
        opcode: op::FOOTER,
        body,
    } = frame(&bytes[..n - mcap::MAGIC.len()], footer_at)
    else {
        return Ok(Tail::NoFooter);
    };
    let mut f = Fields::new(body);
    let (Ok(start), Ok(_), Ok(saved)) = (
        f.u64("summary start"),
        f.u64("summary offset start"),
        f.u32("summary CRC"),
    ) else {
        return Ok(Tail::NoFooter);
    };
    let damaged = |reason| DamagedRecord {
        offset: footer_at as u64,
        opcode: Some(op::FOOTER),
        reason,
        resumed_at: None,
    };
    if start == 0 {
        return Ok(Tail::NoSummary);
    }
    if start < mcap::MAGIC.len() as u64 || start > footer_at as u64 {
        return Err(damaged(Damage::BadSummary(RecordError::OutOfRange {
            field: "summary start",
            value: start,
            limit: footer_at as u64,
        })));
    }
    let start = start as usize;
    if saved != 0 {
        // From the summary's start up to the footer's CRC field.
        let calculated = crc32fast::hash(&bytes[start..n - mcap::MAGIC.len() - 4]);
        if calculated != saved {
            return Err(damaged(Damage::SummaryCrc { saved, calculated }));
        }
    }
    let section = &bytes[..footer_at];
    let mut out = Summary::default();
    let mut at = start;
    while at < footer_at {
        let Frame::Whole { opcode, body } = frame(section, at) else {
            return Err(damaged(Damage::BadSummary(RecordError::Short {
                field: "summary record",
                at: at as u64,
                needed: RECORD_HEADER as u64,
                available: (footer_at - at) as u64,
            })));
        };
        match opcode {
            op::CHUNK_INDEX => {
                let index = chunk_index(body).map_err(|e| damaged(Damage::BadSummary(e)))?;
                out.chunks.push(index.chunk_start_offset);
            }
            op::SCHEMA | op::CHANNEL => {
                if let Some(r) = parse(opcode, body).map_err(|e| damaged(Damage::BadSummary(e)))? {
                    out.records.push(r);
                }
            }
            _ => {}
        }
        at += RECORD_HEADER + body.len();
    }
    out.chunks.sort_unstable();
    Ok(Tail::Summary(out))
}

/// What the walk meets, in the file's order.
pub(super) enum Item<'a> {
    /// A schema, channel, message or metadata record outside the chunks.
    Record {
        offset: u64,
        opcode: u8,
        record: Record<'a>,
    },
    Chunk(Chunk<'a>),
    Damaged(DamagedRecord),
}

/// The walk over the data section (see the module's docs).
///
/// Only a chunk's CRC vouches for its record's length: from one chunk that verified to the
/// next, the walk goes by lengths nothing checks (message indexes, metadata), so when it meets
/// damage it looks for the next chunk from the end of the last one that verified, not from
/// where it noticed (a damaged length may have carried it past intact chunks).
pub(super) struct Walk<'a> {
    bytes: &'a [u8],
    /// None: the walk is over.
    pos: Option<usize>,
    /// Where the last chunk that verified ends (or the magic).
    trusted: usize,
    /// The offsets already reported damaged.
    failed: HashSet<usize>,
    /// The index's entries already gone to.
    tried: HashSet<usize>,
    /// The damaged chunks whose framing held, and where each ends.
    damaged_chunks: BTreeMap<usize, usize>,
    /// Damaged chunks a scan met, to report.
    pending: VecDeque<DamagedRecord>,
    /// The chunks' offsets from a summary that verified (None: find chunks by scanning).
    index: Option<Vec<u64>>,
    seen: HashMap<ChunkKey, u64>,
    /// A chunk the scan verified, kept for the step that reads it.
    scanned: Option<(usize, ChunkKey, Cow<'a, [u8]>, bool)>,
    pub truncated: Option<Truncation>,
    /// The data-end record's offset and CRC, once reached.
    pub data_end: Option<(usize, u32)>,
}

impl<'a> Walk<'a> {
    /// The walk, or None when the file neither starts with the magic nor holds a chunk.
    pub fn new(bytes: &'a [u8], index: Option<Vec<u64>>) -> Option<(Self, Option<DamagedRecord>)> {
        let mut walk = Self {
            bytes,
            pos: Some(mcap::MAGIC.len()),
            trusted: mcap::MAGIC.len(),
            failed: HashSet::new(),
            tried: HashSet::new(),
            damaged_chunks: BTreeMap::new(),
            pending: VecDeque::new(),
            index,
            seen: HashMap::new(),
            scanned: None,
            truncated: None,
            data_end: None,
        };
        if bytes.starts_with(mcap::MAGIC) {
            return Some((walk, None));
        }
        // A chunk that verifies says this is a log whose start is damaged, not another file;
        // the records after the magic are read when they start where they should.
        let chunk = walk.find_next(0, false)?;
        let at = match frame(bytes, mcap::MAGIC.len()) {
            Frame::Whole {
                opcode: op::HEADER, ..
            } => mcap::MAGIC.len(),
            _ => chunk,
        };
        walk.pos = Some(at);
        walk.trusted = at;
        let damaged = DamagedRecord {
            offset: 0,
            opcode: None,
            reason: Damage::BadMagic,
            resumed_at: Some(at as u64),
        };
        Some((walk, Some(damaged)))
    }

    /// The next chunk not yet read, from the end of the last one that verified: the next the
    /// index names, or the next that verifies (or, with `data_end`, a data-end record).
    fn resync(&mut self, data_end: bool) -> Option<usize> {
        let from = self.trusted;
        match &self.index {
            Some(chunks) => {
                // Each entry once: one whose bytes are no chunk could lead back to the damage.
                // Not inside a damaged chunk either: no chunk is inside another.
                let inside = |c: usize| {
                    let before = self.damaged_chunks.range(..c).next_back();
                    before.is_some_and(|(_, &end)| c < end)
                };
                let next = chunks.iter().map(|&c| c as usize).find(|&c| {
                    c >= from && c < self.bytes.len() && !self.tried.contains(&c) && !inside(c)
                })?;
                self.tried.insert(next);
                Some(next)
            }
            None => self.find_next(from, data_end),
        }
    }

    /// The next offset from `from` where a chunk that verifies starts (or, with `data_end`,
    /// a data-end record). A damaged chunk met on the way is reported (its framing held, so it
    /// is one) and stepped over whole: no chunk is inside another, and looking inside each of
    /// many nested false ones would take quadratic time.
    fn find_next(&mut self, from: usize, data_end: bool) -> Option<usize> {
        let bytes = self.bytes;
        let mut at = from;
        while at < bytes.len() {
            if let Some(&end) = self.damaged_chunks.get(&at) {
                at = end;
                continue;
            }
            let opcode = bytes[at];
            let candidate = opcode == op::CHUNK || data_end && opcode == op::DATA_END;
            if candidate
                && !self.failed.contains(&at)
                && let Frame::Whole { body, .. } = frame(bytes, at)
            {
                if opcode == op::DATA_END {
                    if body.len() == 4 {
                        return Some(at);
                    }
                } else {
                    match check_chunk(body) {
                        Ok((key, data, verified)) => {
                            self.scanned = Some((at, key, data, verified));
                            return Some(at);
                        }
                        Err(reason) if reason.framed() => {
                            let end = at + RECORD_HEADER + body.len();
                            self.failed.insert(at);
                            self.damaged_chunks.insert(at, end);
                            self.pending.push_back(DamagedRecord {
                                offset: at as u64,
                                opcode: Some(op::CHUNK),
                                reason,
                                resumed_at: None,
                            });
                            at = end;
                            continue;
                        }
                        Err(_) => {}
                    }
                }
            }
            at += 1;
        }
        None
    }

    /// A damaged record at `at`: report it (once) and go on where [`Self::resync`] says.
    fn damaged(&mut self, at: usize, opcode: Option<u8>, reason: Damage) -> Option<Item<'a>> {
        let first = self.failed.insert(at);
        self.tried.insert(at);
        let next = self.resync(true);
        self.pos = next;
        if next.is_none() && self.index.is_none() {
            self.truncated = Some(Truncation::NoDataEnd);
        }
        first.then(|| {
            Item::Damaged(DamagedRecord {
                offset: at as u64,
                opcode,
                reason,
                resumed_at: next.map(|n| n as u64),
            })
        })
    }

    /// The walk met the end of the file at `at`: the cut, unless a chunk that verifies was
    /// passed over by a damaged length (then the walk goes on there).
    fn end(&mut self, at: usize, opcode: Option<u8>, cut: Truncation) -> Option<Item<'a>> {
        let available = (self.bytes.len() - at) as u64;
        let length = match cut {
            Truncation::InRecord { length, .. } => length,
            _ => RECORD_HEADER as u64,
        };
        let item = self.damaged(at, opcode, Damage::PastTheEnd { length, available });
        if self.pos.is_none() && self.index.is_none() {
            // Nothing readable follows: not damage, where the file was cut.
            self.truncated = Some(cut);
            return None;
        }
        item
    }
}

impl<'a> Iterator for Walk<'a> {
    type Item = Item<'a>;

    fn next(&mut self) -> Option<Item<'a>> {
        loop {
            if let Some(d) = self.pending.pop_front() {
                return Some(Item::Damaged(d));
            }
            let at = self.pos?;
            let bytes = self.bytes;
            let (opcode, body) = match frame(bytes, at) {
                Frame::Whole { opcode, body } => (opcode, body),
                Frame::ShortHeader if at == bytes.len() => {
                    if let Some(item) = self.end(at, None, Truncation::NoDataEnd) {
                        return Some(item);
                    }
                    continue;
                }
                Frame::ShortHeader => {
                    let cut = Truncation::InRecordHeader { offset: at as u64 };
                    if let Some(item) = self.end(at, Some(bytes[at]), cut) {
                        return Some(item);
                    }
                    continue;
                }
                Frame::PastTheEnd {
                    opcode,
                    length,
                    available,
                } => {
                    let cut = Truncation::InRecord {
                        offset: at as u64,
                        opcode,
                        length,
                        available,
                    };
                    if let Some(item) = self.end(at, Some(opcode), cut) {
                        return Some(item);
                    }
                    continue;
                }
            };
            let next = at + RECORD_HEADER + body.len();
            match opcode {
                op::CHUNK => {
                    let checked = match self.scanned.take() {
                        Some((scanned_at, key, data, verified)) if scanned_at == at => {
                            Ok((key, data, verified))
                        }
                        _ => check_chunk(body),
                    };
                    match checked {
                        Ok((key, data, verified)) => {
                            self.pos = Some(next);
                            self.trusted = next;
                            if let Some(&of) = self.seen.get(&key) {
                                return Some(Item::Damaged(DamagedRecord {
                                    offset: at as u64,
                                    opcode: Some(opcode),
                                    reason: Damage::Duplicate { of },
                                    resumed_at: None,
                                }));
                            }
                            self.seen.insert(key, at as u64);
                            return Some(Item::Chunk(Chunk {
                                offset: at as u64,
                                data,
                                verified,
                            }));
                        }
                        Err(reason) => {
                            if reason.framed() {
                                self.damaged_chunks.insert(at, next);
                            }
                            if let Some(item) = self.damaged(at, Some(opcode), reason) {
                                return Some(item);
                            }
                        }
                    }
                }
                op::DATA_END => {
                    let Ok(crc) = Fields::new(body).u32("data section CRC") else {
                        let reason = Damage::BadRecord(RecordError::Short {
                            field: "data section CRC",
                            at: 0,
                            needed: 4,
                            available: body.len() as u64,
                        });
                        if let Some(item) = self.damaged(at, Some(opcode), reason) {
                            return Some(item);
                        }
                        continue;
                    };
                    // A chunk not yet read says the lengths that led here were damaged (or this
                    // is not the data end): go on there.
                    if let Some(chunk) = self.resync(false) {
                        self.pos = Some(chunk);
                        continue;
                    }
                    self.data_end = Some((at, crc));
                    self.pos = None;
                    return None;
                }
                // The file's footer where the data section should go on: it ended unclosed.
                op::FOOTER if next + mcap::MAGIC.len() == bytes.len() => {
                    self.pos = None;
                    self.truncated = Some(Truncation::NoDataEnd);
                    return None;
                }
                // Anywhere else, a damaged record (a chunk's opcode with a flipped bit, say).
                op::FOOTER => {
                    if let Some(item) = self.damaged(at, Some(opcode), Damage::MisplacedFooter) {
                        return Some(item);
                    }
                }
                op::SCHEMA | op::CHANNEL | op::MESSAGE | op::METADATA => {
                    match parse(opcode, body) {
                        Ok(Some(record)) => {
                            self.pos = Some(next);
                            return Some(Item::Record {
                                offset: at as u64,
                                opcode,
                                record,
                            });
                        }
                        Ok(None) => unreachable!("parse takes these opcodes"),
                        Err(e) => {
                            if let Some(item) = self.damaged(at, Some(opcode), Damage::BadRecord(e))
                            {
                                return Some(item);
                            }
                        }
                    }
                }
                // Records the reader has no use for, and (0x80 and up) private ones MCAP allows.
                op::HEADER
                | op::MESSAGE_INDEX
                | op::CHUNK_INDEX
                | op::ATTACHMENT
                | op::ATTACHMENT_INDEX
                | op::STATISTICS
                | op::METADATA_INDEX
                | op::SUMMARY_OFFSET
                | 0x80.. => self.pos = Some(next),
                _ => {
                    if let Some(item) = self.damaged(at, Some(opcode), Damage::UnknownOpcode) {
                        return Some(item);
                    }
                }
            }
        }
    }
}
