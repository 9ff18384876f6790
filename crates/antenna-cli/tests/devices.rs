//! The `antenna` binary on the robot backend against fakes (the board on a pseudo-terminal,
//! the Net F/T on loopback) that turn hostile: a Net F/T sending garbage, one repeating its
//! last record, a board that stops reading. Each run ends on its fault, named in the standard
//! error and the statistics, with exit status 1; the motors at zero, or the run saying they
//! could not be stopped.

use std::net::UdpSocket;
use std::os::fd::AsRawFd;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::Duration;

use antenna_hw::drivers::framing::{FrameDecoder, MAX_FRAME, encode_frame};
use antenna_hw::drivers::netft::RdtRecord;
use antenna_hw::drivers::serial_board::{BoardCommand, BoardState};

mod common;
use common::antenna;
#[path = "../../antenna-hw/tests/pty/mod.rs"]
mod pty;
use pty::pty_pair as pty;

fn temp(name: &str) -> std::path::PathBuf {
    common::temp("devices", name)
}

/// How the fakes turn bad once the sensor has sent this many good records (or the board has
/// read this many commands): a few hundred milliseconds into the run.
const GOOD: u64 = 300;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Turn {
    /// The Net F/T sends random bytes of random lengths.
    Garbage,
    /// The Net F/T repeats its last record.
    Duplicates,
    /// The board stops reading; its line fills.
    BoardStopsReading,
}

/// Write zeros (which a decoder skips) toward the board until the line takes no more; returns
/// how many bytes it took.
fn top_up(fd: i32) -> usize {
    let zeros = [0u8; 512];
    let mut taken = 0;
    for chunk in [512, 1] {
        loop {
            // SAFETY: zeros is a valid buffer of at least `chunk` bytes.
            let n = unsafe { libc::write(fd, zeros.as_ptr().cast(), chunk) };
            if n <= 0 {
                break;
            }
            taken += n as usize;
        }
    }
    taken
}

/// Fill the line until it stays full: the kernel moves what a pty's writer left in its buffer
/// into the reader's asynchronously, which frees room again some time after a top-up (later on
/// a loaded machine, when that room let the run's stop command through).
fn fill_for_good(fd: i32) {
    let mut full_rounds = 0;
    while full_rounds < 3 {
        full_rounds = if top_up(fd) == 0 { full_rounds + 1 } else { 0 };
        thread::sleep(Duration::from_millis(2));
    }
}

/// The configuration of a robot made of the fakes.
fn robot_config(name: &str, port: &str, netft: std::net::SocketAddr) -> std::path::PathBuf {
    let path = temp(name);
    std::fs::write(
        &path,
        format!(
            "[hardware]\nbackend = \"serial_netft\"\nserial_port = \"{port}\"\n\
             netft_address = \"{netft}\"\nstale_after_s = 0.05\n\n\
             [runtime]\npaced = true\nrealtime_priority = 0\nlock_memory = false\n\
             max_overruns = 100000\n"
        ),
    )
    .unwrap();
    path
}

/// What the run gave: its exit status, standard error, statistics, and every command the
/// board decoded.
struct Ran {
    code: Option<i32>,
    stderr: String,
    stats: serde_json::Value,
    commands: Vec<BoardCommand>,
}

