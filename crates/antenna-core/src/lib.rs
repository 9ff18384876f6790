//! The algorithms of the 2-DOF robotic sensing antenna (Feliu-Batlle et al., Sensors 2017).
//!
//! Pure code: no I/O, no threads, no clocks. Time enters as data (the sample time, the tick
//! index). Every numerical block is a value built by `new(params) -> Result<Self, _>` and
//! advanced by `step`.
//!
//! - [`config`]: the one configuration type, whose defaults are the paper's antenna.
//! - [`paper`]: the paper's identified numbers (eq. 2, Tables 1-2), in one place.
//! - [`beam_theory`]: analytic clamped-free Euler-Bernoulli results (eq. 9 and friends).
//! - [`frames`]: the world frame X, Y, Z and the rotated sensor frame X', Y', Z'.
//! - [`filters`]: small discrete filters (biquads, Butterworth band-pass design).
//! - [`trajectory`]: smooth point-to-point references with analytic derivatives.
//! - [`control`], [`estimation`]: the controllers and the estimators of sections 3-4.
//! - [`experiments`]: the bring-up experiments (identification, free moves) as references.
//! - [`exploration`]: the tapping task of section 6.4 and the profile it maps.
//! - [`perception`]: surface normals, the approach planner, shape fitting and recognition.
//! - [`engine`]: all of them stepped together, one tick at a time.
//! - [`hardware`]: the [`hardware::Hardware`] trait between the engine's runner and what it
//!   drives (the robot's drivers, the digital twin, a replayed log), and its data types.

// Numerical code indexes several arrays by one counter; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

pub mod beam_theory;
pub mod config;
pub mod control;
pub mod engine;
pub mod estimation;
pub mod experiments;
pub mod exploration;
pub mod filters;
pub mod fractional;
pub mod frames;
pub mod hardware;
pub mod lti;
pub mod numeric;
pub mod paper;
pub mod perception;
pub mod trajectory;

pub use config::{Config, ConfigError};
