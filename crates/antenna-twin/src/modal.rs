//! The reduced modal beam: the three clamped-free modes that eq. (2) identifies, with their
//! analytic shapes (eq. 9), the configured beam's Euler-Bernoulli frequencies and the
//! configured damping ratios. Its coordinates are the mass-normalised modal amplitudes, so
//! every matrix is diagonal and a step costs a few dozen flops: for sweeps of many runs.
//!
//! The rigid inertia is taken as the three modes' share, sum L_k^2, so that the coupling
//! torque has no residual-inertia term and Gamma/theta has exactly the form of eq. (2) (up to
//! the damping force, a 2 zeta s / omega term in each numerator).

use antenna_core::config::BeamConfig;

use super::beam::{BeamModel, Fixed, Interpolation, StepSlot};

pub const MODES: usize = 3;
const TABLE_INTERVALS: usize = 256;
const SEGMENTS: usize = 24;

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ModalBeam {
    length: f64,
    omega: [f64; MODES],
    zeta: [f64; MODES],
    /// The diagonal stiffness and damping, omega^2 and 2 zeta omega, computed once (as the
    /// step would compute them, so the products are the same bits).
    stiffness: [f64; MODES],
    damping: [f64; MODES],
    /// Mode values and slopes at TABLE_INTERVALS + 1 uniform points.
    table_value: Vec<[f64; MODES]>,
    table_slope: Vec<[f64; MODES]>,
    rigid_coupling: [f64; MODES],
    translation_coupling: [f64; MODES],
    unit_load: [f64; MODES],
    mass: f64,
    first_moment: f64,
    rigid_inertia: f64,
    /// 1 / (1 + gamma h 2 zeta w + beta h^2 w^2) per step slot: the step matrix is diagonal.
    step_diagonal_inverse: [[f64; MODES]; 2],
    /// int phi_k' phi_l' ds.
    geometric: [[f64; MODES]; MODES],
    segment_bounds: Vec<f64>,
}

impl ModalBeam {
    pub fn new(beam: &BeamConfig) -> Self {
        let uniform = beam.uniform();
        let l = beam.length_m;
        let rho = beam.density_kg_per_m;
        let omega = [1, 2, 3].map(|k| uniform.natural_frequency(k));
        let zeta = if beam.damping.enabled {
            beam.damping.mode_damping_ratios
        } else {
            [0.0; MODES]
        };
        // Composite 3-point Gauss quadrature of the integrals that normalise and couple the modes.
        let gauss = [
            (-(0.6_f64).sqrt(), 5.0 / 9.0),
            (0.0, 8.0 / 9.0),
            ((0.6_f64).sqrt(), 5.0 / 9.0),
        ];
        let h = l / TABLE_INTERVALS as f64;
        let mut norm = [0.0; MODES];
        let mut first = [0.0; MODES];
        let mut zeroth = [0.0; MODES];
        let mut slopes = [[0.0; MODES]; MODES];
        for i in 0..TABLE_INTERVALS {
            for (g, w) in gauss {
                let x = h * (i as f64 + 0.5 + 0.5 * g);
                let shapes = [1, 2, 3].map(|k| uniform.mode_shape(k, x));
                for k in 0..MODES {
                    for j in 0..MODES {
                        slopes[k][j] += 0.5 * h * w * shapes[k].slope * shapes[j].slope;
                    }
                }
                for k in 0..MODES {
                    let psi = shapes[k].value;
                    norm[k] += 0.5 * h * w * rho * psi * psi;
                    first[k] += 0.5 * h * w * rho * x * psi;
                    zeroth[k] += 0.5 * h * w * rho * psi;
                }
            }
        }
        let scale = norm.map(|n| 1.0 / n.sqrt());
        let mut table_value = Vec::with_capacity(TABLE_INTERVALS + 1);
        let mut table_slope = Vec::with_capacity(TABLE_INTERVALS + 1);
        for i in 0..=TABLE_INTERVALS {
            let x = h * i as f64;
            let mut v = [0.0; MODES];
            let mut s = [0.0; MODES];
            for k in 0..MODES {
                let m = uniform.mode_shape(k + 1, x);
                v[k] = m.value * scale[k];
                s[k] = m.slope * scale[k];
            }
            table_value.push(v);
            table_slope.push(s);
        }
        let participation: [f64; MODES] = std::array::from_fn(|k| first[k] * scale[k]);
        let translation: [f64; MODES] = std::array::from_fn(|k| zeroth[k] * scale[k]);
        let unit_load = translation.map(|g| g / rho);
        let rigid_inertia = participation.iter().map(|p| p * p).sum();
        let first_moment = participation
            .iter()
            .zip(&translation)
            .map(|(p, t)| p * t)
            .sum();
        let mass = translation.iter().map(|t| t * t).sum();
        let mut geometric = [[0.0; MODES]; MODES];
        for k in 0..MODES {
            for j in 0..MODES {
                geometric[k][j] = slopes[k][j] * scale[k] * scale[j];
            }
        }
        Self {
            length: l,
            omega,
            zeta,
            stiffness: std::array::from_fn(|k| omega[k] * omega[k]),
            damping: std::array::from_fn(|k| 2.0 * zeta[k] * omega[k]),
            table_value,
            table_slope,
            rigid_coupling: participation,
            translation_coupling: translation,
            unit_load,
            mass,
            first_moment,
            rigid_inertia,
            step_diagonal_inverse: [[1.0; MODES]; 2],
            geometric,
            segment_bounds: (0..=SEGMENTS)
                .map(|i| l * i as f64 / SEGMENTS as f64)
                .collect(),
        }
    }
}

