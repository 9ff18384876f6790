//! The sensor's torque about X' (along the beam at its base) is the beam's twist there. A round
//! rod loaded through its centre line carries no twist: an isotropic rod keeps its twisting
//! moment constant along its length, and it is zero at the free tip. These tests derive that
//! torque from the balance of angular momentum of the whole beam, every term written out from
//! the twin's deformed shape, and hold the sensor's reading to it.

mod common;

use antenna_core::config::{Config, ObjectConfig};
use antenna_core::frames;
use antenna_twin::{GroundTruth, Plant, PrescribedMotion};
use common::*;
use nalgebra::Vector3;

/// The Mini40's torque resolution (N m).
const TORQUE_RESOLUTION_NM: f64 = 1.0 / 4000.0;
/// Arc-length intervals of the quadrature along the beam (Simpson's rule: an even number).
const INTERVALS: usize = 400;
/// Where the post stands, in azimuth (rad), and the arc length at which the beam meets it.
const POST_AZIMUTH_RAD: f64 = 0.3;
const POST_RADIUS_M: f64 = 0.02;
const CONTACT_ARC_M: f64 = 0.74;

/// A vertical post the beam meets at `CONTACT_ARC_M` when it swings in azimuth at `attitude`.
fn post(config: &Config, attitude: f64) -> (ObjectConfig, f64) {
    let reach = CONTACT_ARC_M * attitude.cos();
    let (s, c) = POST_AZIMUTH_RAD.sin_cos();
    let height = CONTACT_ARC_M * attitude.sin();
    let object = ObjectConfig::Cylinder {
        base_m: [reach * c, reach * s, height - 0.5],
        axis: [0.0, 0.0, 1.0],
        radius_m: POST_RADIUS_M,
        length_m: 1.0,
    };
    // The azimuth at which the beam's surface touches the post's.
    let touch = POST_AZIMUTH_RAD - (POST_RADIUS_M + config.beam.radius_m) / reach;
    (object, touch)
}

/// Positions (world frame) of the quadrature's points along the beam.
fn shape(t: &Plant) -> Vec<Vector3<f64>> {
    let l = t.config().beam.length_m;
    (0..=INTERVALS)
        .map(|i| Vector3::from(t.point_position(l * i as f64 / INTERVALS as f64).unwrap()))
        .collect()
}

