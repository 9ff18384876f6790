//! The Net F/T driver against a fake Net F/T on loopback: loss, reordering, duplicates, a
//! status fault and a silent device, each counted exactly as injected.

use std::net::UdpSocket;
use std::thread;
use std::time::{Duration, Instant};

use antenna_hw::drivers::netft::{
    CMD_START_REALTIME, CMD_STOP, NetFt, NetFtConfig, NetFtFault, RDT_HEADER, RdtRecord,
};

/// What the fake sends: record sequence numbers in sending order (its script), then a record
/// with a status, then nothing.
struct Script {
    order: Vec<u32>,
    lost: u64,
    late: u64,
    duplicated: u64,
}

/// 1000 records: 10 % dropped, 20 pairs swapped, 30 sent twice; a small LCG picks which.
fn script() -> Script {
    let mut state: u64 = 0x2545_F491_4F6C_DD1D;
    let mut next = |n: u64| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) % n
    };
    let n = 1000u32;
    let mut dropped = std::collections::BTreeSet::new();
    while dropped.len() < 100 {
        // Never the first or the last: the first opens the count, the last closes it.
        dropped.insert(2 + next(n as u64 - 3) as u32);
    }
    let mut order: Vec<u32> = (1..=n).filter(|s| !dropped.contains(s)).collect();
    // Swap 20 disjoint adjacent pairs (not touching the ends): each swap makes one record late.
    let mut swapped = 0;
    let mut i = 10;
    while swapped < 20 {
        order.swap(i, i + 1);
        swapped += 1;
        i += 40;
    }
    // Send 30 records twice, each right after itself.
    let mut with_dups = Vec::new();
    let mut dups = 0;
    for (k, s) in order.iter().enumerate() {
        with_dups.push(*s);
        if k % 29 == 5 && dups < 30 {
            with_dups.push(*s);
            dups += 1;
        }
    }
    assert_eq!(dups, 30);
    Script {
        order: with_dups,
        lost: 100,
        late: 20,
        duplicated: 30,
    }
}

fn record(seq: u32, status: u32) -> [u8; 36] {
    RdtRecord {
        rdt_sequence: seq,
        ft_sequence: seq * 3,
        status,
        // 0.5 N, -0.25 N, 1 N; 0.01, 0.02, -0.03 N m (at 1e6 counts each).
        counts: [500_000, -250_000, 1_000_000, 10_000, 20_000, -30_000],
    }
    .encode()
}

fn fake_sensor(script: Vec<u32>) -> (std::net::SocketAddr, thread::JoinHandle<Vec<u16>>) {
    let server = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = server.local_addr().unwrap();
    let handle = thread::spawn(move || {
        let mut commands = Vec::new();
        let mut buf = [0u8; 64];
        let (n, peer) = server.recv_from(&mut buf).unwrap();
        assert_eq!(n, 8);
        assert_eq!(u16::from_be_bytes([buf[0], buf[1]]), RDT_HEADER);
        commands.push(u16::from_be_bytes([buf[2], buf[3]]));
        for (k, seq) in script.iter().enumerate() {
            server.send_to(&record(*seq, 0), peer).unwrap();
            if k % 8 == 0 {
                // Pace the stream as a 1 kHz sensor would (no loss in the kernel's buffers).
                thread::sleep(Duration::from_micros(500));
            }
        }
        // A record with an error bit, then silence; then wait for the stop.
        server.send_to(&record(1001, 0x8000_0040), peer).unwrap();
        server
            .set_read_timeout(Some(Duration::from_secs(5)))
            .unwrap();
        if let Ok((8, _)) = server.recv_from(&mut buf) {
            commands.push(u16::from_be_bytes([buf[2], buf[3]]));
        }
        commands
    });
    (addr, handle)
}

