//! Contact details (friction, onset and release, boxes), limit switches and small meshes.

mod common;

use antenna_core::config::ObjectConfig;
use antenna_core::hardware::Divergence;
use antenna_twin::{PrescribedMotion, TwinError};
use common::*;

#[test]
fn friction_opposes_the_slip_and_never_exceeds_mu_times_the_normal_force() {
    let mu = 0.3;
    let mut opposing = 0;
    let mut moving = 0;
    for (truth, _) in drag(mu) {
        let (force, rate) = (truth.contact.force_n, truth.theta_rate_rad_s[1]);
        let normal = force[1].abs();
        let tangential = force[2];
        assert!(
            tangential.abs() <= mu * normal * 1.05 + 1e-9,
            "{tangential} > mu {normal}"
        );
        // The tip moves along +Z when theta2 increases; friction must push it back.
        if rate.abs() > 0.05 {
            moving += 1;
            if tangential * rate < 0.0 {
                opposing += 1;
            }
        }
    }
    assert!(moving > 500);
    assert!(
        opposing as f64 > 0.95 * moving as f64,
        "{opposing} of {moving}"
    );
    // Without friction the force is normal to the plane.
    for (truth, _) in drag(0.0) {
        let force = truth.contact.force_n;
        assert!(force[2].abs() < 1e-9 && force[0].abs() < 1e-9);
    }
}

#[test]
fn contact_onset_is_recorded_once_and_cleared_on_release() {
    let mut c = quiet_config();
    c.objects.push(ObjectConfig::Box {
        center_m: [0.7, 0.25, 0.0],
        half_extents_m: [0.05, 0.05, 0.3],
        yaw_rad: 0.0,
        pitch_rad: 0.0,
    });
    let mut t = plant(c);
    let mut onsets = Vec::new();
    let mut was_active = false;
    // Swing into the box and back out.
    for k in 1..=4000 {
        let time = k as f64 * 1e-3;
        let out = quintic(0, 0.45, 1.5, time);
        let back = quintic(0, -0.45, 1.5, time - 2.0);
        let m = PrescribedMotion {
            theta_rad: [out.theta_rad[0] + back.theta_rad[0], 0.0],
            rate_rad_s: [out.rate_rad_s[0] + back.rate_rad_s[0], 0.0],
            accel_rad_s2: [out.accel_rad_s2[0] + back.accel_rad_s2[0], 0.0],
        };
        t.step_prescribed(m).unwrap();
        let contact = t.truth().contact;
        if contact.active && !was_active {
            onsets.push(contact.onset_tick.expect("an active contact has an onset"));
            assert_eq!(
                contact.onset_tick,
                Some(t.truth().tick),
                "onset is the first tick in contact"
            );
            assert_eq!(contact.object, 0);
            // The box's face at y = 0.2 holds the beam: the contact point lies on it.
            assert!(
                (contact.point_m[1] - (0.2 - 1e-3)).abs() < 2e-3,
                "{:?}",
                contact.point_m
            );
        }
        if !contact.active {
            assert_eq!(contact.onset_tick, None);
        }
        was_active = contact.active;
    }
    assert!(
        !onsets.is_empty() && !was_active,
        "touched the box and left it"
    );
}

#[test]
fn limit_switches_close_at_the_end_of_travel() {
    let mut c = quiet_config();
    c.motors.azimuth.limit_max_rad = 0.3;
    let mut t = plant(c);
    let mut closed_at = None;
    for k in 1..=1500 {
        t.step_prescribed(quintic(0, 0.5, 1.2, k as f64 * 1e-3))
            .unwrap();
        let f = *t.frame();
        if f.limit_switches.azimuth_max && closed_at.is_none() {
            closed_at = Some(t.truth().theta_rad[0]);
        }
        assert!(!f.limit_switches.azimuth_min && !f.limit_switches.attitude_max);
    }
    let angle = closed_at.expect("the azimuth max switch closed");
    assert!((0.3..0.31).contains(&angle), "{angle}");
}

#[test]
fn coarse_meshes_build_and_run() {
    for elements in [1, 2, 3, 7] {
        let mut c = quiet_config();
        c.simulation.elements = elements;
        c.objects.push(plane([0.0, 0.2, 0.0], [0.0, -1.0, 0.0]));
        let mut t = plant(c);
        for k in 0..800 {
            t.step_voltage([if k < 300 { 0.7 } else { 0.0 }, 0.5])
                .unwrap();
        }
        let truth = t.truth();
        assert!(
            truth.tip_position_m.iter().all(|x| x.is_finite()),
            "{elements} elements"
        );
        assert!(t.natural_frequencies()[0] > 0.0);
    }
}

