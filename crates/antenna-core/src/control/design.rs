//! Frequency-domain design and analysis of the outer loop (section 3.2.2).
//!
//! The loop is `L(s) = G(s) M(s) R(s)` in negative feedback, with `G(s) = Gamma^coup / theta`
//! the modal coupling-torque model of eq. (2), `M(s)` the inner loops' closed loop and `R(s)`
//! the controller of eq. (6)/(7). The tools here:
//! - [`design_eq7`]: for an order alpha, a phase margin and a crossover of the first mode,
//!   the parameters (rho, eta) of eq. (7), in closed form: `rho = 1 / |G M (j wc)|` and
//!   `alpha atan(eta)` the phase the controller must take away;
//! - [`analyse`]: every gain crossover and its phase margin (the angular distance of
//!   `L(j wc)` from -1), the spillover condition `|L| < 1` above the second zero |z2| of G,
//!   the smallest return difference `min |1 + L|`, the number of encirclements of -1, and
//!   the closed-loop poles of the vibration modes (Newton on the exact fractional-order
//!   characteristic equation);
//! - [`integer_equivalent`]: the alpha = 1 controller with the same phase margin and
//!   crossover of the first mode, the paper's comparison.

use std::f64::consts::PI;

use nalgebra::Complex;

use crate::config::Config;
use crate::fractional::{FractionalError, FractionalLag};
use crate::lti::{LtiError, TransferFunction, poly};
use crate::paper::{EQ2_DENOMINATORS, EQ2_MODES, IdentifiedMode};

/// Why no controller was designed, with the values that were asked for.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DesignError {
    #[error("outer-loop design: order must be in (0, 2], got {order}")]
    Order { order: f64 },
    #[error("outer-loop design: phase margin must be in (0, 180) degrees, got {phase_margin_deg}")]
    PhaseMargin { phase_margin_deg: f64 },
    #[error("outer-loop design: crossover must be positive, got {crossover_rad_s}")]
    Crossover { crossover_rad_s: f64 },
    /// The lag the margin needs at the crossover is outside what an operator of this order
    /// gives, (0, order 90) degrees.
    #[error(
        "outer-loop design: no eq. (7) controller of order {order} reaches a \
         {phase_margin_deg} degree margin at {crossover_rad_s} rad/s: the plant's phase there \
         is {plant_phase_deg:.1} degrees and the controller can only lag by 0 to {:.0}",
        .order * 90.0
    )]
    Unreachable {
        order: f64,
        phase_margin_deg: f64,
        crossover_rad_s: f64,
        plant_phase_deg: f64,
    },
    #[error("outer-loop design: the loop has no gain crossover")]
    NoCrossover,
    #[error("outer-loop design: {0}")]
    Fractional(#[from] FractionalError),
}

/// The coupling-torque model `G(s) = sum_k r_k s^2 / (s^2 + 2 sigma_k s + sigma_k^2 + wd_k^2)`
/// and the inner loops' pole, which together are the plant the outer loop sees.
#[derive(Debug, Clone, PartialEq)]
pub struct OuterLoopPlant {
    pub modes: Vec<IdentifiedMode>,
    /// |p| of M(s) = 1 / (1 + s/p)^2.
    pub inner_pole_rad_s: f64,
}

impl OuterLoopPlant {
    /// Eq. (2) as printed (its transfer function's coefficients, see
    /// [`EQ2_DENOMINATORS`]) with the paper's inner loops (p = -60).
    pub fn paper() -> Self {
        let modes = EQ2_DENOMINATORS
            .iter()
            .zip(EQ2_MODES.iter())
            .map(|(&[two_sigma, wn2], m)| {
                let sigma = two_sigma / 2.0;
                IdentifiedMode {
                    pole_sigma: sigma,
                    pole_omega_d: (wn2 - sigma * sigma).sqrt(),
                    residue_nm_per_rad: m.residue_nm_per_rad,
                }
            })
            .collect();
        Self {
            modes,
            inner_pole_rad_s: 60.0,
        }
    }

