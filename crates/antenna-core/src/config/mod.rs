//! The one configuration type. TOML on the robot, the same object (as a dict) in Python.
//!
//! Every struct rejects unknown keys, every section may be omitted (its defaults are the
//! paper's antenna), and [`Config::validate`] rejects non-physical values with the dotted key
//! that holds them.

mod document;

use serde::{Deserialize, Serialize};

use crate::{beam_theory, paper};

/// A configuration that could not be read or is not physical. `key` is the dotted path of the
/// offending entry (empty when the document itself is malformed).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid configuration{}: {message}", if key.is_empty() { String::new() } else { format!(" key `{key}`") })]
pub struct ConfigError {
    pub key: String,
    pub message: String,
}

impl ConfigError {
    fn at(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// The whole antenna: beam, motors, sensors, simulation and the objects around it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub beam: BeamConfig,
    pub motors: MotorsConfig,
    pub sensors: SensorsConfig,
    pub simulation: SimulationConfig,
    pub contact: ContactConfig,
    pub control: ControlConfig,
    pub estimation: EstimationConfig,
    pub detection: DetectionConfig,
    pub exploration: ExplorationConfig,
    pub recognition: RecognitionConfig,
    pub identification: IdentificationConfig,
    pub runtime: RuntimeConfig,
    pub hardware: HardwareConfig,
    /// Rigid objects placed in the world frame (used by the twin).
    pub objects: Vec<ObjectConfig>,
}

/// The flexible beam (Table 1), with the Young modulus calibrated to eq. (2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BeamConfig {
    pub length_m: f64,
    /// Outer radius; contact is detected against the beam's surface.
    pub radius_m: f64,
    pub density_kg_per_m: f64,
    pub young_modulus_pa: f64,
    pub second_moment_m4: f64,
    /// A point mass at the tip (kg): a ball, a sensor, glue. The finite-element twin carries
    /// it, and so does the outer loop's plant (beam theory with a tip mass); the modal plant's
    /// modes are the uniform beam's and refuse it.
    pub tip_mass_kg: f64,
    pub damping: DampingConfig,
}

impl Default for BeamConfig {
    fn default() -> Self {
        let targets: Vec<f64> = paper::EQ2_MODES
            .iter()
            .map(|m| m.natural_frequency())
            .collect();
        Self {
            length_m: paper::BEAM_LENGTH_M,
            radius_m: paper::BEAM_RADIUS_M,
            density_kg_per_m: paper::BEAM_DENSITY_KG_PER_M,
            young_modulus_pa: beam_theory::calibrate_young_modulus(
                paper::BEAM_SECOND_MOMENT_M4,
                paper::BEAM_DENSITY_KG_PER_M,
                paper::BEAM_LENGTH_M,
                &targets,
            ),
            second_moment_m4: paper::BEAM_SECOND_MOMENT_M4,
            tip_mass_kg: 0.0,
            damping: DampingConfig::default(),
        }
    }
}

impl BeamConfig {
    pub fn flexural_rigidity(&self) -> f64 {
        self.young_modulus_pa * self.second_moment_m4
    }
    /// The rod's mass, without the tip mass.
    pub fn mass_kg(&self) -> f64 {
        self.density_kg_per_m * self.length_m
    }
    /// The rod and its tip mass.
    pub fn total_mass_kg(&self) -> f64 {
        self.mass_kg() + self.tip_mass_kg
    }
    /// The moment of the straight beam's weight about its base (N m) under `gravity_m_s2`:
    /// rho g l^2 / 2 + m_tip g l. Without a tip mass it is bit for bit the half mass times
    /// gravity times the length that every gravity torque used before the tip mass.
    pub fn weight_moment_nm(&self, gravity_m_s2: f64) -> f64 {
        0.5 * self.mass_kg() * gravity_m_s2 * self.length_m
            + self.tip_mass_kg * gravity_m_s2 * self.length_m
    }
    pub fn uniform(&self) -> beam_theory::UniformBeam {
        beam_theory::UniformBeam {
            flexural_rigidity: self.flexural_rigidity(),
            density: self.density_kg_per_m,
            length: self.length_m,
        }
    }
    /// The rod with its tip mass: the outer loop's plant when no modes are identified.
    pub fn with_tip_mass(&self) -> beam_theory::TipMassBeam {
        beam_theory::TipMassBeam {
            rod: self.uniform(),
            tip_mass: self.tip_mass_kg,
        }
    }
}

/// Modal damping of the beam.
///
/// The first three modes get exactly `mode_damping_ratios` (from the poles of eq. 2). Higher
/// modes follow stiffness-proportional damping matched at mode 3, zeta_k = zeta_3 omega_k /
/// omega_3: the light damping measured on the first modes carries on upwards, and the
/// mesh's highest (non-physical) modes are damped out rather than ringing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DampingConfig {
    /// When false the beam is undamped (for energy-conservation checks).
    pub enabled: bool,
    pub mode_damping_ratios: [f64; 3],
}

impl Default for DampingConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            mode_damping_ratios: paper::EQ2_MODES.map(|m| m.damping_ratio()),
        }
    }
}

/// The two servomotors (Table 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotorsConfig {
    pub azimuth: MotorConfig,
    pub attitude: MotorConfig,
}

impl Default for MotorsConfig {
    fn default() -> Self {
        Self {
            azimuth: MotorConfig::from_table2(&paper::MOTOR_AZIMUTH),
            attitude: MotorConfig::from_table2(&paper::MOTOR_ATTITUDE),
        }
    }
}

impl MotorsConfig {
    pub fn get(&self, i: usize) -> &MotorConfig {
        if i == 0 {
            &self.azimuth
        } else {
            &self.attitude
        }
    }
}

/// One motor of eq. (1), motor side of the gear, and its travel limits (beam side).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotorConfig {
    pub gain_nm_per_v: f64,
    pub rotor_inertia_kg_m2: f64,
    pub viscous_friction_nm_s_per_rad: f64,
    /// Coulomb friction expressed as the voltage that balances it.
    pub coulomb_friction_v: f64,
    pub saturation_v: f64,
    pub gear_ratio: f64,
    /// Travel at which the limit switches close (beam side, rad).
    pub limit_min_rad: f64,
    pub limit_max_rad: f64,
}

impl MotorConfig {
    fn from_table2(t: &paper::MotorTable2) -> Self {
        Self {
            gain_nm_per_v: t.gain_nm_per_v,
            rotor_inertia_kg_m2: t.inertia_kg_m2,
            viscous_friction_nm_s_per_rad: t.viscous_nm_s_per_rad,
            coulomb_friction_v: t.coulomb_v,
            saturation_v: t.saturation_v,
            gear_ratio: t.gear_ratio,
            limit_min_rad: -std::f64::consts::FRAC_PI_2,
            limit_max_rad: std::f64::consts::FRAC_PI_2,
        }
    }
}

impl Default for MotorConfig {
    fn default() -> Self {
        Self::from_table2(&paper::MOTOR_AZIMUTH)
    }
}

/// Encoders and the 6-axis force/torque sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsConfig {
    pub encoder: EncoderConfig,
    pub force_torque: ForceTorqueConfig,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderConfig {
    /// Quantisation step of the beam-side motor angle (rad).
    pub resolution_rad: f64,
}

impl Default for EncoderConfig {
    fn default() -> Self {
        Self {
            resolution_rad: paper::ENCODER_RESOLUTION_RAD,
        }
    }
}

/// ATI Mini40 (SI-40-2) in the rotated frame X', Y', Z'. Arrays are (x', y', z').
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForceTorqueConfig {
    pub force_resolution_n: [f64; 3],
    pub torque_resolution_nm: [f64; 3],
    pub force_range_n: [f64; 3],
    pub torque_range_nm: [f64; 3],
    /// Master switch for noise and bias (off gives the noise-free sensor of a pure simulation).
    pub noise_enabled: bool,
    /// Standard deviation of the white noise at the sample rate.
    pub force_noise_std_n: [f64; 3],
    pub torque_noise_std_nm: [f64; 3],
    /// Standard deviation of the band-limited torque noise (0 disables it).
    pub band_noise_std_nm: f64,
    /// Band of that noise (the paper saw its torques very noisy from 50 to 80 Hz).
    pub band_noise_hz: [f64; 2],
    pub force_bias_n: [f64; 3],
    pub torque_bias_nm: [f64; 3],
    /// Seed of the noise; the same seed gives bit-identical runs.
    pub seed: u64,
    /// Samples between the wrench and its reading (the data acquisition's latency; at most
    /// [`MAX_SENSOR_DELAY_SAMPLES`]).
    pub delay_samples: usize,
}

/// The longest sensor latency a configuration may ask for (samples).
pub const MAX_SENSOR_DELAY_SAMPLES: usize = 16;

impl Default for ForceTorqueConfig {
    fn default() -> Self {
        Self {
            force_resolution_n: [1.0 / 100.0, 1.0 / 100.0, 1.0 / 50.0],
            torque_resolution_nm: [1.0 / 4000.0; 3],
            force_range_n: [40.0, 40.0, 120.0],
            torque_range_nm: [2.0; 3],
            noise_enabled: true,
            force_noise_std_n: [0.015; 3],
            torque_noise_std_nm: [0.0004; 3],
            band_noise_std_nm: 0.0,
            band_noise_hz: [50.0, 80.0],
            force_bias_n: [0.0; 3],
            torque_bias_nm: [0.0; 3],
            seed: 0,
            delay_samples: 0,
        }
    }
}

/// Which control loops run (section 3.2); switchable at run time without a bump.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ControlMode {
    /// Inner motor loops only: the "standard" baseline of the paper.
    MotorOnly,
    /// Inner loops and the outer vibration-damping loop with the fractional-order R(s).
    #[default]
    Complete,
    /// As `Complete`, with the integer-order (alpha = 1) equivalent of R(s).
    Integer,
}

/// How the inner loops' controllers are made discrete (see `control::inner`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InnerDiscretisation {
    /// The pole placement done in z on the zero-order-hold motor: exact sampled M(s).
    #[default]
    PolePlacement,
    /// Table 3's continuous controllers discretised by Tustin.
    Tustin,
}

/// How the fractional-order operator of R(s) is realised in discrete time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FractionalMethod {
    /// Oustaloup's recursive approximation (second-order sections): the cheap default.
    #[default]
    Oustaloup,
    /// Short-memory Gruenwald-Letnikov series (FIR, Tustin generating function).
    GrunwaldLetnikov,
}

