//! One tick of the whole antenna: the contact detectors and the position estimator read the
//! sensors, the exploration task turns them into a reference and a control mode, and the
//! controller turns those into motor voltages. The robot's runner and the twin's runs step
//! this same value.
//!
//! The tick's reference comes from one of four places ([`ReferenceSource`]): the exploration
//! task while it runs; otherwise a reference followed tick by tick ([`Engine::follow`], the
//! closed-loop experiments' moves); otherwise an operator's target move
//! ([`EngineCommand::SetTarget`]); otherwise the engine holds where the last one left it.

use crate::config::{Config, ConfigError, ControlMode};
use crate::control::{ControlError, ControlInput, ControlOutput, Controller};
use crate::estimation::contact::{
    ContactDetector, DetectorError, DetectorInput, DetectorOutput, DetectorSettings,
};
use crate::estimation::observer::{
    BeamObserver, ObservedPoint, ObserverError, ObserverInput, ObserverOutput,
};
use crate::estimation::position::{BeamEstimate, BeamPositionEstimator, EstimatorError};
use crate::exploration::{
    DeflectionBound, ExplorationError, ExplorationTask, TaskInput, TaskOutput,
};
use crate::frames;
use crate::trajectory::{JointMove, ReferenceSample};

/// Why an engine could not be built: the part that refused, with its own error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    #[error("engine: {0}")]
    Controller(#[from] ControlError),
    #[error("engine: {0}")]
    Detector(#[from] DetectorError),
    #[error("engine: {0}")]
    Estimator(#[from] EstimatorError),
    #[error("engine: {0}")]
    Task(#[from] ExplorationError),
    #[error("engine: {0}")]
    Observer(#[from] ObserverError),
}

impl EngineError {
    /// The configuration's error this is: the key it stems from where one does (a key the
    /// validation named, the inner loops' pole), else the section whose part could not be
    /// built (a controller that cannot be designed is the `control` section's).
    pub fn into_config_error(self) -> ConfigError {
        let at = |key: &str, e: &dyn std::fmt::Display| ConfigError {
            key: key.to_owned(),
            message: e.to_string(),
        };
        match self {
            EngineError::Controller(ControlError::Config(c))
            | EngineError::Task(ExplorationError::Config(c)) => c,
            EngineError::Controller(e @ ControlError::InnerDesign(_)) => {
                at("control.inner_pole_rad_s", &e)
            }
            EngineError::Controller(e @ ControlError::OuterDesign(_)) => ConfigError {
                key: "control".to_owned(),
                message: format!(
                    "{e}: the outer loop's integer-order equivalent cannot be designed; give \
                     integer_gain_rad_per_nm and integer_time_constant_s, or another outer loop"
                ),
            },
            EngineError::Controller(e) => at("control", &e),
            EngineError::Detector(e) => at("detection", &e),
            EngineError::Estimator(e) | EngineError::Task(ExplorationError::Estimator(e)) => {
                at("estimation", &e)
            }
            EngineError::Observer(e) | EngineError::Task(ExplorationError::Observer(e)) => {
                at("estimation", &e)
            }
        }
    }
}

/// The sensors at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EngineInput {
    pub tick: u64,
    /// Motor angles, beam side (rad).
    pub encoder_rad: [f64; 2],
    /// The force/torque sensor in X', Y', Z'.
    pub torque_nm: [f64; 3],
    pub force_n: [f64; 3],
}

/// Where a tick's reference came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReferenceSource {
    /// Holding still where the motors started or the last reference ended.
    #[default]
    Hold,
    /// An operator's target move ([`EngineCommand::SetTarget`]).
    Target,
    /// The exploration task.
    Task,
    /// A reference handed to [`Engine::follow`] for this tick.
    Followed,
}

impl ReferenceSource {
    /// A stable small integer for logs and arrays.
    pub fn code(self) -> u32 {
        match self {
            ReferenceSource::Hold => 0,
            ReferenceSource::Target => 1,
            ReferenceSource::Task => 2,
            ReferenceSource::Followed => 3,
        }
    }
}

/// Everything the engine computed at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineOutput {
    pub voltage_v: [f64; 2],
    pub control: ControlOutput,
    pub detection: DetectorOutput,
    /// The estimated tip by eq. (19) (None for a sample that is not finite).
    pub tip: Option<BeamEstimate>,
    /// The dynamic observer's state, and its tip with the tip's velocity.
    pub observed: ObserverOutput,
    pub observed_tip: Option<ObservedPoint>,
    /// The tip reference and the mode the controller got, and where the reference came from.
    pub reference: [ReferenceSample; 2],
    pub mode: ControlMode,
    pub reference_source: ReferenceSource,
    /// The conservative deflection bound of `exploration` (m).
    pub deflection_bound_m: f64,
    /// The exploration task's output (None for a holding engine).
    pub task: Option<TaskOutput>,
}

/// What an operator can ask of a running engine (validated by [`Engine::command`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EngineCommand {
    /// The control mode of the holding engine (a running task sets its own).
    SetMode(ControlMode),
    /// Move the tip to these motor angles (azimuth, attitude; rad) in `duration_s`, with the
    /// smooth point-to-point profile of `trajectory`.
    SetTarget {
        target_rad: [f64; 2],
        duration_s: f64,
    },
    /// Start the exploration task of the engine's configuration.
    StartTask,
    /// The operator's stop of the running task: it backs away and ends.
    StopTask,
}

