//! The exploration task of section 6.4 of the paper: tap an object at regular heights and map
//! its profile. A state machine stepped once per tick, inside the control loop:
//!
//! ```text
//! position -> settle -> [arm -> approach -> press -> hold -> release -> retract -> step up]
//!                        x points -> done    (any phase -> abort -> stopped on a stop)
//! ```
//!
//! - position / settle: move to the start pose (`start_azimuth_rad`, `first_attitude_rad`) and
//!   rest there.
//! - arm: the detectors restart on the current sample ([`TaskOutput::resync_detector`]): the
//!   residual detectors' observer is the beam's open-loop model driven by the motor angle, and
//!   a contact holds the beam where the model lets it swing, so after a contact the model rings
//!   on for seconds at its own damping (sigma = 0.15 1/s) and its residual (0.01-0.015 N m)
//!   would keep r and dr from re-arming and mask the next contact. The task then waits until
//!   the watched detector is armed; one that does not arm within `arm_timeout_s` stops the
//!   task, since an approach it cannot stop is unsafe. (The default detector is ds, which
//!   needs no observer; Table 9 puts it within a millisecond of dr.)
//! - approach: a sweep in azimuth at the current attitude toward `end_azimuth_rad`, under the
//!   configured control mode. A detection stops it. Reaching the end untouched and waiting
//!   `approach_timeout_s` more is a clean time-out: the height is recorded as missed and the
//!   task goes on.
//! - press: on a detection the control switches to the motor loops, whatever the mode (the
//!   outer loop would read the contact's torque as vibration and back away from the object),
//!   the reference jumps to where the tip touched (a decelerating beam leads its motor: eq. 19,
//!   read before the contact as for the contacted point below) and
//!   turns on at `press_rate_rad_s` until the contact's torque (the smoothed torque of the
//!   deflection bound below) exceeds `press_torque_nm`, or eq. (18) on a window's mean wrench
//!   implies a deflection at the contact above `press_max_deflection`. A press that turns `max_press_rad` without either has lost the object.
//! - hold: `hold_settle_s` for the impact's vibration to fade, then `hold_average_s` of wrench
//!   averaged (the sensor's noise of 0.015 N per sample is larger than a sample's worth of the
//!   contact force of this slender beam); eq. (18) on the mean gives the contact's arc length
//!   x_c. The contacted point is the beam's point at x_c as the position estimator (eq. 19
//!   carried to x_c, eq. 14) saw it [`DETECTION_LOOKBACK_S`] before the detection: where the
//!   beam was when it touched, before the contact's torque reached the sample (the attitude
//!   plane's torque averaged over the [`ATTITUDE_AVERAGE_TICKS`] up to it).
//! - release: still on the motor loops, the tip turns back, as slowly as it pressed, to where
//!   it touched: the beam unloads quasi-statically and leaves the contact with little energy
//!   stored (a pressed beam let go at once springs off by as much as it was deflected).
//! - retract: back to the start azimuth under the configured mode.
//! - step up: to the attitude where the contact, at `aim_arc_m` when the object's distance was
//!   measured before, else at the mean x_c of the confident taps so far (the beam's length
//!   before there is one), lies `k height_step_m` above the first tap's:
//!   sin theta2_k = sin theta2_0 + k height_step_m / x_c. The mean, and aimed from the first
//!   height rather than stepped from the last: a short reading's x_c carries the noise of its
//!   few samples (centimetres), which stepping from each last reading would add up over the
//!   taps, and the surface's distance along the beam changes far less than that.
//!
//! Touch taps (`tapping = "touch"`, fast tapping): no press, hold or release. The approach
//! stops when the dynamic observer's innovations (what its free beam cannot explain) exceed
//! [`TOUCH_CHI_SQUARE`] on [`TOUCH_CONFIRM_TICKS`] ticks in a row; the contacted point is the
//! observer's beam at `aim_arc_m` (the object's measured distance; the tip without one, not
//! confident) [`DETECTION_LOOKBACK_S`] before the detection; the retract starts at once and
//! steps to the next height in the same move, the observer holding the pinned shape until the
//! beam is [`TOUCH_CLEAR_RAD`] clear of the object; the next approach waits until the
//! observer has settled ([`SETTLED_UNCERTAINTY_RATIO`]) and its innovations have been quiet for
//! [`QUIET_S`]: the rate is what the beam's damping and the observer's recovery allow.
//!
//! Safety, every tick: the deflection that the contact and the motion cause (gravity's static
//! sag, known and corrected by eq. 13, is not counted) is bounded from above by the coupling
//! torques, gravity's removed, through the lumped coefficient l^2 / (3 EI): no single static
//! load, wherever it acts, gives a larger tip deflection per unit of base torque, and the first
//! mode gives less. Beyond `max_deflection` of the length the task stops: it releases a contact
//! (as above), backs away to the start azimuth and ends. [`ExplorationTask::stop`] (an
//! operator's stop) does the same; a sensor sample that is not finite holds the reference and
//! ends the task (the controller then faults and cuts the motors).
//!
//! Everything the task keeps is sized at construction: a step does not allocate.

pub mod profile;

use crate::config::ConfigError;
use crate::config::{Config, ControlMode, ExplorationConfig, Goal, Tapping};
use crate::estimation::contact::{ContactPoint, DetectorOutput, contact_point};
use crate::estimation::observer::{ModalShapes, ObserverError, ObserverOutput};
use crate::estimation::position::{BeamPositionEstimator, EstimatorError};
use crate::estimation::wrench_contact::{
    BeamForWrench, CannotTell, WrenchContact, WrenchNoise, locate_contact,
};
use crate::perception::recognizer::transit;
use crate::perception::{Approach, Recognizer, TapGeometry};
use crate::trajectory::{JointMove, ReferenceSample};

