//! The tick loop: the one every run goes through, on the robot, on the twin, or replayed.
//!
//! Every period: sleep until the absolute deadline, read the sensors, let the [`Source`] drive
//! the engine (operator commands, a reference to follow, the exploration task), check the
//! frame, step the engine, check it, write the command, and hand the tick's record (its
//! [`AntennaState`] with the frame and the engine's output) to the [`TickObserver`]. A tick
//! that ends past the next deadline skips whole periods (as ros2_control does): the next
//! deadline is the first one still ahead, every skipped period counts as an overrun, and
//! there is never a burst of catch-up ticks. Past `max_overruns` the run stops. On every way
//! out (the end, a fault, the stop flag that SIGINT/SIGTERM set, an operator's stop, a panic
//! in the engine or a driver) the motors are commanded to zero; a panic is caught, reported
//! as a fault, and does not skip that.
//!
//! The clock is injected: the monotonic clock paces the robot; a simulated clock runs the
//! twin as fast as it goes, deterministically, so a seed gives the same states bit for bit
//! whoever starts the run.
//!
//! The tick path allocates nothing and takes no lock (statistics are atomics).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, Ordering};

use antenna_core::engine::{CommandRefusal, Engine, EngineOutput};
use antenna_core::hardware::{Hardware, HardwareError, MotorCommand, SensorFrame};
use antenna_core::trajectory::ReferenceSample;

use super::clock::Clock;
use super::safety::{Reaction, SafetyFault, SafetyMonitor};
use super::stats::{TimingSnapshot, TimingStats};
use crate::protocol::command::{AntennaCommand, Decoded, Refused, decode, refusal};
pub use crate::protocol::state::TickInfo;
use crate::protocol::state::{AntennaState, StateBuilder};

/// How to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunnerConfig {
    pub period_ns: u64,
    /// Stop after this many ticks (None: until the source is done, a fault or the stop flag).
    pub max_ticks: Option<u64>,
    pub max_overruns: u64,
}

impl RunnerConfig {
    /// The period of `tick_s` seconds, at most `max_ticks` ticks, at most `max_overruns`.
    pub fn new(tick_s: f64, max_ticks: Option<u64>, max_overruns: u64) -> Self {
        Self {
            period_ns: (tick_s * 1e9).round() as u64,
            max_ticks,
            max_overruns,
        }
    }
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    /// `max_ticks` ran.
    MaxTicks,
    /// The source said it was done (the task ended, the reference ran out).
    SourceDone,
    /// The stop flag (SIGINT/SIGTERM).
    Signal,
    /// An operator's command stopped the motors.
    OperatorStop,
    /// A safety fault cut the motors, or the overruns or a panic ended the run.
    Fault,
}

impl RunEnd {
    pub fn name(self) -> &'static str {
        match self {
            RunEnd::MaxTicks => "max_ticks",
            RunEnd::SourceDone => "source_done",
            RunEnd::Signal => "signal",
            RunEnd::OperatorStop => "operator_stop",
            RunEnd::Fault => "fault",
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    pub timing: TimingSnapshot,
    pub end: RunEnd,
    /// The first fault, if any.
    pub fault: Option<SafetyFault>,
    /// The tick at which the fault was seen.
    pub fault_tick: Option<u64>,
    /// The stop flag ended the run.
    pub signalled: bool,
    /// An operator's command stopped the motors and ended the run.
    pub operator_stop: bool,
    pub task_finished: bool,
    /// States built (the ticks run, and the tick that cut the motors if one did).
    pub states: u64,
    /// The last command written before the motors were stopped.
    pub last_command_v: [f64; 2],
    /// `stop_motors` succeeded on the way out.
    pub motors_stopped: bool,
    /// Why it did not (the motors may still be driven).
    pub stop_error: Option<HardwareError>,
}

/// What the runner tells an observer about a tick besides the frame and the engine's output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TickVerdict {
    /// The code of the run's first safety fault so far (0: none), see `SafetyFault::code`.
    pub safety_fault: u32,
    /// The motors were cut at this tick (the engine's command was not written).
    pub cut: bool,
}

/// One tick, as the observers see it: its record (the state the robot publishes) and what it
/// was built from.
#[derive(Debug, Clone, Copy)]
pub struct Tick<'a> {
    pub info: TickInfo,
    pub frame: &'a SensorFrame,
    pub out: &'a EngineOutput,
    pub state: &'a AntennaState,
    pub verdict: TickVerdict,
}

/// The engine as a [`Source`] may drive it before a tick: operator commands (one a tick, so
/// that the tick's state carries the whole command and a replay can apply it again) and a
/// reference to follow.
pub struct Step<'a> {
    index: u64,
    frame: &'a SensorFrame,
    engine: &'a mut Engine,
    builder: &'a mut StateBuilder,
    commanded: bool,
    stop_motors: bool,
}

