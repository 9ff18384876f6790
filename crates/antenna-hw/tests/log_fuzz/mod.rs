//! The log reader's fuzz: logs the project's writer wrote, with many chunks, then cut at random
//! offsets, with 1-8 bits flipped, runs of bytes overwritten, chunks' headers hit, chunks
//! copied or removed, bytes inserted (and these combined). Each input is read (and every
//! fourth recovered and read back) on a thread of its own; what is counted, per input:
//!
//! - `crashes`: a panic (caught);
//! - `hangs`: no answer within [`HANG_BOUND`] (a failure detector, not a timing test);
//! - `unclear_errors`: an error where a state was recoverable (a damaged log is read, not
//!   refused), or no word of the damage (neither a damaged record nor a cut reported);
//! - `states_lost`: states of chunks whose bytes were not touched that were not read back
//!   (a chunk's states are recoverable when its bytes are intact and its channel's definition
//!   is: the first chunk's, or the summary's, intact);
//! - `wrong_states`: states read back that are not the ones written, or read twice.
//!
//! The test `log_damage.rs` runs a fixed number of inputs; `examples/fuzz.rs` runs for a
//! number of seconds and writes the counts as JSON. With `LOG_FUZZ_FAILURES=DIR` in the
//! environment, each failing input is written to DIR.

#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Duration;

use antenna_core::config::Config;
use antenna_hw::logging::{self, LogContents, LogWriter};
use antenna_hw::protocol::meta::RunMeta;
use antenna_hw::protocol::state::AntennaState;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How long one input may take before it counts as a hang.
pub const HANG_BOUND: Duration = Duration::from_secs(10);

/// The largest single allocation on this thread since [`reset_largest_allocation`]: a reader
/// that allocated what a damaged header claims would show here (or abort the process).
pub struct Largest;
thread_local! {
    // Per thread: tests on other threads allocate too.
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    LARGEST.with(|l| l.set(l.get().max(size)));
}

// SAFETY: every call is passed on unchanged to the system allocator; only sizes are noted.
unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: the caller's layout, as GlobalAlloc::alloc requires it.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: ptr came from System.alloc with this layout (every allocation goes there).
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        // SAFETY: ptr came from System with this layout; the caller vouches for new_size.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

pub fn reset_largest_allocation() {
    LARGEST.with(|l| l.set(0));
}

pub fn largest_allocation() -> usize {
    LARGEST.with(|l| l.get())
}

/// A chunk of the written log: its record's bytes and the states' sequences in it.
#[derive(Debug, Clone)]
pub struct WrittenChunk {
    pub span: Range<usize>,
    pub sequences: Vec<u64>,
}

/// A log as written, with what the writer put where.
pub struct Written {
    pub bytes: Vec<u8>,
    pub chunks: Vec<WrittenChunk>,
    /// From the summary's start to the file's end.
    pub summary: Range<usize>,
    /// Each state, by its sequence.
    pub states: BTreeMap<u64, AntennaState>,
}

/// States as a run makes them: a tick each `tick_s` (the writer closes a chunk each second of
/// them), noisy sensors, a tap now and then (so the events channel has messages).
pub fn states(n: u64, tick_s: f64, seed: u64) -> Vec<AntennaState> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|k| AntennaState {
            tick: [k],
            sequence: [k],
            sequence_check: [k],
            time_s: [k as f64 * tick_s],
            encoder_rad: [0.3 * (k as f64 * 1e-3).sin(), rng.random_range(-1e-4..1e-4)],
            force_n: [rng.random(), rng.random(), rng.random()],
            taps: [(k / 400) as u32],
            ..Default::default()
        })
        .collect()
}

