//! The antenna's control system (section 3.2 of the paper), both axes, at the tick rate.
//!
//! - [`inner`]: the motor-position loops of eqs. (3)-(5), designed by pole placement.
//! - [`outer`]: the vibration-damping loop of Fig. 5b: feedforward Q(s), expected torque
//!   P(s) M(s) phi*, gravity removal and the controller R(s).
//! - [`design`]: the frequency-domain design tool (eq. 7 from a margin and a crossover,
//!   margins of every mode, spillover, Nyquist and Bode data, closed-loop modes, the integer-
//!   order equivalent).
//! - [`Controller`]: the two axes together, three modes switchable at run time without a bump,
//!   the attitude's gain scheduling of the azimuthal axis (an addition to the paper, which
//!   designs both axes at theta2 = 0: at attitude theta2 motor 1 turns the azimuthal plane by
//!   cos(theta2) theta1, so its load is cos(theta2) Gamma_1 and the azimuthal loop sees
//!   cos(theta2) G(s); the controller divides that factor out), and the safety rules: a non-finite input or a motor saturated for longer than
//!   `max_saturation_s` latches a fault, and a faulted controller commands zero volts.

pub mod design;
pub mod inner;
pub mod outer;

use nalgebra::{DMatrix, Matrix2, Vector2};

use crate::config::{Config, ControlMode, FractionalMethod};
use crate::fractional::{Discretisation, FractionalError, FractionalLag, Generating};
use crate::lti::{LtiError, StateSpace};
use crate::trajectory::ReferenceSample;
use design::{DesignError, OuterLoopPlant};
use inner::{
    DiscreteInnerDesign, FrictionCompensator, InnerDesignError, InnerLoop, InnerLoopGains,
};
use outer::{OuterLoop, OuterLoopOutput};

/// The smallest cos(theta2) the azimuthal gain scheduling divides by (about 78 degrees of
/// attitude): nearer the vertical the azimuthal plane degenerates.
pub const MIN_ATTITUDE_COSINE: f64 = 0.2;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// The configured outer-loop operator or its discretisation was refused.
    #[error("control design: {0}")]
    Fractional(#[from] FractionalError),
    /// The outer loop's or the reference model's filters could not be built.
    #[error("control design: {0}")]
    Lti(#[from] LtiError),
    /// The integer-order equivalent of the outer loop could not be designed.
    #[error("control design: {0}")]
    OuterDesign(#[from] DesignError),
    #[error("control design: {0}")]
    InnerDesign(#[from] InnerDesignError),
}

/// Why a controller stopped driving the motors. Latched until [`Controller::start_at`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ControlFault {
    /// A reference, an encoder angle or a torque was NaN or infinite.
    NonFiniteInput,
    /// A motor stayed saturated longer than `control.max_saturation_s` (axis 0 or 1).
    ActuatorSaturated { axis: usize },
    /// The controller computed a voltage that is NaN or infinite from finite inputs (its
    /// filters' states ran away): the controller's fault, not left to the hardware's write.
    NonFiniteOutput,
}

impl ControlFault {
    pub fn code(&self) -> i64 {
        match self {
            ControlFault::NonFiniteInput => 1,
            ControlFault::ActuatorSaturated { axis } => 2 + *axis as i64,
            ControlFault::NonFiniteOutput => 4,
        }
    }
}

/// What the controller reads at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlInput {
    /// The desired tip angles phi* (azimuth, attitude) and their derivatives.
    pub reference: [ReferenceSample; 2],
    /// Measured motor angles, beam side (rad).
    pub encoder_rad: [f64; 2],
    /// Measured coupling torques Gamma_1^coup, Gamma_2^coup (N m), signed as eq. (2).
    pub coupling_torque_nm: [f64; 2],
}

/// What the controller commands at one tick, with what it saw on the way.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    pub voltage_v: [f64; 2],
    /// theta*, the motor references given to the inner loops (rad).
    pub motor_reference_rad: [f64; 2],
    /// The torque error R(s) sees (N m).
    pub torque_error_nm: [f64; 2],
    pub saturated: [bool; 2],
    pub fault: Option<ControlFault>,
}

