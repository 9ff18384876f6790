//! The motor and encoder board on a serial line: encoder counts and limit switches in, motor
//! voltages out, in [`framing`](super::framing)'s COBS frames with a CRC-16.
//!
//! # Protocol (all integers big-endian)
//! - Host to board, `Command` (type 0x01, 7 bytes): `type u8, seq u8, voltage_mv [i16; 2],
//!   flags u8` with flags bit 0 = motors enabled and bit 1 = the watchdog bit, which the host
//!   toggles in every command. The firmware cuts the motors (and reports it) when the bit has
//!   not toggled for its watchdog time (a few periods), so a hung or dead host stops the motors.
//! - Board to host, `State` (type 0x81, 12 bytes): `type u8, seq u8, encoder_counts [i32; 2],
//!   limits u8, status u8` with limits bits 0-3 = azimuth min, azimuth max, attitude min,
//!   attitude max, and status bit 0 = watchdog tripped, bit 1 = motors enabled.
//!
//! The board sends a `State` every period; the driver keeps the latest, counts every frame,
//! every sequence gap (states missed), every malformed frame (bad framing, CRC, type or length),
//! and refuses a command that is not finite.

use std::ffi::CString;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};

use super::framing::{FrameDecoder, MAX_FRAME, encode_frame};
use antenna_core::hardware::LimitSwitches;

pub const COMMAND: u8 = 0x01;
pub const STATE: u8 = 0x81;
pub const COMMAND_LEN: usize = 7;
pub const STATE_LEN: usize = 12;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SerialError {
    #[error("serial port {path}: {reason}")]
    Open { path: String, reason: String },
    #[error("serial {operation}: {kind} (os error {errno})")]
    Io {
        operation: &'static str,
        kind: std::io::ErrorKind,
        errno: i32,
    },
    #[error("motor command {index} is not finite ({value})")]
    NonFiniteCommand { index: usize, value: f64 },
}

impl SerialError {
    fn io(operation: &'static str, e: &std::io::Error) -> Self {
        SerialError::Io {
            operation,
            kind: e.kind(),
            errno: e.raw_os_error().unwrap_or(0),
        }
    }
}

/// What the board last reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BoardState {
    pub seq: u8,
    pub encoder_counts: [i32; 2],
    pub limits: LimitSwitches,
    pub watchdog_tripped: bool,
    pub motors_enabled: bool,
}

/// A host command, as the board decodes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BoardCommand {
    pub seq: u8,
    pub voltage_mv: [i16; 2],
    pub enabled: bool,
    pub watchdog: bool,
}

impl BoardState {
    pub fn encode(&self) -> [u8; STATE_LEN] {
        let mut p = [0u8; STATE_LEN];
        p[0] = STATE;
        p[1] = self.seq;
        p[2..6].copy_from_slice(&self.encoder_counts[0].to_be_bytes());
        p[6..10].copy_from_slice(&self.encoder_counts[1].to_be_bytes());
        let l = self.limits.as_array();
        p[10] = l.iter().enumerate().map(|(i, &b)| (b as u8) << i).sum();
        p[11] = self.watchdog_tripped as u8 | (self.motors_enabled as u8) << 1;
        p
    }
    pub fn decode(p: &[u8]) -> Option<Self> {
        if p.len() != STATE_LEN || p[0] != STATE {
            return None;
        }
        let i32_at = |k: usize| i32::from_be_bytes([p[k], p[k + 1], p[k + 2], p[k + 3]]);
        let bit = |b: u8, i: u8| b >> i & 1 == 1;
        Some(Self {
            seq: p[1],
            encoder_counts: [i32_at(2), i32_at(6)],
            limits: LimitSwitches {
                azimuth_min: bit(p[10], 0),
                azimuth_max: bit(p[10], 1),
                attitude_min: bit(p[10], 2),
                attitude_max: bit(p[10], 3),
            },
            watchdog_tripped: bit(p[11], 0),
            motors_enabled: bit(p[11], 1),
        })
    }
}

impl BoardCommand {
    pub fn encode(&self) -> [u8; COMMAND_LEN] {
        let mut p = [0u8; COMMAND_LEN];
        p[0] = COMMAND;
        p[1] = self.seq;
        p[2..4].copy_from_slice(&self.voltage_mv[0].to_be_bytes());
        p[4..6].copy_from_slice(&self.voltage_mv[1].to_be_bytes());
        p[6] = self.enabled as u8 | (self.watchdog as u8) << 1;
        p
    }
    pub fn decode(p: &[u8]) -> Option<Self> {
        if p.len() != COMMAND_LEN || p[0] != COMMAND {
            return None;
        }
        Some(Self {
            seq: p[1],
            voltage_mv: [
                i16::from_be_bytes([p[2], p[3]]),
                i16::from_be_bytes([p[4], p[5]]),
            ],
            enabled: p[6] & 1 == 1,
            watchdog: p[6] >> 1 & 1 == 1,
        })
    }
}

/// Counters of the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SerialCounts {
    pub states: u64,
    /// States the sequence numbers show were never received.
    pub missed: u64,
    /// Frames dropped: framing or CRC errors, or a frame that is not a state.
    pub malformed: u64,
    pub commands_sent: u64,
    /// Commands the line could not take at once (the port's buffer full).
    pub commands_dropped: u64,
}

