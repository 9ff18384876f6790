//! A step of the twin allocates nothing, in free motion and in contact; nor do the core's
//! blocks stepped on it (a control tick, an estimation tick, the engine with its task).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::*;

struct Counting;
thread_local! {
    // Per thread: the test harness runs tests on parallel threads.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(|a| a.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steps_do_not_allocate() {
    let mut c = quiet_config();
    c.contact.friction_coefficient = 0.3;
    c.sensors.force_torque.noise_enabled = true;
    c.sensors.force_torque.band_noise_std_nm = 0.001;
    c.objects
        .push(antenna_core::config::ObjectConfig::Cylinder {
            base_m: [0.6, 0.1, -0.3],
            axis: [0.0, 0.0, 1.0],
            radius_m: 0.02,
            length_m: 0.6,
        });
    for mut t in [plant(c.clone()), modal(c)] {
        let before = allocations();
        let mut touched = false;
        for k in 0..1500 {
            t.step_voltage([if k < 400 { 0.9 } else { 0.0 }, 0.0])
                .unwrap();
            touched |= t.truth().contact.active;
        }
        // Imposed motion into a lasting contact: whole-tick steps, backups and restores.
        let start = t.truth().theta_rad;
        for k in 1..=1500 {
            let s = (k as f64 / 1000.0).min(1.0);
            // From wherever the voltages left it to 0.16 rad: about 2 cm into the cylinder's side.
            let theta = start[0] + (0.16 - start[0]) * s * s * (3.0 - 2.0 * s);
            t.step_prescribed(antenna_twin::PrescribedMotion {
                theta_rad: [theta, 0.0],
                ..Default::default()
            })
            .unwrap();
            touched |= t.truth().contact.active;
        }
        let after = allocations();
        assert!(touched, "the run must include contact");
        assert_eq!(after - before, 0, "allocations during steps");
    }
}

#[test]
fn a_control_tick_does_not_allocate() {
    use antenna_core::config::{Config, ControlMode, FractionalMethod};
    use antenna_core::control::{ControlInput, Controller};
    use antenna_core::trajectory::JointMove;
    for method in [
        FractionalMethod::Oustaloup,
        FractionalMethod::GrunwaldLetnikov,
    ] {
        let mut config = Config::default();
        config.control.fractional_method = method;
        let mut controller = Controller::new(&config).unwrap();
        let mut t = plant(config);
        let mv = JointMove::new([0.0, 0.0], [0.5, 0.3], 1.2, 0.1).unwrap();
        let before = allocations();
        for k in 0..1500 {
            if k == 700 {
                controller.set_mode(ControlMode::Integer);
            }
            let frame = t.frame();
            let input = ControlInput {
                reference: mv.sample(k as f64 * 1e-3),
                encoder_rad: frame.encoder_rad,
                coupling_torque_nm: antenna_core::frames::coupling_torques(&frame.wrench.torque_nm),
            };
            let out = controller.step(&input);
            t.step_voltage(out.voltage_v).unwrap();
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "allocations during control ticks ({method:?})"
        );
    }
}

#[test]
fn an_estimation_tick_does_not_allocate() {
    use antenna_core::config::Config;
    use antenna_core::estimation::contact::{ContactDetector, DetectorInput, DetectorSettings};
    use antenna_core::estimation::position::BeamPositionEstimator;
    let config = Config::default();
    let estimator = BeamPositionEstimator::first_mode(&config.beam, 0.008).unwrap();
    let mut detector = ContactDetector::new(DetectorSettings::paper(
        config.beam.mass_kg(),
        config.beam.length_m,
        9.81,
        1e-3,
    ))
    .unwrap();
    let mut t = plant(config);
    let frame = *t.frame();
    let input = |f: &antenna_core::hardware::SensorFrame| DetectorInput {
        tick: f.tick,
        encoder_rad: f.encoder_rad,
        torque_nm: f.wrench.torque_nm,
        force_n: f.wrench.force_n,
    };
    detector.start_at(&input(&frame));
    let before = allocations();
    let mut fired = 0;
    for k in 0..1000 {
        t.step_voltage([if k < 300 { 0.8 } else { 0.0 }, 0.0])
            .unwrap();
        let f = *t.frame();
        let gamma = antenna_core::frames::coupling_torques(&f.wrench.torque_nm);
        let tip = estimator.estimate(0.98, f.encoder_rad, gamma).unwrap();
        assert!(tip.position_m.iter().all(|x| x.is_finite()));
        fired += detector
            .step(&input(&f))
            .fired
            .iter()
            .filter(|x| **x)
            .count();
    }
    assert_eq!(
        allocations() - before,
        0,
        "allocations during estimation ticks"
    );
    // The voltage step is a violent free movement: the detectors see it (there is no object).
    assert!(fired > 0);
}

#[test]
fn an_engine_tick_with_its_exploration_task_does_not_allocate() {
    use antenna_core::config::{Config, ObjectConfig};
    use antenna_core::engine::Engine;
    let mut config = Config::default();
    config.exploration.points = 2;
    config.exploration.hold_average_s = 0.5;
    config.objects.push(ObjectConfig::Cylinder {
        base_m: [0.67, 0.32, -0.2],
        axis: [0.0, 0.0, 1.0],
        radius_m: 0.03,
        length_m: 0.4,
    });
    let mut engine = Engine::new(&config).unwrap();
    let mut t = plant(config);
    let before = allocations();
    let mut phases = [false; 12];
    for _ in 0..12_000 {
        let f = *t.frame();
        let out = engine.step(&f.engine_input());
        phases[out.task.unwrap().phase.code() as usize] = true;
        t.step_voltage(out.voltage_v).unwrap();
    }
    let after = allocations();
    assert_eq!(after - before, 0, "allocations during engine ticks");
    // The ticks went through every phase of a tap, so each was counted.
    let seen = phases.iter().filter(|&&p| p).count();
    assert!(seen >= 9, "phases seen: {phases:?}");
}

#[test]
fn an_engine_tick_that_recognises_an_object_does_not_allocate() {
    use antenna_core::config::{Config, Goal, ObjectConfig};
    use antenna_core::engine::Engine;
    use antenna_core::exploration::Phase;
    let mut config = Config::default();
    config.exploration.goal = Goal::Recognize;
    config.exploration.hold_average_s = 0.38;
    config.exploration.hold_settle_s = 0.0;
    config.exploration.settle_s = 0.3;
    config.objects.push(ObjectConfig::Cylinder {
        base_m: [0.55, 0.2, -0.2],
        axis: [0.0, 0.0, 1.0],
        radius_m: 0.03,
        length_m: 0.4,
    });
    let mut engine = Engine::new(&config).unwrap();
    let mut t = plant(config);
    let before = allocations();
    let mut phases = [false; Phase::ALL.len()];
    for _ in 0..25_000 {
        let f = *t.frame();
        let out = engine.step(&f.engine_input());
        phases[out.task.unwrap().phase.code() as usize] = true;
        t.step_voltage(out.voltage_v).unwrap();
    }
    let after = allocations();
    assert_eq!(after - before, 0, "allocations during engine ticks");
    // The recogniser fitted and planned between taps: it found the object and moved on.
    let task = engine.task().unwrap();
    let r = task.recognizer().unwrap();
    assert!(r.recognition().taps >= 2, "{:?}", r.recognition());
    assert!(phases[Phase::Transit.code() as usize] && phases[Phase::Press.code() as usize]);
}
