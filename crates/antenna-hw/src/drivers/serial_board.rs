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
//! The board sends a `State` every period; the driver ([`BoardReader`]) keeps the latest,
//! counts every frame, every sequence gap (states missed), every state that repeats the
//! newest's sequence number (not new: it does not make the data fresh), every malformed frame
//! (bad framing, CRC, type or length), and reads at most [`MAX_READS_PER_POLL`] a poll.
//!
//! Commands go out through a [`Transmitter`]: a write the line takes only in part keeps its
//! rest, which goes first at the next command; a command whose rest the line still will not
//! take is dropped for the newer one (whose leading delimiter ends the part the board got, which
//! it drops; a frame that lacked only its closing delimiter is whole by then, and counted sent
//! once that leading delimiter is written). Nothing is reported sent that was not written whole.
//! More than the allowed drops among the last [`DROP_WINDOW`] commands is an error,
//! [`SerialError::CommandsDropped`]. The last command of a run ([`SerialBoard::stop`]: 0 V, disabled) is waited for, a bounded time,
//! until it has left (written, and the port's output queue empty where the driver tells);
//! [`SerialError::StopUnconfirmed`] when it has not. A command that is not finite is refused.

// The port is opened and set raw with Linux's calls and termios constants (B460800 and up,
// TIOCOUTQ): the robot's computer. Elsewhere [`SerialBoard::open`] refuses, with its reason.
#[cfg(target_os = "linux")]
use std::ffi::CString;
#[cfg(target_os = "linux")]
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};

use super::framing::{FrameDecoder, MAX_FRAME};
use antenna_core::hardware::LimitSwitches;

pub const COMMAND: u8 = 0x01;
pub const STATE: u8 = 0x81;
pub const COMMAND_LEN: usize = 7;
pub const STATE_LEN: usize = 12;

/// Reads of the port one poll makes at most, of 256 bytes each: 4 KB, over 40 times what the
/// line carries in a 1 ms tick at 921,600 baud, so a babbling port cannot stretch a tick.
pub const MAX_READS_PER_POLL: usize = 16;
/// The commands over which drops are counted.
pub const DROP_WINDOW: u32 = 64;
/// The drops among the last [`DROP_WINDOW`] commands allowed by default; one more is an error.
pub const DEFAULT_ALLOWED_DROPS: u32 = 2;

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
    #[error(
        "the board is not taking commands: {dropped} of the last {window} dropped (allowed: {allowed})"
    )]
    CommandsDropped {
        dropped: u32,
        window: u32,
        allowed: u32,
    },
    #[error(
        "the command that stops the motors did not leave within {waited_s:.3} s ({unsent} bytes unsent)"
    )]
    StopUnconfirmed { waited_s: f64, unsent: u32 },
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct SerialCounts {
    pub states: u64,
    /// States the sequence numbers show were never received.
    pub missed: u64,
    /// States with the newest's sequence number again: not new, not used.
    pub repeated: u64,
    /// Frames dropped: framing or CRC errors, or a frame that is not a state.
    pub malformed: u64,
    /// Commands written whole.
    pub commands_sent: u64,
    /// Of those, commands the line took in part at first and whole a tick later.
    pub commands_late: u64,
    /// Commands that never left whole: the line would not take them (its buffer full).
    pub commands_dropped: u64,
    /// The most drops seen among [`DROP_WINDOW`] commands.
    pub max_dropped_in_window: u64,
}

/// The host's side of the board's states, without the port: bytes in, states out.
/// Allocation free; no input panics it.
#[derive(Debug, Clone, Default)]
pub struct BoardReader {
    decoder: FrameDecoder,
    latest: Option<BoardState>,
    states: u64,
    missed: u64,
    repeated: u64,
    malformed: u64,
}

