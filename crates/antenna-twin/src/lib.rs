//! The digital twin: a flexible beam on two DC motors, its sensors, and rigid objects.
//!
//! # Model
//! - Beam: each bending plane (azimuthal deflection v along Y', attitude deflection w along Z')
//!   is a [`BeamModel`] in the frame carried by the motors: finite elements by default, or the
//!   three-mode [`ModalBeam`]. The base's rigid motion drives it through the effective angular
//!   accelerations `alpha1 = theta1'' cos(theta2) - 2 theta1' theta2' sin(theta2)` and
//!   `alpha2 = theta2'' + theta1'^2 sin(theta2) cos(theta2)` (the exact transverse rigid-body
//!   accelerations of the beam's line; Coriolis forces on the deflection and centrifugal
//!   stiffening are second order and neglected, as in the paper). Gravity loads the attitude
//!   plane with rho g cos(theta2) and the sensor's axial channel with m g sin(theta2).
//! - Motors (eq. 1, Table 2), seen from the beam side of the gear: inertia n^2 J, viscous
//!   friction n^2 v, torque n K vartheta with vartheta saturated, Coulomb friction n K
//!   vartheta_nlc with sticking at zero speed, and the beam's coupling torque as load. Motor
//!   and beam are integrated together (implicitly), so the coupling is exact.
//! - Integration: Newmark average acceleration (trapezoidal: unconditionally stable, no
//!   numerical damping, exact energy balance for the undamped linear beam), one step per tick,
//!   or `contact_substeps` per tick around contact events (arrival, departure, bounces); a
//!   lasting quasi-static contact takes whole ticks (`adaptive_contact_steps`).
//! - Contact: penalty (stiffness, damping) between the beam's surface and each object's
//!   signed distance, found at the minima of the gap along every segment of the beam (not
//!   only at nodes), and treated implicitly: each contact point adds a rank-one term to the
//!   step matrix, solved with the Woodbury identity on top of the banded factorisation.
//!   Optional regularised Coulomb friction acts as an implicit damper along the transverse
//!   slip direction, bounded by mu times the normal force.
//! - Sensor wrench: the base reaction from the balance of momentum of the whole beam
//!   (d/dt of the momentum and angular momentum minus the applied loads), so it holds for any
//!   damping model and any load.
//!
//! The twin is a [`Hardware`] backend like the robot's drivers, and nothing more: what drives
//! it is the runner of `antenna-hw`, which it does not know (this crate depends on the core,
//! nalgebra and rand, not on iceoryx2 or mcap). Its truth comes out beside an engine's run
//! through [`TruthRecorder`], a wrapper of the backend.
//!
//! # Where things are
//! - `beam.rs`: what a beam model provides; `fem.rs` finite elements, `modal.rs` the three-mode
//!   model, `shape.rs` their shape functions, `banded.rs` the block-tridiagonal algebra.
//! - `step.rs`: a tick: substeps, contact-lasting whole ticks, the validity stop; `substep.rs`
//!   one Newmark substep of beam and motors (predictors, friction modes, the contact solve);
//!   `modal_step.rs` the modal beam's contact-free tick in closed form.
//! - `contact.rs`: finding contact points and the contact update's small algebra;
//!   `objects.rs` the objects' signed distances.
//! - `truth.rs`: closing a tick (sensor wrench, sensor frame, ground truth); `sensors.rs` the
//!   sensors' resolution, range, noise and bias.
//! - `recording.rs`: a run's signals, ready for numpy (an open-loop batch's, or the truth
//!   beside an engine's run); `truth_recorder.rs` the wrapper that records it tick by tick.
//! - `error.rs`: the twin's typed errors; `calibration.rs`: mu of eq. (13) fitted on the twin.

// Numerical code indexes several arrays by one counter; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

mod banded;
mod beam;
pub mod calibration;

mod contact;
mod error;

mod fem;
mod modal;
mod modal_step;
mod objects;
mod recording;
mod sensors;
mod shape;
mod step;
mod substep;
mod truth;
mod truth_recorder;

pub use banded::{BlockFactor, BlockTridiagonal, NotPositiveDefinite};
pub use beam::{BeamModel, Fixed, Interpolation, StepSlot, Storage};
use beam::{axpy, dot};
pub use error::{FemError, FemMatrix, TickInputError, TwinError};
pub use fem::FiniteElementBeam;
pub use modal::ModalBeam;
pub use objects::{Object, SurfaceDistance};
pub use recording::{Recording, SENSOR_SIGNALS, SIGNALS_BOOL, SIGNALS_F64, SIGNALS_I64, Signals};
pub use sensors::SensorModel;
pub use truth_recorder::{TRUTH_WINDOW_TICKS, TrueContact, TruthRecorder, TruthRun};

