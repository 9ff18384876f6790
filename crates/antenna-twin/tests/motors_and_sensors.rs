//! Motors (eq. 1, Table 2), sensors, determinism and bad input.

mod common;

use antenna_core::config::Config;
use antenna_core::hardware::{Hardware, HardwareError, MotorCommand};
use antenna_twin::{Plant, PrescribedMotion, TickInputError, TwinError};
use common::*;

#[test]
fn coulomb_friction_sticks_below_the_friction_voltage_and_moves_above() {
    let c = quiet_config();
    let coulomb = c.motors.azimuth.coulomb_friction_v;
    // Below: not a single encoder count in a second.
    let mut t = plant(c.clone());
    for _ in 0..1000 {
        t.step_voltage([0.9 * coulomb, 0.0]).unwrap();
    }
    assert_eq!(t.truth().theta_rad[0], 0.0);
    assert!(t.truth().motor_stuck[0]);
    // Above: it moves. Over 20 ms (a twentieth of mode 1's period) the flexible beam has not
    // followed yet, so the motor accelerates between the rigid-beam bound
    // n K (V - V_c) / (n^2 J + J_beam) and the bare-motor bound n K (V - V_c) / (n^2 J).
    let volts = 1.5 * coulomb;
    let mut t = plant(c.clone());
    let m = &c.motors.azimuth;
    let n = m.gear_ratio;
    let torque = n * m.gain_nm_per_v * (volts - coulomb);
    let rigid = torque / (n * n * m.rotor_inertia_kg_m2 + c.beam.uniform().base_inertia());
    let bare = torque / (n * n * m.rotor_inertia_kg_m2);
    for _ in 0..20 {
        t.step_voltage([volts, 0.0]).unwrap();
    }
    let theta = t.truth().theta_rad[0];
    let travel = |a: f64| 0.5 * a * 0.02_f64.powi(2);
    assert!(!t.truth().motor_stuck[0]);
    assert!(
        theta > travel(rigid) && theta < travel(bare),
        "theta {theta} not in [{}, {}]",
        travel(rigid),
        travel(bare)
    );
    // Releasing the voltage: friction stops it and it sticks again.
    for _ in 0..2000 {
        t.step_voltage([0.0, 0.0]).unwrap();
    }
    assert!(t.truth().motor_stuck[0]);
    assert_eq!(t.truth().theta_rate_rad_s[0], 0.0);
}

#[test]
fn attitude_motor_holds_the_beam_against_gravity_and_voltage_saturates() {
    let c = quiet_config();
    let mut t = plant(c.clone());
    for _ in 0..200 {
        t.step_voltage([0.0, 0.0]).unwrap();
    }
    assert_eq!(
        t.truth().theta_rad[1],
        0.0,
        "gravity torque is below the Coulomb torque"
    );
    t.step_voltage([5.0, -5.0]).unwrap();
    assert_eq!(
        t.truth().voltage_v,
        [
            c.motors.azimuth.saturation_v,
            -c.motors.attitude.saturation_v
        ]
    );
    assert_eq!(t.truth().voltage_saturated, [true, true]);
}

