//! The control system of section 3.2 in closed loop with the 100-element twin, the engine
//! following each reference through the session and the runner: the inner loops' step
//! response, the paper's 45 degree moves, and robustness to a wrong model.

use std::sync::atomic::AtomicBool;

use antenna_core::config::{Config, ControlMode};
use antenna_core::engine::Engine;
use antenna_core::trajectory::{JointMove, ReferenceSample};
use antenna_hw::protocol::state::AntennaState;
use antenna_hw::session::{self, Drive, Settings};
use antenna_twin::{Plant, Recording, SIGNALS_F64, Signals, TruthRecorder};

const TS: f64 = 1e-3;
const DEG45: f64 = std::f64::consts::FRAC_PI_4;
/// Each move starts at 0.2 s and takes 1.2 s (the paper's 45 degrees in 1.2 s).
const MOVE_START_S: f64 = 0.2;
const MOVE_S: f64 = 1.2;

fn signal<'a>(rec: &'a Recording, name: &str) -> &'a [f64] {
    let i = SIGNALS_F64.iter().position(|(n, _)| *n == name).unwrap();
    &rec.f64s[i]
}

/// The engine follows `reference` on `plant` with `switches` (the engine's configuration may
/// differ from the twin's: a wrong model); the states and the twin's truth (row k: tick k).
fn follow(
    plant: &mut Plant,
    engine: &mut Engine,
    engine_config: &Config,
    reference: &[[ReferenceSample; 2]],
    switches: &[(u64, ControlMode)],
) -> (Vec<AntennaState>, Recording) {
    let mut twin = TruthRecorder::new(plant, &[], Signals::all(), reference.len()).unwrap();
    let drive = Drive::Follow {
        reference,
        mode_switches: switches,
    };
    let settings = Settings::simulated(engine_config);
    let outcome = session::run(
        &mut twin,
        engine,
        drive,
        &settings,
        &AtomicBool::new(false),
        (),
    )
    .unwrap();
    assert!(outcome.report.fault.is_none(), "{:?}", outcome.report);
    assert_eq!(outcome.states.len(), reference.len());
    (outcome.states, twin.finish().recording)
}

fn run(config: &Config, reference: &[[ReferenceSample; 2]]) -> (Vec<AntennaState>, Recording) {
    let mut plant = Plant::new(config.clone()).unwrap();
    let mut engine = Engine::holding(config).unwrap();
    follow(&mut plant, &mut engine, config, reference, &[])
}

fn with_mode(mode: ControlMode) -> Config {
    let mut c = Config::default();
    c.control.mode = mode;
    c
}

/// Largest peak-to-peak excursion of any tip coordinate over [from, to] s (mm).
fn tip_peak_to_peak_mm(rec: &Recording, from_s: f64, to_s: f64) -> f64 {
    let tip = signal(rec, "tip_position_m");
    // Row k is the twin at t = k Ts, when the engine read its sensors at tick k.
    let (a, b) = ((from_s / TS) as usize, (to_s / TS) as usize);
    (0..3)
        .map(|d| {
            let xs = (a..b).map(|k| tip[3 * k + d]);
            let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            });
            hi - lo
        })
        .fold(0.0, f64::max)
        * 1e3
}

fn residual_mm(end: [f64; 2], mode: ControlMode) -> f64 {
    let config = with_mode(mode);
    let mv = JointMove::new([0.0, 0.0], end, MOVE_S, MOVE_START_S).unwrap();
    let done = mv.end_time_s();
    let reference = mv.references(((done + 2.1) / TS) as usize, TS);
    let (states, rec) = run(&config, &reference);
    assert!(
        states.iter().all(|s| s.controller_fault[0] == 0),
        "{mode:?} faulted"
    );
    tip_peak_to_peak_mm(&rec, done + 0.3, done + 2.0)
}

#[test]
fn the_inner_loop_step_response_is_m_of_s_with_coulomb_friction_on() {
    // A step small enough not to saturate 1.2 V (the proportional kick alone is a2 * step).
    let step = 0.008;
    for axis in 0..2 {
        let config = with_mode(ControlMode::MotorOnly);
        assert!(config.motors.get(axis).coulomb_friction_v > 0.4);
        let ticks = 400;
        let start = 10;
        let mut reference = vec![[ReferenceSample::default(); 2]; ticks];
        for r in &mut reference[start..] {
            r[axis].position = step;
        }
        let (states, rec) = run(&config, &reference);
        // Bits 1-2 of the fault flags: an actuator saturated.
        assert!(
            states.iter().all(|s| s.fault_flags[0] & 0b110 == 0),
            "the step saturated"
        );
        let theta = signal(&rec, "theta_rad");
        let mut worst: f64 = 0.0;
        // The step is the reference of tick `start`: the motor answers from the tick after.
        for k in start + 1..ticks {
            let t = (k - start) as f64 * TS;
            let m = step * (1.0 - (1.0 + 60.0 * t) * (-60.0 * t).exp());
            worst = worst.max((theta[2 * k + axis] - m).abs());
        }
        assert!(
            worst < 0.02 * step,
            "axis {axis}: {:.2} % of the step",
            100.0 * worst / step
        );
    }
}

