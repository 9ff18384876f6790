//! Safety, checked every tick, and each fault's reaction.
//!
//! | Fault | Seen in | Reaction |
//! |---|---|---|
//! | limit switch closed | the sensor frame | cut the motors |
//! | actuator saturated too long, or any controller fault | the controller's output | cut |
//! | deflection beyond `exploration.max_deflection` of the length | the engine's bound | retract |
//! | force/torque at the end of its range | the frame's flag, or a channel beyond the configured range | retract |
//! | sensor data not finite | the frame | cut |
//! | sensor data stale, or a device error | the backend's read | cut |
//! | overruns beyond `runtime.max_overruns` | the runner | cut |
//! | a panic on the tick path | the runner | cut |
//!
//! *Cut*: zero volts at once and the run ends. *Retract*: the exploration task stops (it
//! releases a contact on the motor loops, backs away and ends; the run ends with it); an engine
//! without a task cuts instead. Either way the motors get zero volts on the way out.

use antenna_core::config::Config;
use antenna_core::engine::EngineOutput;
use antenna_core::hardware::HardwareError;

use antenna_core::hardware::SensorFrame;

/// What went wrong.
#[derive(Debug, Clone, PartialEq)]
pub enum SafetyFault {
    LimitSwitch([bool; 4]),
    Controller(i64),
    Deflection { bound_m: f64 },
    WrenchRange,
    NonFiniteSensor,
    Hardware(HardwareError),
    Overruns(u64),
    Panic(String),
}

/// What the runtime does about it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reaction {
    Cut,
    Retract,
}

impl SafetyFault {
    pub fn reaction(&self) -> Reaction {
        match self {
            SafetyFault::Deflection { .. } | SafetyFault::WrenchRange => Reaction::Retract,
            _ => Reaction::Cut,
        }
    }
    /// A stable code for the published state (0 is "no fault").
    pub fn code(&self) -> u32 {
        match self {
            SafetyFault::LimitSwitch(_) => 1,
            SafetyFault::Controller(_) => 2,
            SafetyFault::Deflection { .. } => 3,
            SafetyFault::WrenchRange => 4,
            SafetyFault::NonFiniteSensor => 5,
            SafetyFault::Hardware(_) => 6,
            SafetyFault::Overruns(_) => 7,
            SafetyFault::Panic(_) => 8,
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            SafetyFault::LimitSwitch(_) => "limit_switch",
            SafetyFault::Controller(_) => "controller",
            SafetyFault::Deflection { .. } => "deflection",
            SafetyFault::WrenchRange => "wrench_range",
            SafetyFault::NonFiniteSensor => "non_finite_sensor",
            SafetyFault::Hardware(_) => "hardware",
            SafetyFault::Overruns(_) => "overruns",
            SafetyFault::Panic(_) => "panic",
        }
    }
}

impl std::fmt::Display for SafetyFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SafetyFault::LimitSwitch(l) => write!(f, "limit switch closed {l:?}"),
            SafetyFault::Controller(c) => write!(f, "controller fault (code {c})"),
            SafetyFault::Deflection { bound_m } => {
                write!(
                    f,
                    "beam deflection {:.1} mm beyond its limit",
                    1e3 * bound_m
                )
            }
            SafetyFault::WrenchRange => write!(f, "force/torque sensor at the end of its range"),
            SafetyFault::NonFiniteSensor => write!(f, "a sensor reading is not finite"),
            SafetyFault::Hardware(e) => write!(f, "hardware: {e}"),
            SafetyFault::Overruns(n) => write!(f, "{n} periods overrun"),
            SafetyFault::Panic(m) => write!(f, "panic on the tick path: {m}"),
        }
    }
}

/// The limits the monitor checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyMonitor {
    max_deflection_m: f64,
    force_range_n: [f64; 3],
    torque_range_nm: [f64; 3],
}

impl SafetyMonitor {
    pub fn new(config: &Config) -> Self {
        let ft = &config.sensors.force_torque;
        Self {
            max_deflection_m: config.exploration.max_deflection * config.beam.length_m,
            force_range_n: ft.force_range_n,
            torque_range_nm: ft.torque_range_nm,
        }
    }

    /// The frame's faults, before the engine steps on it.
    pub fn check_frame(&self, frame: &SensorFrame) -> Option<SafetyFault> {
        if !(frame.encoder_rad.iter().all(|x| x.is_finite()) && frame.wrench.is_finite()) {
            return Some(SafetyFault::NonFiniteSensor);
        }
        if frame.limit_switches.any() {
            return Some(SafetyFault::LimitSwitch(frame.limit_switches.as_array()));
        }
        let w = &frame.wrench;
        let beyond = (0..3).any(|i| {
            w.force_n[i].abs() >= self.force_range_n[i]
                || w.torque_nm[i].abs() >= self.torque_range_nm[i]
        });
        if frame.wrench_saturated || beyond {
            return Some(SafetyFault::WrenchRange);
        }
        None
    }

    /// The engine's faults, after it stepped.
    pub fn check_engine(&self, out: &EngineOutput) -> Option<SafetyFault> {
        if let Some(f) = out.control.fault {
            return Some(SafetyFault::Controller(f.code()));
        }
        if out.deflection_bound_m > self.max_deflection_m {
            return Some(SafetyFault::Deflection {
                bound_m: out.deflection_bound_m,
            });
        }
        None
    }
}