    /// Identified modes, `[omega_n, damping ratio, residue]` each, and an inner pole.
    pub fn from_modes(modes: &[[f64; 3]], inner_pole_rad_s: f64) -> Self {
        Self {
            modes: modes
                .iter()
                .map(|&[w, z, r]| IdentifiedMode {
                    pole_sigma: z * w,
                    pole_omega_d: w * (1.0 - z * z).sqrt(),
                    residue_nm_per_rad: r,
                })
                .collect(),
            inner_pole_rad_s,
        }
    }

    /// A configuration's plant: its identified modes (`control.plant_modes`) when it lists
    /// some, else the first three modes of its beam (beam theory with its E, rho, l, tip mass
    /// and modal damping); and its inner pole.
    pub fn from_config(config: &Config) -> Self {
        if !config.control.plant_modes.is_empty() {
            return Self::from_modes(&config.control.plant_modes, config.control.inner_pole_rad_s);
        }
        let beam = config.beam.with_tip_mass();
        let zetas = if config.beam.damping.enabled {
            config.beam.damping.mode_damping_ratios
        } else {
            [0.0; 3]
        };
        let modes = (1..=3)
            .map(|k| {
                let w = beam.natural_frequency(k);
                let z = zetas[k - 1];
                IdentifiedMode {
                    pole_sigma: z * w,
                    pole_omega_d: w * (1.0 - z * z).sqrt(),
                    residue_nm_per_rad: beam.coupling_residue(k),
                }
            })
            .collect();
        Self {
            modes,
            inner_pole_rad_s: config.control.inner_pole_rad_s,
        }
    }

    /// G(s) at a point of the s-plane.
    pub fn coupling(&self, s: Complex<f64>) -> Complex<f64> {
        let s2 = s * s;
        self.modes
            .iter()
            .map(|m| {
                let w2 = m.pole_sigma * m.pole_sigma + m.pole_omega_d * m.pole_omega_d;
                s2 * m.residue_nm_per_rad / (s2 + s * (2.0 * m.pole_sigma) + w2)
            })
            .sum()
    }

    /// M(s) at a point of the s-plane.
    pub fn inner(&self, s: Complex<f64>) -> Complex<f64> {
        let x = Complex::new(1.0, 0.0) + s / self.inner_pole_rad_s;
        Complex::new(1.0, 0.0) / (x * x)
    }

    /// G(s) M(s).
    pub fn evaluate(&self, s: Complex<f64>) -> Complex<f64> {
        self.coupling(s) * self.inner(s)
    }

    /// G(s) as one rational transfer function.
    pub fn coupling_transfer_function(&self) -> Result<TransferFunction, LtiError> {
        let dens: Vec<Vec<f64>> = self
            .modes
            .iter()
            .map(|m| {
                let w2 = m.pole_sigma * m.pole_sigma + m.pole_omega_d * m.pole_omega_d;
                vec![1.0, 2.0 * m.pole_sigma, w2]
            })
            .collect();
        let mut num = vec![0.0];
        for (k, m) in self.modes.iter().enumerate() {
            let mut term = vec![m.residue_nm_per_rad, 0.0, 0.0];
            for (j, d) in dens.iter().enumerate() {
                if j != k {
                    term = poly::mul(&term, d);
                }
            }
            num = poly::add(&num, &term);
        }
        let den = dens.iter().fold(vec![1.0], |acc, d| poly::mul(&acc, d));
        TransferFunction::continuous(&num, &den)
    }

    /// The zeros of G other than the double zero at the origin, upper half plane, by size.
    pub fn coupling_zeros(&self) -> Vec<Complex<f64>> {
        let Ok(g) = self.coupling_transfer_function() else {
            return Vec::new();
        };
        let mut z: Vec<Complex<f64>> = g
            .zeros()
            .into_iter()
            .filter(|z| z.norm() > 1e-3 && z.im > 0.0)
            .collect();
        z.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
        z
    }
}

