//! Estimators that turn the antenna's motor angles and force/torque readings into knowledge of
//! the beam (section 4 of the paper).
//!
//! - [`position`]: where every point of the beam is (eqs. 11-14, 19; eq. 20 for comparison).

pub mod position;
