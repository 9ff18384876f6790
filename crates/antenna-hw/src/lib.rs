//! The sensing antenna's hardware layer: the [`Hardware`] trait and its backends.
//!
//! The first backend is the digital twin ([`twin`]): a finite-element (or modal) beam driven
//! by two DC motors, with encoders, a 6-axis force/torque sensor, limit switches and rigid
//! objects to touch. The engine cannot tell it from the robot.

// Numerical code indexes several arrays by one counter; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

pub mod drivers;
pub mod hardware;
pub mod logging;
pub mod replay;
pub mod robot;
pub mod runtime;
pub mod telemetry;
pub mod twin;

pub use hardware::{Hardware, HardwareError, LimitSwitches, MotorCommand, SensorFrame, Wrench};
pub use twin::{Batch, GroundTruth, Plant, PrescribedMotion, Recording, Twin, TwinError};
