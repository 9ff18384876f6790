//! A point mass at the tip (`beam.tip_mass_kg`) against the analytic cantilever with a tip
//! mass: its frequency equation, its static sag, and the sensor's gravity wrench.

mod common;

use antenna_core::config::PlantKind;
use common::*;

/// The roots beta l of the clamped beam with a tip mass of ratio `r` = m_tip / (rho l):
/// 1 + cos(x) cosh(x) + r x (cos(x) sinh(x) - sin(x) cosh(x)) = 0, by bisection in each
/// bracket of the first `n` roots.
fn tip_mass_beta_l(r: f64, n: usize) -> Vec<f64> {
    let f = |x: f64| 1.0 + x.cos() * x.cosh() + r * x * (x.cos() * x.sinh() - x.sin() * x.cosh());
    let mut roots = Vec::new();
    let (mut a, step) = (0.1, 1e-3);
    while roots.len() < n {
        let b = a + step;
        if f(a).signum() != f(b).signum() {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if f(lo).signum() == f(mid).signum() {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            roots.push(0.5 * (lo + hi));
        }
        a = b;
    }
    roots
}

#[test]
fn a_tip_mass_lowers_the_modes_as_the_frequency_equation_says() {
    let mut c = quiet_config();
    c.beam.tip_mass_kg = 0.002;
    let r = c.beam.tip_mass_kg / c.beam.mass_kg();
    let (l, ei, rho) = (
        c.beam.length_m,
        c.beam.flexural_rigidity(),
        c.beam.density_kg_per_m,
    );
    let f = plant(c.clone()).natural_frequencies();
    let bare = plant(quiet_config()).natural_frequencies();
    for (k, x) in tip_mass_beta_l(r, 3).iter().enumerate() {
        let exact = (x / l).powi(2) * (ei / rho).sqrt();
        assert!(
            ((f[k] - exact) / exact).abs() < 1e-3,
            "mode {k}: {} vs {exact}",
            f[k]
        );
        assert!(f[k] < bare[k], "mode {k}: a tip mass lowers it");
        // The outer loop's plant (beam theory with the tip mass) solves the same equation.
        let theory = c.beam.with_tip_mass().natural_frequency(k + 1);
        assert!(
            ((theory - exact) / exact).abs() < 1e-12,
            "mode {k}: {theory}"
        );
    }
    // Without a tip mass the equation is the bare cantilever's (beta_1 l = 1.8751).
    assert!((tip_mass_beta_l(0.0, 1)[0] - 1.875_104).abs() < 1e-5);
}

#[test]
fn a_tip_mass_sags_the_beam_and_weighs_on_the_sensor() {
    let mut c = quiet_config();
    c.beam.tip_mass_kg = 0.002;
    let t = plant(c.clone());
    let g = c.simulation.gravity_m_s2;
    let (l, ei) = (c.beam.length_m, c.beam.flexural_rigidity());
    let (q, p) = (c.beam.density_kg_per_m * g, c.beam.tip_mass_kg * g);
    let sag = -(q * l.powi(4) / (8.0 * ei) + p * l.powi(3) / (3.0 * ei));
    let tip = t.truth().tip_deflection_m[1];
    assert!(((tip - sag) / sag).abs() < 5e-3, "tip {tip} vs {sag}");
    let moment = q * l * l / 2.0 + p * l;
    let w = t.truth().wrench;
    assert!(
        ((w.torque_nm[1] - moment) / moment).abs() < 5e-3,
        "{} vs {moment}",
        w.torque_nm[1]
    );
    assert!((t.truth().coupling_torque_nm[1] - moment).abs() < 5e-3 * moment);
    assert!((w.force_n[2] + (c.beam.mass_kg() + c.beam.tip_mass_kg) * g).abs() < 1e-9);
    // The engine's gravity torque (the controller's compensation, the detectors') is the
    // same moment.
    assert!((c.beam.weight_moment_nm(g) - moment).abs() < 1e-12 * moment);
}

#[test]
fn the_modal_plant_refuses_a_tip_mass_by_its_key() {
    let mut c = quiet_config();
    c.beam.tip_mass_kg = 0.002;
    c.simulation.plant = PlantKind::Modal;
    let err = c.validate().unwrap_err();
    assert_eq!(err.key, "beam.tip_mass_kg");
    c.simulation.plant = PlantKind::FiniteElement;
    c.beam.tip_mass_kg = -1e-3;
    assert_eq!(c.validate().unwrap_err().key, "beam.tip_mass_kg");
    c.beam.tip_mass_kg = f64::NAN;
    assert_eq!(c.validate().unwrap_err().key, "beam.tip_mass_kg");
}