fn run_robot(turn: Turn) -> Ran {
    let (master, slave, port) = pty();
    let ft = UdpSocket::bind("127.0.0.1:0").unwrap();
    ft.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let config = robot_config(&format!("{turn:?}.toml"), &port, ft.local_addr().unwrap());
    let done = Arc::new(AtomicBool::new(false));

    let end = done.clone();
    // The board: a state every millisecond; it reads and decodes commands until told to stop.
    let board = thread::spawn(move || {
        let (fd, line) = (master.as_raw_fd(), slave.as_raw_fd());
        let (mut decoder, mut commands) = (FrameDecoder::new(), Vec::new());
        let (mut buf, mut frame) = ([0u8; 4096], [0u8; MAX_FRAME]);
        let mut seq = 0u8;
        let mut filled = false;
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
                motors_enabled: true,
                ..Default::default()
            };
            seq = seq.wrapping_add(1);
            let n = encode_frame(&s.encode(), &mut frame).unwrap();
            // SAFETY: frame[..n] is valid; fd is open.
            unsafe { libc::write(fd, frame.as_ptr().cast(), n) };
            if turn == Turn::BoardStopsReading && commands.len() as u64 >= GOOD {
                if !filled {
                    fill_for_good(line);
                    filled = true;
                }
                top_up(line);
            } else {
                read(&mut commands);
            }
            thread::sleep(Duration::from_millis(1));
        }
        while read(&mut commands) {}
        commands
    });

    let end = done.clone();
    // The Net F/T: a record every millisecond once asked to stream, then the turn.
    let sensor = thread::spawn(move || {
        let mut buf = [0u8; 64];
        let Ok((_, peer)) = ft.recv_from(&mut buf) else {
            return;
        };
        let record = |seq: u32| {
            RdtRecord {
                rdt_sequence: seq,
                ft_sequence: seq,
                status: 0,
                counts: [0, 0, -45_000, 0, 22_000, 0],
            }
            .encode()
        };
        let mut rng: u32 = 0x1234_5679;
        let mut rand = move || {
            rng ^= rng << 13;
            rng ^= rng >> 17;
            rng ^= rng << 5;
            rng
        };
        let mut seq = 0u32;
        while !end.load(Ordering::Relaxed) {
            if seq as u64 >= GOOD && turn == Turn::Garbage {
                let len = [36, rand() as usize % 600][rand() as usize % 2];
                let bytes: Vec<u8> = (0..len).map(|_| rand() as u8).collect();
                let _ = ft.send_to(&bytes, peer);
            } else if seq as u64 >= GOOD && turn == Turn::Duplicates {
                let _ = ft.send_to(&record(seq), peer);
            } else {
                seq += 1;
                let _ = ft.send_to(&record(seq), peer);
            }
            thread::sleep(Duration::from_millis(1));
        }
    });
    thread::sleep(Duration::from_millis(20));

    let stats_path = temp(&format!("{turn:?}.json"));
    // Ten seconds: a hang detector, every turn faults well within the first.
    let out = antenna()
        .args(["run", "--no-publish", "--duration", "10", "--config"])
        .arg(&config)
        .arg("--stats-json")
        .arg(&stats_path)
        .output()
        .unwrap();
    done.store(true, Ordering::Relaxed);
    let commands = board.join().unwrap();
    sensor.join().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let stats = serde_json::from_str(
        &std::fs::read_to_string(&stats_path).unwrap_or_else(|e| panic!("{e}: {stderr}")),
    )
    .unwrap();
    Ran {
        code: out.status.code(),
        stderr,
        stats,
        commands,
    }
}

/// The run ended on the device's fault, exit status 1, the fault named.
fn ended_on(ran: &Ran, detail: &str) {
    assert_eq!(ran.code, Some(1), "{}", ran.stderr);
    assert_eq!(ran.stats["fault"], "hardware", "{}", ran.stats);
    let d = ran.stats["fault_detail"].as_str().unwrap();
    assert!(d.contains(detail), "{d}");
    assert!(ran.stderr.contains(detail), "{}", ran.stderr);
    assert!(
        ran.stats["ticks"].as_u64().unwrap() < 5_000,
        "long before the run's ten seconds: {}",
        ran.stats
    );
}

fn motors_at_zero(ran: &Ran) {
    assert_eq!(ran.stats["motors_stopped"], true);
    let last = ran.commands.last().expect("the board got commands");
    assert_eq!((last.voltage_mv, last.enabled), ([0, 0], false));
}

#[test]
fn a_net_ft_sending_garbage_ends_the_run_on_a_stale_sensor_with_exit_one() {
    let ran = run_robot(Turn::Garbage);
    ended_on(&ran, "force/torque sensor has sent nothing new");
    motors_at_zero(&ran);
    let n = &ran.stats["devices"]["netft"];
    let not_data = ["short", "oversized", "out_of_sequence"]
        .iter()
        .map(|k| n[k].as_u64().unwrap())
        .sum::<u64>();
    assert!(not_data > 0, "{n}");
    assert!(n["received"].as_u64().unwrap() <= GOOD, "{n}");
}

#[test]
fn a_net_ft_repeating_its_last_record_ends_the_run_on_a_stale_sensor_with_exit_one() {
    let ran = run_robot(Turn::Duplicates);
    ended_on(&ran, "force/torque sensor has sent nothing new");
    motors_at_zero(&ran);
    let n = &ran.stats["devices"]["netft"];
    assert!(n["duplicated"].as_u64().unwrap() > 0, "{n}");
    assert!(n["received"].as_u64().unwrap() <= GOOD, "{n}");
}

#[test]
fn a_board_that_stops_reading_ends_the_run_with_exit_one_and_the_motors_not_claimed_stopped() {
    let ran = run_robot(Turn::BoardStopsReading);
    ended_on(&ran, "motor board is not taking commands");
    assert_eq!(ran.stats["motors_stopped"], false, "{}", ran.stats);
    let stop = ran.stats["stop_error"].as_str().unwrap();
    assert!(
        stop.contains("did not take the command that stops the motors"),
        "{stop}"
    );
    assert!(
        ran.stderr.contains("motors stopped: false"),
        "{}",
        ran.stderr
    );
    assert!(
        ran.stderr.contains("could not be confirmed stopped"),
        "{}",
        ran.stderr
    );
    let b = &ran.stats["devices"]["board"];
    assert!(b["commands_dropped"].as_u64().unwrap() >= 3, "{b}");
    // The board never got the stop: the run does not say it did.
    assert!(ran.commands.iter().all(|c| c.enabled));
}