use antenna_core::config::{Config, ObjectConfig, PlantKind};
use antenna_core::frames;
use nalgebra::Vector3;

use antenna_core::hardware::{
    Divergence, Hardware, HardwareError, LimitSwitches, MotorCommand, SensorFrame, Wrench,
};

const NEWMARK_BETA: f64 = 0.25;
const NEWMARK_GAMMA: f64 = 0.5;
/// Contact points (each with an optional friction column) handled at once.
pub const MAX_CONTACT_POINTS: usize = 8;
const MAX_COLUMNS: usize = 2 * MAX_CONTACT_POINTS;
/// Gap below which a local minimum of the gap becomes a contact candidate (m).
const CANDIDATE_MARGIN_M: f64 = 2e-3;
/// Segments grouped under one bounding sphere in the broad phase.
const GROUP: usize = 8;

/// Tip deflection, as a fraction of the length, beyond which the linear beam model is
/// meaningless and the twin stops (the paper keeps deflections under 10 %).
pub const MAX_DEFLECTION_FRACTION: f64 = 0.5;

/// The state of a motor's friction.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
enum MotorMode {
    /// The angle is imposed (prescribed motion, or a stuck motor held by friction).
    Prescribed(f64),
    /// Free, with a constant friction torque over the step.
    Free(f64),
}

/// Motor angles, rates and accelerations imposed at the end of a tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PrescribedMotion {
    pub theta_rad: [f64; 2],
    pub rate_rad_s: [f64; 2],
    pub accel_rad_s2: [f64; 2],
}

/// What drives a tick: motor voltages, or the motor motion at the tick's end (its start is
/// the twin's state).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
enum Drive {
    Voltage([f64; 2]),
    Prescribed(PrescribedMotion),
}

/// Beam-side parameters of one motor.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
struct MotorModel {
    inertia: f64,
    viscous: f64,
    torque_per_volt: f64,
    coulomb_torque: f64,
    saturation_v: f64,
    limits: [f64; 2],
}

/// The ground truth of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ContactTruth {
    pub active: bool,
    /// Index of the object touched (of the largest force), -1 when none.
    pub object: i64,
    /// Number of contact points.
    pub points: usize,
    /// Candidate points beyond the MAX_CONTACT_POINTS the twin handles at once, left out of
    /// the contact (zero unless the beam lies along a surface).
    pub points_dropped: usize,
    /// Arc length of the contact point with the largest normal force (m).
    pub arc_length_m: f64,
    /// That point in the world frame (m).
    pub point_m: [f64; 3],
    /// Total force of the objects on the beam, world frame (N).
    pub force_n: [f64; 3],
    /// Tick and time at which the current contact began (the first substep with force). With
    /// `active` false: a contact that began and ended within this tick (a bounce shorter than
    /// a tick), whose object, arc length and point are then the ones above.
    pub onset_tick: Option<u64>,
    pub onset_time_s: Option<f64>,
}

/// What the twin knows that no sensor sees.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct GroundTruth {
    pub tick: u64,
    pub time_s: f64,
    pub theta_rad: [f64; 2],
    pub theta_rate_rad_s: [f64; 2],
    pub theta_accel_rad_s2: [f64; 2],
    /// Coupling torques of eq. (2): the torque the base applies to the beam about each motor's
    /// axis in the rotated frame (Gamma_1 about Z', Gamma_2 about the attitude axis -Y').
    pub coupling_torque_nm: [f64; 2],
    /// The noise-free wrench of the beam on the sensor (X', Y', Z').
    pub wrench: Wrench,
    pub tip_position_m: [f64; 3],
    /// Spherical angles of the tip (phi1, phi2).
    pub tip_angles_rad: [f64; 2],
    /// Tip deflection along Y' and Z' (m).
    pub tip_deflection_m: [f64; 2],
    /// Voltages applied after saturation (V); zero under prescribed motion.
    pub voltage_v: [f64; 2],
    pub voltage_saturated: [bool; 2],
    pub motor_stuck: [bool; 2],
    /// Substeps used in the last tick.
    pub substeps: usize,
    pub contact: ContactTruth,
}

