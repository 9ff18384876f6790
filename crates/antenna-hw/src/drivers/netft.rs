//! The ATI Net F/T force/torque sensor over UDP: its Raw Data Transfer (RDT) protocol.
//!
//! RDT (ATI's Net F/T manual, section "UDP interface"): the host sends 8-byte requests to the
//! sensor's UDP port 49152, `header u16 = 0x1234, command u16, sample_count u32` (big-endian;
//! command 0x0002 starts real-time streaming of `sample_count` records, 0 for ever, 0x0000
//! stops it, 0x0042 sets the device's own bias); the sensor answers with 36-byte records,
//! `rdt_sequence u32, ft_sequence u32, status u32, Fx Fy Fz Tx Ty Tz i32` in counts, which the
//! configuration's counts per newton and per newton-metre turn into a wrench (the Net F/T's
//! defaults are 1,000,000 of each). The sensor's axes are taken to be mounted along the rotated
//! frame X', Y', Z'.
//!
//! Only a record that is new and valid is data: a 36-byte datagram whose RDT sequence number
//! is newer than the newest taken ([`RdtStream`] sorts every datagram, see [`Datagram`]). Short
//! and oversized datagrams, duplicates (a sequence number seen within the last 64), late records
//! (older than the newest: they fill a gap, so a late record is not lost, but it is not used
//! either) and records out of sequence are counted, each by kind, and never make the data
//! fresh; so a sensor that sends only garbage, only repeats, or nothing, is stale alike after
//! `stale_after_s`. A sensor that restarts its sequence (it was restarted, or asked to stream
//! again) is followed: [`RESTART_RUN`] records in sequence far from the newest open a new epoch,
//! so the records after a restart are data within a few periods, not late until the new numbers
//! pass the old.
//!
//! A poll reads at most `max_datagrams_per_poll` datagrams, so a flood cannot stretch a tick;
//! what it leaves waits in the socket's queue. The newest record read is the sensor's newest only
//! when the queue was emptied: a flood that keeps it from emptying for `stale_after_s` is a fault
//! too. A status word that is not zero is a fault; faults latch until [`NetFt::clear_fault`]. A
//! software bias ([`NetFt::tare`]) subtracts the wrench of the moment it is taken.

use std::net::{SocketAddr, UdpSocket};

use antenna_core::hardware::Wrench;

pub const RDT_PORT: u16 = 49152;
pub const RDT_HEADER: u16 = 0x1234;
pub const CMD_STOP: u16 = 0x0000;
pub const CMD_START_REALTIME: u16 = 0x0002;
pub const CMD_SET_BIAS: u16 = 0x0042;
pub const RECORD_LEN: usize = 36;
/// Sequence numbers behind the newest that are remembered, to tell a duplicate from a late
/// record; a record further behind is out of sequence.
pub const WINDOW: u32 = 64;
/// A record newer than the newest by more than this many sequence numbers is out of sequence,
/// not taken on its own: one stray datagram (or a straggler of the epoch before a restart) must
/// not move the stream. A real gap this long is 36 ms at the sensor's fastest stream, 7 kHz,
/// stale already; a stream that did jump so far is followed like a restart, three records on.
pub const MAX_FORWARD_JUMP: u32 = 256;
/// Records out of sequence but in sequence with each other (each 1 to [`RESTART_GAP`] after
/// the one before) that open a new epoch. Three: one or two stray records do not move the
/// stream, and at 1 kHz a restart is followed within 3 ms, well inside the stale time. A restart
/// that lands within [`WINDOW`] behind the newest looks like repeats: it is data again once its
/// numbers pass the newest (at most 64 records on), or goes stale before.
pub const RESTART_RUN: u32 = 3;
/// The largest step between two records of a restart's run (records lost between them).
pub const RESTART_GAP: u32 = 4;
/// The default of [`NetFtConfig::max_datagrams_per_poll`]: over four periods of the sensor's
/// fastest stream (7 kHz) at 1 kHz, so a tick a few periods late still empties the queue.
pub const DEFAULT_MAX_DATAGRAMS_PER_POLL: usize = 32;

/// How to reach and read the sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetFtConfig {
    pub address: SocketAddr,
    pub counts_per_force: f64,
    pub counts_per_torque: f64,
    /// No new, valid record (or a queue that never empties) for this long is a fault (s).
    pub stale_after_s: f64,
    /// The most datagrams one poll reads.
    pub max_datagrams_per_poll: usize,
}

