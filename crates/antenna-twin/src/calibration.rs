//! Calibrations that, as in the paper, fit an estimator's free parameter against the
//! finite-element model (here: the twin).

use antenna_core::config::Config;
use antenna_core::estimation::position::fit_gravity_coefficient;

use super::{Plant, TwinError};

/// Attitudes (rad) at which the static sag is sampled for [`gravity_coefficient`].
pub const GRAVITY_CALIBRATION_ATTITUDES_RAD: [f64; 7] = [-0.6, -0.3, 0.0, 0.3, 0.6, 0.9, 1.2];

/// mu of eq. (13): the twin of `config`, noise-free, resting under gravity at each attitude of
/// [`GRAVITY_CALIBRATION_ATTITUDES_RAD`]; its measured Gamma_2 and true tip deflection fitted by
/// least squares.
pub fn gravity_coefficient(config: &Config) -> Result<f64, TwinError> {
    let mut attitudes = Vec::new();
    let mut torques = Vec::new();
    let mut deflections = Vec::new();
    for theta2 in GRAVITY_CALIBRATION_ATTITUDES_RAD {
        let mut c = config.clone();
        c.sensors.force_torque.noise_enabled = false;
        c.simulation.start_at_rest_under_gravity = true;
        c.simulation.initial_theta_rad = [0.0, theta2];
        c.objects.clear();
        let plant = Plant::new(c)?;
        let frame = plant.frame();
        attitudes.push(frame.encoder_rad[1]);
        torques.push(antenna_core::frames::coupling_torques(&frame.wrench.torque_nm)[1]);
        deflections.push(plant.truth().tip_deflection_m[1]);
    }
    Ok(fit_gravity_coefficient(
        &config.beam,
        &attitudes,
        &torques,
        &deflections,
    )?)
}