/// Why the exploration task could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExplorationError {
    #[error("exploration task: {0}")]
    Config(#[from] ConfigError),
    #[error("exploration task: {0}")]
    Estimator(#[from] EstimatorError),
    #[error("exploration task: {0}")]
    Observer(#[from] ObserverError),
}

/// A touch tap is detected when the observer's innovations (what the free beam's model cannot
/// explain) exceed this chi-square over both planes on [`TOUCH_CONFIRM_TICKS`] ticks in a row.
/// Calibrated by the paper's rule for its thresholds (section 5.2: the largest value over free
/// movements under complete control, plus 50 %), on the normalised innovation: over the fast
/// taps' free approaches on the laboratory profile (3 runs, 24,000 ticks) its largest value was
/// 4.8 standard deviations (chi-square 23.5; its mean is 2.0, the filter is consistent), plus
/// 50 % is 7.3. A contact at 1 rad/s, 0.74 m out, reaches it within a few milliseconds of where
/// 3.7 would (its torque grows by 0.3 N m/s).
pub const TOUCH_CHI_SQUARE: f64 = 7.3 * 7.3;
pub const TOUCH_CONFIRM_TICKS: u64 = 3;

/// After a touch the beam is taken to touch until the retract is this far behind where the
/// contact began (rad; 7 mm at 0.74 m): the observer holds the pinned shape meanwhile, and its
/// modes restart, uncertain, once the beam is clear.
pub const TOUCH_CLEAR_RAD: f64 = 0.01;

/// A touch tap's next approach waits until the innovations have stayed under the touch
/// threshold, and the observer's uncertainty within [`SETTLED_UNCERTAINTY_RATIO`] of its steady
/// state's, this long (s): two periods of the third mode (289 rad/s).
pub const QUIET_S: f64 = 0.045;
/// The observer has settled after a contact when its covariance's trace is within this factor
/// of its steady state's (the contact's end multiplies it by thousands).
pub const SETTLED_UNCERTAINTY_RATIO: f64 = 2.0;

/// The located contact is confident when its arc length's standard deviation is below this
/// fraction of the beam's length (2 cm on the paper's beam; the 3 s hold gives about 1 cm).
pub const LOCATED_MAX_STD_FRACTION: f64 = 0.02;

/// Time constant of each of the two lags that smooth the deflection bound (s). The bound's
/// coefficient holds for static loads and the first mode; an impact rings the higher modes,
/// whose base torque per unit of deflection is many times the first mode's (mode 2: 6x), and
/// would trip the limit on a deflection that is not there. Two 12 ms lags (-3 dB at about
/// 50 rad/s, between modes 1 and 2) remove them and delay a slow press's bound by about 25 ms,
/// less than the bound's margin over the true static deflection (15 % and more).
pub const DEFLECTION_FILTER_S: f64 = 0.012;

/// Ticks before a detection over which the attitude plane's coupling torque is averaged for
/// the contacted point's height: one sample of the sensor's torque noise (0.4 mN m) is 0.8 mm
/// of deflection at x = 0.74 m, 16 samples a quarter of it, and the attitude plane's first mode
/// (2.6 Hz) barely moves in 16 ms.
pub const ATTITUDE_AVERAGE_TICKS: usize = 16;

/// How far before a detection the beam is read for the contacted point (s). The detectors see
/// the torque through F(s) = 1 / (1 + 0.004 s)^2, two 4 ms lags that delay a change by about
/// 8 ms, and fire 5-8 ms after the contact (Table 9: 7 ms): at the detection the sample already
/// holds the contact's torque, which eq. (19) would read as deflection (10 mN m is about 36 mm
/// at the tip). 8 ms before it the beam was still free, at most a few milliseconds of the
/// approach short of the contact.
pub const DETECTION_LOOKBACK_S: f64 = 0.008;

/// Where the task is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Phase {
    #[default]
    Position,
    Settle,
    Arm,
    Approach,
    Press,
    Hold,
    Release,
    Retract,
    StepUp,
    /// Backing away after a stop, on the motor loops.
    Abort,
    Done,
    Stopped,
    /// Moving to the next approach's start (recognition: over the object to its other side).
    Transit,
}

impl Phase {
    /// A stable small integer for logs and arrays.
    pub fn code(self) -> i64 {
        self as i64
    }
    pub fn name(self) -> &'static str {
        match self {
            Phase::Position => "position",
            Phase::Settle => "settle",
            Phase::Arm => "arm",
            Phase::Approach => "approach",
            Phase::Press => "press",
            Phase::Hold => "hold",
            Phase::Release => "release",
            Phase::Retract => "retract",
            Phase::StepUp => "step_up",
            Phase::Abort => "abort",
            Phase::Done => "done",
            Phase::Stopped => "stopped",
            Phase::Transit => "transit",
        }
    }
    /// Every phase, in code order.
    pub const ALL: [Phase; 13] = [
        Phase::Position,
        Phase::Settle,
        Phase::Arm,
        Phase::Approach,
        Phase::Press,
        Phase::Hold,
        Phase::Release,
        Phase::Retract,
        Phase::StepUp,
        Phase::Abort,
        Phase::Done,
        Phase::Stopped,
        Phase::Transit,
    ];
}

/// Why the task stopped before its plan was done.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The beam's deflection went beyond `max_deflection` of its length.
    DeflectionLimit,
    /// [`ExplorationTask::stop`].
    Operator,
    /// [`ExplorationTask::safety_stop`]: the runtime's safety monitor.
    Safety,
    /// A sensor sample was not finite.
    SensorFault,
    /// The controller faulted (it commands zero volts).
    ControllerFault,
    /// The watched detector did not re-arm within `arm_timeout_s`.
    DetectorNotArmed,
}

impl StopReason {
    pub fn name(self) -> &'static str {
        match self {
            StopReason::DeflectionLimit => "deflection_limit",
            StopReason::Operator => "operator",
            StopReason::Safety => "safety",
            StopReason::SensorFault => "sensor_fault",
            StopReason::ControllerFault => "controller_fault",
            StopReason::DetectorNotArmed => "detector_not_armed",
        }
    }
}

/// How a tap ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TapOutcome {
    /// Touched, pressed and measured.
    Touched,
    /// Detected, but the press turned `max_press_rad` without finding the force (the beam
    /// slid off, or the detection was false).
    Lost,
}

/// A tap that touched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactedPoint {
    /// Which height of the plan (0 first).
    pub index: usize,
    pub outcome: TapOutcome,
    pub detection_tick: u64,
    /// Motor angles at the detection (rad).
    pub motor_angles_rad: [f64; 2],
    /// Eq. (18) on the hold's mean wrench (NaN when the force was too small to read).
    pub contact: ContactPoint,
    /// The same mean wrench read with the beam's deflection, robust to friction along the rod
    /// (`estimation::wrench_contact`); None for a tap without a hold.
    pub located: Option<WrenchContact>,
    /// The contacted point in the world frame (m): the estimated beam point at x_c at the
    /// detection tick (NaN without a readable x_c on the beam).
    pub position_m: [f64; 3],
    /// The approach that made the tap (joint space).
    pub approach: Approach,
}

/// What happened at a tick, besides the reference.
// A tap is the large variant (its approach and readings); boxing it would allocate on the
// tick path, and the event is copied once a tick at most.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TaskEvent {
    Tapped(ContactedPoint),
    /// The approach at this height ended untouched.
    Missed {
        index: usize,
    },
    Stopped(StopReason),
    Done,
}

/// What the task reads at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TaskInput {
    pub tick: u64,
    /// Motor angles, beam side (rad).
    pub encoder_rad: [f64; 2],
    /// Coupling torques Gamma_1, Gamma_2 (N m, signed as `frames`).
    pub coupling_torque_nm: [f64; 2],
    /// The sensor's torque and force in X', Y', Z'.
    pub torque_nm: [f64; 3],
    pub force_n: [f64; 3],
    /// The detectors' output at this tick.
    pub detection: DetectorOutput,
    /// The [`DeflectionBound`] at this tick (m), computed once by the engine.
    pub deflection_bound_m: f64,
    /// The dynamic observer at this tick.
    pub observed: ObserverOutput,
}