impl NetFtConfig {
    pub fn new(address: SocketAddr) -> Self {
        Self {
            address,
            counts_per_force: 1e6,
            counts_per_torque: 1e6,
            stale_after_s: 0.02,
            max_datagrams_per_poll: DEFAULT_MAX_DATAGRAMS_PER_POLL,
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetFtError {
    #[error("Net F/T at {address}: {reason}")]
    Connect { address: SocketAddr, reason: String },
    #[error(
        "Net F/T configuration: counts per force and per torque must be positive, got {force} and {torque}"
    )]
    Counts { force: f64, torque: f64 },
    #[error("Net F/T configuration: stale_after_s must be positive, got {0}")]
    Stale(f64),
    #[error("Net F/T configuration: a poll must read at least one datagram, got {0}")]
    Bound(usize),
    #[error("Net F/T I/O: {kind} (os error {errno})")]
    Io {
        kind: std::io::ErrorKind,
        errno: i32,
    },
}

/// A fault of the sensor, latched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NetFtFault {
    /// The record's status word was not zero (the device's own error bits).
    Status(u32),
    /// No new, valid record for this long (s): the sensor is silent, or sends only what is
    /// not data.
    Stale(f64),
    /// The queue has not been emptied for this long (s): more datagrams come than a poll
    /// reads, so the newest read may not be the newest sent.
    Flooded(f64),
}

/// One RDT record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RdtRecord {
    pub rdt_sequence: u32,
    pub ft_sequence: u32,
    pub status: u32,
    pub counts: [i32; 6],
}

impl RdtRecord {
    pub fn encode(&self) -> [u8; RECORD_LEN] {
        let mut b = [0u8; RECORD_LEN];
        b[0..4].copy_from_slice(&self.rdt_sequence.to_be_bytes());
        b[4..8].copy_from_slice(&self.ft_sequence.to_be_bytes());
        b[8..12].copy_from_slice(&self.status.to_be_bytes());
        for (i, c) in self.counts.iter().enumerate() {
            b[12 + 4 * i..16 + 4 * i].copy_from_slice(&c.to_be_bytes());
        }
        b
    }
    pub fn decode(b: &[u8]) -> Option<Self> {
        if b.len() != RECORD_LEN {
            return None;
        }
        let u = |k: usize| u32::from_be_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]);
        let mut counts = [0i32; 6];
        for (i, c) in counts.iter_mut().enumerate() {
            *c = u(12 + 4 * i) as i32;
        }
        Some(Self {
            rdt_sequence: u(0),
            ft_sequence: u(4),
            status: u(8),
            counts,
        })
    }
}

/// An RDT request.
pub fn request(command: u16, sample_count: u32) -> [u8; 8] {
    let mut b = [0u8; 8];
    b[0..2].copy_from_slice(&RDT_HEADER.to_be_bytes());
    b[2..4].copy_from_slice(&command.to_be_bytes());
    b[4..8].copy_from_slice(&sample_count.to_be_bytes());
    b
}

/// What one datagram was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Datagram {
    /// A record newer than the newest: the newest from now on. Data.
    Newest,
    /// The record that completed a restart's run: the newest of a new epoch. Data.
    Restart,
    /// Shorter than a record.
    Short,
    /// Longer than a record.
    Oversized,
    /// A sequence number taken already (the newest's, or one within the window).
    Duplicate,
    /// Older than the newest and not seen yet: it fills a gap but is not used.
    Late,
    /// Too far from the newest to be taken on its own: garbage, or a restart's first records.
    OutOfSequence,
}

impl Datagram {
    /// The datagram is a record that is new and valid (its status aside): data.
    pub fn is_new(self) -> bool {
        matches!(self, Datagram::Newest | Datagram::Restart)
    }
}

/// What the network did, counted from the sequence numbers, and what the polls read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct NetFtCounts {
    /// Records taken as the newest (a restart's included).
    pub received: u64,
    /// Sequence numbers skipped by the newest (a late record takes its own back).
    pub lost: u64,
    pub late: u64,
    pub duplicated: u64,
    /// Datagrams shorter, and longer, than a record.
    pub short: u64,
    pub oversized: u64,
    /// Records too far from the newest to be taken (a restart's first ones included).
    pub out_of_sequence: u64,
    /// New epochs: the sequence restarted.
    pub restarts: u64,
    pub status_faults: u64,
    /// Receive errors other than an empty queue (a refused port, on a connected socket).
    pub recv_errors: u64,
    /// The most datagrams one poll read (never above the configured bound).
    pub max_per_poll: u64,
    /// Polls that stopped at the bound with the queue not emptied.
    pub polls_at_bound: u64,
}

