//! The inner motor-position loop of section 3.2.1 (eqs. 3-5).
//!
//! Seen from the beam side of the gear, with the coupling torque cancelled by the term
//! Gamma / (K n) of eq. (3), motor i is `theta / vartheta = k / (s (s + c))` with
//! `k = K / (n J)` and `c = v / J`. The control law
//!
//! `vartheta = C1 (theta* - theta) - C2 theta + Gamma / (K n)`,
//! `C1 = (a2 s^2 + a1 s + a0) / (s (s + h))`, `C2 = (b1 s + b0) / (s + h)`
//!
//! closes the loop `theta / theta* = k a2 (s + p)^2 / (s^2 (s + h)(s + c) + k ((a2 + b1) s^2 +
//! (a1 + b0) s + a0))`. Placing the numerator's zeros at -p and the four poles at -p gives, in
//! closed form, `h = 4p - c`, `a2 = p^2 / k`, `a1 = 2 p a2`, `a0 = p^2 a2`,
//! `b1 = (6 p^2 - h c) / k - a2`, `b0 = 4 p^3 / k - a1`, and `M(s) = 1 / (1 + s/p)^2`.
//!
//! Two discrete controllers of that structure are offered ([`DiscreteInnerDesign`]):
//! - `tustin`: eq. (4) with Table 3's parameters, discretised by Tustin. At 1 kHz its step
//!   response departs from M(s) by about 2 % of the step (the sample-and-hold lag eats into
//!   the phase margin of a loop with poles at 60 and 235 rad/s);
//! - `pole_placement` (the default): the same design done in z on the zero-order-hold motor,
//!   `C1(z) = alpha2 (z - zp)^2 / ((z - 1)(z - eta))`, `C2(z) = (beta1 z + beta0) / (z - eta)`
//!   with the four closed-loop poles and C1's zeros at zp = exp(-p Ts): the closed loop is
//!   then exactly `(1 - zp)^2 (n1 z + n0) / ((n1 + n0)(z - zp)^2)`, the sampled image of M(s).
//!
//! Either is run as partial fractions in z^-1, `C1 = K0 + K1 / (1 - z^-1) + K2 / (1 - eta z^-1)`,
//! `C2 = L0 + L2 / (1 - eta z^-1)`: an accumulator (the only state that can wind up, frozen
//! while the output is saturated in the direction it would push) and one first-order filter.

use nalgebra::{Matrix4, Vector4};

use crate::config::{InnerDiscretisation, MotorConfig};
use crate::lti::{LtiError, TransferFunction};

/// Why an inner loop could not be designed or built, with the values that were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InnerDesignError {
    #[error("inner loop: motor model k = {plant_gain}, c = {plant_pole} is not physical")]
    MotorModel { plant_gain: f64, plant_pole: f64 },
    #[error("inner loop: the pole magnitude must be positive, got {pole_rad_s}")]
    Pole { pole_rad_s: f64 },
    /// h = 4 p - c, the pole C1 and C2 share, must be positive.
    #[error(
        "inner loop: 4 p = {} does not exceed the motor pole c = {plant_pole}: h would be {}",
        4.0 * .pole_rad_s,
        4.0 * .pole_rad_s - .plant_pole
    )]
    PoleBelowMotor { pole_rad_s: f64, plant_pole: f64 },
    #[error("inner loop: unexpected motor model numerator {numerator:?}")]
    MotorNumerator { numerator: Vec<f64> },
    #[error(
        "inner loop: the discrete pole placement is singular for this motor and sample time \
         {sample_time_s} s"
    )]
    SingularPlacement { sample_time_s: f64 },
    #[error(
        "inner loop: the controllers must have the poles 1 and eta (0 < |eta| != 1): \
         C1 = {c1}, C2 = {c2}"
    )]
    ControllerPoles {
        // Boxed: two models inline would make every error here (and up to EngineError) large.
        c1: Box<TransferFunction>,
        c2: Box<TransferFunction>,
    },
    #[error("inner loop: C2 must be first order: {c2}")]
    C2Order { c2: TransferFunction },
    #[error("inner loop: the loop does not track a ramp (residual {residual})")]
    RampTracking { residual: f64 },
    #[error("inner loop: {0}")]
    Lti(#[from] LtiError),
}

