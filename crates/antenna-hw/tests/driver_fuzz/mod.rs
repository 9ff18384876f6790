//! The drivers' fuzz, shared by `tests/fuzz_drivers.rs` (a fixed count, for `cargo test`) and
//! `examples/fuzz.rs` (bounded by seconds, JSON counts for a fuzz runner).
//!
//! Seeded and repeatable: random and mutated serial byte streams (valid frames with bit flips,
//! truncations, insertions, splices, line noise), commands through a line that takes what it
//! pleases, and Net F/T datagrams (random lengths and bytes, mutated records, sequence games),
//! some through a real loopback socket on simulated time. Each input runs under
//! `catch_unwind` (a panic is a crash) and a watchdog (an input longer than [`HANG`] ends the
//! process: a hang); its outcome is checked against an oracle of what a typed error or a safe
//! state is, and an outcome that is neither counts as an unclear error, with its first
//! description kept.
#![allow(dead_code)]

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use antenna_hw::drivers::framing::{FrameDecoder, MAX_FRAME, MAX_PAYLOAD, encode_frame};
use antenna_hw::drivers::netft::{
    Datagram, MAX_FORWARD_JUMP, NetFt, NetFtConfig, NetFtFault, RECORD_LEN, RdtRecord, RdtStream,
    WINDOW,
};
use antenna_hw::drivers::serial_board::{
    BoardCommand, BoardReader, BoardState, DROP_WINDOW, Sent, SerialError, Transmitter,
};
use rand::Rng;
use rand::rngs::StdRng;

use crate::fuzzing::{self, Budget, Category, HANG, Tally};

/// One input: its outcome is fine, or unclear (described).
type Check = Result<(), String>;

/// Every category: its name and one input's run.
pub const CATEGORIES: [Category<()>; 5] = [
    ("serial_stream", |_, rng| {
        serial_stream(rng).map(|()| "handled")
    }),
    ("serial_transmit", |_, rng| {
        serial_transmit(rng).map(|()| "handled")
    }),
    ("netft_datagrams", |_, rng| {
        netft_datagrams(rng).map(|()| "handled")
    }),
    ("netft_sequences", |_, rng| {
        netft_sequences(rng).map(|()| "handled")
    }),
    ("netft_loopback", |_, rng| {
        netft_loopback(rng).map(|()| "handled")
    }),
];

/// Run every category with `seed` (see [`fuzzing::run`]).
pub fn run(seed: u64, budget: Budget) -> Vec<(&'static str, Tally)> {
    fuzzing::run("drivers", &CATEGORIES, &(), seed, budget)
}

fn ensure(ok: bool, why: impl FnOnce() -> String) -> Check {
    if ok { Ok(()) } else { Err(why()) }
}

// ---------------------------------------------------------------------------------------------
// The serial board.

fn frame_of(payload: &[u8]) -> Vec<u8> {
    let mut f = [0u8; MAX_FRAME];
    let n = encode_frame(payload, &mut f).expect("a payload that fits");
    f[..n].to_vec()
}

fn random_state(rng: &mut StdRng, seq: u8) -> BoardState {
    let bit = |rng: &mut StdRng| rng.random_bool(0.1);
    BoardState {
        seq,
        encoder_counts: [rng.random(), rng.random()],
        limits: antenna_hw::LimitSwitches {
            azimuth_min: bit(rng),
            azimuth_max: bit(rng),
            attitude_min: bit(rng),
            attitude_max: bit(rng),
        },
        watchdog_tripped: bit(rng),
        motors_enabled: bit(rng),
    }
}

fn random_bytes(rng: &mut StdRng, len: usize) -> Vec<u8> {
    let zeros = rng.random_range(0.0..0.3);
    (0..len)
        .map(|_| {
            if rng.random_bool(zeros) {
                0
            } else {
                rng.random()
            }
        })
        .collect()
}