impl NetFtCounts {
    /// Datagrams that are not a record.
    pub fn malformed(&self) -> u64 {
        self.short + self.oversized
    }
    /// Every datagram read, of any kind.
    pub fn datagrams(&self) -> u64 {
        self.received + self.late + self.duplicated + self.malformed() + self.out_of_sequence
    }
}

/// The sequence accounting of an RDT stream, without the socket: each datagram sorted into a
/// [`Datagram`], counted, and the newest record kept. Allocation free; no input panics it.
#[derive(Debug, Clone, Default)]
pub struct RdtStream {
    counts: NetFtCounts,
    latest: Option<RdtRecord>,
    /// Bit k: sequence number (newest - k) was received.
    window: u64,
    /// A run of records out of sequence but in sequence with each other: the last one's
    /// sequence number and the run's length.
    run: Option<(u32, u32)>,
}

impl RdtStream {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn counts(&self) -> NetFtCounts {
        self.counts
    }
    /// The newest record taken.
    pub fn latest(&self) -> Option<RdtRecord> {
        self.latest
    }

    /// Sort one datagram (its bytes as received).
    pub fn datagram(&mut self, bytes: &[u8]) -> Datagram {
        if bytes.len() < RECORD_LEN {
            self.counts.short += 1;
            return Datagram::Short;
        }
        let Some(r) = RdtRecord::decode(bytes) else {
            self.counts.oversized += 1;
            return Datagram::Oversized;
        };
        let kind = self.record(r);
        match kind {
            Datagram::Newest | Datagram::Restart => self.counts.received += 1,
            Datagram::Duplicate => self.counts.duplicated += 1,
            Datagram::Late => self.counts.late += 1,
            Datagram::OutOfSequence => self.counts.out_of_sequence += 1,
            Datagram::Short | Datagram::Oversized => unreachable!("a decoded record"),
        }
        kind
    }

    fn take(&mut self, r: RdtRecord, window: u64) {
        self.latest = Some(r);
        self.window = window;
        self.run = None;
    }

    fn record(&mut self, r: RdtRecord) -> Datagram {
        let Some(newest) = self.latest else {
            self.take(r, 1);
            return Datagram::Newest;
        };
        let ahead = r.rdt_sequence.wrapping_sub(newest.rdt_sequence);
        if (1..=MAX_FORWARD_JUMP).contains(&ahead) {
            self.counts.lost += (ahead - 1) as u64;
            let window = if ahead >= 64 {
                1
            } else {
                self.window << ahead | 1
            };
            self.take(r, window);
            return Datagram::Newest;
        }
        let behind = newest.rdt_sequence.wrapping_sub(r.rdt_sequence);
        if behind < WINDOW {
            if self.window >> behind & 1 == 1 {
                return Datagram::Duplicate;
            }
            // It was counted lost when the newer record opened the gap.
            self.counts.lost = self.counts.lost.saturating_sub(1);
            self.window |= 1 << behind;
            return Datagram::Late;
        }
        // Far from the newest: garbage, or the first records of a restarted sequence.
        let run = match self.run {
            Some((last, n)) if (1..=RESTART_GAP).contains(&r.rdt_sequence.wrapping_sub(last)) => {
                n + 1
            }
            _ => 1,
        };
        if run >= RESTART_RUN {
            self.counts.restarts += 1;
            self.take(r, 1);
            return Datagram::Restart;
        }
        self.run = Some((r.rdt_sequence, run));
        Datagram::OutOfSequence
    }
}

/// The sensor's driver (see the module's docs).
#[derive(Debug)]
pub struct NetFt {
    socket: UdpSocket,
    config: NetFtConfig,
    stream: RdtStream,
    recv_errors: u64,
    max_per_poll: u64,
    polls_at_bound: u64,
    bias: Wrench,
    /// When a new, valid record was last read.
    last_new_s: f64,
    /// When a poll last emptied the queue.
    last_drained_s: f64,
    fault: Option<NetFtFault>,
    /// Longer than a record, so that a longer datagram is seen as one.
    buf: [u8; 512],
}

