//! The signals and the ground truth of a run, tick by tick: one flat vector per signal, row
//! i of a signal with k components at `[i * k .. (i + 1) * k]`, ready to become a numpy array
//! without a copy. A recording keeps every signal, or the ones a caller names: a sweep of
//! thousands of runs keeps what it analyses (a full recording is 0.4 kB a tick).

use super::{GroundTruth, TwinError};
use antenna_core::hardware::SensorFrame;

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

/// Which signals a recording keeps: one bit per entry of the three tables above.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signals {
    f64s: u64,
    bools: u64,
    i64s: u64,
}

impl Default for Signals {
    fn default() -> Self {
        Self::all()
    }
}

const fn all_bits(table: &[(&str, usize)]) -> u64 {
    (1u64 << table.len()) - 1
}

fn bit(table: &[(&str, usize)], name: &str) -> u64 {
    table
        .iter()
        .position(|(n, _)| *n == name)
        .map_or(0, |i| 1u64 << i)
}

/// The signals a sensor reads: an engine's run has them in its states already.
pub const SENSOR_SIGNALS: [&str; 5] = [
    "encoder_rad",
    "force_n",
    "torque_nm",
    "limit_switches",
    "wrench_saturated",
];

/// The world-frame tip signals: the only ones that need the tip's world position each tick.
const WORLD_TIP_SIGNALS: [&str; 2] = ["tip_position_m", "tip_angles_rad"];

impl Signals {
    pub const fn all() -> Self {
        Self {
            f64s: all_bits(SIGNALS_F64),
            bools: all_bits(SIGNALS_BOOL),
            i64s: all_bits(SIGNALS_I64),
        }
    }

    /// Every signal but the sensors' ([`SENSOR_SIGNALS`]): what no sensor sees.
    pub fn truth() -> Self {
        let mut s = Self::all();
        for name in SENSOR_SIGNALS {
            s.f64s &= !bit(SIGNALS_F64, name);
            s.bools &= !bit(SIGNALS_BOOL, name);
            s.i64s &= !bit(SIGNALS_I64, name);
        }
        s
    }

    /// Only the named signals; an unknown name is refused with the list of known ones.
    pub fn only<S: AsRef<str>>(names: &[S]) -> Result<Self, TwinError> {
        let mut out = Self {
            f64s: 0,
            bools: 0,
            i64s: 0,
        };
        for name in names {
            let name = name.as_ref();
            let (f, b, i) = (
                bit(SIGNALS_F64, name),
                bit(SIGNALS_BOOL, name),
                bit(SIGNALS_I64, name),
            );
            if f | b | i == 0 {
                return Err(TwinError::UnknownSignal {
                    name: name.into(),
                    known: Self::all().names().collect::<Vec<_>>().join(", "),
                });
            }
            out.f64s |= f;
            out.bools |= b;
            out.i64s |= i;
        }
        Ok(out)
    }

    /// The names kept, in table order (f64, then bool, then i64 signals).
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        let kept = |table: &'static [(&'static str, usize)], bits: u64| {
            table
                .iter()
                .enumerate()
                .filter(move |(i, _)| bits & (1 << i) != 0)
                .map(|(_, (n, _))| *n)
        };
        kept(SIGNALS_F64, self.f64s)
            .chain(kept(SIGNALS_BOOL, self.bools))
            .chain(kept(SIGNALS_I64, self.i64s))
    }

    /// Bytes a recorded tick takes (the kept signals' rows).
    pub fn bytes_per_tick(&self) -> usize {
        let kept = |table: &[(&str, usize)], bits: u64, size: usize| -> usize {
            table
                .iter()
                .enumerate()
                .filter(|(i, _)| bits & (1 << i) != 0)
                .map(|(_, (_, k))| k * size)
                .sum()
        };
        kept(SIGNALS_F64, self.f64s, 8)
            + kept(SIGNALS_BOOL, self.bools, 1)
            + kept(SIGNALS_I64, self.i64s, 8)
    }

    pub fn keeps(&self, name: &str) -> bool {
        (bit(SIGNALS_F64, name) & self.f64s)
            | (bit(SIGNALS_BOOL, name) & self.bools)
            | (bit(SIGNALS_I64, name) & self.i64s)
            != 0
    }

    /// Whether a tick's recording needs the tip's world position.
    pub fn needs_world_tip(&self) -> bool {
        WORLD_TIP_SIGNALS.iter().any(|n| self.keeps(n))
    }
}