#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
struct PlaneState<V> {
    q: V,
    qd: V,
    qdd: V,
}

impl<V: Storage> PlaneState<V> {
    fn zeros(zero: &V) -> Self {
        Self {
            q: zero.clone(),
            qd: zero.clone(),
            qdd: zero.clone(),
        }
    }
}

/// One column of the contact update: a direction in the transverse plane at an arc length.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
struct Column {
    interp: Option<Interpolation>,
    arc: f64,
    /// Direction components along Y' and Z'.
    dy: f64,
    dz: f64,
    /// Implicit stiffness-and-damping weight d (N/m per unit of b^T a scaled).
    weight: f64,
    /// Force for a = 0 (predictor), N.
    force0: f64,
    /// Whether the force must stay compressive (normal) or is free (friction).
    unilateral: bool,
    /// Friction columns: the slip speed at the predictor (m/s).
    slip: f64,
    /// Point index this column belongs to.
    point: usize,
}

#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
struct ContactPoint {
    object: usize,
    arc: f64,
    gap: f64,
    /// Normal in the rotated frame.
    normal: Vector3<f64>,
    /// Position in the rotated frame.
    position: Vector3<f64>,
    tangent: Vector3<f64>,
    force: f64,
    friction_force: f64,
    /// Friction along the rod (N, along the beam's line at the point), the elastic stretch of
    /// the stuck contact that carries it (m), and that line's direction in the rotated frame
    /// (unit): see `contact::friction_along_rod`.
    axial_force: f64,
    axial_stretch: f64,
    axial_direction: Vector3<f64>,
}

/// When and where a contact began: the first substep with force, and its point of largest
/// force (object, arc length, position in the rotated frame).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
struct Onset {
    tick: u64,
    time_s: f64,
    object: usize,
    arc: f64,
    position: Vector3<f64>,
}

/// A copy of the state, to take a tick back (allocated once).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
struct Backup<V> {
    theta: [[f64; 2]; 3],
    stuck: [bool; 2],
    planes: [PlaneState<V>; 2],
    points: [ContactPoint; MAX_CONTACT_POINTS],
    active_points: usize,
    contact_onset: Option<Onset>,
}

impl<V: Storage> Backup<V> {
    fn new(zero: &V) -> Self {
        Self {
            theta: [[0.0; 2]; 3],
            stuck: [true; 2],
            planes: [PlaneState::zeros(zero), PlaneState::zeros(zero)],
            points: [ContactPoint::default(); MAX_CONTACT_POINTS],
            active_points: 0,
            contact_onset: None,
        }
    }

    fn save<B: BeamModel<Coordinates = V>>(&mut self, twin: &Twin<B>) {
        self.theta = [twin.theta, twin.theta_d, twin.theta_dd];
        self.stuck = twin.stuck;
        for (dst, src) in self.planes.iter_mut().zip(&twin.planes) {
            dst.q.copy_from_slice(&src.q);
            dst.qd.copy_from_slice(&src.qd);
            dst.qdd.copy_from_slice(&src.qdd);
        }
        self.points = twin.scratch.points;
        self.active_points = twin.active_points;
        self.contact_onset = twin.contact_onset;
    }
}

/// The vectors of one substep's solve: right-hand side, the arrow solve's solution, the
/// accelerations, and the contact columns.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct StepBuffers<B: BeamModel> {
    rhs: B::Unknowns,
    sol: B::Unknowns,
    acc: B::Unknowns,
    columns: Vec<Column>,
}

/// Preallocated work space: a step allocates nothing.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
struct Scratch<B: BeamModel> {
    /// Out (None) only while a substep runs.
    step: Option<Box<StepBuffers<B>>>,
    internal: [B::Coordinates; 2],
    pred_u: [B::Coordinates; 2],
    pred_v: [B::Coordinates; 2],
    cols: Vec<B::Unknowns>,
    unit: B::Coordinates,
    /// Per contact column: in the active set, and its force (N).
    active: [bool; MAX_COLUMNS],
    forces: [f64; MAX_COLUMNS],
    points: [ContactPoint; MAX_CONTACT_POINTS],
    bounds_pos: Vec<Vector3<f64>>,
    bounds_shortening: Vec<f64>,
    /// Tangent of the beam's line at the segment bounds (world frame, not normalised).
    bounds_tangent: Vec<Vector3<f64>>,
    /// Contact candidates beyond MAX_CONTACT_POINTS in the last search (ignored, and reported).
    points_dropped: usize,
}