impl NetFt {
    /// Open a socket toward the sensor and start streaming; `now_s` starts the stale clock.
    pub fn connect(config: NetFtConfig, now_s: f64) -> Result<Self, NetFtError> {
        if !(config.counts_per_force > 0.0
            && config.counts_per_torque > 0.0
            && config.counts_per_force.is_finite()
            && config.counts_per_torque.is_finite())
        {
            return Err(NetFtError::Counts {
                force: config.counts_per_force,
                torque: config.counts_per_torque,
            });
        }
        if !(config.stale_after_s.is_finite() && config.stale_after_s > 0.0) {
            return Err(NetFtError::Stale(config.stale_after_s));
        }
        if config.max_datagrams_per_poll == 0 {
            return Err(NetFtError::Bound(config.max_datagrams_per_poll));
        }
        let err = |e: std::io::Error| NetFtError::Connect {
            address: config.address,
            reason: e.to_string(),
        };
        let local: SocketAddr = if config.address.is_ipv4() {
            "0.0.0.0:0".parse().expect("literal")
        } else {
            "[::]:0".parse().expect("literal")
        };
        let socket = UdpSocket::bind(local).map_err(err)?;
        socket.connect(config.address).map_err(err)?;
        socket.set_nonblocking(true).map_err(err)?;
        let ft = Self {
            socket,
            config,
            stream: RdtStream::new(),
            recv_errors: 0,
            max_per_poll: 0,
            polls_at_bound: 0,
            bias: Wrench::default(),
            last_new_s: now_s,
            last_drained_s: now_s,
            fault: None,
            buf: [0; 512],
        };
        ft.send(CMD_START_REALTIME, 0)?;
        Ok(ft)
    }

    fn send(&self, command: u16, samples: u32) -> Result<(), NetFtError> {
        self.socket
            .send(&request(command, samples))
            .map(|_| ())
            .map_err(|e| NetFtError::Io {
                kind: e.kind(),
                errno: e.raw_os_error().unwrap_or(0),
            })
    }

    /// Stop the stream (every exit path should).
    pub fn stop(&self) -> Result<(), NetFtError> {
        self.send(CMD_STOP, 0)
    }

    pub fn config(&self) -> &NetFtConfig {
        &self.config
    }
    pub fn counts(&self) -> NetFtCounts {
        NetFtCounts {
            recv_errors: self.recv_errors,
            max_per_poll: self.max_per_poll,
            polls_at_bound: self.polls_at_bound,
            ..self.stream.counts()
        }
    }
    pub fn fault(&self) -> Option<NetFtFault> {
        self.fault
    }
    pub fn clear_fault(&mut self) {
        self.fault = None;
    }
    pub fn latest_record(&self) -> Option<RdtRecord> {
        self.stream.latest()
    }

