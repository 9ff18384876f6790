//! Where every point of the beam is, from the motor angles and the coupling torques
//! (section 4.1, eqs. 11-14 and 19; the lumped-mass estimator of eq. 20 for comparison).
//!
//! With only the first mode present, the coupling torque is proportional to the deflection:
//! `w_i(x) = -c(x) Gamma_i`, `c(x) = psi_1(x) / (EI psi_1''(0))` from eq. (9) (3.0253 m/(N m) at
//! x = l with Table 1's E = 115 GPa; 2.865 with the E calibrated to eq. 2). In the attitude plane
//! gravity bends the beam in a shape that is not the first mode's, which eq. (13) corrects at the
//! tip by `mu l cos(theta2)`; `mu` is fitted against the twin ([`fit_gravity_coefficient`]) as
//! the paper fitted it against its finite-element model. Eq. (14) carries the correction to any
//! x as `mu x cos(theta2)` ([`GravityShape::Linear`]); by default the correction takes instead
//! the shape it has, the static sag minus its first-mode image,
//! `g(x) = c(x) q l^2 / 2 - q x^2 (6 l^2 - 4 l x + x^2) / (24 EI)`, scaled so that it is
//! `mu l cos(theta2)` at the tip ([`GravityShape::StaticSag`]): eq. (19) at x = l, and the
//! static sag exactly at every x (the linear term misses it by 2 mm at l/2).
//!
//! Sign and frame: our Gamma_1 is the moment of the azimuthal plane about Z' (see `frames`),
//! so eq. (12)'s division by cos(theta2), which turns the paper's motor-axis torque into that
//! moment, is already done by the sensor's frame. The 3D position of a point is the rotated
//! frame's image of (x - u(x), w_1(x), w_2(x)), with u the foreshortening of the estimated
//! shape (second order, but 0.5 mm at the tip for a 3 cm deflection).

use nalgebra::Vector3;

use crate::beam_theory::UniformBeam;
use crate::config::BeamConfig;
use crate::frames;

/// Why an estimator or a fit was refused, with the values that were.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum EstimatorError {
    #[error(
        "beam position estimator: the gravity coefficient mu must be finite, got \
         {gravity_coefficient}"
    )]
    GravityCoefficient { gravity_coefficient: f64 },
    #[error(
        "beam position estimator: the beam must have positive EI and length, got EI = \
         {flexural_rigidity_nm2} N m^2 and length {length_m} m"
    )]
    Beam {
        flexural_rigidity_nm2: f64,
        length_m: f64,
    },
    #[error(
        "beam position estimator: the fit needs as many attitudes, torques and deflections, \
         at least one, got {attitudes}, {torques} and {deflections}"
    )]
    FitLengths {
        attitudes: usize,
        torques: usize,
        deflections: usize,
    },
    #[error("beam position estimator: sample {index} is not finite")]
    NonFiniteSample { index: usize },
    #[error("beam position estimator: the attitudes give no information on mu")]
    NoInformation,
}

/// The model behind the deflection coefficient.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum DeflectionModel {
    /// Eq. (14)/(19): distributed mass, first mode.
    FirstMode,
    /// Eq. (20): a massless beam with the mass at the tip, c(x) = x^2 (3 l - x) / (6 EI l);
    /// c(l) = l^2 / (3 EI) = 3.35 m/(N m) with the calibrated E (the paper prints 2.632; the
    /// formula with Table 1 gives 3.546).
    LumpedTip,
}

/// How the gravity correction of eq. (13) spreads along the beam.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GravityShape {
    /// Eq. (14) as printed: mu x cos(theta2).
    Linear,
    /// The static sag's departure from the first mode, equal to eq. (13) at the tip.
    StaticSag,
}

/// Samples of the first-mode shape for the foreshortening integrals.
const TABLE_INTERVALS: usize = 200;

/// Estimates of one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct BeamEstimate {
    /// Deflections (azimuthal along Y', attitude along Z') at the requested point (m).
    pub deflection_m: [f64; 2],
    /// World position of the point (m).
    pub position_m: [f64; 3],
}