/// The six parameters of eq. (4) (Table 3).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InnerLoopGains {
    pub a0: f64,
    pub a1: f64,
    pub a2: f64,
    pub b0: f64,
    pub b1: f64,
    pub h: f64,
    /// |p| of the placed poles (rad/s).
    pub pole_rad_s: f64,
    /// k = K / (n J) (rad/s^2 per volt, beam side).
    pub plant_gain: f64,
    /// c = v / J (1/s).
    pub plant_pole: f64,
}

impl InnerLoopGains {
    /// The algebraic pole placement of [21]: four closed-loop poles and C1's two zeros at
    /// -`pole_rad_s`.
    pub fn place(motor: &MotorConfig, pole_rad_s: f64) -> Result<Self, InnerDesignError> {
        let k = motor.gain_nm_per_v / (motor.gear_ratio * motor.rotor_inertia_kg_m2);
        let c = motor.viscous_friction_nm_s_per_rad / motor.rotor_inertia_kg_m2;
        let p = pole_rad_s;
        if !(k.is_finite() && k > 0.0 && c.is_finite() && c >= 0.0) {
            return Err(InnerDesignError::MotorModel {
                plant_gain: k,
                plant_pole: c,
            });
        }
        if !(p.is_finite() && p > 0.0) {
            return Err(InnerDesignError::Pole { pole_rad_s: p });
        }
        let h = 4.0 * p - c;
        if h <= 0.0 {
            return Err(InnerDesignError::PoleBelowMotor {
                pole_rad_s: p,
                plant_pole: c,
            });
        }
        let a2 = p * p / k;
        let a1 = 2.0 * p * a2;
        let a0 = p * p * a2;
        let b1 = (6.0 * p * p - h * c) / k - a2;
        let b0 = 4.0 * p.powi(3) / k - a1;
        Ok(Self {
            a0,
            a1,
            a2,
            b0,
            b1,
            h,
            pole_rad_s: p,
            plant_gain: k,
            plant_pole: c,
        })
    }

    /// C1(s) of eq. (4).
    pub fn c1(&self) -> Result<TransferFunction, LtiError> {
        TransferFunction::continuous(&[self.a2, self.a1, self.a0], &[1.0, self.h, 0.0])
    }

    /// C2(s) of eq. (4).
    pub fn c2(&self) -> Result<TransferFunction, LtiError> {
        TransferFunction::continuous(&[self.b1, self.b0], &[1.0, self.h])
    }

    /// The motor seen from the beam side, k / (s (s + c)).
    pub fn plant(&self) -> Result<TransferFunction, LtiError> {
        TransferFunction::continuous(&[self.plant_gain], &[1.0, self.plant_pole, 0.0])
    }

    /// theta / theta* computed from the loop, P C1 / (1 + P (C1 + C2)); equals M(s) exactly.
    pub fn closed_loop(&self) -> Result<TransferFunction, LtiError> {
        let (k, c) = (self.plant_gain, self.plant_pole);
        // s^2 (s + h)(s + c) + k ((a2 + b1) s^2 + (a1 + b0) s + a0).
        let den = [
            1.0,
            self.h + c,
            self.h * c + k * (self.a2 + self.b1),
            k * (self.a1 + self.b0),
            k * self.a0,
        ];
        let num = [k * self.a2, k * self.a1, k * self.a0];
        TransferFunction::continuous(&num, &den)
    }

    /// M(s) = 1 / (1 + s/p)^2 of eq. (5).
    pub fn reference_model(&self) -> Result<TransferFunction, LtiError> {
        let p = self.pole_rad_s;
        TransferFunction::continuous(&[p * p], &[1.0, 2.0 * p, p * p])
    }
}

/// A discrete inner-loop controller: C1(z) and C2(z), sharing the poles 1 and eta.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DiscreteInnerDesign {
    pub c1: TransferFunction,
    pub c2: TransferFunction,
    pub sample_time_s: f64,
}

impl DiscreteInnerDesign {
    pub fn new(
        gains: &InnerLoopGains,
        method: InnerDiscretisation,
        ts: f64,
    ) -> Result<Self, InnerDesignError> {
        match method {
            InnerDiscretisation::Tustin => Self::tustin(gains, ts),
            InnerDiscretisation::PolePlacement => Self::pole_placement(gains, ts),
        }
    }

