//! The exploration task on the twin, through the session and the runner as on the robot:
//! taps, time-outs and stops.

mod common;

use antenna_core::config::{Config, ObjectConfig};
use antenna_core::engine::Engine;
use antenna_core::exploration::{Phase, StopReason, TapOutcome};
use antenna_hw::protocol::command::{AntennaCommand, kind};
use antenna_hw::runtime::{
    RunEnd, RunnerConfig, SafetyMonitor, SimulatedClock, Source, Step, TimingStats, run,
};
use antenna_hw::session::Drive;
use antenna_twin::Plant;
use common::simulate;

const ARC_M: f64 = 0.74;
const AZIMUTH_RAD: f64 = 0.4;

/// A vertical cylinder whose surface the beam's line meets at ARC_M and AZIMUTH_RAD.
fn cylinder() -> ObjectConfig {
    let r = 0.03;
    let (s, c) = AZIMUTH_RAD.sin_cos();
    ObjectConfig::Cylinder {
        base_m: [ARC_M * c - r * s, ARC_M * s + r * c, -0.2],
        axis: [0.0, 0.0, 1.0],
        radius_m: r,
        length_m: 0.4,
    }
}

fn config(points: usize) -> Config {
    let mut c = Config::default();
    c.exploration.points = points;
    c
}

#[test]
fn each_height_is_tapped_once_and_its_point_estimated() {
    let mut c = config(3);
    c.objects.push(cylinder());
    let mut engine = Engine::holding(&c).unwrap();
    let mut plant = Plant::new(c.clone()).unwrap();
    let (outcome, truth) = simulate(&mut plant, &mut engine, Drive::Explore, Some(120_000), &[]);
    let report = &outcome.report;
    assert_eq!(report.end, RunEnd::SourceDone, "{report:?}");
    assert!(report.fault.is_none() && report.task_finished, "{report:?}");
    let task = engine.task().unwrap();
    assert!(task.stop_reason().is_none() && task.missed().is_empty());
    assert_eq!(outcome.taps.len(), 3);
    let mut heights = Vec::new();
    for (i, tap) in outcome.taps.iter().enumerate() {
        assert_eq!(tap.index, i);
        assert_eq!(tap.outcome, TapOutcome::Touched);
        assert!(tap.contact.confident);
        let contact = truth
            .contact_before(tap.detection_tick)
            .expect("every detection has a contact behind it");
        // Detected within a few milliseconds of the true onset.
        assert!(tap.detection_tick - contact.onset_tick <= 5, "{tap:?}");
        assert!(
            (tap.contact.arc_length_m - contact.arc_length_m).abs() < 0.02,
            "{tap:?}"
        );
        for k in 0..3 {
            assert!(
                (tap.position_m[k] - contact.point_m[k]).abs() < 0.015,
                "{tap:?}"
            );
        }
        assert!(
            (tap.position_m[2] - contact.point_m[2]).abs() < 1.5e-3,
            "{tap:?}"
        );
        heights.push(contact.point_m[2]);
    }
    // The attitude steps land the taps a height step apart at the contact.
    for w in heights.windows(2) {
        assert!(
            (w[1] - w[0] - c.exploration.height_step_m).abs() < 1.5e-3,
            "{heights:?}"
        );
    }
    // Back at the start azimuth.
    assert!((plant.frame().encoder_rad[0] - c.exploration.start_azimuth_rad).abs() < 5e-3);
}

#[test]
fn an_approach_that_never_touches_times_out_and_the_task_goes_on() {
    let c = config(2);
    let mut engine = Engine::holding(&c).unwrap();
    let mut plant = Plant::new(c.clone()).unwrap();
    let (outcome, _) = simulate(&mut plant, &mut engine, Drive::Explore, Some(60_000), &[]);
    assert_eq!(outcome.report.end, RunEnd::SourceDone, "ended in time");
    let task = engine.task().unwrap();
    assert_eq!(task.phase(), Phase::Done);
    assert!(task.stop_reason().is_none());
    assert!(outcome.taps.is_empty());
    assert_eq!(task.missed(), [0, 1]);
    let e = &c.exploration;
    // Position, settle, then per height: a whole sweep, its time-out, a retract (and a step).
    let expected = e.retract_duration_s
        + e.settle_s
        + 2.0 * (e.approach_duration_s + e.approach_timeout_s + e.retract_duration_s)
        + e.step_duration_s;
    let took = outcome.report.timing.ticks as f64 * c.simulation.tick_s;
    assert!((took - expected).abs() < 0.05, "{took} s vs {expected} s");
    assert!((plant.frame().encoder_rad[0] - e.start_azimuth_rad).abs() < 5e-3);
}

