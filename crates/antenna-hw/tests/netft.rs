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
    config.silent_after_s = 0.5;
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
    assert_eq!(c.malformed, 0);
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
    config.silent_after_s = 0.05;
    let mut ft = NetFt::connect(config, 0.0).unwrap();
    assert_eq!(ft.poll(0.01), Ok(None));
    assert_eq!(ft.poll(0.04), Ok(None));
    assert_eq!(ft.poll(0.06), Err(NetFtFault::Silent(0.06)));
    // Latched, until cleared.
    assert!(ft.poll(0.061).is_err());
    // A datagram that is not a record is counted and does not reset the fault.
    let mut buf = [0u8; 16];
    let (_, peer) = server.recv_from(&mut buf).unwrap();
    server.send_to(&[1, 2, 3], peer).unwrap();
    thread::sleep(Duration::from_millis(20));
    assert!(ft.poll(0.07).is_err());
    assert_eq!(ft.counts().malformed, 1);
}

#[test]
fn bad_configurations_are_refused() {
    let mut c = NetFtConfig::new("127.0.0.1:49152".parse().unwrap());
    c.counts_per_force = 0.0;
    assert!(NetFt::connect(c, 0.0).is_err());
    let mut c = NetFtConfig::new("127.0.0.1:49152".parse().unwrap());
    c.silent_after_s = f64::NAN;
    assert!(NetFt::connect(c, 0.0).is_err());
}