impl Step<'_> {
    /// The tick's index in this run (0 first).
    pub fn index(&self) -> u64 {
        self.index
    }
    /// The sensors of this tick.
    pub fn frame(&self) -> &SensorFrame {
        self.frame
    }
    pub fn engine(&self) -> &Engine {
        self.engine
    }
    /// Whether this tick can still take a command (one a tick).
    pub fn can_command(&self) -> bool {
        !self.commanded
    }

    /// Apply an operator's command before this tick (decoded, then validated by the engine);
    /// the tick's state carries it and its outcome. A stop of the motors ends the run before
    /// the tick steps. A second command in one tick is refused without being applied.
    pub fn command(&mut self, command: &AntennaCommand) -> Result<(), Refused> {
        if self.commanded {
            return Err(Refused {
                code: refusal::BUSY,
                reason: "this tick has taken its command already",
            });
        }
        self.commanded = true;
        let outcome = match decode(command) {
            Ok(Decoded::StopMotors) => {
                self.stop_motors = true;
                Ok(())
            }
            Ok(Decoded::Engine(c)) => self.engine.command(c).map_err(Refused::from),
            Err(r) => Err(r),
        };
        self.builder
            .command_handled(command, outcome.err().map_or(0, |r| r.code));
        outcome
    }

    /// The reference to follow at this tick (see `Engine::follow`).
    pub fn follow(&mut self, reference: [ReferenceSample; 2]) -> Result<(), CommandRefusal> {
        self.engine.follow(reference)
    }
}

