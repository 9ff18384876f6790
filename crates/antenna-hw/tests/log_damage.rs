//! Damaged logs: a chunk whose bytes are damaged is skipped and reported, every other chunk is
//! read (found after the damage by the summary's chunk index, or by a scan when the summary is
//! lost), nothing is allocated on a damaged header's word, and `recover` writes every intact
//! chunk. The fuzz (`log_fuzz`) holds the reader to that on random damage.

mod log_fuzz;

use std::path::PathBuf;

use antenna_hw::logging::{self, Damage, LogContents, Truncation};
use log_fuzz::Written;

#[global_allocator]
static GLOBAL: log_fuzz::Largest = log_fuzz::Largest;

/// A chunk record: its opcode and length, then the chunk's times, size, CRC, compression
/// ("zstd") and compressed size; its data from byte 53.
const LENGTH: usize = 1;
const UNCOMPRESSED_SIZE: usize = 25;
const DATA: usize = 53;

fn temp(name: &str) -> PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("antenna-log-damage-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// 3000 states, 75 a second: 40 chunks.
fn written(name: &str) -> Written {
    let w = log_fuzz::write(&temp(name), &log_fuzz::states(3_000, 1.0 / 75.0, 1));
    assert!(w.chunks.len() >= 40, "{} chunks", w.chunks.len());
    w
}

fn sequences(c: &LogContents) -> Vec<u64> {
    c.states.iter().map(|s| s.sequence[0]).collect()
}

/// The sequences of every chunk but `skipped`.
fn all_but(w: &Written, skipped: &[usize]) -> Vec<u64> {
    w.chunks
        .iter()
        .enumerate()
        .filter(|(k, _)| !skipped.contains(k))
        .flat_map(|(_, c)| c.sequences.iter().copied())
        .collect()
}

fn read(bytes: &[u8]) -> LogContents {
    logging::read_log_from_bytes(bytes).unwrap()
}

fn set_u64(bytes: &mut [u8], at: usize, value: u64) {
    bytes[at..at + 8].copy_from_slice(&value.to_le_bytes());
}

#[test]
fn a_log_with_one_flipped_bit_keeps_every_intact_chunk() {
    let w = written("one-bit.mcap");
    let third = w.chunks[3].span.start;
    let mut bytes = w.bytes.clone();
    bytes[third + DATA + 100] ^= 0x10;
    let c = read(&bytes);
    assert_eq!(sequences(&c), all_but(&w, &[3]));
    assert_eq!(c.whole_chunks as usize, w.chunks.len() - 1);
    assert!(c.truncated.is_none());
    let [d] = c.damaged.as_slice() else {
        panic!("{:?}", c.damaged)
    };
    assert_eq!(d.offset as usize, third);
    assert!(
        matches!(d.reason, Damage::BadCrc { .. } | Damage::Undecodable(_)),
        "{d}"
    );
    // The next chunk is where the reading went on.
    assert_eq!(d.resumed_at, Some(w.chunks[4].span.start as u64));
}

#[test]
fn a_chunk_whose_opcode_reads_as_a_footer_is_skipped_and_the_reading_goes_on() {
    // The fuzz's case: one chunk damaged, the next one's opcode (0x06) flipped to a footer's
    // (0x02), and the summary lost; the reading once ended there, dropping every later chunk.
    let w = written("footer-opcode.mcap");
    let mut bytes = w.bytes.clone();
    bytes[w.chunks[3].span.start + DATA + 100] ^= 0x10;
    bytes[w.chunks[4].span.start] ^= 0x04;
    let summary = w.chunks.last().unwrap().span.end + 40;
    bytes[summary] ^= 0x01;
    let c = read(&bytes);
    assert_eq!(sequences(&c), all_but(&w, &[3, 4]));
    let misplaced = c
        .damaged
        .iter()
        .find(|d| d.offset as usize == w.chunks[4].span.start)
        .expect("the footer-looking chunk is reported");
    assert_eq!(misplaced.reason, Damage::MisplacedFooter);
    assert_eq!(misplaced.resumed_at, Some(w.chunks[5].span.start as u64));
}

#[test]
fn a_chunk_claiming_an_impossible_size_is_skipped_without_allocating_it() {
    let w = written("huge-claim.mcap");
    let at = w.chunks[2].span.start;
    let mut bytes = w.bytes.clone();
    // One flipped bit, as the tester found: 2.8e14 bytes claimed.
    bytes[at + UNCOMPRESSED_SIZE + 6] ^= 0x01;
    log_fuzz::reset_largest_allocation();
    let c = read(&bytes);
    assert!(log_fuzz::largest_allocation() < 8 << 20);
    assert_eq!(sequences(&c), all_but(&w, &[2]));
    let [d] = c.damaged.as_slice() else {
        panic!("{:?}", c.damaged)
    };
    match &d.reason {
        Damage::ImplausibleSize {
            uncompressed_size,
            limit,
            ..
        } => {
            assert!(*uncompressed_size > 1 << 48);
            assert!(*limit <= logging::read::MAX_CHUNK_BYTES);
        }
        other => panic!("{other}"),
    }
    // A claim within the bounds but false is found out by the decompression, still bounded.
    let mut bytes = w.bytes.clone();
    set_u64(&mut bytes, at + UNCOMPRESSED_SIZE, 40 << 20);
    log_fuzz::reset_largest_allocation();
    let c = read(&bytes);
    assert!(log_fuzz::largest_allocation() < 8 << 20);
    let claimed = 40 << 20;
    assert!(
        matches!(c.damaged[0].reason, Damage::SizeMismatch { declared, .. } if declared == claimed),
        "{}",
        c.damaged[0]
    );
    assert_eq!(sequences(&c), all_but(&w, &[2]));
}

#[test]
fn a_whole_log_goes_on_at_the_next_chunk_its_index_names() {
    let w = written("index.mcap");
    let mut bytes = w.bytes.clone();
    // A record length that lands inside the next chunk: the linear reading loses its way.
    let at = w.chunks[5].span.start;
    bytes[at + LENGTH + 1] ^= 0x02;
    let c = read(&bytes);
    assert_eq!(sequences(&c), all_but(&w, &[5]));
    assert_eq!(c.damaged.len(), 1, "{:?}", c.damaged);
    assert_eq!(c.damaged[0].offset as usize, at);
    assert_eq!(c.damaged[0].resumed_at, Some(w.chunks[6].span.start as u64));
    assert!(c.truncated.is_none());
}

#[test]
fn a_cut_log_reads_every_chunk_after_a_damaged_one() {
    let w = written("cut-and-damaged.mcap");
    // Cut inside chunk 30: no summary to go by.
    let cut = w.chunks[30].span.start + 100;
    let mut bytes = w.bytes[..cut].to_vec();
    for k in [4, 9] {
        let at = w.chunks[k].span.start;
        // A length past the file's end, and one inside the next chunk.
        bytes[at + LENGTH + if k == 4 { 6 } else { 1 }] ^= 0x04;
    }
    let c = read(&bytes);
    let expected: Vec<u64> = (0..30)
        .filter(|k| ![4, 9].contains(k))
        .flat_map(|k| w.chunks[k].sequences.clone())
        .collect();
    assert_eq!(sequences(&c), expected);
    let offsets: Vec<_> = c.damaged.iter().map(|d| d.offset as usize).collect();
    assert_eq!(offsets, [w.chunks[4].span.start, w.chunks[9].span.start]);
    assert!(matches!(c.damaged[0].reason, Damage::PastTheEnd { .. }));
    for (d, k) in c.damaged.iter().zip([5, 10]) {
        assert_eq!(d.resumed_at, Some(w.chunks[k].span.start as u64), "{d}");
    }
    let cut_at = w.chunks[30].span.start as u64;
    assert!(
        matches!(c.truncated, Some(Truncation::InRecord { offset, .. }) if offset == cut_at),
        "{:?}",
        c.truncated
    );
}

#[test]
fn a_copied_chunk_is_read_once_and_reported() {
    let w = written("copied.mcap");
    let r = w.chunks[7].span.clone();
    let mut bytes = w.bytes.clone();
    let copy = bytes[r.clone()].to_vec();
    bytes.splice(r.end..r.end, copy);
    let c = read(&bytes);
    assert_eq!(sequences(&c), all_but(&w, &[]));
    assert!(
        c.damaged
            .iter()
            .any(|d| d.offset as usize == r.end
                && d.reason == Damage::Duplicate { of: r.start as u64 }),
        "{:?}",
        c.damaged
    );
}

#[test]
fn a_damaged_first_chunk_leaves_the_channels_to_the_summary_or_says_why_chunks_are_skipped() {
    let w = written("first-chunk.mcap");
    let mut bytes = w.bytes.clone();
    bytes[w.chunks[0].span.start + DATA + 10] ^= 0x80;
    // The first chunk holds the schemas and channels; the summary repeats them.
    let c = read(&bytes);
    assert_eq!(sequences(&c), all_but(&w, &[0]));
    // The state, the events, the four standard topics, the scene and /rosout.
    assert_eq!(c.channels.len(), 8);
    assert_eq!(c.damaged.len(), 1);
    // Cut before the summary, the chunks' channels are lost: each chunk is reported.
    bytes.truncate(w.summary.start - 20);
    let c = read(&bytes);
    assert!(c.states.is_empty() && c.truncated.is_some());
    assert_eq!(c.damaged.len(), w.chunks.len());
    assert!(
        c.damaged[1..]
            .iter()
            .all(|d| matches!(d.reason, Damage::UndefinedChannel { .. })),
        "{:?}",
        c.damaged
    );
    assert!(logging::describe(&c).contains("whose definition was lost"));
}

#[test]
fn damage_outside_the_chunks_is_reported_by_the_data_sections_crc() {
    let w = written("metadata.mcap");
    let mut bytes = w.bytes.clone();
    // A byte of the configuration in the metadata record, before the first chunk.
    let at = bytes
        .windows(6)
        .position(|x| x == b"[beam]")
        .expect("the configuration is in the metadata");
    bytes[at + 1] = b'x';
    let c = read(&bytes);
    assert_eq!(sequences(&c), all_but(&w, &[]));
    let [d] = c.damaged.as_slice() else {
        panic!("{:?}", c.damaged)
    };
    assert!(matches!(d.reason, Damage::DataSectionCrc { .. }), "{d}");
    // The footer gone after a whole data section.
    let c = read(&w.bytes[..w.bytes.len() - 3]);
    assert_eq!(sequences(&c), all_but(&w, &[]));
    assert_eq!(c.damaged[0].reason, Damage::NoFooter);
}

#[test]
fn a_log_whose_magic_is_damaged_is_read_and_junk_is_refused() {
    let w = written("magic.mcap");
    let mut bytes = w.bytes.clone();
    bytes[2] ^= 0x01;
    let c = read(&bytes);
    assert_eq!(c.damaged[0].reason, Damage::BadMagic);
    // The reading went on after the magic: the metadata is there.
    assert_eq!(c.damaged[0].resumed_at, Some(8));
    assert!(c.config().unwrap().is_ok());
    assert_eq!(sequences(&c), all_but(&w, &[]));
    for junk in [&b""[..], b"not an mcap file", &[0x06; 4096]] {
        let e = logging::read_log_from_bytes(junk).unwrap_err();
        assert!(e.to_string().contains("no MCAP magic"), "{e}");
    }
}

#[test]
fn recovering_a_damaged_log_writes_every_intact_chunk() {
    let w = written("to-recover.mcap");
    let mut bytes = w.bytes.clone();
    for k in [0, 11, 12, 25] {
        bytes[w.chunks[k].span.start + DATA + 7] ^= 0x01;
    }
    let input = temp("damaged-input.mcap");
    std::fs::write(&input, &bytes).unwrap();
    let out = temp("recovered-from-damaged.mcap");
    let r = logging::recover(&input, &out).unwrap();
    let expected = all_but(&w, &[0, 11, 12, 25]);
    assert_eq!(r.states as usize, expected.len());
    assert_eq!(r.damaged.len(), 4);
    let back = logging::read_log(&out).unwrap();
    assert!(back.damaged.is_empty() && back.truncated.is_none());
    assert_eq!(sequences(&back), expected);
    assert!(back.config().unwrap().is_ok(), "the metadata is kept");
    let text = logging::describe(&read(&bytes));
    assert!(text.contains("damaged: 4 records skipped"), "{text}");
    assert!(text.contains(&format!("a chunk at byte {}", w.chunks[11].span.start)));
}

#[test]
fn a_log_error_names_the_io_error_inside_it() {
    let e = logging::LogError::Mcap {
        path: "run.mcap".into(),
        source: mcap::McapError::Io(std::io::Error::other("the disk is full")),
    };
    let text = e.to_string();
    assert!(
        text.starts_with("run.mcap: mcap: I/O error") && text.ends_with(": the disk is full"),
        "{text}"
    );
}

#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_names_its_cause() {
    use antenna_core::config::Config;
    use antenna_hw::protocol::meta::RunMeta;
    let states = log_fuzz::states(5_000, 0.01, 2);
    let meta = RunMeta::new(&Config::default(), "twin");
    let result = logging::LogWriter::create("/dev/full", &meta).and_then(|mut w| {
        states.iter().try_for_each(|s| w.write_state(s))?;
        w.finish()
    });
    let e = result.unwrap_err().to_string();
    assert!(e.starts_with("/dev/full: "), "{e}");
    assert!(e.contains("No space left on device"), "{e}");
}