/// A log of `n` states written by [`LogWriter`] to `path`, read back with where its chunks are.
pub fn write(path: &Path, states: &[AntennaState]) -> Written {
    // A fixed start: the same log (so the same inputs) from one run to the next.
    let meta = RunMeta {
        started_unix_ns: 1_700_000_000_000_000_000,
        ..RunMeta::new(&Config::default(), "twin")
    };
    let mut w = LogWriter::create(path, &meta).unwrap();
    for s in states {
        w.write_state(s).unwrap();
    }
    w.finish().unwrap();
    let bytes = std::fs::read(path).unwrap();
    // The `mcap` crate's own reader, on a file it wrote whole: where each chunk is.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let footer = mcap::read::footer(&bytes).unwrap();
    let mut chunks = Vec::new();
    for index in &summary.chunk_indexes {
        let start = index.chunk_start_offset as usize;
        let mut sequences = Vec::new();
        for m in summary.stream_chunk(&bytes, index).unwrap() {
            let m = m.unwrap();
            if m.channel.topic == logging::STATE_TOPIC {
                // The CDR header and the ROS 2 header before the state.
                let s =
                    AntennaState::from_bytes(&m.data[4 + logging::ros2::STATE_PREFIX..]).unwrap();
                sequences.push(s.sequence[0]);
            }
        }
        chunks.push(WrittenChunk {
            span: start..start + index.chunk_length as usize,
            sequences,
        });
    }
    let states = states.iter().map(|s| (s.sequence[0], *s)).collect();
    Written {
        bytes,
        chunks,
        summary: footer.summary_start as usize..bytes_len(path),
        states,
    }
}

fn bytes_len(path: &Path) -> usize {
    std::fs::metadata(path).unwrap().len() as usize
}

/// A mutated log and what of the written one is still whole in it.
#[derive(Debug, Clone)]
pub struct Mutated {
    pub bytes: Vec<u8>,
    /// Where each written chunk's bytes are now (a copied chunk is at two places).
    pub chunks: Vec<(usize, Range<usize>)>,
    /// The written summary's place, while offsets still hold (no chunk copied or removed).
    pub summary: Option<Range<usize>>,
    /// The bytes changed (set where a byte differs from what was there).
    pub dirty: Vec<bool>,
    pub what: Vec<String>,
}

impl Mutated {
    fn new(w: &Written) -> Self {
        Self {
            bytes: w.bytes.clone(),
            chunks: w
                .chunks
                .iter()
                .enumerate()
                .map(|(k, c)| (k, c.span.clone()))
                .collect(),
            summary: Some(w.summary.clone()),
            dirty: vec![false; w.bytes.len()],
            what: Vec::new(),
        }
    }

    fn intact(&self, r: &Range<usize>) -> bool {
        r.end <= self.bytes.len() && !self.dirty[r.clone()].iter().any(|d| *d)
    }

    /// The sequences a reader must recover.
    pub fn recoverable(&self, w: &Written) -> BTreeSet<u64> {
        let defined = self.chunks.iter().any(|(k, r)| *k == 0 && self.intact(r))
            || self.summary.as_ref().is_some_and(|r| self.intact(r));
        if !defined {
            return BTreeSet::new();
        }
        self.chunks
            .iter()
            .filter(|(_, r)| self.intact(r))
            .flat_map(|(k, _)| w.chunks[*k].sequences.iter().copied())
            .collect()
    }

    pub fn changed(&self, w: &Written) -> bool {
        self.bytes != w.bytes
    }

    fn set(&mut self, at: usize, byte: u8) {
        if self.bytes[at] != byte {
            self.bytes[at] = byte;
            self.dirty[at] = true;
        }
    }

    fn flip(&mut self, at: usize, bit: u32) {
        self.set(at, self.bytes[at] ^ (1 << bit));
        self.what.push(format!("flip bit {bit} of byte {at}"));
    }

    fn overwrite(&mut self, rng: &mut ChaCha8Rng, at: usize, n: usize) {
        let end = (at + n).min(self.bytes.len());
        for i in at..end {
            self.set(i, rng.random());
        }
        self.what.push(format!("overwrite bytes {at}..{end}"));
    }

    fn truncate(&mut self, at: usize) {
        self.bytes.truncate(at);
        self.dirty.truncate(at);
        self.what.push(format!("cut at byte {at}"));
    }

    fn splice(&mut self, at: usize, remove: usize, insert: &[u8]) {
        self.bytes.splice(at..at + remove, insert.iter().copied());
        self.dirty
            .splice(at..at + remove, insert.iter().map(|_| false));
        let shift = |x: usize| {
            if x >= at + remove {
                x - remove + insert.len()
            } else {
                x
            }
        };
        self.chunks
            .retain(|(_, r)| r.end <= at || r.start >= at + remove);
        for (_, r) in &mut self.chunks {
            *r = shift(r.start)..shift(r.end);
        }
        // The footer's offsets no longer hold.
        self.summary = None;
    }

