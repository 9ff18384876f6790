//! The `Hardware` trait: what the engine reads from and writes to the antenna, whether the
//! antenna is the robot, a replayed log or the digital twin.

/// A force and a torque, the wrench the beam applies to the force/torque sensor, expressed at
/// the beam's base in the rotated frame X', Y', Z' (see `antenna_core::frames`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct Wrench {
    pub force_n: [f64; 3],
    pub torque_nm: [f64; 3],
}

impl Wrench {
    pub fn is_finite(&self) -> bool {
        self.force_n
            .iter()
            .chain(&self.torque_nm)
            .all(|x| x.is_finite())
    }
}

/// Limit switches, closed when a motor reaches the end of its travel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LimitSwitches {
    pub azimuth_min: bool,
    pub azimuth_max: bool,
    pub attitude_min: bool,
    pub attitude_max: bool,
}

impl LimitSwitches {
    pub fn any(&self) -> bool {
        self.azimuth_min || self.azimuth_max || self.attitude_min || self.attitude_max
    }
    pub fn as_array(&self) -> [bool; 4] {
        [
            self.azimuth_min,
            self.azimuth_max,
            self.attitude_min,
            self.attitude_max,
        ]
    }
}

/// Everything the sensors report at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorFrame {
    pub tick: u64,
    pub time_s: f64,
    /// Beam-side motor angles from the encoders (rad): azimuth theta1, attitude theta2.
    pub encoder_rad: [f64; 2],
    pub wrench: Wrench,
    pub limit_switches: LimitSwitches,
    /// A channel of the force/torque sensor is at the end of its range.
    pub wrench_saturated: bool,
}

/// Motor voltages to apply until the next tick.
impl SensorFrame {
    /// What the engine reads of this frame.
    pub fn engine_input(&self) -> antenna_core::engine::EngineInput {
        antenna_core::engine::EngineInput {
            tick: self.tick,
            encoder_rad: self.encoder_rad,
            torque_nm: self.wrench.torque_nm,
            force_n: self.wrench.force_n,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorCommand {
    pub voltage_v: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HardwareError {
    #[error("motor command {index} is not finite ({value}); command refused")]
    NonFiniteCommand { index: usize, value: f64 },
    #[error("device error: {0}")]
    Device(String),
    /// The backend stopped itself (for the twin: its state left the model's range).
    #[error("stopped: {0}")]
    Fault(String),
}

/// A source of sensor frames and a sink of motor commands, one tick at a time.
pub trait Hardware {
    /// The sensors as of the current tick.
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError>;
    /// Apply motor voltages until the next tick. A simulated backend advances one tick here.
    fn write_command(&mut self, command: &MotorCommand) -> Result<(), HardwareError>;
    /// Command zero voltage on both motors (every exit path calls this).
    fn stop_motors(&mut self) -> Result<(), HardwareError>;
    /// The control period (s).
    fn tick_s(&self) -> f64;
}
