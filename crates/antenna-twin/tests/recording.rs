//! Recording a batch: selected signals, the ground truth computed on demand, and bad batches.

use antenna_core::config::{Config, ObjectConfig, PlantKind};
use antenna_twin::{Batch, Recording};
use antenna_twin::{Plant, SIGNALS_F64, Signals, TwinError};

/// A swing of both motors, with a plane in the way of the azimuth motor, so that the
/// recording has contacts, a moving tip and changing attitude.
fn swing(ticks: usize) -> [Vec<[f64; 2]>; 3] {
    let w = 2.0 * std::f64::consts::PI * 0.5;
    let t = |k: usize| (k + 1) as f64 * 1e-3;
    [
        (0..ticks)
            .map(|k| [0.3 * (w * t(k)).sin(), 0.2 * (w * t(k)).sin()])
            .collect(),
        (0..ticks)
            .map(|k| [0.3 * w * (w * t(k)).cos(), 0.2 * w * (w * t(k)).cos()])
            .collect(),
        (0..ticks)
            .map(|k| {
                [
                    -0.3 * w * w * (w * t(k)).sin(),
                    -0.2 * w * w * (w * t(k)).sin(),
                ]
            })
            .collect(),
    ]
}

fn run(plant: PlantKind, signals: Signals) -> Recording {
    let mut config = Config::default();
    config.simulation.plant = plant;
    config.objects.push(ObjectConfig::Plane {
        point_m: [0.0, 0.2, 0.0],
        normal: [0.0, -1.0, 0.0],
    });
    let mut twin = Plant::new(config).unwrap();
    let [theta, rate, accel] = swing(1500);
    let batch = Batch::Prescribed {
        theta: &theta,
        rate: &rate,
        accel: &accel,
    };
    let (rec, result) = twin.run(batch, &[0.49], signals);
    result.unwrap();
    rec
}

#[test]
fn a_selection_records_the_same_bits_as_a_full_recording() {
    for plant in [PlantKind::Modal, PlantKind::FiniteElement] {
        let all = run(plant, Signals::all());
        let contact = SIGNALS_F64
            .iter()
            .position(|(n, _)| *n == "contact_force_n");
        assert!(
            all.f64s[contact.unwrap()].iter().any(|f| *f != 0.0),
            "{plant:?}: the swing must touch the plane"
        );
        // Without the world-frame tip (computed on demand), and with it.
        for names in [
            &["torque_nm", "tip_deflection_m", "contact_point_m"][..],
            &["tip_angles_rad", "force_n"][..],
        ] {
            let some = run(plant, Signals::only(names).unwrap());
            assert_eq!(some.ticks, all.ticks);
            for name in names {
                let (a, b) = (
                    all.f64_signal(name).unwrap(),
                    some.f64_signal(name).unwrap(),
                );
                assert_eq!(a.len(), b.len());
                assert!(
                    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{plant:?} {name}"
                );
            }
            assert!(some.f64_signal("encoder_rad").is_none());
            assert_eq!(some.point_positions_m, all.point_positions_m);
        }
    }
}

#[test]
fn the_truth_on_demand_is_the_tip_of_the_recorded_state() {
    // tip_position_m comes from truth() after each tick; it must be the tip's world position,
    // which point_position computes by its own quadrature (equal to well under a micron).
    let rec = run(PlantKind::FiniteElement, Signals::all());
    let tips = rec.f64_signal("tip_position_m").unwrap();
    let angles = rec.f64_signal("tip_angles_rad").unwrap();
    let mut config = Config::default();
    config.objects.push(ObjectConfig::Plane {
        point_m: [0.0, 0.2, 0.0],
        normal: [0.0, -1.0, 0.0],
    });
    let mut twin = Plant::new(config).unwrap();
    let l = twin.config().beam.length_m;
    let [theta, rate, accel] = swing(1500);
    for k in 0..1500 {
        let (one, two, three) = (&theta[k..=k], &rate[k..=k], &accel[k..=k]);
        let batch = Batch::Prescribed {
            theta: one,
            rate: two,
            accel: three,
        };
        twin.run(batch, &[], Signals::only(&["tick"]).unwrap())
            .1
            .unwrap();
        let p = twin.point_position(l).unwrap();
        for i in 0..3 {
            assert!((tips[3 * k + i] - p[i]).abs() < 1e-7, "tick {k}");
        }
        let truth = twin.truth();
        assert_eq!(truth.tip_position_m[0].to_bits(), tips[3 * k].to_bits());
        let phi1 = truth.tip_position_m[1].atan2(truth.tip_position_m[0]);
        assert_eq!(phi1.to_bits(), angles[2 * k].to_bits());
    }
}

#[test]
fn bad_batches_and_unknown_signals_are_refused() {
    let mut twin = Plant::new(Config::default()).unwrap();
    let rows = vec![[0.0; 2]; 3];
    let batch = Batch::Prescribed {
        theta: &rows,
        rate: &rows[..2],
        accel: &rows,
    };
    let (rec, result) = twin.run(batch, &[], Signals::all());
    assert_eq!(
        result,
        Err(TwinError::UnequalLengths {
            angles: 3,
            rates: 2,
            accelerations: 3
        })
    );
    assert_eq!(rec.ticks, 0);
    assert_eq!(twin.truth().tick, 0);
    let err = Signals::only(&["torque"]).unwrap_err().to_string();
    assert!(
        err.contains("'torque'") && err.contains("torque_nm"),
        "{err}"
    );
}

#[test]
fn points_read_in_one_pass_along_the_beam_are_each_points_own_position_bit_for_bit() {
    for plant in [PlantKind::Modal, PlantKind::FiniteElement] {
        let mut config = Config::default();
        config.simulation.plant = plant;
        let length = config.beam.length_m;
        let mut twin = Plant::new(config).unwrap();
        let [theta, rate, accel] = swing(400);
        let batch = Batch::Prescribed {
            theta: &theta,
            rate: &rate,
            accel: &accel,
        };
        twin.run(batch, &[], Signals::truth()).1.unwrap();
        // Ascending, with repeats, the base, the tip and points on and between the segments'
        // bounds; then the same unordered (taken point by point).
        let mut ascending: Vec<f64> = (0..=20).map(|i| length * i as f64 / 20.0).collect();
        ascending.extend([0.0, 0.1234, 0.1234, length / 3.0, length]);
        ascending.sort_by(f64::total_cmp);
        let mut unordered = ascending.clone();
        unordered.reverse();
        for points in [&ascending, &unordered] {
            let mut out = vec![[f64::NAN; 3]; points.len()];
            twin.point_positions(points, &mut out).unwrap();
            for (s, p) in points.iter().zip(&out) {
                assert_eq!(*p, twin.point_position(*s).unwrap(), "{plant:?} at {s}");
            }
        }
        // The beam is bent and turned: the points are not on a straight line from the base.
        let tip = twin.point_position(length).unwrap();
        assert!(tip[1].abs() > 1e-3 || tip[2].abs() > 1e-3);
        assert!(matches!(
            twin.point_positions(&[0.1, f64::NAN], &mut [[0.0; 3]; 2]),
            Err(TwinError::NonFiniteArcLength(_))
        ));
    }
}
