//! Estimators that turn the antenna's motor angles and force/torque readings into knowledge of
//! the beam (section 4 of the paper).
//!
//! - [`position`]: where every point of the beam is (eqs. 11-14, 19; eq. 20 for comparison).
//! - [`contact`]: the instant of contact (eqs. 15-17, section 6.3) and its point (eq. 18).
//! - [`observer`]: a Kalman filter on the modes of both planes (the paper's future work): every
//!   point of the beam and its velocity, during fast moves and in contact.
//! - [`wrench_contact`]: the contact point from the mean wrench, robust to friction.

pub mod contact;
pub mod observer;
pub mod position;
pub mod wrench_contact;
