//! A hostile Net F/T and a board that stops reading, against the robot backend under the
//! runner (a fake board on a pseudo-terminal, a fake Net F/T on loopback, paced at 1 kHz): each
//! ends in its fault within the stale time, with zero volts the last command the board got, or,
//! when the board cannot get it, a report that says the motors were not stopped.
//!
//! The fakes run on wall time, so the bounds here are in ticks and generous: a tick is never
//! shorter than its period, so a fault due after the stale time comes within that many ticks
//! (fewer on a slow machine, never more), plus the ticks the fake takes to see the switch.

mod pty;

use std::net::UdpSocket;
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::Duration;

use antenna_core::config::{Config, HardwareBackend};
use antenna_core::engine::Engine;
use antenna_core::hardware::{Device, HardwareError};
use antenna_hw::drivers::framing::{FrameDecoder, MAX_FRAME, encode_frame};
use antenna_hw::drivers::netft::RdtRecord;
use antenna_hw::drivers::serial_board::{BoardCommand, BoardState};
use antenna_hw::robot::SerialNetFtHardware;
use antenna_hw::runtime::{
    MonotonicClock, RunReport, RunnerConfig, SafetyFault, SafetyMonitor, TimingStats, observe_fn,
    run,
};
use pty::pty;

/// The stale time of these runs: long beside a busy machine's scheduling delays of the fakes.
const STALE_S: f64 = 0.05;
const STALE_TICKS: u64 = 50;
/// The tick at which the fakes turn bad.
const SWITCH: u64 = 200;
/// Ticks a fake may take to see the switch, and the bad data to reach the driver.
const SLACK: u64 = 20;

/// One run at a time: each paces 1 kHz with two fakes, on a machine of two cores.
static SERIAL: Mutex<()> = Mutex::new(());

/// What the fake Net F/T sends from the switch on.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Sensor {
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

struct Rig {
    config: Config,
    switch: Arc<AtomicBool>,
    done: Arc<AtomicBool>,
    board: thread::JoinHandle<Vec<BoardCommand>>,
    sensor: thread::JoinHandle<u64>,
}

/// The fakes, running; `board_stops_reading`: from the switch on the board reads nothing and
/// its line fills.
fn rig(sensor_mode: Sensor, board_stops_reading: bool) -> Rig {
    let (master, port) = pty();
    let ft = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut config = Config::default();
    config.hardware.backend = HardwareBackend::SerialNetft;
    config.hardware.serial_port = port.clone();
    config.hardware.netft_address = ft.local_addr().unwrap().to_string();
    config.hardware.stale_after_s = STALE_S;
    config.validate().unwrap();
    let switch = Arc::new(AtomicBool::new(false));
    let done = Arc::new(AtomicBool::new(false));

    let (sw, end) = (switch.clone(), done.clone());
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

    let (sw, end) = (switch.clone(), done.clone());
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
        board,
        sensor,
    }
}

/// Fill the pty's buffer toward the board, as a board that stopped reading leaves it: zeros
/// (which a decoder skips) through the slave's path, opened beside the driver's descriptor.
/// The kernel moves what was written on toward the reader's own buffer a little later, so the
/// fill goes on until two passes, a few milliseconds apart, find no room.
fn fill(path: &str) -> std::os::fd::OwnedFd {
    use std::os::fd::FromRawFd;
    let c = std::ffi::CString::new(path).unwrap();
    // SAFETY: a valid NUL-terminated path; the descriptor is owned below.
    let fd = unsafe { libc::open(c.as_ptr(), libc::O_WRONLY | libc::O_NOCTTY | libc::O_NONBLOCK) };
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
fn top_up(fd: i32) -> usize {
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

/// What a run on the rig gave.
struct Ran {
    report: RunReport,
    hw: SerialNetFtHardware,
    /// Every command the board decoded, in order.
    commands: Vec<BoardCommand>,
    /// Good records the fake sensor sent (a restart's and a flood's included).
    good_records: u64,
}

fn run_on(rig: Rig) -> Ran {
    let mut hw = SerialNetFtHardware::open(&rig.config).unwrap();
    let mut engine = Engine::holding(&rig.config).unwrap();
    let switch = rig.switch.clone();
    let report = run(
        &mut hw,
        &mut engine,
        &mut MonotonicClock,
        &RunnerConfig {
            period_ns: 1_000_000,
            // A hang detector: every scenario faults long before.
            max_ticks: Some(SWITCH + 2_000),
            max_overruns: 100_000,
        },
        &SafetyMonitor::new(&rig.config),
        &TimingStats::new(),
        &AtomicBool::new(false),
        (),
        observe_fn(|t| {
            if t.info.index == SWITCH {
                switch.store(true, Ordering::Relaxed);
            }
        }),
    );
    rig.done.store(true, Ordering::Relaxed);
    let commands = rig.board.join().unwrap();
    let good_records = rig.sensor.join().unwrap();
    Ran {
        report,
        hw,
        commands,
        good_records,
    }
}

/// The run's fault came after the switch, within the stale time (and the slack).
fn fault_within(ran: &Ran, ticks: u64) -> &HardwareError {
    let tick = ran.report.fault_tick.expect("a fault");
    assert!(
        (SWITCH..=SWITCH + ticks + SLACK).contains(&tick),
        "fault at tick {tick}: {:?}",
        ran.report.fault
    );
    match &ran.report.fault {
        Some(SafetyFault::Hardware(e)) => e,
        f => panic!("not the device's fault: {f:?}"),
    }
}

/// The last command the board got is zero volts, the motors disabled, and the run says so.
fn motors_at_zero(ran: &Ran) {
    let last = ran.commands.last().expect("the board got commands");
    assert_eq!((last.voltage_mv, last.enabled), ([0, 0], false));
    assert!(ran.report.motors_stopped && ran.report.stop_error.is_none());
}

fn stale_force_torque(ran: &Ran) {
    let e = fault_within(ran, STALE_TICKS);
    assert!(
        matches!(
            e,
            HardwareError::Stale {
                device: Device::ForceTorque,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("nothing new"), "{e}");
    let c = ran.hw.netft_counts();
    assert!(
        c.received <= ran.good_records,
        "only good records were data: {c:?}, {} sent",
        ran.good_records
    );
}

#[test]
fn a_net_ft_sending_only_garbage_goes_stale_and_cuts_the_motors() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig(Sensor::Garbage, false));
    stale_force_torque(&ran);
    let c = ran.hw.netft_counts();
    assert!(c.malformed() + c.out_of_sequence > 0, "{c:?}");
    motors_at_zero(&ran);
}

#[test]
fn a_net_ft_sending_only_short_packets_goes_stale_and_cuts_the_motors() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig(Sensor::Short, false));
    stale_force_torque(&ran);
    assert!(ran.hw.netft_counts().short > 0);
    motors_at_zero(&ran);
}

