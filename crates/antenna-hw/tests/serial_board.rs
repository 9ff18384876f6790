//! The serial board driver over a pseudo-terminal pair against a fake board: garbage bytes and
//! truncated frames between the states, none of the valid frames lost, nothing panics.

mod pty;

use std::os::fd::AsRawFd;
use std::thread;
use std::time::{Duration, Instant};

use antenna_hw::LimitSwitches;
use antenna_hw::drivers::framing::{FrameDecoder, MAX_FRAME, encode_frame};
use antenna_hw::drivers::serial_board::{BoardCommand, BoardState, SerialBoard};
use pty::{pty, write_all};

fn state(seq: u8, k: i32) -> BoardState {
    BoardState {
        seq,
        encoder_counts: [k * 3, -k],
        limits: LimitSwitches {
            azimuth_max: k % 7 == 0,
            ..Default::default()
        },
        watchdog_tripped: false,
        motors_enabled: true,
    }
}

#[test]
fn every_valid_frame_arrives_through_garbage_and_truncated_frames() {
    let (master, path) = pty();
    let mut board = SerialBoard::open(&path, 921_600).unwrap();
    let fd = master.as_raw_fd();
    const STATES: i32 = 600;
    let writer = thread::spawn(move || {
        let mut rng: u32 = 12345;
        let mut rand = move || {
            rng ^= rng << 13;
            rng ^= rng >> 17;
            rng ^= rng << 5;
            rng
        };
        let mut injected = 0u64;
        let mut frame = [0u8; MAX_FRAME];
        for k in 0..STATES {
            let n = encode_frame(&state(k as u8, k).encode(), &mut frame).unwrap();
            match rand() % 4 {
                // Garbage bytes (zeros included) before the frame.
                0 => {
                    let g: Vec<u8> = (0..1 + rand() % 20).map(|_| rand() as u8).collect();
                    // Garbage between two zeros is one malformed frame at most.
                    if g.iter().any(|&b| b != 0) {
                        injected += 1;
                    }
                    write_all(fd, &[0]);
                    write_all(fd, &g);
                }
                // A truncated copy of the frame (its end lost), then the frame itself.
                1 => {
                    write_all(fd, &frame[..1 + (rand() as usize % (n - 2))]);
                    injected += 1;
                }
                _ => {}
            }
            write_all(fd, &frame[..n]);
            if k % 20 == 0 {
                thread::sleep(Duration::from_millis(1));
            }
        }
        (injected, master)
    });
    let start = Instant::now();
    while board.counts().states < STATES as u64 && start.elapsed() < Duration::from_secs(20) {
        board.poll().unwrap();
        thread::sleep(Duration::from_micros(100));
    }
    let (injected, master) = writer.join().unwrap();
    for _ in 0..50 {
        board.poll().unwrap();
        thread::sleep(Duration::from_millis(1));
    }
    let c = board.counts();
    assert_eq!(c.states, STATES as u64, "no valid frame lost: {c:?}");
    assert_eq!(c.missed, 0);
    // Each injected fault is at most one dropped frame (a truncated frame's prefix can end
    // where garbage begins and be one frame with it), and at least one of every two.
    assert!(
        c.malformed <= injected && c.malformed * 2 >= injected,
        "{c:?} vs {injected}"
    );
    let last = board.latest().unwrap();
    assert_eq!(last, state((STATES - 1) as u8, STATES - 1));

    // Commands reach the board, the watchdog bit toggling every time.
    for k in 0..10 {
        board.send([0.1 * k as f64, -1.2], true).unwrap();
    }
    assert!(board.send([f64::NAN, 0.0], true).is_err());
    thread::sleep(Duration::from_millis(20));
    let mut buf = [0u8; 1024];
    // SAFETY: buf is valid; master is open.
    let n = unsafe { libc::read(master.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
    assert!(n > 0);
    let mut decoder = FrameDecoder::new();
    let commands: Vec<BoardCommand> = buf[..n as usize]
        .iter()
        .filter_map(|&b| {
            decoder
                .push(b)
                .and_then(|r| r.ok().and_then(BoardCommand::decode))
        })
        .collect();
    assert_eq!(commands.len(), 10);
    for (k, c) in commands.iter().enumerate() {
        assert_eq!(c.voltage_mv, [(100 * k) as i16, -1200]);
        assert_eq!(c.watchdog, k % 2 == 0);
        assert!(c.enabled);
    }
    assert_eq!(board.counts().commands_sent, 10);
}

#[test]
fn a_port_that_is_not_there_is_a_clear_error() {
    let e = SerialBoard::open("/dev/does-not-exist", 921_600).unwrap_err();
    assert!(e.to_string().contains("/dev/does-not-exist"), "{e}");
    assert!(
        SerialBoard::open("/dev/null", 12345).is_err(),
        "an unsupported rate"
    );
}
