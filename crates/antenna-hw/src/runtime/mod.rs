//! The robot's runtime: the 1 kHz runner with its clock, timing statistics, real-time setup,
//! signal handling and the safety monitor.
//!
//! - [`runner`]: the loop every run goes through: absolute deadlines, the overrun policy, the
//!   [`Source`] that drives the engine, safety every tick, the tick's record to the
//!   [`TickObserver`]s, zero volts on every way out (a fault, the end, SIGINT/SIGTERM, a panic).
//! - [`clock`]: the monotonic clock (`clock_nanosleep` with `TIMER_ABSTIME`), a simulated one,
//!   and the naive relative sleep the benchmark compares against.
//! - [`stats`]: jitter and work histograms, lock-free, readable while the run goes.
//! - [`safety`]: the faults and their reactions.
//! - [`rt`]: SCHED_FIFO, mlockall, CPU affinity, each a warning when refused.
//! - [`signals`]: SIGINT/SIGTERM set a flag the runner reads each tick.
//! - [`inject`]: a `Hardware` wrapper that injects faults, for tests and drills.
//! - [`watchdog`]: a thread that notices a tick thread that is stuck, or deaf to a stop.

pub mod clock;
pub mod inject;
pub mod rt;
pub mod runner;
pub mod safety;
pub mod signals;
pub mod stats;
pub mod watchdog;

pub use clock::{Clock, MonotonicClock, RelativeSleepClock, SimulatedClock};
pub use runner::{
    ObserveFn, RunEnd, RunReport, RunnerConfig, Source, Step, Tick, TickInfo, TickObserver,
    TickVerdict, observe_fn, run,
};
pub use safety::{Reaction, SafetyFault, SafetyMonitor};
pub use stats::{TimingSnapshot, TimingStats};
pub use watchdog::{Stuck, StuckHandler, StuckLimits};