    /// Eq. (4) discretised by Tustin.
    pub fn tustin(gains: &InnerLoopGains, ts: f64) -> Result<Self, InnerDesignError> {
        Ok(Self {
            c1: gains.c1()?.tustin(ts, None)?,
            c2: gains.c2()?.tustin(ts, None)?,
            sample_time_s: ts,
        })
    }

    /// The pole placement done in z on the zero-order-hold motor (see the module docs).
    pub fn pole_placement(gains: &InnerLoopGains, ts: f64) -> Result<Self, InnerDesignError> {
        let plant = gains.plant()?.zoh(ts)?;
        // P(z) = (n1 z + n0) / ((z - 1)(z - a)), monic denominator.
        let (n1, n0) = match plant.num.as_slice() {
            [n1, n0] => (*n1, *n0),
            [n1, n0, _] if n1.abs() < 1e-15 => (*n0, 0.0),
            other => {
                return Err(InnerDesignError::MotorNumerator {
                    numerator: other.to_vec(),
                });
            }
        };
        let d0 = crate::lti::poly::mul(&plant.den, &[1.0, -1.0]); // (z-1)^2 (z-a), cubic
        let zp = (-gains.pole_rad_s * ts).exp();
        let target = crate::lti::poly::pow(&[1.0, -zp], 4);
        // z d0 - eta d0 + (n1 z + n0)(A2 z^2 + A1 z + A0) = target, coefficients of z^3..z^0
        // (z^4 holds by itself): unknowns (eta, A2, A1, A0).
        let mut m = Matrix4::zeros();
        let mut rhs = Vector4::zeros();
        let z_d0 = [d0[0], d0[1], d0[2], d0[3], 0.0]; // z^4..z^0
        let d0_5 = [0.0, d0[0], d0[1], d0[2], d0[3]];
        for row in 0..4 {
            let power = 3 - row; // z^power, index 4 - power in 5-vectors
            let i = 4 - power;
            m[(row, 0)] = -d0_5[i];
            // (n1 z + n0)(A2 z^2 + A1 z + A0): z^3: n1 A2; z^2: n0 A2 + n1 A1; z^1: n0 A1 + n1 A0;
            // z^0: n0 A0.
            let (a2, a1, a0) = match power {
                3 => (n1, 0.0, 0.0),
                2 => (n0, n1, 0.0),
                1 => (0.0, n0, n1),
                _ => (0.0, 0.0, n0),
            };
            m[(row, 1)] = a2;
            m[(row, 2)] = a1;
            m[(row, 3)] = a0;
            rhs[row] = target[i] - z_d0[i];
        }
        let x = m
            .lu()
            .solve(&rhs)
            .ok_or(InnerDesignError::SingularPlacement { sample_time_s: ts })?;
        let (eta, big_a2, big_a1, big_a0) = (x[0], x[1], x[2], x[3]);
        let alpha2 = (big_a2 + big_a1 + big_a0) / (1.0 - zp).powi(2);
        let (alpha1, alpha0) = (-2.0 * zp * alpha2, zp * zp * alpha2);
        let beta1 = big_a2 - alpha2;
        let beta0 = alpha0 - big_a0;
        let c1 = TransferFunction::new(
            &[alpha2, alpha1, alpha0],
            &crate::lti::poly::mul(&[1.0, -1.0], &[1.0, -eta]),
            Some(ts),
        )?;
        let c2 = TransferFunction::new(&[beta1, beta0], &[1.0, -eta], Some(ts))?;
        Ok(Self {
            c1,
            c2,
            sample_time_s: ts,
        })
    }

    /// theta / theta* with the zero-order-hold motor: P C1 / (1 + P (C1 + C2)).
    pub fn closed_loop(&self, gains: &InnerLoopGains) -> Result<TransferFunction, LtiError> {
        let p = gains.plant()?.zoh(self.sample_time_s)?;
        use crate::lti::poly::{add, mul};
        // With C1 = N1 / D, C2 = N2 / E, D = (z - 1) E: closed loop P N1 / (Dp D + Np (N1 + N2 (z - 1))).
        let n_sum = add(&self.c1.num, &mul(&self.c2.num, &[1.0, -1.0]));
        let den = add(&mul(&p.den, &self.c1.den), &mul(&p.num, &n_sum));
        TransferFunction::new(&mul(&p.num, &self.c1.num), &den, Some(self.sample_time_s))
    }
}

