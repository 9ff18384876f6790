//! `ipc_bench` (an example of antenna-hw: `cargo run --release --example ipc_bench`): the publish-to-receive latency of the engine's state between two
//! processes, through iceoryx2 shared memory and, as the baseline, through UDP on loopback.
//!
//! ```text
//! ipc_bench iceoryx2-pub PREFIX SECONDS
//! ipc_bench iceoryx2-sub PREFIX SECONDS OUT.json
//! ipc_bench udp-pub PORT SECONDS
//! ipc_bench udp-sub PORT SECONDS OUT.json
//! ```
//!
//! One process publishes an [`AntennaState`] (480 bytes) at 1 kHz, sleeping to absolute
//! deadlines ([`MonotonicClock`]), for a warm-up of [`WARMUP_SAMPLES`] (1 s, discarded) and then
//! `SECONDS` more; `publish_time_ns` holds CLOCK_MONOTONIC (system-wide, so valid in the other
//! process) at the hand-over: stamped right before `send` on the UDP socket, and by
//! `EngineEndpoint::publish` between its copy into the loaned sample and its `send`, numbers the samples from 0 in `sequence`, and
//! prints `{"published", "failures", "wake_late_max_us", "send_call_us_p50", "send_call_us_p99"}`
//! on stdout when it is done (`send_call`: how long the publishing call itself took, a part of
//! the latency).
//!
//! The other process busy-polls, never sleeping: `StateSubscriber::receive` on the state service
//! `PREFIX/state` the publisher's `EngineEndpoint` creates (the subscriber may start first: it
//! retries until the service exists), or `recv` on a non-blocking UDP socket bound to
//! 127.0.0.1:PORT (port 0: any free port; the subscriber prints `port N` on stdout once it is
//! bound, and the publisher is started after that). Each measured sample's latency is the
//! subscriber's CLOCK_MONOTONIC on arrival minus its `publish_time_ns`; the sequence numbers
//! give the samples lost. The subscriber ends after the last measured sample, or 1 s after the
//! last sample it got, and writes the latencies' percentiles (by rank of the sorted values),
//! their count and the samples lost to OUT.json.
//!
//! Exit status: 0 when done, 1 when the run failed, 2 for bad usage.

use std::io::Write;
use std::net::UdpSocket;
use std::process::ExitCode;
use std::time::Duration;

use antenna_core::config::Config;
use antenna_hw::protocol::meta::RunMeta;
use antenna_hw::protocol::state::AntennaState;
use antenna_hw::runtime::clock::monotonic_ns;
use antenna_hw::runtime::{Clock, MonotonicClock};
use antenna_hw::telemetry::ipc::{EngineEndpoint, IpcError, StateSubscriber};

/// The publishing period (1 kHz).
const PERIOD_NS: u64 = 1_000_000;
/// Samples published before the measured ones (1 s), discarded by the subscriber.
const WARMUP_SAMPLES: u64 = 1_000;
/// The subscriber stops this long after the last sample it got (the publisher has gone).
const IDLE_END_NS: u64 = 1_000_000_000;
/// How long a subscriber waits for its first sample (or the iceoryx2 services to appear).
const FIRST_SAMPLE_WAIT_NS: u64 = 10_000_000_000;
/// The iceoryx2 subscriber's buffer (it drains every sample as it comes).
const SUBSCRIBER_BUFFER: usize = 64;

fn usage() -> String {
    "usage: antenna-ipc-bench iceoryx2-pub PREFIX SECONDS\n       \
     antenna-ipc-bench iceoryx2-sub PREFIX SECONDS OUT.json\n       \
     antenna-ipc-bench udp-pub PORT SECONDS\n       \
     antenna-ipc-bench udp-sub PORT SECONDS OUT.json"
        .into()
}

/// A failure: bad usage (exit 2) or a failed run (exit 1).
enum Failure {
    Usage(String),
    Run(String),
}

impl From<IpcError> for Failure {
    fn from(e: IpcError) -> Self {
        Failure::Run(e.to_string())
    }
}

