//! Perception, beyond the paper (its section 7's future work): what the antenna is touching,
//! where it stands and how it is oriented, from its contacts alone.
//!
//! - [`normal`]: the local surface normal from consecutive contacts and the contact wrench.
//! - [`planner`]: approaches that meet the surface along its normal, within the joint limits.
//! - [`shapes`], [`fit`], [`init`]: primitives (plane, sphere, cylinder of any axis, box, slotted
//!   cylinder) fitted to the taps with their uncertainty, and Schwarz's criterion among them.
//! - [`recognizer`]: the taps so far, the fits, the stopping rule and the choice of the next
//!   approach (active or uniform).
//!
//! Like the rest of the core it is stepped in bounded, allocation-free units, so the
//! exploration task runs it inside the tick loop on the robot.

pub mod fit;
pub mod init;
pub mod normal;
pub mod planner;
pub mod recognizer;
pub mod shapes;

pub use fit::{Fit, MAX_TAPS, TapGeometry};
pub use planner::{Approach, Workspace};
pub use recognizer::{MIN_TAPS, Recognition, Recognizer};
pub use shapes::{Shape, ShapeClass};

/// The most levels of a recogniser's grid.
pub const MAX_LEVELS: usize = 21;