impl BeamModel for ModalBeam {
    type Coordinates = Fixed<MODES>;
    type Unknowns = Fixed<{ 2 * MODES + 2 }>;
    fn coordinates(&self) -> Self::Coordinates {
        Fixed([0.0; MODES])
    }
    fn unknowns(&self) -> Self::Unknowns {
        Fixed([0.0; 2 * MODES + 2])
    }
    #[inline]
    fn dofs(&self) -> usize {
        MODES
    }
    fn length(&self) -> f64 {
        self.length
    }
    fn mass(&self) -> f64 {
        self.mass
    }
    fn first_moment(&self) -> f64 {
        self.first_moment
    }
    fn rigid_inertia(&self) -> f64 {
        self.rigid_inertia
    }
    fn rigid_coupling(&self) -> &[f64] {
        &self.rigid_coupling
    }
    fn translation_coupling(&self) -> &[f64] {
        &self.translation_coupling
    }
    fn unit_load(&self) -> &[f64] {
        &self.unit_load
    }
    fn internal_force(&self, u: &[f64], v: &[f64], out: &mut [f64]) {
        for k in 0..MODES {
            out[k] = self.stiffness[k] * u[k] + self.damping[k] * v[k];
        }
    }
    fn mul_mass(&self, x: &[f64], out: &mut [f64]) {
        out[..MODES].copy_from_slice(&x[..MODES]);
    }
    fn mul_stiffness(&self, x: &[f64], out: &mut [f64]) {
        for k in 0..MODES {
            out[k] = self.stiffness[k] * x[k];
        }
    }
    fn prepare_step(
        &mut self,
        slot: StepSlot,
        h: f64,
        beta: f64,
        gamma: f64,
    ) -> Result<(), crate::FemError> {
        for k in 0..MODES {
            let w = self.omega[k];
            self.step_diagonal_inverse[slot as usize][k] =
                1.0 / (1.0 + gamma * h * 2.0 * self.zeta[k] * w + beta * h * h * w * w);
        }
        Ok(())
    }
    fn solve(&self, slot: StepSlot, rhs: &mut [f64]) {
        for k in 0..MODES {
            rhs[k] *= self.step_diagonal_inverse[slot as usize][k];
        }
    }
    fn foreshortening(&self, qy: &[f64], qz: &[f64]) -> f64 {
        let mut s = 0.0;
        for k in 0..MODES {
            for j in 0..MODES {
                s += self.geometric[k][j] * (qy[k] * qy[j] + qz[k] * qz[j]);
            }
        }
        0.5 * s
    }
    fn solve_mass(&self, _rhs: &mut [f64]) {
        // Mass-normalised modes: M = I.
    }
    fn solve_static(&self, rhs: &mut [f64]) {
        for k in 0..MODES {
            rhs[k] /= self.omega[k] * self.omega[k];
        }
    }
    fn interpolate(&self, s: f64) -> Interpolation {
        let h = self.length / TABLE_INTERVALS as f64;
        let i = ((s.max(0.0) / h) as usize).min(TABLE_INTERVALS - 1);
        let xi = ((s - i as f64 * h) / h).clamp(0.0, 1.0);
        let (nv, ns) = crate::shape::hermite(xi, h);
        let (a, b) = (&self.table_value, &self.table_slope);
        let mut out = Interpolation {
            dofs: [0, 1, 2, 0],
            value: [0.0; 4],
            slope: [0.0; 4],
            count: MODES,
        };
        for k in 0..MODES {
            out.value[k] =
                nv[0] * a[i][k] + nv[1] * b[i][k] + nv[2] * a[i + 1][k] + nv[3] * b[i + 1][k];
            out.slope[k] =
                ns[0] * a[i][k] + ns[1] * b[i][k] + ns[2] * a[i + 1][k] + ns[3] * b[i + 1][k];
        }
        out
    }
    fn segment_bounds(&self) -> &[f64] {
        &self.segment_bounds
    }
    fn natural_frequencies(&self) -> &[f64] {
        &self.omega
    }
}
