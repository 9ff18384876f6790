//! A log's events mean what they say, held to the twin's truth: a "contact" event for each
//! detection the exploration task acted on, at its tick, and none in free space, where the
//! detectors' latches on a ringing beam are "detector_latched" events.

use antenna_core::config::{Config, ControlMode, ObjectConfig};
use antenna_core::engine::Engine;
use antenna_core::trajectory::JointMove;
use antenna_hw::logging;
use antenna_hw::session::{self, Drive, LogOutcome, Settings};
use antenna_twin::{Plant, Signals, TruthRecorder, TruthRun};

/// How long after the true onset a detection may come (ticks of 1 ms): Table 9's delay of
/// ds/dt, the task's default detector, 7 ms both simulated and measured on the paper's beam.
const DETECTION_LATENCY_TICKS: u64 = 7;

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("antenna-log-events-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A vertical cylinder whose surface the beam's line meets 0.74 m out at azimuth 0.4 rad.
fn cylinder() -> ObjectConfig {
    let (arc, azimuth, r) = (0.74_f64, 0.4_f64, 0.03);
    let (s, c) = azimuth.sin_cos();
    ObjectConfig::Cylinder {
        base_m: [arc * c - r * s, arc * s + r * c, -0.2],
        axis: [0.0, 0.0, 1.0],
        radius_m: r,
        length_m: 0.4,
    }
}

/// What a logged run gives back: the tap detections the task reported, the twin's truth and
/// the log's events (tick, kind, values).
struct Logged {
    detection_ticks: Vec<u64>,
    truth: TruthRun,
    events: Vec<(u64, String, serde_json::Value)>,
    latched_states: usize,
}

impl Logged {
    fn of_kind(&self, kind: &str) -> Vec<&(u64, String, serde_json::Value)> {
        self.events.iter().filter(|e| e.1 == kind).collect()
    }
}

fn logged_run(config: &Config, drive: Drive<'_>, max_ticks: u64, name: &str) -> Logged {
    let path = temp(name);
    let mut engine = Engine::holding(config).unwrap();
    let mut plant = Plant::new(config.clone()).unwrap();
    let settings = Settings {
        max_ticks: Some(max_ticks),
        log: Some(path.clone()),
        ..Settings::simulated(config)
    };
    let mut twin = TruthRecorder::new(&mut plant, &[], Signals::all(), max_ticks as usize).unwrap();
    let outcome = session::run(
        &mut twin,
        &mut engine,
        drive,
        &settings,
        &std::sync::atomic::AtomicBool::new(false),
        (),
    )
    .unwrap();
    let truth = twin.finish();
    assert!(matches!(outcome.log, Some(Ok(LogOutcome::Written(_)))));
    let log = logging::read_log(&path).unwrap();
    let events = log
        .events
        .iter()
        .map(|(_, text)| {
            let e: serde_json::Value = serde_json::from_str(text).unwrap();
            let tick = e["tick"].as_u64().unwrap();
            let kind = e["kind"].as_str().unwrap().to_string();
            (tick, kind, e["values"].clone())
        })
        .collect();
    Logged {
        detection_ticks: outcome.taps.iter().map(|t| t.detection_tick).collect(),
        truth,
        events,
        latched_states: log
            .states
            .iter()
            .filter(|s| s.detector_latched[0] != 0)
            .count(),
    }
}

/// Whether the twin's beam touched an object at any tick (its arc length is NaN off contact).
fn touched_anywhere(truth: &TruthRun) -> bool {
    let arc = truth
        .recording
        .f64_signal("contact_arc_length_m")
        .expect("the truth keeps the contact");
    arc.iter().any(|a| a.is_finite()) || !truth.contacts.is_empty()
}

#[test]
fn each_tap_has_one_contact_event_at_its_detection_just_after_the_true_onset() {
    let mut c = Config::default();
    c.exploration.points = 3;
    c.objects.push(cylinder());
    let run = logged_run(&c, Drive::Explore, 120_000, "cylinder.mcap");
    assert_eq!(run.detection_ticks.len(), 3, "three heights tapped");
    let contacts = run.of_kind("contact");
    let ticks: Vec<u64> = contacts.iter().map(|e| e.0).collect();
    assert_eq!(
        ticks, run.detection_ticks,
        "one contact event per tap, at its detection"
    );
    for (tick, _, values) in contacts {
        assert_eq!(values["detection_tick"].as_u64(), Some(*tick));
        assert_eq!(values["by"], "detectors");
        // The watched detector (ds, the default) fired at that tick.
        assert_ne!(values["detectors_fired"].as_u64().unwrap() & 0b1000, 0);
        let onset = run
            .truth
            .contact_before(*tick)
            .expect("a true contact began before the detection");
        assert!(
            tick - onset.onset_tick <= DETECTION_LATENCY_TICKS,
            "detected {} ms after the onset",
            tick - onset.onset_tick
        );
    }
    // The tap events name the same detections.
    let taps: Vec<u64> = run
        .of_kind("tap")
        .iter()
        .map(|e| e.2["detection_tick"].as_u64().unwrap())
        .collect();
    assert_eq!(taps, run.detection_ticks);
    // Latches the task did not act on are no contact: none of them is at a detection.
    for (tick, _, _) in run.of_kind("detector_latched") {
        assert!(!run.detection_ticks.contains(tick));
    }
}

#[test]
fn an_exploration_in_free_space_logs_no_contact() {
    let mut c = Config::default();
    c.exploration.points = 2;
    let run = logged_run(&c, Drive::Explore, 60_000, "free.mcap");
    assert!(!touched_anywhere(&run.truth), "nothing to touch");
    assert!(run.detection_ticks.is_empty());
    assert!(
        run.of_kind("contact").is_empty(),
        "{:?}",
        run.of_kind("contact")
    );
    assert!(run.of_kind("tap").is_empty());
    // Two approaches that time out, each in the log.
    assert_eq!(
        run.of_kind("phase")
            .iter()
            .filter(|e| e.2["from"] == 4 && e.2["to"] == 8)
            .count(),
        2,
        "approach -> retract twice"
    );
    // The detectors did fire on the swinging beam: logged, as latches the task ignored.
    assert!(run.latched_states > 0, "the approaches latch a detector");
    assert!(!run.of_kind("detector_latched").is_empty());
}

#[test]
fn a_ringing_move_under_motor_control_latches_detectors_but_logs_no_contact() {
    let mut c = Config::default();
    c.control.mode = ControlMode::MotorOnly;
    let tick_s = c.simulation.tick_s;
    let mv = JointMove::new([0.0, 0.0], [45f64.to_radians(), 0.0], 1.2, 0.2).unwrap();
    let reference = mv.references(((mv.end_time_s() + 2.0) / tick_s) as usize, tick_s);
    let drive = Drive::Follow {
        reference: &reference,
        mode_switches: &[],
    };
    let run = logged_run(&c, drive, reference.len() as u64, "move.mcap");
    assert!(!touched_anywhere(&run.truth), "nothing to touch");
    assert!(
        run.latched_states > 0,
        "the ringing beam latches the detectors"
    );
    assert!(
        run.of_kind("contact").is_empty(),
        "{:?}",
        run.of_kind("contact")
    );
    assert!(!run.of_kind("detector_latched").is_empty());
}