/// A stream of the board's bytes: states whole (their frames intact), among random bytes and
/// frames bit-flipped, truncated, with bytes inserted, spliced, or too long.
fn board_stream(rng: &mut StdRng) -> (Vec<u8>, Vec<Vec<u8>>) {
    let mut out = Vec::new();
    let mut intact = Vec::new();
    let mut seq: u8 = rng.random();
    for _ in 0..rng.random_range(1..40) {
        seq = seq.wrapping_add(1);
        let state = frame_of(&random_state(rng, seq).encode());
        match rng.random_range(0..9) {
            0 => {
                let n = rng.random_range(0..100);
                out.extend(random_bytes(rng, n));
            }
            1 | 2 => {
                intact.push(state[1..state.len() - 1].to_vec());
                out.extend(&state);
            }
            3 => {
                let n = rng.random_range(1..=MAX_PAYLOAD);
                let payload: Vec<u8> = (0..n).map(|_| rng.random()).collect();
                let f = frame_of(&payload);
                intact.push(f[1..f.len() - 1].to_vec());
                out.extend(f);
            }
            4 => {
                let mut f = state.clone();
                for _ in 0..rng.random_range(1..4) {
                    let i = rng.random_range(0..f.len());
                    f[i] ^= 1 << rng.random_range(0..8);
                }
                out.extend(f);
            }
            5 => out.extend(&state[..rng.random_range(0..state.len())]),
            6 => {
                let mut f = state.clone();
                for _ in 0..rng.random_range(1..5) {
                    let i = rng.random_range(0..=f.len());
                    f.insert(i, rng.random());
                }
                out.extend(f);
            }
            7 => {
                let other = frame_of(&random_state(rng, seq ^ 0x55).encode());
                let cut = rng.random_range(0..state.len());
                let from = rng.random_range(0..other.len());
                out.extend(&state[..cut]);
                out.extend(&other[from..]);
            }
            _ => {
                let n = rng.random_range(MAX_FRAME..4 * MAX_FRAME);
                out.extend((0..n).map(|_| rng.random_range(1..=255u8)));
            }
        }
    }
    (out, intact)
}

/// The decoder gives one result per delimited non-empty segment; a payload only for a segment
/// that is that payload's encoding exactly; every intact frame back whole (it resynchronises);
/// the board reader's counts and newest state agree with the frames, however the bytes are cut.
fn serial_stream(rng: &mut StdRng) -> Check {
    let (stream, intact) = board_stream(rng);
    let mut segments = Vec::new();
    let mut from = 0;
    for (i, &b) in stream.iter().enumerate() {
        if b == 0 {
            if i > from {
                segments.push(&stream[from..i]);
            }
            from = i + 1;
        }
    }
    let mut decoder = FrameDecoder::new();
    let results: Vec<_> = stream
        .iter()
        .filter_map(|&b| decoder.push(b).map(|r| r.map(|p| p.to_vec())))
        .collect();
    ensure(results.len() == segments.len(), || {
        format!("{} results for {} segments", results.len(), segments.len())
    })?;
    let mut states = Vec::new();
    for (segment, result) in segments.iter().zip(&results) {
        if let Ok(p) = result {
            let f = frame_of(p);
            ensure(&f[1..f.len() - 1] == *segment, || {
                format!("a payload from a segment that is not its encoding: {segment:?}")
            })?;
            if let Some(s) = BoardState::decode(p) {
                states.push(s);
            }
        }
        if intact.iter().any(|f| f == segment) {
            ensure(result.is_ok(), || {
                format!("an intact frame refused: {result:?}")
            })?;
        }
    }
    let mut reader = BoardReader::new();
    let mut rest = &stream[..];
    while !rest.is_empty() {
        let n = rng.random_range(1..=rest.len().min(300));
        reader.push(&rest[..n]);
        rest = &rest[n..];
    }
    let c = reader.counts();
    ensure(c.states + c.repeated == states.len() as u64, || {
        format!("{c:?} for {} states decoded", states.len())
    })?;
    ensure(c.malformed == (results.len() - states.len()) as u64, || {
        format!("{c:?} for {} frames", results.len())
    })?;
    ensure(
        reader.latest().map(|s| s.seq) == states.last().map(|s| s.seq),
        || format!("newest {:?}, last {:?}", reader.latest(), states.last()),
    )
}