#[test]
fn a_beam_pushed_beyond_the_linear_model_stops_the_twin_cleanly() {
    let mut c = quiet_config();
    c.simulation.gravity_m_s2 = 0.0;
    let mut t = plant(c);
    let q = t.tip_load_deflection(0, 0.7).unwrap();
    let zeros = vec![0.0; q.len()];
    // A 0.7 N tip load bends this beam about 1.7 m: meaningless for a linear model.
    let err = t.set_deflection(0, &q, &zeros).unwrap_err();
    let TwinError::Diverged {
        tick: 0,
        cause: Divergence::Deflection {
            deflection_m,
            limit_m,
        },
    } = err
    else {
        panic!("not a stop beyond the linear model: {err}");
    };
    assert!(deflection_m > 1.5 && limit_m == 0.49, "{err}");
    assert!(err.to_string().contains("beyond the linear beam model"));
    let again = t.step_voltage([0.0, 0.0]).unwrap_err();
    assert_eq!(again, err, "stays stopped, with the same cause");
    t.reset();
    t.step_voltage([0.0, 0.0]).unwrap();
}

/// Per tick: in contact, contact force, sensor torque, onset tick, substeps.
type Sample = (bool, [f64; 3], [f64; 3], Option<u64>, usize);

/// Press the tip on a plane, rub it, and lift it off; the contact forces and the sensor's
/// wrench with adaptive steps (one step per tick while the contact set lasts) against always
/// substepping.
#[test]
fn adaptive_contact_steps_agree_with_substepping_and_resolve_the_events() {
    let run = |adaptive: bool| {
        let mut c = quiet_config();
        c.simulation.adaptive_contact_steps = adaptive;
        c.contact.friction_coefficient = 0.3;
        c.objects.push(plane([0.0, 0.05, 0.0], [0.0, -1.0, 0.0]));
        let mut t = plant(c);
        let press = (0.07f64 / 0.98).asin();
        let mut out = Vec::new();
        for k in 1..=5000 {
            let time = k as f64 * 1e-3;
            let on = quintic(0, press, 1.0, time);
            let off = quintic(0, -press, 1.0, time - 3.5);
            let w = std::f64::consts::PI;
            let rub = if (1.5..3.5).contains(&time) {
                0.05 * (w * (time - 1.5)).sin()
            } else {
                0.0
            };
            let rub_rate = if (1.5..3.5).contains(&time) {
                0.05 * w * (w * (time - 1.5)).cos()
            } else {
                0.0
            };
            let rub_accel = if (1.5..3.5).contains(&time) {
                -0.05 * w * w * (w * (time - 1.5)).sin()
            } else {
                0.0
            };
            let m = PrescribedMotion {
                theta_rad: [on.theta_rad[0] + off.theta_rad[0], rub],
                rate_rad_s: [on.rate_rad_s[0] + off.rate_rad_s[0], rub_rate],
                accel_rad_s2: [on.accel_rad_s2[0] + off.accel_rad_s2[0], rub_accel],
            };
            t.step_prescribed(m).unwrap();
            let tr = t.truth();
            out.push((
                tr.contact.active,
                tr.contact.force_n,
                tr.wrench.torque_nm,
                tr.contact.onset_tick,
                tr.substeps,
            ));
        }
        out
    };
    let (fast, fine) = (run(true), run(false));
    let onset = |r: &[Sample]| r.iter().position(|x| x.0).unwrap();
    let release = |r: &[Sample]| r.iter().rposition(|x| x.0).unwrap();
    // The events fall on the same ticks.
    assert_eq!(onset(&fast), onset(&fine));
    assert!((release(&fast) as i64 - release(&fine) as i64).abs() <= 1);
    // The adaptive run really took whole ticks most of the time it was in contact.
    let whole = fast.iter().filter(|x| x.0 && x.4 == 1).count();
    let touching = fast.iter().filter(|x| x.0).count();
    assert!(
        whole as f64 > 0.9 * touching as f64,
        "{whole} of {touching}"
    );
    // While the tip rubs on the plane (after the impact's bounces have died out), the sensor's
    // wrench and the contact force agree to a small fraction of their range. (Through the
    // bounces themselves the two runs part a little, as any two integrations of an impact do.)
    let rubbing = 1800..3400;
    let diff = |a: [f64; 3], b: [f64; 3]| norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]]);
    let torque_scale = fine[rubbing.clone()]
        .iter()
        .map(|x| norm(x.2))
        .fold(0.0, f64::max);
    let force_scale = fine[rubbing.clone()]
        .iter()
        .map(|x| norm(x.1))
        .fold(0.0, f64::max);
    let torque_worst = rubbing
        .clone()
        .map(|k| diff(fast[k].2, fine[k].2))
        .fold(0.0, f64::max);
    // The beam lies along X here: the contact's force across the rod is its Y and Z parts...
    let across = |f: [f64; 3]| [0.0, f[1], f[2]];
    let force_worst = rubbing
        .clone()
        .map(|k| diff(across(fast[k].1), across(fine[k].1)))
        .fold(0.0, f64::max);
    // ...and along it, friction whose stuck stretch carries its history: where the rub turns,
    // the cross-section's slip stops and the rod's part of the cone opens, and steps of 1 and
    // 0.25 ms sample that history apart. Both runs keep it within the cone, mu N, and agree
    // within the cone's width.
    let mu = 0.3;
    for k in rubbing.clone() {
        for run in [&fast, &fine] {
            let f = run[k].1;
            assert!(f[0].abs() <= mu * norm(across(f)) * 1.05, "tick {k}: {f:?}");
        }
        assert!(
            (fast[k].1[0] - fine[k].1[0]).abs() < mu * force_scale,
            "tick {k}: along the rod {} and {}",
            fast[k].1[0],
            fine[k].1[0]
        );
    }
    eprintln!(
        "rubbing: torque {torque_worst:.2e} of {torque_scale:.2e}, force {force_worst:.2e} of {force_scale:.2e}"
    );
    assert!(
        torque_worst < 0.02 * torque_scale,
        "torque differs by {torque_worst} of {torque_scale}"
    );
    // The contact force itself carries the penalty spring's own fast mode (near 3000 rad/s,
    // far above the sensor's Nyquist frequency), which only substeps resolve.
    assert!(
        force_worst < 0.1 * force_scale,
        "force differs by {force_worst} of {force_scale}"
    );
}