/// What the task commands at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskOutput {
    /// The tip reference phi* (azimuth, attitude) and its derivatives.
    pub reference: [ReferenceSample; 2],
    pub mode: ControlMode,
    pub phase: Phase,
    /// The task's conservative estimate of the beam's deflection (m).
    pub deflection_bound_m: f64,
    /// Restart the contact detectors on this tick's sample (see the module's docs).
    pub resync_detector: bool,
    pub event: Option<TaskEvent>,
}

/// Running sums of a window of wrench samples.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct WrenchMean {
    torque: [f64; 3],
    force: [f64; 3],
    attitude: f64,
    samples: u64,
}

impl WrenchMean {
    fn add(&mut self, input: &TaskInput) {
        for i in 0..3 {
            self.torque[i] += input.torque_nm[i];
            self.force[i] += input.force_n[i];
        }
        self.attitude += input.encoder_rad[1];
        self.samples += 1;
    }
    fn mean(&self) -> ([f64; 3], [f64; 3], f64) {
        let n = self.samples.max(1) as f64;
        (
            self.torque.map(|t| t / n),
            self.force.map(|f| f / n),
            self.attitude / n,
        )
    }
}

/// A reference that is either a planned move or a press at a constant rate.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Motion {
    Move(JointMove),
    Ramp {
        start: [f64; 2],
        rate: [f64; 2],
        start_s: f64,
    },
}

impl Motion {
    fn sample(&self, t: f64) -> [ReferenceSample; 2] {
        match *self {
            Motion::Move(m) => m.sample(t),
            Motion::Ramp {
                start,
                rate,
                start_s,
            } => {
                let dt = (t - start_s).max(0.0);
                [0, 1].map(|i| ReferenceSample {
                    position: start[i] + rate[i] * dt,
                    velocity: rate[i],
                    ..Default::default()
                })
            }
        }
    }
    fn still(at: [f64; 2], t: f64) -> Self {
        Motion::Move(JointMove::new(at, at, 1.0, t).expect("finite pose"))
    }
}

/// The attitude at which the point `arc_m` along a straight beam lies `index` height steps above
/// where it lay at `first_rad`: sin theta_k = sin theta_0 + k h / x (the step up of the module's
/// docs). Kept below 80 degrees.
pub fn aimed_attitude_rad(first_rad: f64, index: usize, height_step_m: f64, arc_m: f64) -> f64 {
    let rise = index as f64 * height_step_m / arc_m;
    (first_rad.sin() + rise).clamp(-0.98, 0.98).asin()
}

/// The task's conservative, smoothed bound of the deflection that contact and motion cause
/// (see the module's docs); the runtime's safety monitor uses the same one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeflectionBound {
    /// l^2 / (3 EI) (m/(N m)) and m g l / 2 (N m).
    lumped_coefficient: f64,
    gravity_torque_nm: f64,
    filter: [[f64; 2]; 2],
    started: bool,
    gain: f64,
}

impl DeflectionBound {
    pub fn new(config: &Config) -> Self {
        let b = &config.beam;
        let l = b.length_m;
        Self {
            lumped_coefficient: l * l / (3.0 * b.flexural_rigidity()),
            gravity_torque_nm: b.weight_moment_nm(config.simulation.gravity_m_s2),
            filter: [[0.0; 2]; 2],
            started: false,
            gain: 1.0 - (-config.simulation.tick_s / DEFLECTION_FILTER_S).exp(),
        }
    }
    /// l^2 / (3 EI): the bound per N m of torque.
    pub fn coefficient(&self) -> f64 {
        self.lumped_coefficient
    }
    /// The bound at this tick (m), from the motor attitude and the coupling torques; NaN for
    /// a sample that is not finite, which leaves the filter as it was.
    pub fn update(&mut self, attitude_rad: f64, coupling_torque_nm: [f64; 2]) -> f64 {
        if !(attitude_rad.is_finite() && coupling_torque_nm.iter().all(|x| x.is_finite())) {
            return f64::NAN;
        }
        let c2 = attitude_rad.cos();
        let raw = [
            self.lumped_coefficient * coupling_torque_nm[0],
            self.lumped_coefficient * (coupling_torque_nm[1] - self.gravity_torque_nm * c2),
        ];
        if !self.started {
            self.filter = [raw, raw];
            self.started = true;
        }
        let a = self.gain;
        for i in 0..2 {
            self.filter[0][i] += a * (raw[i] - self.filter[0][i]);
            self.filter[1][i] += a * (self.filter[0][i] - self.filter[1][i]);
        }
        let [w1, w2] = self.filter[1];
        (w1 * w1 + w2 * w2).sqrt()
    }
}

/// The beam's numbers eq. (18) and the press need.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BeamNumbers {
    /// l^2 / (3 EI): the deflection bound per N m of torque.
    lumped_coefficient: f64,
    mass_kg: f64,
    length_m: f64,
    flexural_rigidity_nm2: f64,
    gravity_m_s2: f64,
}

/// The exploration task.
#[derive(Debug, Clone, PartialEq)]
pub struct ExplorationTask {
    plan: ExplorationConfig,
    /// The mode approaches, retracts and steps run under.
    mode: ControlMode,
    beam: BeamNumbers,
    estimator: BeamPositionEstimator,
    /// The sensor's noise per sample, for the located contact's confidence.
    wrench_noise: WrenchNoise,
    /// The ticks the observer has been quiet in an arm, and has not explained the beam in an
    /// approach (touch taps).
    quiet_ticks: u64,
    touch_ticks: u64,
    /// The observer's shapes, to read a touched point from its state.
    shapes: ModalShapes,
    tick_s: f64,
    phase: Phase,
    phase_start_tick: u64,
    motion: Motion,
    /// The sweep's sign: +1 toward larger azimuths.
    direction: f64,
    /// The approach being made (the profile's: across at the current height's attitude).
    approach: Approach,
    /// The recogniser (`exploration.goal = "recognize"`), which plans the approaches.
    recognizer: Option<Box<Recognizer>>,
    /// The legs of a transit and the one being moved.
    transit: [Option<Approach>; 3],
    transit_leg: usize,
    /// The dynamic observer's beam at the detection's lookback (the recogniser's tap line).
    detection_observed: Option<ObserverOutput>,
    /// Overloads a recognition backed off from ([`Self::overloads`]).
    overloads: u32,
    /// The largest contact torque of the current press (N m).
    press_peak_torque_nm: f64,

