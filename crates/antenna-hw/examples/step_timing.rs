//! Wall time per tick of the twin's step, for profiling:
//! `cargo run --release --example step_timing [FiniteElement|Modal|Contact]`.
use antenna_core::config::{Config, ObjectConfig, PlantKind};
use antenna_hw::twin::{Plant, PrescribedMotion};
use std::time::Instant;

fn main() {
    let only: Option<String> = std::env::args().nth(1);
    for case in ["FiniteElement", "Modal", "Contact"] {
        if only.as_deref().is_some_and(|o| o != case) {
            continue;
        }
        let mut c = Config::default();
        if case == "Modal" {
            c.simulation.plant = PlantKind::Modal;
        }
        let contact = case == "Contact";
        if contact {
            c.objects.push(ObjectConfig::Plane {
                point_m: [0.0, 0.05, 0.0],
                normal: [0.0, -1.0, 0.0],
            });
            c.contact.friction_coefficient = 0.3;
        }
        let mut t = Plant::new(c).unwrap();
        let press = (0.07f64 / 0.98).asin();
        if contact {
            for k in 0..1500 {
                let s = (k as f64 / 1000.0).min(1.0);
                let m = PrescribedMotion {
                    theta_rad: [press * s * s * (3.0 - 2.0 * s), 0.0],
                    ..Default::default()
                };
                t.step_prescribed(m).unwrap();
            }
        }
        let n = match case {
            "Modal" => 400_000,
            "Contact" => 2_000,
            _ => 20_000,
        };
        let mut touching = 0;
        let start = Instant::now();
        for k in 0..n {
            let x = k as f64 * 1e-3;
            let w = std::f64::consts::PI;
            let m = if contact {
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
            };
            t.step_prescribed(m).unwrap();
            touching += t.truth().contact.active as usize;
        }
        let per = start.elapsed().as_secs_f64() / n as f64;
        println!(
            "{case}: {:.2} us per tick, rtf {:.0}, in contact {} of {n} ticks",
            per * 1e6,
            1e-3 / per,
            touching
        );
        if case != "Contact" {
            let plant = if case == "Modal" {
                PlantKind::Modal
            } else {
                PlantKind::FiniteElement
            };
            println!(
                "  with Plant::run and every signal recorded: {:.2} us per tick",
                recorded(plant, n) * 1e6
            );
        }
    }
}

/// Plant::run with full recording, to see the recording's share.
fn recorded(plant: PlantKind, n: usize) -> f64 {
    let mut c = Config::default();
    c.simulation.plant = plant;
    let mut t = Plant::new(c).unwrap();
    let motion: Vec<PrescribedMotion> = (0..n)
        .map(|k| {
            let x = k as f64 * 1e-3;
            PrescribedMotion {
                theta_rad: [0.1 * x.sin(), 0.0],
                rate_rad_s: [0.1 * x.cos(), 0.0],
                accel_rad_s2: [-0.1 * x.sin(), 0.0],
            }
        })
        .collect();
    let start = Instant::now();
    let (rec, result) = t.run(antenna_hw::Batch::Prescribed(&motion), &[]);
    result.unwrap();
    assert_eq!(rec.ticks, n);
    start.elapsed().as_secs_f64() / n as f64
}