/// What drives the engine: called before every tick steps. The robot's operator commands,
/// a reference to follow, the exploration task and a replayed log's commands are sources;
/// so is a pair of sources (the first drives first).
pub trait Source {
    fn before_step(&mut self, step: &mut Step<'_>);
    /// After a tick: true ends the run (cleanly, the motors stopped).
    fn done(&self, _engine: &Engine) -> bool {
        false
    }
}

/// No source: the engine holds still, or runs the task it was built with.
impl Source for () {
    fn before_step(&mut self, _: &mut Step<'_>) {}
}

impl<S: Source + ?Sized> Source for &mut S {
    fn before_step(&mut self, step: &mut Step<'_>) {
        (**self).before_step(step)
    }
    fn done(&self, engine: &Engine) -> bool {
        (**self).done(engine)
    }
}

impl<S: Source> Source for Option<S> {
    fn before_step(&mut self, step: &mut Step<'_>) {
        if let Some(s) = self {
            s.before_step(step)
        }
    }
    fn done(&self, engine: &Engine) -> bool {
        self.as_ref().is_some_and(|s| s.done(engine))
    }
}

impl<A: Source, B: Source> Source for (A, B) {
    fn before_step(&mut self, step: &mut Step<'_>) {
        self.0.before_step(step);
        self.1.before_step(step);
    }
    fn done(&self, engine: &Engine) -> bool {
        self.0.done(engine) || self.1.done(engine)
    }
}

/// Hooks into every tick's record, the tick that cut the motors included; keep them
/// allocation free on a real-time run. [`observe_fn`] makes one of a closure.
pub trait TickObserver {
    fn observe(&mut self, tick: &Tick<'_>);
}

impl TickObserver for () {
    fn observe(&mut self, _: &Tick<'_>) {}
}

impl<T: TickObserver + ?Sized> TickObserver for &mut T {
    fn observe(&mut self, tick: &Tick<'_>) {
        (**self).observe(tick)
    }
}

impl<T: TickObserver> TickObserver for Option<T> {
    fn observe(&mut self, tick: &Tick<'_>) {
        if let Some(t) = self {
            t.observe(tick)
        }
    }
}

macro_rules! tuple_observer {
    ($($name:ident . $index:tt),+) => {
        impl<$($name: TickObserver),+> TickObserver for ($($name,)+) {
            fn observe(&mut self, tick: &Tick<'_>) {
                $(self.$index.observe(tick);)+
            }
        }
    };
}
tuple_observer!(A.0, B.1);
tuple_observer!(A.0, B.1, C.2);
tuple_observer!(A.0, B.1, C.2, D.3);

/// The observer of a closure (see [`observe_fn`]).
pub struct ObserveFn<F>(pub F);

/// An observer that calls `f` with every tick.
pub fn observe_fn<F: FnMut(&Tick<'_>)>(f: F) -> ObserveFn<F> {
    ObserveFn(f)
}

impl<F: FnMut(&Tick<'_>)> TickObserver for ObserveFn<F> {
    fn observe(&mut self, tick: &Tick<'_>) {
        (self.0)(tick)
    }
}

/// What the loop keeps between ticks and reports at the end.
struct Progress {
    fault: Option<SafetyFault>,
    fault_tick: Option<u64>,
    end: RunEnd,
    states: u64,
    last_command_v: [f64; 2],
}

impl Progress {
    fn fault(&mut self, fault: SafetyFault, tick: u64) {
        if self.fault.is_none() {
            self.fault = Some(fault);
            self.fault_tick = Some(tick);
        }
    }
}

/// Run `engine` on `hardware` (see the module's docs): `source` drives it, `observer` sees
/// every tick.
#[allow(clippy::too_many_arguments)]
pub fn run<H: Hardware, C: Clock>(
    hardware: &mut H,
    engine: &mut Engine,
    clock: &mut C,
    config: &RunnerConfig,
    monitor: &SafetyMonitor,
    stats: &TimingStats,
    stop: &AtomicBool,
    mut source: impl Source,
    mut observer: impl TickObserver,
) -> RunReport {
    let mut progress = Progress {
        fault: None,
        fault_tick: None,
        end: RunEnd::MaxTicks,
        states: 0,
        last_command_v: [0.0; 2],
    };
    let body = catch_unwind(AssertUnwindSafe(|| {
        let mut ticking = Ticking {
            hardware: &mut *hardware,
            engine: &mut *engine,
            clock,
            config,
            monitor,
            stats,
            stop,
        };
        ticking.tick_loop(&mut source, &mut observer, &mut progress)
    }));
    if let Err(payload) = body {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".into());
        progress.fault = Some(SafetyFault::Panic(message));
        progress.end = RunEnd::Fault;
    }
    let stop_error = hardware.stop_motors().err();
    RunReport {
        timing: stats.snapshot(),
        end: progress.end,
        signalled: progress.end == RunEnd::Signal,
        operator_stop: progress.end == RunEnd::OperatorStop,
        fault: progress.fault,
        fault_tick: progress.fault_tick,
        task_finished: engine.task().is_some_and(|t| t.is_finished()),
        states: progress.states,
        last_command_v: progress.last_command_v,
        motors_stopped: stop_error.is_none(),
        stop_error,
    }
}

/// What the loop ticks with.
struct Ticking<'a, H, C> {
    hardware: &'a mut H,
    engine: &'a mut Engine,
    clock: &'a mut C,
    config: &'a RunnerConfig,
    monitor: &'a SafetyMonitor,
    stats: &'a TimingStats,
    stop: &'a AtomicBool,
}

impl<H: Hardware, C: Clock> Ticking<'_, H, C> {
    fn tick_loop(
        &mut self,
        source: &mut impl Source,
        observer: &mut impl TickObserver,
        progress: &mut Progress,
    ) {
        let Ticking {
            hardware,
            engine,
            clock,
            config,
            monitor,
            stats,
            stop,
        } = self;
        let mut builder = StateBuilder::new();
        let mut retracting = false;
        let period = config.period_ns.max(1);
        let mut next = clock.now_ns() + period;
        let mut index = 0u64;
        if config.max_ticks == Some(0) {
            return;
        }
        loop {
            clock.sleep_until(next);
            let wake = clock.now_ns();
            stats.jitter.record(wake.saturating_sub(next));
            if stop.load(Ordering::Relaxed) {
                progress.end = RunEnd::Signal;
                return;
            }
            let frame = match hardware.read_sensors() {
                Ok(f) => f,
                Err(e) => {
                    progress.fault(SafetyFault::Hardware(e), index);
                    progress.end = RunEnd::Fault;
                    return;
                }
            };
            let mut step = Step {
                index,
                frame: &frame,
                engine,
                builder: &mut builder,
                commanded: false,
                stop_motors: false,
            };
            source.before_step(&mut step);
            if step.stop_motors {
                progress.end = RunEnd::OperatorStop;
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
                progress.fault(f, index);
            }
            let info = TickInfo {
                index,
                deadline_ns: next,
                wake_ns: wake,
            };
            let written = if cut {
                false
            } else {
                let command = MotorCommand {
                    voltage_v: out.voltage_v,
                };
                match hardware.write_command(&command) {
                    Ok(()) => {
                        progress.last_command_v = command.voltage_v;
                        true
                    }
                    Err(e) => {
                        progress.fault(SafetyFault::Hardware(e), index);
                        false
                    }
                }
            };
            let verdict = TickVerdict {
                safety_fault: progress.fault.as_ref().map_or(0, |f| f.code()),
                cut: !written,
            };
            let state = builder.build(&info, &frame, &out, verdict.safety_fault, verdict.cut, 0);
            progress.states += 1;
            observer.observe(&Tick {
                info,
                frame: &frame,
                out: &out,
                state: &state,
                verdict,
            });
            if !written {
                progress.end = RunEnd::Fault;
                return;
            }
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
                    progress.fault(SafetyFault::Overruns(total), index);
                    progress.end = RunEnd::Fault;
                    return;
                }
            }
            if source.done(engine) {
                progress.end = RunEnd::SourceDone;
                return;
            }
            if config.max_ticks.is_some_and(|m| index >= m) {
                progress.end = RunEnd::MaxTicks;
                return;
            }
        }
    }
}
