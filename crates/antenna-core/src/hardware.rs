//! The `Hardware` trait: what the engine reads from and writes to the antenna, whether the
//! antenna is the robot, a replayed log or the digital twin. It lives in the core, beside the
//! engine, so that the twin and the drivers both implement it without the runtime.

/// A force and a torque, the wrench the beam applies to the force/torque sensor, expressed at
/// the beam's base in the rotated frame X', Y', Z' (see `antenna_core::frames`).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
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

impl SensorFrame {
    /// What the engine reads of this frame.
    pub fn engine_input(&self) -> crate::engine::EngineInput {
        crate::engine::EngineInput {
            tick: self.tick,
            encoder_rad: self.encoder_rad,
            torque_nm: self.wrench.torque_nm,
            force_n: self.wrench.force_n,
        }
    }
}

/// Motor voltages to apply until the next tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorCommand {
    pub voltage_v: [f64; 2],
}

/// A device of the antenna, as errors name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Device {
    /// The motor and encoder board (serial).
    MotorBoard,
    /// The force/torque sensor (the Net F/T).
    ForceTorque,
    /// The data acquisition cards (comedi).
    Daq,
}

impl std::fmt::Display for Device {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Device::MotorBoard => "motor board",
            Device::ForceTorque => "force/torque sensor",
            Device::Daq => "DAQ cards",
        })
    }
}

/// Why a simulated antenna stopped itself: its state left the range its model holds in.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error, serde::Serialize, serde::Deserialize)]
pub enum Divergence {
    #[error("its state is not finite")]
    NonFinite,
    #[error(
        "the tip is deflected {deflection_m:.3} m, beyond the linear beam model's {limit_m:.3} m"
    )]
    Deflection { deflection_m: f64, limit_m: f64 },
}

/// Why a backend could not read or write a tick. Raised on the tick path, so no variant
/// allocates; each carries what went wrong.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum HardwareError {
    #[error("motor command {index} is not finite ({value}); command refused")]
    NonFiniteCommand { index: usize, value: f64 },
    #[error("the {device} has sent nothing new for {age_s:.3} s (allowed: {limit_s:.3} s)")]
    Stale {
        device: Device,
        age_s: f64,
        limit_s: f64,
    },
    /// More datagrams wait than a tick reads, for longer than the stale limit: the newest the
    /// device sent may be newer than the newest read.
    #[error(
        "the {device} sends more than {per_tick} datagrams a tick: the newest has not been reached for {age_s:.3} s (allowed: {limit_s:.3} s)"
    )]
    Flooded {
        device: Device,
        per_tick: u32,
        age_s: f64,
        limit_s: f64,
    },
    /// The device's line would not take the commands: more were dropped than allowed.
    #[error(
        "the {device} is not taking commands: {dropped} of the last {window} dropped (allowed: {allowed})"
    )]
    CommandsDropped {
        device: Device,
        dropped: u32,
        window: u32,
        allowed: u32,
    },
    /// The command that stops the motors did not leave within the wait: they may still be
    /// driven.
    #[error(
        "the {device} did not take the command that stops the motors within {waited_s:.3} s ({unsent} bytes unsent)"
    )]
    StopUnconfirmed {
        device: Device,
        waited_s: f64,
        unsent: u32,
    },
    #[error("the motor board's watchdog tripped: the board cut the motors itself")]
    WatchdogTripped,
    #[error("the force/torque sensor reports status {status:#010x}")]
    SensorStatus { status: u32 },
    #[error("the {device}: {operation} failed ({kind}, os error {errno})")]
    Io {
        device: Device,
        operation: &'static str,
        kind: std::io::ErrorKind,
        errno: i32,
    },
    /// A driver's library call failed with its own error code (comedi's, say).
    #[error("the {device}: {operation} failed (error {code})")]
    Driver {
        device: Device,
        operation: &'static str,
        code: i32,
    },
    /// A replayed log has no more states.
    #[error("the log has ended after {ticks} ticks")]
    EndOfLog { ticks: u64 },
    /// A simulated antenna stopped itself; it refuses to go on until it is reset.
    #[error("the twin stopped at tick {tick}: {cause}; reset it to go on")]
    Diverged { tick: u64, cause: Divergence },
    /// A drill: a fault injected on purpose at this read.
    #[error("an injected fault at read {read}")]
    Injected { read: u64 },
}

impl HardwareError {
    /// An OS error of `device` in `operation`, from the `std::io::Error` the call returned.
    pub fn io(device: Device, operation: &'static str, e: &std::io::Error) -> Self {
        HardwareError::Io {
            device,
            operation,
            kind: e.kind(),
            errno: e.raw_os_error().unwrap_or(0),
        }
    }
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

/// Hardware lent to a wrapper (a probe, a fault injector) for one run.
impl<H: Hardware + ?Sized> Hardware for &mut H {
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError> {
        (**self).read_sensors()
    }
    fn write_command(&mut self, command: &MotorCommand) -> Result<(), HardwareError> {
        (**self).write_command(command)
    }
    fn stop_motors(&mut self) -> Result<(), HardwareError> {
        (**self).stop_motors()
    }
    fn tick_s(&self) -> f64 {
        (**self).tick_s()
    }
}