/// A gain crossover |L(j w)| = 1 and its phase margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossover {
    pub omega_rad_s: f64,
    /// 180 degrees minus |arg L(j w)|: how far L is from -1 in angle, the margins of
    /// PAPER-NOTES. Never negative: which side of -1 the curve passes on is the encirclement
    /// count's business ([`LoopReport::stable`]); an unstable loop can show a small positive
    /// margin at the crossover where it encircles -1.
    pub phase_margin_deg: f64,
}

/// A closed-loop pole of a vibration mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedLoopMode {
    pub pole: Complex<f64>,
    pub natural_frequency_rad_s: f64,
    pub damping_ratio: f64,
}

/// What [`analyse`] reports of a loop.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopReport {
    pub crossovers: Vec<Crossover>,
    /// |z2|, the frequency above which |L| must stay below 1 (rad/s).
    pub spillover_frequency_rad_s: f64,
    /// max |L(j w)| for w > |z2|.
    pub max_gain_above_spillover: f64,
    pub spillover_free: bool,
    /// min |1 + L(j w)| and where.
    pub min_return_difference: f64,
    pub min_return_difference_rad_s: f64,
    /// Encirclements of -1 by L(j w), w from -inf to inf (0 for a stable loop: the open loop
    /// has no right-half-plane poles).
    pub encirclements: i64,
    pub stable: bool,
    /// The closed-loop poles that continue the plant's vibration modes.
    pub closed_loop_modes: Vec<ClosedLoopMode>,
}

/// A logarithmic grid dense enough to resolve the lightly damped resonances of the plant.
pub fn frequency_grid(plant: &OuterLoopPlant, low: f64, high: f64, points: usize) -> Vec<f64> {
    let mut w: Vec<f64> = (0..points)
        .map(|i| low * (high / low).powf(i as f64 / (points - 1) as f64))
        .collect();
    for m in &plant.modes {
        let wn = m.pole_sigma.hypot(m.pole_omega_d);
        let width = (m.pole_sigma * 40.0).max(1e-3 * wn);
        for i in 0..=400 {
            let x = wn - width + 2.0 * width * i as f64 / 400.0;
            if x > low && x < high {
                w.push(x);
            }
        }
    }
    w.sort_by(f64::total_cmp);
    w.dedup();
    w
}

/// L(j w) on a grid: the Nyquist (first path) and Bode data.
pub fn open_loop_response(
    plant: &OuterLoopPlant,
    controller: &FractionalLag,
    omegas: &[f64],
) -> Vec<Complex<f64>> {
    omegas
        .iter()
        .map(|&w| {
            let s = Complex::new(0.0, w);
            plant.evaluate(s) * controller.evaluate(s)
        })
        .collect()
}

fn wrap_deg(x: f64) -> f64 {
    let mut y = (x + 180.0).rem_euclid(360.0) - 180.0;
    if y == -180.0 {
        y = 180.0;
    }
    y
}

