//! The hardware a configuration names (`[hardware] backend`): the digital twin (with a fault
//! drill when one is asked for), the serial board with the Net F/T, or the NI cards through
//! comedi. One type, so that a run is assembled the same way whatever it drives.

use antenna_core::config::{Config, HardwareBackend};
use antenna_core::hardware::{Hardware, HardwareError, MotorCommand, SensorFrame};
use antenna_twin::{Plant, TwinError};

#[cfg(feature = "comedi")]
use crate::drivers::comedi::{ComediError, ComediHardware};
use crate::robot::{RobotError, SerialNetFtHardware};
use crate::runtime::SimulatedClock;
use crate::runtime::inject::{FaultInjector, Injection};

/// A backend that could not be opened.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BackendError {
    #[error("the twin: {0}")]
    Twin(#[from] TwinError),
    #[error("the robot: {0}")]
    Robot(#[from] RobotError),
    #[cfg(feature = "comedi")]
    #[error("{0}")]
    Comedi(#[from] ComediError),
    #[error("this antenna was built without the `comedi` feature (cargo build --features comedi)")]
    NoComedi,
    #[error("a fault drill (--inject) runs on the twin only, not on the {0} backend")]
    DrillNeedsTwin(&'static str),
}

/// The hardware of a run.
#[derive(Debug)]
pub enum Backend {
    /// The twin, behind a fault injector (which injects nothing unless a drill asks).
    Twin(FaultInjector<Plant>),
    /// The real backends are boxed: their buffers and calibration are hundreds of bytes to
    /// kilobytes, the twin's variant a few words (it holds its plant on the heap).
    SerialNetFt(Box<SerialNetFtHardware>),
    #[cfg(feature = "comedi")]
    Comedi(Box<ComediHardware>),
}

/// A drill: inject `injection` from the `at_read`-th read of the sensors on.
pub type Drill = (Injection, u64);

impl Backend {
    /// Open what `config` names. A drill needs the twin; its stall spends `clock`'s time on a
    /// simulated run (else it busy-waits).
    pub fn open(
        config: &Config,
        drill: Option<Drill>,
        clock: Option<SimulatedClock>,
    ) -> Result<Self, BackendError> {
        let backend = config.hardware.backend;
        if drill.is_some() && backend != HardwareBackend::Twin {
            return Err(BackendError::DrillNeedsTwin(name_of(backend)));
        }
        Ok(match backend {
            HardwareBackend::Twin => {
                let plant = Plant::new(config.clone())?;
                Backend::Twin(match drill {
                    Some((injection, at)) => FaultInjector::new(plant, injection, at, clock),
                    None => FaultInjector::new(plant, Injection::Stall(0), u64::MAX, None),
                })
            }
            HardwareBackend::SerialNetft => {
                Backend::SerialNetFt(Box::new(SerialNetFtHardware::open(config)?))
            }
            HardwareBackend::Comedi => Self::open_comedi(config)?,
        })
    }

    #[cfg(feature = "comedi")]
    fn open_comedi(config: &Config) -> Result<Self, BackendError> {
        Ok(Backend::Comedi(Box::new(ComediHardware::open(config)?)))
    }

    #[cfg(not(feature = "comedi"))]
    fn open_comedi(_: &Config) -> Result<Self, BackendError> {
        Err(BackendError::NoComedi)
    }

    /// The backend's name in the metadata: "twin", "serial_netft", "comedi".
    pub fn name(&self) -> &'static str {
        match self {
            Backend::Twin(_) => name_of(HardwareBackend::Twin),
            Backend::SerialNetFt(_) => name_of(HardwareBackend::SerialNetft),
            #[cfg(feature = "comedi")]
            Backend::Comedi(_) => name_of(HardwareBackend::Comedi),
        }
    }

    /// Wait up to `timeout_s` for data from every device, moving nothing: what it read, in
    /// words (for `antenna check`).
    pub fn probe(&mut self, timeout_s: f64) -> Result<String, BackendError> {
        match self {
            Backend::Twin(t) => {
                let c = t.inner.config();
                let f = t.inner.frame();
                Ok(format!(
                    "twin: {} elements, encoders {:?} rad, torque {:?} N m",
                    c.simulation.elements, f.encoder_rad, f.wrench.torque_nm
                ))
            }
            Backend::SerialNetFt(r) => Ok(r.probe(timeout_s)?),
            #[cfg(feature = "comedi")]
            Backend::Comedi(c) => Ok(format!("comedi: opened {:?}", c.devices())),
        }
    }

    /// The robot's device counters (frames, datagrams and commands by kind); None for the
    /// other backends.
    pub fn device_counts(&self) -> Option<crate::robot::DeviceCounts> {
        match self {
            Backend::SerialNetFt(r) => Some(r.device_counts()),
            _ => None,
        }
    }

    /// For the twin: whether the voltage it was last commanded is zero (every way out of a run
    /// stops the motors). None for real hardware, which cannot be asked.
    pub fn motors_at_rest(&self) -> Option<bool> {
        match self {
            Backend::Twin(t) => Some(t.inner.commanded_voltage_v() == [0.0; 2]),
            _ => None,
        }
    }
}

/// The name a backend has in the configuration.
pub fn name_of(backend: HardwareBackend) -> &'static str {
    match backend {
        HardwareBackend::Twin => "twin",
        HardwareBackend::SerialNetft => "serial_netft",
        HardwareBackend::Comedi => "comedi",
    }
}

macro_rules! dispatch {
    ($self:expr, $h:ident => $body:expr) => {
        match $self {
            Backend::Twin($h) => $body,
            Backend::SerialNetFt($h) => $body,
            #[cfg(feature = "comedi")]
            Backend::Comedi($h) => $body,
        }
    };
}

impl Hardware for Backend {
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError> {
        dispatch!(self, h => h.read_sensors())
    }
    fn write_command(&mut self, command: &MotorCommand) -> Result<(), HardwareError> {
        dispatch!(self, h => h.write_command(command))
    }
    fn stop_motors(&mut self) -> Result<(), HardwareError> {
        dispatch!(self, h => h.stop_motors())
    }
    fn tick_s(&self) -> f64 {
        dispatch!(self, h => h.tick_s())
    }
}