/// The controllers of section 3.2 and their safety limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    pub mode: ControlMode,
    /// |p| of the inner loops: their four closed-loop poles at -p and M(s) = 1/(1 + s/p)^2.
    pub inner_pole_rad_s: f64,
    pub inner_discretisation: InnerDiscretisation,
    /// Feed forward the Coulomb friction along the model-reference velocity of M(s) theta*,
    /// starting from `coulomb_friction_v` of `motors` and learnt during moves (an addition
    /// to the paper, see `control::inner::FrictionCompensator`).
    pub coulomb_compensation: bool,
    /// Velocity over which that feedforward fades in, tanh(v / scale) (rad/s).
    pub friction_velocity_scale_rad_s: f64,
    /// Rate at which the feedforward's amplitude learns, during planned moves, the friction
    /// the integral action is seen to supply (1/s; 0 keeps `coulomb_friction_v` of `motors`).
    pub friction_learning_rate_per_s: f64,
    /// Eq. (8), the outer-loop controller gain ((1 + Tz s)/(1 + Tp s))^order.
    pub outer_gain_rad_per_nm: f64,
    pub outer_zero_time_constant_s: f64,
    pub outer_pole_time_constant_s: f64,
    pub outer_order: f64,
    pub fractional_method: FractionalMethod,
    /// Memory of the Gruenwald-Letnikov series (samples).
    pub fractional_memory: usize,
    /// Frequency of the first mode cancelled by Q(s) = 1 + s^2 / omega_1^2 (rad/s).
    pub first_mode_rad_s: f64,
    /// The integer-order equivalent K / (1 + T s); when absent it is designed at start to give
    /// the fractional controller's phase margin and crossover of the first mode on eq. (2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub integer_gain_rad_per_nm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub integer_time_constant_s: Option<f64>,
    /// Remove the gravity torque (from the measured attitude) before the outer loop.
    pub gravity_compensation: bool,
    /// A motor saturated this long is a fault: both motors get zero volts (s).
    pub max_saturation_s: f64,
    /// Time constant over which a mode switch blends the motor references (s).
    pub switch_time_constant_s: f64,
    /// The modes of Gamma/theta identified on this antenna, `[omega_n (rad/s), damping ratio,
    /// residue (N m/rad)]` each (`python -m antenna identify` writes them): the outer loop's
    /// plant for its design and its integer-order equivalent. Empty: the configured rod's
    /// beam theory for the design, eq. (2) for the integer equivalent (the paper's).
    pub plant_modes: Vec<[f64; 3]>,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            mode: ControlMode::Complete,
            inner_pole_rad_s: 60.0,
            inner_discretisation: InnerDiscretisation::PolePlacement,
            coulomb_compensation: true,
            friction_velocity_scale_rad_s: 3e-4,
            friction_learning_rate_per_s: 30.0,
            outer_gain_rad_per_nm: 2.16,
            outer_zero_time_constant_s: 0.0,
            outer_pole_time_constant_s: 0.14,
            outer_order: 0.55,
            fractional_method: FractionalMethod::Oustaloup,
            fractional_memory: 1000,
            first_mode_rad_s: paper::EQ2_MODES[0].pole_omega_d,
            integer_gain_rad_per_nm: None,
            integer_time_constant_s: None,
            gravity_compensation: true,
            max_saturation_s: 0.25,
            switch_time_constant_s: 0.05,
            plant_modes: Vec::new(),
        }
    }
}

/// The beam position estimator (eqs. 13-14, 19).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct EstimationConfig {
    /// mu of eq. (13). When absent it is the static value of this beam, the one that makes the
    /// estimator exact for the sag under gravity (the paper fitted it against its FEM model).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity_coefficient: Option<f64>,
}

/// One of the four contact detectors of section 4.2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DetectorChoice {
    /// |r|: the residual of the coupling-torque observer.
    R,
    /// d|r|/dt: the fastest (Table 9).
    Dr,
    /// |s|: the gravity-free sensor torque.
    S,
    /// d|s|/dt: as fast as dr, and it needs no model of the beam.
    #[default]
    Ds,
}

impl DetectorChoice {
    /// Its index in the detectors' arrays (r, dr, s, ds).
    pub fn index(self) -> usize {
        match self {
            DetectorChoice::R => 0,
            DetectorChoice::Dr => 1,
            DetectorChoice::S => 2,
            DetectorChoice::Ds => 3,
        }
    }
}

/// The contact detectors (eqs. 15-17).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectionConfig {
    /// Thresholds of r, dr, s, ds (N m, N m/s, N m, N m/s): the paper's section 5.2 values
    /// (`python -m antenna reproduce table5` calibrates this twin's by the paper's rule).
    pub thresholds: [f64; 4],
    /// F(s) = 1/(1 + tau s)^2 (s).
    pub filter_time_constant_s: f64,
    /// A fired detector re-arms after its signal stays below this fraction of its threshold
    /// for `rearm_s`.
    pub rearm_fraction: f64,
    pub rearm_s: f64,
    /// The first mode of Gamma/theta that eq. (15)'s observer predicts the free beam's torque
    /// with: r s^2 / (s^2 + 2 sigma s + omega^2). The paper's eq. (2) by default (its first mode
    /// rounded as the paper's observer takes it); `python -m antenna identify` writes an
    /// antenna's own.
    pub observer_residue_nm_per_rad: f64,
    pub observer_two_sigma_per_s: f64,
    pub observer_omega_rad_s: f64,
}

impl Default for DetectionConfig {
    fn default() -> Self {
        Self {
            thresholds: [0.0045, 0.25, 0.0045, 0.25],
            filter_time_constant_s: 0.004,
            rearm_fraction: 0.5,
            rearm_s: 0.2,
            observer_residue_nm_per_rad: paper::EQ2_MODES[0].residue_nm_per_rad,
            observer_two_sigma_per_s: 0.3,
            observer_omega_rad_s: 16.4,
        }
    }
}

/// The exploration task (section 6.4 of the paper): tap an object at regular heights.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExplorationConfig {
    /// Tip azimuth where every approach starts and every retract ends (rad).
    pub start_azimuth_rad: f64,
    /// Tip azimuth the approach sweeps toward; reaching it untouched is a time-out (rad).
    pub end_azimuth_rad: f64,
    /// Duration of a whole sweep from start to end (s).
    pub approach_duration_s: f64,
    /// After the sweep's end, how long an approach may still wait for a detection (s).
    pub approach_timeout_s: f64,
    /// Attitude of the first tap (rad).
    pub first_attitude_rad: f64,
    /// Vertical distance between consecutive taps at the contact (m): 0.02 or 0.01 in the paper.
    pub height_step_m: f64,
    /// Taps (heights) to explore.
    pub points: usize,
    /// The object's distance along the beam, measured before the experiment (m), as the
    /// paper's setup was (section 6.4), to aim the taps' heights with. When absent the task aims
    /// with the mean x_c of its confident taps so far.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub aim_arc_m: Option<f64>,
    /// Duration of the attitude move between heights (s).
    pub step_duration_s: f64,
    /// Duration of the retract from a contact back to the start azimuth (s).
    pub retract_duration_s: f64,
    /// Hold before the first approach (s).
    pub settle_s: f64,
    /// The detector that stops an approach.
    pub detector: DetectorChoice,
    /// An approach waits at most this long for its detector to re-arm (s).
    pub arm_timeout_s: f64,
    /// After a detection the tip presses on at this rate (rad/s)...
    pub press_rate_rad_s: f64,
    /// ...until the contact's torque exceeds this (N m)...
    pub press_torque_nm: f64,
    /// ...or the deflection it implies reaches this fraction of the beam's length...
    pub press_max_deflection: f64,
    /// ...and a press that turns this far without either has lost the object (rad).
    pub max_press_rad: f64,
    /// The press reads the mean wrench of windows this long (s).
    pub guard_window_s: f64,
    /// After the press: time for the impact's vibration to fade (s)...
    pub hold_settle_s: f64,
    /// ...then the wrench averaged over this long for eq. (18) (s).
    pub hold_average_s: f64,
    /// The smallest mean contact force eq. (18) reads (N).
    pub min_force_n: f64,
    /// Deflection (fraction of the length) beyond which the task stops: the estimators are
    /// linear and hold only below it.
    pub max_deflection: f64,
    /// The profile reports a groove where contacts lie this much deeper than the surface (m).
    pub slot_min_depth_m: f64,
    /// How a tap is made: pressed and held for eq. (18) (the paper's), or touched and left.
    pub tapping: Tapping,
    /// What the task is for: the paper's profile at regular heights, or recognising the
    /// object (`[recognition]` plans the approaches).
    pub goal: Goal,
}

/// What the exploration task is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Goal {
    /// Tap at `points` regular heights along one sweep and map the profile (section 6.4).
    #[default]
    Profile,
    /// Find the object, tap it where the recogniser chooses, and stop when its class and
    /// dimensions are known to the tolerances of `[recognition]`.
    Recognize,
}

/// How the recogniser chooses its taps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RecognitionStrategy {
    /// Where it most reduces the uncertainty, along the surface's normal.
    #[default]
    Active,
    /// Horizontal sweeps at regular heights from alternate sides (today's tapping).
    Uniform,
}

/// The recogniser and its planner (`exploration.goal = "recognize"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecognitionConfig {
    pub strategy: RecognitionStrategy,
    /// The joint limits the planner keeps to (rad), within the motors' limits.
    pub workspace_azimuth_rad: [f64; 2],
    pub workspace_attitude_rad: [f64; 2],
    /// Crossing to the object's other side goes over it at this attitude (rad).
    pub transit_attitude_rad: f64,
    /// The search's sweeps before anything is found are this far apart (rad).
    pub search_step_rad: f64,
    /// The taps' grid: this many levels within this much either side of the first contact,
    /// in attitude for sweeps across, in azimuth for sweeps down (rad).
    pub levels: usize,
    pub attitude_band_rad: f64,
    pub azimuth_band_rad: f64,
    /// Approaches, transits and retracts move at this joint speed (rad/s).
    pub speed_rad_s: f64,
    /// The most taps before it stops, converged or not.
    pub max_taps: usize,
    /// The class's weight (Schwarz's posterior) it must reach...
    pub confidence: f64,
    /// ...and the tolerances two standard deviations of each dimension must be within.
    pub radius_tolerance_m: f64,
    pub axis_tolerance_deg: f64,
    pub normal_tolerance_deg: f64,
    pub slot_tolerance_m: f64,
    /// The taps' uncertainty across the beam, and the least of their arc lengths' (m). On the
    /// laboratory profile, over calibration poses of cylinders (not the evaluation's; `python -m
    /// antenna reproduce recognition` prints them), the dynamic observer's beam before the
    /// detection lay 0.24 mm (mean) beyond the beam's radius from the surface with a spread of
    /// 0.19 mm, and the short hold's x_c was off by 2.2 cm (standard deviation).
    pub lateral_std_m: f64,
    pub arc_std_m: f64,
}

impl Default for RecognitionConfig {
    fn default() -> Self {
        Self {
            strategy: RecognitionStrategy::Active,
            workspace_azimuth_rad: [-0.5, 0.5],
            workspace_attitude_rad: [-0.45, 0.5],
            transit_attitude_rad: 0.45,
            search_step_rad: 0.1,
            levels: 9,
            attitude_band_rad: 0.12,
            azimuth_band_rad: 0.35,
            speed_rad_s: 0.25,
            max_taps: 40,
            confidence: 0.99,
            radius_tolerance_m: 0.002,
            axis_tolerance_deg: 3.0,
            normal_tolerance_deg: 2.0,
            slot_tolerance_m: 0.003,
            lateral_std_m: 0.0003,
            arc_std_m: 0.022,
        }
    }
}

