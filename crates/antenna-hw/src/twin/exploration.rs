//! The whole engine (detectors, estimator, exploration task, controller) driving the twin tick
//! by tick as it would drive the robot, with the twin's truth of every tap beside the
//! engine's estimate.

use antenna_core::engine::Engine;
use antenna_core::exploration::{ContactedPoint, StopReason, TaskEvent};

use super::closed_loop::mode_code;
use super::{Plant, Recording, Signals, TwinError};
use crate::logging::LogWriter;
use crate::runtime::TickInfo;
use crate::telemetry::StateBuilder;

/// The engine's signals per tick, flat like [`Recording`].
pub const ENGINE_SIGNALS_F64: &[(&str, usize)] = &[
    ("reference_rad", 2),
    ("commanded_voltage_v", 2),
    ("detector_signals", 4),
    ("tip_estimate_m", 3),
    ("deflection_bound_m", 1),
];
pub const ENGINE_SIGNALS_I64: &[(&str, usize)] = &[("phase", 1), ("mode", 1), ("fault", 1)];
pub const ENGINE_SIGNALS_BOOL: &[(&str, usize)] = &[("detector_fired", 4)];

#[derive(Debug, Clone, Default)]
pub struct EngineRecording {
    pub ticks: usize,
    pub f64s: Vec<Vec<f64>>,
    pub i64s: Vec<Vec<i64>>,
    pub bools: Vec<Vec<bool>>,
}

/// One vector per signal of `spec`, sized for `ticks`.
fn columns<T>(spec: &[(&str, usize)], ticks: usize) -> Vec<Vec<T>> {
    spec.iter()
        .map(|(_, k)| Vec::with_capacity(ticks * k))
        .collect()
}

impl EngineRecording {
    fn with_capacity(ticks: usize) -> Self {
        Self {
            ticks: 0,
            f64s: columns(ENGINE_SIGNALS_F64, ticks),
            i64s: columns(ENGINE_SIGNALS_I64, ticks),
            bools: columns(ENGINE_SIGNALS_BOOL, ticks),
        }
    }
}

/// Where and when the twin's beam first touched, for a tap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueContact {
    pub onset_tick: u64,
    /// Arc length along the beam and world point of the contact at its onset (m).
    pub arc_length_m: f64,
    pub point_m: [f64; 3],
}

/// A tap, as the engine estimated it and as it happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExploredPoint {
    pub tap: ContactedPoint,
    /// The contact whose onset came last before the detection, within
    /// [`TRUTH_WINDOW_TICKS`]; None for a detection with no contact behind it.
    pub truth: Option<TrueContact>,
}

/// How long before a detection a contact's onset may lie to be that detection's truth.
pub const TRUTH_WINDOW_TICKS: u64 = 100;

/// What an exploration run found.
#[derive(Debug, Clone, Default)]
pub struct Exploration {
    pub points: Vec<ExploredPoint>,
    pub missed: Vec<usize>,
    pub stop_reason: Option<StopReason>,
    /// The task reached Done or Stopped before `max_ticks`.
    pub finished: bool,
    pub ticks: usize,
    pub sweep_direction: f64,
    /// Why the run's log stopped early, if it did.
    pub log_error: Option<String>,
}

impl Plant {
    /// Step `engine` on the twin until its task ends or `max_ticks` pass. With `record`, every
    /// tick's signals (twin and engine) are kept; without, only the taps. A twin error stops
    /// the run and comes back with what came before it.
    pub fn run_exploration(
        &mut self,
        engine: &mut Engine,
        max_ticks: usize,
        point_arc_lengths_m: &[f64],
        record: bool,
    ) -> (
        Recording,
        EngineRecording,
        Exploration,
        Result<(), TwinError>,
    ) {
        self.run_exploration_logged(engine, max_ticks, point_arc_lengths_m, record, None)
    }