/// An operator who stops the task once the first sweep is under way (at 0.2 rad).
struct StopInTheSweep {
    stopped_at: Option<u64>,
}

impl Source for StopInTheSweep {
    fn before_step(&mut self, step: &mut Step<'_>) {
        let sweeping = step
            .engine()
            .task()
            .is_some_and(|t| t.phase() == Phase::Approach);
        if self.stopped_at.is_none() && sweeping && step.frame().encoder_rad[0] >= 0.2 {
            step.command(&AntennaCommand::new(kind::STOP_TASK, 7))
                .unwrap();
            self.stopped_at = Some(step.index());
        }
    }
    fn done(&self, engine: &Engine) -> bool {
        engine.task().is_some_and(|t| t.is_finished())
    }
}

#[test]
fn an_operator_stop_backs_away_and_ends() {
    let c = config(3);
    let mut engine = Engine::new(&c).unwrap();
    let mut plant = Plant::new(c.clone()).unwrap();
    let mut operator = StopInTheSweep { stopped_at: None };
    let mut states = antenna_hw::session::StateLog::default();
    let report = run(
        &mut plant,
        &mut engine,
        &mut SimulatedClock::new(),
        &RunnerConfig::new(c.simulation.tick_s, Some(60_000), 100),
        &SafetyMonitor::new(&c),
        &TimingStats::new(),
        &std::sync::atomic::AtomicBool::new(false),
        &mut operator,
        &mut states,
    );
    let stopped_at = operator.stopped_at.expect("the sweep reached 0.2 rad") as usize;
    let task = engine.task().unwrap();
    assert_eq!(task.phase(), Phase::Stopped);
    assert_eq!(task.stop_reason(), Some(StopReason::Operator));
    assert_eq!(report.end, RunEnd::SourceDone);
    assert!(
        report.timing.ticks as usize - stopped_at < 5_000,
        "the stop ends within the retract"
    );
    // The tick's state carries the command, accepted.
    let s = &states.states[stopped_at];
    assert_eq!(
        (s.command_kind[0], s.command_refusal[0], s.command_id[0]),
        (4, 0, 7)
    );
    // The task backed away to the start azimuth (its reference), and the beam follows.
    let last = states.states.last().unwrap();
    assert!((last.reference_rad[0] - c.exploration.start_azimuth_rad).abs() < 1e-9);
    assert!((last.encoder_rad[0] - c.exploration.start_azimuth_rad).abs() < 0.02);
}

#[test]
fn a_non_finite_sample_stops_the_task_and_the_motors() {
    let c = config(3);
    let mut engine = Engine::holding(&c).unwrap();
    let mut plant = Plant::new(c).unwrap();
    simulate(&mut plant, &mut engine, Drive::Explore, Some(1500), &[]);
    let mut bad = plant.frame().engine_input();
    bad.torque_nm[1] = f64::NAN;
    let out = engine.step(&bad);
    assert_eq!(out.task.unwrap().phase, Phase::Stopped);
    assert_eq!(
        engine.task().unwrap().stop_reason(),
        Some(StopReason::SensorFault)
    );
    assert_eq!(out.voltage_v, [0.0, 0.0]);
    assert!(out.control.fault.is_some());
    // It stays stopped on good samples after.
    bad.tick += 1;
    bad.torque_nm[1] = 0.02;
    let out = engine.step(&bad);
    assert_eq!(out.task.unwrap().phase, Phase::Stopped);
    assert_eq!(out.voltage_v, [0.0, 0.0]);
}