    /// Plan position: the current height's index and its attitude.
    index: usize,
    attitude_rad: f64,
    /// The sum and count of the confident x_c so far (m), whose mean aims the step up.
    arc_sum_m: f64,
    arc_count: u32,
    /// The detection being measured.
    detection: Option<(u64, [f64; 2], [f64; 2])>,
    /// The latest confident x_c of the contact being pressed (m).
    contact_reading_m: Option<f64>,
    /// After a touch: the azimuth the retract must pass for the beam to be clear of the object
    /// (the contact's start, less [`TOUCH_CLEAR_RAD`]).
    touch_clear_rad: Option<f64>,
    /// A stop was decided while in contact: the release ends in the abort's retract.
    aborting: bool,
    resync_requested: bool,
    last_deflection_bound_m: f64,
    press_start: [f64; 2],
    window: WrenchMean,
    window_ticks: u64,
    /// The last samples' encoder angles and coupling torques, a ring sized at construction for
    /// the lookback and the attitude average before it.
    recent: Vec<([f64; 2], [f64; 2])>,
    /// The observer's outputs of the same ticks.
    recent_observed: Vec<ObserverOutput>,
    recent_seen: usize,
    lookback_ticks: usize,
    points: Vec<ContactedPoint>,
    missed: Vec<usize>,
    stop_reason: Option<StopReason>,
    stop_requested: Option<StopReason>,
    started: bool,
    last_reference: [ReferenceSample; 2],
}

impl ExplorationTask {
    /// The task of `config.exploration`, moving under `config.control.mode`.
    pub fn new(config: &Config) -> Result<Self, ExplorationError> {
        config.validate()?;
        let estimator = BeamPositionEstimator::from_config(config)?;
        let b = &config.beam;
        let (l, ei, g) = (
            b.length_m,
            b.flexural_rigidity(),
            config.simulation.gravity_m_s2,
        );
        let plan = config.exploration;
        let tick_s = config.simulation.tick_s;
        // The tick is validated (positive, at least a microsecond): the count is small.
        let lookback_ticks = (DETECTION_LOOKBACK_S / tick_s).round() as usize;
        let recognizer = match plan.goal {
            Goal::Profile => None,
            Goal::Recognize => Some(Box::new(Recognizer::new(config)?)),
        };
        let approach = match &recognizer {
            Some(r) => r.next_approach().unwrap_or(Approach {
                start: [plan.start_azimuth_rad, plan.first_attitude_rad],
                end: [plan.end_azimuth_rad, plan.first_attitude_rad],
            }),
            None => Approach {
                start: [plan.start_azimuth_rad, plan.first_attitude_rad],
                end: [plan.end_azimuth_rad, plan.first_attitude_rad],
            },
        };
        let points = match plan.goal {
            Goal::Profile => plan.points,
            Goal::Recognize => config.recognition.max_taps + 64,
        };
        Ok(Self {
            mode: config.control.mode,
            beam: BeamNumbers {
                lumped_coefficient: l * l / (3.0 * ei),
                mass_kg: b.mass_kg(),
                length_m: l,
                flexural_rigidity_nm2: ei,
                gravity_m_s2: g,
            },
            estimator,
            wrench_noise: WrenchNoise::per_sample(config),
            quiet_ticks: 0,
            touch_ticks: 0,
            shapes: ModalShapes::new(config)?,
            tick_s,
            phase: Phase::Position,
            phase_start_tick: 0,
            motion: Motion::still(approach.start, 0.0),
            direction: (approach.end[0] - approach.start[0]).signum(),
            approach,
            recognizer,
            transit: [None; 3],
            transit_leg: 0,
            detection_observed: None,
            overloads: 0,
            press_peak_torque_nm: 0.0,

            index: 0,
            attitude_rad: plan.first_attitude_rad,
            arc_sum_m: 0.0,
            arc_count: 0,
            detection: None,
            contact_reading_m: None,
            touch_clear_rad: None,
            aborting: false,
            resync_requested: false,
            last_deflection_bound_m: 0.0,
            press_start: [0.0; 2],
            window: WrenchMean::default(),
            window_ticks: ((plan.guard_window_s / tick_s).round() as u64).max(1),
            recent: vec![([0.0; 2], [0.0; 2]); lookback_ticks + ATTITUDE_AVERAGE_TICKS],
            recent_observed: vec![
                ObserverOutput::default();
                lookback_ticks + ATTITUDE_AVERAGE_TICKS
            ],
            recent_seen: 0,
            lookback_ticks,
            points: Vec::with_capacity(points),
            missed: Vec::with_capacity(points),
            stop_reason: None,
            stop_requested: None,
            started: false,
            last_reference: Default::default(),
            plan,
        })
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }
    /// The taps so far, in order.
    pub fn points(&self) -> &[ContactedPoint] {
        &self.points
    }
    /// Plan indices whose approach timed out.
    pub fn missed(&self) -> &[usize] {
        &self.missed
    }
    pub fn stop_reason(&self) -> Option<StopReason> {
        self.stop_reason
    }
    pub fn is_finished(&self) -> bool {
        matches!(self.phase, Phase::Done | Phase::Stopped)
    }
    pub fn plan(&self) -> &ExplorationConfig {
        &self.plan
    }
    /// The sweep's direction: +1 toward larger azimuths, -1 toward smaller.
    pub fn sweep_direction(&self) -> f64 {
        self.direction
    }
    /// The recogniser, when the task's goal is to recognise the object.
    pub fn recognizer(&self) -> Option<&Recognizer> {
        self.recognizer.as_deref()
    }
    /// The approach being made.
    pub fn approach(&self) -> Approach {
        self.approach
    }

    /// Where along the beam the contact being pressed is (m), while the task presses, holds or
    /// releases one: the latest confident reading of this contact, else the object's measured
    /// distance (`aim_arc_m`), else the mean of the taps so far (the beam's length before any).
    pub fn contact_arc_m(&self) -> Option<f64> {
        if self.touch_clear_rad.is_some() {
            return Some(self.plan.aim_arc_m.unwrap_or(self.beam.length_m));
        }
        matches!(self.phase, Phase::Press | Phase::Hold | Phase::Release).then(|| {
            self.contact_reading_m
                .or(self.plan.aim_arc_m)
                .unwrap_or(self.mean_arc_m())
        })
    }

    /// An operator's stop: at the next tick the task backs away and ends.
    pub fn stop(&mut self) {
        self.stop_requested.get_or_insert(StopReason::Operator);
    }

    /// The runtime's safety monitor saw a fault whose reaction is to retract: as [`Self::stop`].
    pub fn safety_stop(&mut self) {
        self.stop_requested.get_or_insert(StopReason::Safety);
    }

    /// The controller faulted: the task ends where it is.
    pub fn controller_fault(&mut self, tick: u64) {
        if !self.is_finished() {
            self.stop_reason = Some(StopReason::ControllerFault);
            self.enter(Phase::Stopped, tick);
        }
    }

    fn t(&self, tick: u64) -> f64 {
        tick as f64 * self.tick_s
    }

    fn elapsed_s(&self, tick: u64) -> f64 {
        tick.saturating_sub(self.phase_start_tick) as f64 * self.tick_s
    }

    fn enter(&mut self, phase: Phase, tick: u64) {
        self.phase = phase;
        self.phase_start_tick = tick;
    }

    fn move_to(&mut self, target: [f64; 2], duration_s: f64, tick: u64) {
        let from = [
            self.last_reference[0].position,
            self.last_reference[1].position,
        ];
        self.motion = Motion::Move(
            JointMove::new(from, target, duration_s, self.t(tick))
                .unwrap_or_else(|_| JointMove::new(from, from, 1.0, 0.0).expect("finite pose")),
        );
    }

