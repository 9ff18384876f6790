//! One tick of the whole antenna: the contact detectors and the position estimator read the
//! sensors, the exploration task turns them into a reference and a control mode, and the
//! controller turns those into motor voltages. The robot's runner and the twin's runs step
//! this same value.

use crate::config::Config;
use crate::control::{ControlInput, ControlOutput, Controller};
use crate::estimation::contact::{
    ContactDetector, DetectorInput, DetectorOutput, DetectorSettings,
};
use crate::estimation::position::{
    BeamEstimate, BeamPositionEstimator, static_gravity_coefficient,
};
use crate::exploration::{ExplorationTask, TaskInput, TaskOutput};
use crate::frames;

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
    pub task: TaskOutput,
}

/// Detectors, estimator, exploration task and controller, stepped together.
#[derive(Debug, Clone, PartialEq)]
pub struct Engine {
    controller: Controller,
    detector: ContactDetector,
    estimator: BeamPositionEstimator,
    task: ExplorationTask,
    length_m: f64,
    started: bool,
}

impl Engine {
    pub fn new(config: &Config) -> Result<Self, EngineError> {
        let err = |e: String| EngineError(e);
        let controller = Controller::new(config).map_err(|e| err(e.to_string()))?;
        let detector = ContactDetector::new(DetectorSettings::from_config(config))
            .map_err(|e| err(e.to_string()))?;
        let mu = config.estimation.gravity_coefficient.unwrap_or_else(|| {
            static_gravity_coefficient(&config.beam, config.simulation.gravity_m_s2)
        });
        let estimator =
            BeamPositionEstimator::first_mode(&config.beam, mu).map_err(|e| err(e.to_string()))?;
        let task = ExplorationTask::new(config).map_err(|e| err(e.to_string()))?;
        Ok(Self {
            controller,
            detector,
            estimator,
            task,
            length_m: config.beam.length_m,
            started: false,
        })
    }

    pub fn task(&self) -> &ExplorationTask {
        &self.task
    }
    pub fn task_mut(&mut self) -> &mut ExplorationTask {
        &mut self.task
    }
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// One tick. Allocation free.
    pub fn step(&mut self, input: &EngineInput) -> EngineOutput {
        if !self.started {
            // The controller rests where the motors are (a non-finite first reading faults it).
            self.controller.start_at(input.encoder_rad);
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
        if self.controller.fault().is_some() {
            self.task.controller_fault(input.tick);
        }
        let task = self.task.step(&TaskInput {
            tick: input.tick,
            encoder_rad: input.encoder_rad,
            coupling_torque_nm: coupling,
            torque_nm: input.torque_nm,
            force_n: input.force_n,
            detection,
        });
        if task.resync_detector {
            self.detector.start_at(&detector_input);
        }
        self.controller.set_mode(task.mode);
        let control = self.controller.step(&ControlInput {
            reference: task.reference,
            encoder_rad: input.encoder_rad,
            coupling_torque_nm: coupling,
        });
        EngineOutput {
            voltage_v: control.voltage_v,
            control,
            detection,
            tip,
            task,
        }
    }
}