#[derive(Debug, Clone)]
pub struct Recording {
    pub ticks: usize,
    /// The signals kept; the others' vectors stay empty.
    pub signals: Signals,
    /// Whether a tick's row needs the tip's world position (decided once, not per tick).
    pub needs_world_tip: bool,
    pub f64s: Vec<Vec<f64>>,
    pub bools: Vec<Vec<bool>>,
    pub i64s: Vec<Vec<i64>>,
    /// Arc lengths whose world positions are recorded, and those positions (ticks x points x 3).
    pub point_arc_lengths_m: Vec<f64>,
    pub point_positions_m: Vec<f64>,
}

/// One vector per table entry, with room for `ticks` rows of the kept ones.
fn columns<T>(table: &[(&str, usize)], bits: u64, ticks: usize) -> Vec<Vec<T>> {
    table
        .iter()
        .enumerate()
        .map(|(i, (_, k))| {
            let rows = if bits & (1 << i) != 0 { ticks } else { 0 };
            Vec::with_capacity(rows * k)
        })
        .collect()
}

/// Appends a tick's rows to the kept columns, in table order. The rows are fixed-size arrays,
/// so each append is a few inline stores rather than a call to memcpy.
struct RowWriter<'a, T> {
    columns: &'a mut [Vec<T>],
    table: &'static [(&'static str, usize)],
    bits: u64,
    next: usize,
}