impl RecognitionConfig {
    /// The recogniser's keys: a workspace within the motors' travel (when the task recognises:
    /// a robot with narrower motors need not narrow a workspace it does not use), bands and
    /// tolerances that are positive, a tap count the recogniser holds.
    fn validate(&self, motors: &MotorsConfig, goal: Goal) -> Result<(), ConfigError> {
        let k = |f: &str| format!("recognition.{f}");
        for (key, v, m) in [
            (
                "workspace_azimuth_rad",
                self.workspace_azimuth_rad,
                &motors.azimuth,
            ),
            (
                "workspace_attitude_rad",
                self.workspace_attitude_rad,
                &motors.attitude,
            ),
        ] {
            finite(&k(key), v[0])?;
            finite(&k(key), v[1])?;
            let within_motor = v[0] >= m.limit_min_rad && v[1] <= m.limit_max_rad;
            if !(v[0] < v[1] && (within_motor || goal != Goal::Recognize)) {
                return Err(ConfigError::at(
                    k(key),
                    format!(
                        "must be an increasing pair within the motor's limits [{}, {}], got {v:?}",
                        m.limit_min_rad, m.limit_max_rad
                    ),
                ));
            }
        }
        let [lo, hi] = self.workspace_attitude_rad;
        within(
            &k("transit_attitude_rad"),
            self.transit_attitude_rad,
            lo..=hi,
            "within the workspace",
        )?;
        for (key, v, max) in [
            ("search_step_rad", self.search_step_rad, 1.0),
            ("attitude_band_rad", self.attitude_band_rad, 1.0),
            ("azimuth_band_rad", self.azimuth_band_rad, 1.0),
            ("speed_rad_s", self.speed_rad_s, 10.0),
            ("radius_tolerance_m", self.radius_tolerance_m, 1.0),
            ("slot_tolerance_m", self.slot_tolerance_m, 1.0),
            ("lateral_std_m", self.lateral_std_m, 1.0),
            ("arc_std_m", self.arc_std_m, 1.0),
            ("axis_tolerance_deg", self.axis_tolerance_deg, 90.0),
            ("normal_tolerance_deg", self.normal_tolerance_deg, 90.0),
        ] {
            positive_up_to(&k(key), v, max, "a small positive value")?;
        }
        if !(2..=crate::perception::MAX_LEVELS).contains(&self.levels) {
            return Err(ConfigError::at(
                k("levels"),
                format!(
                    "must be in 2..={}, got {}",
                    crate::perception::MAX_LEVELS,
                    self.levels
                ),
            ));
        }
        if !(crate::perception::MIN_TAPS..=crate::perception::MAX_TAPS).contains(&self.max_taps) {
            return Err(ConfigError::at(
                k("max_taps"),
                format!(
                    "must be in {}..={}, got {}",
                    crate::perception::MIN_TAPS,
                    crate::perception::MAX_TAPS,
                    self.max_taps
                ),
            ));
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(ConfigError::at(
                k("confidence"),
                format!("must be a probability in (0, 1), got {}", self.confidence),
            ));
        }
        Ok(())
    }
}

/// How the exploration task taps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Tapping {
    /// Detect, press, hold, read eq. (18) from the averaged wrench, release (section 6.4).
    #[default]
    Press,
    /// Detect, read the contacted point from the dynamic observer during the brief contact
    /// (at `aim_arc_m`), and retract at once toward the next height: no press, no hold.
    Touch,
}

impl Default for ExplorationConfig {
    fn default() -> Self {
        Self {
            start_azimuth_rad: 0.0,
            end_azimuth_rad: 0.6,
            approach_duration_s: 1.2,
            approach_timeout_s: 0.3,
            first_attitude_rad: 0.0,
            height_step_m: 0.01,
            points: 10,
            aim_arc_m: None,
            step_duration_s: 0.3,
            retract_duration_s: 1.2,
            settle_s: 0.5,
            detector: DetectorChoice::Ds,
            arm_timeout_s: 1.0,
            press_rate_rad_s: 0.2,
            press_torque_nm: 0.022,
            press_max_deflection: 0.08,
            max_press_rad: 0.2,
            guard_window_s: 0.1,
            hold_settle_s: 1.0,
            hold_average_s: 3.0,
            min_force_n: 0.005,
            max_deflection: 0.1,
            slot_min_depth_m: 0.004,
            tapping: Tapping::Press,
            goal: Goal::Profile,
        }
    }
}

/// The bring-up experiments (`antenna run --experiment identify|free_moves`,
/// [`crate::experiments`]): what an antenna is identified and calibrated from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentificationConfig {
    /// Rest before and after each axis's chirp (s).
    pub settle_s: f64,
    /// The chirp of each motor in turn (section 3.1.2: 0.2 to 80 Hz in 80 s): a logarithmic
    /// sweep whose amplitude is `chirp_amplitude_rad` at low frequency and keeps the rate near
    /// `chirp_rate_rad_s` above, faded in and out over `chirp_taper_s`.
    pub chirp_duration_s: f64,
    pub chirp_f0_hz: f64,
    pub chirp_f1_hz: f64,
    pub chirp_amplitude_rad: f64,
    pub chirp_rate_rad_s: f64,
    pub chirp_taper_s: f64,
    /// Then each motor's point-to-point moves, 0 -> +step -> 0 -> -step -> 0 at each duration
    /// (fast ones load the inertia, slow ones the friction), each followed by a hold (s).
    pub step_rad: f64,
    pub step_durations_s: Vec<f64>,
    pub step_hold_s: f64,
    /// The free movements the detectors' thresholds are calibrated on (section 5.2): the 45
    /// degree moves out and back under complete control, each followed by a rest (s).
    pub free_move_rad: f64,
    pub free_move_duration_s: f64,
    pub rest_s: f64,
    /// Then rests at these attitudes (rad), where the beam's weight is weighed (mu of eq. 13).
    pub rest_attitudes_rad: Vec<f64>,
}

impl Default for IdentificationConfig {
    fn default() -> Self {
        Self {
            settle_s: 1.0,
            chirp_duration_s: 80.0,
            chirp_f0_hz: 0.2,
            chirp_f1_hz: 80.0,
            // Small enough that the engine's deflection guard (10 % of the length) holds across
            // the first resonance under motor control only (the paper's chirp, 0.008 rad,
            // swings the tip 83 mm there), large enough for a 7e-5 rad encoder.
            chirp_amplitude_rad: 0.004,
            // The inner loops follow a reference at the third mode (289 rad/s) twenty times
            // smaller: at 0.17 rad/s (the paper's) the motor moves a third of an encoder count
            // there and the mode is lost in the sensor's noise; 2 rad/s moves it two counts.
            chirp_rate_rad_s: 2.0,
            chirp_taper_s: 2.0,
            // Moves slow against the first mode (a 0.6 s move of 0.2 rad deflects the paper's
            // beam by 10 cm under motor control only).
            step_rad: 0.15,
            step_durations_s: vec![1.5, 1.0, 0.8],
            step_hold_s: 1.5,
            free_move_rad: std::f64::consts::FRAC_PI_4,
            free_move_duration_s: 1.2,
            rest_s: 2.0,
            rest_attitudes_rad: vec![-0.4, 0.0, 0.4, 0.8],
        }
    }
}

impl IdentificationConfig {
    /// Durations positive, the chirp's band below the tick's Nyquist frequency.
    fn validate(&self, tick_s: f64) -> Result<(), ConfigError> {
        let c = self;
        let key = |f: &str| format!("identification.{f}");
        for (name, v) in [
            ("settle_s", c.settle_s),
            ("chirp_duration_s", c.chirp_duration_s),
            ("step_hold_s", c.step_hold_s),
            ("free_move_duration_s", c.free_move_duration_s),
            ("rest_s", c.rest_s),
        ] {
            within(&key(name), v, 0.0..=3600.0, "an hour at most")?;
        }
        positive_up_to(
            &key("chirp_duration_s"),
            c.chirp_duration_s,
            3600.0,
            "an hour at most",
        )?;
        let nyquist = 0.5 / tick_s;
        positive_up_to(
            &key("chirp_f0_hz"),
            c.chirp_f0_hz,
            nyquist,
            "a frequency below Nyquist",
        )?;
        if !(c.chirp_f1_hz > c.chirp_f0_hz && c.chirp_f1_hz < nyquist) {
            return Err(ConfigError::at(
                key("chirp_f1_hz"),
                format!(
                    "must lie between chirp_f0_hz ({}) and the tick's Nyquist frequency ({nyquist} \
                     Hz), got {}",
                    c.chirp_f0_hz, c.chirp_f1_hz
                ),
            ));
        }
        within(
            &key("chirp_taper_s"),
            c.chirp_taper_s,
            0.0..=0.5 * c.chirp_duration_s,
            "a fade of at most half the chirp",
        )?;
        positive_up_to(
            &key("chirp_amplitude_rad"),
            c.chirp_amplitude_rad,
            0.2,
            "a small angle",
        )?;
        positive_up_to(
            &key("chirp_rate_rad_s"),
            c.chirp_rate_rad_s,
            10.0,
            "a modest rate",
        )?;
        if c.step_durations_s.len() > 16 {
            return Err(ConfigError::at(
                key("step_durations_s"),
                format!("at most 16 durations, got {}", c.step_durations_s.len()),
            ));
        }
        for (i, d) in c.step_durations_s.iter().enumerate() {
            within(
                &format!("identification.step_durations_s[{i}]"),
                *d,
                10.0 * tick_s..=60.0,
                "ten ticks to a minute",
            )?;
        }
        positive_up_to(
            &key("free_move_duration_s"),
            c.free_move_duration_s,
            60.0,
            "a minute at most",
        )?;
        if c.rest_attitudes_rad.len() > 16 {
            return Err(ConfigError::at(
                key("rest_attitudes_rad"),
                format!("at most 16 attitudes, got {}", c.rest_attitudes_rad.len()),
            ));
        }
        Ok(())
    }