impl BoardReader {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn latest(&self) -> Option<BoardState> {
        self.latest
    }
    pub fn decoder(&self) -> &FrameDecoder {
        &self.decoder
    }
    /// The read side's counters (the command fields zero).
    pub fn counts(&self) -> SerialCounts {
        SerialCounts {
            states: self.states,
            missed: self.missed,
            repeated: self.repeated,
            malformed: self.malformed,
            ..Default::default()
        }
    }

    /// Take bytes as they came; the number of new states among them.
    pub fn push(&mut self, bytes: &[u8]) -> usize {
        let mut new = 0;
        for &byte in bytes {
            let Some(frame) = self.decoder.push(byte) else {
                continue;
            };
            let Some(state) = frame.ok().and_then(BoardState::decode) else {
                self.malformed += 1;
                continue;
            };
            if let Some(prev) = self.latest {
                let gap = state.seq.wrapping_sub(prev.seq);
                if gap == 0 {
                    self.repeated += 1;
                    continue;
                }
                self.missed += (gap - 1) as u64;
            }
            self.latest = Some(state);
            self.states += 1;
            new += 1;
        }
        new
    }
}

/// What the line did with a command at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sent {
    /// Written whole.
    Whole,
    /// Written in part (or not at all): the rest goes first at the next command, or the
    /// command is dropped for it.
    Partly,
}

/// Frames on their way to the board, without the port: the unwritten rest of one frame at most,
/// and a record of the last [`DROP_WINDOW`] commands' fates. The port is a `write` function
/// (bytes written, or an OS error; would-block and interrupted are nothing written).
/// Allocation free.
#[derive(Debug, Clone)]
pub struct Transmitter {
    frame: [u8; MAX_FRAME],
    start: usize,
    end: usize,
    /// The frame before the pending one went out but for its closing delimiter: the pending
    /// frame's leading one closes it, so it is sent when that is written.
    unclosed: bool,
    /// Bit k: the k-th command before the newest settled was dropped.
    history: u64,
    allowed: u32,
    sent: u64,
    late: u64,
    dropped: u64,
    max_in_window: u64,
}

impl Transmitter {
    /// `allowed` drops among the last [`DROP_WINDOW`] commands (below 64).
    pub fn new(allowed: u32) -> Self {
        Self {
            frame: [0; MAX_FRAME],
            start: 0,
            end: 0,
            unclosed: false,
            history: 0,
            allowed: allowed.min(DROP_WINDOW - 1),
            sent: 0,
            late: 0,
            dropped: 0,
            max_in_window: 0,
        }
    }
    /// Bytes of the pending frame not written yet.
    pub fn pending(&self) -> usize {
        self.end - self.start
    }
    /// A frame waits for the pending one's leading delimiter to close it.
    pub fn unclosed(&self) -> bool {
        self.unclosed
    }
    /// Drops among the last [`DROP_WINDOW`] commands settled.
    pub fn dropped_in_window(&self) -> u32 {
        self.history.count_ones()
    }
    /// The command side's counters (the state fields zero).
    pub fn counts(&self) -> SerialCounts {
        SerialCounts {
            commands_sent: self.sent,
            commands_late: self.late,
            commands_dropped: self.dropped,
            max_dropped_in_window: self.max_in_window,
            ..Default::default()
        }
    }

    fn settle(&mut self, dropped: bool) {
        self.history = self.history << 1 | dropped as u64;
        if dropped {
            self.dropped += 1;
        } else {
            self.sent += 1;
        }
        self.max_in_window = self.max_in_window.max(self.dropped_in_window() as u64);
    }