/// Set a file descriptor to raw 8N1 at `baud` (a termios constant's rate), non-blocking.
fn make_raw(fd: i32, baud: libc::speed_t) -> Result<(), String> {
    // SAFETY: termios is plain data; tcgetattr fills it, and fd is a valid open descriptor.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        if libc::tcgetattr(fd, &mut t) != 0 {
            return Err(std::io::Error::last_os_error().to_string());
        }
        libc::cfmakeraw(&mut t);
        t.c_cflag |= libc::CLOCAL | libc::CREAD;
        t.c_cc[libc::VMIN] = 0;
        t.c_cc[libc::VTIME] = 0;
        if libc::cfsetispeed(&mut t, baud) != 0 || libc::cfsetospeed(&mut t, baud) != 0 {
            return Err(std::io::Error::last_os_error().to_string());
        }
        if libc::tcsetattr(fd, libc::TCSANOW, &t) != 0 {
            return Err(std::io::Error::last_os_error().to_string());
        }
    }
    Ok(())
}

/// The termios constant of a baud rate.
pub fn baud_constant(baud: u32) -> Option<libc::speed_t> {
    Some(match baud {
        9600 => libc::B9600,
        57600 => libc::B57600,
        115_200 => libc::B115200,
        230_400 => libc::B230400,
        460_800 => libc::B460800,
        921_600 => libc::B921600,
        1_000_000 => libc::B1000000,
        2_000_000 => libc::B2000000,
        _ => return None,
    })
}

/// The board's driver (see the module's docs).
#[derive(Debug)]
pub struct SerialBoard {
    fd: OwnedFd,
    decoder: FrameDecoder,
    latest: Option<BoardState>,
    counts: SerialCounts,
    seq: u8,
    watchdog: bool,
    buf: [u8; 256],
}

impl SerialBoard {
    /// Open the board's port (a tty) raw at `baud`.
    pub fn open(path: &str, baud: u32) -> Result<Self, SerialError> {
        let err = |reason: String| SerialError::Open {
            path: path.to_string(),
            reason,
        };
        let speed =
            baud_constant(baud).ok_or_else(|| err(format!("unsupported baud rate {baud}")))?;
        let c = CString::new(path).map_err(|_| err("the path holds a NUL byte".into()))?;
        // SAFETY: c is a valid NUL-terminated path; the descriptor is owned below.
        let fd = unsafe {
            libc::open(
                c.as_ptr(),
                libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC,
            )
        };
        if fd < 0 {
            return Err(err(std::io::Error::last_os_error().to_string()));
        }
        // SAFETY: fd was just opened and nothing else owns it.
        let fd = unsafe { OwnedFd::from_raw_fd(fd) };
        make_raw(fd.as_raw_fd(), speed).map_err(err)?;
        Ok(Self {
            fd,
            decoder: FrameDecoder::new(),
            latest: None,
            counts: SerialCounts::default(),
            seq: 0,
            watchdog: false,
            buf: [0; 256],
        })
    }

    pub fn counts(&self) -> SerialCounts {
        self.counts
    }
    pub fn latest(&self) -> Option<BoardState> {
        self.latest
    }

    /// Read every byte waiting; the number of new states. Allocation free.
    pub fn poll(&mut self) -> Result<usize, SerialError> {
        let mut new = 0;
        loop {
            // SAFETY: buf is a valid writable buffer of its length; fd is open.
            let n = unsafe {
                libc::read(
                    self.fd.as_raw_fd(),
                    self.buf.as_mut_ptr().cast(),
                    self.buf.len(),
                )
            };
            if n < 0 {
                let e = std::io::Error::last_os_error();
                if e.kind() == std::io::ErrorKind::WouldBlock {
                    break;
                }
                return Err(SerialError::io("read", &e));
            }
            if n == 0 {
                break;
            }
            for i in 0..n as usize {
                let byte = self.buf[i];
                let Some(frame) = self.decoder.push(byte) else {
                    continue;
                };
                match frame.ok().and_then(BoardState::decode) {
                    Some(state) => {
                        if let Some(prev) = self.latest {
                            let gap = state.seq.wrapping_sub(prev.seq);
                            self.counts.missed += gap.saturating_sub(1) as u64;
                        }
                        self.latest = Some(state);
                        self.counts.states += 1;
                        new += 1;
                    }
                    None => self.counts.malformed += 1,
                }
            }
        }
        Ok(new)
    }

    /// Send motor voltages (V), saturated to +-32 V of the i16 millivolts; toggles the
    /// watchdog bit.
    pub fn send(&mut self, voltage_v: [f64; 2], enabled: bool) -> Result<(), SerialError> {
        for (index, &value) in voltage_v.iter().enumerate() {
            if !value.is_finite() {
                return Err(SerialError::NonFiniteCommand { index, value });
            }
        }
        self.watchdog = !self.watchdog;
        self.seq = self.seq.wrapping_add(1);
        let mv =
            voltage_v.map(|v| (v * 1e3).round().clamp(i16::MIN as f64, i16::MAX as f64) as i16);
        let payload = BoardCommand {
            seq: self.seq,
            voltage_mv: mv,
            enabled,
            watchdog: self.watchdog,
        }
        .encode();
        let mut frame = [0u8; MAX_FRAME];
        let n = encode_frame(&payload, &mut frame).expect("a command fits a frame");
        // SAFETY: frame[..n] is initialised; fd is open.
        let written = unsafe { libc::write(self.fd.as_raw_fd(), frame.as_ptr().cast(), n) };
        if written < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::WouldBlock {
                self.counts.commands_dropped += 1;
                return Ok(());
            }
            return Err(SerialError::io("write", &e));
        }
        if (written as usize) < n {
            // A partial frame: the board drops it at the next delimiter.
            self.counts.commands_dropped += 1;
        } else {
            self.counts.commands_sent += 1;
        }
        Ok(())
    }

    /// Frame counters of the decoder (framing and CRC errors by kind).
    pub fn frame_counts(&self) -> super::framing::FrameCounts {
        self.decoder.counts()
    }
}
