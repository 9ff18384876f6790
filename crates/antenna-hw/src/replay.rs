//! Replay: a [`Hardware`] backend that plays a recorded log's sensor readings back, and a
//! replay of a whole run through a new engine, compared with what was recorded.
//!
//! The engine is deterministic, so a run recorded from its first tick and replayed with the
//! same configuration and the same operator commands (each state carries the command it
//! followed) reproduces every recorded estimate bit for bit; a changed algorithm shows up as
//! the fields that differ, from the first tick they differ at.

use std::sync::atomic::AtomicBool;

use antenna_core::config::Config;
use antenna_core::engine::{Engine, EngineOutput};

use crate::hardware::{Hardware, HardwareError, LimitSwitches, MotorCommand, SensorFrame, Wrench};
use crate::logging::LogContents;
use crate::runtime::{
    RunReport, RunnerConfig, SafetyMonitor, SimulatedClock, TickInfo, TickObserver, TickVerdict,
    TimingStats, run,
};
use crate::telemetry::apply_command;
use crate::telemetry::command::{AntennaCommand, COMMAND_VERSION};
use crate::telemetry::state::{AntennaState, STATE_FIELDS, StateBuilder};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    #[error("the log has no states")]
    Empty,
    #[error(
        "the log starts at tick {0}: the engine's history before it is unknown, and a replay needs every tick from the first"
    )]
    NotFromTheStart(u64),
    #[error("{0} samples are missing from the log: a replay needs every tick")]
    Gaps(u64),
    #[error("the log has no configuration to rebuild the engine from: {0}")]
    NoConfig(String),
    #[error("engine: {0}")]
    Engine(String),
}

/// The sensor frame a state was computed from.
pub fn frame_of(s: &AntennaState) -> SensorFrame {
    let l = s.limit_switches[0];
    SensorFrame {
        tick: s.tick[0],
        time_s: s.time_s[0],
        encoder_rad: s.encoder_rad,
        wrench: Wrench {
            force_n: s.force_n,
            torque_nm: s.torque_nm,
        },
        limit_switches: LimitSwitches {
            azimuth_min: l & 1 != 0,
            azimuth_max: l & 2 != 0,
            attitude_min: l & 4 != 0,
            attitude_max: l & 8 != 0,
        },
        wrench_saturated: s.sensor_flags[0] & 1 != 0,
    }
}

/// Plays recorded states back as sensor frames, one per read; keeps the commands written.
#[derive(Debug, Clone)]
pub struct ReplayHardware {
    states: Vec<AntennaState>,
    next: usize,
    tick_s: f64,
    /// The voltages the replayed engine commanded, one per tick.
    pub commands_v: Vec<[f64; 2]>,
}

impl ReplayHardware {
    pub fn new(states: Vec<AntennaState>, tick_s: f64) -> Self {
        let n = states.len();
        Self {
            states,
            next: 0,
            tick_s,
            commands_v: Vec::with_capacity(n),
        }
    }
    pub fn remaining(&self) -> usize {
        self.states.len() - self.next
    }
}

impl Hardware for ReplayHardware {
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError> {
        let s = self
            .states
            .get(self.next)
            .ok_or_else(|| HardwareError::Fault("the log has ended".into()))?;
        self.next += 1;
        Ok(frame_of(s))
    }
    fn write_command(&mut self, command: &MotorCommand) -> Result<(), HardwareError> {
        if self.commands_v.len() < self.commands_v.capacity() {
            self.commands_v.push(command.voltage_v);
        }
        Ok(())
    }
    fn stop_motors(&mut self) -> Result<(), HardwareError> {
        Ok(())
    }
    fn tick_s(&self) -> f64 {
        self.tick_s
    }
}

/// The recorded command a state says came before its tick.
pub fn command_of(s: &AntennaState) -> Option<AntennaCommand> {
    (s.command_kind[0] != 0).then(|| AntennaCommand {
        version: COMMAND_VERSION,
        kind: s.command_kind[0],
        id: s.command_id[0],
        mode: s.command_mode[0],
        reserved: 0,
        target_rad: s.command_target_rad,
        duration_s: s.command_duration_s[0],
    })
}

/// The fields a replay does not reproduce: when the tick ran, not what it computed.
pub const TIMING_FIELDS: &[&str] = &[
    "sequence",
    "publish_time_ns",
    "deadline_ns",
    "wake_ns",
    "sequence_check",
];