    /// Every angle of the experiments within the motors' travel: checked when an experiment is
    /// built, not with the configuration (an antenna of narrow travel runs everything else).
    pub fn check_travel(&self, motors: &MotorsConfig) -> Result<(), ConfigError> {
        let c = self;
        let key = |f: &str| format!("identification.{f}");
        // The travel on both sides of 0, where every experiment starts.
        let travel = |m: &MotorConfig| m.limit_min_rad.abs().min(m.limit_max_rad.abs());
        for (name, v, limit) in [
            (
                "chirp_amplitude_rad",
                c.chirp_amplitude_rad,
                travel(&motors.azimuth).min(travel(&motors.attitude)),
            ),
            (
                "step_rad",
                c.step_rad,
                travel(&motors.azimuth).min(travel(&motors.attitude)),
            ),
            (
                "free_move_rad",
                c.free_move_rad,
                travel(&motors.azimuth).min(motors.attitude.limit_max_rad),
            ),
        ] {
            positive_up_to(&key(name), v, limit, "an angle within both motors' travel")?;
        }
        for (i, a) in c.rest_attitudes_rad.iter().enumerate() {
            let k = format!("identification.rest_attitudes_rad[{i}]");
            finite(&k, *a)?;
            if !(*a > motors.attitude.limit_min_rad && *a < motors.attitude.limit_max_rad) {
                return Err(ConfigError::at(
                    k,
                    format!(
                        "must lie within the attitude's travel ({}, {}), got {a}",
                        motors.attitude.limit_min_rad, motors.attitude.limit_max_rad
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The robot's real-time runner (antenna-hw `runtime`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RuntimeConfig {
    /// Pace ticks on the monotonic clock; false runs the twin as fast as it goes on a simulated
    /// clock (refused for real hardware).
    pub paced: bool,
    /// SCHED_FIFO priority of the tick thread, 1-99 (0: normal scheduling).
    pub realtime_priority: i32,
    /// Pin the tick thread to this CPU.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cpu: Option<usize>,
    /// Lock the process's memory (no page faults on the tick path).
    pub lock_memory: bool,
    /// Periods skipped by overruns beyond which the run stops and cuts the motors.
    pub max_overruns: u64,
    /// A paced run whose tick thread completes no tick for this long is stuck (a driver
    /// blocked in a read): the binary ends, closing the devices (s).
    pub stuck_tick_s: f64,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        Self {
            paced: true,
            realtime_priority: 80,
            cpu: None,
            lock_memory: true,
            max_overruns: 100,
            stuck_tick_s: 0.5,
        }
    }
}

/// Which hardware the engine drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HardwareBackend {
    /// The digital twin of this configuration.
    #[default]
    Twin,
    /// The motor and encoder board on a serial line and an ATI Net F/T over UDP.
    SerialNetft,
    /// The paper's NI PCI-6229 and PCI-6220 through comedi (the `comedi` cargo feature).
    Comedi,
}

/// The robot's devices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HardwareConfig {
    pub backend: HardwareBackend,
    /// The motor and encoder board.
    pub serial_port: String,
    pub serial_baud: u32,
    /// Encoder counts per radian at the beam, per motor (the paper's 7e-5 rad resolution).
    pub encoder_counts_per_rad: [f64; 2],
    /// The Net F/T: address, counts per N and per N m.
    pub netft_address: String,
    pub netft_counts_per_force: f64,
    pub netft_counts_per_torque: f64,
    /// Sensor data older than this is stale: a fault (s). Only data that is new and valid
    /// counts: a device that sends garbage, repeats or nothing goes stale alike.
    pub stale_after_s: f64,
    /// The most Net F/T datagrams one tick reads (1-4096; default 32, over four periods of
    /// the sensor's fastest stream, 7 kHz, at 1 kHz). More wait for the next tick; a flood
    /// that keeps the queue from emptying for `stale_after_s` is a fault.
    pub netft_max_datagrams_per_tick: u32,
    /// The most commands to the board that may be dropped (its line would not take them)
    /// among the last 64 (0-63; default 2): one more is a fault.
    pub serial_max_dropped_commands: u32,
    /// How long the run's last command (0 V, disabled) may take to leave for the board (s,
    /// at most 1; default 0.05). Not gone by then, the run reports the motors not stopped.
    pub serial_stop_timeout_s: f64,
    /// comedi: the encoder/motor card (PCI-6229) and the F/T card (PCI-6220).
    pub comedi_motion_device: String,
    pub comedi_ft_device: String,
    /// The F/T transducer's calibration matrix: volts of its six gauges to (Fx Fy Fz Tx Ty Tz).
    pub ft_calibration: [[f64; 6]; 6],
    /// Volts per volt of motor command at the analog outputs (the amplifiers' input scale).
    pub motor_output_scale: [f64; 2],
}

impl Default for HardwareConfig {
    fn default() -> Self {
        let mut identity = [[0.0; 6]; 6];
        for (i, row) in identity.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        Self {
            backend: HardwareBackend::Twin,
            serial_port: "/dev/ttyACM0".into(),
            serial_baud: 921_600,
            encoder_counts_per_rad: [1.0 / 7e-5; 2],
            netft_address: "192.168.1.1:49152".into(),
            netft_counts_per_force: 1e6,
            netft_counts_per_torque: 1e6,
            stale_after_s: 0.01,
            netft_max_datagrams_per_tick: 32,
            serial_max_dropped_commands: 2,
            serial_stop_timeout_s: 0.05,
            comedi_motion_device: "/dev/comedi0".into(),
            comedi_ft_device: "/dev/comedi1".into(),
            ft_calibration: identity,
            motor_output_scale: [1.0; 2],
        }
    }
}

/// Which beam model the twin integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// Euler-Bernoulli finite elements (Hermite cubic, consistent mass).
    #[default]
    FiniteElement,
    /// The three modes of eq. (2): fast, for sweeps of thousands of runs.
    Modal,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationConfig {
    pub plant: PlantKind,
    /// Number of finite elements along the beam.
    pub elements: usize,
    /// Control period: one tick of the twin (s).
    pub tick_s: f64,
    /// Substeps per tick while the beam is in or near contact.
    pub contact_substeps: usize,
    /// During a lasting contact, take a tick in one step when no contact point arrives or
    /// leaves in it (the tick is redone in substeps when one does). Off: always substep.
    pub adaptive_contact_steps: bool,
    pub gravity_m_s2: f64,
    /// Motor angles at start, beam side (rad).
    pub initial_theta_rad: [f64; 2],
    /// Start from the static sag under gravity instead of a straight beam.
    pub start_at_rest_under_gravity: bool,
}

impl Default for SimulationConfig {
    fn default() -> Self {
        Self {
            plant: PlantKind::FiniteElement,
            elements: 100,
            tick_s: paper::SAMPLE_TIME_S,
            contact_substeps: 4,
            adaptive_contact_steps: true,
            gravity_m_s2: paper::GRAVITY_M_S2,
            initial_theta_rad: [0.0, 0.0],
            start_at_rest_under_gravity: true,
        }
    }
}

/// Penalty contact between the beam's surface and rigid objects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactConfig {
    pub stiffness_n_per_m: f64,
    pub damping_n_s_per_m: f64,
    /// Coulomb friction coefficient (0 disables friction).
    pub friction_coefficient: f64,
    /// Slip speed below which friction is regularised (linear in speed).
    pub friction_regularisation_m_s: f64,
    /// Tangential over normal contact stiffness: the elastic spring of a point stuck along
    /// the rod (Mindlin: 2 (1 - nu) / (2 - nu), 0.82 for a Poisson ratio of 0.3).
    pub tangential_stiffness_ratio: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self {
            stiffness_n_per_m: 1.0e4,
            damping_n_s_per_m: 1.0,
            friction_coefficient: 0.0,
            friction_regularisation_m_s: 1.0e-3,
            tangential_stiffness_ratio: 2.0 * (1.0 - 0.3) / (2.0 - 0.3),
        }
    }
}

/// A rigid object in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObjectConfig {
    /// Half-space below the plane through `point_m` with outward `normal`.
    Plane { point_m: [f64; 3], normal: [f64; 3] },
    /// A finite solid cylinder: base centre, axis direction (from the base), radius, length.
    Cylinder {
        base_m: [f64; 3],
        axis: [f64; 3],
        radius_m: f64,
        length_m: f64,
    },
    /// The slotted cylinder of Fig. 10b: a groove of depth `slot_depth_m` cut all around
    /// between `slot_bottom_m` and `slot_top_m` above the base.
    SlottedCylinder {
        base_m: [f64; 3],
        axis: [f64; 3],
        radius_m: f64,
        length_m: f64,
        slot_bottom_m: f64,
        slot_top_m: f64,
        slot_depth_m: f64,
    },
    /// A solid sphere: centre and radius.
    Sphere { center_m: [f64; 3], radius_m: f64 },
    /// A box: centre, half extents along its own axes, and its yaw (about Z) then pitch (about
    /// the new Y) in rad.
    Box {
        center_m: [f64; 3],
        half_extents_m: [f64; 3],
        yaw_rad: f64,
        pitch_rad: f64,
    },
}

/// The laboratory profile, `config/paper-lab.toml`: the paper's antenna with the bench's
/// physics that the ideal twin leaves out, each value with its source in the file.
pub const PAPER_LAB_TOML: &str = include_str!("../../../../config/paper-lab.toml");

impl Config {
    /// The laboratory profile ([`PAPER_LAB_TOML`]); the default is the ideal one, the paper's
    /// finite-element model.
    pub fn paper_lab() -> Self {
        Self::from_toml_str(PAPER_LAB_TOML).expect("the shipped laboratory profile is valid")
    }

    /// Parse a TOML document and validate it.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let table: toml::Table = toml::from_str(text)
            .map_err(|e| ConfigError::at("", e.to_string().trim().to_string()))?;
        Self::from_value(document::from_toml(toml::Value::Table(table), "")?)
    }

    /// Parse a JSON document (the shape Python's `to_dict` gives) and validate it.
    pub fn from_json_str(text: &str) -> Result<Self, ConfigError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ConfigError::at("", e.to_string()))?;
        Self::from_value(value)
    }

    /// A document already parsed (Python's dicts, say), checked for its shape (sections are
    /// tables, arrays have their length), deserialized with the key of a wrong type named,
    /// and validated.
    pub fn from_value(value: serde_json::Value) -> Result<Self, ConfigError> {
        document::config_of(value)
    }

    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a Config always serialises")
    }

    pub fn to_json_string(&self) -> String {
        serde_json::to_string(self).expect("a Config always serialises")
    }

    /// [`Config::validate`], then the engine built from it (its controllers designed, its
    /// detectors and estimator made, its task planned), as every run builds it before anything
    /// moves: refused with the key, or the section, that it stems from. Every document read
    /// ([`Config::from_toml_str`], [`Config::from_json_str`], [`Config::from_value`]) is
    /// checked so.
    pub fn check(&self) -> Result<(), ConfigError> {
        self.validate()?;
        crate::engine::Engine::new(self)
            .map(drop)
            .map_err(crate::engine::EngineError::into_config_error)
    }

    /// Reject non-physical values, naming the key. Each section checks its own keys, in the
    /// document's order; a rule across sections sits with the section whose key it names.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let tick_s = self.simulation.tick_s;
        // The tick first: other keys' bounds are in ticks.
        within(
            "simulation.tick_s",
            tick_s,
            1e-5..=0.1,
            "a control period of 10 us to 100 ms",
        )?;
        within(
            "simulation.gravity_m_s2",
            self.simulation.gravity_m_s2,
            0.0..=100.0,
            "up to ten Earth gravities",
        )?;
        self.beam.validate(self.simulation.gravity_m_s2)?;
        if self.simulation.plant == PlantKind::Modal && self.beam.tip_mass_kg > 0.0 {
            return Err(ConfigError::at(
                "beam.tip_mass_kg",
                "the modal plant's modes are the uniform rod's: a tip mass needs \
                 simulation.plant = \"finite_element\"",
            ));
        }
        self.motors.validate()?;
        self.sensors.validate()?;
        self.control.validate(&self.motors, tick_s)?;
        self.estimation.validate()?;
        self.detection.validate()?;
        self.exploration.validate(self.beam.length_m, tick_s)?;
        self.recognition
            .validate(&self.motors, self.exploration.goal)?;
        self.identification.validate(tick_s)?;
        self.runtime.validate(tick_s)?;
        self.hardware.validate(&self.runtime, tick_s)?;
        self.simulation
            .validate(&self.sensors.force_torque, &self.motors)?;
        self.contact.validate()?;
        for (i, o) in self.objects.iter().enumerate() {
            o.validate(&format!("objects[{i}]"))?;
        }
        Ok(())
    }
}