#[test]
fn complete_control_leaves_ten_times_less_residual_vibration_than_motor_control() {
    for (name, end) in [
        ("azimuthal", [DEG45, 0.0]),
        ("attitude", [0.0, DEG45]),
        ("combined", [DEG45, DEG45]),
    ] {
        let motor_only = residual_mm(end, ControlMode::MotorOnly);
        let complete = residual_mm(end, ControlMode::Complete);
        assert!(
            motor_only > 10.0 * complete,
            "{name}: motor only {motor_only:.2} mm, complete {complete:.2} mm"
        );
    }
}

/// A 45 degree move of `axis` (during which the friction compensation learns the real
/// friction), then at rest a blow at the tip in that axis's plane: the largest tip
/// deflection from rest in each 0.5 s after the blow (m).
fn envelope_after_a_blow(
    plant_config: &Config,
    controller_config: &Config,
    axis: usize,
) -> Vec<f64> {
    let mut plant = Plant::new(plant_config.clone()).unwrap();
    let mut engine = Engine::holding(controller_config).unwrap();
    let mut end = [0.0; 2];
    end[axis] = DEG45;
    let mv = JointMove::new([0.0, 0.0], end, MOVE_S, MOVE_START_S).unwrap();
    let blow_tick = 2500;
    let reference = mv.references(blow_tick, TS);
    follow(&mut plant, &mut engine, controller_config, &reference, &[]);
    let rest = plant.truth().tip_deflection_m[axis];
    plant
        .apply_impulse(axis, plant_config.beam.length_m, 4e-4)
        .unwrap();
    // The same engine holds on, through the blow and the decay.
    let hold = vec![mv.sample(10.0); 4000];
    let (_, rec) = follow(&mut plant, &mut engine, controller_config, &hold, &[]);
    let d = signal(&rec, "tip_deflection_m");
    (0..8)
        .map(|w| {
            (w * 500..(w + 1) * 500)
                .map(|k| (d[2 * k + axis] - rest).abs())
                .fold(0.0, f64::max)
        })
        .collect()
}

#[test]
fn the_loop_stays_stable_with_a_wrong_beam_and_wrong_friction() {
    let mut nominal = with_mode(ControlMode::Complete);
    // The blow rings the higher modes, whose base torque the runtime's conservative deflection
    // bound reads as up to 10 cm on a softer beam: its cut is not what this test is about.
    nominal.exploration.max_deflection = 0.5;
    let mut cases: Vec<(&str, Config)> = Vec::new();
    for (name, factor) in [("E -20 %", 0.8), ("E +20 %", 1.2)] {
        let mut c = nominal.clone();
        c.beam.young_modulus_pa *= factor;
        cases.push((name, c));
    }
    for (name, factor) in [("rho -20 %", 0.8), ("rho +20 %", 1.2)] {
        let mut c = nominal.clone();
        c.beam.density_kg_per_m *= factor;
        cases.push((name, c));
    }
    for (name, factor) in [("Coulomb -50 %", 0.5), ("Coulomb +50 %", 1.5)] {
        let mut c = nominal.clone();
        c.motors.azimuth.coulomb_friction_v *= factor;
        c.motors.attitude.coulomb_friction_v *= factor;
        cases.push((name, c));
    }
    for (name, plant_config) in cases {
        for axis in 0..2 {
            let env = envelope_after_a_blow(&plant_config, &nominal, axis);
            // Struck to about 20 mm, the beam must be back under a tenth of that within 4 s
            // and still decaying: no growing mode, no limit cycle.
            let first = env[0];
            assert!(
                first > 1e-2,
                "{name}: the blow did not deflect the beam ({first})"
            );
            let late = env[5..].iter().fold(0.0, |a: f64, b| a.max(*b));
            assert!(
                env[7] < 0.1 * first && late <= env[3],
                "{name}, axis {axis}: envelope {env:?}"
            );
        }
    }
}

#[test]
fn a_mode_switch_in_the_middle_of_a_move_is_bumpless() {
    let config = with_mode(ControlMode::MotorOnly);
    let mv = JointMove::new([0.0, 0.0], [DEG45, 0.0], MOVE_S, MOVE_START_S).unwrap();
    let reference = mv.references(2500, TS);
    let mut plant = Plant::new(config.clone()).unwrap();
    let mut engine = Engine::holding(&config).unwrap();
    let switches = [(700, ControlMode::Complete), (1400, ControlMode::Integer)];
    let (states, rec) = follow(&mut plant, &mut engine, &config, &reference, &switches);
    assert_eq!(states[699].control_mode[0], 0);
    assert_eq!(states[700].control_mode[0], 1);
    assert_eq!(states[1400].control_mode[0], 2);
    // The motor reference moves as smoothly across the switches as elsewhere in the move.
    let step =
        |k: usize| (states[k].motor_reference_rad[0] - states[k - 1].motor_reference_rad[0]).abs();
    let typical = (600..700).map(step).fold(0.0, f64::max);
    for s in [700, 1400] {
        let jump = (s..s + 5).map(step).fold(0.0, f64::max);
        assert!(
            jump < 2.0 * typical + 2e-4,
            "switch at {s}: {jump} vs {typical}"
        );
    }
    assert!(
        states
            .iter()
            .all(|s| s.voltage_v.iter().all(|v| v.abs() < 1.2)),
        "a switch saturated a motor"
    );
    assert!(signal(&rec, "theta_rad").iter().all(|x| x.is_finite()));
}