    /// Write what the line takes of the pending frame; true when none is left.
    fn flush(
        &mut self,
        write: &mut impl FnMut(&[u8]) -> std::io::Result<usize>,
    ) -> Result<bool, SerialError> {
        while self.start < self.end {
            match write(&self.frame[self.start..self.end]) {
                Ok(0) => break,
                Ok(n) => {
                    self.start += n.min(self.end - self.start);
                    if std::mem::take(&mut self.unclosed) {
                        self.late += 1;
                        self.settle(false);
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::Interrupted
                    ) =>
                {
                    break;
                }
                Err(e) => return Err(SerialError::io("write", &e)),
            }
        }
        Ok(self.start == self.end)
    }

    /// Make `frame` the pending one; the one it replaces, unfinished, is dropped, unless all
    /// it lacks is its closing delimiter, which this frame's leading one stands for.
    fn load(&mut self, frame: &[u8]) {
        if self.pending() == 1 && self.start > 0 && self.frame[self.start] == 0 {
            self.unclosed = true;
        } else if self.pending() > 0 {
            self.settle(true);
        }
        let n = frame.len().min(MAX_FRAME);
        self.frame[..n].copy_from_slice(&frame[..n]);
        self.start = 0;
        self.end = n;
    }

    /// Send `frame` (one whole frame, delimiters included): the rest of the last one first,
    /// then as much of this one as the line takes. An error when the drops among the last
    /// [`DROP_WINDOW`] commands exceed the allowed.
    pub fn send(
        &mut self,
        frame: &[u8],
        mut write: impl FnMut(&[u8]) -> std::io::Result<usize>,
    ) -> Result<Sent, SerialError> {
        if self.pending() > 0 && self.flush(&mut write)? {
            self.late += 1;
            self.settle(false);
        }
        self.load(frame);
        let sent = if self.flush(&mut write)? {
            self.settle(false);
            Sent::Whole
        } else {
            Sent::Partly
        };
        let dropped = self.dropped_in_window();
        if dropped > self.allowed {
            return Err(SerialError::CommandsDropped {
                dropped,
                window: DROP_WINDOW,
                allowed: self.allowed,
            });
        }
        Ok(sent)
    }

    /// Replace whatever is pending with `frame`, and write what the line takes of it: true
    /// when it was written whole. For the last command, which waits (see [`SerialBoard::stop`]).
    pub fn replace(
        &mut self,
        frame: &[u8],
        mut write: impl FnMut(&[u8]) -> std::io::Result<usize>,
    ) -> Result<bool, SerialError> {
        self.load(frame);
        self.resume(&mut write)
    }

    /// Write more of the pending frame: true when it is written whole (and counted sent).
    pub fn resume(
        &mut self,
        mut write: impl FnMut(&[u8]) -> std::io::Result<usize>,
    ) -> Result<bool, SerialError> {
        if self.pending() == 0 {
            return Ok(true);
        }
        let done = self.flush(&mut write)?;
        if done {
            self.settle(false);
        }
        Ok(done)
    }
}

#[cfg(target_os = "linux")]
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

#[cfg(target_os = "linux")]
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

#[cfg(target_os = "linux")]
/// The board's driver (see the module's docs).
#[derive(Debug)]
pub struct SerialBoard {
    fd: OwnedFd,
    reader: BoardReader,
    tx: Transmitter,
    seq: u8,
    watchdog: bool,
    buf: [u8; 256],
}

#[cfg(target_os = "linux")]
/// `write(2)` on `fd`, as the transmitter takes it.
fn write_fd(fd: i32, bytes: &[u8]) -> std::io::Result<usize> {
    // SAFETY: bytes is a valid, initialised buffer of its length; fd is an open descriptor.
    let n = unsafe { libc::write(fd, bytes.as_ptr().cast(), bytes.len()) };
    if n < 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(n as usize)
}

#[cfg(target_os = "linux")]
/// Bytes the port's driver holds that have not left (TIOCOUTQ); 0 when it does not tell.
fn output_queue(fd: i32) -> usize {
    let mut queued: libc::c_int = 0;
    // SAFETY: TIOCOUTQ writes one c_int into `queued`; fd is an open descriptor.
    let r = unsafe { libc::ioctl(fd, libc::TIOCOUTQ, &mut queued) };
    if r == 0 { queued.max(0) as usize } else { 0 }
}

#[cfg(target_os = "linux")]
impl SerialBoard {
    /// Open the board's port (a tty) raw at `baud`, allowing [`DEFAULT_ALLOWED_DROPS`].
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
            reader: BoardReader::new(),
            tx: Transmitter::new(DEFAULT_ALLOWED_DROPS),
            seq: 0,
            watchdog: false,
            buf: [0; 256],
        })
    }

    /// Allow `allowed` dropped commands among the last [`DROP_WINDOW`] (at most 63).
    pub fn set_allowed_drops(&mut self, allowed: u32) {
        self.tx.allowed = allowed.min(DROP_WINDOW - 1);
    }

    pub fn counts(&self) -> SerialCounts {
        SerialCounts {
            commands_sent: self.tx.sent,
            commands_late: self.tx.late,
            commands_dropped: self.tx.dropped,
            max_dropped_in_window: self.tx.max_in_window,
            ..self.reader.counts()
        }
    }
    pub fn latest(&self) -> Option<BoardState> {
        self.reader.latest()
    }

    /// Read the bytes waiting, at most [`MAX_READS_PER_POLL`] reads; the number of new states.
    /// Allocation free.
    pub fn poll(&mut self) -> Result<usize, SerialError> {
        let mut new = 0;
        for _ in 0..MAX_READS_PER_POLL {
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
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::Interrupted
                ) {
                    break;
                }
                return Err(SerialError::io("read", &e));
            }
            if n == 0 {
                break;
            }
            new += self.reader.push(&self.buf[..n as usize]);
        }
        Ok(new)
    }

    /// The next command's frame: voltages (V) saturated to +-32 V of the i16 millivolts, the
    /// watchdog bit toggled.
    fn frame(&mut self, voltage_v: [f64; 2], enabled: bool) -> ([u8; MAX_FRAME], usize) {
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
        let n = super::framing::encode_frame(&payload, &mut frame).expect("a command fits a frame");
        (frame, n)
    }

    /// Send motor voltages (V), saturated to +-32 V; toggles the watchdog bit. What the line
    /// does not take at once goes first at the next command (see [`Transmitter::send`]); an
    /// error when more commands were dropped than allowed.
    pub fn send(&mut self, voltage_v: [f64; 2], enabled: bool) -> Result<Sent, SerialError> {
        for (index, &value) in voltage_v.iter().enumerate() {
            if !value.is_finite() {
                return Err(SerialError::NonFiniteCommand { index, value });
            }
        }
        let (frame, n) = self.frame(voltage_v, enabled);
        let fd = self.fd.as_raw_fd();
        self.tx.send(&frame[..n], |b| write_fd(fd, b))
    }

    /// The run's last command: 0 V, motors disabled, in place of anything unsent, waited for
    /// up to `timeout_s` until it has left (written whole, and the port's output queue empty
    /// where its driver tells). Allocation free.
    pub fn stop(&mut self, timeout_s: f64) -> Result<(), SerialError> {
        let start = std::time::Instant::now();
        let (frame, n) = self.frame([0.0; 2], false);
        let fd = self.fd.as_raw_fd();
        let mut done = self.tx.replace(&frame[..n], |b| write_fd(fd, b))?;
        loop {
            let waited_s = start.elapsed().as_secs_f64();
            let unsent = if done {
                output_queue(fd)
            } else {
                self.tx.pending()
            };
            if unsent == 0 {
                return Ok(());
            }
            if waited_s >= timeout_s {
                return Err(SerialError::StopUnconfirmed {
                    waited_s,
                    unsent: unsent as u32,
                });
            }
            let left_ms = ((timeout_s - waited_s) * 1e3).ceil().clamp(1.0, 1000.0) as i32;
            if done {
                // The driver tells no event for an emptied queue: look again shortly.
                std::thread::sleep(std::time::Duration::from_millis(1));
                continue;
            }
            let mut p = libc::pollfd {
                fd,
                events: libc::POLLOUT,
                revents: 0,
            };
            // SAFETY: p is one valid pollfd; the wait is bounded by left_ms.
            unsafe { libc::poll(&mut p, 1, left_ms) };
            let before = self.tx.pending();
            done = self.tx.resume(|b| write_fd(fd, b))?;
            if !done && self.tx.pending() == before {
                // Writable by poll's account yet nothing taken: do not spin on it.
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
    }

    /// Frame counters of the decoder (framing and CRC errors by kind).
    pub fn frame_counts(&self) -> super::framing::FrameCounts {
        self.reader.decoder().counts()
    }
}

/// Off Linux the driver only refuses to open (see the imports' note); it cannot be built, so
/// its other methods cannot be reached.
#[cfg(not(target_os = "linux"))]
#[derive(Debug)]
pub struct SerialBoard {
    never: std::convert::Infallible,
}

#[cfg(not(target_os = "linux"))]
impl SerialBoard {
    pub fn open(path: &str, _baud: u32) -> Result<Self, SerialError> {
        Err(SerialError::Open {
            path: path.to_string(),
            reason: "the serial board's driver needs Linux's termios".into(),
        })
    }
    pub fn set_allowed_drops(&mut self, _allowed: u32) {
        match self.never {}
    }
    pub fn counts(&self) -> SerialCounts {
        match self.never {}
    }
    pub fn latest(&self) -> Option<BoardState> {
        match self.never {}
    }
    pub fn poll(&mut self) -> Result<usize, SerialError> {
        match self.never {}
    }
    pub fn send(&mut self, _voltage_v: [f64; 2], _enabled: bool) -> Result<Sent, SerialError> {
        match self.never {}
    }
    pub fn stop(&mut self, _timeout_s: f64) -> Result<(), SerialError> {
        match self.never {}
    }
    pub fn frame_counts(&self) -> super::framing::FrameCounts {
        match self.never {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drivers::framing::encode_frame;
    use std::io::{Error, ErrorKind};

    fn command(seq: u8) -> ([u8; MAX_FRAME], usize) {
        let payload = BoardCommand {
            seq,
            voltage_mv: [seq as i16, -1],
            enabled: true,
            watchdog: seq.is_multiple_of(2),
        }
        .encode();
        let mut frame = [0u8; MAX_FRAME];
        let n = encode_frame(&payload, &mut frame).unwrap();
        (frame, n)
    }

    /// The commands a board decodes from what went on the wire.
    fn decoded(wire: &[u8]) -> Vec<u8> {
        let mut d = FrameDecoder::new();
        wire.iter()
            .filter_map(|&b| {
                d.push(b)
                    .and_then(|r| r.ok().and_then(BoardCommand::decode))
            })
            .map(|c| c.seq)
            .collect()
    }

    #[test]
    fn a_frame_the_line_takes_in_part_is_finished_first_at_the_next_command() {
        let mut tx = Transmitter::new(2);
        let mut wire = Vec::new();
        let (f, n) = command(1);
        let mut calls = 0;
        let took = tx.send(&f[..n], |b| {
            calls += 1;
            if calls > 1 {
                return Err(Error::from(ErrorKind::WouldBlock));
            }
            wire.extend_from_slice(&b[..4]);
            Ok(4)
        });
        assert_eq!(took, Ok(Sent::Partly));
        assert_eq!(
            tx.counts().commands_sent,
            0,
            "not sent before its last byte"
        );
        let (f, n) = command(2);
        assert_eq!(
            tx.send(&f[..n], |b| {
                wire.extend_from_slice(b);
                Ok(b.len())
            }),
            Ok(Sent::Whole)
        );
        assert_eq!(decoded(&wire), [1, 2]);
        let c = tx.counts();
        assert_eq!(
            (c.commands_sent, c.commands_late, c.commands_dropped),
            (2, 1, 0)
        );
    }

    #[test]
    fn a_line_that_takes_nothing_drops_commands_and_fails_past_the_allowed() {
        let mut tx = Transmitter::new(2);
        let blocked = |_: &[u8]| Err(Error::from(ErrorKind::WouldBlock));
        let mut results = Vec::new();
        for seq in 1..=5 {
            let (f, n) = command(seq);
            results.push(tx.send(&f[..n], blocked));
        }
        assert_eq!(results[0], Ok(Sent::Partly));
        assert_eq!(results[2], Ok(Sent::Partly), "two dropped: allowed");
        assert_eq!(
            results[3],
            Err(SerialError::CommandsDropped {
                dropped: 3,
                window: DROP_WINDOW,
                allowed: 2
            })
        );
        let c = tx.counts();
        assert_eq!((c.commands_sent, c.commands_dropped), (0, 4));
        assert_eq!(tx.pending(), n_of(5));
        // A line that takes every other command a tick late drops none: each goes whole.
        let mut tx = Transmitter::new(0);
        let mut wire = Vec::new();
        for seq in 0..64u8 {
            let (f, n) = command(seq);
            let r = if seq % 2 == 0 {
                tx.send(&f[..n], blocked)
            } else {
                tx.send(&f[..n], |b| {
                    wire.extend_from_slice(b);
                    Ok(b.len())
                })
            };
            assert!(r.is_ok(), "{seq}: {r:?}");
        }
        assert_eq!(decoded(&wire), (0..64).collect::<Vec<u8>>());
        let c = tx.counts();
        assert_eq!(
            (c.commands_sent, c.commands_late, c.commands_dropped),
            (64, 32, 0)
        );
    }

    fn n_of(seq: u8) -> usize {
        command(seq).1
    }

    #[test]
    fn a_frame_short_of_its_closing_delimiter_is_sent_when_the_next_ones_leading_one_goes() {
        let mut tx = Transmitter::new(2);
        let mut wire = Vec::new();
        let (f, n) = command(1);
        let mut took = false;
        let r = tx.send(&f[..n], |b| {
            if std::mem::replace(&mut took, true) {
                return Err(Error::from(ErrorKind::WouldBlock));
            }
            wire.extend_from_slice(&b[..b.len() - 1]);
            Ok(b.len() - 1)
        });
        assert_eq!(r, Ok(Sent::Partly));
        // The line takes nothing of the rest: the next frame replaces it, but its leading
        // delimiter closes the first, which is not dropped, and sent once that is written.
        let (f, n) = command(2);
        let blocked = |_: &[u8]| Err(Error::from(ErrorKind::WouldBlock));
        assert_eq!(tx.send(&f[..n], blocked), Ok(Sent::Partly));
        assert!(tx.unclosed());
        assert_eq!(
            (tx.counts().commands_sent, tx.counts().commands_dropped),
            (0, 0)
        );
        let (f, n) = command(3);
        let r = tx.send(&f[..n], |b| {
            wire.extend_from_slice(b);
            Ok(b.len())
        });
        assert_eq!(r, Ok(Sent::Whole));
        assert_eq!(decoded(&wire), [1, 2, 3]);
        let c = tx.counts();
        assert_eq!(
            (c.commands_sent, c.commands_late, c.commands_dropped),
            (3, 2, 0)
        );
    }

    #[test]
    fn an_os_error_of_the_line_is_an_io_error() {
        let mut tx = Transmitter::new(2);
        let (f, n) = command(1);
        let r = tx.send(&f[..n], |_| Err(Error::from_raw_os_error(libc::EIO)));
        assert!(
            matches!(r, Err(SerialError::Io { operation: "write", errno, .. }) if errno == libc::EIO),
            "{r:?}"
        );
    }

    #[test]
    fn a_repeated_state_is_not_new() {
        let mut r = BoardReader::new();
        let mut frame = [0u8; MAX_FRAME];
        let s = BoardState {
            seq: 7,
            ..Default::default()
        };
        let n = encode_frame(&s.encode(), &mut frame).unwrap();
        assert_eq!(r.push(&frame[..n]), 1);
        for _ in 0..10 {
            assert_eq!(r.push(&frame[..n]), 0);
        }
        let c = r.counts();
        assert_eq!((c.states, c.repeated, c.missed), (1, 10, 0));
    }
}
