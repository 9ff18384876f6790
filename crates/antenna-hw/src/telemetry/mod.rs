//! The engine live, in iceoryx2 shared memory.
//!
//! - [`ipc`]: the services (state, meta, command), the engine's endpoint and a subscriber.
//! - [`Publish`]: the runner's observer that publishes every tick's state; [`Commands`]: the
//!   runner's source that takes the operators' commands (one a tick) before the engine steps.
//!   Neither allocates; iceoryx2 0.10's loan allocates one small block per published sample
//!   (counted by the no-allocation tests).
//! - [`foxglove`] (feature `foxglove`): the live view in Foxglove, served off the tick's thread.

#[cfg(feature = "foxglove")]
pub mod foxglove;
pub mod ipc;

use crate::protocol::command::CommandReply;
use crate::runtime::{Source, Step, Tick, TickObserver};
use ipc::{EngineEndpoint, IpcError};

/// Publishes every tick's state on the endpoint; a failure is counted, never fatal.
pub struct Publish<'a> {
    endpoint: &'a EngineEndpoint,
    /// States handed to iceoryx2, and those it refused.
    pub published: u64,
    pub failures: u64,
    pub first_error: Option<IpcError>,
}

impl<'a> Publish<'a> {
    pub fn new(endpoint: &'a EngineEndpoint) -> Self {
        Self {
            endpoint,
            published: 0,
            failures: 0,
            first_error: None,
        }
    }
}

impl TickObserver for Publish<'_> {
    fn observe(&mut self, tick: &Tick<'_>) {
        match self.endpoint.publish(tick.state) {
            Ok(()) => self.published += 1,
            Err(e) => {
                self.failures += 1;
                self.first_error.get_or_insert(e);
            }
        }
    }
}

/// Takes the operators' commands from the endpoint, one a tick, and answers each with its
/// outcome; a tick that took a command from another source leaves them waiting.
pub struct Commands<'a> {
    endpoint: &'a EngineEndpoint,
    /// The first failure to serve (the run goes on).
    pub first_error: Option<IpcError>,
}

impl<'a> Commands<'a> {
    pub fn new(endpoint: &'a EngineEndpoint) -> Self {
        Self {
            endpoint,
            first_error: None,
        }
    }
}

impl Source for Commands<'_> {
    fn before_step(&mut self, step: &mut Step<'_>) {
        if !step.can_command() {
            return;
        }
        let tick = step.index();
        let served = self.endpoint.serve_commands(|c| {
            let outcome = step.command(c);
            CommandReply::new(c.id, tick, outcome)
        });
        if let Err(e) = served {
            self.first_error.get_or_insert(e);
        }
    }
}