/// The partial-fraction coefficients of an inner loop and its current states.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct InnerLoopCoefficients {
    pub k0: f64,
    pub k1: f64,
    pub k2: f64,
    pub l0: f64,
    pub l2: f64,
    pub eta: f64,
    pub volts_per_coupling_nm: f64,
    pub saturation_v: f64,
    /// The integral excess is k1 I - c2_dc theta - ramp_coefficient v + error_dc e_last.
    pub c2_dc: f64,
    pub ramp_coefficient: f64,
    pub error_dc: f64,
    pub integral: f64,
    pub filter: f64,
    pub last_error: f64,
}

/// One discrete inner loop (one motor), at a fixed sample time.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InnerLoop {
    gains: InnerLoopGains,
    design: DiscreteInnerDesign,
    /// C1 = k0 + k1 / (1 - z^-1) + k2 / (1 - eta z^-1); C2 = l0 + l2 / (1 - eta z^-1).
    k0: f64,
    k1: f64,
    k2: f64,
    l0: f64,
    l2: f64,
    eta: f64,
    /// Volts that cancel a torque of 1 N m at the beam (1 / (K n)).
    volts_per_coupling_nm: f64,
    saturation_v: f64,
    /// What [`Self::integral_excess_voltage`] still reads per rad/s on a friction-free ramp,
    /// measured at construction on the zero-order-hold motor (the sampled loop's small
    /// departures from the steady-state formulas).
    ramp_residual: f64,
    /// States: the accumulated error and the shared first-order filter.
    integral: f64,
    filter: f64,
    last_error: f64,
}

/// What the inner loop did at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InnerLoopOutput {
    /// The voltage to apply, within the saturation.
    pub voltage_v: f64,
    /// The controller asked for more than the saturation.
    pub saturated: bool,
}

impl InnerLoop {
    pub fn new(
        gains: InnerLoopGains,
        design: DiscreteInnerDesign,
        motor: &MotorConfig,
    ) -> Result<Self, InnerDesignError> {
        // C1 in z^-1: N(x) / ((1 - x)(1 - eta x)), N(x) = n2 + n1 x + n0 x^2.
        let c1 = &design.c1;
        let c2 = &design.c2;
        let eta = -(c2.den.get(1).copied().unwrap_or(0.0));
        if c1.den.len() != 3 || c2.den.len() != 2 || eta.abs() < 1e-9 || (1.0 - eta).abs() < 1e-9 {
            return Err(InnerDesignError::ControllerPoles {
                c1: Box::new(c1.clone()),
                c2: Box::new(c2.clone()),
            });
        }
        let mut n = [0.0; 3];
        let off = 3 - c1.num.len();
        n[off..].copy_from_slice(&c1.num);
        let numerator = |x: f64| n[0] + n[1] * x + n[2] * x * x;
        let k1 = numerator(1.0) / (1.0 - eta);
        let k2 = numerator(1.0 / eta) / (1.0 - 1.0 / eta);
        let k0 = n[0] - k1 - k2;
        let (m1, m0) = match c2.num.as_slice() {
            [m1, m0] => (*m1, *m0),
            [m0] => (0.0, *m0),
            _ => return Err(InnerDesignError::C2Order { c2: c2.clone() }),
        };
        Ok(Self {
            gains,
            design,
            k0,
            k1,
            k2,
            l0: -m0 / eta,
            l2: m1 + m0 / eta,
            eta,
            volts_per_coupling_nm: 1.0 / (motor.gain_nm_per_v * motor.gear_ratio),
            saturation_v: motor.saturation_v,
            ramp_residual: 0.0,
            integral: 0.0,
            filter: 0.0,
            last_error: 0.0,
        })
        .and_then(|mut lp| {
            lp.ramp_residual = lp.measure_ramp_residual()?;
            Ok(lp)
        })
    }