#[test]
fn counts_and_faults_are_exactly_those_injected() {
    let s = script();
    let (addr, server) = fake_sensor(s.order.clone());
    let mut config = NetFtConfig::new(addr);
    config.stale_after_s = 0.5;
    let start = Instant::now();
    let now = || start.elapsed().as_secs_f64();
    let mut ft = NetFt::connect(config, now()).unwrap();
    let mut first = None;
    let fault = loop {
        match ft.poll(now()) {
            Ok(Some(w)) => {
                first.get_or_insert(w);
            }
            Ok(None) => {}
            Err(f) => break f,
        }
        assert!(
            now() < 20.0,
            "the fake's stream ends in well under a second"
        );
        thread::sleep(Duration::from_micros(200));
    };
    assert_eq!(fault, NetFtFault::Status(0x8000_0040));
    let c = ft.counts();
    assert_eq!(c.lost, s.lost, "{c:?}");
    assert_eq!(c.late, s.late, "{c:?}");
    assert_eq!(c.duplicated, s.duplicated, "{c:?}");
    assert_eq!(c.malformed(), 0);
    assert_eq!(c.status_faults, 1);
    // Every record not lost, late or duplicated was the newest when it came, plus the fault's.
    assert_eq!(c.received, 1000 - s.lost - s.late + 1);
    let w = first.unwrap();
    assert_eq!(w.force_n, [0.5, -0.25, 1.0]);
    assert!((w.torque_nm[2] + 0.03).abs() < 1e-12);
    // A software bias zeroes the wrench of that moment.
    assert!(ft.tare());
    ft.clear_fault();
    let w = ft.poll(now()).unwrap().unwrap();
    assert_eq!(w.force_n, [0.0, 0.0, 0.0]);
    ft.stop().unwrap();
    let commands = server.join().unwrap();
    assert_eq!(commands, vec![CMD_START_REALTIME, CMD_STOP]);
}

#[test]
fn a_silent_device_is_a_fault_after_its_timeout() {
    let server = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut config = NetFtConfig::new(server.local_addr().unwrap());
    config.stale_after_s = 0.05;
    let mut ft = NetFt::connect(config, 0.0).unwrap();
    assert_eq!(ft.poll(0.01), Ok(None));
    assert_eq!(ft.poll(0.04), Ok(None));
    assert_eq!(ft.poll(0.06), Err(NetFtFault::Stale(0.06)));
    // Latched, until cleared.
    assert!(ft.poll(0.061).is_err());
    // A datagram that is not a record is counted and does not reset the fault.
    let mut buf = [0u8; 16];
    let (_, peer) = server.recv_from(&mut buf).unwrap();
    server.send_to(&[1, 2, 3], peer).unwrap();
    thread::sleep(Duration::from_millis(20));
    assert!(ft.poll(0.07).is_err());
    assert_eq!(ft.counts().short, 1);
}

#[test]
fn bad_configurations_are_refused() {
    let mut c = NetFtConfig::new("127.0.0.1:49152".parse().unwrap());
    c.counts_per_force = 0.0;
    assert!(NetFt::connect(c, 0.0).is_err());
    let mut c = NetFtConfig::new("127.0.0.1:49152".parse().unwrap());
    c.stale_after_s = f64::NAN;
    assert!(NetFt::connect(c, 0.0).is_err());
}

// What a hostile sensor sends, against the driver on simulated time: one poll a tick, at
// tick k the time k ms. Only the loopback's delivery takes wall time, which the helpers wait
// out without letting simulated time pass, so every assertion is exact in ticks.

const TICK_S: f64 = 1e-3;
/// 10.5 ticks: the 11th tick after the last new record is the first one stale, without a
/// rounding question at the edge.
const STALE_S: f64 = 0.0105;
const STALE_TICKS: u64 = 11;

fn now(tick: u64) -> f64 {
    tick as f64 * TICK_S
}

/// The sensor's side of the loopback: what it sent, counted.
struct Fake {
    server: UdpSocket,
    peer: std::net::SocketAddr,
    sent: u64,
}

impl Fake {
    fn send(&mut self, bytes: &[u8]) {
        self.server.send_to(bytes, self.peer).unwrap();
        self.sent += 1;
    }
    fn record(&mut self, seq: u32, torque_counts: i32) {
        self.send(
            &RdtRecord {
                rdt_sequence: seq,
                ft_sequence: seq,
                status: 0,
                counts: [0, 0, 0, 0, torque_counts, 0],
            }
            .encode(),
        );
    }
}