/// Simpson's rule over the beam of a per-point integrand.
fn along_beam(l: f64, values: impl Iterator<Item = f64>) -> f64 {
    let h = l / INTERVALS as f64;
    values
        .enumerate()
        .map(|(i, v)| {
            let w = if i == 0 || i == INTERVALS {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * v
        })
        .sum::<f64>()
        * h
        / 3.0
}

/// The terms of the balance of angular momentum about the base, along X': the moment of the
/// contact force, of gravity on the deflected beam, and of the beam's inertia (d'Alembert, from
/// the second difference of its shape over three ticks).
struct MomentsAboutXPrime {
    contact: f64,
    gravity: f64,
    inertia: f64,
    /// A contact begins or ends within the three ticks: its force, sampled at the ticks, does
    /// not tell the impulse it gave between them.
    contact_changes: bool,
}

/// One tick of a swing: the twin's truth (the sensor's reading without noise is its wrench) and
/// the beam's shape.
#[derive(Clone)]
struct Tick {
    truth: GroundTruth,
    shape: Vec<Vector3<f64>>,
}

/// The moments about X' of the contact force and of gravity at one tick.
fn applied_moments(config: &Config, tick: &Tick) -> (f64, f64) {
    let l = config.beam.length_m;
    let line_density = config.beam.mass_kg() / l;
    let truth = &tick.truth;
    let axis = frames::rotated_to_world(truth.theta_rad[0], truth.theta_rad[1]) * Vector3::x();
    let weight = Vector3::new(0.0, 0.0, -config.simulation.gravity_m_s2 * line_density);
    let contact = if truth.contact.active {
        let p = Vector3::from(truth.contact.point_m);
        axis.dot(&p.cross(&Vector3::from(truth.contact.force_n)))
    } else {
        0.0
    };
    let gravity = along_beam(l, tick.shape.iter().map(|p| axis.dot(&p.cross(&weight))));
    (contact, gravity)
}

/// The balance at the middle of three ticks. The second difference of the shape over them is,
/// in the twin's average-acceleration step, a quarter, a half and a quarter of the three ticks'
/// accelerations times the tick squared; the applied moments are weighted alike, so that a
/// contact force that starts or ends within the two ticks is counted as the step counts it.
fn moments(config: &Config, ticks: [&Tick; 3]) -> MomentsAboutXPrime {
    let (l, tick) = (config.beam.length_m, config.simulation.tick_s);
    let line_density = config.beam.mass_kg() / l;
    let [before, now, after] = ticks;
    let (mut contact, mut gravity) = (0.0, 0.0);
    for (t, w) in ticks.iter().zip([0.25, 0.5, 0.25]) {
        let (c, g) = applied_moments(config, t);
        contact += w * c;
        gravity += w * g;
    }
    let truth = &now.truth;
    let axis = frames::rotated_to_world(truth.theta_rad[0], truth.theta_rad[1]) * Vector3::x();
    let inertia = along_beam(
        l,
        (0..=INTERVALS).map(|i| {
            let accel = (after.shape[i] - 2.0 * now.shape[i] + before.shape[i]) / (tick * tick);
            axis.dot(&now.shape[i].cross(&(-line_density * accel)))
        }),
    );
    let active = ticks.map(|t| t.truth.contact.active);
    MomentsAboutXPrime {
        contact,
        gravity,
        inertia,
        contact_changes: active[0] != active[1] || active[1] != active[2],
    }
}

/// How a swing is run and which of its ticks get the balance written out.
struct Swing {
    attitude: f64,
    mu: f64,
    tick_s: f64,
    seconds: f64,
    /// The balance is taken at the ticks whose azimuth is within this of the touch or past it
    /// (the shape of the whole beam is costly to sample at every tick).
    from_touch_rad: f64,
    /// ...and from this time of the swing on (s)...
    from_s: f64,
    /// ...for at most this many ticks.
    ticks_kept: usize,
}

/// Raise the beam to the attitude, then swing it in azimuth by `azimuth(touch, time)`
/// (`touch`: the azimuth at which it meets the post). Returns each tick's truth, and the terms
/// of the balance at the ticks `swing` keeps.
fn swing(
    swing: &Swing,
    azimuth: impl Fn(f64, f64) -> PrescribedMotion,
) -> (Vec<GroundTruth>, Vec<(Tick, MomentsAboutXPrime)>) {
    let mut c = quiet_config();
    c.contact.friction_coefficient = swing.mu;
    c.simulation.tick_s = swing.tick_s;
    let (object, touch) = post(&c, swing.attitude);
    c.objects.push(object);
    let mut t = plant(c.clone());
    let raise_ticks = (2.5 / swing.tick_s) as usize;
    for k in 1..=raise_ticks {
        t.step_prescribed(quintic(1, swing.attitude, 1.5, k as f64 * swing.tick_s))
            .unwrap();
    }
    let mut truths = Vec::new();
    let mut window: Vec<Tick> = Vec::new();
    let mut balances = Vec::new();
    for k in 1..=(swing.seconds / swing.tick_s) as usize + 1 {
        let m = azimuth(touch, k as f64 * swing.tick_s);
        t.step_prescribed(PrescribedMotion {
            theta_rad: [m.theta_rad[0], swing.attitude],
            rate_rad_s: [m.rate_rad_s[0], 0.0],
            accel_rad_s2: [m.accel_rad_s2[0], 0.0],
        })
        .unwrap();
        let truth = t.truth();
        truths.push(truth);
        let near = truth.theta_rad[0] >= touch - swing.from_touch_rad
            && k as f64 * swing.tick_s >= swing.from_s;
        if !near || balances.len() == swing.ticks_kept {
            window.clear();
            continue;
        }
        window.push(Tick {
            truth,
            shape: shape(&t),
        });
        if window.len() == 3 {
            let terms = moments(&c, [&window[0], &window[1], &window[2]]);
            balances.push((window[1].clone(), terms));
            window.remove(0);
        }
    }
    (truths, balances)
}

/// A slow push: the beam swung into the post over 3 s, 60 mm past the touch at the contact (a
/// force of about 0.03 N), and held there for 2 s.
fn push(touch: f64, time: f64) -> PrescribedMotion {
    quintic(0, touch + 0.06 / CONTACT_ARC_M, 3.0, time)
}

#[test]
fn a_slow_push_on_a_post_twists_nothing_and_the_moments_about_x_prime_cancel() {
    for attitude in [0.0, std::f64::consts::FRAC_PI_4] {
        let pushed = Swing {
            attitude,
            mu: 0.0,
            tick_s: 1e-3,
            seconds: 5.0,
            // The last ticks of the hold.
            from_touch_rad: 1.0,
            from_s: 4.99,
            ticks_kept: 5,
        };
        let (truths, balances) = swing(&pushed, push);
        let (held, terms) = balances.last().unwrap();
        assert!(held.truth.contact.active, "the beam rests on the post");
        // The contact's moment about X' (its force at the sagged contact height) is well above
        // the sensor's resolution...
        assert!(
            terms.contact.abs() > 2.0 * TORQUE_RESOLUTION_NM,
            "attitude {attitude}: contact's moment {}",
            terms.contact
        );
        // ...and gravity on the laterally deflected beam cancels it: the balance of every term
        // leaves no twist for the base to carry.
        let balance = terms.contact + terms.gravity + terms.inertia;
        assert!(
            balance.abs() < 0.02 * terms.contact.abs(),
            "attitude {attitude}: contact {} + gravity {} + inertia {} = {balance}",
            terms.contact,
            terms.gravity,
            terms.inertia
        );
        // The sensor reads that twist: none, at every tick of the swing.
        for truth in &truths {
            let twist = truth.wrench.torque_nm[0];
            assert!(twist.abs() < 1e-12, "attitude {attitude}: {twist}");
        }
    }
}

/// An impact: the beam swung at up to about 0.9 rad/s into the post, and on past the touch.
fn impact(touch: f64, time: f64) -> PrescribedMotion {
    let target = touch + 0.06;
    quintic(0, target, 2.0 * target, time)
}

#[test]
fn an_impact_on_a_post_twists_nothing_while_the_moments_about_x_prime_balance() {
    for attitude in [0.0, std::f64::consts::FRAC_PI_4] {
        // A tick of 0.1 ms, so that the second difference of the shape resolves the impact's
        // accelerations (the contact force changes by half within a millisecond).
        let hit = Swing {
            attitude,
            mu: 0.0,
            tick_s: 1e-4,
            seconds: 1.0,
            from_touch_rad: 0.0,
            from_s: 0.0,
            ticks_kept: 2500,
        };
        let (truths, balances) = swing(&hit, impact);
        assert!(
            truths.iter().any(|t| t.contact.active),
            "the beam hits the post"
        );
        for truth in &truths {
            let twist = truth.wrench.torque_nm[0];
            assert!(twist.abs() < 1e-12, "attitude {attitude}: {twist}");
        }
        // Over the ticks of the impact and of the bounces after it, wherever the contact holds
        // or is absent for the three ticks of the second difference.
        let mut largest_contact: f64 = 0.0;
        for (tick, terms) in &balances {
            if terms.contact_changes {
                continue;
            }
            largest_contact = largest_contact.max(terms.contact.abs());
            let balance = terms.contact + terms.gravity + terms.inertia;
            assert!(
                balance.abs() < 0.1 * terms.contact.abs() + 0.2 * TORQUE_RESOLUTION_NM,
                "attitude {attitude}, tick {}: contact {} + gravity {} + inertia {} = {balance}",
                tick.truth.tick,
                terms.contact,
                terms.gravity,
                terms.inertia
            );
        }
        assert!(
            largest_contact > 10.0 * TORQUE_RESOLUTION_NM,
            "attitude {attitude}: {largest_contact}"
        );
    }
}

#[test]
fn friction_on_the_surface_twists_the_beam_by_the_radius_times_the_friction_force() {
    // The tip is pressed on the plane y = 0.05 (toward +Y) and dragged up and down along it:
    // the friction force along Z acts on the beam's surface one radius toward +Y of its centre
    // line, so its couple about X' (nearly X here) is R F_z.
    let mu = 0.3;
    let radius = quiet_config().beam.radius_m;
    let mut largest_twist: f64 = 0.0;
    for (truth, rod) in drag(mu) {
        let twist = truth.wrench.torque_nm[0];
        // The friction along the rod (through the centre line) twists nothing: the force's part
        // across the rod.
        let (force, rod) = (Vector3::from(truth.contact.force_n), Vector3::from(rod));
        let couple = radius * (force - force.dot(&rod) * rod).z;
        // (The rod's direction is taken from the shape around the point: half a percent of the
        // whole force.)
        assert!(
            (twist - couple).abs() <= 0.02 * couple.abs() + 0.005 * radius * force.norm(),
            "twist {twist}, R F_z {couple}"
        );
        // Below the sensor's resolution: the couple is at most mu N R.
        assert!(twist.abs() < TORQUE_RESOLUTION_NM, "{twist}");
        largest_twist = largest_twist.max(twist.abs());
    }
    assert!(
        largest_twist > 1e-6,
        "friction does twist the beam: {largest_twist}"
    );
    for (truth, _) in drag(0.0) {
        assert!(truth.wrench.torque_nm[0].abs() < 1e-12);
    }
}