/// The twin over a beam model `B`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct Twin<B: BeamModel> {
    #[serde(with = "antenna_core::config::as_toml")]
    config: Config,
    beam: B,
    objects: Vec<Object>,
    motors: [MotorModel; 2],
    sensors: SensorModel,
    theta: [f64; 2],
    theta_d: [f64; 2],
    theta_dd: [f64; 2],
    stuck: [bool; 2],
    planes: [PlaneState<B::Coordinates>; 2],
    /// sin and cos of the attitude angle they were computed for (a tick needs them three times).
    attitude_trig: (f64, f64, f64),
    /// Interpolation at the tip (constant).
    tip: Interpolation,
    /// z = S^-1 m_r per step slot, and m_r . z.
    coupling_solved: [B::Coordinates; 2],
    coupling_gain: [f64; 2],
    tick: u64,
    truth: GroundTruth,
    frame: SensorFrame,
    /// Contact points active at the end of the last substep.
    active_points: usize,
    /// When and where the current contact began (or, at a tick's end with no contact, one
    /// that began and ended within the tick: a bounce shorter than a tick).
    contact_onset: Option<Onset>,
    /// Why the twin stopped, and at which tick, if it did.
    fault: Option<(u64, Divergence)>,
    /// The motor voltages last commanded through `Hardware` (zero after `stop_motors`).
    commanded_v: [f64; 2],
    backup: Backup<B::Coordinates>,
    scratch: Scratch<B>,
}

/// The twin with either beam model, chosen by `simulation.plant`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub enum Plant {
    FiniteElement(Box<Twin<FiniteElementBeam>>),
    Modal(Box<Twin<ModalBeam>>),
}

macro_rules! dispatch {
    ($self:expr, $t:ident => $body:expr) => {
        match $self {
            Plant::FiniteElement($t) => $body,
            Plant::Modal($t) => $body,
        }
    };
}

impl Plant {
    pub fn new(config: Config) -> Result<Self, TwinError> {
        config.validate()?;
        Ok(match config.simulation.plant {
            PlantKind::FiniteElement => {
                let beam = FiniteElementBeam::new(&config.beam, config.simulation.elements)?;
                Plant::FiniteElement(Box::new(Twin::with_beam(config, beam)?))
            }
            PlantKind::Modal => {
                let beam = ModalBeam::new(&config.beam);
                Plant::Modal(Box::new(Twin::with_beam(config, beam)?))
            }
        })
    }
    pub fn config(&self) -> &Config {
        dispatch!(self, t => t.config())
    }
    pub fn step_voltage(&mut self, voltage: [f64; 2]) -> Result<(), TwinError> {
        dispatch!(self, t => t.step_voltage(voltage))
    }
    pub fn step_prescribed(&mut self, motion: PrescribedMotion) -> Result<(), TwinError> {
        dispatch!(self, t => t.step_prescribed(motion))
    }
    pub fn truth(&self) -> GroundTruth {
        dispatch!(self, t => t.truth())
    }
    pub fn contact_truth(&self) -> &ContactTruth {
        dispatch!(self, t => t.contact_truth())
    }
    pub fn frame(&self) -> &SensorFrame {
        dispatch!(self, t => t.frame())
    }
    pub fn reset(&mut self) {
        dispatch!(self, t => t.reset())
    }
    pub fn add_object(&mut self, object: ObjectConfig) -> Result<(), TwinError> {
        dispatch!(self, t => t.add_object(object))
    }
    pub fn clear_objects(&mut self) {
        dispatch!(self, t => t.clear_objects())
    }
    /// World position of the point at `arc_length_m` along the beam (clamped to [0, l]).
    /// The motor voltages last commanded through `Hardware` (zero after `stop_motors`).
    pub fn commanded_voltage_v(&self) -> [f64; 2] {
        dispatch!(self, t => t.commanded_v)
    }
    pub fn point_position(&self, arc_length_m: f64) -> Result<[f64; 3], TwinError> {
        if !arc_length_m.is_finite() {
            return Err(TwinError::NonFiniteArcLength(arc_length_m));
        }
        Ok(dispatch!(self, t => t.point_position(arc_length_m)))
    }
    /// [`Plant::point_position`] of each of `arc_lengths_m` into `out` (zipped: the shorter
    /// sets the count), in one pass along the beam when they ascend.
    pub fn point_positions(
        &self,
        arc_lengths_m: &[f64],
        out: &mut [[f64; 3]],
    ) -> Result<(), TwinError> {
        if let Some(&bad) = arc_lengths_m.iter().find(|s| !s.is_finite()) {
            return Err(TwinError::NonFiniteArcLength(bad));
        }
        let n = arc_lengths_m.len().min(out.len());
        dispatch!(self, t => t.point_positions(&arc_lengths_m[..n], &mut out[..n]));
        Ok(())
    }
    pub fn natural_frequencies(&self) -> Vec<f64> {
        dispatch!(self, t => t.beam().natural_frequencies().to_vec())
    }
    pub fn dofs_per_plane(&self) -> usize {
        dispatch!(self, t => t.beam().dofs())
    }
    pub fn set_deflection(&mut self, plane: usize, q: &[f64], qd: &[f64]) -> Result<(), TwinError> {
        dispatch!(self, t => t.set_deflection(plane, q, qd))
    }
    pub fn deflection_energy(&self) -> f64 {
        dispatch!(self, t => t.deflection_energy())
    }
    pub fn apply_impulse(
        &mut self,
        plane: usize,
        arc_length_m: f64,
        impulse_n_s: f64,
    ) -> Result<(), TwinError> {
        dispatch!(self, t => t.apply_impulse(plane, arc_length_m, impulse_n_s))
    }
    pub fn tip_load_deflection(&self, plane: usize, force_n: f64) -> Result<Vec<f64>, TwinError> {
        dispatch!(self, t => t.tip_load_deflection(plane, force_n))
    }
}