/// Every crossover, the spillover condition, the return difference, stability and the
/// closed-loop modes of `L = G M R`.
pub fn analyse(plant: &OuterLoopPlant, controller: &FractionalLag) -> LoopReport {
    let omegas = frequency_grid(plant, 1e-2, 1e4, 20_000);
    let l = open_loop_response(plant, controller, &omegas);
    let l_at =
        |w: f64| plant.evaluate(Complex::new(0.0, w)) * controller.evaluate(Complex::new(0.0, w));
    let mut crossovers = Vec::new();
    for i in 1..omegas.len() {
        let (a, b) = (l[i - 1].norm() - 1.0, l[i].norm() - 1.0);
        if a == 0.0 || a * b < 0.0 {
            // Bisection in log frequency.
            let (mut lo, mut hi) = (omegas[i - 1].ln(), omegas[i].ln());
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if (l_at(mid.exp()).norm() - 1.0) * a > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let w = (0.5 * (lo + hi)).exp();
            let phase = wrap_deg(l_at(w).arg().to_degrees());
            crossovers.push(Crossover {
                omega_rad_s: w,
                phase_margin_deg: 180.0 - phase.abs(),
            });
        }
    }
    let zeros = plant.coupling_zeros();
    let spill = zeros.get(1).map(|z| z.norm()).unwrap_or(f64::INFINITY);
    let max_above = omegas
        .iter()
        .zip(&l)
        .filter(|(w, _)| **w > spill)
        .map(|(_, x)| x.norm())
        .fold(0.0, f64::max);
    let mut winding = 0.0;
    for i in 1..l.len() {
        winding += ((Complex::new(1.0, 0.0) + l[i]) / (Complex::new(1.0, 0.0) + l[i - 1])).arg();
    }
    let (min_rd, min_w) = min_distance_to(plant, controller, -1.0, &omegas, &l);
    // The negative frequencies mirror the positive ones; L(0) = L(inf) = 0 closes the path.
    let encirclements = (2.0 * winding / (2.0 * PI)).round() as i64;
    LoopReport {
        crossovers,
        spillover_frequency_rad_s: spill,
        max_gain_above_spillover: max_above,
        spillover_free: max_above < 1.0,
        min_return_difference: min_rd,
        min_return_difference_rad_s: min_w,
        encirclements,
        stable: encirclements == 0,
        closed_loop_modes: closed_loop_modes(plant, controller),
    }
}

/// min over the grid of |L(j w) - point|, refined by golden-section search around the best
/// grid point: (distance, frequency).
pub fn min_distance_to(
    plant: &OuterLoopPlant,
    controller: &FractionalLag,
    point: f64,
    omegas: &[f64],
    response: &[Complex<f64>],
) -> (f64, f64) {
    let dist = |w: f64| {
        let s = Complex::new(0.0, w);
        (plant.evaluate(s) * controller.evaluate(s) - point).norm()
    };
    let Some((i, _)) = response
        .iter()
        .map(|x| (x - point).norm())
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))
    else {
        return (f64::NAN, f64::NAN);
    };
    let (mut a, mut b) = (
        omegas[i.saturating_sub(1)],
        omegas[(i + 1).min(omegas.len() - 1)],
    );
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..80 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if dist(c) < dist(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let w = 0.5 * (a + b);
    (dist(w), w)
}

/// The closed-loop poles continuing each plant mode: roots of
/// `D(s) + N(s) M(s) R(s) = 0` (G = N / D), found by Newton's method from the open-loop poles.
pub fn closed_loop_modes(
    plant: &OuterLoopPlant,
    controller: &FractionalLag,
) -> Vec<ClosedLoopMode> {
    let Ok(g) = plant.coupling_transfer_function() else {
        return Vec::new();
    };
    let f = |s: Complex<f64>| {
        poly::eval(&g.den, s) + poly::eval(&g.num, s) * plant.inner(s) * controller.evaluate(s)
    };
    plant
        .modes
        .iter()
        .filter_map(|m| {
            let mut s = Complex::new(-m.pole_sigma, m.pole_omega_d);
            for _ in 0..100 {
                let h = 1e-6 * s.norm().max(1.0);
                let d = (f(s + h) - f(s - h)) / (2.0 * h);
                let step = f(s) / d;
                s -= step;
                if step.norm() < 1e-12 * s.norm() {
                    break;
                }
            }
            (s.re.is_finite() && s.im.is_finite()).then(|| ClosedLoopMode {
                pole: s,
                natural_frequency_rad_s: s.norm(),
                damping_ratio: -s.re / s.norm(),
            })
        })
        .collect()
}