#[test]
fn a_voltage_driven_move_obeys_the_motor_equation_with_the_beams_coupling_torque() {
    // Eq. (1) seen from the beam side, n^2 J theta'' + n^2 v theta' = n K V - friction - Gamma_1,
    // checked tick by tick against the beam's own momentum balance (which gives Gamma_1).
    let c = quiet_config();
    let m = &c.motors.azimuth;
    let n = m.gear_ratio;
    let coulomb = n * m.gain_nm_per_v * m.coulomb_friction_v;
    let mut t = plant(c.clone());
    let mut max_deflection: f64 = 0.0;
    let mut checked = 0;
    let mut rate_before = 0.0;
    for k in 0..1500 {
        let v = if k < 150 {
            1.0
        } else if k < 300 {
            -1.0
        } else {
            0.0
        };
        t.step_voltage([v, 0.0]).unwrap();
        let truth = t.truth();
        max_deflection = max_deflection.max(truth.tip_deflection_m[0].abs());
        let rate = truth.theta_rate_rad_s[0];
        // Moving through the whole tick in one direction: kinetic friction is -coulomb sign(rate).
        if rate_before * rate > 0.0 && rate.abs() > 1e-3 {
            let lhs = n * n * m.rotor_inertia_kg_m2 * truth.theta_accel_rad_s2[0]
                + n * n * m.viscous_friction_nm_s_per_rad * rate;
            let rhs = n * m.gain_nm_per_v * truth.voltage_v[0]
                - coulomb * rate.signum()
                - truth.coupling_torque_nm[0];
            assert!((lhs - rhs).abs() < 1e-9, "tick {k}: {lhs} vs {rhs}");
            checked += 1;
        }
        rate_before = rate;
    }
    assert!(checked > 300, "{checked} ticks checked");
    assert!(max_deflection > 1e-3, "{max_deflection}");
    assert!(t.truth().theta_rad[0] > 0.05);
}

#[test]
fn a_motor_left_moving_by_a_prescribed_move_keeps_its_momentum() {
    let mut t = plant(quiet_config());
    for k in 1..=100 {
        let theta = k as f64 * 1e-3;
        t.step_prescribed(PrescribedMotion {
            theta_rad: [theta, 0.0],
            rate_rad_s: [1.0, 0.0],
            accel_rad_s2: [0.0; 2],
        })
        .unwrap();
    }
    assert!(
        !t.truth().motor_stuck[0],
        "a motor turning at 1 rad/s is not stuck"
    );
    t.step_voltage([0.0, 0.0]).unwrap();
    // Friction and viscosity slow it, they do not stop it in one tick.
    let rate = t.truth().theta_rate_rad_s[0];
    assert!(rate > 0.9 && rate < 1.0, "{rate}");
    for _ in 0..2000 {
        t.step_voltage([0.0, 0.0]).unwrap();
    }
    assert!(t.truth().motor_stuck[0] && t.truth().theta_rate_rad_s[0] == 0.0);
}

#[test]
fn encoders_are_quantised_and_the_sensor_has_mini40_resolution() {
    let mut c = Config::default();
    c.simulation.initial_theta_rad = [0.123456, 0.0];
    let t = plant(c.clone());
    let e = t.frame().encoder_rad[0];
    let res = c.sensors.encoder.resolution_rad;
    assert!(((e / res) - (e / res).round()).abs() < 1e-9);
    assert!((e - 0.123456).abs() <= res / 2.0);
    let w = t.frame().wrench;
    for i in 0..3 {
        let r = c.sensors.force_torque.torque_resolution_nm[i];
        assert!(((w.torque_nm[i] / r) - (w.torque_nm[i] / r).round()).abs() < 1e-6);
    }
}

#[test]
fn sensor_noise_has_the_configured_spread_and_band() {
    let mut c = Config::default();
    c.sensors.force_torque.torque_noise_std_nm = [0.0; 3];
    c.sensors.force_torque.band_noise_std_nm = 0.002;
    let mut t = plant(c.clone());
    let truth_y = t.truth().wrench.torque_nm[1];
    let mut samples = Vec::new();
    for _ in 0..20_000 {
        let m = hold(&t);
        t.step_prescribed(m).unwrap();
        samples.push(t.frame().wrench.torque_nm[1] - truth_y);
    }
    let samples = &samples[1000..];
    let mean = samples.iter().sum::<f64>() / samples.len() as f64;
    let std =
        (samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / samples.len() as f64).sqrt();
    assert!((std / 0.002 - 1.0).abs() < 0.15, "band noise std {std}");
    // Band-limited: consecutive samples are strongly correlated (a 65 Hz carrier at 1 kHz).
    let lag1: f64 = samples
        .windows(2)
        .map(|w| (w[0] - mean) * (w[1] - mean))
        .sum::<f64>()
        / samples.len() as f64
        / (std * std);
    let expected = (2.0 * std::f64::consts::PI * 65.0e-3).cos();
    assert!(
        (lag1 - expected).abs() < 0.1,
        "lag-1 correlation {lag1} vs {expected}"
    );
}