    fn copy_chunk(&mut self, k: usize) {
        let (orig, r) = self.chunks[k].clone();
        let copy = self.bytes[r.clone()].to_vec();
        self.splice(r.end, 0, &copy);
        self.chunks.push((orig, r.end..r.end + copy.len()));
        self.chunks.sort_by_key(|(_, r)| r.start);
        self.what.push(format!("copy chunk {orig} after itself"));
    }

    fn insert(&mut self, at: usize, junk: &[u8]) {
        self.splice(at, 0, junk);
        let end = at + junk.len();
        self.dirty[at..end].fill(true);
        self.what
            .push(format!("insert {} bytes at byte {at}", junk.len()));
    }

    fn remove_chunk(&mut self, k: usize) {
        let (orig, r) = self.chunks[k].clone();
        self.splice(r.start, r.len(), &[]);
        self.what.push(format!("remove chunk {orig}"));
    }
}

/// One input: a mutation (or a few) of the written log, chosen by `rng`.
pub fn mutate(w: &Written, rng: &mut ChaCha8Rng) -> Mutated {
    let mut m = Mutated::new(w);
    if rng.random_bool(0.3) {
        let k = rng.random_range(0..m.chunks.len());
        match rng.random_range(0..3) {
            0 => m.copy_chunk(k),
            1 => m.remove_chunk(k),
            _ => {
                let at = rng.random_range(0..m.bytes.len());
                let junk: Vec<u8> = (0..rng.random_range(1..=64))
                    .map(|_| rng.random())
                    .collect();
                m.insert(at, &junk);
            }
        }
    }
    let kind = rng.random_range(0..6);
    let len = m.bytes.len();
    match kind {
        0 => {
            let at = rng.random_range(0..len);
            m.truncate(at);
        }
        1 => {
            for _ in 0..rng.random_range(1..=8) {
                let at = rng.random_range(0..len);
                m.flip(at, rng.random_range(0..8));
            }
        }
        2 => {
            let at = rng.random_range(0..len);
            let n = if rng.random_bool(0.5) {
                rng.random_range(1..=16)
            } else {
                rng.random_range(1..=4096)
            };
            m.overwrite(rng, at, n);
        }
        3 => {
            // A chunk's header: its record length, times, sizes, CRC, compression.
            let (_, r) = m.chunks[rng.random_range(0..m.chunks.len())].clone();
            let at = r.start + rng.random_range(1..(9 + 44).min(r.len()));
            m.flip(at, rng.random_range(0..8));
        }
        4 => {
            // The summary and footer, while they are where the footer says.
            let s = m.summary.clone().unwrap_or(len.saturating_sub(64)..len);
            let at = rng.random_range(s.start..s.end.min(len));
            m.flip(at, rng.random_range(0..8));
        }
        _ => {
            // Several at once: flips, an overwrite, then a cut.
            for _ in 0..rng.random_range(1..=4) {
                let at = rng.random_range(0..len);
                m.flip(at, rng.random_range(0..8));
            }
            let at = rng.random_range(0..len);
            let n = rng.random_range(1..=64);
            m.overwrite(rng, at, n);
            if rng.random_bool(0.5) {
                let at = rng.random_range(0..m.bytes.len());
                m.truncate(at);
            }
        }
    }
    m
}

/// What one input's reading gave.
enum Outcome {
    Read {
        contents: Box<LogContents>,
        /// The recovered file read back: its states and whether it read whole.
        recovered: Option<Result<(Vec<u64>, bool), String>>,
        largest_allocation: usize,
    },
    Failed(String),
}

/// The counts of a fuzz run.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Counts {
    pub inputs: u64,
    pub crashes: u64,
    pub hangs: u64,
    pub unclear_errors: u64,
    /// The states of intact chunks across all inputs: what there was to recover.
    pub states_recoverable: u64,
    pub states_lost: u64,
    pub wrong_states: u64,
    /// Inputs read Ok, and the damaged records they reported.
    pub read: u64,
    pub damaged_records: u64,
    pub largest_allocation: usize,
}

impl Counts {
    pub fn failures(&self) -> u64 {
        self.crashes + self.hangs + self.unclear_errors + self.states_lost + self.wrong_states
    }