/// Commands through a line that takes all, part, nothing, or fails: the board decodes exactly
/// the commands counted sent, in order; every command is sent, dropped or pending; a drop
/// error exactly when the window holds more than allowed; an OS error only from the line.
fn serial_transmit(rng: &mut StdRng) -> Check {
    let allowed = rng.random_range(0..DROP_WINDOW);
    let mut tx = Transmitter::new(allowed);
    let mut wire: Vec<u8> = Vec::new();
    let blocking = rng.random_range(0.0..1.0);
    let sends = rng.random_range(1..250);
    let mut issued = 0u64;
    for k in 0..=sends {
        let payload = BoardCommand {
            seq: k as u8,
            voltage_mv: [rng.random(), rng.random()],
            enabled: k < sends,
            watchdog: k % 2 == 0,
        }
        .encode();
        let frame = frame_of(&payload);
        // This send's line: bytes it takes in all (then would-block), or an OS error.
        let mut budget = if rng.random_bool(blocking) {
            rng.random_range(0..frame.len())
        } else {
            usize::MAX
        };
        let fails = rng.random_bool(0.002);
        let mut errored = false;
        let line = |b: &[u8]| -> std::io::Result<usize> {
            if fails {
                errored = true;
                return Err(std::io::Error::from_raw_os_error(libc::EIO));
            }
            if budget == 0 {
                return Err(std::io::ErrorKind::WouldBlock.into());
            }
            let n = b.len().min(budget).min(1 + b.len() / 2 + budget % 7);
            budget -= n;
            wire.extend_from_slice(&b[..n]);
            Ok(n)
        };
        issued += 1;
        // A command behind one pending is loaded only once the line has been tried for that.
        let behind_pending = tx.pending() > 0 && k < sends;
        let r = if k < sends {
            tx.send(&frame, line)
        } else {
            // The last command replaces what is pending, as the stop does.
            tx.replace(&frame, line)
                .map(|whole| if whole { Sent::Whole } else { Sent::Partly })
        };
        match r {
            Err(SerialError::Io { errno, .. }) => {
                ensure(errored && errno == libc::EIO, || {
                    format!("an I/O error the line did not raise: {r:?}")
                })?;
                if behind_pending {
                    issued -= 1;
                }
                break;
            }
            Err(SerialError::CommandsDropped {
                dropped,
                window,
                allowed: a,
            }) => ensure(
                dropped > allowed
                    && a == allowed
                    && window == DROP_WINDOW
                    && dropped == tx.dropped_in_window()
                    && k < sends,
                || format!("a drop error out of place: {dropped} of {window}, {a} allowed"),
            )?,
            Err(e) => return Err(format!("an error a transmitter never gives: {e}")),
            Ok(_) => ensure(tx.dropped_in_window() <= allowed || k == sends, || {
                format!(
                    "{} dropped, {allowed} allowed, no error",
                    tx.dropped_in_window()
                )
            })?,
        }
        ensure(!errored || fails, || "an error from nowhere".into())?;
    }
    let c = tx.counts();
    ensure(
        c.commands_sent + c.commands_dropped + (tx.pending() > 0) as u64 + tx.unclosed() as u64
            == issued,
        || format!("{c:?}, pending {}, for {issued} issued", tx.pending()),
    )?;
    let mut decoder = FrameDecoder::new();
    let got: Vec<u8> = wire
        .iter()
        .filter_map(|&b| {
            decoder
                .push(b)
                .and_then(|r| r.ok().and_then(BoardCommand::decode))
        })
        .map(|c| c.seq)
        .collect();
    ensure(got.len() as u64 == c.commands_sent, || {
        format!(
            "the board decoded {} commands, {} counted sent",
            got.len(),
            c.commands_sent
        )
    })?;
    ensure(got.windows(2).all(|w| w[0] < w[1]), || {
        format!("commands out of order: {got:?}")
    })?;
    ensure(decoder.counts().malformed() <= c.commands_dropped, || {
        format!("{:?} beside {c:?}", decoder.counts())
    })
}

// ---------------------------------------------------------------------------------------------
// The Net F/T.

fn record(seq: u32, status: u32, rng: &mut StdRng) -> [u8; RECORD_LEN] {
    RdtRecord {
        rdt_sequence: seq,
        ft_sequence: rng.random(),
        status,
        counts: [0; 6].map(|_| rng.random()),
    }
    .encode()
}

/// A datagram near a stream whose newest sequence number is `newest`: random bytes of random
/// lengths, records near it (some with a status), mutated, truncated or extended records, and
/// datagrams sent before again.
fn datagram(rng: &mut StdRng, newest: u32, sent: &[Vec<u8>]) -> Vec<u8> {
    let near = |rng: &mut StdRng| newest.wrapping_add_signed(rng.random_range(-100..300));
    match rng.random_range(0..8) {
        0 => {
            let n = [RECORD_LEN, rng.random_range(0..600)][rng.random_range(0..2)];
            (0..n).map(|_| rng.random()).collect()
        }
        1 | 2 => {
            let status = if rng.random_bool(0.02) {
                rng.random()
            } else {
                0
            };
            let seq = near(rng);
            record(seq, status, rng).to_vec()
        }
        3 => {
            let seq = near(rng);
            let mut r = record(seq, 0, rng);
            for _ in 0..rng.random_range(1..4) {
                let i = rng.random_range(0..RECORD_LEN);
                r[i] ^= 1 << rng.random_range(0..8);
            }
            r.to_vec()
        }
        4 => {
            let seq = near(rng);
            record(seq, 0, rng)[..rng.random_range(0..RECORD_LEN)].to_vec()
        }
        5 => {
            let seq = near(rng);
            let mut r = record(seq, 0, rng).to_vec();
            let n = rng.random_range(1..100);
            r.extend((0..n).map(|_| rng.random::<u8>()));
            r
        }
        _ if !sent.is_empty() => sent[rng.random_range(0..sent.len())].clone(),
        _ => Vec::new(),
    }
}