/// M(s) = p^2 / (s + p)^2 in state form (angle, rate), zero-order hold: the model reference
/// whose velocity drives the friction feedforward.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct ReferenceModel {
    a: Matrix2<f64>,
    b: Vector2<f64>,
    x: Vector2<f64>,
}

impl ReferenceModel {
    fn new(pole: f64, ts: f64) -> Result<Self, ControlError> {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -pole * pole, -2.0 * pole]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, pole * pole]);
        let ss = StateSpace::new(a, b, DMatrix::identity(2, 2), DMatrix::zeros(2, 1), None)
            .and_then(|s| s.zoh(ts))?;
        Ok(Self {
            a: Matrix2::from_iterator(ss.a.iter().copied()),
            b: Vector2::new(ss.b[(0, 0)], ss.b[(1, 0)]),
            x: Vector2::zeros(),
        })
    }
    /// Advance with the input u; the rate at the next tick (the direction the motor is about
    /// to move in).
    #[inline]
    fn step(&mut self, u: f64) -> f64 {
        self.x = self.a * self.x + self.b * u;
        self.x[1]
    }
}

/// One axis's numbers (see [`Controller::coefficients`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AxisCoefficients {
    pub inner: inner::InnerLoopCoefficients,
    pub outer: outer::OuterLoopCoefficients,
    /// Zero-order-hold M(s) in state form (angle, rate): a row-major, b.
    pub reference_model_a: [f64; 4],
    pub reference_model_b: [f64; 2],
    pub reference_model_state: [f64; 2],
    pub friction_v: f64,
    pub friction_velocity_scale_rad_s: f64,
    pub friction_learning_per_tick: f64,
    pub friction_max_v: f64,
    pub friction_moving_rad_s: f64,
    pub switch_offset: f64,
}

/// The whole controller's numbers.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ControllerCoefficients {
    pub mode: ControlMode,
    /// rho g l^2 / 2 (0 without gravity compensation).
    pub gravity_torque_nm: f64,
    pub min_attitude_cosine: f64,
    pub switch_decay: f64,
    pub max_saturated_ticks: u64,
    pub axes: [AxisCoefficients; 2],
}

/// Both axes' inner and outer loops.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Controller {
    mode: ControlMode,
    inner: [InnerLoop; 2],
    outer: [OuterLoop; 2],
    reference_model: [ReferenceModel; 2],
    friction: [FrictionCompensator; 2],
    fractional: FractionalLag,
    integer: FractionalLag,
    /// rho g l^2 / 2: the attitude torque of gravity at theta2 = 0 (N m).
    gravity_torque_nm: f64,
    gravity_compensation: bool,
    /// A mode switch's jump of theta*, fading out by `switch_decay` per tick.
    switch_offset: [f64; 2],
    switch_decay: f64,
    /// theta* each mode would command, from the last tick (for bumpless switching).
    last_candidates: [[f64; 2]; 3],
    saturated_ticks: [u64; 2],
    max_saturated_ticks: u64,
    fault: Option<ControlFault>,
    tick_s: f64,
}

fn mode_index(mode: ControlMode) -> usize {
    match mode {
        ControlMode::MotorOnly => 0,
        ControlMode::Complete => 1,
        ControlMode::Integer => 2,
    }
}