#[test]
fn a_net_ft_sending_only_duplicates_goes_stale_and_cuts_the_motors() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig(Sensor::Duplicates, false));
    stale_force_torque(&ran);
    assert!(ran.hw.netft_counts().duplicated > 0);
    motors_at_zero(&ran);
}

#[test]
fn an_over_range_torque_after_a_sequence_restart_cuts_the_motors_within_a_few_ticks() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig(Sensor::RestartOverRange, false));
    let tick = ran.report.fault_tick.expect("a fault");
    // Three records of the new epoch, each a millisecond apart, then the tick that reads it.
    assert!(
        (SWITCH..=SWITCH + 3 + SLACK).contains(&tick),
        "fault at tick {tick}"
    );
    assert_eq!(ran.report.fault, Some(SafetyFault::WrenchRange));
    let c = ran.hw.netft_counts();
    assert_eq!((c.restarts, c.late), (1, 0), "{c:?}");
    motors_at_zero(&ran);
}

#[test]
fn a_flood_of_valid_records_is_read_a_bounded_amount_a_tick_and_faults() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig(Sensor::Flood, false));
    let e = fault_within(&ran, STALE_TICKS);
    assert!(
        matches!(
            e,
            HardwareError::Flooded {
                device: Device::ForceTorque,
                per_tick: 32,
                ..
            }
        ),
        "{e}"
    );
    let c = ran.hw.netft_counts();
    assert_eq!(c.max_per_poll, 32, "the bound, and no more, a tick: {c:?}");
    assert!(c.polls_at_bound > 0, "{c:?}");
    motors_at_zero(&ran);
}

#[test]
fn a_board_that_stops_reading_faults_and_the_run_does_not_claim_the_motors_stopped() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig(Sensor::Good, true));
    // Three commands dropped, one a tick, past the two allowed.
    let e = fault_within(&ran, 4);
    assert!(
        matches!(
            e,
            HardwareError::CommandsDropped {
                device: Device::MotorBoard,
                dropped: 3,
                window: 64,
                allowed: 2
            }
        ),
        "{e}"
    );
    assert!(!ran.report.motors_stopped);
    assert!(
        matches!(
            ran.report.stop_error,
            Some(HardwareError::StopUnconfirmed {
                device: Device::MotorBoard,
                ..
            })
        ),
        "{:?}",
        ran.report.stop_error
    );
    let c = ran.hw.board_counts();
    assert_eq!(c.commands_dropped, 4, "three, then the last that never left: {c:?}");
    // What the board did get: every command counted sent, and no stop, as the run says.
    assert_eq!(ran.commands.len() as u64, c.commands_sent, "{c:?}");
    assert!(ran.commands.iter().all(|c| c.enabled));
}

#[test]
fn a_good_run_ends_with_the_stop_confirmed_and_every_record_data() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let rig = rig(Sensor::Good, false);
    let ran = {
        let mut hw = SerialNetFtHardware::open(&rig.config).unwrap();
        let mut engine = Engine::holding(&rig.config).unwrap();
        let report = run(
            &mut hw,
            &mut engine,
            &mut MonotonicClock,
            &RunnerConfig {
                period_ns: 1_000_000,
                max_ticks: Some(300),
                max_overruns: 100_000,
            },
            &SafetyMonitor::new(&rig.config),
            &TimingStats::new(),
            &AtomicBool::new(false),
            (),
            (),
        );
        rig.done.store(true, Ordering::Relaxed);
        Ran {
            report,
            hw,
            commands: rig.board.join().unwrap(),
            good_records: rig.sensor.join().unwrap(),
        }
    };
    assert!(ran.report.fault.is_none(), "{:?}", ran.report.fault);
    motors_at_zero(&ran);
    let c = ran.hw.netft_counts();
    assert_eq!(c.malformed() + c.duplicated + c.out_of_sequence, 0, "{c:?}");
    let b = ran.hw.board_counts();
    assert_eq!((b.commands_sent, b.commands_dropped), (301, 0), "{b:?}");
}
