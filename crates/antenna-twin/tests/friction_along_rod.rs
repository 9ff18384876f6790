//! Friction along the rod: as the beam bends against an object its material point at the
//! contact slides toward the base (the foreshortening outruns the turn of the deflected point),
//! and the object's friction pulls it back along the rod. The pull reaches the sensor through
//! the base, along X', and eq. (18) reads it as force without torque: x_c = a / sqrt(1 + mu^2)
//! while the contact slides. Where the contact stops sliding it sticks and keeps its pull.

mod common;

use antenna_core::config::{Config, ObjectConfig};
use antenna_twin::{GroundTruth, PrescribedMotion};
use common::*;
use nalgebra::Vector3;

const POST_AZIMUTH_RAD: f64 = 0.3;
const POST_RADIUS_M: f64 = 0.02;
const CONTACT_ARC_M: f64 = 0.74;
/// How far the push goes past the touch at the contact (m): a force of about 0.03 N.
const PUSH_M: f64 = 0.06;

/// A vertical post the horizontal beam meets at `CONTACT_ARC_M`, and the azimuth of the touch.
fn post(config: &Config) -> (ObjectConfig, f64) {
    let (s, c) = POST_AZIMUTH_RAD.sin_cos();
    let object = ObjectConfig::Cylinder {
        base_m: [CONTACT_ARC_M * c, CONTACT_ARC_M * s, -0.5],
        axis: [0.0, 0.0, 1.0],
        radius_m: POST_RADIUS_M,
        length_m: 1.0,
    };
    let touch = POST_AZIMUTH_RAD - (POST_RADIUS_M + config.beam.radius_m) / CONTACT_ARC_M;
    (object, touch)
}

/// One tick of the push: the contact's force along the rod and across it (N), eq. (18) on the
/// noise-free wrench (m), and where the push is.
#[derive(Debug, Clone, Copy)]
struct Sample {
    time_s: f64,
    along: f64,
    across: f64,
    eq18_m: f64,
    active: bool,
}

fn sample(config: &Config, truth: &GroundTruth, rod: Vector3<f64>) -> Sample {
    let force = Vector3::from(truth.contact.force_n);
    let along = force.dot(&rod);
    // Eq. (18) with the gravity terms of section 4.3 (attitude 0 here).
    let (m, g, l) = (
        config.beam.mass_kg(),
        config.simulation.gravity_m_s2,
        config.beam.length_m,
    );
    let (s2, c2) = truth.theta_rad[1].sin_cos();
    let w = &truth.wrench;
    let f = Vector3::from(w.force_n) - Vector3::new(-m * g * s2, 0.0, -m * g * c2);
    let t = Vector3::from(w.torque_nm) - Vector3::new(0.0, 0.5 * m * g * l * c2, 0.0);
    Sample {
        time_s: truth.time_s,
        along,
        across: (force - along * rod).norm(),
        eq18_m: t.norm() / f.norm(),
        active: truth.contact.active,
    }
}

/// A quintic from `from` to `to` over `duration` s, `time` s after its start.
fn turn(from: f64, to: f64, duration: f64, time: f64) -> PrescribedMotion {
    let m = quintic(0, to - from, duration, time);
    PrescribedMotion {
        theta_rad: [from + m.theta_rad[0], 0.0],
        ..m
    }
}

/// Bring the horizontal beam to rest a millimetre short of the post (4 s: the move's ringing
/// fades), push it `PUSH_M` past the touch over 3 s, hold it there for 2 s, then turn back
/// to the touch over 3 s. The times below are from the push's start.
fn push_hold_release(mu: f64) -> (Config, Vec<Sample>) {
    let mut c = quiet_config();
    c.contact.friction_coefficient = mu;
    let (object, touch) = post(&c);
    c.objects.push(object);
    let mut t = plant(c.clone());
    let short = touch - 0.001 / CONTACT_ARC_M;
    let pushed = touch + PUSH_M / CONTACT_ARC_M;
    for k in 1..=4000 {
        t.step_prescribed(turn(0.0, short, 2.0, k as f64 * 1e-3))
            .unwrap();
    }
    let mut out = Vec::new();
    for k in 1..=8000 {
        let time = k as f64 * 1e-3;
        let m = if time <= 5.0 {
            turn(short, pushed, 3.0, time)
        } else {
            turn(pushed, touch, 3.0, time - 5.0)
        };
        t.step_prescribed(m).unwrap();
        let truth = t.truth();
        // The rod's direction at the contact (world frame).
        let s = truth.contact.arc_length_m;
        let ahead = Vector3::from(t.point_position(s + 1e-4).unwrap());
        let behind = Vector3::from(t.point_position(s - 1e-4).unwrap());
        let mut got = sample(&c, &truth, (ahead - behind).normalize());
        got.time_s = time;
        out.push(got);
    }
    (c, out)
}

