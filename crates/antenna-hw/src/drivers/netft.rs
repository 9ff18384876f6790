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
//! The driver reads without blocking, keeps the newest record, and counts exactly what the
//! network did, from the RDT sequence numbers: records lost (gaps), late (older than the newest,
//! arriving after it: they fill a gap, so a late record is not lost; it is not used either) and
//! duplicated (a sequence number seen before, within the last 64), and records of the wrong
//! size. A status word that is not zero is a fault, and so is no record for `silent_after_s`;
//! faults latch until [`NetFt::clear_fault`]. A software bias ([`NetFt::tare`]) subtracts the
//! wrench of the moment it is taken.

use std::net::{SocketAddr, UdpSocket};

use antenna_core::hardware::Wrench;

pub const RDT_PORT: u16 = 49152;
pub const RDT_HEADER: u16 = 0x1234;
pub const CMD_STOP: u16 = 0x0000;
pub const CMD_START_REALTIME: u16 = 0x0002;
pub const CMD_SET_BIAS: u16 = 0x0042;
pub const RECORD_LEN: usize = 36;

/// How to reach and read the sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetFtConfig {
    pub address: SocketAddr,
    pub counts_per_force: f64,
    pub counts_per_torque: f64,
    /// No record for this long is a fault (s).
    pub silent_after_s: f64,
}

impl NetFtConfig {
    pub fn new(address: SocketAddr) -> Self {
        Self {
            address,
            counts_per_force: 1e6,
            counts_per_torque: 1e6,
            silent_after_s: 0.02,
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
    #[error("Net F/T configuration: silent_after_s must be positive, got {0}")]
    Silence(f64),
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
    /// No record for this long (s).
    Silent(f64),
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

/// What the network did, counted from the sequence numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NetFtCounts {
    /// Records accepted as the newest.
    pub received: u64,
    pub lost: u64,
    pub late: u64,
    pub duplicated: u64,
    /// Datagrams that are not a 36-byte record.
    pub malformed: u64,
    pub status_faults: u64,
}

/// The sensor's driver (see the module's docs).
#[derive(Debug)]
pub struct NetFt {
    socket: UdpSocket,
    config: NetFtConfig,
    counts: NetFtCounts,
    latest: Option<RdtRecord>,
    /// Bit k: sequence number (newest - k) was received.
    window: u64,
    bias: Wrench,
    last_record_s: f64,
    fault: Option<NetFtFault>,
    buf: [u8; 512],
}

impl NetFt {
    /// Open a socket toward the sensor and start streaming; `now_s` starts the silence clock.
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
        if !(config.silent_after_s.is_finite() && config.silent_after_s > 0.0) {
            return Err(NetFtError::Silence(config.silent_after_s));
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
            counts: NetFtCounts::default(),
            latest: None,
            window: 0,
            bias: Wrench::default(),
            last_record_s: now_s,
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

    pub fn counts(&self) -> NetFtCounts {
        self.counts
    }
    pub fn fault(&self) -> Option<NetFtFault> {
        self.fault
    }
    pub fn clear_fault(&mut self) {
        self.fault = None;
    }
    pub fn latest_record(&self) -> Option<RdtRecord> {
        self.latest
    }

    fn accept(&mut self, r: RdtRecord) {
        if r.status != 0 {
            self.counts.status_faults += 1;
            self.fault = Some(NetFtFault::Status(r.status));
        }
        let Some(newest) = self.latest else {
            self.latest = Some(r);
            self.window = 1;
            self.counts.received += 1;
            return;
        };
        let d = r.rdt_sequence.wrapping_sub(newest.rdt_sequence) as i32;
        if d > 0 {
            self.counts.lost += (d - 1) as u64;
            self.window = if d >= 64 { 1 } else { self.window << d | 1 };
            self.latest = Some(r);
            self.counts.received += 1;
        } else if d == 0 {
            self.counts.duplicated += 1;
        } else {
            let age = d.unsigned_abs();
            if age < 64 && self.window >> age & 1 == 1 {
                self.counts.duplicated += 1;
            } else {
                self.counts.late += 1;
                if age < 64 {
                    // It was counted lost when the newer record opened the gap.
                    self.counts.lost = self.counts.lost.saturating_sub(1);
                    self.window |= 1 << age;
                }
            }
        }
    }

    /// Read every datagram waiting; the newest wrench, biased, or the latched fault. Allocation
    /// free.
    pub fn poll(&mut self, now_s: f64) -> Result<Option<Wrench>, NetFtFault> {
        loop {
            match self.socket.recv(&mut self.buf) {
                Ok(n) => {
                    match RdtRecord::decode(&self.buf[..n]) {
                        Some(r) => self.accept(r),
                        None => self.counts.malformed += 1,
                    }
                    self.last_record_s = now_s;
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break,
                // A refused port (ICMP) on a connected socket: the device is not there.
                Err(_) => break,
            }
        }
        if self.fault.is_none() && now_s - self.last_record_s > self.config.silent_after_s {
            self.fault = Some(NetFtFault::Silent(now_s - self.last_record_s));
        }
        if let Some(f) = self.fault {
            return Err(f);
        }
        Ok(self.latest.map(|r| self.biased(self.wrench_of(&r))))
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
        match self.latest {
            Some(r) => {
                self.bias = self.wrench_of(&r);
                true
            }
            None => false,
        }
    }
}
