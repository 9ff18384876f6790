//! Analytic results for a uniform clamped-free Euler-Bernoulli beam.
//!
//! These are the references the finite-element twin is tested against, and the mode shape of
//! eq. (9) from which the paper's estimator coefficients (eq. 19) follow.

/// The first roots `beta_k l` of `cos(x) cosh(x) = -1`, refined by Newton's method.
pub fn clamped_free_beta_l(k: usize) -> f64 {
    // Initial guesses: the classical values, then (2k-1) pi / 2 for higher modes.
    let mut x = match k {
        1 => 1.8751,
        2 => 4.6941,
        3 => 7.8548,
        _ => (2.0 * k as f64 - 1.0) * std::f64::consts::FRAC_PI_2,
    };
    for _ in 0..50 {
        // f = cos x cosh x + 1; divide by cosh x to keep it bounded for large x.
        let f = x.cos() + 1.0 / x.cosh();
        let df = -x.sin() - x.tanh() / x.cosh();
        let dx = f / df;
        x -= dx;
        if dx.abs() < 1e-15 {
            break;
        }
    }
    x
}

/// A uniform beam: flexural rigidity, linear density, length.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UniformBeam {
    /// E I (N m^2).
    pub flexural_rigidity: f64,
    /// rho (kg/m).
    pub density: f64,
    /// l (m).
    pub length: f64,
}

impl UniformBeam {
    /// Mass m = rho l (kg).
    pub fn mass(&self) -> f64 {
        self.density * self.length
    }

    /// Inertia about the clamped end, rho l^3 / 3 (kg m^2).
    pub fn base_inertia(&self) -> f64 {
        self.density * self.length.powi(3) / 3.0
    }

    /// Natural frequency of mode k (rad/s): (beta_k l)^2 / l^2 sqrt(EI / rho).
    pub fn natural_frequency(&self, k: usize) -> f64 {
        let bl = clamped_free_beta_l(k);
        bl * bl / (self.length * self.length) * (self.flexural_rigidity / self.density).sqrt()
    }

    /// Mode shape of eq. (9) for mode k at arc length x, with its first and second derivative.
    /// Normalised as in the paper: psi_k(l) = +-2.
    pub fn mode_shape(&self, k: usize, x: f64) -> ModeShapeValue {
        let beta = clamped_free_beta_l(k) / self.length;
        let bl = beta * self.length;
        let a = (bl.sin() - bl.sinh()) / (bl.cos() + bl.cosh());
        let bx = beta * x;
        let (s, sh, c, ch) = (bx.sin(), bx.sinh(), bx.cos(), bx.cosh());
        ModeShapeValue {
            value: a * (s - sh) + c - ch,
            slope: beta * (a * (c - ch) - s - sh),
            curvature: beta * beta * (a * (-s - sh) - c - ch),
        }
    }

    /// Static deflection at x of the cantilever under a uniform load q (N/m), positive along q:
    /// q x^2 (6 l^2 - 4 l x + x^2) / (24 EI).
    pub fn uniform_load_deflection(&self, q: f64, x: f64) -> f64 {
        let l = self.length;
        q * x * x * (6.0 * l * l - 4.0 * l * x + x * x) / (24.0 * self.flexural_rigidity)
    }

    /// Rotational modal inertia of mode k about the clamped end,
    /// J_k = (int rho x psi_k)^2 / int rho psi_k^2 (kg m^2), by Gauss quadrature. A base rotation
    /// theta gives the coupling torque sum_k r_k s^2 / (s^2 + omega_k^2) theta with residues
    /// r_k = omega_k^2 J_k (the form of eq. 2), and sum_k J_k = rho l^3 / 3.
    pub fn rotational_modal_inertia(&self, k: usize) -> f64 {
        let intervals = 400;
        let h = self.length / intervals as f64;
        let gauss = [
            (-(0.6_f64).sqrt(), 5.0 / 9.0),
            (0.0, 8.0 / 9.0),
            ((0.6_f64).sqrt(), 5.0 / 9.0),
        ];
        let (mut first, mut norm) = (0.0, 0.0);
        for i in 0..intervals {
            for (g, w) in gauss {
                let x = h * (i as f64 + 0.5 + 0.5 * g);
                let psi = self.mode_shape(k, x).value;
                first += 0.5 * h * w * self.density * x * psi;
                norm += 0.5 * h * w * self.density * psi * psi;
            }
        }
        first * first / norm
    }

    /// Residue of mode k in the coupling-torque response to a base rotation, omega_k^2 J_k.
    pub fn coupling_residue(&self, k: usize) -> f64 {
        self.natural_frequency(k).powi(2) * self.rotational_modal_inertia(k)
    }

    /// Stiffness of the cantilever against a transverse point load at x: 3 EI / x^3 (N/m).
    pub fn point_load_stiffness(&self, x: f64) -> f64 {
        3.0 * self.flexural_rigidity / x.powi(3)
    }