    /// As [`Self::run_exploration`], writing every tick's state to `log` as the robot's
    /// recorder would (a failure to write ends the log and is reported in `log_error`).
    pub fn run_exploration_logged(
        &mut self,
        engine: &mut Engine,
        max_ticks: usize,
        point_arc_lengths_m: &[f64],
        record: bool,
        mut log: Option<&mut LogWriter>,
    ) -> (
        Recording,
        EngineRecording,
        Exploration,
        Result<(), TwinError>,
    ) {
        let mut states = StateBuilder::new();
        let capacity = if record { max_ticks.min(10_000_000) } else { 0 };
        let mut rec = Recording::with_capacity(capacity, point_arc_lengths_m, Signals::all());
        let mut eng = EngineRecording::with_capacity(capacity);
        let mut found = Exploration {
            sweep_direction: engine.task().map_or(1.0, |t| t.sweep_direction()),
            ..Default::default()
        };
        // Every contact's onset (bounces make several per tap); a tap's event arrives at the end
        // of its hold, long after its detection.
        let mut onsets: Vec<TrueContact> = Vec::new();
        let mut last_onset_tick = None;
        let mut result = Ok(());
        for _ in 0..max_ticks {
            let frame = *self.frame();
            let out = engine.step(&frame.engine_input());
            match out.task.and_then(|t| t.event) {
                Some(TaskEvent::Tapped(tap)) => {
                    let d = tap.detection_tick;
                    let truth = onsets
                        .iter()
                        .rev()
                        .find(|o| o.onset_tick <= d)
                        .filter(|o| d - o.onset_tick <= TRUTH_WINDOW_TICKS)
                        .copied();
                    found.points.push(ExploredPoint { tap, truth });
                }
                Some(TaskEvent::Missed { index }) => found.missed.push(index),
                Some(TaskEvent::Stopped(reason)) => found.stop_reason = Some(reason),
                Some(TaskEvent::Done) | None => {}
            }
            if let Some(writer) = log.as_deref_mut() {
                let tick = TickInfo {
                    index: found.ticks as u64,
                    deadline_ns: 0,
                    wake_ns: 0,
                };
                let state = states.build(&tick, &frame, &out, 0, false, 0);
                if let Err(e) = writer.write_state(&state) {
                    found.log_error = Some(e.to_string());
                    log = None;
                }
            }
            if let Err(e) = self.step_voltage(out.voltage_v) {
                result = Err(e);
                break;
            }
            found.ticks += 1;
            let c = self.contact_truth();
            if c.active && c.onset_tick != last_onset_tick {
                last_onset_tick = c.onset_tick;
                if let Some(t) = c.onset_tick {
                    onsets.push(TrueContact {
                        onset_tick: t,
                        arc_length_m: c.arc_length_m,
                        point_m: c.point_m,
                    });
                }
            }
            if record {
                self.record(&mut rec);
                let tip = out.tip.map(|t| t.position_m).unwrap_or([f64::NAN; 3]);
                let rows: [&[f64]; 5] = [
                    &[out.reference[0].position, out.reference[1].position],
                    &out.voltage_v,
                    &out.detection.signals,
                    &tip,
                    &[out.deflection_bound_m],
                ];
                for (dst, src) in eng.f64s.iter_mut().zip(rows) {
                    dst.extend_from_slice(src);
                }
                let ints = [
                    out.task.map_or(-1, |t| t.phase.code()),
                    mode_code(out.mode),
                    out.control.fault.map(|f| f.code()).unwrap_or(0),
                ];
                for (dst, src) in eng.i64s.iter_mut().zip(ints) {
                    dst.push(src);
                }
                eng.bools[0].extend_from_slice(&out.detection.fired);
                eng.ticks += 1;
            }
            if engine.task().is_none_or(|t| t.is_finished()) {
                found.finished = true;
                break;
            }
        }
        found.missed = engine
            .task()
            .map(|t| t.missed().to_vec())
            .unwrap_or_default();
        (rec, eng, found, result)
    }
}
