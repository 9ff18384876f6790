//! [`AntennaState`]: what the engine did at one tick, as one fixed-size `#[repr(C)]` value.
//!
//! It is published through iceoryx2 every tick and recorded in MCAP byte for byte. Its layout
//! is described once, by [`STATE_FIELDS`] (generated with the struct), from which come the
//! recorded schema (a ROS 2 message definition, decoded by Foxglove and `mcap-ros2-support`)
//! and the layout Python checks its ctypes structure against. Every field is naturally aligned
//! and the struct has no padding, so its bytes are also its CDR encoding.
//!
//! Change a field, and bump [`STATE_VERSION`]: a subscriber built for another version is then
//! refused (iceoryx2 checks the type name, size and alignment; [`AntennaState::check`] the
//! version and the torn-sample guard).

use antenna_core::config::ControlMode;
use antenna_core::engine::EngineOutput;
use antenna_core::exploration::{Phase, StopReason, TaskEvent};
use antenna_core::frames;
use antenna_core::hardware::SensorFrame;
use iceoryx2::prelude::ZeroCopySend;
use nalgebra::Vector3;

use super::command::AntennaCommand;

/// The iceoryx2 type name of [`AntennaState`] (Python's ctypes structure says the same).
pub const STATE_TYPE_NAME: &str = "antenna::AntennaState";
/// Bumped with every change of [`AntennaState`]'s fields.
pub const STATE_VERSION: u32 = 3;
/// The ROS 2 message name of the recorded schema.
pub const STATE_SCHEMA_NAME: &str = "antenna_msgs/msg/AntennaState";
/// "No tick" in the tick fields.
pub const NO_TICK: u64 = u64::MAX;

/// A primitive of the state's layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldType {
    F64,
    U64,
    U32,
}

impl FieldType {
    pub fn size(self) -> usize {
        match self {
            FieldType::F64 | FieldType::U64 => 8,
            FieldType::U32 => 4,
        }
    }
    /// The ROS 2 message type.
    pub fn ros2(self) -> &'static str {
        match self {
            FieldType::F64 => "float64",
            FieldType::U64 => "uint64",
            FieldType::U32 => "uint32",
        }
    }
    /// The name Python's layout check uses ("f64", "u64", "u32", as iceoryx2 names them).
    pub fn name(self) -> &'static str {
        match self {
            FieldType::F64 => "f64",
            FieldType::U64 => "u64",
            FieldType::U32 => "u32",
        }
    }
}

/// One field of [`AntennaState`]: its name, element type, element count and byte offset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    pub name: &'static str,
    pub ty: FieldType,
    pub count: usize,
    pub offset: usize,
}

macro_rules! field_type {
    (f64) => {
        FieldType::F64
    };
    (u64) => {
        FieldType::U64
    };
    (u32) => {
        FieldType::U32
    };
}