/// One datagram's sorting: its kind fits its length and sequence number, the newest changes
/// exactly when the datagram is data, and to that datagram's record.
fn sorted_right(before: Option<RdtRecord>, bytes: &[u8], kind: Datagram, s: &RdtStream) -> Check {
    let after = s.latest();
    let fits = match bytes.len() {
        n if n < RECORD_LEN => kind == Datagram::Short,
        n if n > RECORD_LEN => kind == Datagram::Oversized,
        _ => !matches!(kind, Datagram::Short | Datagram::Oversized),
    };
    ensure(fits, || format!("{} bytes sorted {kind:?}", bytes.len()))?;
    if kind.is_new() {
        ensure(after == RdtRecord::decode(bytes), || {
            format!("{kind:?} but the newest is {after:?}")
        })?;
        if let (Datagram::Newest, Some(b), Some(a)) = (kind, before, after) {
            let ahead = a.rdt_sequence.wrapping_sub(b.rdt_sequence);
            ensure((1..=MAX_FORWARD_JUMP).contains(&ahead), || {
                format!("newest by {ahead}")
            })?;
        }
        ensure(kind != Datagram::Restart || before.is_some(), || {
            "a restart of nothing".into()
        })
    } else {
        ensure(after == before, || {
            format!("{kind:?} moved the newest from {before:?} to {after:?}")
        })
    }
}

/// Random and mutated datagrams: each sorted right, each counted once.
fn netft_datagrams(rng: &mut StdRng) -> Check {
    let mut s = RdtStream::new();
    let mut sent: Vec<Vec<u8>> = Vec::new();
    let n = rng.random_range(1..300);
    for _ in 0..n {
        let newest = s.latest().map_or(rng.random(), |r| r.rdt_sequence);
        let bytes = datagram(rng, newest, &sent);
        let before = s.latest();
        let kind = s.datagram(&bytes);
        sorted_right(before, &bytes, kind, &s)?;
        sent.push(bytes);
    }
    ensure(s.counts().datagrams() == n, || {
        format!("{:?} for {n} datagrams", s.counts())
    })
}

/// Sequence games: a stream (wrapping, with gaps and reordering), then an attack of what is
/// not data (repeats of records taken, within the window; short and oversized datagrams),
/// which must never make the data fresh, then a restart far away, which must be data by its
/// third record.
fn netft_sequences(rng: &mut StdRng) -> Check {
    let mut s = RdtStream::new();
    let mut seq: u32 = if rng.random_bool(0.3) {
        u32::MAX - rng.random_range(0..200)
    } else {
        rng.random()
    };
    let mut taken: Vec<[u8; RECORD_LEN]> = Vec::new();
    for _ in 0..rng.random_range(1..200) {
        seq = seq.wrapping_add(rng.random_range(1..4));
        let r = record(seq, 0, rng);
        let before = s.latest();
        let kind = s.datagram(&r);
        sorted_right(before, &r, kind, &s)?;
        if kind.is_new() {
            taken.push(r);
        }
        if rng.random_bool(0.1) {
            // A late one, within the window.
            let late = seq.wrapping_sub(rng.random_range(1..WINDOW));
            let r = record(late, 0, rng);
            let before = s.latest();
            let kind = s.datagram(&r);
            sorted_right(before, &r, kind, &s)?;
        }
    }
    let newest = s.latest().expect("a record").rdt_sequence;
    let recent: Vec<_> = taken
        .iter()
        .filter(|r| newest.wrapping_sub(u32::from_be_bytes([r[0], r[1], r[2], r[3]])) < WINDOW)
        .copied()
        .collect();
    for _ in 0..rng.random_range(1..500) {
        let bytes = match rng.random_range(0..3) {
            0 => recent[rng.random_range(0..recent.len())].to_vec(),
            1 => record(newest, 0, rng)[..rng.random_range(0..RECORD_LEN)].to_vec(),
            _ => {
                let mut r = recent[rng.random_range(0..recent.len())].to_vec();
                r.push(rng.random());
                r
            }
        };
        let kind = s.datagram(&bytes);
        ensure(!kind.is_new(), || {
            format!("{kind:?} from what is not data: {bytes:?}")
        })?;
    }
    // Far from the newest for all three records: beyond the jump ahead, beyond the window behind.
    let far = newest.wrapping_add(rng.random_range(MAX_FORWARD_JUMP + 1..=u32::MAX - 2 * WINDOW));
    let mut new_at = None;
    for k in 0..3u32 {
        let r = record(far.wrapping_add(k), 0, rng);
        let before = s.latest();
        let kind = s.datagram(&r);
        sorted_right(before, &r, kind, &s)?;
        if kind.is_new() {
            new_at.get_or_insert(k);
        }
    }
    ensure(new_at.is_some(), || {
        format!("a restart at {far} (newest {newest}) not followed")
    })
}