/// A batch of ticks to run: voltages, or imposed motor motion.
#[derive(Debug, Clone, Copy)]
pub enum Batch<'a> {
    /// Voltages per tick, [v1, v2].
    Voltages(&'a [[f64; 2]]),
    /// Imposed motion per tick: angles, rates and accelerations, as rows (numpy's (ticks, 2)
    /// arrays without a copy).
    Prescribed {
        theta: &'a [[f64; 2]],
        rate: &'a [[f64; 2]],
        accel: &'a [[f64; 2]],
    },
}

impl Plant {
    /// Run a batch of ticks and record the `signals` kept (sensors and ground truth) and the
    /// world positions of the beam points at `point_arc_lengths_m`. Stops at the first bad
    /// input or fault with an error naming the tick; the recording of the ticks run until then
    /// comes back with it.
    pub fn run(
        &mut self,
        batch: Batch<'_>,
        point_arc_lengths_m: &[f64],
        signals: Signals,
    ) -> (Recording, Result<(), TwinError>) {
        let ticks = match batch {
            Batch::Voltages(v) => v.len(),
            Batch::Prescribed { theta, rate, accel } => {
                if rate.len() != theta.len() || accel.len() != theta.len() {
                    let err = TwinError::UnequalLengths {
                        angles: theta.len(),
                        rates: rate.len(),
                        accelerations: accel.len(),
                    };
                    return (Recording::with_capacity(0, &[], signals), Err(err));
                }
                theta.len()
            }
        };
        if let Some(&bad) = point_arc_lengths_m.iter().find(|s| !s.is_finite()) {
            let err = TwinError::NonFiniteArcLength(bad);
            return (Recording::with_capacity(0, &[], signals), Err(err));
        }
        let mut rec = Recording::with_capacity(ticks, point_arc_lengths_m, signals);
        let result = dispatch!(self, t => t.run_batch(batch, ticks, &mut rec));
        (rec, result)
    }

    /// Append the current tick to a recording (its points are those it was made for).
    pub(crate) fn record(&self, rec: &mut Recording) {
        dispatch!(self, t => t.record(rec))
    }
}

impl<B: BeamModel> Twin<B> {
    /// The loop of [`Plant::run`], one per beam model: the plant is dispatched once a batch,
    /// not twice a tick.
    fn run_batch(
        &mut self,
        batch: Batch<'_>,
        ticks: usize,
        rec: &mut Recording,
    ) -> Result<(), TwinError> {
        for k in 0..ticks {
            let result = match batch {
                Batch::Voltages(v) => self.step_voltage(v[k]),
                Batch::Prescribed { theta, rate, accel } => {
                    self.step_prescribed(PrescribedMotion {
                        theta_rad: theta[k],
                        rate_rad_s: rate[k],
                        accel_rad_s2: accel[k],
                    })
                }
            };
            if let Err(e) = result {
                return Err(match e {
                    TwinError::Tick(cause) => TwinError::BatchRow { row: k, cause },
                    other => other,
                });
            }
            self.record(rec);
        }
        Ok(())
    }