/// The beam position estimator of eq. (14).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BeamPositionEstimator {
    beam: UniformBeam,
    model: DeflectionModel,
    /// mu of eq. (13) (dimensionless: a slope).
    gravity_coefficient: f64,
    gravity_shape: GravityShape,
    /// The shape w(x) / w(l) of the model and the running integrals of its slope squared,
    /// at TABLE_INTERVALS + 1 points.
    shape: Vec<f64>,
    slope_squared_integral: Vec<f64>,
    /// The gravity correction's profile along the beam (1 at the tip).
    gravity_table: Vec<f64>,
    tip_coefficient: f64,
}

impl BeamPositionEstimator {
    pub fn new(
        beam: &BeamConfig,
        model: DeflectionModel,
        gravity_coefficient: f64,
    ) -> Result<Self, EstimatorError> {
        if !gravity_coefficient.is_finite() {
            return Err(EstimatorError::GravityCoefficient {
                gravity_coefficient,
            });
        }
        let uniform = beam.uniform();
        if !(uniform.flexural_rigidity > 0.0 && uniform.length > 0.0) {
            return Err(EstimatorError::Beam {
                flexural_rigidity_nm2: uniform.flexural_rigidity,
                length_m: uniform.length,
            });
        }
        let mut out = Self {
            beam: uniform,
            model,
            gravity_coefficient,
            gravity_shape: GravityShape::StaticSag,
            shape: Vec::new(),
            slope_squared_integral: Vec::new(),
            gravity_table: Vec::new(),
            tip_coefficient: 0.0,
        };
        out.tip_coefficient = out.coefficient(uniform.length);
        let l = uniform.length;
        let h = l / TABLE_INTERVALS as f64;
        let mut shape = Vec::with_capacity(TABLE_INTERVALS + 1);
        let mut integrals = Vec::with_capacity(TABLE_INTERVALS + 1);
        let (mut integral, mut prev) = (0.0, 0.0);
        for i in 0..=TABLE_INTERVALS {
            let x = i as f64 * h;
            shape.push(out.coefficient(x) / out.tip_coefficient);
            let xs = x.clamp(1e-6, l - 1e-6);
            let s = (out.coefficient(xs + 1e-6) - out.coefficient(xs - 1e-6))
                / 2e-6
                / out.tip_coefficient;
            if i > 0 {
                integral += 0.5 * h * (prev * prev + s * s);
            }
            integrals.push(integral);
            prev = s;
        }
        out.shape = shape;
        out.slope_squared_integral = integrals;
        out.gravity_table = out.gravity_profile_table();
        Ok(out)
    }

    /// The first-mode estimator of `config`: `estimation.gravity_coefficient`, or this beam's
    /// [`static_gravity_coefficient`] when it is absent.
    pub fn from_config(config: &crate::config::Config) -> Result<Self, EstimatorError> {
        let mu = config.estimation.gravity_coefficient.unwrap_or_else(|| {
            static_gravity_coefficient(&config.beam, config.simulation.gravity_m_s2)
        });
        Self::first_mode(&config.beam, mu)
    }

    /// The paper's estimator, eq. (19), with `mu` from [`fit_gravity_coefficient`].
    pub fn first_mode(beam: &BeamConfig, gravity_coefficient: f64) -> Result<Self, EstimatorError> {
        Self::new(beam, DeflectionModel::FirstMode, gravity_coefficient)
    }

    pub fn model(&self) -> DeflectionModel {
        self.model
    }

    /// The same estimator with another spread of the gravity correction.
    pub fn with_gravity_shape(mut self, shape: GravityShape) -> Self {
        self.gravity_shape = shape;
        self.gravity_table = self.gravity_profile_table();
        self
    }

    fn gravity_profile_table(&self) -> Vec<f64> {
        let h = self.beam.length / TABLE_INTERVALS as f64;
        (0..=TABLE_INTERVALS)
            .map(|i| self.gravity_profile(i as f64 * h))
            .collect()
    }

    /// The gravity correction at x per unit of mu l cos(theta2) (1 at the tip).
    fn gravity_profile(&self, x: f64) -> f64 {
        let l = self.beam.length;
        let x = x.clamp(0.0, l);
        match self.gravity_shape {
            GravityShape::Linear => x / l,
            GravityShape::StaticSag => {
                // Per unit load q: g(x) = c(x) l^2 / 2 - x^2 (6 l^2 - 4 l x + x^2) / (24 EI).
                let ei = self.beam.flexural_rigidity;
                let g = |x: f64| {
                    self.beam.first_mode_deflection_coefficient(x) * l * l / 2.0
                        - x * x * (6.0 * l * l - 4.0 * l * x + x * x) / (24.0 * ei)
                };
                g(x) / g(l)
            }
        }
    }

