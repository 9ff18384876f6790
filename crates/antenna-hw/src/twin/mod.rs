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
//!   or `contact_substeps` per tick when the beam is in or near contact.
//! - Contact: penalty (stiffness, damping) between the beam's surface and each object's
//!   signed distance, found at the minima of the gap along every segment of the beam (not
//!   only at nodes), and treated implicitly: each contact point adds a rank-one term to the
//!   step matrix, solved with the Woodbury identity on top of the banded factorisation.
//!   Optional regularised Coulomb friction acts as an implicit damper along the transverse
//!   slip direction, bounded by mu times the normal force.
//! - Sensor wrench: the base reaction from the balance of momentum of the whole beam
//!   (d/dt of the momentum and angular momentum minus the applied loads), so it holds for any
//!   damping model and any load.

mod banded;
mod beam;
mod fem;
mod modal;
mod objects;
mod recording;
mod sensors;

pub use banded::{BlockFactor, BlockTridiagonal, NotPositiveDefinite};
pub use beam::{BeamModel, Interpolation, StepSlot};
use beam::{axpy, dot};
pub use fem::{FemError, FiniteElementBeam};
pub use modal::ModalBeam;
pub use objects::{Object, SurfaceDistance};
pub use recording::{Recording, SIGNALS_BOOL, SIGNALS_F64, SIGNALS_I64};
pub use sensors::SensorModel;

use antenna_core::config::{Config, ConfigError, ObjectConfig, PlantKind};
use antenna_core::frames;
use nalgebra::Vector3;

use crate::hardware::{Hardware, HardwareError, LimitSwitches, MotorCommand, SensorFrame, Wrench};

const NEWMARK_BETA: f64 = 0.25;
const NEWMARK_GAMMA: f64 = 0.5;
/// Contact points (each with an optional friction column) handled at once.
pub const MAX_CONTACT_POINTS: usize = 8;
const MAX_COLUMNS: usize = 2 * MAX_CONTACT_POINTS;
/// Gap below which a local minimum of the gap becomes a contact candidate (m).
const CANDIDATE_MARGIN_M: f64 = 2e-3;
/// Segments grouped under one bounding sphere in the broad phase.
const GROUP: usize = 8;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TwinError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Fem(#[from] FemError),
    #[error("{0}")]
    Input(String),
    /// The state left the range the model holds in (or stopped being finite); the twin
    /// refuses to go on until it is reset.
    #[error("twin stopped: {0}; reset it to go on")]
    Diverged(String),
}

/// Tip deflection, as a fraction of the length, beyond which the linear beam model is
/// meaningless and the twin stops (the paper keeps deflections under 10 %).
pub const MAX_DEFLECTION_FRACTION: f64 = 0.5;

/// The state of a motor's friction.
#[derive(Debug, Clone, Copy, PartialEq)]
enum MotorMode {
    /// The angle is imposed (prescribed motion, or a stuck motor held by friction).
    Prescribed(f64),
    /// Free, with a constant friction torque over the step.
    Free(f64),
}

/// Motor angles, rates and accelerations imposed at the end of a tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PrescribedMotion {
    pub theta_rad: [f64; 2],
    pub rate_rad_s: [f64; 2],
    pub accel_rad_s2: [f64; 2],
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Drive {
    Voltage([f64; 2]),
    Prescribed {
        start: PrescribedMotion,
        end: PrescribedMotion,
    },
}

/// Beam-side parameters of one motor.
#[derive(Debug, Clone, Copy, PartialEq)]
struct MotorModel {
    inertia: f64,
    viscous: f64,
    torque_per_volt: f64,
    coulomb_torque: f64,
    saturation_v: f64,
    limits: [f64; 2],
}

/// The ground truth of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactTruth {
    pub active: bool,
    /// Index of the object touched (of the largest force), -1 when none.
    pub object: i64,
    /// Number of contact points.
    pub points: usize,
    /// Arc length of the contact point with the largest normal force (m).
    pub arc_length_m: f64,
    /// That point in the world frame (m).
    pub point_m: [f64; 3],
    /// Total force of the objects on the beam, world frame (N).
    pub force_n: [f64; 3],
    /// Tick and time at which the current contact began (the first substep with force).
    pub onset_tick: Option<u64>,
    pub onset_time_s: Option<f64>,
}

/// What the twin knows that no sensor sees.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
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

#[derive(Debug, Clone, Default)]
struct PlaneState {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

impl PlaneState {
    fn zeros(n: usize) -> Self {
        Self {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
        }
    }
}

/// One column of the contact update: a direction in the transverse plane at an arc length.
#[derive(Debug, Clone, Copy, Default)]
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

#[derive(Debug, Clone, Copy, Default)]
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
}

/// A copy of the state, to take a tick back (allocated once).
#[derive(Debug, Clone, Default)]
struct Backup {
    theta: [[f64; 2]; 3],
    stuck: [bool; 2],
    planes: [PlaneState; 2],
    points: [ContactPoint; MAX_CONTACT_POINTS],
    active_points: usize,
    contact_onset: Option<(u64, f64)>,
}

impl Backup {
    fn new(n: usize) -> Self {
        Self {
            theta: [[0.0; 2]; 3],
            stuck: [true; 2],
            planes: [PlaneState::zeros(n), PlaneState::zeros(n)],
            points: [ContactPoint::default(); MAX_CONTACT_POINTS],
            active_points: 0,
            contact_onset: None,
        }
    }