/// Eq. (7) for a given order, phase margin and crossover of the first mode.
pub fn design_eq7(
    plant: &OuterLoopPlant,
    order: f64,
    phase_margin_deg: f64,
    crossover_rad_s: f64,
) -> Result<FractionalLag, DesignError> {
    if !(order.is_finite() && order > 0.0 && order <= 2.0) {
        return Err(DesignError::Order { order });
    }
    if !(phase_margin_deg.is_finite() && phase_margin_deg > 0.0 && phase_margin_deg < 180.0) {
        return Err(DesignError::PhaseMargin { phase_margin_deg });
    }
    if !(crossover_rad_s.is_finite() && crossover_rad_s > 0.0) {
        return Err(DesignError::Crossover { crossover_rad_s });
    }
    let gm = plant.evaluate(Complex::new(0.0, crossover_rad_s));
    let plant_phase = gm.arg().to_degrees();
    // arg L = arg(GM) - lag must be +-(180 - PM) (mod 360); the lag alpha atan(eta) lies in
    // (0, alpha 90).
    let target = 180.0 - phase_margin_deg;
    let max_lag = order * 90.0;
    let lag = [plant_phase - target, plant_phase + target]
        .iter()
        .flat_map(|x| [-720.0, -360.0, 0.0, 360.0, 720.0].map(|m| x + m))
        .filter(|lag| *lag > 0.0 && *lag < max_lag)
        .fold(
            f64::NAN,
            |best: f64, x| if best.is_nan() || x < best { x } else { best },
        );
    if lag.is_nan() {
        return Err(DesignError::Unreachable {
            order,
            phase_margin_deg,
            crossover_rad_s,
            plant_phase_deg: plant_phase,
        });
    }
    let eta = (lag.to_radians() / order).tan();
    let rho = 1.0 / gm.norm();
    Ok(FractionalLag::from_eq7(rho, eta, crossover_rad_s, order)?)
}

