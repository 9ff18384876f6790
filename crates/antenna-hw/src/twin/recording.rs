//! Every signal and the ground truth of a run, tick by tick: one flat vector per signal, row
//! i of a signal with k components at `[i * k .. (i + 1) * k]`, ready to become a numpy array
//! without a copy.

use super::GroundTruth;
use crate::hardware::SensorFrame;

/// A signal's name and its number of components per tick.
pub const SIGNALS_F64: &[(&str, usize)] = &[
    ("time_s", 1),
    ("encoder_rad", 2),
    ("force_n", 3),
    ("torque_nm", 3),
    ("theta_rad", 2),
    ("theta_rate_rad_s", 2),
    ("theta_accel_rad_s2", 2),
    ("coupling_torque_nm", 2),
    ("true_force_n", 3),
    ("true_torque_nm", 3),
    ("tip_position_m", 3),
    ("tip_angles_rad", 2),
    ("tip_deflection_m", 2),
    ("voltage_v", 2),
    ("contact_arc_length_m", 1),
    ("contact_point_m", 3),
    ("contact_force_n", 3),
];

/// Boolean and integer signals.
pub const SIGNALS_BOOL: &[(&str, usize)] = &[
    ("limit_switches", 4),
    ("wrench_saturated", 1),
    ("voltage_saturated", 2),
    ("motor_stuck", 2),
    ("contact_active", 1),
];
pub const SIGNALS_I64: &[(&str, usize)] = &[
    ("tick", 1),
    ("substeps", 1),
    ("contact_object", 1),
    ("contact_onset_tick", 1),
];

#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub ticks: usize,
    pub f64s: Vec<Vec<f64>>,
    pub bools: Vec<Vec<bool>>,
    pub i64s: Vec<Vec<i64>>,
    /// Arc lengths whose world positions are recorded, and those positions (ticks x points x 3).
    pub point_arc_lengths_m: Vec<f64>,
    pub point_positions_m: Vec<f64>,
}

impl Recording {
    pub fn with_capacity(ticks: usize, point_arc_lengths_m: &[f64]) -> Self {
        Self {
            ticks: 0,
            f64s: SIGNALS_F64
                .iter()
                .map(|(_, k)| Vec::with_capacity(ticks * k))
                .collect(),
            bools: SIGNALS_BOOL
                .iter()
                .map(|(_, k)| Vec::with_capacity(ticks * k))
                .collect(),
            i64s: SIGNALS_I64
                .iter()
                .map(|(_, k)| Vec::with_capacity(ticks * k))
                .collect(),
            point_arc_lengths_m: point_arc_lengths_m.to_vec(),
            point_positions_m: Vec::with_capacity(ticks * point_arc_lengths_m.len() * 3),
        }
    }

    /// Append one tick; `points` are the world positions of `point_arc_lengths_m`.
    pub fn push(
        &mut self,
        frame: &SensorFrame,
        truth: &GroundTruth,
        points: impl Iterator<Item = [f64; 3]>,
    ) {
        let c = &truth.contact;
        let rows: [&[f64]; 17] = [
            &[truth.time_s],
            &frame.encoder_rad,
            &frame.wrench.force_n,
            &frame.wrench.torque_nm,
            &truth.theta_rad,
            &truth.theta_rate_rad_s,
            &truth.theta_accel_rad_s2,
            &truth.coupling_torque_nm,
            &truth.wrench.force_n,
            &truth.wrench.torque_nm,
            &truth.tip_position_m,
            &truth.tip_angles_rad,
            &truth.tip_deflection_m,
            &truth.voltage_v,
            &[if c.active { c.arc_length_m } else { f64::NAN }],
            &if c.active { c.point_m } else { [f64::NAN; 3] },
            &c.force_n,
        ];
        for (dst, src) in self.f64s.iter_mut().zip(rows) {
            dst.extend_from_slice(src);
        }
        let limits = frame.limit_switches.as_array();
        let rows: [&[bool]; 5] = [
            &limits,
            &[frame.wrench_saturated],
            &truth.voltage_saturated,
            &truth.motor_stuck,
            &[c.active],
        ];
        for (dst, src) in self.bools.iter_mut().zip(rows) {
            dst.extend_from_slice(src);
        }
        let onset = c.onset_tick.map(|t| t as i64).unwrap_or(-1);
        let rows: [i64; 4] = [truth.tick as i64, truth.substeps as i64, c.object, onset];
        for (dst, src) in self.i64s.iter_mut().zip(rows) {
            dst.push(src);
        }
        for p in points {
            self.point_positions_m.extend_from_slice(&p);
        }
        self.ticks += 1;
    }
}