    /// Track a 1 rad/s ramp with the zero-order-hold motor and no friction; what the excess
    /// reads at the end is the residual per rad/s.
    fn measure_ramp_residual(&self) -> Result<f64, InnerDesignError> {
        use nalgebra::DMatrix;
        let (k, c) = (self.gains.plant_gain, self.gains.plant_pole);
        let ts = self.design.sample_time_s;
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, -c]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, k]);
        let motor =
            crate::lti::StateSpace::new(a, b, DMatrix::identity(2, 2), DMatrix::zeros(2, 1), None)
                .and_then(|m| m.zoh(ts))?;
        let mut lp = self.clone();
        lp.saturation_v = f64::INFINITY;
        lp.start_at(0.0);
        let (mut angle, mut rate) = (0.0, 0.0);
        for n in 0..2000 {
            let u = lp.step(n as f64 * ts, angle, 0.0, 0.0).voltage_v;
            let next_angle = motor.a[(0, 0)] * angle + motor.a[(0, 1)] * rate + motor.b[(0, 0)] * u;
            rate = motor.a[(1, 0)] * angle + motor.a[(1, 1)] * rate + motor.b[(1, 0)] * u;
            angle = next_angle;
        }
        let residual = lp.integral_excess_voltage(angle, 1.0);
        if residual.is_finite() {
            Ok(residual)
        } else {
            Err(InnerDesignError::RampTracking { residual })
        }
    }

    pub fn gains(&self) -> &InnerLoopGains {
        &self.gains
    }

    pub fn design(&self) -> &DiscreteInnerDesign {
        &self.design
    }

    /// What the integral action supplies beyond holding the angle and driving the viscous
    /// friction at `velocity_rad_s` (V): in a steady motion, the friction the feedforward
    /// misses. At rest the integral action balances C2's DC gain times the angle.
    pub fn integral_excess_voltage(&self, angle_rad: f64, velocity_rad_s: f64) -> f64 {
        let (c2_dc, ramp, error_dc) = self.excess_terms();
        self.k1 * self.integral - c2_dc * angle_rad - (ramp + self.ramp_residual) * velocity_rad_s
            + error_dc * self.last_error
    }

    /// C2's DC gain, the ramp's steady-state coefficient and the error's DC gain.
    fn excess_terms(&self) -> (f64, f64, f64) {
        // On a ramp theta = v t the output is the viscous voltage (c / k) v = k1 I + F - l0 theta
        // + (k0 + k2 / (1 - eta)) e: the filter F of -l2 theta lags the ramp by eta Ts / (1 - eta)
        // samples, F = -l2 (theta / (1 - eta) - eta v Ts / (1 - eta)^2), and M(s) leaves a steady
        // error e = 2 v / p.
        let one_minus = 1.0 - self.eta;
        let c2_dc = self.l0 + self.l2 / one_minus;
        let ramp = self.gains.plant_pole / self.gains.plant_gain
            - self.l2 * self.eta * self.design.sample_time_s / (one_minus * one_minus);
        (c2_dc, ramp, self.k0 + self.k2 / one_minus)
    }

    /// Move `dv` volts into (or out of) the integral action without changing anything else.
    pub fn shift_integral_voltage(&mut self, dv: f64) {
        self.integral += dv / self.k1;
    }

    pub fn coefficients(&self) -> InnerLoopCoefficients {
        let (c2_dc, ramp, error_dc) = self.excess_terms();
        InnerLoopCoefficients {
            c2_dc,
            ramp_coefficient: ramp + self.ramp_residual,
            error_dc,
            last_error: self.last_error,
            k0: self.k0,
            k1: self.k1,
            k2: self.k2,
            l0: self.l0,
            l2: self.l2,
            eta: self.eta,
            volts_per_coupling_nm: self.volts_per_coupling_nm,
            saturation_v: self.saturation_v,
            integral: self.integral,
            filter: self.filter,
        }
    }

    /// Set the states to rest at `theta` with the reference equal to it (no transient).
    pub fn start_at(&mut self, theta: f64) {
        // At rest: e = 0, F = -l2 theta / (1 - eta) and vartheta = k1 I + F - l0 theta = 0.
        self.last_error = 0.0;
        self.filter = -self.l2 * theta / (1.0 - self.eta);
        self.integral = (self.l0 * theta - self.filter) / self.k1;
    }

    /// One tick: the reference, the measured angle, the motor's load torque from the beam, and
    /// a feedforward voltage (the friction compensation).
    #[inline]
    pub fn step(
        &mut self,
        reference_rad: f64,
        angle_rad: f64,
        coupling_torque_nm: f64,
        feedforward_v: f64,
    ) -> InnerLoopOutput {
        let e = reference_rad - angle_rad;
        self.last_error = e;
        self.integral += e;
        self.filter = self.eta * self.filter + self.k2 * e - self.l2 * angle_rad;
        let rest = self.k0 * e + self.filter - self.l0 * angle_rad
            + self.volts_per_coupling_nm * coupling_torque_nm
            + feedforward_v;
        let mut v = rest + self.k1 * self.integral;
        let s = self.saturation_v;
        let saturated = v.abs() > s;
        if saturated && e * self.k1 * v > 0.0 {
            // Conditional integration: do not integrate further into the saturation.
            self.integral -= e;
            v = rest + self.k1 * self.integral;
        }
        InnerLoopOutput {
            voltage_v: v.clamp(-s, s),
            saturated,
        }
    }
}