/// Why a command was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum CommandRefusal {
    #[error("a task is running: it sets the mode and the target")]
    TaskRunning,
    #[error("no task is running")]
    NoTask,
    #[error("the target is not finite")]
    NonFiniteTarget,
    #[error("the target lies beyond the travel limits (less a margin of 0.05 rad)")]
    TargetOutOfRange,
    #[error("the move is too fast (duration below 0.1 s, or above 2 rad/s on average)")]
    MoveTooFast,
    #[error("the controller has faulted: only a stop is accepted")]
    ControllerFaulted,
    #[error("the exploration task could not be built from the configuration")]
    TaskUnavailable,
}

/// Commanded targets stay this far inside the travel limits (rad).
pub const TARGET_MARGIN_RAD: f64 = 0.05;
/// The fastest commanded move, on average over its duration (rad/s), and the shortest (s).
pub const MAX_TARGET_RATE_RAD_S: f64 = 2.0;
pub const MIN_MOVE_S: f64 = 0.1;

/// Detectors, estimator, exploration task and controller, stepped together. A holding engine
/// has no task: it holds the tip where the motors were at its first tick, or where a
/// [`EngineCommand::SetTarget`] moved it.
#[derive(Debug, Clone, PartialEq)]
pub struct Engine {
    controller: Controller,
    detector: ContactDetector,
    estimator: BeamPositionEstimator,
    observer: BeamObserver,
    /// The voltages of the last tick, the observer's input at the next.
    last_voltage_v: [f64; 2],
    task: Option<ExplorationTask>,
    bound: DeflectionBound,
    hold: [f64; 2],
    /// A commanded move of the holding engine, and the tick it started at.
    target_move: Option<(JointMove, u64)>,
    /// The reference handed to [`Engine::follow`] for the next tick.
    followed: Option<[ReferenceSample; 2]>,
    mode: ControlMode,
    length_m: f64,
    tick_s: f64,
    limits_rad: [[f64; 2]; 2],
    /// Kept to build a task on [`EngineCommand::StartTask`].
    config: Config,
    last_tick: u64,
    last_reference: [ReferenceSample; 2],
    started: bool,
}

impl Engine {
    /// The engine with the exploration task of `config.exploration`.
    pub fn new(config: &Config) -> Result<Self, EngineError> {
        let mut e = Self::holding(config)?;
        e.task = Some(ExplorationTask::new(config)?);
        Ok(e)
    }

