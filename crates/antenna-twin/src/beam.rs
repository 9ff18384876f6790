//! What the twin needs from a beam model, in one plane of bending.
//!
//! Both planes (azimuthal deflection along Y', attitude deflection along Z') use the same
//! model: the beam is uniform and the planes are decoupled in its linear dynamics, as in
//! section 3.1.2 of the paper. The model's coordinates `q` are the deflection relative to the
//! rigid line rotated by the motors, so that the absolute transverse displacement of the point
//! at arc length x is `x theta + w(x)`; its equation of motion is
//!
//! `M q'' + C q' + K q = f - m_r alpha`,
//!
//! with `alpha` the base's angular acceleration in that plane and `m_r` the coupling of the
//! rigid rotation into the beam's coordinates (the consistent-mass image of the field `x`).

pub(crate) use antenna_core::numeric::{axpy, dot};

use std::fmt::Debug;
use std::ops::{Deref, DerefMut};

/// Storage for a model's vectors: `Vec<f64>` for a mesh of any size, or [`Fixed`] when the
/// size is a constant, so that the step's loops over it unroll and lose their bounds checks.
pub trait Storage:
    Deref<Target = [f64]>
    + DerefMut
    + Clone
    + Debug
    + Default
    + Send
    + serde::Serialize
    + serde::de::DeserializeOwned
{
}

impl Storage for Vec<f64> {}

/// A vector of a size known at compile time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fixed<const N: usize>(pub [f64; N]);

impl<const N: usize> Default for Fixed<N> {
    fn default() -> Self {
        Self([0.0; N])
    }
}

impl<const N: usize> Deref for Fixed<N> {
    type Target = [f64];
    #[inline(always)]
    fn deref(&self) -> &[f64] {
        &self.0
    }
}

impl<const N: usize> DerefMut for Fixed<N> {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.0
    }
}

impl<const N: usize> Storage for Fixed<N> {}

// serde implements arrays up to 32 only, not `[f64; N]`: a fixed vector is a sequence of N.
impl<const N: usize> serde::Serialize for Fixed<N> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(self.0.iter())
    }
}

impl<'de, const N: usize> serde::Deserialize<'de> for Fixed<N> {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let values = Vec::<f64>::deserialize(deserializer)?;
        let len = values.len();
        values
            .try_into()
            .map(Self)
            .map_err(|_| serde::de::Error::invalid_length(len, &"the model's coordinate count"))
    }
}

/// Which coordinates carry the deflection at one arc length, and with which weights.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Interpolation {
    pub dofs: [usize; 4],
    pub value: [f64; 4],
    pub slope: [f64; 4],
    pub count: usize,
}

impl Interpolation {
    #[inline]
    pub fn deflection(&self, q: &[f64]) -> f64 {
        (0..self.count)
            .map(|i| self.value[i] * q[self.dofs[i]])
            .sum()
    }
    #[inline]
    pub fn slope_of(&self, q: &[f64]) -> f64 {
        (0..self.count)
            .map(|i| self.slope[i] * q[self.dofs[i]])
            .sum()
    }
}

/// Step sizes for which a model keeps its Newmark iteration matrix factorised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StepSlot {
    /// One whole tick.
    Tick = 0,
    /// One contact substep.
    Substep = 1,
}

/// A discretised beam in one bending plane.
pub trait BeamModel: Send + 'static + serde::Serialize + serde::de::DeserializeOwned {
    /// A vector of one plane's coordinates.
    type Coordinates: Storage;
    /// The unknowns of a step, both planes' motor and coordinates: 2 dofs + 2.
    type Unknowns: Storage;
    /// Zero vectors of each kind.
    fn coordinates(&self) -> Self::Coordinates;
    fn unknowns(&self) -> Self::Unknowns;
    /// Number of coordinates per plane.
    fn dofs(&self) -> usize;
    fn length(&self) -> f64;
    /// Mass of the model, t^T M t (kg).
    fn mass(&self) -> f64;
    /// First moment about the base, int rho x dx as the model sees it (kg m).
    fn first_moment(&self) -> f64;
    /// Rigid inertia about the base as the model sees it (kg m^2).
    fn rigid_inertia(&self) -> f64;
    /// Coupling of the rigid rotation into the coordinates, m_r.
    fn rigid_coupling(&self) -> &[f64];
    /// Coupling of a rigid translation into the coordinates, m_t (for the base force).
    fn translation_coupling(&self) -> &[f64];
    /// Generalised load of a uniform transverse load of 1 N/m.
    fn unit_load(&self) -> &[f64];
    /// out = K u + C v.
    fn internal_force(&self, u: &[f64], v: &[f64], out: &mut [f64]);
    /// The internal forces of both planes (a model may share work between them).
    fn internal_force_pair(&self, u: [&[f64]; 2], v: [&[f64]; 2], out: [&mut [f64]; 2]) {
        let [o0, o1] = out;
        self.internal_force(u[0], v[0], o0);
        self.internal_force(u[1], v[1], o1);
    }
    fn mul_mass(&self, x: &[f64], out: &mut [f64]);
    fn mul_stiffness(&self, x: &[f64], out: &mut [f64]);
    /// Prepare the Newmark iteration matrix M + gamma h C + beta h^2 K for a slot.
    fn prepare_step(
        &mut self,
        slot: StepSlot,
        h: f64,
        beta: f64,
        gamma: f64,
    ) -> Result<(), crate::FemError>;
    /// Solve with the matrix prepared for `slot`, in place. Allocation free.
    fn solve(&self, slot: StepSlot, rhs: &mut [f64]);
    /// Solve for two right-hand sides at once (the two bending planes).
    fn solve_pair(&self, slot: StepSlot, a: &mut [f64], b: &mut [f64]) {
        self.solve(slot, a);
        self.solve(slot, b);
    }
    /// Foreshortening of the tip, 0.5 int (v'^2 + w'^2) ds, for the two planes' coordinates.
    fn foreshortening(&self, qy: &[f64], qz: &[f64]) -> f64;
    /// Solve K q = f in place (static deflection).
    fn solve_static(&self, rhs: &mut [f64]);
    /// Solve M a = f in place.
    fn solve_mass(&self, rhs: &mut [f64]);
    /// Interpolation of the deflection at arc length s in [0, l].
    fn interpolate(&self, s: f64) -> Interpolation;
    /// Arc lengths that split the beam into segments for contact search (starts at 0, ends at l).
    fn segment_bounds(&self) -> &[f64];
    /// Deflection and slope at segment bound i (a node, for finite elements).
    fn at_bound(&self, i: usize, q: &[f64]) -> (f64, f64) {
        let it = self.interpolate(self.segment_bounds()[i]);
        (it.deflection(q), it.slope_of(q))
    }
    /// Natural frequencies of the first modes of the clamped beam (rad/s), as many as known.
    fn natural_frequencies(&self) -> &[f64];
}