/// Coulomb friction feedforward along the model-reference velocity, its amplitude learnt
/// during moves (an addition to the paper: its integral action alone leaves a few
/// milliradians of error at every start of motion against a friction of 40 % of the
/// saturation, and the outer loop's sub-milliradian corrections would never break the
/// motor's static friction).
///
/// The voltage is `F tanh(v_m / v_s)`, with v_m the velocity of the model reference M(s) theta*
/// and v_s small: a relay that cancels the friction of every motion the loops ask for. Its
/// amplitude must not exceed the real friction: an excess is negative friction, a relay that
/// sustains a limit cycle with the beam's first mode. So F starts at the configured Coulomb
/// friction and, while a planned move runs steadily in one direction, takes over whatever the
/// integral action supplies beyond holding the angle and driving the viscous friction
/// ([`InnerLoop::integral_excess_voltage`]): `F += gamma Ts sign(v_m) excess`, with the same
/// voltage taken out of the integral action so that the output does not jump.
/// Velocity above which the friction compensation learns (rad/s): moves, not corrections.
pub const MOVING_RAD_S: f64 = 0.05;

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrictionCompensator {
    estimate_v: f64,
    initial_v: f64,
    max_v: f64,
    velocity_scale_rad_s: f64,
    adaptation_per_tick: f64,
}

impl FrictionCompensator {
    pub fn new(
        initial_v: f64,
        max_v: f64,
        velocity_scale_rad_s: f64,
        learning_rate_per_s: f64,
        ts: f64,
    ) -> Self {
        Self {
            estimate_v: initial_v,
            initial_v,
            max_v,
            velocity_scale_rad_s,
            adaptation_per_tick: learning_rate_per_s * ts,
        }
    }

    pub fn estimate_v(&self) -> f64 {
        self.estimate_v
    }

    pub fn velocity_scale_rad_s(&self) -> f64 {
        self.velocity_scale_rad_s
    }

    /// (learning gain per tick, largest amplitude).
    pub fn learning(&self) -> (f64, f64) {
        (self.adaptation_per_tick, self.max_v)
    }

    pub fn reset(&mut self) {
        self.estimate_v = self.initial_v;
    }

    /// While the planned and the model velocities both exceed 0.05 rad/s (a move, not the
    /// loops' small corrections), move the part of the integral action that pushes along the
    /// motion into the friction amplitude. Returns the volts to take out of the integral
    /// action.
    #[inline]
    pub fn learn(
        &mut self,
        planned_velocity_rad_s: f64,
        model_velocity_rad_s: f64,
        integral_voltage: f64,
    ) -> f64 {
        if planned_velocity_rad_s.abs() < MOVING_RAD_S
            || model_velocity_rad_s.abs() < MOVING_RAD_S
            || self.max_v == 0.0
        {
            return 0.0;
        }
        let direction = model_velocity_rad_s.signum();
        let before = self.estimate_v;
        self.estimate_v = (self.estimate_v
            + self.adaptation_per_tick * direction * integral_voltage)
            .clamp(0.0, self.max_v);
        direction * (self.estimate_v - before)
    }