fn seconds_arg(s: &str) -> Result<f64, Failure> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 86_400.0 => Ok(v),
        _ => Err(Failure::Usage(format!(
            "SECONDS must be a positive number of seconds (at most a day), not `{s}`"
        ))),
    }
}

fn port_arg(s: &str) -> Result<u16, Failure> {
    s.parse::<u16>()
        .map_err(|_| Failure::Usage(format!("PORT must be a port number (0-65535), not `{s}`")))
}

/// The measured samples of a run of `seconds`.
fn measured_samples(seconds: f64) -> u64 {
    ((seconds * 1e9) / PERIOD_NS as f64).round().max(1.0) as u64
}

/// The value at rank `p` (0 to 1) of the sorted, non-empty `sorted_ns`, in us: the smallest
/// value with at least a share `p` of the values at or below it (the nearest rank).
fn rank_us(sorted_ns: &[u64], p: f64) -> f64 {
    let n = sorted_ns.len();
    let i = ((p * n as f64).ceil() as usize).clamp(1, n) - 1;
    sorted_ns[i] as f64 / 1e3
}

/// The publisher's loop: `send` each state at its deadline; a summary on stdout.
fn publish(seconds: f64, mut send: impl FnMut(&AntennaState) -> Result<(), String>) -> ExitCode {
    let total = WARMUP_SAMPLES + measured_samples(seconds);
    let mut clock = MonotonicClock;
    let mut state = AntennaState::default();
    let (mut failures, mut first_failure) = (0u64, None::<String>);
    let mut wake_late_max_ns = 0u64;
    // How long the publishing call itself takes (part of the latency).
    let mut send_ns = Vec::with_capacity((total - WARMUP_SAMPLES) as usize);
    let start = clock.now_ns() + PERIOD_NS;
    for i in 0..total {
        let deadline = start + i * PERIOD_NS;
        clock.sleep_until(deadline);
        let wake = clock.now_ns();
        if i >= WARMUP_SAMPLES {
            wake_late_max_ns = wake_late_max_ns.max(wake.saturating_sub(deadline));
        }
        state.tick = [i];
        state.sequence = [i];
        state.sequence_check = [i];
        state.deadline_ns = [deadline];
        state.wake_ns = [wake];
        let before = monotonic_ns();
        state.publish_time_ns = [before];
        let sent = send(&state);
        if i >= WARMUP_SAMPLES {
            send_ns.push(monotonic_ns() - before);
        }
        if let Err(e) = sent {
            // UDP: refused while nobody listens yet (warm-up); counted when measured.
            if i >= WARMUP_SAMPLES {
                failures += 1;
                first_failure.get_or_insert(e);
            }
        }
    }
    // Let the subscriber take the last sample before the publisher's resources go.
    std::thread::sleep(Duration::from_millis(200));
    send_ns.sort_unstable();
    let summary = serde_json::json!({
        "published": total - WARMUP_SAMPLES,
        "warmup": WARMUP_SAMPLES,
        "failures": failures,
        "first_failure": first_failure,
        "wake_late_max_us": wake_late_max_ns as f64 / 1e3,
        "send_call_us_p50": rank_us(&send_ns, 0.5),
        "send_call_us_p99": rank_us(&send_ns, 0.99),
    });
    println!("{summary}");
    ExitCode::SUCCESS
}

/// The subscriber's record of the samples it got.
struct Collector {
    measured: u64,
    latencies_ns: Vec<u64>,
    seen: Vec<bool>,
    warmup_received: u64,
    duplicates: u64,
    out_of_order: u64,
    refused: u64,
    first_sequence: Option<u64>,
    last_sequence: Option<u64>,
}

impl Collector {
    fn new(seconds: f64) -> Self {
        let measured = measured_samples(seconds);
        Self {
            measured,
            latencies_ns: Vec::with_capacity(measured as usize),
            seen: vec![false; measured as usize],
            warmup_received: 0,
            duplicates: 0,
            out_of_order: 0,
            refused: 0,
            first_sequence: None,
            last_sequence: None,
        }
    }

