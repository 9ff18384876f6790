//! Fakes of the robot's devices for the tests: a board on a pseudo-terminal sending a state
//! every millisecond and decoding the commands it reads, a Net F/T on loopback streaming
//! records; from a switch on, each turns as the test says.
#![allow(dead_code)]

use std::net::UdpSocket;
use std::os::fd::AsRawFd;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::Duration;

use antenna_core::config::{Config, HardwareBackend};
use antenna_hw::drivers::framing::{FrameDecoder, MAX_FRAME, encode_frame};
use antenna_hw::drivers::netft::RdtRecord;
use antenna_hw::drivers::serial_board::{BoardCommand, BoardState};

use crate::pty::pty;

/// What the fake Net F/T sends from the switch on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sensor {
    /// Good records throughout.
    Good,
    /// Random bytes of random lengths, 36 included.
    Garbage,
    /// Datagrams shorter than a record.
    Short,
    /// The last good record again and again.
    Duplicates,
    /// The sequence restarts at 1, with a torque beyond the sensor's range.
    RestartOverRange,
    /// Valid records as fast as it can send them.
    Flood,
}

pub struct Rig {
    pub config: Config,
    /// Set it to turn the fakes.
    pub switch: Arc<AtomicBool>,
    /// Set it to end them (after the run).
    pub done: Arc<AtomicBool>,
    /// Set by the fake that turns, once it has: a starved fake thread sees the switch late, so
    /// a test times the fault from here, not from the switch.
    pub turned: Arc<AtomicBool>,
    /// Every command the board decoded, in order.
    pub board: thread::JoinHandle<Vec<BoardCommand>>,
    /// The good records the sensor sent.
    pub sensor: thread::JoinHandle<u64>,
}

/// The fakes, running; `board_stops_reading`: from the switch on the board reads nothing and
/// its line fills.
pub fn rig(sensor_mode: Sensor, board_stops_reading: bool, stale_after_s: f64) -> Rig {
    let (master, port) = pty();
    let ft = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut config = Config::default();
    config.hardware.backend = HardwareBackend::SerialNetft;
    config.hardware.serial_port = port.clone();
    config.hardware.netft_address = ft.local_addr().unwrap().to_string();
    config.hardware.stale_after_s = stale_after_s;
    config.validate().unwrap();
    let switch = Arc::new(AtomicBool::new(false));
    let done = Arc::new(AtomicBool::new(false));
    let turned = Arc::new(AtomicBool::new(false));

    let (sw, end, board_turned) = (switch.clone(), done.clone(), turned.clone());
    // The fake board: a state every millisecond; it decodes every command it reads.
    let board = thread::spawn(move || {
        let fd = master.as_raw_fd();
        let (mut decoder, mut commands) = (FrameDecoder::new(), Vec::new());
        let (mut buf, mut frame) = ([0u8; 4096], [0u8; MAX_FRAME]);
        let mut seq = 0u8;
        let mut filler = None;
        let mut read = |commands: &mut Vec<BoardCommand>| {
            // SAFETY: buf is a valid buffer; fd is open.
            let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
            for &b in &buf[..n.max(0) as usize] {
                if let Some(Ok(p)) = decoder.push(b)
                    && let Some(c) = BoardCommand::decode(p)
                {
                    commands.push(c);
                }
            }
            n > 0
        };
        while !end.load(Ordering::Relaxed) {
            let s = BoardState {
                seq,
                encoder_counts: [0, 0],
                motors_enabled: true,
                ..Default::default()
            };
            seq = seq.wrapping_add(1);
            let n = encode_frame(&s.encode(), &mut frame).unwrap();
            // SAFETY: frame[..n] is valid; fd is open.
            unsafe { libc::write(fd, frame.as_ptr().cast(), n) };
            if board_stops_reading && sw.load(Ordering::Relaxed) {
                board_turned.store(true, Ordering::Relaxed);
                // Full, and kept full: the board reads nothing.
                let fd = filler.get_or_insert_with(|| fill(&port));
                top_up(fd.as_raw_fd());
            } else {
                read(&mut commands);
            }
            thread::sleep(Duration::from_millis(1));
        }
        // After the run: whatever reached the board, the stop included if it left.
        thread::sleep(Duration::from_millis(20));
        while read(&mut commands) {}
        commands
    });

    let (sw, end, sensor_turned) = (switch.clone(), done.clone(), turned.clone());
    // The fake Net F/T: a record every millisecond once asked, then what the mode says.
    let sensor = thread::spawn(move || {
        let mut buf = [0u8; 64];
        let (_, peer) = ft.recv_from(&mut buf).unwrap();
        let record = |seq: u32, torque: i32| {
            RdtRecord {
                rdt_sequence: seq,
                ft_sequence: seq,
                status: 0,
                counts: [0, 0, -45_000, 0, torque, 0],
            }
            .encode()
        };
        let (mut seq, mut good) = (0u32, 0u64);
        let mut rng: u32 = 0x2545_F491;
        let mut rand = move || {
            rng ^= rng << 13;
            rng ^= rng >> 17;
            rng ^= rng << 5;
            rng
        };
        let mut restarted = 0;
        while !end.load(Ordering::Relaxed) {
            let mode = if sw.load(Ordering::Relaxed) {
                if sensor_mode != Sensor::Good {
                    sensor_turned.store(true, Ordering::Relaxed);
                }
                sensor_mode
            } else {
                Sensor::Good
            };
            match mode {
                Sensor::Good => {
                    seq += 1;
                    good += 1;
                    let _ = ft.send_to(&record(seq, 22_000), peer);
                }
                Sensor::Garbage => {
                    for _ in 0..3 {
                        let len = [36, rand() as usize % 600][rand() as usize % 2];
                        let bytes: Vec<u8> = (0..len).map(|_| rand() as u8).collect();
                        let _ = ft.send_to(&bytes, peer);
                    }
                }
                Sensor::Short => {
                    let _ = ft.send_to(&record(seq + 1, 0)[..rand() as usize % 36], peer);
                }
                Sensor::Duplicates => {
                    for _ in 0..3 {
                        let _ = ft.send_to(&record(seq, 22_000), peer);
                    }
                }
                Sensor::RestartOverRange => {
                    restarted += 1;
                    good += 1;
                    let _ = ft.send_to(&record(restarted, 5_000_000), peer);
                }
                Sensor::Flood => {
                    // Never a pause long enough for a tick to empty the queue.
                    for _ in 0..64 {
                        seq += 1;
                        good += 1;
                        let _ = ft.send_to(&record(seq, 22_000), peer);
                    }
                    thread::yield_now();
                    continue;
                }
            }
            thread::sleep(Duration::from_millis(1));
        }
        good
    });
    // Let the fakes start before the backend opens.
    thread::sleep(Duration::from_millis(20));
    Rig {
        config,
        switch,
        done,
        turned,
        board,
        sensor,
    }
}