impl BeamConfig {
    /// The beam's keys: a slender beam (Euler-Bernoulli holds), of a material that exists, that
    /// stays within the linear model under its own weight (`simulation.gravity_m_s2`).
    fn validate(&self, gravity_m_s2: f64) -> Result<(), ConfigError> {
        let b = self;
        within(
            "beam.length_m",
            b.length_m,
            0.01..=10.0,
            "an antenna of 1 cm to 10 m",
        )?;
        positive_up_to(
            "beam.radius_m",
            b.radius_m,
            SLENDERNESS * b.length_m,
            "a slender beam, at least 20 radii long: Euler-Bernoulli theory holds",
        )?;
        let section = std::f64::consts::PI * b.radius_m * b.radius_m;
        within(
            "beam.density_kg_per_m",
            b.density_kg_per_m,
            MATERIAL_DENSITY_KG_M3.start() * section..=MATERIAL_DENSITY_KG_M3.end() * section,
            "the section of this radius filled with a material from aerogel (1 kg/m^3) to \
             osmium (22,600 kg/m^3)",
        )?;
        within(
            "beam.young_modulus_pa",
            b.young_modulus_pa,
            1e5..=1.2e12,
            "from soft elastomers to diamond",
        )?;
        let solid = std::f64::consts::PI * b.radius_m.powi(4) / 4.0;
        within(
            "beam.second_moment_m4",
            b.second_moment_m4,
            1e-6 * solid..=1.01 * solid,
            "no section within this radius is stiffer than the solid one, pi r^4 / 4; a tube \
             a millionth of that is no beam",
        )?;
        for (i, z) in b.damping.mode_damping_ratios.iter().enumerate() {
            let key = format!("beam.damping.mode_damping_ratios[{i}]");
            finite(&key, *z)?;
            if !(0.0..1.0).contains(z) {
                return Err(ConfigError::at(key, format!("must be in [0, 1), got {z}")));
            }
        }
        within(
            "beam.tip_mass_kg",
            b.tip_mass_kg,
            0.0..=10.0 * b.mass_kg(),
            "none, or up to ten times the rod's mass (beyond, the rod is a spring, not an antenna)",
        )?;
        // A cantilever under its weight w sags w L^4 / (8 E I) at the tip, and P L^3 / (3 E I)
        // more under a tip weight P.
        let sag = b.density_kg_per_m * gravity_m_s2 * b.length_m.powi(4)
            / (8.0 * b.flexural_rigidity())
            + b.tip_mass_kg * gravity_m_s2 * b.length_m.powi(3) / (3.0 * b.flexural_rigidity());
        if sag > MAX_SAG_FRACTION * b.length_m {
            return Err(ConfigError::at(
                "beam.young_modulus_pa",
                format!(
                    "the beam would sag {sag:.3} m under its own weight, more than {} of its \
                     {} m length: beyond the linear model (stiffen it, or shorten it)",
                    MAX_SAG_FRACTION, b.length_m
                ),
            ));
        }
        Ok(())
    }
}

/// The thickest beam, as a fraction of its length, the Euler-Bernoulli model describes.
const SLENDERNESS: f64 = 0.05;
/// The lightest and densest materials a beam is made of (kg/m^3).
const MATERIAL_DENSITY_KG_M3: std::ops::RangeInclusive<f64> = 1.0..=25_000.0;
/// The most a beam may sag under gravity, as a fraction of its length: the paper's beam sags
/// 7.5 %; past a quarter the small-deflection model is off by several percent at the tip.
const MAX_SAG_FRACTION: f64 = 0.25;

impl MotorsConfig {
    /// Each motor's keys, and an attitude travel that stays off the vertical.
    fn validate(&self) -> Result<(), ConfigError> {
        for (name, m) in [("azimuth", &self.azimuth), ("attitude", &self.attitude)] {
            let k = |f: &str| format!("motors.{name}.{f}");
            positive_up_to(
                &k("gain_nm_per_v"),
                m.gain_nm_per_v,
                100.0,
                "a servomotor's torque per volt",
            )?;
            within(
                &k("rotor_inertia_kg_m2"),
                m.rotor_inertia_kg_m2,
                1e-10..=10.0,
                "a rotor of a micromotor to a large servomotor",
            )?;
            within(
                &k("viscous_friction_nm_s_per_rad"),
                m.viscous_friction_nm_s_per_rad,
                0.0..=100.0,
                "a motor's viscous friction",
            )?;
            positive_up_to(
                &k("saturation_v"),
                m.saturation_v,
                1000.0,
                "an amplifier's output",
            )?;
            // Above the saturation the motor cannot move: a jammed motor, which the controller's
            // saturation fault handles, not a configuration's mistake.
            within(
                &k("coulomb_friction_v"),
                m.coulomb_friction_v,
                0.0..=1000.0,
                "a friction in volts of an amplifier's output",
            )?;
            within(
                &k("gear_ratio"),
                m.gear_ratio,
                0.01..=1e5,
                "a gearbox's ratio",
            )?;
            within(
                &k("limit_min_rad"),
                m.limit_min_rad,
                -std::f64::consts::PI..=std::f64::consts::PI,
                "a travel within one turn",
            )?;
            within(
                &k("limit_max_rad"),
                m.limit_max_rad,
                -std::f64::consts::PI..=std::f64::consts::PI,
                "a travel within one turn",
            )?;
            if m.limit_min_rad >= m.limit_max_rad {
                return Err(ConfigError::at(
                    k("limit_max_rad"),
                    "must be greater than limit_min_rad",
                ));
            }
        }
        if attitude_travel_reaches_the_vertical(&self.attitude) {
            return Err(ConfigError::at(
                "motors.attitude.limit_max_rad",
                "attitude travel must stay within (-pi/2, pi/2): the azimuthal plane degenerates at the vertical",
            ));
        }
        Ok(())
    }
}

impl SensorsConfig {
    /// The encoder's step, and each F/T axis's range, resolution, noise and bias within it.
    fn validate(&self) -> Result<(), ConfigError> {
        positive_up_to(
            "sensors.encoder.resolution_rad",
            self.encoder.resolution_rad,
            0.1,
            "an encoder of at least 63 steps a turn",
        )?;
        let ft = &self.force_torque;
        let key = |name: &str, i: usize| format!("sensors.force_torque.{name}[{i}]");
        for i in 0..3 {
            for (name, range, max, unit) in [
                ("force", ft.force_range_n[i], 1e5, "N"),
                ("torque", ft.torque_range_nm[i], 1e4, "N m"),
            ] {
                let suffix = if name == "force" { "n" } else { "nm" };
                positive_up_to(
                    &key(&format!("{name}_range_{suffix}"), i),
                    range,
                    max,
                    &format!("a force/torque sensor's range ({unit})"),
                )?;
            }
            let (force, torque) = (ft.force_range_n[i], ft.torque_range_nm[i]);
            for (name, v, range) in [
                ("force_resolution_n", ft.force_resolution_n[i], force),
                ("torque_resolution_nm", ft.torque_resolution_nm[i], torque),
            ] {
                positive_up_to(&key(name, i), v, range, "one step within the range")?;
            }
            for (name, v, range) in [
                ("force_noise_std_n", ft.force_noise_std_n[i], force),
                ("torque_noise_std_nm", ft.torque_noise_std_nm[i], torque),
            ] {
                within(&key(name, i), v, 0.0..=range, "noise within the range")?;
            }
            for (name, v, range) in [
                ("force_bias_n", ft.force_bias_n[i], force),
                ("torque_bias_nm", ft.torque_bias_nm[i], torque),
            ] {
                within(&key(name, i), v, -range..=range, "a bias within the range")?;
            }
        }
        toml_integer("sensors.force_torque.seed", ft.seed)?;
        let widest = ft.torque_range_nm.iter().copied().fold(0.0, f64::max);
        within(
            "sensors.force_torque.band_noise_std_nm",
            ft.band_noise_std_nm,
            0.0..=widest,
            "noise within the range",
        )?;
        if ft.delay_samples > MAX_SENSOR_DELAY_SAMPLES {
            return Err(ConfigError::at(
                "sensors.force_torque.delay_samples",
                format!(
                    "must be at most {MAX_SENSOR_DELAY_SAMPLES} samples, got {}",
                    ft.delay_samples
                ),
            ));
        }
        Ok(())
    }
}