    /// One sample, received at `now_ns`.
    fn take(&mut self, state: &AntennaState, now_ns: u64) {
        if state.check().is_err() {
            self.refused += 1;
            return;
        }
        let seq = state.sequence[0];
        self.first_sequence.get_or_insert(seq);
        if self.last_sequence.is_some_and(|last| seq <= last) {
            self.out_of_order += 1;
        }
        self.last_sequence = Some(self.last_sequence.map_or(seq, |last| last.max(seq)));
        if seq < WARMUP_SAMPLES {
            self.warmup_received += 1;
            return;
        }
        let Some(seen) = self.seen.get_mut((seq - WARMUP_SAMPLES) as usize) else {
            self.refused += 1;
            return;
        };
        if *seen {
            self.duplicates += 1;
            return;
        }
        *seen = true;
        self.latencies_ns
            .push(now_ns.saturating_sub(state.publish_time_ns[0]));
    }

    /// The last measured sample has come.
    fn complete(&self) -> bool {
        self.last_sequence
            .is_some_and(|s| s + 1 >= WARMUP_SAMPLES + self.measured)
    }

    fn write(mut self, transport: &str, path: &str) -> Result<(), Failure> {
        if self.latencies_ns.is_empty() {
            return Err(Failure::Run(format!(
                "{transport}: no measured sample arrived ({} warm-up samples did)",
                self.warmup_received
            )));
        }
        self.latencies_ns.sort_unstable();
        let v = &self.latencies_ns;
        // The nearest rank: the smallest value with at least p of the samples at or below it.
        let rank = |p: f64| rank_us(v, p);
        let mean = v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64 / 1e3;
        let json = serde_json::json!({
            "transport": transport,
            "payload_bytes": AntennaState::SIZE,
            "expected": self.measured,
            "count": v.len(),
            "lost": self.measured - v.len() as u64,
            "duplicates": self.duplicates,
            "out_of_order": self.out_of_order,
            "refused": self.refused,
            "warmup_received": self.warmup_received,
            "first_sequence": self.first_sequence,
            "min_us": rank(0.0),
            "mean_us": mean,
            "p50_us": rank(0.5),
            "p99_us": rank(0.99),
            "p999_us": rank(0.999),
            "max_us": rank(1.0),
        });
        let text = serde_json::to_string_pretty(&json).expect("a JSON value serialises");
        std::fs::write(path, text + "\n").map_err(|e| Failure::Run(format!("writing {path}: {e}")))
    }
}

/// The subscriber's loop: busy-poll `receive` (no sleep) until the last measured sample, 1 s
/// without a sample after the first, or no sample at all within [`FIRST_SAMPLE_WAIT_NS`].
fn subscribe(
    collector: &mut Collector,
    transport: &str,
    mut receive: impl FnMut() -> Result<Option<AntennaState>, Failure>,
) -> Result<(), Failure> {
    let start = monotonic_ns();
    let mut last_arrival = None::<u64>;
    while !collector.complete() {
        match receive()? {
            Some(state) => {
                let now = monotonic_ns();
                collector.take(&state, now);
                last_arrival = Some(now);
            }
            None => {
                let now = monotonic_ns();
                match last_arrival {
                    Some(t) if now - t > IDLE_END_NS => break,
                    None if now - start > FIRST_SAMPLE_WAIT_NS => {
                        return Err(Failure::Run(format!(
                            "{transport}: no sample within {} s",
                            FIRST_SAMPLE_WAIT_NS / 1_000_000_000
                        )));
                    }
                    _ => std::hint::spin_loop(),
                }
            }
        }
    }
    Ok(())
}

fn iceoryx2_pub(prefix: &str, seconds: f64) -> Result<ExitCode, Failure> {
    let endpoint = EngineEndpoint::create(prefix, &RunMeta::new(&Config::default(), "bench"))?;
    Ok(publish(seconds, |s| {
        endpoint.publish(s).map_err(|e| e.to_string())
    }))
}