    /// Append the current tick to a recording.
    fn record(&self, rec: &mut Recording) {
        let world_truth;
        let truth = if rec.needs_world_tip {
            world_truth = self.truth();
            &world_truth
        } else {
            self.tick_truth()
        };
        rec.push(&self.frame, truth, |s| self.point_position(s));
    }
}

impl Hardware for Plant {
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError> {
        dispatch!(self, t => t.read_sensors())
    }
    fn write_command(&mut self, command: &MotorCommand) -> Result<(), HardwareError> {
        dispatch!(self, t => t.write_command(command))
    }
    fn stop_motors(&mut self) -> Result<(), HardwareError> {
        dispatch!(self, t => t.stop_motors())
    }
    fn tick_s(&self) -> f64 {
        dispatch!(self, t => Hardware::tick_s(t.as_ref()))
    }
}

impl<B: BeamModel> Twin<B> {
    /// Build a twin over an already discretised beam (the config is validated).
    pub fn with_beam(config: Config, mut beam: B) -> Result<Self, TwinError> {
        config.validate()?;
        let tick = config.simulation.tick_s;
        let substep_h = tick / config.simulation.contact_substeps as f64;
        for (slot, h) in [(StepSlot::Tick, tick), (StepSlot::Substep, substep_h)] {
            beam.prepare_step(slot, h, NEWMARK_BETA, NEWMARK_GAMMA)?;
        }
        let coupling_solved = [StepSlot::Tick, StepSlot::Substep].map(|slot| {
            let mut z = beam.coordinates();
            z.copy_from_slice(beam.rigid_coupling());
            beam.solve(slot, &mut z);
            z
        });
        let coupling_gain = [0, 1].map(|s| dot(beam.rigid_coupling(), &coupling_solved[s]));
        let motors = [0, 1].map(|i| {
            let m = config.motors.get(i);
            let n2 = m.gear_ratio * m.gear_ratio;
            MotorModel {
                inertia: n2 * m.rotor_inertia_kg_m2,
                viscous: n2 * m.viscous_friction_nm_s_per_rad,
                torque_per_volt: m.gear_ratio * m.gain_nm_per_v,
                coulomb_torque: m.gear_ratio * m.gain_nm_per_v * m.coulomb_friction_v,
                saturation_v: m.saturation_v,
                limits: [m.limit_min_rad, m.limit_max_rad],
            }
        });
        let sensors = SensorModel::new(&config.sensors.encoder, &config.sensors.force_torque, tick);
        let bounds = beam.segment_bounds().len();
        let (zero, zeros) = (beam.coordinates(), beam.unknowns());
        let scratch = Scratch {
            step: Some(Box::new(StepBuffers {
                rhs: zeros.clone(),
                sol: zeros.clone(),
                acc: zeros.clone(),
                columns: vec![Column::default(); MAX_COLUMNS],
            })),
            internal: [zero.clone(), zero.clone()],
            pred_u: [zero.clone(), zero.clone()],
            pred_v: [zero.clone(), zero.clone()],
            cols: vec![zeros; MAX_COLUMNS],
            unit: zero.clone(),
            active: [false; MAX_COLUMNS],
            forces: [0.0; MAX_COLUMNS],
            points: [ContactPoint::default(); MAX_CONTACT_POINTS],
            bounds_pos: vec![Vector3::zeros(); bounds],
            bounds_shortening: vec![0.0; bounds],
            bounds_tangent: vec![Vector3::zeros(); bounds],
            points_dropped: 0,
        };
        let objects = config.objects.iter().map(Object::from_config).collect();
        let tip = beam.interpolate(beam.length());
        let mut twin = Self {
            config,
            beam,
            objects,
            motors,
            sensors,
            theta: [0.0; 2],
            theta_d: [0.0; 2],
            theta_dd: [0.0; 2],
            stuck: [true; 2],
            planes: [PlaneState::zeros(&zero), PlaneState::zeros(&zero)],
            tip,
            attitude_trig: (0.0, 0.0, 1.0),
            coupling_solved,
            coupling_gain,
            tick: 0,
            truth: GroundTruth::default(),
            frame: SensorFrame::default(),
            active_points: 0,
            contact_onset: None,
            fault: None,
            commanded_v: [0.0; 2],
            backup: Backup::new(&zero),
            scratch,
        };
        twin.reset();
        Ok(twin)
    }