impl Controller {
    /// The controllers of `config.control` for the antenna of `config` (its nominal motors
    /// and beam: the plant the controllers are designed for, not necessarily the one they
    /// drive).
    pub fn new(config: &Config) -> Result<Self, ControlError> {
        config.validate()?;
        let c = &config.control;
        let ts = config.simulation.tick_s;
        let fractional = FractionalLag::new(
            c.outer_gain_rad_per_nm,
            c.outer_zero_time_constant_s,
            c.outer_pole_time_constant_s,
            c.outer_order,
        )?;
        let integer = match (c.integer_gain_rad_per_nm, c.integer_time_constant_s) {
            (Some(k), Some(t)) => FractionalLag::new(k, 0.0, t, 1.0)?,
            _ => {
                // Designed on the identified modes, or on eq. (2) as in the paper, with this
                // configuration's inner pole.
                let plant = if c.plant_modes.is_empty() {
                    let mut paper = OuterLoopPlant::paper();
                    paper.inner_pole_rad_s = c.inner_pole_rad_s;
                    paper
                } else {
                    OuterLoopPlant::from_modes(&c.plant_modes, c.inner_pole_rad_s)
                };
                design::integer_equivalent(&plant, &fractional)?
            }
        };
        let method = match c.fractional_method {
            FractionalMethod::Oustaloup => Discretisation::OUSTALOUP,
            FractionalMethod::GrunwaldLetnikov => Discretisation::GrunwaldLetnikov {
                memory: c.fractional_memory,
                generating: Generating::Tustin,
            },
        };
        let beam = &config.beam;
        let w1 = c.first_mode_rad_s;
        // P(s) = (3 EI / l^2)(Q(s) - 1) = (3 EI / (l^2 omega_1^2)) s^2.
        let feedforward_torque = 3.0 * beam.flexural_rigidity() / (beam.length_m.powi(2) * w1 * w1);
        type Axis = (InnerLoop, OuterLoop, ReferenceModel, FrictionCompensator);
        let make_axis = |i: usize| -> Result<Axis, ControlError> {
            let motor = config.motors.get(i);
            let gains = InnerLoopGains::place(motor, c.inner_pole_rad_s)?;
            let coulomb = if c.coulomb_compensation {
                motor.coulomb_friction_v
            } else {
                0.0
            };
            let friction = FrictionCompensator::new(
                coulomb,
                if c.coulomb_compensation {
                    motor.saturation_v
                } else {
                    0.0
                },
                c.friction_velocity_scale_rad_s,
                c.friction_learning_rate_per_s,
                ts,
            );
            let discrete = DiscreteInnerDesign::new(&gains, c.inner_discretisation, ts)?;
            let inner = InnerLoop::new(gains, discrete, motor)?;
            let filter = fractional.discretise(method, ts)?;
            let outer = OuterLoop::new(
                w1,
                feedforward_torque,
                c.inner_pole_rad_s,
                filter,
                integer.gain,
                integer.pole_time_constant_s,
            )?;
            Ok((
                inner,
                outer,
                ReferenceModel::new(c.inner_pole_rad_s, ts)?,
                friction,
            ))
        };
        let (i0, o0, m0, f0) = make_axis(0)?;
        let (i1, o1, m1, f1) = make_axis(1)?;
        let mut controller = Self {
            mode: c.mode,
            inner: [i0, i1],
            outer: [o0, o1],
            reference_model: [m0, m1],
            friction: [f0, f1],
            fractional,
            integer,
            gravity_torque_nm: 0.5
                * beam.density_kg_per_m
                * config.simulation.gravity_m_s2
                * beam.length_m.powi(2)
                + beam.tip_mass_kg * config.simulation.gravity_m_s2 * beam.length_m,
            gravity_compensation: c.gravity_compensation,
            switch_offset: [0.0; 2],
            switch_decay: (-ts / c.switch_time_constant_s).exp(),
            last_candidates: [[0.0; 2]; 3],
            saturated_ticks: [0; 2],
            max_saturated_ticks: (c.max_saturation_s / ts).ceil() as u64,
            fault: None,
            tick_s: ts,
        };
        controller.start_at(config.simulation.initial_theta_rad);
        Ok(controller)
    }

    /// Rest at the motor angles `theta`, references equal to them, faults cleared. Non-finite
    /// angles latch the `NonFiniteInput` fault instead (zero volts until a good start).
    pub fn start_at(&mut self, theta: [f64; 2]) {
        if !theta.iter().all(|t| t.is_finite()) {
            self.fault = Some(ControlFault::NonFiniteInput);
            return;
        }
        for i in 0..2 {
            self.inner[i].start_at(theta[i]);
            self.outer[i].settle(0.0);
            self.reference_model[i].x = Vector2::new(theta[i], 0.0);
            self.friction[i].reset();
            for c in &mut self.last_candidates {
                c[i] = theta[i];
            }
        }
        self.switch_offset = [0.0; 2];
        self.saturated_ticks = [0; 2];
        self.fault = None;
    }

    pub fn mode(&self) -> ControlMode {
        self.mode
    }