#[test]
fn a_bounce_shorter_than_a_tick_is_kept_in_the_truth_with_its_point() {
    // The beam swung hard into a vertical post at up to about 2 rad/s, on a contact as stiff as
    // Hertz's for the rod on steel: its bounces last a fraction of a millisecond, some begin
    // and end within one tick.
    let mut c = quiet_config();
    c.contact.stiffness_n_per_m = 4e5;
    let (post_radius, reach, azimuth): (f64, f64, f64) = (0.02, 0.74, 0.3);
    c.objects.push(ObjectConfig::Cylinder {
        base_m: [reach * azimuth.cos(), reach * azimuth.sin(), -0.5],
        axis: [0.0, 0.0, 1.0],
        radius_m: post_radius,
        length_m: 1.0,
    });
    let mut t = plant(c.clone());
    let mut brief = Vec::new();
    let mut lasting = 0;
    for k in 1..=800 {
        t.step_prescribed(quintic(0, 0.45, 0.4, k as f64 * 1e-3))
            .unwrap();
        let truth = t.truth();
        let contact = truth.contact;
        if contact.active {
            lasting += 1;
        } else if let Some(onset) = contact.onset_tick {
            // Only a contact that began in this very tick is reported inactive.
            assert_eq!(onset, truth.tick, "{contact:?}");
            brief.push(contact);
        }
    }
    assert!(lasting > 0, "the beam rests on the post in the end");
    assert!(!brief.is_empty(), "the impact bounces within a tick");
    for contact in &brief {
        assert_eq!(contact.object, 0);
        assert_eq!(contact.force_n, [0.0; 3]);
        // The point is on the post's surface, one beam radius out (the beam's centre line).
        let p = contact.point_m;
        let (dx, dy) = (p[0] - reach * azimuth.cos(), p[1] - reach * azimuth.sin());
        let from_axis = dx.hypot(dy);
        let expected = post_radius + c.beam.radius_m;
        assert!(
            (from_axis - expected).abs() < 1e-3,
            "{from_axis} for {expected}"
        );
    }
}