    fn input_is_finite(input: &TaskInput) -> bool {
        input
            .encoder_rad
            .iter()
            .chain(&input.coupling_torque_nm)
            .chain(&input.torque_nm)
            .chain(&input.force_n)
            .all(|x| x.is_finite())
    }

    /// A recognition's overload in an approach, a press or a hold: the beam is taken off the
    /// object (released, or retracted along the approach it came by) and the recognition goes on
    /// with its next approach, the tap counted as lost. Anywhere else it stops the task.
    fn can_back_off(&self) -> bool {
        matches!(self.phase, Phase::Approach | Phase::Press | Phase::Hold)
    }

    fn back_off(&mut self, tick: u64) -> Option<TaskEvent> {
        self.overloads += 1;
        let index = self.index;
        if let Some(r) = self.recognizer.as_mut() {
            r.record(self.approach, None);
        }
        if matches!(self.phase, Phase::Press | Phase::Hold) {
            self.start_release(tick);
        } else {
            self.start_retract(tick);
        }
        Some(TaskEvent::Missed { index })
    }

    /// Overloads a recognition backed off from.
    pub fn overloads(&self) -> u32 {
        self.overloads
    }

    fn begin_abort(&mut self, reason: StopReason, tick: u64) -> Option<TaskEvent> {
        self.stop_reason = Some(reason);
        if matches!(self.phase, Phase::Press | Phase::Hold) {
            self.aborting = true;
            self.start_release(tick);
            return Some(TaskEvent::Stopped(reason));
        }
        if self.phase == Phase::Release {
            self.aborting = true;
            return Some(TaskEvent::Stopped(reason));
        }
        self.enter(Phase::Abort, tick);
        let pose = self.abort_pose();
        self.move_to(pose, self.plan.retract_duration_s, tick);
        Some(TaskEvent::Stopped(reason))
    }

    /// Where a stop backs away to: the profile's start azimuth at the attitude the beam is at,
    /// or the recognition's current approach's start (free: the beam came from there).
    fn abort_pose(&self) -> [f64; 2] {
        match self.recognizer {
            Some(_) => self.approach.start,
            None => [self.plan.start_azimuth_rad, self.last_reference[1].position],
        }
    }

    /// A move's duration: the profile's configured one, or the recognition's speed over the
    /// move's length (at least `floor_s`).
    fn duration_s(&self, configured_s: f64, from: [f64; 2], to: [f64; 2], floor_s: f64) -> f64 {
        match &self.recognizer {
            None => configured_s,
            Some(r) => {
                let length = (to[0] - from[0]).hypot(to[1] - from[1]);
                (length / r.config().speed_rad_s).max(floor_s)
            }
        }
    }

    /// The approach's duration: the profile's, or the recognition's speed over its length.
    fn approach_duration_s(&self) -> f64 {
        let a = self.approach;
        self.duration_s(self.plan.approach_duration_s, a.start, a.end, 0.2)
    }

    /// `pose` moved onto the approach's line (the press runs along it); exact on an axis the
    /// line does not move along.
    fn on_line(&self, pose: [f64; 2]) -> [f64; 2] {
        let d = self.approach.direction();
        let a = self.approach.start;
        let s = (pose[0] - a[0]) * d[0] + (pose[1] - a[1]) * d[1];
        [0, 1].map(|i| {
            if d[i] == 0.0 {
                a[i]
            } else if d[1 - i] == 0.0 {
                pose[i]
            } else {
                a[i] + s * d[i]
            }
        })
    }

    /// The contact's torque and implied deflection from a window's mean wrench.
    fn read_contact(&self, window: &WrenchMean) -> Option<ContactPoint> {
        let (t, f, attitude) = window.mean();
        let b = &self.beam;
        contact_point(
            t,
            f,
            attitude,
            (
                b.mass_kg,
                b.length_m,
                b.flexural_rigidity_nm2,
                b.gravity_m_s2,
            ),
            self.plan.min_force_n,
        )
    }

    /// The window's mean wrench read with the beam's deflection
    /// ([`crate::estimation::wrench_contact`]), confident within 2 % of the length.
    fn locate(&self, window: &WrenchMean) -> Option<WrenchContact> {
        let (t, f, attitude) = window.mean();
        let b = &self.beam;
        locate_contact(
            t,
            f,
            attitude,
            BeamForWrench {
                mass_kg: b.mass_kg,
                length_m: b.length_m,
                flexural_rigidity_nm2: b.flexural_rigidity_nm2,
                gravity_m_s2: b.gravity_m_s2,
            },
            self.wrench_noise.averaged(window.samples),
            self.plan.min_force_n,
            LOCATED_MAX_STD_FRACTION * b.length_m,
        )
    }

    fn enter_arm(&mut self, tick: u64) {
        self.enter(Phase::Arm, tick);
        self.touch_clear_rad = None;
        self.quiet_ticks = 0;
        self.touch_ticks = 0;
        self.resync_requested = true;
    }

    /// Turn back to where the tip touched, at about the press's rate.
    fn start_release(&mut self, tick: u64) {
        self.enter(Phase::Release, tick);
        let turned = (self.last_reference[0].position - self.press_start[0])
            .hypot(self.last_reference[1].position - self.press_start[1]);
        // A degree-9 move's mean rate is half its peak: twice the press's time keeps the peak
        // near the press's rate.
        let duration = (2.0 * turned / self.plan.press_rate_rad_s).max(0.05);
        self.move_to(self.press_start, duration, tick);
    }

    fn start_retract(&mut self, tick: u64) {
        self.enter(Phase::Retract, tick);
        let target = self.approach.start;
        let here = [
            self.last_reference[0].position,
            self.last_reference[1].position,
        ];
        let duration = self.duration_s(self.plan.retract_duration_s, here, target, 0.2);
        self.move_to(target, duration, tick);
    }

    /// After a recognition's retract, once the recogniser has chosen: the transit to the next
    /// approach's start, or the end.
    fn next_approach_or_done(&mut self, tick: u64) -> Option<TaskEvent> {
        let r = self.recognizer.as_ref()?;
        if !r.is_ready() {
            return None;
        }
        let Some(next) = r.next_approach() else {
            self.enter(Phase::Done, tick);
            return Some(TaskEvent::Done);
        };
        let anchor = r.anchor_azimuth_rad();
        let transit_rad = r.config().transit_attitude_rad;
        self.transit = transit(self.approach.start, next.start, anchor, transit_rad);
        self.transit_leg = 0;
        self.approach = next;
        self.direction = (next.end[0] - next.start[0]).signum();
        self.index += 1;
        self.enter(Phase::Transit, tick);
        self.start_transit_leg(tick);
        None
    }

    fn start_transit_leg(&mut self, tick: u64) {
        if let Some(leg) = self.transit.get(self.transit_leg).copied().flatten() {
            let duration = self.duration_s(1.0, leg.start, leg.end, 0.2);
            self.move_to(leg.end, duration, tick);
        }
    }

