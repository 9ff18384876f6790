//! Analytic results for a uniform clamped-free Euler-Bernoulli beam, bare or with a point mass
//! at its tip.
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

/// A uniform clamped-free beam with a point mass at its free end (`beam.tip_mass_kg`; a ball,
/// a sensor, glue), whose rotary inertia is neglected. Without a tip mass every value is the
/// bare [`UniformBeam`]'s, bit for bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TipMassBeam {
    pub rod: UniformBeam,
    /// The point mass (kg).
    pub tip_mass: f64,
}

impl TipMassBeam {
    /// The tip mass over the rod's, m_tip / (rho l).
    pub fn mass_ratio(&self) -> f64 {
        self.tip_mass / self.rod.mass()
    }

    /// Root k of 1 + cos x cosh x + r x (cos x sinh x - sin x cosh x) = 0 (r the mass ratio):
    /// a moment-free tip whose shear force accelerates the mass.
    pub fn beta_l(&self, k: usize) -> f64 {
        let bare = clamped_free_beta_l(k);
        let r = self.mass_ratio();
        if r == 0.0 {
            return bare;
        }
        // Divided by cosh x to stay bounded. Root k lies between the heavy tip's limit
        // (tan x = tanh x: 0, then near (4k - 3) pi / 4) and the bare beam's.
        let f = |x: f64| x.cos() + 1.0 / x.cosh() + r * x * (x.cos() * x.tanh() - x.sin());
        let heavy = if k == 1 {
            1e-9
        } else {
            (4.0 * k as f64 - 3.0) * std::f64::consts::FRAC_PI_4 - 0.05
        };
        let (mut lo, mut hi) = (heavy, bare);
        let sign_lo = f(lo).signum();
        // Bisection: the bracket holds one sign change; it ends at adjacent floats.
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if f(mid).signum() == sign_lo {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Natural frequency of mode k (rad/s): (beta_k l)^2 / l^2 sqrt(EI / rho).
    pub fn natural_frequency(&self, k: usize) -> f64 {
        if self.tip_mass == 0.0 {
            return self.rod.natural_frequency(k);
        }
        let bl = self.beta_l(k);
        bl * bl / (self.rod.length * self.rod.length)
            * (self.rod.flexural_rigidity / self.rod.density).sqrt()
    }

    /// Mode shape k at x, cosh bx - cos bx - s (sinh bx - sin bx) with s = (cosh bl + cos bl) /
    /// (sinh bl + sin bl) from the moment-free tip, unnormalised; with its slope and curvature.
    pub fn mode_shape(&self, k: usize, x: f64) -> ModeShapeValue {
        let beta = self.beta_l(k) / self.rod.length;
        let bl = beta * self.rod.length;
        // cosh y - s sinh y = ((1 - s) e^y + (1 + s) e^-y) / 2, with 1 - s formed without the
        // cancellation of two values near cosh(bl): accurate at every mode.
        let one_minus_s = (bl.sin() - bl.cos() - (-bl).exp()) / (bl.sinh() + bl.sin());
        let s = 1.0 - one_minus_s;
        let y = beta * x;
        let (grow, decay) = (one_minus_s * y.exp(), (1.0 + s) * (-y).exp());
        let (even, odd) = (0.5 * (grow + decay), 0.5 * (grow - decay));
        let (sin, cos) = (y.sin(), y.cos());
        ModeShapeValue {
            value: even - cos + s * sin,
            slope: beta * (odd + sin + s * cos),
            curvature: beta * beta * (even + cos - s * sin),
        }
    }

    /// Inertia about the clamped end, rho l^3 / 3 + m_tip l^2 (kg m^2).
    pub fn base_inertia(&self) -> f64 {
        self.rod.base_inertia() + self.tip_mass * self.rod.length * self.rod.length
    }

    /// Rotational modal inertia of mode k about the clamped end, the tip mass's share included,
    /// J_k = (int rho x psi_k + m_tip l psi_k(l))^2 / (int rho psi_k^2 + m_tip psi_k(l)^2)
    /// (kg m^2), by Gauss quadrature; sum_k J_k is [`Self::base_inertia`].
    pub fn rotational_modal_inertia(&self, k: usize) -> f64 {
        if self.tip_mass == 0.0 {
            return self.rod.rotational_modal_inertia(k);
        }
        let (l, rho) = (self.rod.length, self.rod.density);
        let intervals = 400;
        let h = l / intervals as f64;
        let gauss = [
            (-(0.6_f64).sqrt(), 5.0 / 9.0),
            (0.0, 8.0 / 9.0),
            ((0.6_f64).sqrt(), 5.0 / 9.0),
        ];
        let tip = self.mode_shape(k, l).value;
        let (mut first, mut norm) = (self.tip_mass * l * tip, self.tip_mass * tip * tip);
        for i in 0..intervals {
            for (g, w) in gauss {
                let x = h * (i as f64 + 0.5 + 0.5 * g);
                let psi = self.mode_shape(k, x).value;
                first += 0.5 * h * w * rho * x * psi;
                norm += 0.5 * h * w * rho * psi * psi;
            }
        }
        first * first / norm
    }

    /// Residue of mode k in the coupling-torque response to a base rotation, omega_k^2 J_k.
    pub fn coupling_residue(&self, k: usize) -> f64 {
        self.natural_frequency(k).powi(2) * self.rotational_modal_inertia(k)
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

    fn tip_loaded(ratio: f64) -> TipMassBeam {
        let rod = paper_beam(115e9);
        TipMassBeam {
            rod,
            tip_mass: ratio * rod.mass(),
        }
    }

    #[test]
    fn a_tip_mass_as_heavy_as_the_rod_gives_the_tabulated_roots() {
        // Blevins, Formulas for natural frequency and mode shape, table 8-1 (m_tip = rho l):
        // beta l = 1.24792, 4.03114, 7.13413.
        let beam = tip_loaded(1.0);
        for (k, expected) in [(1, 1.24792), (2, 4.03114), (3, 7.13413)] {
            let x = beam.beta_l(k);
            assert!((x - expected).abs() < 2e-5, "mode {k}: {x}");
            let f = 1.0 + x.cos() * x.cosh() + x * (x.cos() * x.sinh() - x.sin() * x.cosh());
            assert!(f.abs() < 1e-9 * x.cosh(), "mode {k}: residual {f}");
        }
    }

    #[test]
    fn a_tip_loaded_shape_is_clamped_and_moment_free_at_the_tip() {
        let beam = tip_loaded(0.3);
        for k in 1..=6 {
            let base = beam.mode_shape(k, 0.0);
            assert!(
                base.value.abs() < 1e-12 && base.slope.abs() < 1e-12,
                "mode {k}"
            );
            let tip = beam.mode_shape(k, beam.rod.length);
            assert!(
                tip.curvature.abs() < 1e-9 * base.curvature.abs(),
                "mode {k}"
            );
        }
    }

    #[test]
    fn a_tip_loaded_beams_modal_inertias_sum_to_its_inertia_about_the_base() {
        // A base rotation's torque tends to (sum J_k) s^2 at low frequency: the whole inertia.
        for ratio in [0.05, 0.3, 1.0] {
            let beam = tip_loaded(ratio);
            let sum: f64 = (1..=12).map(|k| beam.rotational_modal_inertia(k)).sum();
            let total = beam.base_inertia();
            assert!(
                (sum - total).abs() < 2e-3 * total,
                "ratio {ratio}: {sum} vs {total}"
            );
            // The heavier the tip, the larger the share of the first mode.
            let share = beam.rotational_modal_inertia(1) / total;
            let bare = beam.rod.rotational_modal_inertia(1) / beam.rod.base_inertia();
            assert!(share > bare, "ratio {ratio}: {share} vs {bare}");
        }
    }

    #[test]
    fn without_a_tip_mass_the_tip_loaded_beam_is_the_bare_one_bit_for_bit() {
        let beam = tip_loaded(0.0);
        for k in 1..=4 {
            assert_eq!(beam.beta_l(k), clamped_free_beta_l(k));
            assert_eq!(beam.natural_frequency(k), beam.rod.natural_frequency(k));
            assert_eq!(beam.coupling_residue(k), beam.rod.coupling_residue(k));
        }
        // A light tip mass is a small perturbation of the bare beam, not a jump.
        let light = tip_loaded(1e-9);
        for k in 1..=4 {
            let (w, w0) = (light.natural_frequency(k), beam.natural_frequency(k));
            assert!(w < w0 && (w0 - w) < 1e-7 * w0, "mode {k}");
            let (r, r0) = (light.coupling_residue(k), beam.coupling_residue(k));
            assert!((r - r0).abs() < 1e-6 * r0, "mode {k}: {r} vs {r0}");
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
