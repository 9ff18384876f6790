//! The outer vibration-damping loop of one axis (section 3.2.2, Fig. 5b):
//!
//! `theta* = Q(s) phi* - R(s) (Gamma - Gamma_g - P(s) M(s) phi*)`,
//!
//! with `Q(s) = 1 + s^2 / omega_1^2` applied to the analytic second derivative of the reference
//! (never a numerical one), `P(s) M(s) phi* = (3 EI / (l^2 omega_1^2)) M(s) [phi*'']` the torque
//! the feedforward itself should cause, `Gamma_g` the gravity torque, and `R(s)` either the
//! fractional-order controller or its integer-order equivalent. Both controllers run every
//! tick on the same torque error, so that switching between them is bumpless.

use crate::fractional::FractionalFilter;
use crate::lti::{LtiError, SecondOrderSections, TransferFunction};
use crate::trajectory::ReferenceSample;

/// One axis's outer loop.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OuterLoop {
    first_mode_rad_s: f64,
    feedforward_torque_nm_s2_per_rad: f64,
    /// M(s) applied to phi*'', for the expected torque P M phi*.
    expected_acceleration: SecondOrderSections,
    fractional: FractionalFilter,
    integer: SecondOrderSections,
}

/// What one tick of the outer loop produced.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OuterLoopOutput {
    /// Q(s) phi* (rad).
    pub feedforward_rad: f64,
    /// Gamma - Gamma_g - P M phi* (N m): what R(s) sees.
    pub torque_error_nm: f64,
    /// R(s) of the torque error, fractional and integer-order (rad).
    pub fractional_correction_rad: f64,
    pub integer_correction_rad: f64,
}

impl OuterLoop {
    pub fn new(
        first_mode_rad_s: f64,
        feedforward_torque_nm_s2_per_rad: f64,
        inner_pole_rad_s: f64,
        fractional: FractionalFilter,
        integer_gain: f64,
        integer_time_constant_s: f64,
    ) -> Result<Self, LtiError> {
        let ts = fractional.sample_time_s();
        let p = inner_pole_rad_s;
        let m = TransferFunction::continuous(&[p * p], &[1.0, 2.0 * p, p * p])?.tustin(ts, None)?;
        let integer =
            TransferFunction::continuous(&[integer_gain], &[integer_time_constant_s, 1.0])?
                .tustin(ts, None)?;
        Ok(Self {
            first_mode_rad_s,
            feedforward_torque_nm_s2_per_rad,
            expected_acceleration: m.to_sos()?,
            fractional,
            integer: integer.to_sos()?,
        })
    }

    /// Start with every filter at rest for a constant reference and torque error.
    pub fn settle(&mut self, torque_error_nm: f64) {
        self.expected_acceleration.settle_to(0.0);
        self.fractional.settle_to(torque_error_nm);
        self.integer.settle_to(torque_error_nm);
    }

    /// One tick, given the reference and the measured coupling torque minus gravity.
    #[inline]
    pub fn step(
        &mut self,
        reference: &ReferenceSample,
        torque_minus_gravity_nm: f64,
    ) -> OuterLoopOutput {
        let w2 = self.first_mode_rad_s * self.first_mode_rad_s;
        let feedforward_rad = reference.position + reference.acceleration / w2;
        let expected = self.feedforward_torque_nm_s2_per_rad
            * self.expected_acceleration.step(reference.acceleration);
        let torque_error_nm = torque_minus_gravity_nm - expected;
        OuterLoopOutput {
            feedforward_rad,
            torque_error_nm,
            fractional_correction_rad: self.fractional.step(torque_error_nm),
            integer_correction_rad: self.integer.step(torque_error_nm),
        }
    }

    pub fn fractional(&self) -> &FractionalFilter {
        &self.fractional
    }

    pub fn coefficients(&self) -> OuterLoopCoefficients {
        let (taps, gain, sections) = self.fractional.coefficients();
        OuterLoopCoefficients {
            first_mode_rad_s: self.first_mode_rad_s,
            feedforward_torque_nm_s2_per_rad: self.feedforward_torque_nm_s2_per_rad,
            expected_acceleration_gain: self.expected_acceleration.gain,
            expected_acceleration_sections: self.expected_acceleration.coefficients(),
            fractional_fir_taps: taps,
            fractional_gain: gain,
            fractional_sections: sections,
            integer_gain: self.integer.gain,
            integer_sections: self.integer.coefficients(),
        }
    }
}

/// Every number of an outer loop, for inspection and for re-implementations to check
/// against (sections are [b0, b1, b2, a1, a2]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OuterLoopCoefficients {
    pub first_mode_rad_s: f64,
    pub feedforward_torque_nm_s2_per_rad: f64,
    pub expected_acceleration_gain: f64,
    pub expected_acceleration_sections: Vec<[f64; 5]>,
    pub fractional_fir_taps: Vec<f64>,
    pub fractional_gain: f64,
    pub fractional_sections: Vec<[f64; 5]>,
    pub integer_gain: f64,
    pub integer_sections: Vec<[f64; 5]>,
}