impl ControlConfig {
    /// The controllers' keys; the inner pole must beat each motor's own (`motors`) and stay
    /// well below the sampling rate (`simulation.tick_s`), as must the mode Q(s) cancels.
    fn validate(&self, motors: &MotorsConfig, tick_s: f64) -> Result<(), ConfigError> {
        let c = self;
        if c.plant_modes.len() > MAX_PLANT_MODES {
            return Err(ConfigError::at(
                "control.plant_modes",
                format!(
                    "at most {MAX_PLANT_MODES} modes, got {}",
                    c.plant_modes.len()
                ),
            ));
        }
        for (i, [w, z, r]) in c.plant_modes.iter().enumerate() {
            let key = |j: usize| format!("control.plant_modes[{i}][{j}]");
            positive_up_to(&key(0), *w, 1e5, "a mode's natural frequency (rad/s)")?;
            finite(&key(1), *z)?;
            if !(0.0..1.0).contains(z) {
                return Err(ConfigError::at(
                    key(1),
                    format!("a damping ratio in [0, 1), got {z}"),
                ));
            }
            positive_up_to(
                &key(2),
                *r,
                1e3,
                "a mode's residue of Gamma/theta (N m/rad)",
            )?;
        }
        positive_up_to(
            "control.inner_pole_rad_s",
            c.inner_pole_rad_s,
            MAX_POLE_TICKS / tick_s,
            "sampled at least 4 pi times per unit of the pole, as digital control needs",
        )?;
        for (i, name) in ["azimuth", "attitude"].iter().enumerate() {
            let m = motors.get(i);
            if 4.0 * c.inner_pole_rad_s <= m.viscous_friction_nm_s_per_rad / m.rotor_inertia_kg_m2 {
                return Err(ConfigError::at(
                    "control.inner_pole_rad_s",
                    format!("4 p must exceed the motor pole v/J of motors.{name} for a stable h"),
                ));
            }
        }
        positive_up_to(
            "control.friction_velocity_scale_rad_s",
            c.friction_velocity_scale_rad_s,
            10.0,
            "a velocity the motors reach",
        )?;
        within(
            "control.friction_learning_rate_per_s",
            c.friction_learning_rate_per_s,
            0.0..=1.0 / tick_s,
            "learning faster than a tick chases the noise",
        )?;
        positive_up_to(
            "control.outer_gain_rad_per_nm",
            c.outer_gain_rad_per_nm,
            1e4,
            "a loop gain",
        )?;
        positive_up_to(
            "control.outer_pole_time_constant_s",
            c.outer_pole_time_constant_s,
            100.0,
            "a time constant of the beam's dynamics",
        )?;
        within(
            "control.outer_zero_time_constant_s",
            c.outer_zero_time_constant_s,
            0.0..=c.outer_pole_time_constant_s,
            "R is a lag, f >= 1: the zero's time constant is at most the pole's",
        )?;
        positive_up_to("control.outer_order", c.outer_order, 2.0, "eq. (8)'s order")?;
        if !(2..=100_000).contains(&c.fractional_memory) {
            return Err(ConfigError::at(
                "control.fractional_memory",
                "must be 2..=100000 samples",
            ));
        }
        let nyquist = std::f64::consts::PI / tick_s;
        positive_up_to(
            "control.first_mode_rad_s",
            c.first_mode_rad_s,
            0.5 * nyquist,
            "below half the Nyquist frequency: the notch Q(s) needs samples of its mode",
        )?;
        if let Some(k) = c.integer_gain_rad_per_nm {
            positive_up_to("control.integer_gain_rad_per_nm", k, 1e4, "a loop gain")?;
        }
        if let Some(t) = c.integer_time_constant_s {
            positive_up_to(
                "control.integer_time_constant_s",
                t,
                100.0,
                "a time constant of the beam's dynamics",
            )?;
        }
        if c.integer_gain_rad_per_nm.is_some() != c.integer_time_constant_s.is_some() {
            return Err(ConfigError::at(
                "control.integer_time_constant_s",
                "give both integer_gain_rad_per_nm and integer_time_constant_s, or neither",
            ));
        }
        positive_up_to(
            "control.max_saturation_s",
            c.max_saturation_s,
            3600.0,
            "an hour at most",
        )?;
        positive_up_to(
            "control.switch_time_constant_s",
            c.switch_time_constant_s,
            100.0,
            "a blend of a move's length",
        )?;
        Ok(())
    }
}

/// The fastest closed-loop pole, in units of the sampling rate: p T <= 1/2 samples it at
/// least 4 pi times per unit, the rule of thumb of sampled control.
const MAX_POLE_TICKS: f64 = 0.5;

impl EstimationConfig {
    /// A given gravity coefficient must be finite.
    fn validate(&self) -> Result<(), ConfigError> {
        if let Some(mu) = self.gravity_coefficient {
            within(
                "estimation.gravity_coefficient",
                mu,
                -10.0..=10.0,
                "eq. (13)'s coefficient, of order one",
            )?;
        }
        Ok(())
    }
}

impl DetectionConfig {
    /// Thresholds and the filter positive, the re-arming fraction in (0, 1).
    fn validate(&self) -> Result<(), ConfigError> {
        let d = self;
        for (i, t) in d.thresholds.iter().enumerate() {
            positive_up_to(
                &format!("detection.thresholds[{i}]"),
                *t,
                1e4,
                "a torque or its rate",
            )?;
        }
        within(
            "detection.filter_time_constant_s",
            d.filter_time_constant_s,
            1e-6..=10.0,
            "a filter of a microsecond to ten seconds",
        )?;
        if !(d.rearm_fraction > 0.0 && d.rearm_fraction < 1.0) {
            return Err(ConfigError::at(
                "detection.rearm_fraction",
                format!("must be in (0, 1), got {}", d.rearm_fraction),
            ));
        }
        within(
            "detection.rearm_s",
            d.rearm_s,
            0.0..=3600.0,
            "an hour at most",
        )?;
        positive_up_to(
            "detection.observer_residue_nm_per_rad",
            d.observer_residue_nm_per_rad,
            1e3,
            "a mode's residue of Gamma/theta (N m/rad)",
        )?;
        within(
            "detection.observer_two_sigma_per_s",
            d.observer_two_sigma_per_s,
            0.0..=2.0 * d.observer_omega_rad_s.abs(),
            "twice the pole's real part, an underdamped mode's: 0 to 2 omega",
        )?;
        positive_up_to(
            "detection.observer_omega_rad_s",
            d.observer_omega_rad_s,
            1e4,
            "the first mode's frequency (rad/s)",
        )?;
        Ok(())
    }
}

impl RuntimeConfig {
    /// A real-time priority the scheduler knows, a CPU a CPU set holds, a stuck tick some
    /// ticks long (`simulation.tick_s`).
    fn validate(&self, tick_s: f64) -> Result<(), ConfigError> {
        let r = self;
        if !(0..=99).contains(&r.realtime_priority) {
            return Err(ConfigError::at(
                "runtime.realtime_priority",
                format!("must be 0 (none) or 1-99, got {}", r.realtime_priority),
            ));
        }
        if let Some(cpu) = r.cpu
            && cpu >= MAX_CPUS
        {
            return Err(ConfigError::at(
                "runtime.cpu",
                format!("must be below {MAX_CPUS} (the CPUs a CPU set holds), got {cpu}"),
            ));
        }
        toml_integer("runtime.max_overruns", r.max_overruns)?;
        within(
            "runtime.stuck_tick_s",
            r.stuck_tick_s,
            (10.0 * tick_s).max(0.05)..=60.0,
            "ten ticks (and 50 ms) to a minute",
        )?;
        Ok(())
    }
}

/// The most identified modes a plant may list.
const MAX_PLANT_MODES: usize = 12;
/// The CPUs Linux's `cpu_set_t` holds (CPU_SETSIZE).
const MAX_CPUS: usize = 1024;

impl HardwareConfig {
    /// The backend's keys; real hardware runs paced (`runtime.paced`); data goes stale no
    /// sooner than a tick (`simulation.tick_s`).
    fn validate(&self, runtime: &RuntimeConfig, tick_s: f64) -> Result<(), ConfigError> {
        let h = self;
        if h.backend != HardwareBackend::Twin && !runtime.paced {
            return Err(ConfigError::at(
                "runtime.paced",
                "real hardware runs paced in real time (only the twin may run free)",
            ));
        }
        if h.serial_baud == 0 || h.serial_baud > 100_000_000 {
            return Err(ConfigError::at(
                "hardware.serial_baud",
                format!("must be in 1..=100000000, got {}", h.serial_baud),
            ));
        }
        for i in 0..2 {
            positive_up_to(
                &format!("hardware.encoder_counts_per_rad[{i}]"),
                h.encoder_counts_per_rad[i],
                1e12,
                "an encoder's counts",
            )?;
            positive_up_to(
                &format!("hardware.motor_output_scale[{i}]"),
                h.motor_output_scale[i],
                1e3,
                "an amplifier's input scale",
            )?;
        }
        if h.backend == HardwareBackend::SerialNetft {
            if h.netft_address.parse::<std::net::SocketAddr>().is_err() {
                return Err(ConfigError::at(
                    "hardware.netft_address",
                    format!("must be an IP address and port, got `{}`", h.netft_address),
                ));
            }
            if h.serial_port.is_empty() {
                return Err(ConfigError::at("hardware.serial_port", "must name a port"));
            }
        }
        for (key, v) in [
            ("hardware.netft_counts_per_force", h.netft_counts_per_force),
            (
                "hardware.netft_counts_per_torque",
                h.netft_counts_per_torque,
            ),
        ] {
            positive_up_to(key, v, 1e12, "a sensor's counts")?;
        }
        within(
            "hardware.stale_after_s",
            h.stale_after_s,
            tick_s..=10.0,
            "no sooner than a tick (every sample would be stale), no later than 10 s",
        )?;
        if !(1..=4096).contains(&h.netft_max_datagrams_per_tick) {
            return Err(ConfigError::at(
                "hardware.netft_max_datagrams_per_tick",
                format!("must be 1-4096, got {}", h.netft_max_datagrams_per_tick),
            ));
        }
        if h.serial_max_dropped_commands > 63 {
            return Err(ConfigError::at(
                "hardware.serial_max_dropped_commands",
                format!(
                    "must be 0-63 (of the last 64 commands), got {}",
                    h.serial_max_dropped_commands
                ),
            ));
        }
        positive_up_to(
            "hardware.serial_stop_timeout_s",
            h.serial_stop_timeout_s,
            1.0,
            "the way out waits for it",
        )?;
        for (i, row) in h.ft_calibration.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                within(
                    &format!("hardware.ft_calibration[{i}][{j}]"),
                    *v,
                    -1e6..=1e6,
                    "a gain from a gauge's volts",
                )?;
            }
        }
        Ok(())
    }
}

impl SimulationConfig {
    /// The twin's keys (its tick and gravity, which other sections' bounds use, come first in
    /// [`Config::validate`]), the sensor's noise band below this tick's Nyquist frequency, and
    /// a start within the motors' travel.
    fn validate(&self, ft: &ForceTorqueConfig, motors: &MotorsConfig) -> Result<(), ConfigError> {
        let s = self;
        let nyquist = 0.5 / s.tick_s;
        let [lo, hi] = ft.band_noise_hz;
        positive("sensors.force_torque.band_noise_hz[0]", lo)?;
        if !(hi > lo && hi < nyquist) {
            return Err(ConfigError::at(
                "sensors.force_torque.band_noise_hz[1]",
                format!(
                    "must lie between the low edge {lo} Hz and the Nyquist frequency {nyquist} Hz, got {hi}"
                ),
            ));
        }
        if s.elements == 0 || s.elements > 2000 {
            return Err(ConfigError::at(
                "simulation.elements",
                format!("must be in 1..=2000, got {}", s.elements),
            ));
        }
        if s.contact_substeps == 0 || s.contact_substeps > 1000 {
            return Err(ConfigError::at(
                "simulation.contact_substeps",
                format!("must be in 1..=1000, got {}", s.contact_substeps),
            ));
        }
        for (i, m) in [&motors.azimuth, &motors.attitude].iter().enumerate() {
            within(
                &format!("simulation.initial_theta_rad[{i}]"),
                s.initial_theta_rad[i],
                m.limit_min_rad..=m.limit_max_rad,
                "within the motor's travel",
            )?;
        }
        Ok(())
    }
}

impl ContactConfig {
    /// Penalty stiffness positive, damping and friction non-negative, each of a contact.
    fn validate(&self) -> Result<(), ConfigError> {
        let c = self;
        positive_up_to(
            "contact.stiffness_n_per_m",
            c.stiffness_n_per_m,
            1e9,
            "a contact's stiffness",
        )?;
        within(
            "contact.damping_n_s_per_m",
            c.damping_n_s_per_m,
            0.0..=1e6,
            "a contact's damping",
        )?;
        within(
            "contact.friction_coefficient",
            c.friction_coefficient,
            0.0..=10.0,
            "a coefficient of friction",
        )?;
        positive_up_to(
            "contact.friction_regularisation_m_s",
            c.friction_regularisation_m_s,
            1.0,
            "a slip speed",
        )?;
        positive_up_to(
            "contact.tangential_stiffness_ratio",
            c.tangential_stiffness_ratio,
            10.0,
            "a ratio of tangential to normal stiffness",
        )?;
        Ok(())
    }
}