fn during(samples: &[Sample], from_s: f64, to_s: f64) -> impl Iterator<Item = &Sample> {
    samples
        .iter()
        .filter(move |s| s.time_s >= from_s && s.time_s <= to_s)
}

#[test]
fn a_sliding_contact_pulls_along_the_rod_by_mu_times_its_normal_force() {
    let mu = 0.3;
    let (_, samples) = push_hold_release(mu);
    // The middle of the push: the contact slides toward the base, friction pulls outward.
    let pushing: Vec<_> = during(&samples, 1.0, 2.6).collect();
    assert!(
        pushing.iter().all(|s| s.active),
        "the beam rests on the post"
    );
    for s in &pushing {
        assert!(
            (s.along - mu * s.across).abs() < 0.02 * mu * s.across,
            "t {}: along {} for mu N = {}",
            s.time_s,
            s.along,
            mu * s.across
        );
    }
    // The middle of the return: the contact slides outward, and the pull turns into a push.
    let releasing: Vec<_> = during(&samples, 5.3, 7.0).collect();
    for s in &releasing {
        assert!(s.active);
        assert!(
            (s.along + mu * s.across).abs() < 0.02 * mu * s.across,
            "t {}: along {} for -mu N = {}",
            s.time_s,
            s.along,
            -mu * s.across
        );
    }
}

#[test]
fn a_contact_that_stops_sliding_sticks_and_keeps_its_pull_within_the_cone() {
    let mu = 0.3;
    let (_, samples) = push_hold_release(mu);
    // The hold: the motor stands still for 2 s while the pressed beam rings on the post.
    let held: Vec<_> = during(&samples, 3.0, 5.0).collect();
    for s in &held {
        assert!(s.active);
        // (A percent for the rod direction this test takes from the shape around the point.)
        assert!(s.along.abs() <= mu * s.across * 1.01, "{s:?}");
    }
    // The ringing slides the point back and forth by micrometres, which relaxes the stuck pull
    // but keeps it on the pulling side on the whole; a friction of the slip speed alone would
    // follow the ringing's sign, about zero on the whole.
    let mean = held.iter().map(|s| s.along / (mu * s.across)).sum::<f64>() / held.len() as f64;
    assert!(mean > 0.1, "the stuck pull, over mu N: {mean}");
    // Without friction, nothing acts along the rod (the normal force is perpendicular to it).
    let (_, frictionless) = push_hold_release(0.0);
    for s in frictionless.iter().filter(|s| s.active) {
        // (The normal is taken where a substep starts, the rod here where it ends: 0.5 %.)
        assert!(s.along.abs() < 5e-3 * s.across, "{s:?}");
    }
}

#[test]
fn friction_along_the_rod_shortens_eq_18s_contact_point_by_one_over_sqrt_of_one_plus_mu_squared() {
    let mu = 0.3;
    let (_, with) = push_hold_release(mu);
    let (_, without) = push_hold_release(0.0);
    let mean = |s: &[Sample]| {
        let v: Vec<f64> = during(s, 1.0, 2.6).map(|s| s.eq18_m).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (x_mu, x_0) = (mean(&with), mean(&without));
    // Without friction eq. (18) finds the contact (the push is quasi-static)...
    assert!((x_0 - CONTACT_ARC_M).abs() < 0.01, "x_c {x_0}");
    // ...with it, the force grows by sqrt(1 + mu^2) (the pull is perpendicular to the normal
    // force), and the torque by the pull's own moment, whose lever is of the order of the
    // deflection (60 mm at most on 0.74 m): within 2 % of the force's growth.
    let expected = 1.0 / (1.0 + mu * mu).sqrt();
    let ratio = x_mu / x_0;
    assert!(
        ratio > expected - 1e-3 && ratio < expected + 0.02,
        "x_c {x_mu} / {x_0} = {ratio}, expected {expected} + up to 0.02"
    );
}