    /// Change mode at the next tick; the motor references blend from the old mode's to the
    /// new one's over `switch_time_constant_s`.
    pub fn set_mode(&mut self, mode: ControlMode) {
        if mode == self.mode {
            return;
        }
        let (old, new) = (mode_index(self.mode), mode_index(mode));
        for i in 0..2 {
            self.switch_offset[i] += self.last_candidates[old][i] - self.last_candidates[new][i];
        }
        self.mode = mode;
    }

    pub fn fault(&self) -> Option<ControlFault> {
        self.fault
    }

    pub fn fractional_controller(&self) -> &FractionalLag {
        &self.fractional
    }

    pub fn integer_controller(&self) -> &FractionalLag {
        &self.integer
    }

    pub fn inner_gains(&self, axis: usize) -> &InnerLoopGains {
        self.inner[axis.min(1)].gains()
    }

    pub fn inner_design(&self, axis: usize) -> &DiscreteInnerDesign {
        self.inner[axis.min(1)].design()
    }

    pub fn tick_s(&self) -> f64 {
        self.tick_s
    }

    /// Every coefficient and state the controller steps with, axis by axis (for inspection,
    /// and for re-implementations such as the benchmark's NumPy baseline to check against).
    pub fn coefficients(&self) -> ControllerCoefficients {
        let axis = |i: usize| AxisCoefficients {
            inner: self.inner[i].coefficients(),
            outer: self.outer[i].coefficients(),
            reference_model_a: [
                self.reference_model[i].a[(0, 0)],
                self.reference_model[i].a[(0, 1)],
                self.reference_model[i].a[(1, 0)],
                self.reference_model[i].a[(1, 1)],
            ],
            reference_model_b: [self.reference_model[i].b[0], self.reference_model[i].b[1]],
            reference_model_state: [self.reference_model[i].x[0], self.reference_model[i].x[1]],
            friction_v: self.friction[i].estimate_v(),
            friction_velocity_scale_rad_s: self.friction[i].velocity_scale_rad_s(),
            friction_learning_per_tick: self.friction[i].learning().0,
            friction_max_v: self.friction[i].learning().1,
            friction_moving_rad_s: inner::MOVING_RAD_S,
            switch_offset: self.switch_offset[i],
        };
        ControllerCoefficients {
            mode: self.mode,
            gravity_torque_nm: if self.gravity_compensation {
                self.gravity_torque_nm
            } else {
                0.0
            },
            min_attitude_cosine: MIN_ATTITUDE_COSINE,
            switch_decay: self.switch_decay,
            max_saturated_ticks: self.max_saturated_ticks,
            axes: [axis(0), axis(1)],
        }
    }

    /// The friction compensation's current amplitudes (V).
    pub fn friction_estimate_v(&self) -> [f64; 2] {
        [self.friction[0].estimate_v(), self.friction[1].estimate_v()]
    }

    /// Gravity's share of the attitude coupling torque at attitude theta2 (N m).
    pub fn gravity_torque_nm(&self, attitude_rad: f64) -> f64 {
        if self.gravity_compensation {
            self.gravity_torque_nm * attitude_rad.cos()
        } else {
            0.0
        }
    }

    fn input_is_finite(input: &ControlInput) -> bool {
        input
            .encoder_rad
            .iter()
            .chain(&input.coupling_torque_nm)
            .all(|x| x.is_finite())
            && input.reference.iter().all(|r| {
                [r.position, r.velocity, r.acceleration, r.jerk, r.snap]
                    .iter()
                    .all(|x| x.is_finite())
            })
    }

