//! One tick of the whole antenna: the contact detectors and the position estimator read the
//! sensors, the exploration task turns them into a reference and a control mode, and the
//! controller turns those into motor voltages. The robot's runner and the twin's runs step
//! this same value.

use crate::config::{Config, ControlMode};
use crate::control::{ControlInput, ControlOutput, Controller};
use crate::estimation::contact::{
    ContactDetector, DetectorInput, DetectorOutput, DetectorSettings,
};
use crate::estimation::position::{BeamEstimate, BeamPositionEstimator};
use crate::exploration::{DeflectionBound, ExplorationTask, TaskInput, TaskOutput};
use crate::frames;
use crate::trajectory::ReferenceSample;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("engine: {0}")]
pub struct EngineError(pub String);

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

/// Everything the engine computed at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineOutput {
    pub voltage_v: [f64; 2],
    pub control: ControlOutput,
    pub detection: DetectorOutput,
    /// The estimated tip (None for a sample that is not finite).
    pub tip: Option<BeamEstimate>,
    /// The tip reference and the mode the controller got.
    pub reference: [ReferenceSample; 2],
    pub mode: ControlMode,
    /// The conservative deflection bound of `exploration` (m).
    pub deflection_bound_m: f64,
    /// The exploration task's output (None for a holding engine).
    pub task: Option<TaskOutput>,
}

/// Detectors, estimator, exploration task and controller, stepped together. A holding engine
/// has no task: it holds the tip where the motors were at its first tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Engine {
    controller: Controller,
    detector: ContactDetector,
    estimator: BeamPositionEstimator,
    task: Option<ExplorationTask>,
    bound: DeflectionBound,
    hold: [f64; 2],
    mode: ControlMode,
    length_m: f64,
    started: bool,
}

impl Engine {
    /// The engine with the exploration task of `config.exploration`.
    pub fn new(config: &Config) -> Result<Self, EngineError> {
        let mut e = Self::holding(config)?;
        e.task = Some(ExplorationTask::new(config).map_err(|e| EngineError(e.to_string()))?);
        Ok(e)
    }

    /// The engine without a task: it holds the tip still.
    pub fn holding(config: &Config) -> Result<Self, EngineError> {
        let err = EngineError;
        let controller = Controller::new(config).map_err(|e| err(e.to_string()))?;
        let detector = ContactDetector::new(DetectorSettings::from_config(config))
            .map_err(|e| err(e.to_string()))?;
        let estimator =
            BeamPositionEstimator::from_config(config).map_err(|e| err(e.to_string()))?;
        Ok(Self {
            controller,
            detector,
            estimator,
            task: None,
            bound: DeflectionBound::new(config),
            hold: config.simulation.initial_theta_rad,
            mode: config.control.mode,
            length_m: config.beam.length_m,
            started: false,
        })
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
        let (reference, mode, task) = match self.task.as_mut() {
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
                });
                if out.resync_detector {
                    self.detector.start_at(&detector_input);
                }
                (out.reference, out.mode, Some(out))
            }
            None => {
                let still = |p: f64| ReferenceSample {
                    position: p,
                    ..Default::default()
                };
                ([still(self.hold[0]), still(self.hold[1])], self.mode, None)
            }
        };
        self.controller.set_mode(mode);
        let control = self.controller.step(&ControlInput {
            reference,
            encoder_rad: input.encoder_rad,
            coupling_torque_nm: coupling,
        });
        EngineOutput {
            voltage_v: control.voltage_v,
            control,
            detection,
            tip,
            reference,
            mode,
            deflection_bound_m,
            task,
        }
    }
}