/// The struct and its field table from one list, so the two cannot disagree.
macro_rules! state_payload {
    ($(#[$meta:meta])* pub struct $name:ident {
        $($(#[doc = $doc:literal])* $field:ident : $ty:tt [$count:literal],)*
    }) => {
        $(#[$meta])*
        pub struct $name {
            $($(#[doc = $doc])* pub $field: [$ty; $count],)*
        }
        /// The fields of [`AntennaState`], in order.
        pub const STATE_FIELDS: &[Field] = &[
            $(Field {
                name: stringify!($field),
                ty: field_type!($ty),
                count: $count,
                offset: core::mem::offset_of!($name, $field),
            },)*
        ];
    };
}

state_payload! {
    /// The state at one tick. Angles in rad, lengths in m, forces in N, torques in N m, volts.
    /// Scalars are arrays of one so that every field has the same shape in the table; bit sets
    /// and codes are documented on their fields. NaN means "not available".
    #[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
    #[type_name("antenna::AntennaState")]
    #[repr(C)]
    pub struct AntennaState {
        /// [`STATE_VERSION`].
        version: u32[1],
        /// 0 motor only, 1 complete, 2 integer.
        control_mode: u32[1],
        /// Where the reference came from: 0 holding, 1 an operator's target move, 2 the
        /// exploration task, 3 a reference followed tick by tick.
        reference_source: u32[1],
        /// The controller's fault: 0 none, 1 a non-finite input, 2 + axis an actuator
        /// saturated too long (see `ControlFault::code`).
        controller_fault: u32[1],
        /// The engine's tick index.
        tick: u64[1],
        /// Samples published before this one by this publisher: a gap is a lost sample.
        sequence: u64[1],
        /// CLOCK_MONOTONIC when the sample was handed to iceoryx2 (ns): 0 in a state that was
        /// not published (the runner's record, a simulated run's log).
        publish_time_ns: u64[1],
        /// The tick's deadline and wake-up on the runner's clock (ns).
        deadline_ns: u64[1],
        wake_ns: u64[1],
        /// The sensors' time (s).
        time_s: f64[1],
        /// Motor angles theta1, theta2 (beam side).
        encoder_rad: f64[2],
        /// The force/torque sensor in X', Y', Z'.
        force_n: f64[3],
        torque_nm: f64[3],
        /// Bits 0-3: azimuth min, azimuth max, attitude min, attitude max.
        limit_switches: u32[1],
        /// Bit 0: the F/T sensor saturated; bit 1: the detectors refused the sample.
        sensor_flags: u32[1],
        /// The tip reference phi*, its rate and its acceleration (what the controller reads).
        reference_rad: f64[2],
        reference_rate_rad_s: f64[2],
        reference_accel_rad_s2: f64[2],
        /// theta*, the motor references of the inner loops.
        motor_reference_rad: f64[2],
        /// The command (zero on the tick the motors were cut).
        voltage_v: f64[2],
        torque_error_nm: f64[2],
        /// Gamma1, Gamma2.
        coupling_torque_nm: f64[2],
        /// The estimated tip: its angles phi1, phi2, world position and deflections.
        tip_angles_rad: f64[2],
        tip_position_m: f64[3],
        tip_deflection_m: f64[2],
        /// The dynamic observer's tip: world position, velocity and deflections.
        observed_tip_position_m: f64[3],
        observed_tip_velocity_m_s: f64[3],
        observed_tip_deflection_m: f64[2],
        deflection_bound_m: f64[1],
        /// |r^f|, d|r^f|/dt, |s^f|, d|s^f|/dt.
        detector_signals: f64[4],
        /// Bits 0-3: the detector fired at this tick.
        detector_fired: u32[1],
        /// Bits 0-3: the detector is latched (fired, not yet re-armed).
        detector_latched: u32[1],
        /// The tick each detector last fired ([`NO_TICK`]: never or re-armed).
        detector_latched_tick: u64[4],
        /// 0 free, 1 a detector is latched, 2 the task presses or holds a contact.
        contact_state: u32[1],
        /// 0 no task, else the exploration phase's code + 1.
        task_phase: u32[1],
        /// 0 none, else the task's stop reason's code (see [`stop_reason_code`]).
        task_stop_reason: u32[1],
        /// Taps made so far.
        taps: u32[1],
        /// The last tap: x_c, its world point, its detection tick.
        contact_arc_length_m: f64[1],
        contact_point_m: f64[3],
        contact_tick: u64[1],
        /// The operator's command handled before this tick (one at most per tick): its kind
        /// (0: none), 0 if accepted or its refusal code, the commands handled so far, its mode.
        command_kind: u32[1],
        command_refusal: u32[1],
        commands: u32[1],
        command_mode: u32[1],
        command_id: u64[1],
        command_target_rad: f64[2],
        command_duration_s: f64[1],
        /// Bit 0 controller fault, bit 1-2 actuator saturated (azimuth, attitude), bit 3 a
        /// safety fault was seen (see `safety_fault`), bit 4 the motors were cut at this tick.
        fault_flags: u32[1],
        /// 0 none, else the runner's safety fault's code (see `SafetyFault::code`).
        safety_fault: u32[1],
        /// Equal to `sequence`: a sample whose two ends disagree was torn.
        sequence_check: u64[1],
    }
}

/// Bits of [`AntennaState::fault_flags`].
pub mod fault_bits {
    pub const CONTROLLER: u32 = 1 << 0;
    pub const SATURATED_AZIMUTH: u32 = 1 << 1;
    pub const SATURATED_ATTITUDE: u32 = 1 << 2;
    pub const SAFETY: u32 = 1 << 3;
    pub const CUT: u32 = 1 << 4;
}

/// What is wrong with a received sample.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StateCheckError {
    #[error("state version {got}, this build reads version {expected}")]
    Version { got: u32, expected: u32 },
    #[error("torn sample: sequence {sequence} but check {check}")]
    Torn { sequence: u64, check: u64 },
}

impl Default for AntennaState {
    fn default() -> Self {
        // Plain data: all zeros is a valid value; NaN where zero would be a lie.
        let mut s: AntennaState = unsafe { core::mem::zeroed() };
        s.version = [STATE_VERSION];
        s.tip_angles_rad = [f64::NAN; 2];
        s.tip_position_m = [f64::NAN; 3];
        s.tip_deflection_m = [f64::NAN; 2];
        s.observed_tip_position_m = [f64::NAN; 3];
        s.observed_tip_velocity_m_s = [f64::NAN; 3];
        s.observed_tip_deflection_m = [f64::NAN; 2];
        s.contact_arc_length_m = [f64::NAN];
        s.contact_point_m = [f64::NAN; 3];
        s.contact_tick = [NO_TICK];
        s.detector_latched_tick = [NO_TICK; 4];
        s
    }
}

impl AntennaState {
    pub const SIZE: usize = core::mem::size_of::<AntennaState>();

    /// The version and the torn-sample guard.
    pub fn check(&self) -> Result<(), StateCheckError> {
        if self.version[0] != STATE_VERSION {
            return Err(StateCheckError::Version {
                got: self.version[0],
                expected: STATE_VERSION,
            });
        }
        if self.sequence[0] != self.sequence_check[0] {
            return Err(StateCheckError::Torn {
                sequence: self.sequence[0],
                check: self.sequence_check[0],
            });
        }
        Ok(())
    }

    /// The state's bytes (its CDR body as well).
    pub fn as_bytes(&self) -> &[u8] {
        // SAFETY: repr(C) plain data without padding (checked by a test), so every byte is
        // initialised.
        unsafe { core::slice::from_raw_parts((self as *const Self).cast::<u8>(), Self::SIZE) }
    }

    /// A state from its bytes; None for a wrong length.
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != Self::SIZE {
            return None;
        }
        let mut s = Self::default();
        // SAFETY: every bit pattern is a valid AntennaState (integers and floats only).
        unsafe {
            core::ptr::copy_nonoverlapping(
                bytes.as_ptr(),
                (&mut s as *mut Self).cast::<u8>(),
                Self::SIZE,
            );
        }
        Some(s)
    }
}

/// The ROS 2 package the state's message belongs to (`ros2/antenna_msgs/` in the repository).
pub const MSG_PACKAGE: &str = "antenna_msgs";

/// The codes and bits of the state's fields, as the constants of its ROS 2 message: (the field
/// they belong to, the constant's name, its value), from the engine's own codes.
pub fn state_constants() -> Vec<(&'static str, String, u32)> {
    use antenna_core::exploration::Phase;
    let mut out = Vec::new();
    let mut push = |field: &'static str, name: &str, value: u32| {
        out.push((field, name.to_uppercase(), value));
    };
    for (mode, name) in [
        (ControlMode::MotorOnly, "motor_only"),
        (ControlMode::Complete, "complete"),
        (ControlMode::Integer, "integer"),
    ] {
        push(
            "control_mode",
            &format!("control_mode_{name}"),
            control_mode_code(mode),
        );
    }
    use antenna_core::engine::ReferenceSource as R;
    for (source, name) in [
        (R::Hold, "hold"),
        (R::Target, "target"),
        (R::Task, "task"),
        (R::Followed, "followed"),
    ] {
        push(
            "reference_source",
            &format!("reference_{name}"),
            source.code(),
        );
    }
    for (name, code) in [
        ("none", 0),
        ("non_finite_input", 1),
        ("saturated_azimuth", 2),
        ("saturated_attitude", 3),
        ("non_finite_output", 4),
    ] {
        push(
            "controller_fault",
            &format!("controller_fault_{name}"),
            code,
        );
    }
    for (i, name) in ["azimuth_min", "azimuth_max", "attitude_min", "attitude_max"]
        .iter()
        .enumerate()
    {
        push("limit_switches", &format!("limit_{name}"), 1 << i);
    }
    push("sensor_flags", "sensor_wrench_saturated", 1);
    push("sensor_flags", "sensor_detectors_refused", 2);
    for (i, name) in ["r", "dr", "s", "ds"].iter().enumerate() {
        push("detector_fired", &format!("detector_{name}"), 1 << i);
    }
    for (name, code) in [("free", 0), ("latched", 1), ("pressing", 2)] {
        push("contact_state", &format!("contact_{name}"), code);
    }
    push("task_phase", "phase_no_task", 0);
    for phase in [
        Phase::Position,
        Phase::Settle,
        Phase::Arm,
        Phase::Approach,
        Phase::Press,
        Phase::Hold,
        Phase::Release,
        Phase::Retract,
        Phase::StepUp,
        Phase::Abort,
        Phase::Done,
        Phase::Stopped,
    ] {
        let code = phase.code() as u32 + 1;
        push("task_phase", &format!("phase_{}", phase.name()), code);
    }
    push("task_stop_reason", "stop_none", 0);
    for reason in [
        StopReason::DeflectionLimit,
        StopReason::Operator,
        StopReason::Safety,
        StopReason::SensorFault,
        StopReason::ControllerFault,
        StopReason::DetectorNotArmed,
    ] {
        push(
            "task_stop_reason",
            &format!("stop_{}", reason.name()),
            stop_reason_code(reason),
        );
    }
    {
        use super::command::kind;
        for (name, code) in [
            ("none", 0),
            ("set_mode", kind::SET_MODE),
            ("set_target", kind::SET_TARGET),
            ("start_task", kind::START_TASK),
            ("stop_task", kind::STOP_TASK),
            ("stop_motors", kind::STOP_MOTORS),
        ] {
            push("command_kind", &format!("command_{name}"), code);
        }
        use super::command::refusal as r;
        for (name, code) in [
            ("accepted", 0),
            ("version", r::VERSION),
            ("unknown_kind", r::UNKNOWN_KIND),
            ("bad_mode", r::BAD_MODE),
            ("task_running", r::TASK_RUNNING),
            ("no_task", r::NO_TASK),
            ("non_finite_target", r::NON_FINITE_TARGET),
            ("target_out_of_range", r::TARGET_OUT_OF_RANGE),
            ("move_too_fast", r::MOVE_TOO_FAST),
            ("controller_faulted", r::CONTROLLER_FAULTED),
            ("task_unavailable", r::TASK_UNAVAILABLE),
            ("busy", r::BUSY),
        ] {
            push("command_refusal", &format!("refusal_{name}"), code);
        }
    }
    for (name, bit) in [
        ("controller", fault_bits::CONTROLLER),
        ("saturated_azimuth", fault_bits::SATURATED_AZIMUTH),
        ("saturated_attitude", fault_bits::SATURATED_ATTITUDE),
        ("safety", fault_bits::SAFETY),
        ("cut", fault_bits::CUT),
    ] {
        push("fault_flags", &format!("fault_bit_{name}"), bit);
    }
    {
        use crate::runtime::safety::SafetyFault as F;
        push("safety_fault", "safety_none", 0);
        // `Hardware` carries an error this table cannot make up: its code is `F::code`'s 6.
        for fault in [
            F::LimitSwitch([false; 4]),
            F::Controller(0),
            F::Deflection { bound_m: 0.0 },
            F::WrenchRange,
            F::NonFiniteSensor,
            F::Overruns(0),
            F::Panic(String::new()),
        ] {
            push(
                "safety_fault",
                &format!("safety_{}", fault.name()),
                fault.code(),
            );
        }
        push("safety_fault", "safety_hardware", 6);
    }
    out.sort_by_key(|c| (STATE_FIELDS.iter().position(|f| f.name == c.0), c.2));
    out
}

/// The state's ROS 2 message, `antenna_msgs/msg/AntennaState.msg` as shipped in `ros2/`: the
/// codes of its fields as constants, a `std_msgs/Header`, then [`STATE_FIELDS`].
pub fn ros2_message_definition() -> String {
    let mut text = String::from(
        "# What the antenna's engine did at one tick (antenna-hw's protocol/state.rs writes\n\
         # this file; a test keeps it equal to the schema the logs carry). SI units: rad, m, N,\n\
         # N m, V; NaN: not available. The constants of a bit set are its bits' values.\n",
    );
    let mut field = "";
    for (f, name, value) in state_constants() {
        if f != field {
            text += &format!("\n# {f}\n");
            field = f;
        }
        text += &format!("uint32 {name}={value}\n");
    }
    text +=
        "\n# stamp: the sensors' time as the log's time; frame_id: the frame of its positions\n";
    text += "std_msgs/Header header\n";
    text += &legacy_message_definition();
    text
}

/// The definition logs of version 1 carry: the fields alone, without a header.
pub fn legacy_message_definition() -> String {
    let mut text = String::new();
    for f in STATE_FIELDS {
        if f.count == 1 {
            text += &format!("{} {}\n", f.ty.ros2(), f.name);
        } else {
            text += &format!("{}[{}] {}\n", f.ty.ros2(), f.count, f.name);
        }
    }
    text
}

pub fn control_mode_code(mode: ControlMode) -> u32 {
    match mode {
        ControlMode::MotorOnly => 0,
        ControlMode::Complete => 1,
        ControlMode::Integer => 2,
    }
}

pub fn stop_reason_code(reason: StopReason) -> u32 {
    match reason {
        StopReason::DeflectionLimit => 1,
        StopReason::Operator => 2,
        StopReason::Safety => 3,
        StopReason::SensorFault => 4,
        StopReason::ControllerFault => 5,
        StopReason::DetectorNotArmed => 6,
    }
}

/// When a tick ran: its index in the run, its deadline and its wake-up on the runner's clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickInfo {
    pub index: u64,
    pub deadline_ns: u64,
    pub wake_ns: u64,
}

/// Builds each tick's [`AntennaState`], keeping what outlives a tick (the sequence, the last
/// tap, the stop reason). Allocation free.
#[derive(Debug, Clone, Default)]
pub struct StateBuilder {
    sequence: u64,
    taps: u32,
    stop_reason: u32,
    contact_arc_length_m: f64,
    contact_point_m: [f64; 3],
    contact_tick: u64,
    seen_tap: bool,
    commands: u32,
    pending_command: Option<(AntennaCommand, u32)>,
}

impl StateBuilder {
    pub fn new() -> Self {
        Self::default()
    }

    /// The command handled before the next tick, and its outcome (0 accepted, else the
    /// refusal code): the next state carries it.
    pub fn command_handled(&mut self, command: &AntennaCommand, refusal: u32) {
        self.commands += 1;
        self.pending_command = Some((*command, refusal));
    }

    /// Samples built so far.
    pub fn sequence(&self) -> u64 {
        self.sequence
    }

    /// The state of one tick. `safety_fault` is the runner's fault code (0 none); `cut` says
    /// the motors got zero volts at this tick instead of the engine's command.
    // Filled field by field in the struct's order, several of them only when known.
    #[allow(clippy::field_reassign_with_default)]
    pub fn build(
        &mut self,
        tick: &TickInfo,
        frame: &SensorFrame,
        out: &EngineOutput,
        safety_fault: u32,
        cut: bool,
        publish_time_ns: u64,
    ) -> AntennaState {
        if let Some(task) = out.task {
            match task.event {
                Some(TaskEvent::Tapped(p)) => {
                    self.taps += 1;
                    self.seen_tap = true;
                    self.contact_arc_length_m = p.contact.arc_length_m;
                    self.contact_point_m = p.position_m;
                    self.contact_tick = p.detection_tick;
                }
                Some(TaskEvent::Stopped(r)) => self.stop_reason = stop_reason_code(r),
                _ => {}
            }
        }
        let mut s = AntennaState::default();
        s.control_mode = [control_mode_code(out.mode)];
        s.reference_source = [out.reference_source.code()];
        s.controller_fault = [out.control.fault.map_or(0, |f| f.code() as u32)];
        s.tick = [frame.tick];
        s.sequence = [self.sequence];
        s.sequence_check = [self.sequence];
        s.publish_time_ns = [publish_time_ns];
        s.deadline_ns = [tick.deadline_ns];
        s.wake_ns = [tick.wake_ns];
        s.time_s = [frame.time_s];
        s.encoder_rad = frame.encoder_rad;
        s.force_n = frame.wrench.force_n;
        s.torque_nm = frame.wrench.torque_nm;
        s.limit_switches = [bits(&frame.limit_switches.as_array())];
        s.sensor_flags =
            [u32::from(frame.wrench_saturated) | (u32::from(out.detection.fault) << 1)];
        s.reference_rad = [out.reference[0].position, out.reference[1].position];
        s.reference_rate_rad_s = [out.reference[0].velocity, out.reference[1].velocity];
        s.reference_accel_rad_s2 = [out.reference[0].acceleration, out.reference[1].acceleration];
        s.motor_reference_rad = out.control.motor_reference_rad;
        s.voltage_v = if cut { [0.0; 2] } else { out.voltage_v };
        s.torque_error_nm = out.control.torque_error_nm;
        s.coupling_torque_nm = frames::coupling_torques(&frame.wrench.torque_nm);
        if let Some(tip) = out.tip {
            let (phi1, phi2) = frames::spherical_angles(&Vector3::from(tip.position_m));
            s.tip_angles_rad = [phi1, phi2];
            s.tip_position_m = tip.position_m;
            s.tip_deflection_m = tip.deflection_m;
        }
        if let Some(tip) = out.observed_tip {
            s.observed_tip_position_m = tip.position_m;
            s.observed_tip_velocity_m_s = tip.velocity_m_s;
            s.observed_tip_deflection_m = tip.deflection_m;
        }
        s.deflection_bound_m = [out.deflection_bound_m];
        s.detector_signals = out.detection.signals;
        s.detector_fired = [bits(&out.detection.fired)];
        let latched = out.detection.latched_tick.map(|t| t.is_some());
        s.detector_latched = [bits(&latched)];
        s.detector_latched_tick = out.detection.latched_tick.map(|t| t.unwrap_or(NO_TICK));
        let phase = out.task.map(|t| t.phase);
        let pressing = matches!(phase, Some(Phase::Press | Phase::Hold));
        s.contact_state = [if pressing {
            2
        } else if latched.iter().any(|&l| l) {
            1
        } else {
            0
        }];
        s.task_phase = [phase.map_or(0, |p| p.code() as u32 + 1)];
        s.task_stop_reason = [self.stop_reason];
        s.taps = [self.taps];
        if self.seen_tap {
            s.contact_arc_length_m = [self.contact_arc_length_m];
            s.contact_point_m = self.contact_point_m;
            s.contact_tick = [self.contact_tick];
        }
        s.commands = [self.commands];
        if let Some((c, refusal)) = self.pending_command.take() {
            s.command_kind = [c.kind];
            s.command_refusal = [refusal];
            s.command_mode = [c.mode];
            s.command_id = [c.id];
            s.command_target_rad = c.target_rad;
            s.command_duration_s = [c.duration_s];
        }
        let c = &out.control;
        s.fault_flags = [u32::from(c.fault.is_some())
            | (u32::from(c.saturated[0]) << 1)
            | (u32::from(c.saturated[1]) << 2)
            | (u32::from(safety_fault != 0) << 3)
            | (u32::from(cut) << 4)];
        s.safety_fault = [safety_fault];
        self.sequence += 1;
        s
    }
}

fn bits<const N: usize>(flags: &[bool; N]) -> u32 {
    flags
        .iter()
        .enumerate()
        .fold(0, |acc, (i, &b)| acc | (u32::from(b) << i))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_covers_the_struct_without_padding() {
        let mut next = 0;
        for f in STATE_FIELDS {
            assert_eq!(
                f.offset, next,
                "{} is not where the last field ended",
                f.name
            );
            assert_eq!(f.offset % f.ty.size(), 0, "{} is not aligned", f.name);
            next = f.offset + f.ty.size() * f.count;
        }
        assert_eq!(next, AntennaState::SIZE, "trailing padding");
        assert_eq!(core::mem::align_of::<AntennaState>(), 8);
        assert_eq!(STATE_FIELDS.last().unwrap().name, "sequence_check");
    }

    #[test]
    fn bytes_round_trip_and_the_guards_hold() {
        let s = AntennaState {
            sequence: [41],
            sequence_check: [41],
            encoder_rad: [0.25, -0.5],
            ..Default::default()
        };
        let back = AntennaState::from_bytes(s.as_bytes()).unwrap();
        assert_eq!(back.encoder_rad, s.encoder_rad);
        assert!(back.check().is_ok());
        assert!(AntennaState::from_bytes(&s.as_bytes()[1..]).is_none());
        let mut torn = back;
        torn.sequence_check = [40];
        assert!(matches!(torn.check(), Err(StateCheckError::Torn { .. })));
        let mut old = back;
        old.version = [STATE_VERSION + 1];
        assert!(matches!(old.check(), Err(StateCheckError::Version { .. })));
    }

    #[test]
    fn the_schema_names_every_field_with_its_type() {
        let text = legacy_message_definition();
        assert!(text.starts_with("uint32 version\n"));
        assert!(text.contains("float64[3] force_n\n"));
        assert!(text.contains("uint64[4] detector_latched_tick\n"));
        assert_eq!(text.lines().count(), STATE_FIELDS.len());
    }
}