#[test]
fn the_fuzz_of_damaged_logs_finds_no_crash_hang_loss_or_unclear_error() {
    let w = written("fuzz.mcap");
    let counts = log_fuzz::run(&w, 16, &temp(""), |n| n < 300);
    println!("{}", counts.json());
    assert_eq!(counts.inputs, 300);
    assert_eq!(counts.failures(), 0, "{}", counts.json());
    assert!(counts.damaged_records > 100, "{}", counts.json());
    assert!(counts.largest_allocation < 8 << 20, "{}", counts.json());
}

#[cfg(target_os = "linux")]
#[test]
fn a_device_or_a_fifo_is_refused_as_no_log_without_reading_or_blocking() {
    let fifo = temp("fifo.mcap");
    let _ = std::fs::remove_file(&fifo);
    let name = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a NUL-terminated path; mkfifo touches nothing else.
    assert_eq!(unsafe { libc::mkfifo(name.as_ptr(), 0o600) }, 0);
    // /dev/zero has no end and a FIFO blocks whoever opens it for reading until a writer comes:
    // each would hang the reader, which instead refuses them before reading.
    for path in [
        PathBuf::from("/dev/zero"),
        fifo.clone(),
        std::env::temp_dir(),
    ] {
        for e in [
            logging::read_log(&path).unwrap_err(),
            logging::recover(&path, temp("out.mcap")).unwrap_err(),
        ] {
            assert!(
                matches!(e, logging::LogError::NotALogFile(_)),
                "{}: {e:?}",
                path.display()
            );
            assert!(e.to_string().contains("not a regular file"), "{e}");
        }
    }
}
