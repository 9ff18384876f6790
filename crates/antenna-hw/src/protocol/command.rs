//! Operator commands over iceoryx2: [`AntennaCommand`] in, [`CommandReply`] out, both plain
//! `#[repr(C)]` data with stable type names (Python's ctypes structures match them).
//!
//! The engine's tick decodes and validates each command ([`decode`], then
//! `Engine::command`); a refused command is answered with a code and the reason in words.

use antenna_core::config::ControlMode;
use antenna_core::engine::{CommandRefusal, EngineCommand};
use iceoryx2::prelude::ZeroCopySend;

/// Bumped with every change of [`AntennaCommand`] or [`CommandReply`].
pub const COMMAND_VERSION: u32 = 1;
pub const COMMAND_TYPE_NAME: &str = "antenna::AntennaCommand";
pub const REPLY_TYPE_NAME: &str = "antenna::CommandReply";
/// Room for the reason, NUL-terminated UTF-8.
pub const REASON_BYTES: usize = 112;

/// What [`AntennaCommand::kind`] asks.
pub mod kind {
    /// `mode`: 0 motor only, 1 complete, 2 integer.
    pub const SET_MODE: u32 = 1;
    /// `target_rad` in `duration_s`.
    pub const SET_TARGET: u32 = 2;
    pub const START_TASK: u32 = 3;
    pub const STOP_TASK: u32 = 4;
    /// Zero volts and the run ends (as SIGTERM would).
    pub const STOP_MOTORS: u32 = 5;
}

#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("antenna::AntennaCommand")]
#[repr(C)]
pub struct AntennaCommand {
    pub version: u32,
    pub kind: u32,
    /// Chosen by the sender; the reply carries it back.
    pub id: u64,
    pub mode: u32,
    pub reserved: u32,
    pub target_rad: [f64; 2],
    pub duration_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("antenna::CommandReply")]
#[repr(C)]
pub struct CommandReply {
    pub version: u32,
    /// 1 accepted, 0 refused.
    pub accepted: u32,
    pub id: u64,
    /// The tick before which the command was applied (or refused).
    pub tick: u64,
    /// 0 when accepted, else a [`refusal`] code.
    pub code: u32,
    pub reserved: u32,
    pub reason: [u8; REASON_BYTES],
}

/// Codes of [`CommandReply::code`].
pub mod refusal {
    pub const VERSION: u32 = 1;
    pub const UNKNOWN_KIND: u32 = 2;
    pub const BAD_MODE: u32 = 3;
    pub const TASK_RUNNING: u32 = 10;
    pub const NO_TASK: u32 = 11;
    pub const NON_FINITE_TARGET: u32 = 12;
    pub const TARGET_OUT_OF_RANGE: u32 = 13;
    pub const MOVE_TOO_FAST: u32 = 14;
    pub const CONTROLLER_FAULTED: u32 = 15;
    pub const TASK_UNAVAILABLE: u32 = 16;
    /// The tick took another command already (one a tick): try again.
    pub const BUSY: u32 = 17;
}

/// A command as the engine understands it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decoded {
    Engine(EngineCommand),
    StopMotors,
}

/// A refusal: its code and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Refused {
    pub code: u32,
    pub reason: &'static str,
}

impl From<CommandRefusal> for Refused {
    fn from(r: CommandRefusal) -> Self {
        use CommandRefusal as R;
        let (code, reason) = match r {
            R::TaskRunning => (
                refusal::TASK_RUNNING,
                "a task is running: it sets the mode and the target",
            ),
            R::NoTask => (refusal::NO_TASK, "no task is running"),
            R::NonFiniteTarget => (refusal::NON_FINITE_TARGET, "the target is not finite"),
            R::TargetOutOfRange => (
                refusal::TARGET_OUT_OF_RANGE,
                "the target lies beyond the travel limits (less 0.05 rad)",
            ),
            R::MoveTooFast => (
                refusal::MOVE_TOO_FAST,
                "the move is too fast (under 0.1 s, or over 2 rad/s on average)",
            ),
            R::ControllerFaulted => (
                refusal::CONTROLLER_FAULTED,
                "the controller has faulted: only a stop is accepted",
            ),
            R::TaskUnavailable => (
                refusal::TASK_UNAVAILABLE,
                "the exploration task cannot be built from this configuration",
            ),
        };
        Refused { code, reason }
    }
}

