//! The twin's errors: one enum per operation's failures, each variant carrying the bad value.
//! The fault path (a state that left the model's range) allocates nothing.

use antenna_core::config::ConfigError;
use antenna_core::estimation::position::EstimatorError;
use antenna_core::hardware::Divergence;

use crate::PrescribedMotion;

/// A tick's input that the twin refuses.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TickInputError {
    #[error("voltage {index} is not finite ({value})")]
    NonFiniteVoltage { index: usize, value: f64 },
    #[error(
        "prescribed motion must be finite, got angles {:?} rad, rates {:?} rad/s, accelerations {:?} rad/s^2",
        .0.theta_rad, .0.rate_rad_s, .0.accel_rad_s2
    )]
    NonFiniteMotion(PrescribedMotion),
}

/// What the twin refuses, or why it stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TwinError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Fem(#[from] FemError),
    #[error(transparent)]
    Tick(#[from] TickInputError),
    #[error("row {row} of the batch: {cause}")]
    BatchRow { row: usize, cause: TickInputError },
    #[error(
        "prescribed motion needs as many rates and accelerations as angles, got {angles} angles, {rates} rates, {accelerations} accelerations"
    )]
    UnequalLengths {
        angles: usize,
        rates: usize,
        accelerations: usize,
    },
    #[error("an arc length along the beam must be finite, got {0}")]
    NonFiniteArcLength(f64),
    #[error("an arc length must lie on the beam, in [0, {length_m}] m, got {arc_length_m} m")]
    ArcLengthOffTheBeam { arc_length_m: f64, length_m: f64 },
    #[error("the bending plane must be 0 (azimuth) or 1 (attitude), got {0}")]
    NoSuchPlane(usize),
    #[error("a deflection needs {expected} coordinates and as many rates, got {q} and {qd}")]
    DeflectionSize {
        expected: usize,
        q: usize,
        qd: usize,
    },
    #[error("a deflection must be finite")]
    NonFiniteDeflection,
    #[error("an impulse must be finite, got {0} N s")]
    NonFiniteImpulse(f64),
    #[error("a tip load must be finite, got {0} N")]
    NonFiniteForce(f64),
    #[error("unknown signal '{name}'; the twin records: {known}")]
    UnknownSignal { name: String, known: String },
    #[error("the gravity calibration: {0}")]
    Calibration(#[from] EstimatorError),
    /// The state left the range the model holds in (or stopped being finite); the twin
    /// refuses to go on until it is reset.
    #[error("the twin stopped at tick {tick}: {cause}; reset it to go on")]
    Diverged { tick: u64, cause: Divergence },
}

/// A matrix of the finite-element model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FemMatrix {
    Stiffness,
    Mass,
    /// The Newmark iteration matrix M + gamma h C + beta h^2 K.
    Newmark,
}

/// The beam could not be discretised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FemError {
    #[error("finite-element beam: at least one element is needed")]
    NoElements,
    #[error("finite-element beam: the {matrix:?} matrix is not positive definite (pivot {pivot})")]
    NotPositiveDefinite { matrix: FemMatrix, pivot: usize },
    #[error("finite-element beam: modal analysis: the Ritz mass matrix is not positive definite")]
    RitzMassNotPositiveDefinite,
    #[error("finite-element beam: modal analysis: singular Ritz basis")]
    SingularRitzBasis,
    #[error("finite-element beam: the modal damping's capacitance matrix is singular")]
    SingularModalDamping,
}