/// Fill the pty's buffer toward the board, as a board that stopped reading leaves it: zeros
/// (which a decoder skips) through the slave's path, opened beside the driver's descriptor.
/// The kernel moves what was written on toward the reader's own buffer a little later, so the
/// fill goes on until two passes, a few milliseconds apart, find no room.
pub fn fill(path: &str) -> std::os::fd::OwnedFd {
    use std::os::fd::FromRawFd;
    let c = std::ffi::CString::new(path).unwrap();
    // SAFETY: a valid NUL-terminated path; the descriptor is owned below.
    let fd = unsafe {
        libc::open(
            c.as_ptr(),
            libc::O_WRONLY | libc::O_NOCTTY | libc::O_NONBLOCK,
        )
    };
    assert!(fd >= 0, "{}", std::io::Error::last_os_error());
    // SAFETY: just opened, owned here alone.
    let fd = unsafe { std::os::fd::OwnedFd::from_raw_fd(fd) };
    let mut full_passes = 0;
    for _ in 0..1000 {
        if top_up(fd.as_raw_fd()) == 0 {
            full_passes += 1;
            if full_passes == 2 {
                return fd;
            }
        } else {
            full_passes = 0;
        }
        thread::sleep(Duration::from_millis(5));
    }
    panic!("the pty never stayed full");
}

/// Write zeros to `fd` until it takes no more; the bytes written.
pub fn top_up(fd: i32) -> usize {
    let zeros = [0u8; 512];
    let mut total = 0;
    for chunk in [512, 1] {
        loop {
            // SAFETY: zeros is a valid buffer of at least `chunk` bytes.
            let n = unsafe { libc::write(fd, zeros.as_ptr().cast(), chunk) };
            if n <= 0 {
                break;
            }
            total += n as usize;
        }
    }
    total
}