    /// Tip-deflection coefficient of eq. (11)/(19), psi_1(x) / (EI psi_1''(0)) (m per N m):
    /// the deflection w(x) = -coefficient * Gamma^coup when only mode 1 is present.
    pub fn first_mode_deflection_coefficient(&self, x: f64) -> f64 {
        let at_x = self.mode_shape(1, x);
        let at_base = self.mode_shape(1, 0.0);
        at_x.value / (self.flexural_rigidity * at_base.curvature)
    }
}

/// A mode shape and its first two derivatives at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeShapeValue {
    pub value: f64,
    pub slope: f64,
    pub curvature: f64,
}

/// Least-squares (in log frequency) Young modulus that makes a uniform Euler-Bernoulli beam's
/// first natural frequencies match `target_rad_s`. Frequencies scale with sqrt(E), so
/// log(E) = log(E0) + 2 mean(log(target / omega(E0))).
pub fn calibrate_young_modulus(
    second_moment_m4: f64,
    density: f64,
    length: f64,
    target_rad_s: &[f64],
) -> f64 {
    let reference_e = 100.0e9;
    let beam = UniformBeam {
        flexural_rigidity: reference_e * second_moment_m4,
        density,
        length,
    };
    let mean_log_ratio: f64 = target_rad_s
        .iter()
        .enumerate()
        .map(|(i, w)| (w / beam.natural_frequency(i + 1)).ln())
        .sum::<f64>()
        / target_rad_s.len() as f64;
    reference_e * (2.0 * mean_log_ratio).exp()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paper;

    fn paper_beam(e: f64) -> UniformBeam {
        UniformBeam {
            flexural_rigidity: e * paper::BEAM_SECOND_MOMENT_M4,
            density: paper::BEAM_DENSITY_KG_PER_M,
            length: paper::BEAM_LENGTH_M,
        }
    }

    #[test]
    fn roots_solve_the_frequency_equation() {
        for (k, expected) in [(1, 1.8751), (2, 4.6941), (3, 7.8548), (4, 10.9955)] {
            let x = clamped_free_beta_l(k);
            assert!((x - expected).abs() < 1e-4, "mode {k}: {x}");
            assert!((x.cos() * x.cosh() + 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn paper_notes_frequencies_at_115_gpa() {
        let beam = paper_beam(115e9);
        for (k, w) in [(1, 16.04), (2, 100.6), (3, 281.5)] {
            assert!((beam.natural_frequency(k) - w).abs() / w < 2e-3);
        }
    }

    #[test]
    fn mode_shape_is_clamped_and_free() {
        let beam = paper_beam(115e9);
        for k in 1..=3 {
            let base = beam.mode_shape(k, 0.0);
            assert!(base.value.abs() < 1e-12 && base.slope.abs() < 1e-12);
            // Free end: zero bending moment (curvature).
            let tip = beam.mode_shape(k, beam.length);
            assert!(tip.curvature.abs() < 1e-6 * base.curvature.abs());
            assert!((tip.value.abs() - 2.0).abs() < 1e-9);
        }
    }

    #[test]
    fn eq19_coefficient_is_reproduced() {
        // psi_1(l) / (EI psi_1''(0)) = 3.0258 with Table 1 (the paper prints 3.0253).
        let beam = paper_beam(115e9);
        let c = beam.first_mode_deflection_coefficient(beam.length);
        assert!((c - 3.0258).abs() < 5e-4, "{c}");
        let mid = beam.first_mode_deflection_coefficient(beam.length / 2.0);
        assert!((mid - 1.0273).abs() < 5e-4, "{mid}");
    }

    #[test]
    fn modal_inertias_sum_to_the_rigid_inertia() {
        let beam = paper_beam(115e9);
        let sum: f64 = (1..=12).map(|k| beam.rotational_modal_inertia(k)).sum();
        assert!((sum / beam.base_inertia() - 1.0).abs() < 1e-4, "{sum}");
        // The residues are the same for every mode (a property of the uniform cantilever).
        let r1 = beam.coupling_residue(1);
        for k in 2..=4 {
            assert!((beam.coupling_residue(k) / r1 - 1.0).abs() < 1e-6);
        }
        assert!((r1 - 0.3685).abs() < 1e-3, "{r1}");
    }

    #[test]
    fn calibration_recovers_a_known_modulus() {
        let truth = paper_beam(130e9);
        let targets: Vec<f64> = (1..=3).map(|k| truth.natural_frequency(k)).collect();
        let e = calibrate_young_modulus(
            paper::BEAM_SECOND_MOMENT_M4,
            paper::BEAM_DENSITY_KG_PER_M,
            paper::BEAM_LENGTH_M,
            &targets,
        );
        assert!((e - 130e9).abs() / 130e9 < 1e-12);
    }
}
