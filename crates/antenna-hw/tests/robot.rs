//! The robot backend (serial board + Net F/T) under the runner, against a fake board on a
//! pseudo-terminal and a fake Net F/T on loopback: the engine reads their data, its commands
//! reach the board, and when the board falls silent the run cuts the motors (a disabled, zero
//! command is the last thing the board gets).

mod pty;

use std::net::UdpSocket;
use std::os::fd::AsRawFd;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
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
    MonotonicClock, RunnerConfig, SafetyFault, SafetyMonitor, TimingStats, observe_fn, run,
};
use pty::pty;

#[test]
fn the_engine_runs_on_the_board_and_the_sensor_and_cuts_when_the_board_falls_silent() {
    let (master, port) = pty();
    let ft = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut config = Config::default();
    config.hardware.backend = HardwareBackend::SerialNetft;
    config.hardware.serial_port = port;
    config.hardware.netft_address = ft.local_addr().unwrap().to_string();
    config.hardware.stale_after_s = 0.02;
    config.validate().unwrap();

    let board_running = Arc::new(AtomicBool::new(true));
    let running = board_running.clone();
    // The fake board: a state every millisecond (encoder 1 at 1000 counts = 0.07 rad); it
    // decodes every command it gets.
    let board = thread::spawn(move || {
        let fd = master.as_raw_fd();
        let mut decoder = FrameDecoder::new();
        let mut commands = Vec::new();
        let mut buf = [0u8; 512];
        let mut frame = [0u8; MAX_FRAME];
        let mut seq = 0u8;
        for _ in 0..3000 {
            if running.load(Ordering::Relaxed) {
                let s = BoardState {
                    seq,
                    encoder_counts: [1000, 0],
                    motors_enabled: true,
                    ..Default::default()
                };
                seq = seq.wrapping_add(1);
                let n = encode_frame(&s.encode(), &mut frame).unwrap();
                // SAFETY: valid buffer.
                unsafe { libc::write(fd, frame.as_ptr().cast(), n) };
            }
            // SAFETY: valid buffer.
            let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
            for &b in &buf[..n.max(0) as usize] {
                if let Some(Ok(p)) = decoder.push(b)
                    && let Some(c) = BoardCommand::decode(p)
                {
                    commands.push(c);
                }
            }
            thread::sleep(Duration::from_millis(1));
        }
        commands
    });
    // The fake Net F/T: a record every millisecond once asked to stream.
    let sensor = thread::spawn(move || {
        let mut buf = [0u8; 64];
        let (_, peer) = ft.recv_from(&mut buf).unwrap();
        for seq in 1..3000u32 {
            let r = RdtRecord {
                rdt_sequence: seq,
                ft_sequence: seq,
                status: 0,
                counts: [0, 0, -45_000, 0, 22_000, 0],
            };
            let _ = ft.send_to(&r.encode(), peer);
            thread::sleep(Duration::from_millis(1));
        }
    });
    thread::sleep(Duration::from_millis(20));
    let mut hw = SerialNetFtHardware::open(&config).unwrap();
    let mut engine = Engine::holding(&config).unwrap();
    let stats = TimingStats::new();
    let mut frames = Vec::new();
    let silence = board_running.clone();
    let report = run(
        &mut hw,
        &mut engine,
        &mut MonotonicClock,
        &RunnerConfig {
            period_ns: 1_000_000,
            max_ticks: Some(2_000),
            max_overruns: 10_000,
        },
        &SafetyMonitor::new(&config),
        &stats,
        &AtomicBool::new(false),
        (),
        observe_fn(|t| {
            frames.push(*t.frame);
            if t.info.index == 400 {
                // The board falls silent.
                silence.store(false, Ordering::Relaxed);
            }
        }),
    );
    let fault = report.fault.clone().expect("the silent board is a fault");
    assert_eq!(fault.name(), "hardware");
    assert!(
        matches!(
            fault,
            SafetyFault::Hardware(HardwareError::Stale {
                device: Device::MotorBoard,
                ..
            })
        ),
        "{fault}"
    );
    assert!(fault.to_string().contains("nothing new"), "{fault}");
    assert!(report.motors_stopped);
    // What the engine read: the board's (relative) encoders and the sensor's wrench.
    let last = frames.last().unwrap();
    assert_eq!(last.encoder_rad, [0.0, 0.0], "relative to the first state");
    assert!((last.wrench.force_n[2] + 0.045).abs() < 1e-12);
    assert!((last.wrench.torque_nm[1] - 0.022).abs() < 1e-12);
    // Cut within the stale time after the silence, give or take the board's last bytes.
    assert!(
        frames.len() > 400 && frames.len() < 400 + 60,
        "{}",
        frames.len()
    );
    let commands = board.join().unwrap();
    sensor.join().unwrap();
    assert!(commands.len() > 300);
    assert!(
        commands.windows(2).all(|w| w[0].watchdog != w[1].watchdog),
        "the watchdog bit toggles"
    );
    let final_command = commands.last().unwrap();
    assert!(!final_command.enabled && final_command.voltage_mv == [0, 0]);
}
