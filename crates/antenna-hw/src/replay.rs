//! Replay: a [`Hardware`] backend that plays a recorded log's sensor readings back, and a
//! replay of a whole run through a new engine, compared with what was recorded.
//!
//! The engine is deterministic, so a run recorded from its first tick and replayed with the
//! same configuration and the same drive (each state carries the operator's command it
//! followed and, when the tick followed a reference, that reference) reproduces every
//! recorded estimate bit for bit; a changed algorithm shows up as the fields that differ,
//! from the first tick they differ at. The replay goes through the session and the runner as
//! the recorded run did, on the simulated clock.
//!
//! A log whose reading skipped damaged chunks is replayed from its first tick up to the first
//! gap they left (the engine's history past a gap is unknown), and the report says where it
//! stopped; a log without damage must have every tick.

use std::sync::atomic::AtomicBool;

use antenna_core::config::{Config, ConfigError};
use antenna_core::engine::{Engine, EngineError};
use antenna_core::hardware::{
    Hardware, HardwareError, LimitSwitches, MotorCommand, SensorFrame, Wrench,
};

use crate::logging::LogContents;
use crate::protocol::command::kind;
use crate::protocol::state::{AntennaState, STATE_FIELDS};
use crate::runtime::RunReport;
use crate::session::{self, Drive, SessionError, Settings};

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("the log has no states")]
    Empty,
    #[error(
        "the log starts at tick {0}: the engine's history before it is unknown, and a replay needs every tick from the first"
    )]
    NotFromTheStart(u64),
    #[error("{0} samples are missing from the log: a replay needs every tick")]
    Gaps(u64),
    #[error("the log has no `antenna` metadata to rebuild the engine from")]
    NoConfig,
    #[error("the log's configuration: {0}")]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(transparent)]
    Session(#[from] SessionError),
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
pub struct ReplayHardware<'a> {
    states: &'a [AntennaState],
    next: usize,
    tick_s: f64,
    /// The voltages the replayed engine commanded, one per tick.
    pub commands_v: Vec<[f64; 2]>,
}

impl<'a> ReplayHardware<'a> {
    pub fn new(states: &'a [AntennaState], tick_s: f64) -> Self {
        Self {
            states,
            next: 0,
            tick_s,
            commands_v: Vec::with_capacity(states.len()),
        }
    }
    pub fn remaining(&self) -> usize {
        self.states.len() - self.next
    }
}

impl Hardware for ReplayHardware<'_> {
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError> {
        let s = self.states.get(self.next).ok_or(HardwareError::EndOfLog {
            ticks: self.states.len() as u64,
        })?;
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

/// Where a replay of a damaged log stopped: ticks were lost with its damaged chunks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StoppedAtGap {
    /// The last tick replayed.
    pub after_tick: u64,
    /// The states missing after it (up to the next one read).
    pub missing: u64,
}

/// What a replay found.
#[derive(Debug, Clone)]
pub struct ReplayReport {
    pub ticks: u64,
    /// A damaged log's replay stops at the first gap its skipped chunks left.
    pub stopped_at_gap: Option<StoppedAtGap>,
    /// States whose computed fields differ from the recording's.
    pub mismatched_ticks: u64,
    /// The first tick that differs, and the fields that do there.
    pub first_mismatch: Option<(u64, Vec<&'static str>)>,
    /// The states the replayed engine produced.
    pub states: Vec<AntennaState>,
    pub run: RunReport,
}

/// The engine a recorded run began with: one built with its exploration task when the first
/// state runs a task that no command started, else a holding engine (a drive's or an
/// operator's commands, replayed, start what they started).
fn engine_for(first: &AntennaState, config: &Config) -> Result<Engine, EngineError> {
    let started_by_command = first.command_kind[0] == kind::START_TASK;
    if first.task_phase[0] != 0 && !started_by_command {
        Engine::new(config)
    } else {
        Engine::holding(config)
    }
}

/// Replay a recorded run through a new engine built from `config` (the log's own when None),
/// and compare every tick with the recording.
pub fn replay(
    contents: &LogContents,
    config: Option<&Config>,
) -> Result<ReplayReport, ReplayError> {
    let mut recorded = contents.states.as_slice();
    let first = recorded.first().ok_or(ReplayError::Empty)?;
    if first.tick[0] != 0 {
        return Err(ReplayError::NotFromTheStart(first.tick[0]));
    }
    let gaps = contents.state_gaps();
    let mut stopped_at_gap = None;
    if !contents.damaged.is_empty()
        && let Some(k) = recorded
            .windows(2)
            .position(|w| w[1].sequence[0] != w[0].sequence[0] + 1)
    {
        let missing = recorded[k + 1].sequence[0].saturating_sub(recorded[k].sequence[0] + 1);
        stopped_at_gap = Some(StoppedAtGap {
            after_tick: recorded[k].tick[0],
            missing,
        });
        recorded = &recorded[..=k];
    } else if !gaps.is_empty() {
        return Err(ReplayError::Gaps(gaps.iter().map(|g| g.1).sum()));
    }
    let own;
    let config = match config {
        Some(c) => c,
        None => {
            own = contents.config().ok_or(ReplayError::NoConfig)??;
            &own
        }
    };
    let mut engine = engine_for(first, config)?;
    let mut hardware = ReplayHardware::new(recorded, config.simulation.tick_s);
    let settings = Settings {
        backend: "replay",
        ..Settings::simulated(config)
    };
    let outcome = session::run(
        &mut hardware,
        &mut engine,
        Drive::Replay(recorded),
        &settings,
        &AtomicBool::new(false),
        (),
    )?;
    let replayed = outcome.states;
    let mut mismatched_ticks = 0;
    let mut first_mismatch = None;
    for (a, b) in recorded.iter().zip(&replayed) {
        let d = differing_fields(a, b);
        if !d.is_empty() {
            mismatched_ticks += 1;
            first_mismatch.get_or_insert((a.tick[0], d));
        }
    }
    // A replay that stopped early differs at the first tick it did not reproduce.
    if replayed.len() < recorded.len() && first_mismatch.is_none() {
        let t = recorded[replayed.len()].tick[0];
        first_mismatch = Some((t, vec!["(not replayed)"]));
        mismatched_ticks += (recorded.len() - replayed.len()) as u64;
    }
    Ok(ReplayReport {
        ticks: replayed.len() as u64,
        stopped_at_gap,
        mismatched_ticks,
        first_mismatch,
        states: replayed,
        run: outcome.report,
    })
}
