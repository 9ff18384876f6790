#![allow(dead_code)]
use antenna_core::config::{Config, ObjectConfig, PlantKind};
use antenna_twin::{GroundTruth, Plant, PrescribedMotion};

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

/// Press the tip on the plane y = 0.05 (normal -Y), then drag it up and down with the attitude
/// motor; returns the truth of each tick of the drag, and the beam's direction at the contact
/// (world frame, unit).
pub fn drag(mu: f64) -> Vec<(GroundTruth, [f64; 3])> {
    let mut c = quiet_config();
    c.contact.friction_coefficient = mu;
    c.objects.push(plane([0.0, 0.05, 0.0], [0.0, -1.0, 0.0]));
    let mut t = plant(c);
    let press = (0.07f64 / 0.98).asin();
    for k in 1..=1500 {
        let mut m = quintic(0, press, 1.0, k as f64 * 1e-3);
        m.theta_rad[1] = 0.0;
        t.step_prescribed(m).unwrap();
    }
    let mut out = Vec::new();
    let w = std::f64::consts::PI;
    for k in 1..=2000 {
        let x = k as f64 * 1e-3;
        let m = PrescribedMotion {
            theta_rad: [press, 0.05 * (w * x).sin()],
            rate_rad_s: [0.0, 0.05 * w * (w * x).cos()],
            accel_rad_s2: [0.0, -0.05 * w * w * (w * x).sin()],
        };
        t.step_prescribed(m).unwrap();
        let truth = t.truth();
        assert!(truth.contact.active, "the tip stays on the plane");
        let s = truth.contact.arc_length_m;
        let (ahead, behind) = (
            t.point_position(s).unwrap(),
            t.point_position(s - 1e-4).unwrap(),
        );
        let rod = [0, 1, 2].map(|i| ahead[i] - behind[i]);
        let length = norm(rod);
        out.push((truth, rod.map(|x| x / length)));
    }
    out
}