    /// The compensation voltage for this tick.
    #[inline]
    pub fn step(&self, model_velocity_rad_s: f64) -> f64 {
        let direction = (model_velocity_rad_s / self.velocity_scale_rad_s).tanh();
        self.estimate_v * direction
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MotorsConfig;
    use nalgebra::Complex;

    #[test]
    fn table3_is_reproduced_from_table2_and_p_minus_60() {
        let motors = MotorsConfig::default();
        // Table 3 (with its "26,7000" read as 267,000).
        let table3 = [
            [267_000.0, 8900.0, 74.2, 8900.0, 347.0, 235.1],
            [79_920.0, 2664.0, 22.2, 2664.0, 89.7, 224.6],
        ];
        for (i, row) in table3.iter().enumerate() {
            let g = InnerLoopGains::place(motors.get(i), 60.0).unwrap();
            let ours = [g.a0, g.a1, g.a2, g.b0, g.b1, g.h];
            for (j, (a, b)) in ours.iter().zip(row).enumerate() {
                assert!(
                    (a - b).abs() <= 0.005 * b,
                    "motor {i} parameter {j}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn the_placed_loop_is_m_of_s() {
        let motors = MotorsConfig::default();
        for i in 0..2 {
            let g = InnerLoopGains::place(motors.get(i), 60.0).unwrap();
            let (cl, m) = (g.closed_loop().unwrap(), g.reference_model().unwrap());
            for w in [0.1, 10.0, 60.0, 300.0, 3000.0] {
                let (a, b) = (cl.frequency_response(w), m.frequency_response(w));
                assert!((a - b).norm() < 1e-9, "motor {i} w {w}: {a} vs {b}");
            }
            for p in cl.poles() {
                assert!((p - Complex::new(-60.0, 0.0)).norm() < 0.05, "{p}");
            }
        }
    }

    #[test]
    fn the_discrete_controller_is_tustin_of_c1_and_c2() {
        // Open loop, friction feedforward off: the output to e (theta = 0) is Tustin(C1) e, and
        // to theta with theta* = theta it is -Tustin(C2) theta, sample by sample.
        use crate::lti::StateSpace;
        use nalgebra::DVector;
        let motor = MotorsConfig::default().azimuth;
        let g = InnerLoopGains::place(&motor, 60.0).unwrap();
        let ts = 1e-3;
        let input: Vec<f64> = (0..500)
            .map(|k| 1e-3 * ((k as f64 * 0.37).sin() + 0.2))
            .collect();
        let seq: Vec<DVector<f64>> = input.iter().map(|&x| DVector::from_element(1, x)).collect();
        for (tf, drive_error) in [(g.c1().unwrap(), true), (g.c2().unwrap(), false)] {
            let ss = StateSpace::from_transfer_function(&tf.tustin(ts, None).unwrap()).unwrap();
            let expected = ss.simulate(&seq).unwrap();
            let d = DiscreteInnerDesign::tustin(&g, ts).unwrap();
            let mut lp = InnerLoop::new(g, d, &motor).unwrap();
            lp.saturation_v = f64::INFINITY;
            for (k, &x) in input.iter().enumerate() {
                let out = if drive_error {
                    lp.step(x, 0.0, 0.0, 0.0).voltage_v
                } else {
                    -lp.step(x, x, 0.0, 0.0).voltage_v
                };
                let want = expected[k][0];
                assert!(
                    (out - want).abs() < 1e-9 * (1.0 + want.abs()),
                    "tick {k}: {out} vs {want}"
                );
            }
        }
    }

    #[test]
    fn the_discrete_pole_placement_gives_the_sampled_m_of_s() {
        let motors = MotorsConfig::default();
        let ts = 1e-3;
        for i in 0..2 {
            let g = InnerLoopGains::place(motors.get(i), 60.0).unwrap();
            let d = DiscreteInnerDesign::pole_placement(&g, ts).unwrap();
            let cl = d.closed_loop(&g).unwrap();
            let zp = (-60.0 * ts).exp();
            // Four poles at zp, two cancelled by C1's zeros: a double pole remains.
            let poles = cl.poles();
            assert_eq!(poles.len(), 4);
            for p in poles {
                assert!((p - Complex::new(zp, 0.0)).norm() < 2e-3, "{p}");
            }
            assert!((cl.dc_gain() - 1.0).abs() < 1e-9);
            // Its step response follows the continuous M(s) within a fraction of a percent.
            let mut sos = cl.to_sos().unwrap();
            let mut worst: f64 = 0.0;
            for k in 0..300 {
                // The input steps at sample 0; y[k] is the angle at t = k Ts.
                let y = sos.step(1.0);
                let t = k as f64 * ts;
                worst = worst.max((y - (1.0 - (1.0 + 60.0 * t) * (-60.0 * t).exp())).abs());
            }
            assert!(worst < 0.01, "motor {i}: {worst}");
            // The Tustin version of eq. (4) is the paper's controller, less exact at 1 kHz.
            let t = DiscreteInnerDesign::tustin(&g, ts)
                .unwrap()
                .closed_loop(&g)
                .unwrap();
            assert!((t.dc_gain() - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn the_coupling_term_cancels_the_beam_torque() {
        let motor = MotorsConfig::default().azimuth;
        let g = InnerLoopGains::place(&motor, 60.0).unwrap();
        let d = DiscreteInnerDesign::pole_placement(&g, 1e-3).unwrap();
        let mut lp = InnerLoop::new(g, d, &motor).unwrap();
        let v = lp.step(0.0, 0.0, 0.03, 0.0).voltage_v;
        // n K vartheta equals the torque.
        assert!((v * motor.gain_nm_per_v * motor.gear_ratio - 0.03).abs() < 1e-12);
    }

    #[test]
    fn started_at_an_angle_it_holds_it_without_a_kick() {
        let motor = MotorsConfig::default().attitude;
        let g = InnerLoopGains::place(&motor, 60.0).unwrap();
        for method in [
            InnerDiscretisation::Tustin,
            InnerDiscretisation::PolePlacement,
        ] {
            let d = DiscreteInnerDesign::new(&g, method, 1e-3).unwrap();
            let mut lp = InnerLoop::new(g, d, &motor).unwrap();
            lp.start_at(0.3);
            for _ in 0..100 {
                let out = lp.step(0.3, 0.3, 0.0, 0.0);
                assert!(out.voltage_v.abs() < 1e-9, "{}", out.voltage_v);
            }
        }
    }

    #[test]
    fn saturation_clamps_and_does_not_wind_up() {
        let motor = MotorsConfig::default().azimuth;
        let g = InnerLoopGains::place(&motor, 60.0).unwrap();
        let d = DiscreteInnerDesign::pole_placement(&g, 1e-3).unwrap();
        let mut lp = InnerLoop::new(g, d, &motor).unwrap();
        // A large error held for a second: clamped output, integrator frozen.
        for _ in 0..1000 {
            let out = lp.step(1.0, 0.0, 0.0, 0.0);
            assert!(out.saturated && out.voltage_v == motor.saturation_v);
        }
        let integral = lp.integral;
        // Without anti-windup the accumulated error would be 1000 rad (one per tick).
        assert!(integral.abs() < 1.0, "{integral}");
        // Once the error is gone the output leaves saturation as fast as C1's own filter
        // 1/(s + h) forgets (a few 1/h = 4 ms), not after unwinding a second of integral.
        let settled = (0..40).map(|_| lp.step(0.0, 0.0, 0.0, 0.0)).last().unwrap();
        // What remains is the small frozen integral (half a tick of the last error, Tustin).
        let remaining = lp.k1 * lp.integral;
        assert!(lp.integral.abs() < 1.0 && (settled.voltage_v - remaining).abs() < 0.01);
        assert!(!settled.saturated, "{settled:?}");
    }

    #[test]
    fn place_refuses_a_non_physical_request() {
        let motor = MotorsConfig::default().azimuth;
        assert_eq!(
            InnerLoopGains::place(&motor, -60.0),
            Err(InnerDesignError::Pole { pole_rad_s: -60.0 })
        );
        assert!(matches!(
            InnerLoopGains::place(&motor, 1.0), // 4 p < c
            Err(InnerDesignError::PoleBelowMotor {
                pole_rad_s: 1.0,
                ..
            })
        ));
        let mut bad = motor.clone();
        bad.rotor_inertia_kg_m2 = 0.0;
        assert!(matches!(
            InnerLoopGains::place(&bad, 60.0),
            Err(InnerDesignError::MotorModel { .. })
        ));
    }
}