    pub fn gravity_coefficient(&self) -> f64 {
        self.gravity_coefficient
    }

    /// c(x): the deflection at x per N m of coupling torque (m/(N m)).
    pub fn coefficient(&self, x: f64) -> f64 {
        let x = x.clamp(0.0, self.beam.length);
        match self.model {
            DeflectionModel::FirstMode => self.beam.first_mode_deflection_coefficient(x),
            DeflectionModel::LumpedTip => {
                let (l, ei) = (self.beam.length, self.beam.flexural_rigidity);
                x * x * (3.0 * l - x) / (6.0 * ei * l)
            }
        }
    }

    fn table(&self, values: &[f64], x: f64) -> f64 {
        let f = (x / self.beam.length).clamp(0.0, 1.0) * TABLE_INTERVALS as f64;
        let i = (f as usize).min(TABLE_INTERVALS - 1);
        let t = f - i as f64;
        values[i] * (1.0 - t) + values[i + 1] * t
    }

    /// The normalised shape phi(x) = c(x)/c(l) and int_0^x phi'^2 (1/m): with c(l) the terms of
    /// the foreshortening in [`Self::estimate`].
    pub fn shape_terms(&self, x: f64) -> [f64; 2] {
        [
            self.table(&self.shape, x),
            self.table(&self.slope_squared_integral, x),
        ]
    }

    /// The beam's length l (m).
    pub fn tip_length_m(&self) -> f64 {
        self.beam.length
    }

    /// c(l) (m/(N m)).
    pub fn tip_coefficient(&self) -> f64 {
        self.tip_coefficient
    }

    /// (c(x), the gravity correction at x for theta2 = 0): w_1 = -c Gamma_1 and
    /// w_2 = -c Gamma_2 + correction cos(theta2), as [`Self::deflection`] computes them.
    pub fn deflection_terms(&self, x: f64) -> (f64, f64) {
        let c = self.table(&self.shape, x) * self.tip_coefficient;
        let g = match self.model {
            DeflectionModel::FirstMode => {
                self.gravity_coefficient * self.beam.length * self.table(&self.gravity_table, x)
            }
            DeflectionModel::LumpedTip => 0.0,
        };
        (c, g)
    }

    /// Deflections (w_1, w_2) at arc length x of eq. (14), from the motor attitude and the
    /// coupling torques (Gamma_1, Gamma_2) signed as in `frames`.
    pub fn deflection(&self, x: f64, attitude_rad: f64, coupling_torque_nm: [f64; 2]) -> [f64; 2] {
        let (c, g) = self.deflection_terms(x);
        [
            -c * coupling_torque_nm[0],
            -c * coupling_torque_nm[1] + g * attitude_rad.cos(),
        ]
    }

    /// The estimate at arc length x: deflections and world position. `None` for a non-finite
    /// input or a point off the beam (the caller raises its fault flag).
    pub fn estimate(
        &self,
        x: f64,
        motor_angles_rad: [f64; 2],
        coupling_torque_nm: [f64; 2],
    ) -> Option<BeamEstimate> {
        if !((0.0..=self.beam.length).contains(&x)
            && motor_angles_rad.iter().all(|v| v.is_finite())
            && coupling_torque_nm.iter().all(|v| v.is_finite()))
        {
            return None;
        }
        let [w1, w2] = self.deflection(x, motor_angles_rad[1], coupling_torque_nm);
        // Foreshortening 0.5 int (w1'^2 + w2'^2): w1 = a1 phi(s), w2 = a2 phi(s) + b s with
        // phi the normalised shape, a_i its tip amplitudes and b the mean slope of the gravity
        // correction (its shape is smooth and small: a second-order term of a small one).
        let [phi, phi2] = self.shape_terms(x);
        let c_l = self.tip_coefficient;
        let gravity_slope = w2 - (-c_l * phi * coupling_torque_nm[1]);
        let b = if x > 0.0 { gravity_slope / x } else { 0.0 };
        let a1 = -c_l * coupling_torque_nm[0];
        let a2 = -c_l * coupling_torque_nm[1];
        let u = 0.5 * ((a1 * a1 + a2 * a2) * phi2 + 2.0 * a2 * b * phi + b * b * x);
        let r = frames::rotated_to_world(motor_angles_rad[0], motor_angles_rad[1]);
        let p = r * Vector3::new(x - u, w1, w2);
        Some(BeamEstimate {
            deflection_m: [w1, w2],
            position_m: [p.x, p.y, p.z],
        })
    }
}

