//! The sensing antenna's world side: the robot's drivers, the 1 kHz runner, the live state in
//! shared memory, logs, replay, and the session that assembles a run.
//!
//! - [`runtime`]: the one tick loop every run goes through, robot or twin, live or replayed:
//!   its clock is injected (monotonic on the robot, simulated for the twin), what drives the
//!   engine is a [`runtime::Source`] it takes, and what a tick produced goes to
//!   [`runtime::TickObserver`]s.
//! - [`protocol`]: what crosses the process boundary: [`protocol::state::AntennaState`] (the
//!   record of one tick), operator commands, the run's metadata.
//! - [`telemetry`]: the iceoryx2 services (state, meta, command).
//! - [`logging`]: MCAP logs.
//! - [`scene`]: the antenna as a 3D scene (the beam, the contact, the objects, the frames),
//!   which the logs and the live view encode each in their own way.
//! - [`replay`]: a log's sensor readings played back through a new engine.
//! - [`session`]: a run assembled once (hardware, clock, sources, publisher, recorder, log),
//!   for the binary, the Python bindings and replay alike.
//! - [`truth`]: the twin's true beam, tapped at each read of its sensors for the scene.
//! - [`backend`]: the hardware a configuration names (the twin, the robot, comedi), as one type.
//! - [`drivers`], [`robot`]: the serial board, the Net F/T, comedi.
//! - [`files`]: the files a user names, read without trusting them.
//!
//! The digital twin is a backend like the robot; it lives in `antenna-twin` (which knows
//! nothing of iceoryx2 or MCAP).

// Numerical code indexes several arrays by one counter; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

pub mod backend;
pub mod drivers;
pub mod files;
pub mod logging;
pub mod protocol;
pub mod replay;
pub mod robot;
pub mod runtime;
pub mod scene;
pub mod session;
pub mod telemetry;
pub mod truth;

pub use antenna_core::hardware::{
    Hardware, HardwareError, LimitSwitches, MotorCommand, SensorFrame, Wrench,
};
