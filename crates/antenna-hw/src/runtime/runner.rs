//! The tick loop.
//!
//! Every period: sleep until the absolute deadline, read the sensors, check them, step the
//! engine, check it, write the command. A tick that ends past the next deadline skips whole
//! periods (as ros2_control does): the next deadline is the first one still ahead, every
//! skipped period counts as an overrun, and there is never a burst of catch-up ticks. Past
//! `max_overruns` the run stops. On every way out (the end, a fault, the stop flag that
//! SIGINT/SIGTERM set, a panic in the engine or a driver) the motors are commanded to zero;
//! a panic is caught, reported as a fault, and does not skip that.
//!
//! The tick path allocates nothing and takes no lock (statistics are atomics).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, Ordering};

use antenna_core::engine::{Engine, EngineOutput};

use super::clock::Clock;
use super::safety::{Reaction, SafetyFault, SafetyMonitor};
use super::stats::{TimingSnapshot, TimingStats};
use crate::hardware::{Hardware, MotorCommand, SensorFrame};

/// How to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunnerConfig {
    pub period_ns: u64,
    /// Stop after this many ticks (None: until the task ends, a fault or the stop flag).
    pub max_ticks: Option<u64>,
    pub max_overruns: u64,
    /// End the run when the engine's task has finished.
    pub end_with_task: bool,
}

/// When a tick ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickInfo {
    pub index: u64,
    pub deadline_ns: u64,
    pub wake_ns: u64,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    pub timing: TimingSnapshot,
    /// The first fault, if any.
    pub fault: Option<SafetyFault>,
    /// The tick at which the fault was seen.
    pub fault_tick: Option<u64>,
    /// The stop flag ended the run.
    pub signalled: bool,
    /// An operator's command stopped the motors and ended the run.
    pub operator_stop: bool,
    pub task_finished: bool,
    /// The last command written before the motors were stopped.
    pub last_command_v: [f64; 2],
    /// `stop_motors` succeeded on the way out.
    pub motors_stopped: bool,
}

/// What the runner tells an observer about a tick besides the frame and the engine's output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TickVerdict {
    /// The code of the run's first safety fault so far (0: none), see `SafetyFault::code`.
    pub safety_fault: u32,
    /// The motors were cut at this tick (the engine's command was not written).
    pub cut: bool,
}

/// Hooks into every tick; keep them allocation free on a real-time run. [`observe_fn`] makes
/// one of a closure that only observes.
pub trait TickObserver {
    /// Before the engine steps: apply the operator's commands. Returning true stops the
    /// motors and ends the run (an operator's stop: not a fault).
    fn before_step(&mut self, _engine: &mut Engine) -> bool {
        false
    }
    /// After the tick, the one whose fault cut the motors included.
    fn observe(
        &mut self,
        tick: &TickInfo,
        frame: &SensorFrame,
        out: &EngineOutput,
        verdict: TickVerdict,
    );
}

impl<T: TickObserver + ?Sized> TickObserver for &mut T {
    fn before_step(&mut self, engine: &mut Engine) -> bool {
        (**self).before_step(engine)
    }
    fn observe(
        &mut self,
        tick: &TickInfo,
        frame: &SensorFrame,
        out: &EngineOutput,
        v: TickVerdict,
    ) {
        (**self).observe(tick, frame, out, v)
    }
}

/// An observer that calls `f` after every tick whose command was written (see [`observe_fn`]).
pub struct ObserveFn<F>(pub F);

/// The observer of a closure that sees the frame and engine output of each tick whose command
/// was written (not the tick that cut the motors).
pub fn observe_fn<F: FnMut(&TickInfo, &SensorFrame, &EngineOutput)>(f: F) -> ObserveFn<F> {
    ObserveFn(f)
}

impl<F: FnMut(&TickInfo, &SensorFrame, &EngineOutput)> TickObserver for ObserveFn<F> {
    fn observe(
        &mut self,
        tick: &TickInfo,
        frame: &SensorFrame,
        out: &EngineOutput,
        verdict: TickVerdict,
    ) {
        if !verdict.cut {
            (self.0)(tick, frame, out)
        }
    }
}

