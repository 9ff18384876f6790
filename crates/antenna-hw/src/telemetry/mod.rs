//! The engine's state, live and recorded.
//!
//! - [`state`]: [`AntennaState`], the fixed-size `#[repr(C)]` sample of one tick, its field
//!   table and the builder that fills it.
//! - [`command`]: operator commands and their replies.
//! - [`ipc`]: the iceoryx2 services (state, meta, command), the engine's endpoint and a
//!   subscriber.
//! - [`Telemetry`]: the runner's observer that builds, publishes and (on a simulated run)
//!   records each tick, and answers commands before the engine steps. It allocates nothing
//!   itself; iceoryx2 0.10's loan allocates one small block per published sample (counted by
//!   the no-allocation tests).

pub mod command;
pub mod ipc;
pub mod state;

use antenna_core::engine::{Engine, EngineOutput};
use antenna_core::exploration::{ContactedPoint, TaskEvent};

use crate::hardware::SensorFrame;
use crate::logging::LogWriter;
use crate::runtime::{TickInfo, TickObserver, TickVerdict};
use command::{AntennaCommand, CommandReply, Decoded, Refused, decode};
use ipc::EngineEndpoint;
pub use state::{AntennaState, StateBuilder};

/// CLOCK_MONOTONIC in ns (the clock subscribers in other processes read too).
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid pointer to a timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Apply an operator's command before the engine's next tick, and note it for the next
/// state: its outcome, and whether it stops the motors (which ends the run).
pub fn apply_command(
    engine: &mut Engine,
    builder: &mut StateBuilder,
    command: &AntennaCommand,
) -> (Result<(), Refused>, bool) {
    let (outcome, stop) = match decode(command) {
        Ok(Decoded::StopMotors) => (Ok(()), true),
        Ok(Decoded::Engine(c)) => (engine.command(c).map_err(Refused::from), false),
        Err(r) => (Err(r), false),
    };
    builder.command_handled(command, outcome.err().map_or(0, |r| r.code));
    (outcome, stop)
}

/// The runner's observer: each tick's [`AntennaState`] to the iceoryx2 endpoint (if any) and
/// to a log written in the tick thread (for simulated runs, where nothing is real time);
/// commands from the endpoint applied before the engine steps; the taps kept.
pub struct Telemetry {
    builder: StateBuilder,
    endpoint: Option<EngineEndpoint>,
    log: Option<LogWriter>,
    /// The first failure to log (the run goes on; the log is closed and reported).
    pub log_error: Option<String>,
    /// Samples that could not be published (the run goes on).
    pub publish_failures: u64,
    pub first_publish_error: Option<String>,
    taps: Vec<ContactedPoint>,
    last: Option<AntennaState>,
}

impl Telemetry {
    /// `max_taps` bounds the taps kept (the list is sized here: the tick does not allocate).
    pub fn new(endpoint: Option<EngineEndpoint>, log: Option<LogWriter>, max_taps: usize) -> Self {
        Self {
            builder: StateBuilder::new(),
            endpoint,
            log,
            log_error: None,
            publish_failures: 0,
            first_publish_error: None,
            taps: Vec::with_capacity(max_taps),
            last: None,
        }
    }

    pub fn taps(&self) -> &[ContactedPoint] {
        &self.taps
    }
    /// The last state built.
    pub fn last_state(&self) -> Option<&AntennaState> {
        self.last.as_ref()
    }
    pub fn samples(&self) -> u64 {
        self.builder.sequence()
    }

    /// Close the log (if any): its summary, or the first error it met.
    pub fn finish(&mut self) -> Result<Option<crate::logging::LogSummary>, String> {
        let Some(log) = self.log.take() else {
            return match self.log_error.take() {
                Some(e) => Err(e),
                None => Ok(None),
            };
        };
        if let Some(e) = self.log_error.take() {
            return Err(e);
        }
        log.finish().map(Some).map_err(|e| e.to_string())
    }
}

impl TickObserver for Telemetry {
    fn before_step(&mut self, engine: &mut Engine) -> bool {
        let Some(endpoint) = &self.endpoint else {
            return false;
        };
        let mut stop = false;
        let tick = self.builder.sequence();
        let builder = &mut self.builder;
        let served = endpoint.serve_commands(|c| {
            let (outcome, stops) = apply_command(engine, builder, c);
            stop |= stops;
            CommandReply::new(c.id, tick, outcome)
        });
        if let Err(e) = served {
            self.first_publish_error.get_or_insert(e.to_string());
        }
        stop
    }

    fn observe(
        &mut self,
        tick: &TickInfo,
        frame: &SensorFrame,
        out: &EngineOutput,
        verdict: TickVerdict,
    ) {
        let state = self.builder.build(
            tick,
            frame,
            out,
            verdict.safety_fault,
            verdict.cut,
            monotonic_ns(),
        );
        if let Some(endpoint) = &self.endpoint
            && let Err(e) = endpoint.publish(&state)
        {
            self.publish_failures += 1;
            self.first_publish_error.get_or_insert(e.to_string());
        }
        if let Some(log) = self.log.as_mut()
            && let Err(e) = log.write_state(&state)
        {
            // A full disk must not stop the antenna: the log ends here and says why.
            self.log_error = Some(format!("the log stopped at tick {}: {e}", frame.tick));
            self.log = None;
        }
        if let Some(TaskEvent::Tapped(p)) = out.task.and_then(|t| t.event)
            && self.taps.len() < self.taps.capacity()
        {
            self.taps.push(p);
        }
        self.last = Some(state);
    }
}