    /// The engine without a task: it holds the tip still.
    pub fn holding(config: &Config) -> Result<Self, EngineError> {
        let controller = Controller::new(config)?;
        let detector = ContactDetector::new(DetectorSettings::from_config(config))?;
        let estimator = BeamPositionEstimator::from_config(config)?;
        let observer = BeamObserver::new(config)?;
        Ok(Self {
            controller,
            detector,
            estimator,
            observer,
            last_voltage_v: [0.0; 2],
            task: None,
            bound: DeflectionBound::new(config),
            hold: config.simulation.initial_theta_rad,
            target_move: None,
            followed: None,
            mode: config.control.mode,
            length_m: config.beam.length_m,
            tick_s: config.simulation.tick_s,
            limits_rad: [
                [
                    config.motors.azimuth.limit_min_rad,
                    config.motors.azimuth.limit_max_rad,
                ],
                [
                    config.motors.attitude.limit_min_rad,
                    config.motors.attitude.limit_max_rad,
                ],
            ],
            config: config.clone(),
            last_tick: 0,
            last_reference: Default::default(),
            started: false,
        })
    }

    /// A task that ended gives way to holding where it left the reference.
    fn drop_finished_task(&mut self) {
        if self.task.take().is_some() {
            self.hold = [
                self.last_reference[0].position,
                self.last_reference[1].position,
            ];
        }
    }

