//! A controller of `antenna-core` driving the twin tick by tick, exactly as it would drive the
//! robot: read the sensor frame, step the controller, write the voltages.

use antenna_core::config::ControlMode;
use antenna_core::control::{ControlInput, Controller};
use antenna_core::frames;
use antenna_core::trajectory::ReferenceSample;

use super::{Plant, Recording, Signals, TwinError};

/// The controller's signals, flat per signal like [`Recording`].
pub const CONTROL_SIGNALS_F64: &[(&str, usize)] = &[
    ("motor_reference_rad", 2),
    ("torque_error_nm", 2),
    ("commanded_voltage_v", 2),
];

/// What the controller did at every tick of a closed-loop run.
#[derive(Debug, Clone, Default)]
pub struct ControlRecording {
    pub ticks: usize,
    /// One vector per entry of [`CONTROL_SIGNALS_F64`].
    pub f64s: Vec<Vec<f64>>,
    /// The controller saw its output saturated (2 per tick).
    pub saturated: Vec<bool>,
    /// 0 without a fault, else [`antenna_core::control::ControlFault::code`].
    pub fault: Vec<i64>,
    /// 0 motor only, 1 complete, 2 integer.
    pub mode: Vec<i64>,
}

impl ControlRecording {
    fn with_capacity(ticks: usize) -> Self {
        Self {
            ticks: 0,
            f64s: CONTROL_SIGNALS_F64
                .iter()
                .map(|(_, k)| Vec::with_capacity(ticks * k))
                .collect(),
            saturated: Vec::with_capacity(2 * ticks),
            fault: Vec::with_capacity(ticks),
            mode: Vec::with_capacity(ticks),
        }
    }
}

/// A closed-loop experiment: the tip reference of every tick, and mode switches.
#[derive(Debug, Clone, Copy)]
pub struct ClosedLoopRun<'a> {
    pub reference: &'a [[ReferenceSample; 2]],
    /// (tick, mode): switch to `mode` before that tick.
    pub mode_switches: &'a [(usize, ControlMode)],
    pub point_arc_lengths_m: &'a [f64],
}

/// The control mode as recorded: 0 motor only, 1 complete, 2 integer.
pub(super) fn mode_code(mode: ControlMode) -> i64 {
    match mode {
        ControlMode::MotorOnly => 0,
        ControlMode::Complete => 1,
        ControlMode::Integer => 2,
    }
}

impl Plant {
    /// Run `controller` against the twin. A controller fault is recorded and the run goes on
    /// (the controller then commands zero volts, as on the robot); a twin error stops the run
    /// and comes back with the recordings of the ticks before it.
    pub fn run_closed_loop(
        &mut self,
        controller: &mut Controller,
        run: ClosedLoopRun<'_>,
    ) -> (Recording, ControlRecording, Result<(), TwinError>) {
        let ticks = run.reference.len();
        let bad_point = run.point_arc_lengths_m.iter().find(|s| !s.is_finite());
        let late_switch = run.mode_switches.iter().find(|(t, _)| *t >= ticks);
        if bad_point.is_some() || late_switch.is_some() {
            let err = TwinError::Input(match (bad_point, late_switch) {
                (Some(bad), _) => format!("recorded points need finite arc lengths, got {bad}"),
                (_, Some((t, _))) => {
                    format!("a mode switch at tick {t} lies beyond the run's {ticks} ticks")
                }
                _ => unreachable!(),
            });
            return (
                Recording::with_capacity(0, &[], Signals::all()),
                ControlRecording::with_capacity(0),
                Err(err),
            );
        }
        let mut rec = Recording::with_capacity(ticks, run.point_arc_lengths_m, Signals::all());
        let mut control = ControlRecording::with_capacity(ticks);
        for (k, reference) in run.reference.iter().enumerate() {
            for &(_, mode) in run.mode_switches.iter().filter(|(t, _)| *t == k) {
                controller.set_mode(mode);
            }
            let frame = self.frame();
            let input = ControlInput {
                reference: *reference,
                encoder_rad: frame.encoder_rad,
                coupling_torque_nm: frames::coupling_torques(&frame.wrench.torque_nm),
            };
            let out = controller.step(&input);
            if let Err(e) = self.step_voltage(out.voltage_v) {
                return (rec, control, Err(e));
            }
            self.record(&mut rec);
            let rows: [&[f64]; 3] = [
                &out.motor_reference_rad,
                &out.torque_error_nm,
                &out.voltage_v,
            ];
            for (dst, src) in control.f64s.iter_mut().zip(rows) {
                dst.extend_from_slice(src);
            }
            control.saturated.extend_from_slice(&out.saturated);
            control.fault.push(out.fault.map(|f| f.code()).unwrap_or(0));
            control.mode.push(mode_code(controller.mode()));
            control.ticks += 1;
        }
        (rec, control, Ok(()))
    }
}