/// Datagrams through a real socket into the driver on simulated time: whatever comes, a poll
/// answers data only while a new, valid record was read within the stale time; else a typed
/// fault; a status fault only from a record with a status; no wrench before a record.
fn netft_loopback(rng: &mut StdRng) -> Check {
    const TICK_S: f64 = 1e-3;
    const STALE_S: f64 = 0.0105;
    let server = UdpSocket::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
    let mut config = NetFtConfig::new(server.local_addr().map_err(|e| e.to_string())?);
    config.stale_after_s = STALE_S;
    config.max_datagrams_per_poll = rng.random_range(1..64);
    let mut ft = NetFt::connect(config, 0.0).map_err(|e| e.to_string())?;
    server
        .set_read_timeout(Some(Duration::from_secs(5)))
        .map_err(|e| e.to_string())?;
    let mut buf = [0u8; 16];
    let (_, peer) = server.recv_from(&mut buf).map_err(|e| e.to_string())?;
    let mut sent: Vec<Vec<u8>> = Vec::new();
    let mut seq: u32 = rng.random();
    let mut last_new_tick = 0u64;
    let mut received = 0;
    let good = rng.random_range(0.0..1.0);
    for tick in 0..rng.random_range(5..60u64) {
        // Up to a tick's bound and more, well within the socket's queue.
        for _ in 0..rng.random_range(0..config.max_datagrams_per_poll + 16) {
            let bytes = if rng.random_bool(good) {
                seq = seq.wrapping_add(1);
                record(seq, 0, rng).to_vec()
            } else {
                datagram(rng, seq, &sent)
            };
            server.send_to(&bytes, peer).map_err(|e| e.to_string())?;
            sent.push(bytes);
        }
        // Read all that was sent, the loopback's delivery waited out at this simulated time,
        // unless a poll faults first: a loaded machine delivers late, and a fault is final (it
        // is judged by what the driver had read when it answered).
        let now_s = tick as f64 * TICK_S;
        let wait = Instant::now();
        let answer = loop {
            let a = ft.poll(now_s);
            let all = ft.counts().datagrams() >= sent.len() as u64;
            if a.is_err() || all || wait.elapsed() > HANG / 2 {
                break a;
            }
            std::thread::sleep(Duration::from_micros(20));
        };
        let c = ft.counts();
        if c.received > received {
            received = c.received;
            last_new_tick = tick;
        }
        let quiet_s = (tick - last_new_tick) as f64 * TICK_S;
        match answer {
            Ok(w) => {
                ensure(quiet_s <= STALE_S, || {
                    format!("data {quiet_s} s after the last new record")
                })?;
                ensure(w.is_some() == (received > 0), || {
                    format!("a wrench {w:?} after {received} records")
                })?;
                ensure(w.is_none_or(|w| w.is_finite()), || format!("{w:?}"))?;
            }
            Err(NetFtFault::Status(s)) => {
                ensure(s != 0 && c.status_faults > 0, || {
                    format!("status {s:#x} with {c:?}")
                })?;
                break;
            }
            Err(NetFtFault::Stale(age)) => {
                ensure(quiet_s > STALE_S && (age - quiet_s).abs() < 1e-9, || {
                    format!("stale {age} s, {quiet_s} s after the last new record")
                })?;
                break;
            }
            // Several polls a tick here: a flood is not this category's to tell.
            Err(NetFtFault::Flooded(age)) => {
                ensure(age > STALE_S, || format!("flooded {age} s"))?;
                break;
            }
        }
    }
    Ok(())
}