    /// A task runs (it has not finished).
    pub fn task_running(&self) -> bool {
        self.task.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Apply an operator's command before the next tick, or say why not. Starting a task
    /// builds it (its tap list is allocated then); every other command is allocation free.
    pub fn command(&mut self, command: EngineCommand) -> Result<(), CommandRefusal> {
        let faulted = self.controller.fault().is_some();
        match command {
            EngineCommand::StopTask => match self.task.as_mut() {
                Some(t) if !t.is_finished() => {
                    t.stop();
                    Ok(())
                }
                _ => Err(CommandRefusal::NoTask),
            },
            _ if faulted => Err(CommandRefusal::ControllerFaulted),
            _ if self.task_running() => Err(CommandRefusal::TaskRunning),
            EngineCommand::SetMode(mode) => {
                self.drop_finished_task();
                self.mode = mode;
                Ok(())
            }
            EngineCommand::SetTarget {
                target_rad,
                duration_s,
            } => {
                if !(target_rad.iter().all(|x| x.is_finite()) && duration_s.is_finite()) {
                    return Err(CommandRefusal::NonFiniteTarget);
                }
                for (axis, &t) in target_rad.iter().enumerate() {
                    let [lo, hi] = self.limits_rad[axis];
                    if t < lo + TARGET_MARGIN_RAD || t > hi - TARGET_MARGIN_RAD {
                        return Err(CommandRefusal::TargetOutOfRange);
                    }
                }
                let start = [
                    self.last_reference[0].position,
                    self.last_reference[1].position,
                ];
                let start = if self.started { start } else { self.hold };
                let travel = (target_rad[0] - start[0])
                    .abs()
                    .max((target_rad[1] - start[1]).abs());
                if duration_s < MIN_MOVE_S || travel / duration_s > MAX_TARGET_RATE_RAD_S {
                    return Err(CommandRefusal::MoveTooFast);
                }
                self.drop_finished_task();
                let m = JointMove::new(start, target_rad, duration_s, 0.0)
                    .map_err(|_| CommandRefusal::NonFiniteTarget)?;
                self.target_move = Some((m, self.last_tick + 1));
                self.followed = None;
                self.hold = target_rad;
                Ok(())
            }
            EngineCommand::StartTask => {
                let mut config = self.config.clone();
                config.control.mode = self.mode;
                let task =
                    ExplorationTask::new(&config).map_err(|_| CommandRefusal::TaskUnavailable)?;
                self.target_move = None;
                self.followed = None;
                self.task = Some(task);
                Ok(())
            }
        }
    }

    /// Follow `reference` (tip angles phi* and their derivatives, per axis) at the next tick,
    /// under the engine's mode; after the last followed tick the engine holds where the
    /// reference ended. The controller reads the position, the velocity and the acceleration
    /// (its feedforward); jerk and snap are set to zero, so that the state a tick publishes
    /// carries everything a replay needs. A reference that is not finite faults the
    /// controller, as any input that is not. Refused while a task runs; allocation free.
    pub fn follow(&mut self, reference: [ReferenceSample; 2]) -> Result<(), CommandRefusal> {
        if self.task_running() {
            return Err(CommandRefusal::TaskRunning);
        }
        self.drop_finished_task();
        self.target_move = None;
        self.followed = Some(reference.map(|r| ReferenceSample {
            jerk: 0.0,
            snap: 0.0,
            ..r
        }));
        Ok(())
    }

    pub fn task(&self) -> Option<&ExplorationTask> {
        self.task.as_ref()
    }
    pub fn task_mut(&mut self) -> Option<&mut ExplorationTask> {
        self.task.as_mut()
    }
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// One tick. Allocation free.
    pub fn step(&mut self, input: &EngineInput) -> EngineOutput {
        if !self.started {
            // The controller rests where the motors are (a non-finite first reading faults it).
            self.controller.start_at(input.encoder_rad);
            if input.encoder_rad.iter().all(|x| x.is_finite()) {
                self.hold = input.encoder_rad;
            }
            self.started = true;
        }
        let detector_input = DetectorInput {
            tick: input.tick,
            encoder_rad: input.encoder_rad,
            torque_nm: input.torque_nm,
            force_n: input.force_n,
        };
        let detection = self.detector.step(&detector_input);
        let coupling = frames::coupling_torques(&input.torque_nm);
        let tip = self
            .estimator
            .estimate(self.length_m, input.encoder_rad, coupling);
        let deflection_bound_m = self.bound.update(input.encoder_rad[1], coupling);
        // The observer's model changes while the beam touches: while the task presses, holds or
        // releases a contact it detected, at the task's best knowledge of where. A latched
        // detector alone is not taken for a contact: under motor control only the ringing beam
        // fires them (the paper's Figs. 12b and 13b), and a pinned shape would then be wrong.
        let contact_arc_m = self.task.as_ref().and_then(ExplorationTask::contact_arc_m);
        let observed = self.observer.step(&ObserverInput {
            encoder_rad: input.encoder_rad,
            voltage_v: self.last_voltage_v,
            coupling_torque_nm: coupling,
            contact_arc_m,
        });
        let observed_tip = self.observer.point(self.length_m);
        let (reference, source, mode, task) = match self.task.as_mut() {
            Some(task) => {
                if self.controller.fault().is_some() {
                    task.controller_fault(input.tick);
                }
                let out = task.step(&TaskInput {
                    tick: input.tick,
                    encoder_rad: input.encoder_rad,
                    coupling_torque_nm: coupling,
                    torque_nm: input.torque_nm,
                    force_n: input.force_n,
                    detection,
                    deflection_bound_m,
                    observed,
                });
                if out.resync_detector {
                    self.detector.start_at(&detector_input);
                }
                (out.reference, ReferenceSource::Task, out.mode, Some(out))
            }
            None => {
                let still = |p: f64| ReferenceSample {
                    position: p,
                    ..Default::default()
                };
                let (reference, source) = match (self.followed.take(), self.target_move) {
                    (Some(r), _) => {
                        self.hold = [r[0].position, r[1].position];
                        (r, ReferenceSource::Followed)
                    }
                    (None, Some((m, start))) => {
                        let t = input.tick.saturating_sub(start) as f64 * self.tick_s;
                        if t >= m.end_time_s() {
                            self.target_move = None;
                        }
                        (m.sample(t), ReferenceSource::Target)
                    }
                    (None, None) => (
                        [still(self.hold[0]), still(self.hold[1])],
                        ReferenceSource::Hold,
                    ),
                };
                (reference, source, self.mode, None)
            }
        };
        self.last_tick = input.tick;
        self.last_reference = reference;
        self.controller.set_mode(mode);
        let control = self.controller.step(&ControlInput {
            reference,
            encoder_rad: input.encoder_rad,
            coupling_torque_nm: coupling,
        });
        self.last_voltage_v = control.voltage_v;
        EngineOutput {
            voltage_v: control.voltage_v,
            control,
            detection,
            tip,
            observed,
            observed_tip,
            reference,
            mode,
            reference_source: source,
            deflection_bound_m,
            task,
        }
    }
}