fn iceoryx2_sub(prefix: &str, seconds: f64, out: &str) -> Result<ExitCode, Failure> {
    let start = monotonic_ns();
    let subscriber = loop {
        match StateSubscriber::open(prefix, SUBSCRIBER_BUFFER) {
            Ok(Some(s)) => break s,
            Err(e @ IpcError::BadPrefix(_)) => return Err(Failure::Usage(e.to_string())),
            // Not there yet, or being created by the publisher right now: try again.
            Ok(None) | Err(_) if monotonic_ns() - start < FIRST_SAMPLE_WAIT_NS => {
                std::thread::sleep(Duration::from_millis(5));
            }
            Ok(None) => {
                return Err(Failure::Run(format!(
                    "no publisher created `{prefix}/state` within {} s",
                    FIRST_SAMPLE_WAIT_NS / 1_000_000_000
                )));
            }
            Err(e) => return Err(e.into()),
        }
    };
    let mut collector = Collector::new(seconds);
    subscribe(&mut collector, "iceoryx2", || Ok(subscriber.receive()?))?;
    collector.write("iceoryx2", out)?;
    Ok(ExitCode::SUCCESS)
}

fn udp_pub(port: u16, seconds: f64) -> Result<ExitCode, Failure> {
    if port == 0 {
        return Err(Failure::Usage(
            "udp-pub needs the subscriber's port (it prints `port N`), not 0".into(),
        ));
    }
    let run = |e: std::io::Error| Failure::Run(format!("UDP socket: {e}"));
    let socket = UdpSocket::bind("127.0.0.1:0").map_err(run)?;
    socket.connect(("127.0.0.1", port)).map_err(run)?;
    Ok(publish(seconds, |s| match socket.send(s.as_bytes()) {
        Ok(n) if n == AntennaState::SIZE => Ok(()),
        Ok(n) => Err(format!("sent {n} of {} bytes", AntennaState::SIZE)),
        Err(e) => Err(e.to_string()),
    }))
}

fn udp_sub(port: u16, seconds: f64, out: &str) -> Result<ExitCode, Failure> {
    let run = |e: std::io::Error| Failure::Run(format!("UDP socket on 127.0.0.1:{port}: {e}"));
    let socket = UdpSocket::bind(("127.0.0.1", port)).map_err(run)?;
    socket.set_nonblocking(true).map_err(run)?;
    let bound = socket.local_addr().map_err(run)?.port();
    println!("port {bound}");
    std::io::stdout().flush().map_err(run)?;
    let mut collector = Collector::new(seconds);
    let mut buf = [0u8; 2048];
    let mut wrong_size = 0u64;
    subscribe(&mut collector, "udp", || match socket.recv(&mut buf) {
        Ok(n) => match AntennaState::from_bytes(&buf[..n]) {
            Some(s) => Ok(Some(s)),
            None => {
                wrong_size += 1;
                Ok(None)
            }
        },
        Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => Ok(None),
        Err(e) => Err(Failure::Run(format!("UDP receive: {e}"))),
    })?;
    collector.refused += wrong_size;
    collector.write("udp", out)?;
    Ok(ExitCode::SUCCESS)
}

fn dispatch(args: &[String]) -> Result<ExitCode, Failure> {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    match args.as_slice() {
        ["iceoryx2-pub", prefix, secs] => iceoryx2_pub(prefix, seconds_arg(secs)?),
        ["iceoryx2-sub", prefix, secs, out] => iceoryx2_sub(prefix, seconds_arg(secs)?, out),
        ["udp-pub", port, secs] => udp_pub(port_arg(port)?, seconds_arg(secs)?),
        ["udp-sub", port, secs, out] => udp_sub(port_arg(port)?, seconds_arg(secs)?, out),
        ["help" | "--help" | "-h"] => {
            println!("{}", usage());
            Ok(ExitCode::SUCCESS)
        }
        [] => Err(Failure::Usage("no command".into())),
        [command, ..] => Err(Failure::Usage(format!(
            "unknown command `{command}` or wrong number of arguments"
        ))),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match dispatch(&args) {
        Ok(code) => code,
        Err(Failure::Usage(e)) => {
            eprintln!("antenna-ipc-bench: {e}\n{}", usage());
            ExitCode::from(2)
        }
        Err(Failure::Run(e)) => {
            eprintln!("antenna-ipc-bench: {e}");
            ExitCode::from(1)
        }
    }
}
