#![allow(dead_code)]
use antenna_core::config::{Config, ObjectConfig, PlantKind};
use antenna_twin::{Plant, PrescribedMotion};

/// The paper's antenna, noise-free.
pub fn quiet_config() -> Config {
    let mut c = Config::default();
    c.sensors.force_torque.noise_enabled = false;
    c
}

pub fn plant(c: Config) -> Plant {
    Plant::new(c).expect("valid configuration")
}

pub fn modal(mut c: Config) -> Plant {
    c.simulation.plant = PlantKind::Modal;
    plant(c)
}

/// Hold the motors where they are.
pub fn hold(t: &Plant) -> PrescribedMotion {
    PrescribedMotion {
        theta_rad: t.truth().theta_rad,
        ..Default::default()
    }
}

/// A smooth (quintic) move of motor `axis` from 0 to `target` in `duration` seconds, at time t.
pub fn quintic(axis: usize, target: f64, duration: f64, t: f64) -> PrescribedMotion {
    let s = (t / duration).clamp(0.0, 1.0);
    let (p, v, a) = if t >= duration {
        (1.0, 0.0, 0.0)
    } else {
        (
            10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5),
            (30.0 * s * s - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / duration,
            (60.0 * s - 180.0 * s * s + 120.0 * s.powi(3)) / (duration * duration),
        )
    };
    let mut m = PrescribedMotion::default();
    m.theta_rad[axis] = target * p;
    m.rate_rad_s[axis] = target * v;
    m.accel_rad_s2[axis] = target * a;
    m
}

pub fn plane(point: [f64; 3], normal: [f64; 3]) -> ObjectConfig {
    ObjectConfig::Plane {
        point_m: point,
        normal,
    }
}

pub fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Run `engine` on `plant` as the bindings and `antenna explore` do: through the session and
/// the runner on a simulated clock, the twin's truth (every signal) recorded beside the states,
/// with the world positions of the points at `points`.
pub fn simulate(
    plant: &mut Plant,
    engine: &mut antenna_core::engine::Engine,
    drive: antenna_hw::session::Drive<'_>,
    max_ticks: Option<u64>,
    points: &[f64],
) -> (antenna_hw::session::Outcome, antenna_twin::TruthRun) {
    let config = plant.config().clone();
    let settings = antenna_hw::session::Settings {
        max_ticks,
        ..antenna_hw::session::Settings::simulated(&config)
    };
    let mut twin = antenna_twin::TruthRecorder::new(
        plant,
        points,
        antenna_twin::Signals::all(),
        max_ticks.unwrap_or(0) as usize,
    )
    .unwrap();
    let outcome = antenna_hw::session::run(
        &mut twin,
        engine,
        drive,
        &settings,
        &std::sync::atomic::AtomicBool::new(false),
        (),
    )
    .unwrap();
    (outcome, twin.finish())
}