    fn save<B: BeamModel>(&mut self, twin: &Twin<B>) {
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

/// Preallocated work space: a step allocates nothing.
#[derive(Debug, Clone)]
struct Scratch {
    rhs: Vec<f64>,
    sol: Vec<f64>,
    acc: Vec<f64>,
    internal: Vec<f64>,
    pred_u: [Vec<f64>; 2],
    pred_v: [Vec<f64>; 2],
    cols: Vec<Vec<f64>>,
    unit: Vec<f64>,
    columns: Vec<Column>,
    points: [ContactPoint; MAX_CONTACT_POINTS],
    bounds_pos: Vec<Vector3<f64>>,
    bounds_shortening: Vec<f64>,
    /// Tangent of the beam's line at the segment bounds (world frame, not normalised).
    bounds_tangent: Vec<Vector3<f64>>,
}

/// The twin over a beam model `B`.
#[derive(Debug, Clone)]
pub struct Twin<B: BeamModel> {
    config: Config,
    beam: B,
    objects: Vec<Object>,
    motors: [MotorModel; 2],
    sensors: SensorModel,
    theta: [f64; 2],
    theta_d: [f64; 2],
    theta_dd: [f64; 2],
    stuck: [bool; 2],
    planes: [PlaneState; 2],
    /// sin and cos of the attitude angle they were computed for (a tick needs them three times).
    attitude_trig: (f64, f64, f64),
    /// Interpolation at the tip (constant).
    tip: Interpolation,
    /// z = S^-1 m_r per step slot, and m_r . z.
    coupling_solved: [Vec<f64>; 2],
    coupling_gain: [f64; 2],
    tick: u64,
    truth: GroundTruth,
    frame: SensorFrame,
    /// Contact points active at the end of the last substep.
    active_points: usize,
    /// Tick and time at which the current contact began.
    contact_onset: Option<(u64, f64)>,
    /// Why the twin stopped, if it did.
    fault: Option<String>,
    backup: Backup,
    scratch: Scratch,
}

/// The twin with either beam model, chosen by `simulation.plant`.
#[derive(Debug, Clone)]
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
    pub fn truth(&self) -> &GroundTruth {
        dispatch!(self, t => t.truth())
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
    pub fn point_position(&self, arc_length_m: f64) -> [f64; 3] {
        dispatch!(self, t => t.point_position(arc_length_m))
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
    pub fn tip_load_deflection(&self, plane: usize, force_n: f64) -> Vec<f64> {
        dispatch!(self, t => t.tip_load_deflection(plane, force_n))
    }
}

/// A batch of ticks to run: voltages, or imposed motor motion.
#[derive(Debug, Clone, Copy)]
pub enum Batch<'a> {
    /// Voltages per tick, [v1, v2].
    Voltages(&'a [[f64; 2]]),
    /// Imposed motion per tick.
    Prescribed(&'a [PrescribedMotion]),
}

impl Plant {
    /// Run a batch of ticks and record every signal, the ground truth, and the world positions of
    /// the beam points at `point_arc_lengths_m`. Stops at the first bad input or fault with an
    /// error naming the tick; the recording of the ticks run until then comes back with it.
    pub fn run(
        &mut self,
        batch: Batch<'_>,
        point_arc_lengths_m: &[f64],
    ) -> (Recording, Result<(), TwinError>) {
        let ticks = match batch {
            Batch::Voltages(v) => v.len(),
            Batch::Prescribed(m) => m.len(),
        };
        let mut rec = Recording::with_capacity(ticks, point_arc_lengths_m);
        for k in 0..ticks {
            let result = match batch {
                Batch::Voltages(v) => self.step_voltage(v[k]),
                Batch::Prescribed(m) => self.step_prescribed(m[k]),
            };
            if let Err(e) = result {
                let e = match e {
                    TwinError::Input(m) => TwinError::Input(format!("tick {k} of the batch: {m}")),
                    other => other,
                };
                return (rec, Err(e));
            }
            let (frame, truth) = (*self.frame(), *self.truth());
            rec.push(
                &frame,
                &truth,
                point_arc_lengths_m.iter().map(|&s| self.point_position(s)),
            );
        }
        (rec, Ok(()))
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
            beam.prepare_step(slot, h, NEWMARK_BETA, NEWMARK_GAMMA)
                .map_err(|e| TwinError::Fem(FemError(e)))?;
        }
        let n = beam.dofs();
        let coupling_solved = [StepSlot::Tick, StepSlot::Substep].map(|slot| {
            let mut z = beam.rigid_coupling().to_vec();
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
        let scratch = Scratch {
            rhs: vec![0.0; 2 * n + 2],
            sol: vec![0.0; 2 * n + 2],
            acc: vec![0.0; 2 * n + 2],
            internal: vec![0.0; n],
            pred_u: [vec![0.0; n], vec![0.0; n]],
            pred_v: [vec![0.0; n], vec![0.0; n]],
            cols: vec![vec![0.0; 2 * n + 2]; MAX_COLUMNS],
            unit: vec![0.0; n],
            columns: vec![Column::default(); MAX_COLUMNS],
            points: [ContactPoint::default(); MAX_CONTACT_POINTS],
            bounds_pos: vec![Vector3::zeros(); bounds],
            bounds_shortening: vec![0.0; bounds],
            bounds_tangent: vec![Vector3::zeros(); bounds],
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
            planes: [PlaneState::zeros(n), PlaneState::zeros(n)],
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
            backup: Backup::new(n),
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
    pub fn truth(&self) -> &GroundTruth {
        &self.truth
    }
    pub fn frame(&self) -> &SensorFrame {
        &self.frame
    }

    /// Back to the initial state: initial motor angles, at rest (sagging under gravity if so
    /// configured), sensors reseeded. Objects stay.
    pub fn reset(&mut self) {
        let n = self.beam.dofs();
        self.theta = self.config.simulation.initial_theta_rad;
        self.theta_d = [0.0; 2];
        self.theta_dd = [0.0; 2];
        self.stuck = [true; 2];
        self.planes = [PlaneState::zeros(n), PlaneState::zeros(n)];
        if self.config.simulation.start_at_rest_under_gravity {
            let q = self.gravity_per_cos() * self.theta[1].cos();
            let mut load: Vec<f64> = self.beam.unit_load().iter().map(|f| f * q).collect();
            self.beam.solve_static(&mut load);
            self.planes[1].q = load;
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
    /// that start from a deflected beam.
    pub fn set_deflection(&mut self, plane: usize, q: &[f64], qd: &[f64]) -> Result<(), TwinError> {
        let n = self.beam.dofs();
        if plane > 1 || q.len() != n || qd.len() != n {
            return Err(TwinError::Input(format!(
                "a deflection needs plane 0 or 1 and {n} coordinates"
            )));
        }
        if !q.iter().chain(qd).all(|x| x.is_finite()) {
            return Err(TwinError::Input("deflection must be finite".into()));
        }
        self.planes[plane].q.copy_from_slice(q);
        self.planes[plane].qd.copy_from_slice(qd);
        self.planes[plane].qdd.fill(0.0);
        self.finish_tick(self.truth.voltage_v, [false; 2], 1);
        self.check_state()
    }

    /// Static deflection coordinates under a transverse tip force (for experiments).
    pub fn tip_load_deflection(&self, _plane: usize, force_n: f64) -> Vec<f64> {
        let n = self.beam.dofs();
        let interp = self.beam.interpolate(self.beam.length());
        let mut f = vec![0.0; n];
        for i in 0..interp.count {
            f[interp.dofs[i]] += interp.value[i] * force_n;
        }
        self.beam.solve_static(&mut f);
        f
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
        for (i, v) in voltage.iter().enumerate() {
            if !v.is_finite() {
                return Err(TwinError::Input(format!("voltage {i} is not finite ({v})")));
            }
        }
        self.advance(Drive::Voltage(voltage))
    }

    /// Advance one tick with the motor motion imposed (identification experiments).
    pub fn step_prescribed(&mut self, motion: PrescribedMotion) -> Result<(), TwinError> {
        let all = motion
            .theta_rad
            .iter()
            .chain(&motion.rate_rad_s)
            .chain(&motion.accel_rad_s2);
        if !all.clone().all(|x| x.is_finite()) {
            return Err(TwinError::Input("prescribed motion must be finite".into()));
        }
        let start = PrescribedMotion {
            theta_rad: self.theta,
            rate_rad_s: self.theta_d,
            accel_rad_s2: self.theta_dd,
        };
        self.advance(Drive::Prescribed { start, end: motion })
    }

    fn advance(&mut self, drive: Drive) -> Result<(), TwinError> {
        if let Some(reason) = &self.fault {
            return Err(TwinError::Diverged(reason.clone()));
        }
        let mut applied = [0.0; 2];
        let mut saturated = [false; 2];
        if let Drive::Voltage(v) = drive {
            for i in 0..2 {
                let s = self.motors[i].saturation_v;
                applied[i] = v[i].clamp(-s, s);
                saturated[i] = v[i].abs() > s;
            }
        }
        let near = !self.objects.is_empty() && (self.active_points > 0 || self.near_contact());
        let substeps = self.config.simulation.contact_substeps;
        let count = if !near {
            self.run_substeps(drive, StepSlot::Tick, 1, &applied, false);
            1
        } else if self.active_points > 0
            && substeps > 1
            && self.config.simulation.adaptive_contact_steps
        {
            // A contact that lasts: try the whole tick as one implicit step and keep it when
            // the same points are in contact at its end; when a point arrives or leaves, redo
            // the tick in substeps so that the event is resolved in time.
            let mut backup = std::mem::take(&mut self.backup);
            backup.save(self);
            self.backup = backup;
            let before = self.contact_set();
            self.run_substeps(drive, StepSlot::Tick, 1, &applied, true);
            if self.contact_set_matches(&before) {
                1
            } else {
                self.restore_backup();
                self.run_substeps(drive, StepSlot::Substep, substeps, &applied, true);
                substeps
            }
        } else {
            self.run_substeps(drive, StepSlot::Substep, substeps, &applied, true);
            substeps
        };
        if let Drive::Prescribed { end, .. } = drive {
            // Land exactly on the imposed angles and rates.
            self.theta = end.theta_rad;
            self.theta_d = end.rate_rad_s;
            self.theta_dd = end.accel_rad_s2;
        }
        self.tick += 1;
        self.finish_tick(applied, saturated, count);
        self.check_state()
    }

    /// Advance one tick in `count` equal steps.
    fn run_substeps(
        &mut self,
        drive: Drive,
        slot: StepSlot,
        count: usize,
        applied: &[f64; 2],
        contact: bool,
    ) {
        let tick_s = self.config.simulation.tick_s;
        let h = tick_s / count as f64;
        for sub in 0..count {
            let motion = match drive {
                Drive::Voltage(_) => None,
                Drive::Prescribed { start, end } => Some(interpolate_motion(
                    &start,
                    &end,
                    (sub + 1) as f64 / count as f64,
                    tick_s,
                )),
            };
            let time = self.tick as f64 * tick_s + (sub + 1) as f64 * h;
            self.substep(slot, h, applied, motion.as_ref(), contact, time);
        }
    }

    /// Back to the state saved in `backup`.
    fn restore_backup(&mut self) {
        let b = std::mem::take(&mut self.backup);
        [self.theta, self.theta_d, self.theta_dd] = b.theta;
        self.stuck = b.stuck;
        for (dst, src) in self.planes.iter_mut().zip(&b.planes) {
            dst.q.copy_from_slice(&src.q);
            dst.qd.copy_from_slice(&src.qd);
            dst.qdd.copy_from_slice(&src.qdd);
        }
        self.scratch.points = b.points;
        self.active_points = b.active_points;
        self.contact_onset = b.contact_onset;
        self.backup = b;
    }

    /// The points in contact: (object, arc length, normal force).
    fn contact_set(&self) -> ([(usize, f64, f64); MAX_CONTACT_POINTS], usize) {
        let mut set = [(0, 0.0, 0.0); MAX_CONTACT_POINTS];
        for (dst, p) in set
            .iter_mut()
            .zip(&self.scratch.points[..self.active_points])
        {
            *dst = (p.object, p.arc, p.force);
        }
        (set, self.active_points)
    }

    /// Whether the contact lasted quasi-statically over the tick: the same points (same
    /// objects, each within a centimetre along the beam) with normal forces within 10 %.
    /// A bounce, an arrival or a departure fails this and is redone in substeps.
    fn contact_set_matches(
        &self,
        before: &([(usize, f64, f64); MAX_CONTACT_POINTS], usize),
    ) -> bool {
        let (set, n) = before;
        *n == self.active_points
            && self.scratch.points[..self.active_points].iter().all(|p| {
                set[..*n].iter().any(|&(o, s, f)| {
                    o == p.object
                        && (s - p.arc).abs() < 0.01
                        && (f - p.force).abs() <= 0.1 * f.max(p.force) + 1e-5
                })
            })
    }

    /// Stop (and stay stopped) when the state is not finite or the beam is deflected beyond
    /// what the linear model can represent.
    fn check_state(&mut self) -> Result<(), TwinError> {
        let truth = &self.truth;
        let finite = self
            .theta
            .iter()
            .chain(&self.theta_d)
            .all(|x| x.is_finite())
            && truth.tip_position_m.iter().all(|x| x.is_finite())
            && truth.wrench.is_finite();
        let [dy, dz] = truth.tip_deflection_m;
        let deflection = (dy * dy + dz * dz).sqrt();
        let limit = MAX_DEFLECTION_FRACTION * self.beam.length();
        let reason = if !finite {
            Some(format!("non-finite state at tick {}", truth.tick))
        } else if deflection > limit {
            Some(format!(
                "tip deflection {deflection:.3} m at tick {} exceeds {limit:.3} m, beyond the linear beam model",
                truth.tick
            ))
        } else {
            None
        };
        match reason {
            Some(r) => {
                self.fault = Some(r.clone());
                Err(TwinError::Diverged(r))
            }
            None => Ok(()),
        }
    }

    /// Conservative test: could any point of the beam reach an object within this tick?
    fn near_contact(&mut self) -> bool {
        let tick_s = self.config.simulation.tick_s;
        let l = self.beam.length();
        let tip = self.beam.interpolate(l);
        let tip_speed = tip
            .deflection(&self.planes[0].qd)
            .hypot(tip.deflection(&self.planes[1].qd));
        let reach =
            3.0 * (l * (self.theta_d[0].abs() + self.theta_d[1].abs()) + tip_speed) * tick_s + 5e-3;
        self.update_bounds(None);
        let r_beam = self.config.beam.radius_m;
        let bounds = &self.scratch.bounds_pos;
        let segs = bounds.len() - 1;
        let mut g0 = 0;
        while g0 < segs {
            let g1 = (g0 + GROUP).min(segs);
            let centre = bounds[(g0 + g1) / 2];
            let radius = (g0..=g1)
                .map(|i| (bounds[i] - centre).norm())
                .fold(0.0, f64::max)
                + 1e-3;
            for o in &self.objects {
                if o.distance(&centre).distance - r_beam - radius < reach {
                    return true;
                }
            }
            g0 = g1;
        }
        false
    }

    /// Positions (world) and slopes of the beam at the segment bounds, for the current state or
    /// for predicted coordinates and motor angles.
    fn update_bounds(&mut self, predicted: Option<[f64; 2]>) {
        let (theta, qy, qz) = match predicted {
            Some(theta) => (theta, &self.scratch.pred_u[0], &self.scratch.pred_u[1]),
            None => (self.theta, &self.planes[0].q, &self.planes[1].q),
        };
        let r = frames::rotated_to_world(theta[0], theta[1]);
        let bounds = self.beam.segment_bounds();
        let mut shortening = 0.0;
        let mut prev_slope = [0.0; 2];
        let mut prev_s = 0.0;
        for (i, &s) in bounds.iter().enumerate() {
            let (vy, sy) = self.beam.at_bound(i, qy);
            let (vz, sz) = self.beam.at_bound(i, qz);
            let slope = [sy, sz];
            // Foreshortening of the inextensible beam: int 0.5 (v'^2 + w'^2) ds (trapezoid).
            let sq = |a: [f64; 2]| a[0] * a[0] + a[1] * a[1];
            shortening += 0.25 * (sq(slope) + sq(prev_slope)) * (s - prev_s);
            let local = Vector3::new(s - shortening, vy, vz);
            self.scratch.bounds_pos[i] = r * local;
            self.scratch.bounds_tangent[i] = r * Vector3::new(1.0, sy, sz);
            self.scratch.bounds_shortening[i] = shortening;
            prev_slope = slope;
            prev_s = s;
        }
    }

    /// Position in the rotated frame of arc length s, given the coordinates, and the shortening
    /// interpolated between the segment bounds computed by `update_bounds`.
    fn local_position(
        &self,
        s: f64,
        seg: usize,
        qy: &[f64],
        qz: &[f64],
    ) -> (Vector3<f64>, Interpolation) {
        let bounds = self.beam.segment_bounds();
        let (s0, s1) = (bounds[seg], bounds[seg + 1]);
        let t = ((s - s0) / (s1 - s0)).clamp(0.0, 1.0);
        let short = self.scratch.bounds_shortening[seg] * (1.0 - t)
            + self.scratch.bounds_shortening[seg + 1] * t;
        let it = self.beam.interpolate(s);
        (
            Vector3::new(s - short, it.deflection(qy), it.deflection(qz)),
            it,
        )
    }

    /// Contact candidates at the predicted configuration: the local minima of the gap along the
    /// beam that are below the candidate margin. Returns the number found.
    fn find_contacts(&mut self, theta: [f64; 2]) -> usize {
        self.update_bounds(Some(theta));
        let r = frames::rotated_to_world(theta[0], theta[1]);
        let r_beam = self.config.beam.radius_m;
        let segs = self.beam.segment_bounds().len() - 1;
        let mut count = 0;
        for (oi, object) in self.objects.iter().enumerate() {
            let mut g0 = 0;
            while g0 < segs {
                let g1 = (g0 + GROUP).min(segs);
                let bounds = &self.scratch.bounds_pos;
                let centre = bounds[(g0 + g1) / 2];
                let radius = (g0..=g1)
                    .map(|i| (bounds[i] - centre).norm())
                    .fold(0.0, f64::max)
                    + 1e-3;
                if object.distance(&centre).distance - r_beam - radius > CANDIDATE_MARGIN_M {
                    g0 = g1;
                    continue;
                }
                // Narrow phase: the gap and its derivative along s at each bound, then the
                // interior minima by false position on the derivative.
                let eval =
                    |twin: &Self, s: f64, seg: usize| -> (f64, f64, Vector3<f64>, Vector3<f64>) {
                        let (local, it) = twin.local_position(
                            s,
                            seg,
                            &twin.scratch.pred_u[0],
                            &twin.scratch.pred_u[1],
                        );
                        let world = r * local;
                        let sd = object.distance(&world);
                        let tangent_local = Vector3::new(
                            1.0,
                            it.slope_of(&twin.scratch.pred_u[0]),
                            it.slope_of(&twin.scratch.pred_u[1]),
                        );
                        let dg = sd.normal.dot(&(r * tangent_local));
                        (sd.distance - r_beam, dg, r.transpose() * sd.normal, local)
                    };
                // At the bounds the positions and tangents are known already: one distance each.
                let at_bound = |twin: &Self, i: usize| -> (f64, f64, f64) {
                    let sd = object.distance(&twin.scratch.bounds_pos[i]);
                    let dg = sd.normal.dot(&twin.scratch.bounds_tangent[i]);
                    (twin.beam.segment_bounds()[i], sd.distance - r_beam, dg)
                };
                let mut prev: Option<(f64, f64, f64)> = None; // (s, gap, dgap)
                for seg in g0..g1 {
                    let a = match prev {
                        Some(p) => p,
                        None => at_bound(self, seg),
                    };
                    let b = at_bound(self, seg + 1);
                    let (s0, s1) = (a.0, b.0);
                    let (gb, dgb) = (b.1, b.2);
                    prev = Some(b);
                    // The gap is 1-Lipschitz in s: no point of the segment is closer than this.
                    let lower_bound = 0.5 * (a.1 + b.1 - (s1 - s0));
                    if lower_bound > CANDIDATE_MARGIN_M {
                        continue;
                    }
                    // Interior minimum: the derivative goes from negative to non-negative (a kink
                    // of a non-convex object shows up the same way).
                    if a.2 < 0.0 && b.2 >= 0.0 {
                        let (mut lo, mut hi) = ((a.0, a.2), (b.0, b.2));
                        let mut best = if a.1 < b.1 { a.0 } else { b.0 };
                        let mut side = 0i32;
                        for _ in 0..20 {
                            let s = (lo.0 * hi.1 - hi.0 * lo.1) / (hi.1 - lo.1);
                            let step = (s - best).abs();
                            best = s;
                            let (_, dg, _, _) = eval(self, s, seg);
                            // A tenth of a micrometre along the beam is far below any gap change.
                            if dg == 0.0 || step < 1e-7 {
                                break;
                            }
                            if dg < 0.0 {
                                lo = (s, dg);
                                if side == -1 {
                                    hi.1 *= 0.5;
                                }
                                side = -1;
                            } else {
                                hi = (s, dg);
                                if side == 1 {
                                    lo.1 *= 0.5;
                                }
                                side = 1;
                            }
                        }
                        let (g, _, n, p) = eval(self, best, seg);
                        if g < CANDIDATE_MARGIN_M && count < MAX_CONTACT_POINTS {
                            self.scratch.points[count] = ContactPoint {
                                object: oi,
                                arc: best,
                                gap: g,
                                normal: n,
                                position: p,
                                ..Default::default()
                            };
                            count += 1;
                        }
                    }
                    // Minimum at the tip: the gap still decreases there.
                    if seg + 1 == segs
                        && dgb < 0.0
                        && gb < CANDIDATE_MARGIN_M
                        && count < MAX_CONTACT_POINTS
                    {
                        let (g, _, n, p) = eval(self, s1, seg);
                        self.scratch.points[count] = ContactPoint {
                            object: oi,
                            arc: s1,
                            gap: g,
                            normal: n,
                            position: p,
                            ..Default::default()
                        };
                        count += 1;
                    }
                }
                g0 = g1;
            }
        }
        count
    }
}

/// Cubic Hermite interpolation of prescribed motion between two ticks (angle and rate), with
/// the acceleration interpolated linearly.
fn interpolate_motion(
    start: &PrescribedMotion,
    end: &PrescribedMotion,
    frac: f64,
    dt: f64,
) -> PrescribedMotion {
    let mut out = *end;
    if frac >= 1.0 {
        return out;
    }
    let (t, t2, t3) = (frac, frac * frac, frac * frac * frac);
    for i in 0..2 {
        let (p0, p1) = (start.theta_rad[i], end.theta_rad[i]);
        let (m0, m1) = (start.rate_rad_s[i] * dt, end.rate_rad_s[i] * dt);
        out.theta_rad[i] = (2.0 * t3 - 3.0 * t2 + 1.0) * p0
            + (t3 - 2.0 * t2 + t) * m0
            + (-2.0 * t3 + 3.0 * t2) * p1
            + (t3 - t2) * m1;
        out.rate_rad_s[i] = ((6.0 * t2 - 6.0 * t) * p0
            + (3.0 * t2 - 4.0 * t + 1.0) * m0
            + (-6.0 * t2 + 6.0 * t) * p1
            + (3.0 * t2 - 2.0 * t) * m1)
            / dt;
        out.accel_rad_s2[i] = start.accel_rad_s2[i] * (1.0 - t) + end.accel_rad_s2[i] * t;
    }
    out
}

/// Solve a small dense system in place by Gaussian elimination with partial pivoting.
fn solve_dense(a: &mut [[f64; MAX_COLUMNS]; MAX_COLUMNS], b: &mut [f64; MAX_COLUMNS], m: usize) {
    for k in 0..m {
        let p = (k..m)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .unwrap_or(k);
        a.swap(k, p);
        b.swap(k, p);
        let pivot = a[k][k];
        if pivot.abs() < 1e-300 {
            continue;
        }
        for i in k + 1..m {
            let f = a[i][k] / pivot;
            if f != 0.0 {
                for j in k..m {
                    a[i][j] -= f * a[k][j];
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..m).rev() {
        let mut s = b[k];
        for j in k + 1..m {
            s -= a[k][j] * b[j];
        }
        b[k] = if a[k][k].abs() < 1e-300 {
            0.0
        } else {
            s / a[k][k]
        };
    }
}

impl<B: BeamModel> Twin<B> {
    /// sin and cos of the current attitude angle, computed once per value.
    fn attitude_sin_cos(&mut self) -> (f64, f64) {
        let (angle, s, c) = self.attitude_trig;
        if angle.to_bits() == self.theta[1].to_bits() {
            return (s, c);
        }
        let (s, c) = self.theta[1].sin_cos();
        self.attitude_trig = (self.theta[1], s, c);
        (s, c)
    }

    /// Offset of plane p's block [theta_p, q_p...] in the unknown vector.
    #[inline]
    fn block(&self, p: usize) -> usize {
        p * (self.beam.dofs() + 1)
    }

    /// Diagonal entry of the motor row of plane p in the Newmark matrix.
    fn motor_diagonal(&self, p: usize, cp: f64, h: f64) -> f64 {
        self.motors[p].inertia
            + cp * cp * self.beam.rigid_inertia()
            + NEWMARK_GAMMA * h * self.motors[p].viscous
    }

    /// x <- A0^-1 x for the block-arrow matrix (both planes; motors free where `free`).
    fn solve_arrow(&self, slot: StepSlot, x: &mut [f64], free: [bool; 2], cp: [f64; 2], h: f64) {
        let n = self.beam.dofs();
        let z = &self.coupling_solved[slot as usize];
        let mr = self.beam.rigid_coupling();
        let (first, second) = x.split_at_mut(n + 1);
        let (head_y, qy) = first.split_at_mut(1);
        let (head_z, qz) = second.split_at_mut(1);
        self.beam.solve_pair(slot, qy, qz);
        for (p, head, q) in [(0, head_y, qy), (1, head_z, qz)] {
            if free[p] {
                let sigma = self.motor_diagonal(p, cp[p], h)
                    - cp[p] * cp[p] * self.coupling_gain[slot as usize];
                let a = (head[0] - cp[p] * dot(mr, q)) / sigma;
                axpy(-cp[p] * a, z, q);
                head[0] = a;
            } else {
                head[0] = 0.0;
            }
        }
    }

    /// The plane-p part of a unit column at arc length `arc` dotted with x (sparse):
    /// cp x x_theta (when the motor is free) + N . x_q.
    fn plane_dot(
        &self,
        it: &Interpolation,
        arc: f64,
        p: usize,
        x: &[f64],
        free: bool,
        cp: f64,
    ) -> f64 {
        let o = self.block(p);
        let mut s = if free { cp * arc * x[o] } else { 0.0 };
        for i in 0..it.count {
            s += it.value[i] * x[o + 1 + it.dofs[i]];
        }
        s
    }

    fn substep(
        &mut self,
        slot: StepSlot,
        h: f64,
        applied: &[f64; 2],
        prescribed: Option<&PrescribedMotion>,
        contact: bool,
        time: f64,
    ) {
        let (b2, g) = (NEWMARK_BETA * h * h, NEWMARK_GAMMA * h);
        let n = self.beam.dofs();
        let (s2, c2) = self.attitude_sin_cos();
        let cp = [c2, 1.0];
        // Rigid-body transverse accelerations that do not involve the motor accelerations.
        let e = [
            -2.0 * self.theta_d[0] * self.theta_d[1] * s2,
            self.theta_d[0] * self.theta_d[0] * s2 * c2,
        ];
        // Newmark predictors.
        let mut theta_pred = [0.0; 2];
        let mut rate_pred = [0.0; 2];
        for p in 0..2 {
            theta_pred[p] = self.theta[p]
                + h * self.theta_d[p]
                + (0.5 - NEWMARK_BETA) * h * h * self.theta_dd[p];
            rate_pred[p] = self.theta_d[p] + (1.0 - NEWMARK_GAMMA) * h * self.theta_dd[p];
            let st = &self.planes[p];
            for i in 0..n {
                self.scratch.pred_u[p][i] =
                    st.q[i] + h * st.qd[i] + (0.5 - NEWMARK_BETA) * h * h * st.qdd[i];
                self.scratch.pred_v[p][i] = st.qd[i] + (1.0 - NEWMARK_GAMMA) * h * st.qdd[i];
            }
        }
        // Motor modes for this substep.
        let mut modes = [MotorMode::Free(0.0); 2];
        let mut theta_end = theta_pred;
        let mut rate_end = rate_pred;
        for p in 0..2 {
            modes[p] = match prescribed {
                Some(m) => {
                    theta_end[p] = m.theta_rad[p];
                    rate_end[p] = m.rate_rad_s[p];
                    MotorMode::Prescribed(m.accel_rad_s2[p])
                }
                None if self.stuck[p] => MotorMode::Prescribed(0.0),
                None => MotorMode::Free(-self.motors[p].coulomb_torque * self.theta_d[p].signum()),
            };
        }
        // Loads that do not depend on the solution: gravity, rigid-body terms, internal forces.
        let q_gravity = self.gravity_per_cos() * c2;
        let l = self.beam.length();
        let ext_theta = [0.0, q_gravity * l * l / 2.0];
        let mut base_rhs = std::mem::take(&mut self.scratch.rhs);
        for p in 0..2 {
            let o = self.block(p);
            self.beam.internal_force(
                &self.scratch.pred_u[p],
                &self.scratch.pred_v[p],
                &mut self.scratch.internal,
            );
            let mr = self.beam.rigid_coupling();
            let fl = self.beam.unit_load();
            let load = if p == 1 { q_gravity } else { 0.0 };
            let dst = &mut base_rhs[o + 1..o + 1 + n];
            for (((d, f), m), k) in dst.iter_mut().zip(fl).zip(mr).zip(&self.scratch.internal) {
                *d = load * f - m * e[p] - k;
            }
        }
        let motor_rhs = |twin: &Self, p: usize| -> f64 {
            let drive = if prescribed.is_some() {
                0.0
            } else {
                twin.motors[p].torque_per_volt * applied[p]
            };
            drive - twin.motors[p].viscous * rate_pred[p] - cp[p] * twin.beam.rigid_inertia() * e[p]
                + ext_theta[p]
        };
        // Contact candidates at the predicted configuration.
        let points = if contact {
            self.find_contacts(theta_end)
        } else {
            0
        };
        let k_c = self.config.contact.stiffness_n_per_m;
        let c_c = self.config.contact.damping_n_s_per_m;
        let mu = self.config.contact.friction_coefficient;
        let v_reg = self.config.contact.friction_regularisation_m_s;

        let mut y0 = std::mem::take(&mut self.scratch.sol);
        let mut acc = std::mem::take(&mut self.scratch.acc);
        let mut columns = std::mem::take(&mut self.scratch.columns);
        let mut active = [false; MAX_COLUMNS];
        let mut forces = [0.0; MAX_COLUMNS];
        let mut m = 0;
        let mut stopping = [false; 2];
        for _pass in 0..4 {
            let free = modes.map(|md| matches!(md, MotorMode::Free(_)));
            // y0 = A0^-1 R.
            y0.copy_from_slice(&base_rhs);
            let mr = self.beam.rigid_coupling();
            for p in 0..2 {
                let o = self.block(p);
                match modes[p] {
                    MotorMode::Prescribed(a) => {
                        axpy(-cp[p] * a, mr, &mut y0[o + 1..o + 1 + n]);
                        y0[o] = 0.0;
                    }
                    MotorMode::Free(friction) => y0[o] = motor_rhs(self, p) + friction,
                }
            }
            self.solve_arrow(slot, &mut y0, free, cp, h);
            // Contact columns (rebuilt each pass: their motor entries depend on `free`).
            m = 0;
            for pi in 0..points {
                let pt = self.scratch.points[pi];
                let interp = self.beam.interpolate(pt.arc);
                let mut col = Column {
                    interp: Some(interp),
                    arc: pt.arc,
                    dy: pt.normal.y,
                    dz: pt.normal.z,
                    unilateral: true,
                    point: pi,
                    ..Default::default()
                };
                let vel = self.column_velocity(&col, rate_end, cp);
                col.weight = k_c * b2 + c_c * g;
                col.force0 = -k_c * pt.gap - c_c * vel;
                columns[m] = col;
                m += 1;
                let transverse = (pt.normal.y * pt.normal.y + pt.normal.z * pt.normal.z).sqrt();
                if mu > 0.0 && transverse > 1e-6 {
                    let dy = -pt.normal.z / transverse;
                    let dz = pt.normal.y / transverse;
                    let mut tc = Column {
                        interp: Some(interp),
                        arc: pt.arc,
                        dy,
                        dz,
                        unilateral: false,
                        point: pi,
                        ..Default::default()
                    };
                    let slip = self.column_velocity(&tc, rate_end, cp);
                    // First guess of the friction damper; refined with the solution below.
                    let damping = mu * (-k_c * pt.gap).max(0.0) / slip.abs().max(v_reg);
                    tc.weight = damping * g;
                    tc.force0 = -damping * slip;
                    tc.slip = slip;
                    self.scratch.points[pi].tangent = Vector3::new(0.0, dy, dz);
                    columns[m] = tc;
                    m += 1;
                }
            }
            if m == 0 {
                // No contact: the arrow solve is the whole solution.
                acc.copy_from_slice(&y0);
            } else {
                // A0^-1 b for every column. A point's columns share its shape functions, so one
                // solve per point, S^-1 N, gives them all: cols[point] holds that point's response
                // in each plane, [theta_p; q_p], which a column scales by its direction (dy, dz).
                let z = &self.coupling_solved[slot as usize];
                for pi in 0..points {
                    let mut unit = std::mem::take(&mut self.scratch.unit);
                    let interp = self.beam.interpolate(self.scratch.points[pi].arc);
                    unit.fill(0.0);
                    for i in 0..interp.count {
                        unit[interp.dofs[i]] += interp.value[i];
                    }
                    self.beam.solve(slot, &mut unit);
                    let arc = self.scratch.points[pi].arc;
                    let mut motor_accel = [0.0; 2];
                    for p in 0..2 {
                        if free[p] {
                            let sigma = self.motor_diagonal(p, cp[p], h)
                                - cp[p] * cp[p] * self.coupling_gain[slot as usize];
                            motor_accel[p] = (cp[p] * arc - cp[p] * dot(mr, &unit)) / sigma;
                        }
                    }
                    let col = &mut self.scratch.cols[pi];
                    for (p, &motor_accel) in motor_accel.iter().enumerate() {
                        let o = p * (n + 1);
                        col[o] = motor_accel;
                        let k = cp[p] * motor_accel;
                        for ((c, u), zi) in col[o + 1..o + 1 + n].iter_mut().zip(&unit).zip(z) {
                            *c = u - k * zi;
                        }
                    }
                    self.scratch.unit = unit;
                }
                for j in 0..m {
                    active[j] = true;
                }
                // Woodbury on the active columns, with an active set on the unilateral ones:
                // (A0 + B D B^T) a = R + B f0  =>  a = y - Y mu, (I + D B^T Y) mu = D B^T y,
                // y = y0 + Y f0. Everything but the final update lives in the m-dimensional space
                // of the columns: G = B^T Y from the points' plane responses, t0 = B^T y0.
                let mut plane_gram = [[[0.0; MAX_CONTACT_POINTS]; MAX_CONTACT_POINTS]; 2];
                let mut plane_y0 = [[0.0; MAX_CONTACT_POINTS]; 2];
                for pi in 0..points {
                    let it = self.beam.interpolate(self.scratch.points[pi].arc);
                    let arc = self.scratch.points[pi].arc;
                    for p in 0..2 {
                        plane_y0[p][pi] = self.plane_dot(&it, arc, p, &y0, free[p], cp[p]);
                        for pj in 0..points {
                            plane_gram[p][pi][pj] =
                                self.plane_dot(&it, arc, p, &self.scratch.cols[pj], free[p], cp[p]);
                        }
                    }
                }
                let mut gram = [[0.0; MAX_COLUMNS]; MAX_COLUMNS];
                let mut t0 = [0.0; MAX_COLUMNS];
                for i in 0..m {
                    let (ci, pi) = (&columns[i], columns[i].point);
                    t0[i] = ci.dy * plane_y0[0][pi] + ci.dz * plane_y0[1][pi];
                    for j in 0..m {
                        let (cj, pj) = (&columns[j], columns[j].point);
                        gram[i][j] = ci.dy * cj.dy * plane_gram[0][pi][pj]
                            + ci.dz * cj.dz * plane_gram[1][pi][pj];
                    }
                }
                let mut mu_active = [0.0; MAX_COLUMNS];
                for _ in 0..4 * MAX_COLUMNS {
                    let mut t = [0.0; MAX_COLUMNS];
                    for i in 0..m {
                        t[i] = t0[i]
                            + (0..m)
                                .filter(|&j| active[j])
                                .map(|j| gram[i][j] * columns[j].force0)
                                .sum::<f64>();
                    }
                    let mut idx = [0; MAX_COLUMNS];
                    let mut k_active = 0;
                    for j in (0..m).filter(|&j| active[j]) {
                        idx[k_active] = j;
                        k_active += 1;
                    }
                    let mut mat = [[0.0; MAX_COLUMNS]; MAX_COLUMNS];
                    let mut rhs = [0.0; MAX_COLUMNS];
                    for (r, &i) in idx[..k_active].iter().enumerate() {
                        let d = columns[i].weight;
                        for (c, &j) in idx[..k_active].iter().enumerate() {
                            mat[r][c] = d * gram[i][j];
                        }
                        mat[r][r] += 1.0;
                        rhs[r] = d * t[i];
                    }
                    solve_dense(&mut mat, &mut rhs, k_active);
                    mu_active = [0.0; MAX_COLUMNS];
                    for (r, &j) in idx[..k_active].iter().enumerate() {
                        mu_active[j] = rhs[r];
                    }
                    let mut changed = false;
                    for j in 0..m {
                        let b_dot_a = t[j] - (0..m).map(|k| gram[j][k] * mu_active[k]).sum::<f64>();
                        forces[j] = if active[j] {
                            columns[j].force0 - columns[j].weight * b_dot_a
                        } else {
                            0.0
                        };
                    }
                    // Friction: the regularised Coulomb law as a damper whose coefficient,
                    // mu N / max(|slip|, v_reg), is iterated with the solution's own normal force and
                    // slip, so that |friction| <= mu N holds for the step actually taken.
                    for j in 0..m {
                        if !active[j] || columns[j].unilateral {
                            continue;
                        }
                        let normal = (0..m)
                            .find(|&k| {
                                columns[k].unilateral && columns[k].point == columns[j].point
                            })
                            .map_or(0.0, |k| forces[k].max(0.0));
                        let b_dot_a = t[j] - (0..m).map(|k| gram[j][k] * mu_active[k]).sum::<f64>();
                        let slip_end = columns[j].slip + g * b_dot_a;
                        let damping = mu * normal / slip_end.abs().max(v_reg);
                        let old = columns[j].weight / g;
                        if (damping - old).abs() > 1e-6 * (damping.abs() + old.abs()) + 1e-15 {
                            columns[j].weight = damping * g;
                            columns[j].force0 = -damping * columns[j].slip;
                            changed = true;
                        }
                    }
                    for j in 0..m {
                        if active[j] && columns[j].unilateral && forces[j] < 0.0 {
                            // Separating: release the point and its friction.
                            for k in 0..m {
                                if columns[k].point == columns[j].point {
                                    active[k] = false;
                                    forces[k] = 0.0;
                                }
                            }
                            changed = true;
                        }
                    }
                    if !changed {
                        break;
                    }
                }
                // a = y0 + Y (f0 - mu) on the active columns, one pass per point.
                acc.copy_from_slice(&y0);
                for pi in 0..points {
                    let (mut cy, mut cz) = (0.0, 0.0);
                    for j in (0..m).filter(|&j| active[j] && columns[j].point == pi) {
                        let c = columns[j].force0 - mu_active[j];
                        cy += c * columns[j].dy;
                        cz += c * columns[j].dz;
                    }
                    if cy == 0.0 && cz == 0.0 {
                        continue;
                    }
                    let col = &self.scratch.cols[pi];
                    let (ay, az) = acc.split_at_mut(n + 1);
                    axpy(cy, &col[..n + 1], ay);
                    axpy(cz, &col[n + 1..], az);
                }
            }
            // Friction of the motors: stick, break away, or stop.
            let mut changed = false;
            if prescribed.is_none() {
                for p in 0..2 {
                    let o = self.block(p);
                    match modes[p] {
                        MotorMode::Prescribed(_) if self.stuck[p] && !stopping[p] => {
                            let mut contact_torque = 0.0;
                            for j in 0..m {
                                let d = if p == 0 { columns[j].dy } else { columns[j].dz };
                                contact_torque += cp[p] * columns[j].arc * d * forces[j];
                            }
                            let needed = cp[p] * dot(mr, &acc[o + 1..o + 1 + n])
                                - motor_rhs(self, p)
                                - contact_torque;
                            if needed.abs() > self.motors[p].coulomb_torque {
                                modes[p] = MotorMode::Free(
                                    self.motors[p].coulomb_torque * needed.signum(),
                                );
                                self.stuck[p] = false;
                                changed = true;
                            }
                        }
                        MotorMode::Free(friction) => {
                            let rate = rate_pred[p] + g * acc[o];
                            let before = self.theta_d[p];
                            let reversed = if before != 0.0 {
                                rate * before < 0.0
                            } else {
                                rate * friction > 0.0
                            };
                            if reversed {
                                modes[p] = MotorMode::Prescribed(-rate_pred[p] / g);
                                stopping[p] = true;
                                changed = true;
                            }
                        }
                        MotorMode::Prescribed(_) => {}
                    }
                }
            }
            if !changed {
                break;
            }
        }
        // Commit.
        for p in 0..2 {
            let o = self.block(p);
            let a = match modes[p] {
                MotorMode::Prescribed(a) => a,
                MotorMode::Free(_) => acc[o],
            };
            if prescribed.is_some() {
                self.theta[p] = theta_end[p];
                self.theta_d[p] = rate_end[p];
                self.theta_dd[p] = a;
            } else if stopping[p] || self.stuck[p] {
                self.theta[p] = theta_pred[p] + b2 * a;
                self.theta_d[p] = 0.0;
                self.theta_dd[p] = 0.0;
                self.stuck[p] = true;
            } else {
                self.theta[p] = theta_pred[p] + b2 * a;
                self.theta_d[p] = rate_pred[p] + g * a;
                self.theta_dd[p] = a;
            }
            let st = &mut self.planes[p];
            let a = &acc[o + 1..o + 1 + n];
            let (pu, pv) = (&self.scratch.pred_u[p], &self.scratch.pred_v[p]);
            for (((((q, qd), qdd), a), u), v) in
                st.q.iter_mut()
                    .zip(st.qd.iter_mut())
                    .zip(st.qdd.iter_mut())
                    .zip(a)
                    .zip(pu)
                    .zip(pv)
            {
                *q = u + b2 * a;
                *qd = v + g * a;
                *qdd = *a;
            }
        }
        // Contact forces of this substep, for the sensor and the ground truth.
        let mut touching = 0;
        for pi in 0..points {
            self.scratch.points[pi].force = 0.0;
            self.scratch.points[pi].friction_force = 0.0;
        }
        for j in 0..m {
            let pt = &mut self.scratch.points[columns[j].point];
            if columns[j].unilateral {
                pt.force = forces[j].max(0.0);
            } else {
                pt.friction_force = forces[j];
            }
        }
        for pi in 0..points {
            if self.scratch.points[pi].force > 0.0 {
                self.scratch.points.swap(touching, pi);
                touching += 1;
            }
        }
        if touching > 0 && self.active_points == 0 && self.contact_onset.is_none() {
            self.contact_onset = Some((self.tick + 1, time));
        }
        self.active_points = touching;
        self.scratch.rhs = base_rhs;
        self.scratch.sol = y0;
        self.scratch.acc = acc;
        self.scratch.columns = columns;
    }

    /// b^T v at the predicted velocities (with imposed motor rates where prescribed).
    fn column_velocity(&self, c: &Column, rate: [f64; 2], cp: [f64; 2]) -> f64 {
        let it = c.interp.expect("column has an interpolation");
        let mut s = cp[0] * c.arc * c.dy * rate[0] + cp[1] * c.arc * c.dz * rate[1];
        for i in 0..it.count {
            s += it.value[i]
                * (c.dy * self.scratch.pred_v[0][it.dofs[i]]
                    + c.dz * self.scratch.pred_v[1][it.dofs[i]]);
        }
        s
    }
}

impl<B: BeamModel> Twin<B> {
    /// Position in the world frame of the point at arc length `s` (clamped to the beam).
    pub fn point_position(&self, s: f64) -> [f64; 3] {
        let l = self.beam.length();
        let s = if s.is_finite() { s.clamp(0.0, l) } else { l };
        let (qy, qz) = (&self.planes[0].q, &self.planes[1].q);
        // Foreshortening integrated up to s (two-point Gauss per segment).
        let mut shortening = 0.0;
        let bounds = self.beam.segment_bounds();
        let gauss = [0.5 - 0.5 / 3f64.sqrt(), 0.5 + 0.5 / 3f64.sqrt()];
        for w in bounds.windows(2) {
            let (a, b) = (w[0], w[1].min(s));
            if b <= a {
                break;
            }
            for gp in gauss {
                let it = self.beam.interpolate(a + gp * (b - a));
                let (vy, vz) = (it.slope_of(qy), it.slope_of(qz));
                shortening += 0.25 * (b - a) * (vy * vy + vz * vz);
            }
        }
        let it = self.beam.interpolate(s);
        let local = Vector3::new(s - shortening, it.deflection(qy), it.deflection(qz));
        let p = frames::rotated_to_world(self.theta[0], self.theta[1]) * local;
        [p.x, p.y, p.z]
    }

    /// Close a tick: the sensor wrench from the balance of momentum, the sensor frame and the
    /// ground truth.
    fn finish_tick(&mut self, applied: [f64; 2], saturated: [bool; 2], substeps: usize) {
        let tick_s = self.config.simulation.tick_s;
        let (s2, c2) = self.attitude_sin_cos();
        let [w1, w2] = self.theta_d;
        let alpha = [
            c2 * self.theta_dd[0] - 2.0 * w1 * w2 * s2,
            self.theta_dd[1] + w1 * w1 * s2 * c2,
        ];
        let beam = &self.beam;
        let l = beam.length();
        let mass = self.config.beam.mass_kg();
        let grav = self.config.simulation.gravity_m_s2;
        // Applied loads in the rotated frame: gravity, then the contact points.
        let mut f_ext = Vector3::new(-mass * grav * s2, 0.0, -mass * grav * c2);
        let mut moment = [0.0, -mass * grav * c2 * l / 2.0];
        let mut torsion = 0.0;
        let mut contact = ContactTruth {
            object: -1,
            ..Default::default()
        };
        let mut best = 0.0;
        let r = frames::rotated_to_world_trig(self.theta[0].sin_cos(), (s2, c2));
        for pt in &self.scratch.points[..self.active_points] {
            let f = pt.force * pt.normal + pt.friction_force * pt.tangent;
            f_ext += f;
            moment[0] += pt.arc * f.y;
            moment[1] += pt.arc * f.z;
            torsion += pt.position.cross(&f).x;
            if pt.force > best {
                best = pt.force;
                let pw = r * pt.position;
                contact.object = pt.object as i64;
                contact.arc_length_m = pt.arc;
                contact.point_m = [pw.x, pw.y, pw.z];
            }
        }
        if self.active_points > 0 {
            let fw = r * (f_ext - Vector3::new(-mass * grav * s2, 0.0, -mass * grav * c2));
            contact.active = true;
            contact.points = self.active_points;
            contact.force_n = [fw.x, fw.y, fw.z];
            contact.onset_tick = self.contact_onset.map(|o| o.0);
            contact.onset_time_s = self.contact_onset.map(|o| o.1);
        } else {
            self.contact_onset = None;
        }
        let (mr, mt) = (beam.rigid_coupling(), beam.translation_coupling());
        let (jb, s1) = (beam.rigid_inertia(), beam.first_moment());
        let (ay, az) = (&self.planes[0].qdd, &self.planes[1].qdd);
        // Base on beam: torque about Z' (Gamma_1) and about -Y' (Gamma_2), and force.
        let gamma1 = dot(mr, ay) + jb * alpha[0] - moment[0];
        let gamma2 = dot(mr, az) + jb * alpha[1] - moment[1];
        let force_y = dot(mt, ay) + s1 * alpha[0] - f_ext.y;
        let force_z = dot(mt, az) + s1 * alpha[1] - f_ext.z;
        let force_x = -s1 * (w1 * w1 * c2 * c2 + w2 * w2) - f_ext.x;
        // The sensor reads the beam's wrench on it: the opposite of base-on-beam.
        let wrench = Wrench {
            force_n: [-force_x, -force_y, -force_z],
            torque_nm: [torsion, gamma2, -gamma1],
        };
        let tip_interp = self.tip;
        let (qy, qz) = (&self.planes[0].q, &self.planes[1].q);
        let tip_local = Vector3::new(
            l - beam.foreshortening(qy, qz),
            tip_interp.deflection(qy),
            tip_interp.deflection(qz),
        );
        let tip_v = r * tip_local;
        let tip = [tip_v.x, tip_v.y, tip_v.z];
        let (phi1, phi2) = frames::spherical_angles(&tip_v);
        self.truth = GroundTruth {
            tick: self.tick,
            time_s: self.tick as f64 * tick_s,
            theta_rad: self.theta,
            theta_rate_rad_s: self.theta_d,
            theta_accel_rad_s2: self.theta_dd,
            coupling_torque_nm: [gamma1, gamma2],
            wrench,
            tip_position_m: tip,
            tip_angles_rad: [phi1, phi2],
            tip_deflection_m: [
                tip_interp.deflection(&self.planes[0].q),
                tip_interp.deflection(&self.planes[1].q),
            ],
            voltage_v: applied,
            voltage_saturated: saturated,
            motor_stuck: self.stuck,
            substeps,
            contact,
        };
        let (measured, wrench_saturated) = self.sensors.measure(&wrench);
        let limits = |i: usize| {
            (
                self.theta[i] <= self.motors[i].limits[0],
                self.theta[i] >= self.motors[i].limits[1],
            )
        };
        let (az_min, az_max) = limits(0);
        let (at_min, at_max) = limits(1);
        self.frame = SensorFrame {
            tick: self.tick,
            time_s: self.tick as f64 * tick_s,
            encoder_rad: self.sensors.encoders(self.theta),
            wrench: measured,
            limit_switches: LimitSwitches {
                azimuth_min: az_min,
                azimuth_max: az_max,
                attitude_min: at_min,
                attitude_max: at_max,
            },
            wrench_saturated,
        };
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
        self.advance(Drive::Voltage(command.voltage_v))
            .map_err(|e| HardwareError::Device(e.to_string()))
    }

    fn stop_motors(&mut self) -> Result<(), HardwareError> {
        self.advance(Drive::Voltage([0.0; 2]))
            .map_err(|e| HardwareError::Device(e.to_string()))
    }

    fn tick_s(&self) -> f64 {
        self.config.simulation.tick_s
    }
}