    /// The mean of the confident x_c so far; the beam's length before there is one.
    fn mean_arc_m(&self) -> f64 {
        if self.arc_count == 0 {
            self.beam.length_m
        } else {
            self.arc_sum_m / f64::from(self.arc_count)
        }
    }

    /// The attitude of the current height, aimed from the first (see the module's docs).
    fn aim_current_height(&mut self) {
        self.attitude_rad = aimed_attitude_rad(
            self.plan.first_attitude_rad,
            self.index,
            self.plan.height_step_m,
            self.plan.aim_arc_m.unwrap_or(self.mean_arc_m()),
        );
        self.approach = Approach {
            start: [self.plan.start_azimuth_rad, self.attitude_rad],
            end: [self.plan.end_azimuth_rad, self.attitude_rad],
        };
    }

    fn next_height_or_done(&mut self, tick: u64) -> Option<TaskEvent> {
        self.index += 1;
        if self.index >= self.plan.points {
            self.enter(Phase::Done, tick);
            return Some(TaskEvent::Done);
        }
        self.aim_current_height();
        self.enter(Phase::StepUp, tick);
        let target = self.approach.start;
        self.move_to(target, self.plan.step_duration_s, tick);
        None
    }

    /// One tick. Allocation free.
    pub fn step(&mut self, input: &TaskInput) -> TaskOutput {
        let tick = input.tick;
        let mut event = None;
        if !self.started {
            self.started = true;
            let here = input.encoder_rad;
            let here = if here.iter().all(|x| x.is_finite()) {
                here
            } else {
                [self.plan.start_azimuth_rad, self.plan.first_attitude_rad]
            };
            self.last_reference = Motion::still(here, 0.0).sample(0.0);
            self.enter(Phase::Position, tick);
            let start = self.approach.start;
            let duration = self.duration_s(self.plan.retract_duration_s, here, start, 0.5);
            self.move_to(start, duration, tick);
        }
        let finite = Self::input_is_finite(input);
        let deflection = if finite {
            input.deflection_bound_m
        } else {
            f64::NAN
        };
        self.last_deflection_bound_m = deflection;
        if !self.is_finished() {
            if !finite {
                // Nothing can be estimated: hold the reference and end.
                self.stop_reason = Some(StopReason::SensorFault);
                self.motion = Motion::still(
                    [
                        self.last_reference[0].position,
                        self.last_reference[1].position,
                    ],
                    self.t(tick),
                );
                self.enter(Phase::Stopped, tick);
                event = Some(TaskEvent::Stopped(StopReason::SensorFault));
            } else if self.phase != Phase::Abort && !self.aborting {
                let overloaded = deflection > self.plan.max_deflection * self.beam.length_m;
                if overloaded && self.recognizer.is_some() && self.can_back_off() {
                    event = self.back_off(tick);
                } else if overloaded {
                    event = self.begin_abort(StopReason::DeflectionLimit, tick);
                } else if let Some(reason) = self.stop_requested {
                    event = self.begin_abort(reason, tick);
                }
            }
        }
        if let Some(clear) = self.touch_clear_rad
            && (input.encoder_rad[0] - clear) * self.direction <= 0.0
        {
            self.touch_clear_rad = None;
        }
        // The recogniser thinks a bounded step a tick, whatever the phase.
        if let Some(r) = self.recognizer.as_mut() {
            r.work();
        }
        if finite {
            let slot = self.recent_seen % self.recent.len();
            self.recent[slot] = (input.encoder_rad, input.coupling_torque_nm);
            self.recent_observed[slot] = input.observed;
            self.recent_seen += 1;
        }
        if event.is_none() {
            event = self.advance(input);
        }
        let reference = self.motion.sample(self.t(tick));
        self.last_reference = reference;
        let mode = match self.phase {
            Phase::Press | Phase::Hold | Phase::Release => ControlMode::MotorOnly,
            _ => self.mode,
        };
        TaskOutput {
            reference,
            mode,
            phase: self.phase,
            deflection_bound_m: deflection,
            resync_detector: std::mem::take(&mut self.resync_requested),
            event,
        }
    }

