//! MCAP logs: a log cut anywhere is read up to its last whole chunk (each chunk at most a
//! second), `recover` makes a whole file of it, and a replay through the estimators reproduces
//! the recording bit for bit (and sees a change), a damaged log's up to its first gap. (Damaged
//! logs are in `log_damage.rs`.) (A ten-minute run through the binary is in
//! `antenna-cli`'s tests.)

use antenna_core::config::{Config, ObjectConfig};
use antenna_core::engine::Engine;
use antenna_hw::logging::{self, LogStates, LogWriter};
use antenna_hw::protocol::meta::RunMeta;
use antenna_hw::replay::replay;
use antenna_hw::session::{self, Drive, LogOutcome, Settings};
use antenna_twin::Plant;

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("antenna-logging-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The slotted cylinder in front of the beam, as in the exploration demo.
fn explored() -> Config {
    let mut c = Config::default();
    c.exploration.points = 3;
    let r = 0.03;
    let (arc, azimuth) = (0.74_f64, 0.4_f64);
    let (s, co) = azimuth.sin_cos();
    c.objects.push(ObjectConfig::Cylinder {
        base_m: [arc * co - r * s, arc * s + r * co, -0.2],
        axis: [0.0, 0.0, 1.0],
        radius_m: r,
        length_m: 0.4,
    });
    c
}

/// An exploration of the twin through the session, logged as the robot's recorder logs; the
/// log's path and the taps made.
fn logged_exploration(config: &Config, name: &str, seconds: f64) -> (std::path::PathBuf, usize) {
    let path = temp(name);
    let mut engine = Engine::holding(config).unwrap();
    let mut plant = Plant::new(config.clone()).unwrap();
    let settings = Settings {
        max_ticks: Some((seconds / config.simulation.tick_s).round() as u64),
        log: Some(path.clone()),
        keep_states: false,
        ..Settings::simulated(config)
    };
    let outcome = session::run(
        &mut plant,
        &mut engine,
        Drive::Explore,
        &settings,
        &std::sync::atomic::AtomicBool::new(false),
        (),
    )
    .unwrap();
    assert!(matches!(outcome.log, Some(Ok(LogOutcome::Written(_)))));
    (path, outcome.taps.len())
}

/// A log cut at `bytes`: one that lost even its header reads as empty.
fn read_cut(bytes: &[u8]) -> logging::LogContents {
    logging::read_log_from_bytes(bytes).unwrap_or_default()
}

/// The file's chunk records, start to end (walking MCAP's opcode/length framing).
fn chunk_spans(bytes: &[u8]) -> Vec<std::ops::Range<usize>> {
    let mut spans = Vec::new();
    let mut at = 8; // the magic
    while at + 9 <= bytes.len() {
        let op = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        let end = at + 9 + len;
        if op == 0x06 {
            spans.push(at..end);
        }
        if op == 0x0F {
            break; // data end
        }
        at = end;
    }
    spans
}

/// The end offsets of the file's chunk records.
fn chunk_ends(bytes: &[u8]) -> Vec<usize> {
    chunk_spans(bytes).into_iter().map(|r| r.end).collect()
}

#[test]
fn a_replay_reproduces_the_recorded_estimates_exactly_and_sees_a_change() {
    let config = explored();
    let (path, taps) = logged_exploration(&config, "explore.mcap", 40.0);
    assert!(taps >= 1, "the run should have tapped the cylinder");
    let contents = logging::read_log(&path).unwrap();
    assert!(contents.truncated.is_none());
    let r = replay(&contents, None).unwrap();
    assert_eq!(r.ticks as usize, contents.states.len());
    assert_eq!(r.mismatched_ticks, 0, "{:?}", r.first_mismatch);
    // Every computed field was compared: contacts, taps and the task's phases are in there.
    let last = contents.states.last().unwrap();
    assert!(last.taps[0] as usize == taps && last.contact_arc_length_m[0].is_finite());
    // A new detector threshold changes what is computed, from some tick on.
    let mut changed = config.clone();
    changed.detection.thresholds[0] *= 0.5;
    changed.detection.thresholds[2] *= 0.5;
    let r = replay(&contents, Some(&changed)).unwrap();
    let (tick, fields) = r.first_mismatch.expect("a changed threshold must show");
    assert!(r.mismatched_ticks > 0 && tick > 0, "{tick}");
    assert!(!fields.is_empty());
    // A log that does not start at the first tick cannot be replayed.
    let mut late = contents.clone();
    late.states.drain(..10);
    assert!(replay(&late, None).is_err());
}

#[test]
fn a_replay_of_a_damaged_log_stops_at_the_gap_its_skipped_chunk_left() {
    let config = explored();
    let (path, _) = logged_exploration(&config, "damaged-replay.mcap", 5.0);
    let original = std::fs::read(&path).unwrap();
    let spans = chunk_spans(&original);
    assert!(spans.len() >= 5, "{} chunks", spans.len());
    let whole = logging::read_log(&path).unwrap();
    // One flipped bit in the third chunk's data.
    let mut bytes = original.clone();
    bytes[spans[2].start + 200] ^= 0x04;
    let damaged = logging::read_log_from_bytes(&bytes).unwrap();
    assert_eq!(damaged.damaged.len(), 1);
    let before = read_cut(&original[..spans[1].end]).states.len();
    let after = read_cut(&original[..spans[2].end]).states.len();
    assert_eq!(damaged.states.len(), whole.states.len() - (after - before));
    let r = replay(&damaged, None).unwrap();
    // Every tick up to the gap, bit for bit; none after it (the engine's history is lost).
    assert_eq!(r.ticks as usize, before);
    assert_eq!(r.mismatched_ticks, 0, "{:?}", r.first_mismatch);
    let gap = r.stopped_at_gap.expect("the replay says where it stopped");
    assert_eq!(gap.after_tick, whole.states[before - 1].tick[0]);
    assert_eq!(gap.missing as usize, after - before);
    // The same gap without damage is samples the recording lost: no replay at all.
    let mut lost = damaged.clone();
    lost.damaged.clear();
    assert!(matches!(
        replay(&lost, None),
        Err(antenna_hw::replay::ReplayError::Gaps(n)) if n == gap.missing
    ));
}

#[test]
fn a_log_cut_anywhere_reads_up_to_its_last_whole_chunk_and_recovers() {
    let config = explored();
    let (path, _) = logged_exploration(&config, "cut.mcap", 12.0);
    let bytes = std::fs::read(&path).unwrap();
    let whole = logging::read_log(&path).unwrap();
    let n = whole.states.len();
    assert_eq!(n, 12_000);
    let ends = chunk_ends(&bytes);
    assert!(
        ends.len() >= 12,
        "a chunk at least every second: {}",
        ends.len()
    );
    // States per chunk: at most one second of them.
    let mut before = Vec::new();
    for &e in &ends {
        before.push(read_cut(&bytes[..e]).states.len());
    }
    for w in before.windows(2) {
        assert!(w[1] > w[0] && w[1] - w[0] <= 1001, "{} -> {}", w[0], w[1]);
    }
    // Cuts at many offsets, chunk boundaries and their neighbours among them.
    let mut cuts: Vec<usize> = (0..97).map(|k| 8 + k * (bytes.len() - 9) / 97).collect();
    for &e in ends.iter().take(4) {
        cuts.extend([e - 1, e, e + 1]);
    }
    let out = temp("recovered.mcap");
    for cut in cuts {
        let part = read_cut(&bytes[..cut]);
        let expected = ends
            .iter()
            .zip(&before)
            .filter(|(e, _)| **e <= cut)
            .map(|(_, b)| *b)
            .next_back()
            .unwrap_or(0);
        let got = part.states.len();
        assert_eq!(got, expected, "cut at byte {cut}");
        assert!(part.truncated.is_some(), "cut at byte {cut} not seen");
        for (a, b) in part.states.iter().zip(&whole.states) {
            assert_eq!(a.as_bytes(), b.as_bytes());
        }
        // What is lost is the chunk that was being written: at most a second.
        let lost_until_next_chunk = before
            .iter()
            .find(|b| **b > got)
            .map_or(n - got, |b| b - got);
        assert!(lost_until_next_chunk <= 1001);
        if cut % 5 == 0 && !part.metadata.is_empty() {
            let cut_path = temp("cut-part.mcap");
            std::fs::write(&cut_path, &bytes[..cut]).unwrap();
            let r = logging::recover(&cut_path, &out).unwrap();
            assert_eq!(r.states as usize, got);
            let back = logging::read_log(&out).unwrap();
            assert!(back.truncated.is_none(), "the recovered file is whole");
            assert_eq!(back.states.len(), got);
            assert!(back.config().unwrap().is_ok());
        }
    }
    // Not an MCAP file at all: an error, not a panic.
    std::fs::write(temp("junk.mcap"), b"definitely not mcap").unwrap();
    assert!(logging::read_log(temp("junk.mcap")).is_err());
}

#[test]
fn the_tick_that_cuts_the_motors_is_logged_with_its_fault() {
    use antenna_hw::protocol::state::fault_bits;
    use antenna_hw::runtime::inject::{FaultInjector, Injection};
    use antenna_hw::runtime::{RunnerConfig, SafetyMonitor, SimulatedClock, TimingStats, run};
    let config = Config::default();
    let path = temp("cut-by-a-fault.mcap");
    let writer = LogWriter::create(&path, &RunMeta::new(&config, "twin")).unwrap();
    let mut log = LogStates::new(writer);
    let plant = Plant::new(config.clone()).unwrap();
    let mut hw = FaultInjector::new(plant, Injection::NonFinite, 300, None);
    let mut engine = Engine::holding(&config).unwrap();
    let report = run(
        &mut hw,
        &mut engine,
        &mut SimulatedClock::new(),
        &RunnerConfig {
            period_ns: 1_000_000,
            max_ticks: Some(1_000),
            max_overruns: 100,
        },
        &SafetyMonitor::new(&config),
        &TimingStats::new(),
        &std::sync::atomic::AtomicBool::new(false),
        (),
        &mut log,
    );
    assert_eq!(report.fault_tick, Some(300));
    log.finish().unwrap();
    let log = logging::read_log(&path).unwrap();
    assert_eq!(log.states.len(), 301, "ticks 0-299 and the tick that cut");
    let last = log.states.last().unwrap();
    assert_eq!(last.tick[0], 300);
    assert_ne!(last.fault_flags[0] & fault_bits::CUT, 0);
    assert_eq!(last.safety_fault[0], report.fault.unwrap().code());
    assert_eq!(last.voltage_v, [0.0, 0.0]);
    assert!(
        log.states[..300]
            .iter()
            .all(|s| s.fault_flags[0] & fault_bits::CUT == 0)
    );
    let kinds: Vec<String> = log.events.iter().map(|(_, e)| e.clone()).collect();
    assert!(
        kinds.iter().any(|e| e.contains("\"kind\":\"cut\"")),
        "{kinds:?}"
    );
}