/// A driver connected to a fake that has taken its start command.
fn connect(max_datagrams_per_poll: usize) -> (NetFt, Fake) {
    let server = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut config = NetFtConfig::new(server.local_addr().unwrap());
    config.stale_after_s = STALE_S;
    config.max_datagrams_per_poll = max_datagrams_per_poll;
    let ft = NetFt::connect(config, 0.0).unwrap();
    server
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut buf = [0u8; 16];
    let (_, peer) = server.recv_from(&mut buf).unwrap();
    (
        ft,
        Fake {
            server,
            peer,
            sent: 0,
        },
    )
}

/// Poll at tick `tick` until the driver has read all the fake sent; the last poll's answer.
fn poll_all(ft: &mut NetFt, fake: &Fake, tick: u64) -> Result<Option<Wrench>, NetFtFault> {
    let start = Instant::now();
    loop {
        let r = ft.poll(now(tick));
        if ft.counts().datagrams() >= fake.sent {
            return r;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "hang detector: {} of {} datagrams read",
            ft.counts().datagrams(),
            fake.sent
        );
        thread::sleep(Duration::from_micros(50));
    }
}

/// `good` ticks of one record each (sequence 1, 2, ...), then `bad` sends what is not data
/// every tick; the tick of the first fault and the fault.
fn good_then(
    ft: &mut NetFt,
    fake: &mut Fake,
    good: u64,
    mut bad: impl FnMut(u64, &mut Fake),
) -> (u64, NetFtFault) {
    for tick in 0..good {
        fake.record(tick as u32 + 1, 0);
        assert!(poll_all(ft, fake, tick).unwrap().is_some(), "tick {tick}");
    }
    for tick in good..good + 1000 {
        bad(tick, fake);
        if let Err(f) = poll_all(ft, fake, tick) {
            return (tick, f);
        }
    }
    panic!("no fault in 1000 ticks of bad data")
}

use antenna_core::hardware::Wrench;

#[test]
fn a_net_ft_sending_only_garbage_goes_stale_within_the_stale_time() {
    let (mut ft, mut fake) = connect(32);
    let mut rng: u32 = 0x9E37_79B9;
    let mut rand = move || {
        rng ^= rng << 13;
        rng ^= rng >> 17;
        rng ^= rng << 5;
        rng
    };
    let (tick, fault) = good_then(&mut ft, &mut fake, 100, |_, fake| {
        for _ in 0..3 {
            // Random lengths, 36 bytes included: random sequence numbers and status words.
            let len = [36, rand() as usize % 600][rand() as usize % 2];
            let bytes: Vec<u8> = (0..len).map(|_| rand() as u8).collect();
            fake.send(&bytes);
        }
    });
    assert!(matches!(fault, NetFtFault::Stale(_)), "{fault:?}");
    assert_eq!(
        tick,
        99 + STALE_TICKS,
        "stale at the first tick past the stale time"
    );
    let c = ft.counts();
    assert_eq!(c.received, 100, "garbage never made the data fresh: {c:?}");
    assert_eq!(c.malformed() + c.out_of_sequence, fake.sent - 100, "{c:?}");
    assert_eq!(
        c.status_faults, 0,
        "a garbage status word is not the sensor's"
    );
}

#[test]
fn a_net_ft_sending_only_short_packets_goes_stale_within_the_stale_time() {
    let (mut ft, mut fake) = connect(32);
    let (tick, fault) = good_then(&mut ft, &mut fake, 50, |tick, fake| {
        // Every length short of a record, the first 8 bytes of a real one among them.
        let len = (tick % 36) as usize;
        let record = RdtRecord {
            rdt_sequence: tick as u32 + 1,
            ..Default::default()
        }
        .encode();
        fake.send(&record[..len]);
    });
    assert!(matches!(fault, NetFtFault::Stale(_)), "{fault:?}");
    assert_eq!(tick, 49 + STALE_TICKS);
    let c = ft.counts();
    assert_eq!((c.received, c.short), (50, STALE_TICKS), "{c:?}");
}