    fn advance(&mut self, input: &TaskInput) -> Option<TaskEvent> {
        let tick = input.tick;
        let now = self.t(tick);
        let p = self.plan;
        let moved = matches!(self.motion, Motion::Move(m) if now >= m.end_time_s());
        match self.phase {
            Phase::Position if moved => self.enter(Phase::Settle, tick),
            Phase::Settle if self.elapsed_s(tick) >= p.settle_s => self.enter_arm(tick),
            Phase::Arm if tick > self.phase_start_tick => {
                let watched = p.detector.index();
                // A touch tap's approach waits until the observer explains the beam again: its
                // innovations under the touch threshold for QUIET_S (the last contact's ringing
                // is the model's, but the filter took in the contact's torque as its own).
                let ready = match p.tapping {
                    Tapping::Press => input.detection.latched_tick[watched].is_none(),
                    Tapping::Touch => {
                        let o = &input.observed;
                        if o.innovation_chi_square() < TOUCH_CHI_SQUARE
                            && o.uncertainty_ratio < SETTLED_UNCERTAINTY_RATIO
                        {
                            self.quiet_ticks += 1;
                        } else {
                            self.quiet_ticks = 0;
                        }
                        self.quiet_ticks as f64 * self.tick_s >= QUIET_S
                    }
                };
                if ready {
                    self.enter(Phase::Approach, tick);
                    let target = self.approach.end;
                    let duration = self.approach_duration_s();
                    self.move_to(target, duration, tick);
                } else if self.elapsed_s(tick) > p.arm_timeout_s {
                    return self.begin_abort(StopReason::DetectorNotArmed, tick);
                }
            }
            Phase::Approach => {
                let touch = p.tapping == Tapping::Touch && {
                    if input.observed.innovation_chi_square() > TOUCH_CHI_SQUARE {
                        self.touch_ticks += 1;
                    } else {
                        self.touch_ticks = 0;
                    }
                    self.touch_ticks >= TOUCH_CONFIRM_TICKS
                };
                if touch {
                    let point = self.touched(tick, input);
                    self.retract_to_next_height(tick);
                    return Some(TaskEvent::Tapped(point));
                } else if p.tapping == Tapping::Press && input.detection.fired[p.detector.index()] {
                    let (angles, torques) = self.before_contact(input);
                    self.detection = Some((tick, angles, torques));
                    self.detection_observed = self.observed_before_contact();
                    // Where the tip touched: eq. (19) at l before the contact, the azimuthal
                    // deflection over l (now, the contact's torque would read as a lead of the
                    // tip and put the press's start inside the object).
                    let l = self.beam.length_m;
                    let w1 = self.estimator.deflection(l, angles[1], torques)[0];
                    let tip = self.on_line([angles[0] + w1 / l, angles[1]]);
                    self.press_start = tip;
                    let d = self.approach.direction();
                    self.motion = Motion::Ramp {
                        start: tip,
                        rate: [d[0] * p.press_rate_rad_s, d[1] * p.press_rate_rad_s],
                        start_s: now,
                    };
                    self.window = WrenchMean::default();
                    self.contact_reading_m = None;
                    self.press_peak_torque_nm = 0.0;
                    self.enter(Phase::Press, tick);
                } else if moved
                    && self.elapsed_s(tick) >= self.approach_duration_s() + p.approach_timeout_s
                {
                    if self.missed.len() < self.missed.capacity() {
                        self.missed.push(self.index);
                    }
                    let index = self.index;
                    if let Some(r) = self.recognizer.as_mut() {
                        r.record(self.approach, None);
                    }
                    if p.tapping == Tapping::Touch {
                        self.retract_to_next_height(tick);
                    } else {
                        self.start_retract(tick);
                    }
                    return Some(TaskEvent::Missed { index });
                }
            }
            Phase::Press => {
                // Every tick: the contact's torque, from the (smoothed) torque behind the
                // deflection bound; every window: eq. (18)'s implied deflection.
                let torque = self.last_deflection_bound_m / self.beam.lumped_coefficient;
                self.press_peak_torque_nm = self.press_peak_torque_nm.max(torque);
                let mut enough = torque > p.press_torque_nm;
                self.window.add(input);

                if self.window.samples >= self.window_ticks {
                    let read = self.read_contact(&self.window);
                    self.window = WrenchMean::default();
                    if let Some(c) = read.filter(|c| c.confident) {
                        self.contact_reading_m = Some(c.arc_length_m);
                    }
                    enough |= read.is_some_and(|c| {
                        c.deflection_m.is_finite()
                            && c.deflection_m > p.press_max_deflection * self.beam.length_m
                    });
                }
                let turned = (self.last_reference[0].position - self.press_start[0])
                    .hypot(self.last_reference[1].position - self.press_start[1]);
                if enough {
                    // Held where the motor is, not where the ramp's reference has run ahead to:
                    // the loop's tracking lag (some mrad at the press's rate) would otherwise go
                    // on pressing after the press is enough, past the press's limits.
                    let here = self.on_line(input.encoder_rad);
                    self.motion = Motion::still(here, now);
                    self.window = WrenchMean::default();
                    self.enter(Phase::Hold, tick);
                } else if turned >= p.max_press_rad {
                    let point = self.tap(TapOutcome::Lost, None, None);
                    self.start_release(tick);
                    return Some(TaskEvent::Tapped(point));
                }
            }
            Phase::Hold => {
                let t = self.elapsed_s(tick);
                if t >= p.hold_settle_s {
                    self.window.add(input);
                }
                if t >= p.hold_settle_s + p.hold_average_s {
                    let read = self.read_contact(&self.window);
                    if let Some(c) = read.filter(|c| c.confident) {
                        self.contact_reading_m = Some(c.arc_length_m);
                    }
                    let located = self.locate(&self.window);
                    let point = self.tap(TapOutcome::Touched, read, located);
                    self.start_release(tick);
                    return Some(TaskEvent::Tapped(point));
                }
            }
            Phase::Release if moved => {
                self.detection = None;
                if self.aborting {
                    self.enter(Phase::Abort, tick);
                    let pose = match self.recognizer {
                        Some(_) => self.approach.start,
                        None => [p.start_azimuth_rad, self.attitude_rad],
                    };
                    self.move_to(pose, p.retract_duration_s, tick);
                } else {
                    self.start_retract(tick);
                }
            }
            Phase::Retract if moved && self.recognizer.is_some() => {
                self.detection = None;
                return self.next_approach_or_done(tick);
            }
            Phase::Transit if moved => {
                self.transit_leg += 1;
                if self
                    .transit
                    .get(self.transit_leg)
                    .copied()
                    .flatten()
                    .is_some()
                {
                    self.start_transit_leg(tick);
                } else {
                    // The transit's ringing fades (under the configured mode) before the arm:
                    // an approach that starts ringing fires the detectors falsely.
                    self.enter(Phase::Settle, tick);
                }
            }
            Phase::Retract if moved => {
                self.detection = None;
                if p.tapping == Tapping::Touch {
                    // The retract also stepped to the next height (or ended the plan).
                    if self.index >= p.points {
                        self.enter(Phase::Done, tick);
                        return Some(TaskEvent::Done);
                    }
                    self.enter_arm(tick);
                    return None;
                }
                return self.next_height_or_done(tick);
            }
            Phase::StepUp if moved => self.enter_arm(tick),
            Phase::Abort if moved => self.enter(Phase::Stopped, tick),
            _ => {}
        }
        None
    }

    /// The beam as it was just before the contact that was detected now: the encoder angles
    /// and the azimuthal coupling torque `lookback_ticks` before this sample, with the attitude
    /// plane's torque averaged over the [`ATTITUDE_AVERAGE_TICKS`] up to that one. Early in a
    /// run, the oldest samples there are.
    fn before_contact(&self, input: &TaskInput) -> ([f64; 2], [f64; 2]) {
        let len = self.recent.len();
        let seen = self.recent_seen;
        if seen == 0 {
            return (input.encoder_rad, input.coupling_torque_nm);
        }
        let oldest = seen.saturating_sub(len);
        let at = (seen - 1).saturating_sub(self.lookback_ticks).max(oldest);
        let first = (at + 1).saturating_sub(ATTITUDE_AVERAGE_TICKS).max(oldest);
        let attitude =
            (first..=at).map(|k| self.recent[k % len].1[1]).sum::<f64>() / (at + 1 - first) as f64;
        let (angles, torques) = self.recent[at % len];
        (angles, [torques[0], attitude])
    }

    /// The observer's output [`DETECTION_LOOKBACK_S`] before this sample (None before any).
    fn observed_before_contact(&self) -> Option<ObserverOutput> {
        let len = self.recent.len();
        let seen = self.recent_seen;
        if seen == 0 {
            return None;
        }
        let at = (seen - 1)
            .saturating_sub(self.lookback_ticks)
            .max(seen.saturating_sub(len));
        Some(self.recent_observed[at % len])
    }

    /// A touch tap at this detection: the point at the object's distance (`aim_arc_m`, else
    /// the beam's length) where the dynamic observer saw the beam [`DETECTION_LOOKBACK_S`]
    /// before the detection, still free.
    fn touched(&mut self, tick: u64, input: &TaskInput) -> ContactedPoint {
        let len = self.recent.len();
        let seen = self.recent_seen.max(1);
        let at = (seen - 1)
            .saturating_sub(self.lookback_ticks)
            .max(seen.saturating_sub(len));
        let observed = self.recent_observed[at % len];
        let angles = if self.recent_seen == 0 {
            input.encoder_rad
        } else {
            self.recent[at % len].0
        };
        let arc = self.plan.aim_arc_m.unwrap_or(self.beam.length_m);
        self.touch_clear_rad = Some(angles[0] - self.direction * TOUCH_CLEAR_RAD);
        let position_m = self
            .shapes
            .point(&observed, arc)
            .map(|q| q.position_m)
            .unwrap_or([f64::NAN; 3]);
        let point = ContactedPoint {
            index: self.index,
            outcome: TapOutcome::Touched,
            detection_tick: tick,
            motor_angles_rad: angles,
            contact: ContactPoint {
                arc_length_m: arc,
                // The distance was measured before; without it the tip is a guess.
                confident: self.plan.aim_arc_m.is_some() && position_m[0].is_finite(),
                deflection_m: f64::NAN,
                force_obliquity_rad: f64::NAN,
                force_n: f64::NAN,
            },
            located: None,
            position_m,
            approach: self.approach,
        };
        if self.points.len() < self.points.capacity() {
            self.points.push(point);
        }
        point
    }