    pub fn json(&self) -> String {
        format!(
            "{{\"inputs\": {}, \"crashes\": {}, \"hangs\": {}, \"unclear_errors\": {}, \
             \"states_recoverable\": {}, \"states_lost\": {}, \"wrong_states\": {}, \"read\": {}, \
             \"damaged_records\": {}, \"largest_allocation_bytes\": {}}}",
            self.inputs,
            self.crashes,
            self.hangs,
            self.unclear_errors,
            self.states_recoverable,
            self.states_lost,
            self.wrong_states,
            self.read,
            self.damaged_records,
            self.largest_allocation
        )
    }
}

/// Read (and, with `recover_to`, recover and read back) `bytes` on a thread of its own.
fn read_input(bytes: Vec<u8>, recover_to: Option<PathBuf>) -> Option<std::thread::Result<Outcome>> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let outcome = std::panic::catch_unwind(move || {
            reset_largest_allocation();
            let contents = match logging::read_log_from_bytes(&bytes) {
                Ok(c) => c,
                Err(e) => return Outcome::Failed(e.to_string()),
            };
            let _ = logging::describe(&contents);
            let largest_allocation = largest_allocation();
            let recovered = recover_to.map(|out| {
                let input = out.with_extension("in.mcap");
                std::fs::write(&input, &bytes).map_err(|e| e.to_string())?;
                logging::recover(&input, &out).map_err(|e| e.to_string())?;
                let back = logging::read_log(&out).map_err(|e| e.to_string())?;
                let whole = back.truncated.is_none() && back.damaged.is_empty();
                Ok((back.states.iter().map(|s| s.sequence[0]).collect(), whole))
            });
            Outcome::Read {
                contents: Box::new(contents),
                recovered,
                largest_allocation,
            }
        });
        let _ = tx.send(outcome);
    });
    rx.recv_timeout(HANG_BOUND).ok()
}

/// Run inputs from `seed` until `more` says stop (given the inputs so far); print each failing
/// input's mutations to stderr.
pub fn run(w: &Written, seed: u64, scratch: &Path, mut more: impl FnMut(u64) -> bool) -> Counts {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut counts = Counts::default();
    while more(counts.inputs) {
        let m = mutate(w, &mut rng);
        let expected = m.recoverable(w);
        let recover_to = (counts.inputs % 4 == 0).then(|| scratch.join("recovered.mcap"));
        counts.inputs += 1;
        counts.states_recoverable += expected.len() as u64;
        let before = counts.clone();
        match read_input(m.bytes.clone(), recover_to) {
            None => counts.hangs += 1,
            Some(Err(_)) => counts.crashes += 1,
            Some(Ok(Outcome::Failed(e))) => {
                // Refusing is right only for a file with nothing to recover.
                if !expected.is_empty() || e.is_empty() {
                    counts.unclear_errors += 1;
                    counts.states_lost += expected.len() as u64;
                }
            }
            Some(Ok(Outcome::Read {
                contents,
                recovered,
                largest_allocation,
            })) => {
                counts.read += 1;
                counts.damaged_records += contents.damaged.len() as u64;
                counts.largest_allocation = counts.largest_allocation.max(largest_allocation);
                let mut got = BTreeSet::new();
                for s in &contents.states {
                    let q = s.sequence[0];
                    let same = w
                        .states
                        .get(&q)
                        .is_some_and(|x| x.as_bytes() == s.as_bytes());
                    if !same || !got.insert(q) {
                        counts.wrong_states += 1;
                    }
                }
                counts.states_lost += expected.difference(&got).count() as u64;
                if m.changed(w) && contents.damaged.is_empty() && contents.truncated.is_none() {
                    counts.unclear_errors += 1;
                }
                match recovered {
                    None => {}
                    Some(Ok((states, whole))) => {
                        let back: BTreeSet<u64> = states.iter().copied().collect();
                        if !whole || back != got || states.len() != got.len() {
                            counts.states_lost += got.difference(&back).count().max(1) as u64;
                        }
                    }
                    // A log that was read can be recovered.
                    Some(Err(_)) => counts.unclear_errors += 1,
                }
            }
        }
        if counts.failures() != before.failures() {
            let n = counts.inputs - 1;
            eprintln!("log fuzz: input {n} (seed {seed}) failed: {:?}", m.what);
            // To read it again by hand: `antenna info` says what the reader made of it.
            if let Some(dir) = std::env::var_os("LOG_FUZZ_FAILURES") {
                let path = Path::new(&dir).join(format!("seed-{seed}-input-{n}.mcap"));
                let _ = std::fs::write(path, &m.bytes);
            }
        }
    }
    counts
}