impl ExplorationConfig {
    /// The task's keys: angles within a turn, durations within an hour, a press below the
    /// sensor's range (`sensors`), taps that rise less than the beam is long.
    fn validate(&self, length_m: f64, tick_s: f64) -> Result<(), ConfigError> {
        let k = |f: &str| format!("exploration.{f}");
        let pi = std::f64::consts::PI;
        for (key, v) in [
            ("start_azimuth_rad", self.start_azimuth_rad),
            ("end_azimuth_rad", self.end_azimuth_rad),
        ] {
            within(&k(key), v, -pi..=pi, "an azimuth within one turn")?;
        }
        if self.start_azimuth_rad == self.end_azimuth_rad {
            return Err(ConfigError::at(
                k("end_azimuth_rad"),
                "must differ from start_azimuth_rad (the sweep has no length)",
            ));
        }
        within(
            &k("first_attitude_rad"),
            self.first_attitude_rad,
            -0.5 * pi..=0.5 * pi,
            "an attitude off the vertical",
        )?;
        finite(&k("height_step_m"), self.height_step_m)?;
        if self.points == 0 || self.points > 10_000 {
            return Err(ConfigError::at(
                k("points"),
                format!("must be in 1..=10000, got {}", self.points),
            ));
        }
        let rise = self.height_step_m.abs() * (self.points - 1) as f64;
        if rise >= length_m {
            return Err(ConfigError::at(
                k("height_step_m"),
                format!("the taps would rise {rise} m, more than the beam's length"),
            ));
        }
        for (key, v) in [
            ("approach_duration_s", self.approach_duration_s),
            ("step_duration_s", self.step_duration_s),
            ("retract_duration_s", self.retract_duration_s),
            ("hold_average_s", self.hold_average_s),
        ] {
            within(&k(key), v, tick_s..=3600.0, "a tick to an hour")?;
        }
        within(
            &k("guard_window_s"),
            self.guard_window_s,
            tick_s..=60.0,
            "a tick to a minute",
        )?;
        for (key, v) in [
            ("approach_timeout_s", self.approach_timeout_s),
            ("settle_s", self.settle_s),
            ("arm_timeout_s", self.arm_timeout_s),
            ("hold_settle_s", self.hold_settle_s),
        ] {
            within(&k(key), v, 0.0..=3600.0, "an hour at most")?;
        }
        positive_up_to(
            &k("press_rate_rad_s"),
            self.press_rate_rad_s,
            10.0,
            "a rate the motors reach",
        )?;
        positive_up_to(&k("max_press_rad"), self.max_press_rad, pi, "within a turn")?;
        positive_up_to(
            &k("press_torque_nm"),
            self.press_torque_nm,
            1e4,
            "a torque a sensor reads",
        )?;
        positive_up_to(
            &k("min_force_n"),
            self.min_force_n,
            1e5,
            "a force a sensor reads",
        )?;
        if let Some(arc) = self.aim_arc_m {
            positive_up_to(&k("aim_arc_m"), arc, length_m, "a point of the beam")?;
        }
        positive_up_to(
            &k("slot_min_depth_m"),
            self.slot_min_depth_m,
            length_m,
            "within the beam's reach",
        )?;
        for (key, v) in [
            ("press_max_deflection", self.press_max_deflection),
            ("max_deflection", self.max_deflection),
        ] {
            if !(v > 0.0 && v <= 0.5) {
                return Err(ConfigError::at(
                    k(key),
                    format!("must be a fraction of the length in (0, 0.5], got {v}"),
                ));
            }
        }
        Ok(())
    }
}

fn attitude_travel_reaches_the_vertical(m: &MotorConfig) -> bool {
    let half_pi = std::f64::consts::FRAC_PI_2;
    m.limit_min_rad < -half_pi - 1e-12 || m.limit_max_rad > half_pi + 1e-12
}

/// How far from the antenna an object may be (m): beyond it, a reach no beam has.
const WORLD_M: f64 = 1e3;

impl ObjectConfig {
    fn validate(&self, key: &str) -> Result<(), ConfigError> {
        let k = |f: &str| format!("{key}.{f}");
        let size = |f: &str, v: f64| positive_up_to(&k(f), v, WORLD_M, "within the world");
        match self {
            ObjectConfig::Plane { point_m, normal } => {
                place(&k("point_m"), point_m)?;
                direction(&k("normal"), normal)
            }
            ObjectConfig::Cylinder {
                base_m,
                axis,
                radius_m,
                length_m,
            } => {
                place(&k("base_m"), base_m)?;
                direction(&k("axis"), axis)?;
                size("radius_m", *radius_m)?;
                size("length_m", *length_m)
            }
            ObjectConfig::SlottedCylinder {
                base_m,
                axis,
                radius_m,
                length_m,
                slot_bottom_m,
                slot_top_m,
                slot_depth_m,
            } => {
                place(&k("base_m"), base_m)?;
                direction(&k("axis"), axis)?;
                size("radius_m", *radius_m)?;
                size("length_m", *length_m)?;
                within(
                    &k("slot_bottom_m"),
                    *slot_bottom_m,
                    0.0..=*length_m,
                    "within the length",
                )?;
                finite(&k("slot_top_m"), *slot_top_m)?;
                if !(slot_top_m > slot_bottom_m && slot_top_m <= length_m) {
                    return Err(ConfigError::at(
                        k("slot_top_m"),
                        "must lie above slot_bottom_m and within the length",
                    ));
                }
                positive(&k("slot_depth_m"), *slot_depth_m)?;
                if slot_depth_m >= radius_m {
                    return Err(ConfigError::at(
                        k("slot_depth_m"),
                        "must be smaller than the radius",
                    ));
                }
                Ok(())
            }
            ObjectConfig::Sphere { center_m, radius_m } => {
                place(&k("center_m"), center_m)?;
                size("radius_m", *radius_m)
            }
            ObjectConfig::Box {
                center_m,
                half_extents_m,
                yaw_rad,
                pitch_rad,
            } => {
                place(&k("center_m"), center_m)?;
                for (i, h) in half_extents_m.iter().enumerate() {
                    positive_up_to(
                        &format!("{key}.half_extents_m[{i}]"),
                        *h,
                        WORLD_M,
                        "within the world",
                    )?;
                }
                let turn = 2.0 * std::f64::consts::PI;
                within(&k("yaw_rad"), *yaw_rad, -turn..=turn, "within a turn")?;
                within(&k("pitch_rad"), *pitch_rad, -turn..=turn, "within a turn")
            }
        }
    }
}

fn finite(key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::at(
            key,
            format!("must be a finite number, got {v}"),
        ))
    }
}

fn positive(key: &str, v: f64) -> Result<(), ConfigError> {
    finite(key, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::at(key, format!("must be positive, got {v}")))
    }
}

/// `v` in the closed `range`, `why` saying what the range is.
fn within(
    key: &str,
    v: f64,
    range: std::ops::RangeInclusive<f64>,
    why: &str,
) -> Result<(), ConfigError> {
    finite(key, v)?;
    if range.contains(&v) {
        Ok(())
    } else {
        Err(ConfigError::at(
            key,
            format!(
                "must be in [{}, {}] ({why}), got {v}",
                range.start(),
                range.end()
            ),
        ))
    }
}

/// `v` in (0, max], `why` saying what the bound is.
fn positive_up_to(key: &str, v: f64, max: f64, why: &str) -> Result<(), ConfigError> {
    positive(key, v)?;
    if v <= max {
        Ok(())
    } else {
        Err(ConfigError::at(
            key,
            format!("must be in (0, {max}] ({why}), got {v}"),
        ))
    }
}

/// An integer a TOML document holds (every configuration is written as one, to its logs).
fn toml_integer(key: &str, v: u64) -> Result<(), ConfigError> {
    if v > i64::MAX as u64 {
        return Err(ConfigError::at(
            key,
            format!(
                "must be at most {} (TOML's largest integer), got {v}",
                i64::MAX
            ),
        ));
    }
    Ok(())
}

fn finite3(key: &str, v: &[f64; 3]) -> Result<(), ConfigError> {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{key}[{i}]"), *x)?;
    }
    Ok(())
}

/// A point of the world.
fn place(key: &str, v: &[f64; 3]) -> Result<(), ConfigError> {
    for (i, x) in v.iter().enumerate() {
        within(
            &format!("{key}[{i}]"),
            *x,
            -WORLD_M..=WORLD_M,
            "within the world",
        )?;
    }
    Ok(())
}