#[test]
fn a_net_ft_sending_only_duplicates_goes_stale_within_the_stale_time() {
    let (mut ft, mut fake) = connect(32);
    let (tick, fault) = good_then(&mut ft, &mut fake, 200, |tick, fake| {
        // The newest again, and older records it received, several a tick.
        fake.record(200, 0);
        fake.record(200 - (tick % 60) as u32, 0);
        fake.record(199, 0);
    });
    assert!(matches!(fault, NetFtFault::Stale(_)), "{fault:?}");
    assert_eq!(tick, 199 + STALE_TICKS);
    let c = ft.counts();
    assert_eq!(c.received, 200, "{c:?}");
    assert_eq!(c.duplicated, 3 * STALE_TICKS, "{c:?}");
    assert_eq!((c.late, c.restarts), (0, 0));
}

#[test]
fn a_restarted_sequence_is_data_at_its_third_record_and_an_over_range_torque_is_read() {
    let (mut ft, mut fake) = connect(32);
    // 1.6 s of records, then the sensor restarts at 1 with 50 N m on Ty (over any range).
    for tick in 0..1600 {
        fake.record(tick as u32 + 1, 1000);
        poll_all(&mut ft, &fake, tick).unwrap();
    }
    let over_range = 50_000_000;
    let mut read = None;
    for (k, tick) in (1600..1700).enumerate() {
        fake.record(k as u32 + 1, over_range);
        let w = poll_all(&mut ft, &fake, tick).expect("a restart is no fault");
        if w.is_some_and(|w| w.torque_nm[1] == 50.0) {
            read = Some(k + 1);
            break;
        }
    }
    assert_eq!(
        read,
        Some(3),
        "the restarted stream is data at its third record"
    );
    let c = ft.counts();
    assert_eq!((c.restarts, c.late, c.out_of_sequence), (1, 0, 2), "{c:?}");
}

#[test]
fn a_flood_is_read_at_most_the_bound_a_tick_and_faults_while_its_queue_never_empties() {
    let bound = 32;
    let (mut ft, mut fake) = connect(bound);
    let mut seq = 0;
    for tick in 0..10 {
        seq += 1;
        fake.record(seq, 0);
        poll_all(&mut ft, &fake, tick).unwrap();
    }
    // Valid records, 100 a tick: three times what a tick reads. One poll a tick, as the robot.
    let mut last_drained = 9;
    let mut fault = None;
    for tick in 10..200 {
        for _ in 0..100 {
            seq += 1;
            fake.record(seq, 0);
        }
        let (before, at_bound) = (ft.counts().datagrams(), ft.counts().polls_at_bound);
        let r = ft.poll(now(tick));
        let c = ft.counts();
        assert!(c.datagrams() - before <= bound as u64, "tick {tick}: {c:?}");
        if c.polls_at_bound == at_bound {
            last_drained = tick;
        }
        if let Err(f) = r {
            fault = Some((tick, f));
            break;
        }
        assert!(r.unwrap().is_some(), "the flood's records are data");
    }
    let (tick, f) = fault.expect("a flood that never lets the queue empty is a fault");
    assert!(matches!(f, NetFtFault::Flooded(_)), "{f:?}");
    assert_eq!(
        tick,
        last_drained + STALE_TICKS,
        "flooded past the stale time"
    );
    assert!(
        last_drained < 15,
        "the queue stayed full from the flood's start"
    );
    assert_eq!(ft.counts().max_per_poll, bound as u64);
}

#[test]
fn a_stream_faster_than_the_ticks_is_data_while_each_tick_empties_its_queue() {
    let (mut ft, mut fake) = connect(32);
    let mut seq = 0;
    for tick in 0..300 {
        for _ in 0..20 {
            seq += 1;
            fake.record(seq, 0);
        }
        assert!(poll_all(&mut ft, &fake, tick).unwrap().is_some());
    }
    let c = ft.counts();
    assert_eq!(
        (c.received, c.lost, c.polls_at_bound),
        (6000, 0, 0),
        "{c:?}"
    );
    assert!(c.max_per_poll <= 32);
}
