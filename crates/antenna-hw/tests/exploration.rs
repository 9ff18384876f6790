//! The exploration task on the twin: taps, time-outs and stops.

use antenna_core::config::{Config, ObjectConfig};
use antenna_core::engine::{Engine, EngineInput};
use antenna_core::exploration::{Phase, StopReason, TapOutcome};
use antenna_hw::Plant;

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
    let mut engine = Engine::new(&c).unwrap();
    let mut plant = Plant::new(c.clone()).unwrap();
    let (_, _, found, result) = plant.run_exploration(&mut engine, 120_000, &[], false);
    result.unwrap();
    assert!(found.finished && found.stop_reason.is_none(), "{found:?}");
    assert!(found.missed.is_empty());
    assert_eq!(found.points.len(), 3);
    let mut heights = Vec::new();
    for (i, p) in found.points.iter().enumerate() {
        assert_eq!(p.tap.index, i);
        assert_eq!(p.tap.outcome, TapOutcome::Touched);
        assert!(p.tap.contact.confident);
        let truth = p.truth.expect("every detection has a contact behind it");
        // Detected within a few milliseconds of the true onset.
        assert!(p.tap.detection_tick - truth.onset_tick <= 5, "{p:?}");
        assert!(
            (p.tap.contact.arc_length_m - truth.arc_length_m).abs() < 0.02,
            "{p:?}"
        );
        for k in 0..3 {
            assert!(
                (p.tap.position_m[k] - truth.point_m[k]).abs() < 0.015,
                "{p:?}"
            );
        }
        assert!(
            (p.tap.position_m[2] - truth.point_m[2]).abs() < 1.5e-3,
            "{p:?}"
        );
        heights.push(truth.point_m[2]);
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
    let mut engine = Engine::new(&c).unwrap();
    let mut plant = Plant::new(c.clone()).unwrap();
    let (_, _, found, result) = plant.run_exploration(&mut engine, 60_000, &[], false);
    result.unwrap();
    assert!(found.finished, "ended in time");
    assert_eq!(engine.task().unwrap().phase(), Phase::Done);
    assert!(found.stop_reason.is_none());
    assert!(found.points.is_empty());
    assert_eq!(found.missed, vec![0, 1]);
    let e = &c.exploration;
    // Position, settle, then per height: a whole sweep, its time-out, a retract (and a step).
    let expected = e.retract_duration_s
        + e.settle_s
        + 2.0 * (e.approach_duration_s + e.approach_timeout_s + e.retract_duration_s)
        + e.step_duration_s;
    let took = found.ticks as f64 * c.simulation.tick_s;
    assert!((took - expected).abs() < 0.05, "{took} s vs {expected} s");
    assert!((plant.frame().encoder_rad[0] - e.start_azimuth_rad).abs() < 5e-3);
}

fn input(plant: &Plant) -> EngineInput {
    plant.frame().engine_input()
}

#[test]
fn an_operator_stop_backs_away_and_ends() {
    let c = config(3);
    let mut engine = Engine::new(&c).unwrap();
    let mut plant = Plant::new(c.clone()).unwrap();
    // Into the first sweep.
    while engine.task().unwrap().phase() != Phase::Approach || plant.frame().encoder_rad[0] < 0.2 {
        let out = engine.step(&input(&plant));
        plant.step_voltage(out.voltage_v).unwrap();
    }
    engine.task_mut().unwrap().stop();
    let mut ticks = 0;
    while !engine.task().unwrap().is_finished() {
        let out = engine.step(&input(&plant));
        plant.step_voltage(out.voltage_v).unwrap();
        ticks += 1;
        assert!(ticks < 5_000, "the stop ends within the retract");
    }
    assert_eq!(engine.task().unwrap().phase(), Phase::Stopped);
    assert_eq!(
        engine.task().unwrap().stop_reason(),
        Some(StopReason::Operator)
    );
    for _ in 0..500 {
        let out = engine.step(&input(&plant));
        plant.step_voltage(out.voltage_v).unwrap();
    }
    assert!((plant.frame().encoder_rad[0] - c.exploration.start_azimuth_rad).abs() < 5e-3);
}

#[test]
fn a_non_finite_sample_stops_the_task_and_the_motors() {
    let c = config(3);
    let mut engine = Engine::new(&c).unwrap();
    let mut plant = Plant::new(c).unwrap();
    for _ in 0..1500 {
        let out = engine.step(&input(&plant));
        plant.step_voltage(out.voltage_v).unwrap();
    }
    let mut bad = input(&plant);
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