/// The command's meaning, or why it has none.
pub fn decode(c: &AntennaCommand) -> Result<Decoded, Refused> {
    if c.version != COMMAND_VERSION {
        return Err(Refused {
            code: refusal::VERSION,
            reason: "command version differs from the engine's",
        });
    }
    Ok(match c.kind {
        kind::SET_MODE => Decoded::Engine(EngineCommand::SetMode(match c.mode {
            0 => ControlMode::MotorOnly,
            1 => ControlMode::Complete,
            2 => ControlMode::Integer,
            _ => {
                return Err(Refused {
                    code: refusal::BAD_MODE,
                    reason: "mode must be 0 (motor only), 1 (complete) or 2 (integer)",
                });
            }
        })),
        kind::SET_TARGET => Decoded::Engine(EngineCommand::SetTarget {
            target_rad: c.target_rad,
            duration_s: c.duration_s,
        }),
        kind::START_TASK => Decoded::Engine(EngineCommand::StartTask),
        kind::STOP_TASK => Decoded::Engine(EngineCommand::StopTask),
        kind::STOP_MOTORS => Decoded::StopMotors,
        _ => {
            return Err(Refused {
                code: refusal::UNKNOWN_KIND,
                reason: "unknown command kind",
            });
        }
    })
}

impl AntennaCommand {
    pub fn new(kind: u32, id: u64) -> Self {
        Self {
            version: COMMAND_VERSION,
            kind,
            id,
            mode: 0,
            reserved: 0,
            target_rad: [0.0; 2],
            duration_s: 0.0,
        }
    }
}

impl CommandReply {
    pub fn new(id: u64, tick: u64, outcome: Result<(), Refused>) -> Self {
        let mut reply = Self {
            version: COMMAND_VERSION,
            accepted: u32::from(outcome.is_ok()),
            id,
            tick,
            code: 0,
            reserved: 0,
            reason: [0; REASON_BYTES],
        };
        if let Err(r) = outcome {
            reply.code = r.code;
            let n = r.reason.len().min(REASON_BYTES - 1);
            reply.reason[..n].copy_from_slice(&r.reason.as_bytes()[..n]);
        }
        reply
    }

    /// The reason, as text.
    pub fn reason(&self) -> &str {
        let end = self
            .reason
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(REASON_BYTES);
        std::str::from_utf8(&self.reason[..end]).unwrap_or("")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_commands_are_refused_with_a_reason() {
        let mut c = AntennaCommand::new(kind::SET_MODE, 7);
        c.mode = 9;
        let r = decode(&c).unwrap_err();
        assert_eq!(r.code, refusal::BAD_MODE);
        c.version = 0;
        assert_eq!(decode(&c).unwrap_err().code, refusal::VERSION);
        assert_eq!(
            decode(&AntennaCommand::new(99, 1)).unwrap_err().code,
            refusal::UNKNOWN_KIND
        );
        let reply = CommandReply::new(7, 3, Err(r));
        assert_eq!(reply.accepted, 0);
        assert!(reply.reason().starts_with("mode must be"));
        assert_eq!(CommandReply::new(7, 3, Ok(())).reason(), "");
    }

    #[test]
    fn layouts_have_no_padding() {
        assert_eq!(core::mem::size_of::<AntennaCommand>(), 48);
        assert_eq!(core::mem::size_of::<CommandReply>(), 32 + REASON_BYTES);
    }
}
