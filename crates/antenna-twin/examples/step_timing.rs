//! Wall time per tick of the twin's step, for profiling:
//! `cargo run --release --example step_timing [FiniteElement|Modal|Contact]`.
//! Each figure is the best of five runs (this is for comparing changes on a noisy machine;
//! `python -m antenna bench twin` is the benchmark).
use antenna_core::config::{Config, ObjectConfig, PlantKind};
use antenna_twin::Batch;
use antenna_twin::{Plant, PrescribedMotion, Signals};
use std::time::Instant;

const ROUNDS: usize = 5;

fn main() {
    let only: Option<String> = std::env::args().nth(1);
    for case in ["FiniteElement", "Modal", "Contact"] {
        if only.as_deref().is_some_and(|o| o != case) {
            continue;
        }
        let mut config = Config::default();
        if case == "Modal" {
            config.simulation.plant = PlantKind::Modal;
        }
        let contact = case == "Contact";
        if contact {
            config.objects.push(ObjectConfig::Plane {
                point_m: [0.0, 0.05, 0.0],
                normal: [0.0, -1.0, 0.0],
            });
            config.contact.friction_coefficient = 0.3;
        }
        let ticks = match case {
            "Modal" => 200_000,
            "Contact" => 2_000,
            _ => 20_000,
        };
        let motion = motion(ticks, contact);
        // The batch's rows, built once outside the timing (they are the caller's memory).
        let rows = |f: fn(&PrescribedMotion) -> [f64; 2]| motion.iter().map(f).collect::<Vec<_>>();
        let (theta, rate, accel) = (
            rows(|m| m.theta_rad),
            rows(|m| m.rate_rad_s),
            rows(|m| m.accel_rad_s2),
        );
        let sensors = Signals::only(&["encoder_rad", "force_n", "torque_nm"]).unwrap();
        let mut best = [f64::INFINITY; 3];
        let mut touching = 0;
        for _ in 0..ROUNDS {
            for (slot, signals) in [None, Some(Signals::all()), Some(sensors)]
                .into_iter()
                .enumerate()
            {
                let mut plant = Plant::new(config.clone()).unwrap();
                if contact {
                    press(&mut plant);
                }
                let start = Instant::now();
                match signals {
                    None => {
                        for m in &motion {
                            plant.step_prescribed(*m).unwrap();
                        }
                    }
                    Some(signals) => {
                        let batch = Batch::Prescribed {
                            theta: &theta,
                            rate: &rate,
                            accel: &accel,
                        };
                        let (rec, result) = plant.run(batch, &[], signals);
                        result.unwrap();
                        assert_eq!(rec.ticks, ticks);
                        if let Some(active) = rec.bools.last().filter(|a| !a.is_empty()) {
                            touching = active.iter().filter(|a| **a).count();
                        }
                    }
                }
                best[slot] = best[slot].min(start.elapsed().as_secs_f64() / ticks as f64);
            }
        }
        println!(
            "{case}: {:.3} us per tick stepping (rtf {:.0}); with Plant::run recording every \
             signal {:.3} us (rtf {:.0}), the sensors only {:.3} us (rtf {:.0})",
            best[0] * 1e6,
            1e-3 / best[0],
            best[1] * 1e6,
            1e-3 / best[1],
            best[2] * 1e6,
            1e-3 / best[2],
        );
        if contact {
            println!("  in contact {touching} of {ticks} ticks");
        }
    }
}

/// Rub the tip along the plane (contact), or a slow azimuth swing.
fn motion(ticks: usize, contact: bool) -> Vec<PrescribedMotion> {
    let press = (0.07f64 / 0.98).asin();
    let w = std::f64::consts::PI;
    (0..ticks)
        .map(|k| {
            let x = k as f64 * 1e-3;
            if contact {
                PrescribedMotion {
                    theta_rad: [press, 0.1 * (w * x).sin()],
                    rate_rad_s: [0.0, 0.1 * w * (w * x).cos()],
                    accel_rad_s2: [0.0, -0.1 * w * w * (w * x).sin()],
                }
            } else {
                PrescribedMotion {
                    theta_rad: [0.1 * x.sin(), 0.0],
                    rate_rad_s: [0.1 * x.cos(), 0.0],
                    accel_rad_s2: [-0.1 * x.sin(), 0.0],
                }
            }
        })
        .collect()
}

/// Turn until the rigid tip would be 2 cm into the plane.
fn press(plant: &mut Plant) {
    let press = (0.07f64 / 0.98).asin();
    for k in 0..1500 {
        let s = (k as f64 / 1000.0).min(1.0);
        let m = PrescribedMotion {
            theta_rad: [press * s * s * (3.0 - 2.0 * s), 0.0],
            ..Default::default()
        };
        plant.step_prescribed(m).unwrap();
    }
}