/// The alpha = 1 controller with the same phase margin and crossover of the first mode as
/// `controller` (the first crossover of its loop). Both controllers' lags at the crossover lie
/// in (0, 90 degrees), so [`design_eq7`] picks the same branch for both: the two loops have the
/// very same L(j wc) there, not only the same distance from -1.
pub fn integer_equivalent(
    plant: &OuterLoopPlant,
    controller: &FractionalLag,
) -> Result<FractionalLag, DesignError> {
    let report = analyse(plant, controller);
    let first = report.crossovers.first().ok_or(DesignError::NoCrossover)?;
    design_eq7(plant, 1.0, first.phase_margin_deg, first.omega_rad_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_loop_shows_the_margins_of_paper_notes() {
        let r = analyse(&OuterLoopPlant::paper(), &FractionalLag::paper_eq8());
        let w: Vec<f64> = r.crossovers.iter().map(|c| c.omega_rad_s).collect();
        assert_eq!(w.len(), 4, "{:?}", r.crossovers);
        for (got, want) in w.iter().zip([13.35, 20.8, 101.7, 106.4]) {
            assert!((got - want).abs() < 0.01 * want, "{got} vs {want}");
        }
        assert!(
            (r.crossovers[0].phase_margin_deg - 61.6).abs() < 0.1,
            "{:?}",
            r.crossovers[0]
        );
        let pm_mode2 = r.crossovers[3].phase_margin_deg;
        assert!((pm_mode2 - 21.2).abs() < 0.1, "{pm_mode2}");
        assert!(
            (r.min_return_difference - 0.345).abs() < 0.002,
            "{}",
            r.min_return_difference
        );
        assert!((r.min_return_difference_rad_s - 107.0).abs() < 1.5);
        assert!((r.spillover_frequency_rad_s - 211.4).abs() < 0.1);
        assert!(r.spillover_free && r.max_gain_above_spillover < 0.55);
        assert!(r.stable, "{r:?}");
    }

    #[test]
    fn the_opposite_sign_nearly_destabilises_mode_2() {
        // Positive feedback is the loop -L: min |1 - L| = 0.055 (PAPER-NOTES).
        let plant = OuterLoopPlant::paper();
        let c = FractionalLag::paper_eq8();
        let omegas = frequency_grid(&plant, 1.0, 1e3, 20_000);
        let l = open_loop_response(&plant, &c, &omegas);
        let (min, _) = min_distance_to(&plant, &c, 1.0, &omegas, &l);
        assert!((min - 0.055).abs() < 0.002, "{min}");
    }

    #[test]
    fn design_eq7_recovers_eq8_from_its_own_margin_and_crossover() {
        let plant = OuterLoopPlant::paper();
        let r8 = FractionalLag::paper_eq8();
        let first = analyse(&plant, &r8).crossovers[0];
        let again = design_eq7(&plant, 0.55, first.phase_margin_deg, first.omega_rad_s).unwrap();
        assert!((again.gain - 2.16).abs() < 1e-6, "{again:?}");
        assert!((again.pole_time_constant_s - 0.14).abs() < 1e-8);
    }

    #[test]
    fn the_integer_equivalent_keeps_margin_and_crossover_and_damps_mode_2_less() {
        let plant = OuterLoopPlant::paper();
        let r8 = FractionalLag::paper_eq8();
        let ri = integer_equivalent(&plant, &r8).unwrap();
        assert_eq!(ri.order, 1.0);
        let (a, b) = (analyse(&plant, &r8), analyse(&plant, &ri));
        let (fa, fb) = (a.crossovers[0], b.crossovers[0]);
        assert!((fa.omega_rad_s - fb.omega_rad_s).abs() < 1e-6 * fa.omega_rad_s);
        assert!((fa.phase_margin_deg - fb.phase_margin_deg).abs() < 1e-6);
        // The paper's point: the fractional controller damps the second mode more.
        let z = |r: &LoopReport, k: usize| r.closed_loop_modes[k].damping_ratio;
        assert!(
            z(&a, 1) > z(&b, 1),
            "fractional {} vs integer {}",
            z(&a, 1),
            z(&b, 1)
        );
        assert!(z(&a, 0) > 0.1 && z(&b, 0) > 0.1);
    }

    #[test]
    fn closed_loop_modes_solve_the_characteristic_equation() {
        let plant = OuterLoopPlant::paper();
        let c = FractionalLag::paper_eq8();
        for m in closed_loop_modes(&plant, &c) {
            let l = plant.evaluate(m.pole) * c.evaluate(m.pole);
            assert!((l + 1.0).norm() < 1e-6, "{m:?}: 1 + L = {}", l + 1.0);
            assert!(m.damping_ratio > 0.0);
        }
    }

    #[test]
    fn unreachable_designs_are_refused_with_a_reason() {
        let plant = OuterLoopPlant::paper();
        let e = design_eq7(&plant, 0.05, 10.0, 13.35).unwrap_err();
        assert!(
            matches!(e, DesignError::Unreachable { order: 0.05, .. }),
            "{e:?}"
        );
        assert!(e.to_string().contains("can only lag by 0 to"), "{e}");
        assert_eq!(
            design_eq7(&plant, 0.55, 200.0, 13.35),
            Err(DesignError::PhaseMargin {
                phase_margin_deg: 200.0
            })
        );
        assert!(matches!(
            design_eq7(&plant, 0.55, 60.0, f64::NAN),
            Err(DesignError::Crossover { .. })
        ));
    }

    #[test]
    fn the_configured_beam_gives_the_same_modes_as_eq2() {
        let p = OuterLoopPlant::from_config(&Config::default());
        for (m, e) in p.modes.iter().zip(EQ2_MODES.iter()) {
            let (a, b) = (m.natural_frequency(), e.natural_frequency());
            assert!((a - b).abs() < 0.015 * b, "{a} vs {b}");
        }
    }
}