#[test]
fn the_same_seed_gives_bit_identical_runs_and_another_seed_differs() {
    let run = |seed: u64| {
        let mut c = Config::default();
        c.sensors.force_torque.seed = seed;
        c.sensors.force_torque.band_noise_std_nm = 0.001;
        c.objects.push(plane([0.0, 0.3, 0.0], [0.0, -1.0, 0.0]));
        let mut t = plant(c);
        let mut out = Vec::new();
        for k in 0..800 {
            t.step_voltage([if k < 300 { 1.0 } else { 0.0 }, 0.2])
                .unwrap();
            let f = t.frame();
            out.extend(
                f.wrench
                    .torque_nm
                    .iter()
                    .chain(&f.wrench.force_n)
                    .chain(&f.encoder_rad)
                    .map(|x| x.to_bits()),
            );
            out.extend(t.truth().tip_position_m.iter().map(|x| x.to_bits()));
        }
        out
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
}

#[test]
fn bad_input_is_refused_without_advancing() {
    let mut t = plant(quiet_config());
    let before = t.truth();
    let err = t
        .write_command(&MotorCommand {
            voltage_v: [f64::NAN, 0.0],
        })
        .unwrap_err();
    assert!(matches!(
        err,
        HardwareError::NonFiniteCommand { index: 0, .. }
    ));
    assert_eq!(
        t.step_voltage([0.0, f64::INFINITY]),
        Err(TwinError::Tick(TickInputError::NonFiniteVoltage {
            index: 1,
            value: f64::INFINITY
        }))
    );
    assert_eq!(t.truth().tick, before.tick);
    let mut c = quiet_config();
    c.beam.length_m = -1.0;
    let err = Plant::new(c).unwrap_err();
    assert!(err.to_string().contains("beam.length_m"), "{err}");
    let mut c = quiet_config();
    c.simulation.elements = 0;
    assert!(
        Plant::new(c)
            .unwrap_err()
            .to_string()
            .contains("simulation.elements")
    );
    let bad_object = antenna_core::config::ObjectConfig::Plane {
        point_m: [0.0; 3],
        normal: [0.0; 3],
    };
    assert!(
        t.add_object(bad_object)
            .unwrap_err()
            .to_string()
            .contains("normal")
    );
}

#[test]
fn modal_plant_matches_the_finite_element_plant_in_slow_motion() {
    let c = quiet_config();
    let mut fem = plant(c.clone());
    let mut modal = modal(c.clone());
    let f = fem.natural_frequencies();
    let m = modal.natural_frequencies();
    for k in 0..3 {
        assert!((f[k] / m[k] - 1.0).abs() < 1e-3);
    }
    // Static sag: three modes carry almost all of it.
    let (a, b) = (
        fem.truth().tip_deflection_m[1],
        modal.truth().tip_deflection_m[1],
    );
    assert!((a / b - 1.0).abs() < 0.01, "{a} vs {b}");
    let mut worst: f64 = 0.0;
    for k in 1..=2000 {
        let mo = quintic(0, 0.785, 1.2, k as f64 * 1e-3);
        fem.step_prescribed(mo).unwrap();
        modal.step_prescribed(mo).unwrap();
        let d = fem.truth().tip_deflection_m[0] - modal.truth().tip_deflection_m[0];
        worst = worst.max(d.abs());
    }
    assert!(worst < 1e-3, "tip deflections differ by {worst} m");
}

#[test]
fn extreme_but_valid_configurations_give_errors_or_clean_stops_not_panics() {
    let cases: [fn(&mut Config); 6] = [
        |c| c.beam.young_modulus_pa = 1e-300,
        |c| c.beam.density_kg_per_m = 1e300,
        |c| c.beam.length_m = 1e-9,
        |c| c.beam.length_m = 1e6,
        |c| c.simulation.tick_s = 1e3,
        |c| c.contact.stiffness_n_per_m = 1e300,
    ];
    for (i, change) in cases.iter().enumerate() {
        let mut c = quiet_config();
        c.objects.push(plane([0.0, 0.01, 0.0], [0.0, -1.0, 0.0]));
        change(&mut c);
        let outcome = std::panic::catch_unwind(move || match Plant::new(c) {
            Err(e) => format!("refused: {e}"),
            Ok(mut t) => {
                for _ in 0..200 {
                    if let Err(e) = t.step_voltage([1.0, 1.0]) {
                        return format!("stopped: {e}");
                    }
                }
                "ran".to_string()
            }
        });
        assert!(outcome.is_ok(), "case {i} panicked");
    }
}

#[test]
fn sensor_bias_shifts_the_readings_and_noise_spreads_them_as_configured() {
    let mut c = Config::default();
    c.sensors.force_torque.force_bias_n = [0.1, -0.2, 0.3];
    c.sensors.force_torque.torque_bias_nm = [0.01, 0.0, -0.02];
    let mut t = plant(c.clone());
    let truth = t.truth().wrench;
    let n = 4000;
    let (mut mean, mut sq) = ([0.0; 6], [0.0; 6]);
    for _ in 0..n {
        let m = hold(&t);
        t.step_prescribed(m).unwrap();
        let w = t.frame().wrench;
        for i in 0..3 {
            let (df, dt) = (
                w.force_n[i] - truth.force_n[i],
                w.torque_nm[i] - truth.torque_nm[i],
            );
            mean[i] += df / n as f64;
            mean[3 + i] += dt / n as f64;
            sq[i] += df * df / n as f64;
            sq[3 + i] += dt * dt / n as f64;
        }
    }
    let ft = &c.sensors.force_torque;
    for i in 0..3 {
        assert!(
            (mean[i] - ft.force_bias_n[i]).abs() < 3e-3,
            "force bias {i}: {}",
            mean[i]
        );
        assert!(
            (mean[3 + i] - ft.torque_bias_nm[i]).abs() < 5e-5,
            "torque bias {i}: {}",
            mean[3 + i]
        );
        let std = (sq[3 + i] - mean[3 + i] * mean[3 + i]).sqrt();
        // White noise plus the quantisation's own (step^2 / 12).
        let expected =
            (ft.torque_noise_std_nm[i].powi(2) + ft.torque_resolution_nm[i].powi(2) / 12.0).sqrt();
        assert!(
            (std / expected - 1.0).abs() < 0.08,
            "torque noise {i}: {std} vs {expected}"
        );
    }
}

#[test]
fn a_tilted_cylinder_pushes_perpendicular_to_its_axis() {
    // The paper tilts its cylinder from 90 to 45 degrees to the horizontal plane of the sweep.
    for tilt_deg in [90.0_f64, 60.0, 45.0] {
        let tilt = tilt_deg.to_radians();
        let mut c = quiet_config();
        c.simulation.gravity_m_s2 = 0.0;
        let axis = [tilt.cos(), 0.0, tilt.sin()];
        // Axis through (0.7, 0.25, 0), tilted in the X-Z plane.
        let base = [0.7 - 0.3 * axis[0], 0.25, -0.3 * axis[2]];
        c.objects
            .push(antenna_core::config::ObjectConfig::Cylinder {
                base_m: base,
                axis,
                radius_m: 0.01,
                length_m: 0.6,
            });
        let mut t = plant(c);
        let mut hit = None;
        for k in 1..=2500 {
            t.step_prescribed(quintic(0, 0.5, 2.0, k as f64 * 1e-3))
                .unwrap();
            if t.truth().contact.active {
                hit = Some(t.truth());
                break;
            }
        }
        let truth = hit.unwrap_or_else(|| panic!("{tilt_deg} degrees: no contact"));
        let f = truth.contact.force_n;
        let along_axis = f[0] * axis[0] + f[1] * axis[1] + f[2] * axis[2];
        assert!(
            along_axis.abs() < 1e-6 * norm(f).max(1e-12),
            "{tilt_deg}: force along the axis {along_axis}"
        );
        assert!(norm(f) > 0.0);
    }
}