/// The fields (other than [`TIMING_FIELDS`]) whose bits differ between two states.
pub fn differing_fields(a: &AntennaState, b: &AntennaState) -> Vec<&'static str> {
    let (x, y) = (a.as_bytes(), b.as_bytes());
    STATE_FIELDS
        .iter()
        .filter(|f| !TIMING_FIELDS.contains(&f.name))
        .filter(|f| {
            let r = f.offset..f.offset + f.ty.size() * f.count;
            x[r.clone()] != y[r]
        })
        .map(|f| f.name)
        .collect()
}

/// What a replay found.
#[derive(Debug, Clone)]
pub struct ReplayReport {
    pub ticks: u64,
    /// States whose computed fields differ from the recording's.
    pub mismatched_ticks: u64,
    /// The first tick that differs, and the fields that do there.
    pub first_mismatch: Option<(u64, Vec<&'static str>)>,
    /// The states the replayed engine produced.
    pub states: Vec<AntennaState>,
    pub run: RunReport,
}

struct ReplayObserver<'a> {
    recorded: &'a [AntennaState],
    builder: StateBuilder,
    replayed: Vec<AntennaState>,
}

impl TickObserver for ReplayObserver<'_> {
    fn before_step(&mut self, engine: &mut Engine) -> bool {
        let i = self.replayed.len();
        let Some(command) = self.recorded.get(i).and_then(command_of) else {
            return false;
        };
        apply_command(engine, &mut self.builder, &command).1
    }
    fn observe(
        &mut self,
        tick: &TickInfo,
        frame: &SensorFrame,
        out: &EngineOutput,
        v: TickVerdict,
    ) {
        let s = self
            .builder
            .build(tick, frame, out, v.safety_fault, v.cut, 0);
        if self.replayed.len() < self.replayed.capacity() {
            self.replayed.push(s);
        }
    }
}

/// Replay a recorded run through a new engine built from `config` (the log's own when None),
/// and compare every tick with the recording.
pub fn replay(
    contents: &LogContents,
    config: Option<&Config>,
) -> Result<ReplayReport, ReplayError> {
    let recorded = &contents.states;
    let first = recorded.first().ok_or(ReplayError::Empty)?;
    if first.tick[0] != 0 {
        return Err(ReplayError::NotFromTheStart(first.tick[0]));
    }
    let missing: u64 = contents.state_gaps().iter().map(|g| g.1).sum();
    if missing > 0 {
        return Err(ReplayError::Gaps(missing));
    }
    let own;
    let config = match config {
        Some(c) => c,
        None => {
            own = contents
                .config()
                .ok_or_else(|| ReplayError::NoConfig("no `antenna` metadata".into()))?
                .map_err(ReplayError::NoConfig)?;
            &own
        }
    };
    // The recorded engine ran the exploration task from its first tick, or held still.
    let mut engine = if first.task_phase[0] != 0 {
        Engine::new(config)
    } else {
        Engine::holding(config)
    }
    .map_err(|e| ReplayError::Engine(e.to_string()))?;
    let mut hardware = ReplayHardware::new(recorded.clone(), config.simulation.tick_s);
    let mut observer = ReplayObserver {
        recorded,
        builder: StateBuilder::new(),
        replayed: Vec::with_capacity(recorded.len()),
    };
    let runner = RunnerConfig {
        period_ns: (config.simulation.tick_s * 1e9).round() as u64,
        max_ticks: Some(recorded.len() as u64),
        max_overruns: u64::MAX,
        end_with_task: false,
    };
    let stop = AtomicBool::new(false);
    let report = run(
        &mut hardware,
        &mut engine,
        &mut SimulatedClock::new(),
        &runner,
        &SafetyMonitor::new(config),
        &TimingStats::new(),
        &stop,
        &mut observer,
    );
    let mut mismatched_ticks = 0;
    let mut first_mismatch = None;
    for (a, b) in recorded.iter().zip(&observer.replayed) {
        let d = differing_fields(a, b);
        if !d.is_empty() {
            mismatched_ticks += 1;
            first_mismatch.get_or_insert((a.tick[0], d));
        }
    }
    // A replay that stopped early differs at the first tick it did not reproduce.
    if observer.replayed.len() < recorded.len() && first_mismatch.is_none() {
        let t = recorded[observer.replayed.len()].tick[0];
        first_mismatch = Some((t, vec!["(not replayed)"]));
        mismatched_ticks += (recorded.len() - observer.replayed.len()) as u64;
    }
    Ok(ReplayReport {
        ticks: observer.replayed.len() as u64,
        mismatched_ticks,
        first_mismatch,
        states: observer.replayed,
        run: report,
    })
}
