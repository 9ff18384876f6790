//! The paper's identified numbers, kept in one place so that defaults, tests and
//! reproductions all quote the same source.
//!
//! Feliu-Batlle, Feliu-Talegon, Castillo-Berrio, "Improved Object Detection Using a Robotic
//! Sensing Antenna with Vibration Damping Control", Sensors 17 (2017) 852.

/// Table 1: beam length l (m).
pub const BEAM_LENGTH_M: f64 = 0.98;
/// Table 1: beam radius (m).
pub const BEAM_RADIUS_M: f64 = 1.0e-3;
/// Table 1: linear density rho (kg/m).
pub const BEAM_DENSITY_KG_PER_M: f64 = 4.7e-3;
/// Table 1: nominal Young modulus (Pa). The twin uses the value calibrated to eq. (2),
/// see [`crate::beam_theory::calibrate_young_modulus`].
pub const BEAM_NOMINAL_YOUNG_MODULUS_PA: f64 = 115.0e9;
/// Table 1: section second moment of area I = 0.785 mm^4 (m^4); equals pi r^4 / 4.
pub const BEAM_SECOND_MOMENT_M4: f64 = 0.785e-12;

/// One vibration mode of the identified coupling-torque model, eq. (2):
/// `Gamma(s)/theta(s) = sum_k residue_k s^2 / (s^2 + 2 sigma_k s + (sigma_k^2 + omega_d_k^2))`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifiedMode {
    /// Real part magnitude of the pole (1/s): the pole is `-sigma +- j omega_d`.
    pub pole_sigma: f64,
    /// Damped frequency of the pole (rad/s).
    pub pole_omega_d: f64,
    /// Residue of the mode (N m / rad).
    pub residue_nm_per_rad: f64,
}

impl IdentifiedMode {
    /// Undamped natural frequency |p| (rad/s).
    pub fn natural_frequency(&self) -> f64 {
        self.pole_sigma.hypot(self.pole_omega_d)
    }
    /// Damping ratio sigma / |p|.
    pub fn damping_ratio(&self) -> f64 {
        self.pole_sigma / self.natural_frequency()
    }
    /// Modal inertia contribution r_k / omega_k^2 (kg m^2).
    pub fn inertia(&self) -> f64 {
        self.residue_nm_per_rad / self.natural_frequency().powi(2)
    }
}

/// Eq. (2): poles -0.15 +- j16.4, -0.4 +- j104, -2.3 +- j289; residues 0.37, 0.372, 0.75.
pub const EQ2_MODES: [IdentifiedMode; 3] = [
    IdentifiedMode {
        pole_sigma: 0.15,
        pole_omega_d: 16.4,
        residue_nm_per_rad: 0.37,
    },
    IdentifiedMode {
        pole_sigma: 0.4,
        pole_omega_d: 104.0,
        residue_nm_per_rad: 0.372,
    },
    IdentifiedMode {
        pole_sigma: 2.3,
        pole_omega_d: 289.0,
        residue_nm_per_rad: 0.75,
    },
];

/// Eq. (2)'s denominators as printed, s^2 + [0] s + [1]: 0.3 s + 16.4^2, 0.84 s + 104^2,
/// 4.6 s + 289^2. The paper's list of poles says -0.4 +- j104 for the second mode, where its
/// 0.84 s gives -0.42; the margins the paper's loop is checked against (PAPER-NOTES: 21.2
/// degrees, min |1 + L| = 0.345) come from the printed transfer function, so the outer-loop
/// design uses these, while [`EQ2_MODES`] keeps the listed poles (the twin's damping).
pub const EQ2_DENOMINATORS: [[f64; 2]; 3] = [
    [0.3, 16.4 * 16.4],
    [0.84, 104.0 * 104.0],
    [4.6, 289.0 * 289.0],
];

/// Gravity constant used by the paper (m/s^2).
pub const GRAVITY_M_S2: f64 = 9.81;

/// Table 2 parameters of one motor (motor side of the gear).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorTable2 {
    pub gain_nm_per_v: f64,
    pub inertia_kg_m2: f64,
    pub viscous_nm_s_per_rad: f64,
    pub coulomb_v: f64,
    pub saturation_v: f64,
    pub gear_ratio: f64,
}

/// Table 2, motor 1 (azimuth).
pub const MOTOR_AZIMUTH: MotorTable2 = MotorTable2 {
    gain_nm_per_v: 0.003,
    inertia_kg_m2: 6.18e-7,
    viscous_nm_s_per_rad: 3.04e-6,
    coulomb_v: 0.48,
    saturation_v: 1.2,
    gear_ratio: 100.0,
};

/// Table 2, motor 2 (attitude).
pub const MOTOR_ATTITUDE: MotorTable2 = MotorTable2 {
    gain_nm_per_v: 0.003,
    inertia_kg_m2: 1.85e-7,
    viscous_nm_s_per_rad: 2.85e-6,
    coulomb_v: 0.42,
    saturation_v: 1.2,
    gear_ratio: 100.0,
};

/// Section 2.5: encoder precision (rad).
pub const ENCODER_RESOLUTION_RAD: f64 = 7.0e-5;
/// Section 2.3: controller sample time (s).
pub const SAMPLE_TIME_S: f64 = 1.0e-3;