/// The mu of eq. (13) that makes the estimator exact for the static sag of `beam` under
/// gravity: at the tip, with q = rho g and a tip weight P = m_tip g,
/// mu l = c(l) (q l^2 / 2 + P l) - (q l^4 / (8 EI) + P l^3 / (3 EI)) (the first-mode image of
/// the gravity torque minus the sag).
pub fn static_gravity_coefficient(beam: &BeamConfig, gravity_m_s2: f64) -> f64 {
    let u = beam.uniform();
    let (l, ei) = (u.length, u.flexural_rigidity);
    let q = u.density * gravity_m_s2;
    let p = beam.tip_mass_kg * gravity_m_s2;
    let c = u.first_mode_deflection_coefficient(l);
    (c * q * l * l / 2.0 + c * p * l - q * l.powi(4) / (8.0 * ei) - p * l.powi(3) / (3.0 * ei)) / l
}

/// Least-squares mu of eq. (13) from samples of (attitude, Gamma_2, true tip deflection w_2):
/// w_2 + c(l) Gamma_2 = mu l cos(theta2).
pub fn fit_gravity_coefficient(
    beam: &BeamConfig,
    attitude_rad: &[f64],
    coupling_torque_nm: &[f64],
    tip_deflection_m: &[f64],
) -> Result<f64, EstimatorError> {
    let n = attitude_rad.len();
    if n == 0 || coupling_torque_nm.len() != n || tip_deflection_m.len() != n {
        return Err(EstimatorError::FitLengths {
            attitudes: n,
            torques: coupling_torque_nm.len(),
            deflections: tip_deflection_m.len(),
        });
    }
    let base = BeamPositionEstimator::first_mode(beam, 0.0)?;
    let l = beam.length_m;
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..n {
        let (t, g, w) = (attitude_rad[i], coupling_torque_nm[i], tip_deflection_m[i]);
        if !(t.is_finite() && g.is_finite() && w.is_finite()) {
            return Err(EstimatorError::NonFiniteSample { index: i });
        }
        let a = l * t.cos();
        num += a * (w + base.tip_coefficient * g);
        den += a * a;
    }
    if den <= 0.0 {
        return Err(EstimatorError::NoInformation);
    }
    Ok(num / den)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paper;

    #[test]
    fn the_tip_coefficient_is_the_papers_with_table1() {
        let beam = BeamConfig {
            young_modulus_pa: paper::BEAM_NOMINAL_YOUNG_MODULUS_PA,
            ..Default::default()
        };
        let e = BeamPositionEstimator::first_mode(&beam, 0.0).unwrap();
        assert!((e.coefficient(beam.length_m) - 3.0253).abs() < 1e-3);
        assert!((e.coefficient(beam.length_m / 2.0) - 1.0273).abs() < 1e-3);
        let lumped = BeamPositionEstimator::new(&beam, DeflectionModel::LumpedTip, 0.0).unwrap();
        assert!((lumped.coefficient(beam.length_m) - 3.546).abs() < 2e-3);
    }

    #[test]
    fn a_first_mode_deflection_is_recovered_from_its_own_torque() {
        // A beam vibrating in mode 1 only: w(x) = A psi_1(x), Gamma = -EI A psi_1''(0) (eq. 10).
        let beam = BeamConfig::default();
        let u = beam.uniform();
        let e = BeamPositionEstimator::first_mode(&beam, 0.0).unwrap();
        let a = 0.01;
        let gamma = -u.flexural_rigidity * a * u.mode_shape(1, 0.0).curvature;
        for x in [0.1, 0.49, 0.98] {
            let w = e.deflection(x, 0.0, [gamma, 0.0])[0];
            let truth = a * u.mode_shape(1, x).value;
            assert!(
                (w - truth).abs() < 1e-4 * a.abs() * 2.0,
                "x {x}: {w} vs {truth}"
            );
        }
    }

    #[test]
    fn mu_fitted_on_static_sag_is_the_closed_form() {
        // Static sag: w2(l) = -q l^4 / (8 EI), Gamma_2 = q l^2 / 2 (q = rho g): the fit must give
        // mu l = c(l) q l^2 / 2 - q l^4 / (8 EI).
        let beam = BeamConfig::default();
        let u = beam.uniform();
        let q = beam.density_kg_per_m * paper::GRAVITY_M_S2;
        let l = beam.length_m;
        let attitudes = [-0.3, 0.0, 0.4, 0.8];
        let torque: Vec<f64> = attitudes
            .iter()
            .map(|t: &f64| q * l * l / 2.0 * t.cos())
            .collect();
        let sag: Vec<f64> = attitudes
            .iter()
            .map(|t: &f64| -u.uniform_load_deflection(q, l) * t.cos())
            .collect();
        let mu = fit_gravity_coefficient(&beam, &attitudes, &torque, &sag).unwrap();
        let c = BeamPositionEstimator::first_mode(&beam, 0.0)
            .unwrap()
            .coefficient(l);
        let closed = (c * q * l * l / 2.0 - q * l.powi(4) / (8.0 * u.flexural_rigidity)) / l;
        assert!((mu - closed).abs() < 1e-12, "{mu} vs {closed}");
        // The estimator then returns the true static sag at every attitude, at the tip and,
        // with the default spread of the correction, all along the beam (the linear spread of
        // eq. 14 misses it by millimetres at l/2).
        let e = BeamPositionEstimator::first_mode(&beam, mu).unwrap();
        for (i, t) in attitudes.iter().enumerate() {
            let w = e.deflection(l, *t, [0.0, torque[i]])[1];
            assert!((w - sag[i]).abs() < 1e-12);
            for x in [0.2, 0.49, 0.8] {
                let w = e.deflection(x, *t, [0.0, torque[i]])[1];
                let truth = -u.uniform_load_deflection(q, x) * t.cos();
                assert!((w - truth).abs() < 2e-5, "x {x}: {w} vs {truth}");
            }
        }
        let linear = e.clone().with_gravity_shape(GravityShape::Linear);
        let mid = linear.deflection(0.49, 0.0, [0.0, torque[1]])[1];
        assert!((mid + u.uniform_load_deflection(q, 0.49)).abs() > 1e-3);
    }

    #[test]
    fn positions_follow_the_motor_frame_and_non_finite_inputs_give_none() {
        let beam = BeamConfig::default();
        let e = BeamPositionEstimator::first_mode(&beam, 0.0).unwrap();
        let p = e.estimate(0.98, [0.5, 0.2], [0.0, 0.0]).unwrap().position_m;
        let (phi1, phi2) = frames::spherical_angles(&Vector3::from(p));
        assert!((phi1 - 0.5).abs() < 1e-12 && (phi2 - 0.2).abs() < 1e-12);
        assert!((Vector3::from(p).norm() - 0.98).abs() < 1e-12);
        // A deflected beam is foreshortened: its tip is nearer the base than l.
        let bent = e
            .estimate(0.98, [0.0, 0.0], [0.01, 0.0])
            .unwrap()
            .position_m;
        assert!(bent[0] < 0.98 && bent[0] > 0.97);
        assert!(e.estimate(0.98, [f64::NAN, 0.0], [0.0, 0.0]).is_none());
        assert!(e.estimate(0.98, [0.0, 0.0], [0.0, f64::INFINITY]).is_none());
        assert!(e.estimate(-0.1, [0.0, 0.0], [0.0, 0.0]).is_none());
        assert!(e.estimate(5.0, [0.0, 0.0], [0.0, 0.0]).is_none());
        assert!(matches!(
            BeamPositionEstimator::first_mode(&beam, f64::NAN),
            Err(EstimatorError::GravityCoefficient { .. })
        ));
        assert_eq!(
            fit_gravity_coefficient(&beam, &[], &[], &[]),
            Err(EstimatorError::FitLengths {
                attitudes: 0,
                torques: 0,
                deflections: 0
            })
        );
    }
}