impl<'a, T: Copy> RowWriter<'a, T> {
    fn new(columns: &'a mut [Vec<T>], table: &'static [(&'static str, usize)], bits: u64) -> Self {
        Self {
            columns,
            table,
            bits,
            next: 0,
        }
    }
    /// The next signal's row, read only if that signal is kept.
    #[inline(always)]
    fn put<const K: usize>(&mut self, row: impl FnOnce() -> [T; K]) {
        debug_assert_eq!(self.table[self.next].1, K, "{}", self.table[self.next].0);
        if self.bits & (1 << self.next) != 0 {
            self.columns[self.next].extend_from_slice(&row());
        }
        self.next += 1;
    }
    /// The puts of `rest`, for the rest of the table, run only if one of those signals is
    /// kept: a sweep keeps the sensors, and testing the truth's 22 signals one by one every
    /// tick cost more than writing the sensors.
    #[inline(always)]
    fn rest(&mut self, rest: impl FnOnce(&mut Self)) {
        if self.bits >> self.next != 0 {
            rest(self);
        } else {
            self.next = self.table.len();
        }
    }
    fn finish(self) {
        debug_assert_eq!(self.next, self.table.len());
    }
}

impl Recording {
    pub fn with_capacity(ticks: usize, point_arc_lengths_m: &[f64], signals: Signals) -> Self {
        Self {
            ticks: 0,
            signals,
            needs_world_tip: signals.needs_world_tip(),
            f64s: columns(SIGNALS_F64, signals.f64s, ticks),
            bools: columns(SIGNALS_BOOL, signals.bools, ticks),
            i64s: columns(SIGNALS_I64, signals.i64s, ticks),
            point_arc_lengths_m: point_arc_lengths_m.to_vec(),
            point_positions_m: Vec::with_capacity(ticks * point_arc_lengths_m.len() * 3),
        }
    }

    /// A kept f64 signal by name (None when unknown or not kept).
    pub fn f64_signal(&self, name: &str) -> Option<&[f64]> {
        let i = SIGNALS_F64.iter().position(|(n, _)| *n == name)?;
        (self.signals.f64s & (1 << i) != 0).then(|| self.f64s[i].as_slice())
    }

    /// Append one tick; `position` gives the world position of a point at an arc length,
    /// for `point_arc_lengths_m`. `truth` needs its world-frame tip only when the recording
    /// keeps a world-tip signal.
    pub fn push(
        &mut self,
        frame: &SensorFrame,
        truth: &GroundTruth,
        position: impl Fn(f64) -> [f64; 3],
    ) {
        let c = &truth.contact;
        let mut f = RowWriter::new(&mut self.f64s, SIGNALS_F64, self.signals.f64s);
        f.put(|| [truth.time_s]);
        f.put(|| frame.encoder_rad);
        f.put(|| frame.wrench.force_n);
        f.put(|| frame.wrench.torque_nm);
        f.rest(|f| {
            f.put(|| truth.theta_rad);
            f.put(|| truth.theta_rate_rad_s);
            f.put(|| truth.theta_accel_rad_s2);
            f.put(|| truth.coupling_torque_nm);
            f.put(|| truth.wrench.force_n);
            f.put(|| truth.wrench.torque_nm);
            f.put(|| truth.tip_position_m);
            f.put(|| truth.tip_angles_rad);
            f.put(|| truth.tip_deflection_m);
            f.put(|| truth.voltage_v);
            f.put(|| [if c.active { c.arc_length_m } else { f64::NAN }]);
            f.put(|| if c.active { c.point_m } else { [f64::NAN; 3] });
            f.put(|| c.force_n);
        });
        f.finish();
        let mut b = RowWriter::new(&mut self.bools, SIGNALS_BOOL, self.signals.bools);
        b.rest(|b| {
            b.put(|| frame.limit_switches.as_array());
            b.put(|| [frame.wrench_saturated]);
            b.put(|| truth.voltage_saturated);
            b.put(|| truth.motor_stuck);
            b.put(|| [c.active]);
        });
        b.finish();
        let mut i = RowWriter::new(&mut self.i64s, SIGNALS_I64, self.signals.i64s);
        i.rest(|i| {
            i.put(|| [truth.tick as i64]);
            i.put(|| [truth.substeps as i64]);
            i.put(|| [c.object]);
            i.put(|| [c.onset_tick.map_or(-1, |t| t as i64)]);
        });
        i.finish();
        for &s in &self.point_arc_lengths_m {
            self.point_positions_m.extend_from_slice(&position(s));
        }
        self.ticks += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_table_fits_the_bit_sets() {
        for table in [SIGNALS_F64, SIGNALS_BOOL, SIGNALS_I64] {
            assert!(table.len() < 64);
        }
    }

    #[test]
    fn selection_keeps_exactly_the_named_signals() {
        let s = Signals::only(&["force_n", "contact_active", "tick"]).unwrap();
        assert_eq!(
            s.names().collect::<Vec<_>>(),
            ["force_n", "contact_active", "tick"]
        );
        assert!(s.keeps("force_n") && !s.keeps("torque_nm"));
        assert!(!s.needs_world_tip());
        assert!(
            Signals::only(&["tip_angles_rad"])
                .unwrap()
                .needs_world_tip()
        );
        assert_eq!(
            Signals::all().names().count(),
            SIGNALS_F64.len() + SIGNALS_BOOL.len() + SIGNALS_I64.len()
        );
    }

    #[test]
    fn an_unknown_signal_is_refused_by_name() {
        let err = Signals::only(&["force_n", "forse_n"])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("'forse_n'") && err.contains("torque_nm"),
            "{err}"
        );
    }

    /// A tick whose every field holds its own value, so that a row taken from the wrong field
    /// shows.
    fn distinct_tick() -> (SensorFrame, GroundTruth) {
        use antenna_core::hardware::{LimitSwitches, Wrench};
        let mut next = 0.0;
        let mut v = |n: usize| -> Vec<f64> {
            (0..n)
                .map(|_| {
                    next += 1.0;
                    next
                })
                .collect()
        };
        let a2 = |x: Vec<f64>| [x[0], x[1]];
        let a3 = |x: Vec<f64>| [x[0], x[1], x[2]];
        let frame = SensorFrame {
            tick: 7,
            time_s: v(1)[0],
            encoder_rad: a2(v(2)),
            wrench: Wrench {
                force_n: a3(v(3)),
                torque_nm: a3(v(3)),
            },
            limit_switches: LimitSwitches {
                azimuth_min: true,
                azimuth_max: false,
                attitude_min: false,
                attitude_max: true,
            },
            wrench_saturated: true,
        };
        let truth = GroundTruth {
            tick: 7,
            time_s: v(1)[0],
            theta_rad: a2(v(2)),
            theta_rate_rad_s: a2(v(2)),
            theta_accel_rad_s2: a2(v(2)),
            coupling_torque_nm: a2(v(2)),
            wrench: Wrench {
                force_n: a3(v(3)),
                torque_nm: a3(v(3)),
            },
            tip_position_m: a3(v(3)),
            tip_angles_rad: a2(v(2)),
            tip_deflection_m: a2(v(2)),
            voltage_v: a2(v(2)),
            voltage_saturated: [false, true],
            motor_stuck: [true, false],
            substeps: 4,
            contact: super::super::ContactTruth {
                active: true,
                object: 2,
                points: 1,
                points_dropped: 0,
                arc_length_m: v(1)[0],
                point_m: a3(v(3)),
                force_n: a3(v(3)),
                onset_tick: Some(5),
                onset_time_s: Some(0.005),
            },
        };
        (frame, truth)
    }

    #[test]
    fn each_signal_records_its_own_field() {
        let (frame, truth) = distinct_tick();
        let mut rec = Recording::with_capacity(2, &[], Signals::all());
        rec.push(&frame, &truth, |_| [f64::NAN; 3]);
        rec.push(&frame, &truth, |_| [f64::NAN; 3]);
        let c = &truth.contact;
        let f64s: [(&str, Vec<f64>); 17] = [
            ("time_s", vec![truth.time_s]),
            ("encoder_rad", frame.encoder_rad.to_vec()),
            ("force_n", frame.wrench.force_n.to_vec()),
            ("torque_nm", frame.wrench.torque_nm.to_vec()),
            ("theta_rad", truth.theta_rad.to_vec()),
            ("theta_rate_rad_s", truth.theta_rate_rad_s.to_vec()),
            ("theta_accel_rad_s2", truth.theta_accel_rad_s2.to_vec()),
            ("coupling_torque_nm", truth.coupling_torque_nm.to_vec()),
            ("true_force_n", truth.wrench.force_n.to_vec()),
            ("true_torque_nm", truth.wrench.torque_nm.to_vec()),
            ("tip_position_m", truth.tip_position_m.to_vec()),
            ("tip_angles_rad", truth.tip_angles_rad.to_vec()),
            ("tip_deflection_m", truth.tip_deflection_m.to_vec()),
            ("voltage_v", truth.voltage_v.to_vec()),
            ("contact_arc_length_m", vec![c.arc_length_m]),
            ("contact_point_m", c.point_m.to_vec()),
            ("contact_force_n", c.force_n.to_vec()),
        ];
        assert_eq!(f64s.len(), SIGNALS_F64.len());
        for (name, row) in f64s {
            assert_eq!(
                rec.f64_signal(name).unwrap(),
                [row.clone(), row].concat(),
                "{name}"
            );
        }
        let column = |table: &[(&str, usize)], name: &str| {
            table.iter().position(|(n, _)| *n == name).unwrap()
        };
        let bools: [(&str, Vec<bool>); 5] = [
            ("limit_switches", frame.limit_switches.as_array().to_vec()),
            ("wrench_saturated", vec![frame.wrench_saturated]),
            ("voltage_saturated", truth.voltage_saturated.to_vec()),
            ("motor_stuck", truth.motor_stuck.to_vec()),
            ("contact_active", vec![c.active]),
        ];
        assert_eq!(bools.len(), SIGNALS_BOOL.len());
        for (name, row) in bools {
            let kept = &rec.bools[column(SIGNALS_BOOL, name)];
            assert_eq!(*kept, [row.clone(), row].concat(), "{name}");
        }
        let i64s: [(&str, i64); 4] = [
            ("tick", 7),
            ("substeps", 4),
            ("contact_object", 2),
            ("contact_onset_tick", 5),
        ];
        assert_eq!(i64s.len(), SIGNALS_I64.len());
        for (name, value) in i64s {
            assert_eq!(rec.i64s[column(SIGNALS_I64, name)], [value; 2], "{name}");
        }
    }

    #[test]
    fn an_inactive_contact_records_nan_and_no_onset() {
        let (frame, mut truth) = distinct_tick();
        truth.contact.active = false;
        truth.contact.onset_tick = None;
        let names = [
            "contact_arc_length_m",
            "contact_point_m",
            "contact_onset_tick",
        ];
        let mut rec = Recording::with_capacity(1, &[], Signals::only(&names).unwrap());
        rec.push(&frame, &truth, |_| [f64::NAN; 3]);
        assert!(rec.f64_signal("contact_arc_length_m").unwrap()[0].is_nan());
        assert!(
            rec.f64_signal("contact_point_m")
                .unwrap()
                .iter()
                .all(|x| x.is_nan())
        );
        let onset = SIGNALS_I64
            .iter()
            .position(|(n, _)| *n == "contact_onset_tick")
            .unwrap();
        assert_eq!(rec.i64s[onset], [-1]);
    }

    #[test]
    fn unkept_signals_stay_empty() {
        let signals = Signals::only(&["torque_nm", "tick"]).unwrap();
        let mut rec = Recording::with_capacity(3, &[], signals);
        for tick in 0..3 {
            let truth = GroundTruth {
                tick,
                ..Default::default()
            };
            rec.push(&SensorFrame::default(), &truth, |_| [f64::NAN; 3]);
        }
        assert_eq!(rec.f64_signal("torque_nm").unwrap().len(), 9);
        assert!(rec.f64_signal("force_n").is_none());
        let kept: usize = rec.f64s.iter().map(Vec::len).sum();
        assert_eq!(kept, 9);
        assert!(rec.bools.iter().all(Vec::is_empty));
        let tick = SIGNALS_I64.iter().position(|(n, _)| *n == "tick").unwrap();
        assert_eq!(rec.i64s[tick], [0, 1, 2]);
        assert_eq!(rec.i64s.iter().map(Vec::len).sum::<usize>(), 3);
    }
}