    /// Read the datagrams waiting, at most the configured bound; the newest wrench, biased, or
    /// the latched fault. Allocation free.
    pub fn poll(&mut self, now_s: f64) -> Result<Option<Wrench>, NetFtFault> {
        let mut read = 0;
        let mut drained = false;
        while read < self.config.max_datagrams_per_poll {
            match self.socket.recv(&mut self.buf) {
                Ok(n) => {
                    read += 1;
                    let kind = self.stream.datagram(&self.buf[..n]);
                    if !kind.is_new() {
                        continue;
                    }
                    self.last_new_s = now_s;
                    let status = self.stream.latest().map_or(0, |r| r.status);
                    if status != 0 {
                        self.stream.counts.status_faults += 1;
                        self.fault.get_or_insert(NetFtFault::Status(status));
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    drained = true;
                    break;
                }
                // A refused port (ICMP) on a connected socket: the device is not there; what
                // is queued behind the error is read next tick.
                Err(_) => {
                    self.recv_errors += 1;
                    drained = true;
                    break;
                }
            }
        }
        self.max_per_poll = self.max_per_poll.max(read as u64);
        if drained {
            self.last_drained_s = now_s;
        } else {
            self.polls_at_bound += 1;
        }
        if self.fault.is_none() {
            let quiet_s = now_s - self.last_new_s;
            let flooded_s = now_s - self.last_drained_s;
            if quiet_s > self.config.stale_after_s {
                self.fault = Some(NetFtFault::Stale(quiet_s));
            } else if flooded_s > self.config.stale_after_s {
                self.fault = Some(NetFtFault::Flooded(flooded_s));
            }
        }
        if let Some(f) = self.fault {
            return Err(f);
        }
        Ok(self
            .stream
            .latest()
            .map(|r| self.biased(self.wrench_of(&r))))
    }

    fn wrench_of(&self, r: &RdtRecord) -> Wrench {
        let f = self.config.counts_per_force;
        let t = self.config.counts_per_torque;
        Wrench {
            force_n: [0, 1, 2].map(|i| r.counts[i] as f64 / f),
            torque_nm: [3, 4, 5].map(|i| r.counts[i] as f64 / t),
        }
    }

    fn biased(&self, w: Wrench) -> Wrench {
        Wrench {
            force_n: [0, 1, 2].map(|i| w.force_n[i] - self.bias.force_n[i]),
            torque_nm: [0, 1, 2].map(|i| w.torque_nm[i] - self.bias.torque_nm[i]),
        }
    }

    /// Software bias: from now on the wrench of the newest record reads zero. False without one.
    pub fn tare(&mut self) -> bool {
        match self.stream.latest() {
            Some(r) => {
                self.bias = self.wrench_of(&r);
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(seq: u32) -> [u8; RECORD_LEN] {
        RdtRecord {
            rdt_sequence: seq,
            ft_sequence: seq,
            status: 0,
            counts: [seq as i32, 0, 0, 0, 0, 0],
        }
        .encode()
    }

    #[test]
    fn a_restarted_sequence_opens_a_new_epoch_at_its_third_record_in_sequence() {
        let mut s = RdtStream::new();
        for seq in 1000..1600 {
            assert_eq!(s.datagram(&rec(seq)), Datagram::Newest);
        }
        assert_eq!(s.datagram(&rec(1)), Datagram::OutOfSequence);
        assert_eq!(s.datagram(&rec(2)), Datagram::OutOfSequence);
        assert_eq!(s.datagram(&rec(3)), Datagram::Restart);
        assert_eq!(s.latest().unwrap().rdt_sequence, 3);
        assert_eq!(s.datagram(&rec(4)), Datagram::Newest);
        // The old epoch's stragglers are now out of sequence, not data.
        assert_eq!(s.datagram(&rec(1599)), Datagram::OutOfSequence);
        let c = s.counts();
        assert_eq!((c.restarts, c.out_of_sequence, c.late), (1, 3, 0));
        assert_eq!(c.datagrams(), 600 + 5);
    }

    #[test]
    fn repeats_and_stray_records_are_never_new() {
        let mut s = RdtStream::new();
        assert!(s.datagram(&rec(10)).is_new());
        for _ in 0..100 {
            assert_eq!(s.datagram(&rec(10)), Datagram::Duplicate);
        }
        // A stray far record twice in a row, or the same far record again, is no restart.
        for far in [5_000_000, 5_000_000, 5_000_001, 9, 5_000_001] {
            assert!(!s.datagram(&rec(far)).is_new(), "{far}");
        }
        assert_eq!(s.latest().unwrap().rdt_sequence, 10);
        assert_eq!(s.datagram(&[0; 35]), Datagram::Short);
        assert_eq!(s.datagram(&[]), Datagram::Short);
        assert_eq!(s.datagram(&[0; 37]), Datagram::Oversized);
        // A loop of old records within the window is repeats, however long it lasts.
        let mut s = RdtStream::new();
        for seq in 1..=40 {
            s.datagram(&rec(seq));
        }
        for _ in 0..10 {
            for seq in 1..=40 {
                assert_eq!(s.datagram(&rec(seq)), Datagram::Duplicate);
            }
        }
    }

    #[test]
    fn sequence_numbers_that_wrap_stay_in_order() {
        let mut s = RdtStream::new();
        for seq in [u32::MAX - 1, u32::MAX, 0, 2] {
            assert_eq!(s.datagram(&rec(seq)), Datagram::Newest, "{seq}");
        }
        assert_eq!(s.datagram(&rec(1)), Datagram::Late);
        assert_eq!(s.datagram(&rec(u32::MAX)), Datagram::Duplicate);
        assert_eq!(s.counts().lost, 0);
    }
}