fn direction(key: &str, v: &[f64; 3]) -> Result<(), ConfigError> {
    finite3(key, v)?;
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if n > 1e-9 {
        Ok(())
    } else {
        Err(ConfigError::at(key, "must be a non-zero direction"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml_and_json() {
        let c = Config::default();
        c.validate().unwrap();
        assert_eq!(Config::from_toml_str(&c.to_toml_string()).unwrap(), c);
        assert_eq!(Config::from_json_str(&c.to_json_string()).unwrap(), c);
    }

    #[test]
    fn every_float_written_as_json_reads_back_to_the_bit() {
        // serde_json's default parser may miss by an ulp (its `float_roundtrip` feature, on
        // here, does not): a configuration saved as JSON would read back as another one.
        let mut bits: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..20_000 {
            bits ^= bits << 13;
            bits ^= bits >> 7;
            bits ^= bits << 17;
            // Magnitudes of 1e-10 to 1e12, as a configuration's values have.
            let unit = f64::from_bits(0x3FF0_0000_0000_0000 | (bits >> 12)) - 1.0;
            let x = unit * 10f64.powi((bits % 23) as i32 - 10);
            let text = serde_json::json!({ "x": x }).to_string();
            let back: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert_eq!(
                back["x"].as_f64().map(f64::to_bits),
                Some(x.to_bits()),
                "{text}"
            );
        }
    }

    #[test]
    fn the_laboratory_profile_changes_only_the_contact_and_the_force_torque_sensor() {
        let (lab, ideal) = (Config::paper_lab(), Config::default());
        assert_ne!(lab.contact, ideal.contact);
        assert_ne!(lab.sensors.force_torque, ideal.sensors.force_torque);
        let mut same = lab.clone();
        same.contact = ideal.contact.clone();
        same.sensors.force_torque = ideal.sensors.force_torque.clone();
        assert_eq!(same, ideal);
        // What the bench adds: friction (along the rod too), the structure's band noise and
        // the acquisition's sample of delay.
        assert!(lab.contact.friction_coefficient > 0.0);
        assert!(lab.sensors.force_torque.band_noise_std_nm > 0.0);
        assert_eq!(lab.sensors.force_torque.delay_samples, 1);
    }

    #[test]
    fn empty_document_is_the_paper_antenna() {
        assert_eq!(Config::from_toml_str("").unwrap(), Config::default());
    }

    #[test]
    fn calibrated_modulus_is_near_table1() {
        let e = Config::default().beam.young_modulus_pa;
        assert!((118e9..125e9).contains(&e), "{e}");
    }

    #[test]
    fn unknown_key_is_named() {
        let err = Config::from_toml_str("[beam]\nlenght_m = 1.0\n").unwrap_err();
        assert!(err.message.contains("lenght_m"), "{err}");
    }

    #[test]
    fn non_physical_values_are_named() {
        let err = Config::from_toml_str("[beam]\nlength_m = -1.0\n").unwrap_err();
        assert_eq!(err.key, "beam.length_m");
        let err = Config::from_toml_str("[simulation]\nelements = 0\n").unwrap_err();
        assert_eq!(err.key, "simulation.elements");
        let err = Config::from_json_str(r#"{"beam": {"radius_m": NaN}}"#).unwrap_err();
        assert!(
            err.message.contains("NaN") || err.message.contains("expected"),
            "{err}"
        );
        let mut c = Config::default();
        c.beam.young_modulus_pa = f64::NAN;
        assert_eq!(c.validate().unwrap_err().key, "beam.young_modulus_pa");
    }

    #[test]
    fn a_wrong_type_is_refused_with_its_key_in_toml_and_json() {
        let err = Config::from_toml_str("[beam]\nlength_m = \"long\"\n").unwrap_err();
        assert_eq!(err.key, "beam.length_m", "{err}");
        let err = Config::from_json_str(r#"{"simulation": {"elements": -3}}"#).unwrap_err();
        assert_eq!(err.key, "simulation.elements", "{err}");
        let err = Config::from_json_str(
            r#"{"objects": [{"kind": "cylinder", "base_m": [0, 0, 0],
            "axis": [0, 0, 1], "radius_m": "wide", "length_m": 1}]}"#,
        )
        .unwrap_err();
        // An object is read through its kind first (serde buffers it): the object is named,
        // and the value refused.
        assert_eq!(err.key, "objects[0]", "{err}");
        assert!(err.message.contains("\"wide\""), "{err}");
    }

    #[test]
    fn an_array_longer_or_shorter_than_its_key_holds_is_refused() {
        for doc in [
            "[simulation]\ninitial_theta_rad = [0.0, 0.0, 5.0]\n",
            "[simulation]\ninitial_theta_rad = [0.0]\n",
        ] {
            let err = Config::from_toml_str(doc).unwrap_err();
            assert_eq!(err.key, "simulation.initial_theta_rad", "{doc}: {err}");
        }
    }

    #[test]
    fn a_section_given_as_an_array_is_refused_not_filled_by_position() {
        let err = Config::from_toml_str("beam = [0.5, 0.001]\n").unwrap_err();
        assert_eq!(err.key, "beam", "{err}");
        assert!(err.message.contains("table"), "{err}");
        let err = Config::from_json_str(r#"{"motors": {"azimuth": [0.003]}}"#).unwrap_err();
        assert_eq!(err.key, "motors.azimuth", "{err}");
        let err =
            Config::from_json_str(r#"{"objects": [["plane", [0, 0, 0], [0, 0, 1]]]}"#).unwrap_err();
        assert_eq!(err.key, "objects[0]", "{err}");
        let err = Config::from_json_str("[1, 2]").unwrap_err();
        assert_eq!(err.key, "", "{err}");
    }

    #[test]
    fn values_past_physics_are_refused_with_their_key() {
        for (doc, key) in [
            (
                "[control]\ninner_pole_rad_s = 1e300",
                "control.inner_pole_rad_s",
            ),
            ("[simulation]\ntick_s = 1e-10", "simulation.tick_s"),
            ("[simulation]\ntick_s = 5.0", "simulation.tick_s"),
            ("[beam]\nyoung_modulus_pa = 1e300", "beam.young_modulus_pa"),
            ("[beam]\nyoung_modulus_pa = 1e-300", "beam.young_modulus_pa"),
            ("[beam]\ndensity_kg_per_m = 1e-300", "beam.density_kg_per_m"),
            ("[beam]\nsecond_moment_m4 = 1e300", "beam.second_moment_m4"),
            ("[beam]\nlength_m = 1e300", "beam.length_m"),
            ("[beam]\nradius_m = 0.2", "beam.radius_m"),
            (
                "[motors.azimuth]\nrotor_inertia_kg_m2 = 1e-300",
                "motors.azimuth.rotor_inertia_kg_m2",
            ),
            (
                "[detection]\nfilter_time_constant_s = 1e-300",
                "detection.filter_time_constant_s",
            ),
            ("[hardware]\nstale_after_s = 1e-6", "hardware.stale_after_s"),
            ("[runtime]\ncpu = 5000", "runtime.cpu"),
            (
                "[simulation]\ninitial_theta_rad = [3.0, 0.0]",
                "simulation.initial_theta_rad[0]",
            ),
        ] {
            let err = Config::from_toml_str(doc).unwrap_err();
            assert_eq!(err.key, key, "{doc}: {err}");
        }
        // Past TOML's largest integer, which every configuration is written as.
        let err = Config::from_json_str(r#"{"runtime": {"max_overruns": 18446744073709551615}}"#)
            .unwrap_err();
        assert_eq!(err.key, "runtime.max_overruns", "{err}");
    }

    #[test]
    fn a_beam_that_would_sag_past_the_linear_model_is_refused() {
        // The paper's beam sags 7.5 % of its length; a tenth of its stiffness, 75 %.
        let mut c = Config::default();
        c.validate().unwrap();
        c.beam.young_modulus_pa /= 10.0;
        let err = c.validate().unwrap_err();
        assert_eq!(err.key, "beam.young_modulus_pa");
        assert!(err.message.contains("sag"), "{err}");
        // Without gravity nothing sags.
        c.simulation.gravity_m_s2 = 0.0;
        c.validate().unwrap();
    }

    #[test]
    fn a_controller_that_cannot_be_designed_is_refused_by_the_check_with_its_section() {
        let mut c = Config::default();
        c.control.outer_gain_rad_per_nm = 1e-6;
        c.validate().expect("each key is within its range");
        let err = c.check().unwrap_err();
        assert_eq!(err.key, "control", "{err}");
        let doc = "[control]\nouter_gain_rad_per_nm = 1e-6\n";
        assert_eq!(Config::from_toml_str(doc).unwrap_err(), err);
        // Given the integer equivalent, nothing is left to design and the check passes.
        c.control.integer_gain_rad_per_nm = Some(1.0);
        c.control.integer_time_constant_s = Some(0.1);
        c.check().unwrap();
    }

    #[test]
    fn the_drivers_bounds_are_refused_outside_their_range_with_the_key_named() {
        for (doc, key) in [
            (
                "[hardware]\nnetft_max_datagrams_per_tick = 0\n",
                "hardware.netft_max_datagrams_per_tick",
            ),
            (
                "[hardware]\nnetft_max_datagrams_per_tick = 5000\n",
                "hardware.netft_max_datagrams_per_tick",
            ),
            (
                "[hardware]\nserial_max_dropped_commands = 64\n",
                "hardware.serial_max_dropped_commands",
            ),
            (
                "[hardware]\nserial_stop_timeout_s = 0.0\n",
                "hardware.serial_stop_timeout_s",
            ),
            (
                "[hardware]\nserial_stop_timeout_s = 2.0\n",
                "hardware.serial_stop_timeout_s",
            ),
        ] {
            let err = Config::from_toml_str(doc).unwrap_err();
            assert_eq!(err.key, key, "{doc}: {err}");
        }
        let h = Config::default().hardware;
        assert_eq!(h.netft_max_datagrams_per_tick, 32);
        assert_eq!(h.serial_max_dropped_commands, 2);
        assert_eq!(h.serial_stop_timeout_s, 0.05);
    }

    #[test]
    fn objects_parse_with_their_kind_and_reject_bad_geometry() {
        let text = r#"
[[objects]]
kind = "cylinder"
base_m = [0.5, 0.3, -0.2]
axis = [0.0, 0.0, 1.0]
radius_m = 0.02
length_m = 0.4
"#;
        let c = Config::from_toml_str(text).unwrap();
        assert!(matches!(c.objects[0], ObjectConfig::Cylinder { .. }));
        let bad = text.replace("radius_m = 0.02", "radius_m = 0.0");
        assert_eq!(
            Config::from_toml_str(&bad).unwrap_err().key,
            "objects[0].radius_m"
        );
        let unknown = text.replace("radius_m", "radius");
        assert!(Config::from_toml_str(&unknown).is_err());
    }
}

#[cfg(test)]
mod malformed_input {
    use super::*;

    /// A small deterministic generator, so the test needs no extra crate and repeats exactly.
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            self.0 >> 33
        }
    }

    #[test]
    fn mangled_documents_are_refused_or_accepted_but_never_panic() {
        let text = Config::default().to_toml_string();
        let lines: Vec<&str> = text.lines().collect();
        let junk = [
            "",
            "nan",
            "-1",
            "1e400",
            "\"x\"",
            "[1, 2]",
            "{ a = 1 }",
            "true",
            "= =",
            "[[objects]]",
            "0",
        ];
        let mut rng = Lcg(7);
        let mut refused = 0;
        for _ in 0..2000 {
            let mut doc: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            for _ in 0..1 + rng.next() % 3 {
                let i = (rng.next() as usize) % doc.len();
                let j = (rng.next() as usize) % junk.len();
                match rng.next() % 3 {
                    0 => doc[i] = junk[j].to_string(),
                    1 => {
                        if let Some((key, _)) = doc[i].split_once('=') {
                            doc[i] = format!("{key}= {}", junk[j]);
                        }
                    }
                    _ => {
                        let cut = (rng.next() as usize) % (doc[i].len() + 1);
                        doc[i] = doc[i].chars().take(cut).collect();
                    }
                }
            }
            let mangled = doc.join("\n");
            match std::panic::catch_unwind(|| Config::from_toml_str(&mangled)) {
                Ok(Ok(c)) => c.validate().expect("an accepted document is valid"),
                Ok(Err(e)) => {
                    refused += 1;
                    assert!(!e.message.is_empty());
                }
                Err(_) => panic!("parsing panicked on:\n{mangled}"),
            }
        }
        assert!(
            refused > 500,
            "the mangling should break most documents ({refused} refused)"
        );
    }
}

/// A `Config` field of a value that serde writes in a non-self-describing format (a pickled
/// twin's postcard): its TOML text, since the objects' internally tagged enum and the skipped
/// empty options need a format that describes itself. Read back as written, unvalidated (the
/// value it belongs to was built from it).
pub mod as_toml {
    use super::Config;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(config: &Config, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&config.to_toml_string())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Config, D::Error> {
        let text = String::deserialize(deserializer)?;
        toml::from_str(&text).map_err(serde::de::Error::custom)
    }
}