    /// Back to the start azimuth and, in the same move, to the next height's attitude (the
    /// touch taps' cycle); the plan's end retracts at the current attitude.
    fn retract_to_next_height(&mut self, tick: u64) {
        self.index += 1;
        if self.index < self.plan.points {
            self.aim_current_height();
        }
        self.enter(Phase::Retract, tick);
        let target = [self.plan.start_azimuth_rad, self.attitude_rad];
        self.move_to(target, self.plan.retract_duration_s, tick);
    }

    /// Record the tap at the current detection.
    fn tap(
        &mut self,
        outcome: TapOutcome,
        read: Option<ContactPoint>,
        located: Option<WrenchContact>,
    ) -> ContactedPoint {
        let (tick, angles, torques) = self.detection.unwrap_or_default();
        let contact = read.unwrap_or(ContactPoint {
            arc_length_m: f64::NAN,
            confident: false,
            deflection_m: f64::NAN,
            force_obliquity_rad: f64::NAN,
            force_n: f64::NAN,
        });
        let position_m = self
            .estimator
            .estimate(contact.arc_length_m, angles, torques)
            .map(|e| e.position_m)
            .unwrap_or([f64::NAN; 3]);
        if outcome == TapOutcome::Touched && contact.confident {
            self.arc_sum_m += contact.arc_length_m;
            self.arc_count += 1;
        }
        let point = ContactedPoint {
            index: self.index,
            outcome,
            detection_tick: tick,
            motor_angles_rad: angles,
            contact,
            located,
            position_m,
            approach: self.approach,
        };
        if self.points.len() < self.points.capacity() {
            self.points.push(point);
        }
        if self.recognizer.is_some() {
            let geometry = self.tap_geometry(&point, angles, torques);
            if let Some(r) = self.recognizer.as_mut() {
                r.record(self.approach, geometry);
            }
        }
        point
    }

    /// What the recogniser reads of a tap: the beam's direction to the contacted point, with
    /// the contact's arc length from the hold's mean wrench (the friction-robust reading when
    /// it is confident, else eq. 18's) and its uncertainty. None for a tap that lost the object
    /// or could not read its arc length.
    fn tap_geometry(
        &self,
        point: &ContactedPoint,
        angles: [f64; 2],
        torques: [f64; 2],
    ) -> Option<TapGeometry> {
        let recognizer = self.recognizer.as_ref()?;
        let config = recognizer.config();
        let l = self.beam.length_m;
        if point.outcome == TapOutcome::Lost {
            // A press that slid off (a surface met off its normal) had touched: its contact
            // torque rose past a quarter of the press's before it was lost. Its line is a tap's;
            // its arc length is unknown (the whole beam's spread). A false detection pressed
            // nothing and is no tap.
            let touched = self.press_peak_torque_nm > 0.25 * self.plan.press_torque_nm;
            return touched
                .then(|| self.tap_line(0.5 * l, 0.5 * l, angles, torques, config.lateral_std_m))
                .flatten()
                .map(|mut t| {
                    t.beam_radius_m = recognizer.beam_radius_m();
                    t
                });
        }
        // A reading at (or, eq. 18's, beyond) the beam's end is a touch by the tip.
        let tip = |arc: f64| arc.is_finite() && arc >= l * (1.0 - LOCATED_MAX_STD_FRACTION);
        let (arc, std) = match point.located {
            Some(c) if c.confident() => (c.arc_length_m, c.arc_std_m.max(config.arc_std_m)),
            Some(c) if c.cannot_tell == Some(CannotTell::OffTheBeam) && tip(c.arc_length_m) => {
                (l, config.arc_std_m)
            }
            _ if point.contact.confident => (point.contact.arc_length_m, config.arc_std_m),
            _ if tip(point.contact.arc_length_m) && point.contact.force_n.is_finite() => {
                (l, config.arc_std_m)
            }
            _ => return None,
        };
        let mut t = self.tap_line(arc.min(l), std, angles, torques, config.lateral_std_m)?;
        t.beam_radius_m = recognizer.beam_radius_m();
        // The contact force across the beam, from the sensor's frame to the world's.
        t.force_direction = point.located.and_then(|c| {
            let f = crate::frames::rotated_to_world(angles[0], angles[1])
                * nalgebra::Vector3::from(c.normal_force_n);
            f.try_normalize(1e-12).map(Into::into)
        });
        Some(t)
    }

    /// The line of a tap with arc length `arc` (standard deviation `std`): the beam's tangent
    /// there, from its points 1 cm either side (within the beam) as the dynamic observer saw
    /// them before the contact (its modes carry the sensor's latency and the frame's motion,
    /// which eq. 19 at a lagging sample does not), else as eq. (19) did.
    fn tap_line(
        &self,
        arc: f64,
        std: f64,
        angles: [f64; 2],
        torques: [f64; 2],
        lateral_std_m: f64,
    ) -> Option<TapGeometry> {
        let l = self.beam.length_m;
        let h = 0.01_f64.min(0.5 * arc);
        let observed = self.detection_observed;
        let at = |x: f64| match &observed {
            Some(o) => self.shapes.point(o, x).map(|q| q.position_m),
            None => self
                .estimator
                .estimate(x, angles, torques)
                .map(|e| e.position_m),
        };
        let (p, p_lo, p_hi) = (at(arc)?, at(arc - h)?, at((arc + h).min(l))?);
        let t: [f64; 3] = core::array::from_fn(|i| p_hi[i] - p_lo[i]);
        let n = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
        if !(n > 0.0 && n.is_finite()) {
            return None;
        }
        let t = t.map(|x| x / n);
        Some(TapGeometry {
            direction: t,
            origin_m: core::array::from_fn(|i| p[i] - arc * t[i]),
            arc_m: arc,
            arc_std_m: std,
            lateral_std_m,
            beam_radius_m: 0.0,
            force_direction: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_aimed_attitude_lifts_the_point_by_its_count_of_height_steps() {
        let (x, h, first) = (0.74, 0.01, 0.05);
        let height = |theta: f64| x * theta.sin();
        for k in 0..10 {
            let theta = aimed_attitude_rad(first, k, h, x);
            let rise = height(theta) - height(first);
            assert!((rise - k as f64 * h).abs() < 1e-12, "k {k}: {rise}");
        }
        // A far reach is held below the vertical rather than made NaN.
        let steep = aimed_attitude_rad(first, 1000, h, x);
        assert!(steep.is_finite() && steep < 1.4);
    }
}