    pub fn config(&self) -> &Config {
        &self.config
    }
    pub fn beam(&self) -> &B {
        &self.beam
    }
    pub fn frame(&self) -> &SensorFrame {
        &self.frame
    }

    /// Back to the initial state: initial motor angles, at rest (sagging under gravity if so
    /// configured), sensors reseeded. Objects stay.
    pub fn reset(&mut self) {
        let zero = self.beam.coordinates();
        self.theta = self.config.simulation.initial_theta_rad;
        self.theta_d = [0.0; 2];
        self.theta_dd = [0.0; 2];
        self.stuck = [true; 2];
        self.planes = [PlaneState::zeros(&zero), PlaneState::zeros(&zero)];
        if self.config.simulation.start_at_rest_under_gravity {
            let q = self.gravity_per_cos() * self.theta[1].cos();
            let load = &mut self.planes[1].q;
            for (l, f) in load.iter_mut().zip(self.beam.unit_load()) {
                *l = f * q;
            }
            self.beam.solve_static(load);
        }
        self.tick = 0;
        self.active_points = 0;
        self.contact_onset = None;
        self.fault = None;
        self.sensors.reset();
        self.truth = GroundTruth::default();
        self.finish_tick([0.0; 2], [false; 2], 1);
    }

    /// Transverse gravity load per unit length at theta2 = 0 (N/m, along Z').
    fn gravity_per_cos(&self) -> f64 {
        -self.config.beam.density_kg_per_m * self.config.simulation.gravity_m_s2
    }

    pub fn add_object(&mut self, object: ObjectConfig) -> Result<(), TwinError> {
        let mut probe = self.config.clone();
        probe.objects = vec![object.clone()];
        probe.validate()?;
        self.objects.push(Object::from_config(&object));
        self.config.objects.push(object);
        Ok(())
    }

    pub fn clear_objects(&mut self) {
        self.objects.clear();
        self.config.objects.clear();
    }

    /// Impose a deflection state in one plane (0: azimuth, 1: attitude), for experiments
    /// that start from a deflected beam (released with the motors at rest).
    pub fn set_deflection(&mut self, plane: usize, q: &[f64], qd: &[f64]) -> Result<(), TwinError> {
        let n = self.beam.dofs();
        if plane > 1 {
            return Err(TwinError::NoSuchPlane(plane));
        }
        if q.len() != n || qd.len() != n {
            return Err(TwinError::DeflectionSize {
                expected: n,
                q: q.len(),
                qd: qd.len(),
            });
        }
        if !q.iter().chain(qd).all(|x| x.is_finite()) {
            return Err(TwinError::NonFiniteDeflection);
        }
        self.planes[plane].q.copy_from_slice(q);
        self.planes[plane].qd.copy_from_slice(qd);
        // The acceleration consistent with the equation of motion, motors held: without it the
        // first step would start from a wrong state (and an undamped beam would not keep its
        // energy exactly).
        let load = if plane == 1 {
            self.gravity_per_cos() * self.theta[1].cos()
        } else {
            0.0
        };
        let mut acc = vec![0.0; n];
        self.beam.internal_force(q, qd, &mut acc);
        for (a, f) in acc.iter_mut().zip(self.beam.unit_load()) {
            *a = load * f - *a;
        }
        self.beam.solve_mass(&mut acc);
        self.planes[plane].qdd.copy_from_slice(&acc);
        self.theta_d = [0.0; 2];
        self.theta_dd = [0.0; 2];
        self.stuck = [true; 2];
        self.finish_tick(self.truth.voltage_v, [false; 2], 1);
        self.check_state()
    }