/// Run `engine` on `hardware` (see the module's docs), with `observer` on every tick.
#[allow(clippy::too_many_arguments)]
pub fn run<H: Hardware, C: Clock>(
    hardware: &mut H,
    engine: &mut Engine,
    clock: &mut C,
    config: &RunnerConfig,
    monitor: &SafetyMonitor,
    stats: &TimingStats,
    stop: &AtomicBool,
    mut observer: impl TickObserver,
) -> RunReport {
    let mut fault: Option<SafetyFault> = None;
    let mut fault_tick = None;
    let mut signalled = false;
    let mut operator_stop = false;
    let mut last_command_v = [0.0; 2];
    let period = config.period_ns.max(1);
    let body = catch_unwind(AssertUnwindSafe(|| {
        let mut retracting = false;
        let mut next = clock.now_ns() + period;
        let mut index = 0u64;
        loop {
            clock.sleep_until(next);
            let wake = clock.now_ns();
            stats.jitter.record(wake.saturating_sub(next));
            if stop.load(Ordering::Relaxed) {
                signalled = true;
                return;
            }
            let frame = match hardware.read_sensors() {
                Ok(f) => f,
                Err(e) => {
                    fault = Some(SafetyFault::Hardware(e.to_string()));
                    fault_tick = Some(index);
                    return;
                }
            };
            if observer.before_step(engine) {
                operator_stop = true;
                return;
            }
            let mut seen = monitor.check_frame(&frame);
            let mut cut = false;
            let out = engine.step(&frame.engine_input());
            if seen.is_none() {
                seen = monitor.check_engine(&out);
            }
            if let Some(f) = seen {
                match (f.reaction(), engine.task_mut()) {
                    (Reaction::Retract, Some(task)) if !task.is_finished() => {
                        if !retracting {
                            task.safety_stop();
                            retracting = true;
                        }
                    }
                    // Retracting already: the task is backing away, let it.
                    (Reaction::Retract, _) if retracting => {}
                    _ => cut = true,
                }
                if fault.is_none() {
                    fault = Some(f);
                    fault_tick = Some(index);
                }
            }
            let info = TickInfo {
                index,
                deadline_ns: next,
                wake_ns: wake,
            };
            let mut verdict = TickVerdict {
                safety_fault: fault.as_ref().map_or(0, |f| f.code()),
                cut,
            };
            if cut {
                observer.observe(&info, &frame, &out, verdict);
                return;
            }
            let command = MotorCommand {
                voltage_v: out.voltage_v,
            };
            if let Err(e) = hardware.write_command(&command) {
                let f = fault.get_or_insert(SafetyFault::Hardware(e.to_string()));
                fault_tick.get_or_insert(index);
                verdict = TickVerdict {
                    safety_fault: f.code(),
                    cut: true,
                };
                observer.observe(&info, &frame, &out, verdict);
                return;
            }
            last_command_v = command.voltage_v;
            observer.observe(&info, &frame, &out, verdict);
            index += 1;
            stats.ticks.fetch_add(1, Ordering::Relaxed);
            let end = clock.now_ns();
            stats.work.record(end.saturating_sub(wake));
            next += period;
            if end > next {
                let skipped = (end - next) / period + 1;
                next += skipped * period;
                let total = stats.overruns.fetch_add(skipped, Ordering::Relaxed) + skipped;
                if total > config.max_overruns {
                    fault.get_or_insert(SafetyFault::Overruns(total));
                    fault_tick.get_or_insert(index);
                    return;
                }
            }
            if config.end_with_task && engine.task().is_some_and(|t| t.is_finished()) {
                return;
            }
            if config.max_ticks.is_some_and(|m| index >= m) {
                return;
            }
        }
    }));
    if let Err(payload) = body {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".into());
        fault = Some(SafetyFault::Panic(message));
    }
    let motors_stopped = hardware.stop_motors().is_ok();
    RunReport {
        timing: stats.snapshot(),
        fault,
        fault_tick,
        signalled,
        operator_stop,
        task_finished: engine.task().is_some_and(|t| t.is_finished()),
        last_command_v,
        motors_stopped,
    }
}