    /// One tick. Allocation free.
    pub fn step(&mut self, input: &ControlInput) -> ControlOutput {
        if self.fault.is_none() && !Self::input_is_finite(input) {
            self.fault = Some(ControlFault::NonFiniteInput);
        }
        if let Some(fault) = self.fault {
            return ControlOutput {
                fault: Some(fault),
                ..Default::default()
            };
        }
        let gravity = [0.0, self.gravity_torque_nm(input.encoder_rad[1])];
        // At attitude theta2 the azimuthal plane turns by cos(theta2) theta1: motor 1 carries
        // cos(theta2) of that plane's moment, and the azimuthal loop sees cos(theta2) G(s).
        let c2 = input.encoder_rad[1].cos().max(MIN_ATTITUDE_COSINE);
        let motor_load = [
            c2 * input.coupling_torque_nm[0],
            input.coupling_torque_nm[1],
        ];
        let loop_torque = [
            input.coupling_torque_nm[0] / c2,
            input.coupling_torque_nm[1] - gravity[1],
        ];
        let mut out = ControlOutput::default();
        for i in 0..2 {
            let r = &input.reference[i];
            let o: OuterLoopOutput = self.outer[i].step(r, loop_torque[i]);
            let candidates = [
                r.position,
                o.feedforward_rad - o.fractional_correction_rad,
                o.feedforward_rad - o.integer_correction_rad,
            ];
            for (m, c) in candidates.iter().enumerate() {
                self.last_candidates[m][i] = *c;
            }
            let theta_ref = candidates[mode_index(self.mode)] + self.switch_offset[i];
            self.switch_offset[i] *= self.switch_decay;
            let model_velocity = self.reference_model[i].step(theta_ref);
            let excess =
                self.inner[i].integral_excess_voltage(input.encoder_rad[i], model_velocity);
            let learnt = self.friction[i].learn(r.velocity, model_velocity, excess);
            self.inner[i].shift_integral_voltage(-learnt);
            let friction = self.friction[i].step(model_velocity);
            let v = self.inner[i].step(theta_ref, input.encoder_rad[i], motor_load[i], friction);
            out.voltage_v[i] = v.voltage_v;
            out.saturated[i] = v.saturated;
            out.motor_reference_rad[i] = theta_ref;
            out.torque_error_nm[i] = o.torque_error_nm;
            self.saturated_ticks[i] = if v.saturated {
                self.saturated_ticks[i] + 1
            } else {
                0
            };
            if self.saturated_ticks[i] > self.max_saturated_ticks {
                self.fault = Some(ControlFault::ActuatorSaturated { axis: i });
            }
        }
        if self.fault.is_none() && !out.voltage_v.iter().all(|v| v.is_finite()) {
            self.fault = Some(ControlFault::NonFiniteOutput);
        }
        if let Some(fault) = self.fault {
            return ControlOutput {
                fault: Some(fault),
                saturated: out.saturated,
                ..Default::default()
            };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_rest(theta: [f64; 2], torque: [f64; 2]) -> ControlInput {
        ControlInput {
            reference: theta.map(|p| ReferenceSample {
                position: p,
                ..Default::default()
            }),
            encoder_rad: theta,
            coupling_torque_nm: torque,
        }
    }

    #[test]
    fn at_rest_with_the_gravity_torque_it_commands_only_the_torque_cancellation() {
        let config = Config::default();
        let mut c = Controller::new(&config).unwrap();
        let theta = [0.0, 0.2];
        c.start_at(theta);
        let g = c.gravity_torque_nm(0.2);
        assert!((g - 0.5 * 4.7e-3 * 9.81 * 0.98 * 0.98 * 0.2f64.cos()).abs() < 1e-12);
        for _ in 0..200 {
            let out = c.step(&at_rest(theta, [0.0, g]));
            assert!(out.fault.is_none());
            assert!((out.motor_reference_rad[1] - 0.2).abs() < 1e-9);
            // vartheta = Gamma / (K n): 0.3 V per N m.
            let expected = g / (0.003 * 100.0);
            assert!(
                (out.voltage_v[1] - expected).abs() < 1e-9,
                "{:?}",
                out.voltage_v
            );
            assert!(out.voltage_v[0].abs() < 1e-12);
        }
    }

    #[test]
    fn a_nan_from_a_sensor_latches_a_fault_and_zero_volts() {
        let mut c = Controller::new(&Config::default()).unwrap();
        let mut input = at_rest([0.0, 0.0], [0.01, 0.0]);
        assert!(c.step(&input).fault.is_none());
        input.coupling_torque_nm[1] = f64::NAN;
        let out = c.step(&input);
        assert_eq!(out.fault, Some(ControlFault::NonFiniteInput));
        assert_eq!(out.voltage_v, [0.0, 0.0]);
        // Latched: good input does not clear it, start_at does.
        let good = at_rest([0.0, 0.0], [0.01, 0.0]);
        assert_eq!(c.step(&good).fault, Some(ControlFault::NonFiniteInput));
        c.start_at([0.0, 0.0]);
        assert!(c.step(&good).fault.is_none());
        // A start at a non-finite angle is a fault too, not a NaN voltage later.
        c.start_at([f64::NAN, 0.0]);
        let out = c.step(&good);
        assert_eq!(out.fault, Some(ControlFault::NonFiniteInput));
        assert_eq!(out.voltage_v, [0.0, 0.0]);
        let mut bad_reference = good;
        bad_reference.reference[0].acceleration = f64::INFINITY;
        assert_eq!(
            c.step(&bad_reference).fault,
            Some(ControlFault::NonFiniteInput)
        );
    }

    #[test]
    fn finite_inputs_that_overflow_the_filters_latch_a_fault_not_a_nan_voltage() {
        let mut c = Controller::new(&Config::default()).unwrap();
        let mut input = at_rest([0.0, 0.0], [0.0, 0.0]);
        input.reference[0].position = f64::MAX;
        input.reference[0].velocity = -f64::MAX;
        input.reference[0].acceleration = f64::MAX;
        let out = (0..3).map(|_| c.step(&input)).last().unwrap();
        assert_eq!(out.fault, Some(ControlFault::NonFiniteOutput));
        assert_eq!(out.voltage_v, [0.0, 0.0]);
        assert_eq!(ControlFault::NonFiniteOutput.code(), 4);
    }

    #[test]
    fn a_motor_held_in_saturation_becomes_a_fault() {
        let config = Config::default();
        let mut c = Controller::new(&config).unwrap();
        // The reference far away and the motor not moving (blocked).
        let mut input = at_rest([0.0, 0.0], [0.0, 0.0]);
        input.reference[0].position = 1.0;
        let limit = (config.control.max_saturation_s / config.simulation.tick_s) as usize;
        for k in 0..limit {
            let out = c.step(&input);
            assert!(out.fault.is_none(), "tick {k}");
            assert!(out.saturated[0] && out.voltage_v[0] == 1.2);
        }
        let out = (0..5).map(|_| c.step(&input)).last().unwrap();
        assert_eq!(out.fault, Some(ControlFault::ActuatorSaturated { axis: 0 }));
        assert_eq!(out.voltage_v, [0.0, 0.0]);
    }

    #[test]
    fn switching_modes_does_not_jump_the_motor_reference() {
        // The motors are held still here, so let them saturate without a fault.
        let mut config = Config::default();
        config.control.max_saturation_s = 100.0;
        let mut c = Controller::new(&config).unwrap();
        // A torque error makes the complete mode's theta* differ from the motor-only one.
        let input = at_rest([0.1, 0.0], [0.004, 0.0]);
        c.set_mode(ControlMode::MotorOnly);
        let mut last = c.step(&input).motor_reference_rad[0];
        for _ in 0..500 {
            last = c.step(&input).motor_reference_rad[0];
        }
        for mode in [
            ControlMode::Complete,
            ControlMode::Integer,
            ControlMode::MotorOnly,
        ] {
            c.set_mode(mode);
            let mut max_jump: f64 = 0.0;
            for _ in 0..1000 {
                let now = c.step(&input).motor_reference_rad[0];
                max_jump = max_jump.max((now - last).abs());
                last = now;
            }
            // Without blending the reference would jump by R(0) * 0.004 = 8.6 mrad.
            assert!(max_jump < 3e-4, "{mode:?}: jump {max_jump}");
        }
        // And the complete mode ends where it should: theta* = phi* - R(0) * error.
        c.set_mode(ControlMode::Complete);
        for _ in 0..2000 {
            last = c.step(&input).motor_reference_rad[0];
        }
        assert!((last - (0.1 - 2.16 * 0.004)).abs() < 1e-6, "{last}");
    }

    #[test]
    fn the_integer_equivalent_is_designed_from_eq2() {
        let c = Controller::new(&Config::default()).unwrap();
        let ri = c.integer_controller();
        assert_eq!(ri.order, 1.0);
        // Same phase at the first crossover: alpha atan(eta) equal for both controllers.
        let wc = 13.35;
        let (lag_f, lag_i) = (
            -c.fractional_controller().frequency_response(wc).arg(),
            -ri.frequency_response(wc).arg(),
        );
        assert!((lag_f - lag_i).abs() < 0.01, "{lag_f} vs {lag_i}");
    }
}