    /// Strike the beam: a transverse impulse (N s) at `arc_length_m` in one plane, taken by
    /// the beam with its base held during the blow (the motors are at rest afterwards, as
    /// [`Self::set_deflection`] leaves them). The excitation of a free-decay (pluck)
    /// experiment that reaches every mode in proportion to its shape at the point struck.
    pub fn apply_impulse(
        &mut self,
        plane: usize,
        arc_length_m: f64,
        impulse_n_s: f64,
    ) -> Result<(), TwinError> {
        let l = self.beam.length();
        if plane > 1 {
            return Err(TwinError::NoSuchPlane(plane));
        }
        if !(0.0..=l).contains(&arc_length_m) {
            return Err(TwinError::ArcLengthOffTheBeam {
                arc_length_m,
                length_m: l,
            });
        }
        if !impulse_n_s.is_finite() {
            return Err(TwinError::NonFiniteImpulse(impulse_n_s));
        }
        let interp = self.beam.interpolate(arc_length_m);
        let mut dv = vec![0.0; self.beam.dofs()];
        for i in 0..interp.count {
            dv[interp.dofs[i]] += interp.value[i] * impulse_n_s;
        }
        self.beam.solve_mass(&mut dv);
        let q = self.planes[plane].q.clone();
        let qd: Vec<f64> = self.planes[plane]
            .qd
            .iter()
            .zip(&dv)
            .map(|(a, b)| a + b)
            .collect();
        self.set_deflection(plane, &q, &qd)
    }

    /// Static deflection coordinates under a transverse tip force (for experiments).
    pub fn tip_load_deflection(&self, plane: usize, force_n: f64) -> Result<Vec<f64>, TwinError> {
        // Both planes share one beam model: the plane only has to be a valid one.
        if plane > 1 {
            return Err(TwinError::NoSuchPlane(plane));
        }
        if !force_n.is_finite() {
            return Err(TwinError::NonFiniteForce(force_n));
        }
        let n = self.beam.dofs();
        let interp = self.beam.interpolate(self.beam.length());
        let mut f = vec![0.0; n];
        for i in 0..interp.count {
            f[interp.dofs[i]] += interp.value[i] * force_n;
        }
        self.beam.solve_static(&mut f);
        Ok(f)
    }

    /// Elastic plus kinetic energy of the deflection relative to the rotating frame (J).
    pub fn deflection_energy(&self) -> f64 {
        let n = self.beam.dofs();
        let mut tmp = vec![0.0; n];
        let mut e = 0.0;
        for p in &self.planes {
            self.beam.mul_mass(&p.qd, &mut tmp);
            e += 0.5 * dot(&p.qd, &tmp);
            self.beam.mul_stiffness(&p.q, &mut tmp);
            e += 0.5 * dot(&p.q, &tmp);
        }
        e
    }

    /// Advance one tick with the given motor voltages (zero-order hold).
    pub fn step_voltage(&mut self, voltage: [f64; 2]) -> Result<(), TwinError> {
        for (index, &value) in voltage.iter().enumerate() {
            if !value.is_finite() {
                return Err(TickInputError::NonFiniteVoltage { index, value }.into());
            }
        }
        self.advance(Drive::Voltage(voltage))
    }

    /// Advance one tick with the motor motion imposed (identification experiments).
    pub fn step_prescribed(&mut self, motion: PrescribedMotion) -> Result<(), TwinError> {
        let ([t1, t2], [r1, r2], [a1, a2]) =
            (motion.theta_rad, motion.rate_rad_s, motion.accel_rad_s2);
        if ![t1, t2, r1, r2, a1, a2].iter().all(|x| x.is_finite()) {
            return Err(TickInputError::NonFiniteMotion(motion).into());
        }
        self.advance(Drive::Prescribed(motion))
    }
}

impl<B: BeamModel> Hardware for Twin<B> {
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError> {
        Ok(self.frame)
    }

    fn write_command(&mut self, command: &MotorCommand) -> Result<(), HardwareError> {
        for (index, &value) in command.voltage_v.iter().enumerate() {
            if !value.is_finite() {
                return Err(HardwareError::NonFiniteCommand { index, value });
            }
        }
        self.commanded_v = command.voltage_v;
        self.advance(Drive::Voltage(command.voltage_v))
            .map_err(|e| match e {
                TwinError::Diverged { tick, cause } => HardwareError::Diverged { tick, cause },
                // The command was checked above: a stopped twin is the only way to fail.
                _ => unreachable!("a finite voltage is always a valid tick input: {e}"),
            })
    }

    /// The twin applies a command over the tick that `write_command` runs, so there is no
    /// voltage left to cut between ticks: stopping is immediate and takes no time.
    fn stop_motors(&mut self) -> Result<(), HardwareError> {
        // The twin applies a voltage for a tick when it steps; what stops is the command.
        self.commanded_v = [0.0; 2];
        Ok(())
    }

    fn tick_s(&self) -> f64 {
        self.config.simulation.tick_s
    }
}
