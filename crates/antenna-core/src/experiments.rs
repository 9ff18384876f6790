//! The bring-up experiments: references that the robot and the twin follow alike to identify
//! an antenna (`identify`) and to calibrate its detectors and its gravity coefficient
//! (`free_moves`). `antenna run --experiment KIND` follows one through the robot's runner; the
//! Python package runs the same on the twin and fits what the log records.
//!
//! - `identify`, in motor-only mode (the outer loop is not designed yet): for each axis in
//!   turn, a rest, a logarithmic chirp of the motor (Gamma/theta and its modes, section 3.1.2),
//!   a rest, then point-to-point moves at several speeds (the motor's eq. 1: fast moves load
//!   its inertia, slow ones its friction).
//! - `free_moves`, under complete control: the paper's 45 degree moves (azimuthal, attitude,
//!   combined) out and back with rests after each (the detectors' free-motion peaks, section
//!   5.2), then rests at several attitudes (the beam's weight, for mu of eq. 13).
//!
//! Each experiment lists its segments with their ticks, so an analysis finds its data by name.

use std::f64::consts::PI;
use std::str::FromStr;

use crate::config::{Config, ConfigError, ControlMode, IdentificationConfig};
use crate::trajectory::{PointToPoint, ReferenceSample};

/// The experiments there are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExperimentKind {
    Identify,
    FreeMoves,
}

impl ExperimentKind {
    pub const ALL: [Self; 2] = [Self::Identify, Self::FreeMoves];

    pub fn name(self) -> &'static str {
        match self {
            Self::Identify => "identify",
            Self::FreeMoves => "free_moves",
        }
    }
}

/// An experiment's name that is none of [`ExperimentKind::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown experiment {0:?}: one of \"identify\", \"free_moves\"")]
pub struct UnknownExperiment(pub String);

impl FromStr for ExperimentKind {
    type Err = UnknownExperiment;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownExperiment(s.to_owned()))
    }
}

/// What a stretch of an experiment does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentKind {
    /// At rest.
    Settle,
    /// One axis's chirp.
    Chirp,
    /// One axis's point-to-point moves and their holds.
    Moves,
    /// A 45 degree move out and back, and its rests.
    FreeMove,
    /// At rest at one attitude.
    Rest,
}

impl SegmentKind {
    pub fn name(self) -> &'static str {
        match self {
            Self::Settle => "settle",
            Self::Chirp => "chirp",
            Self::Moves => "moves",
            Self::FreeMove => "free_move",
            Self::Rest => "rest",
        }
    }
}

/// Ticks `start_tick..end_tick` of an experiment; `axis` is the motor that moves, if one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    pub kind: SegmentKind,
    pub axis: Option<usize>,
    pub start_tick: u64,
    pub end_tick: u64,
}

/// An experiment's reference (one sample a tick, tick 0 first), the control mode it runs in
/// from tick 0, the configuration it runs under, and its segments.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    pub kind: ExperimentKind,
    pub mode: ControlMode,
    /// The antenna's configuration as the experiment runs it: `identify` turns the friction
    /// compensation's learning off (`control.friction_learning_rate_per_s = 0`), whose
    /// estimate would chase the chirp and, fed back, sustain a swing of the first mode.
    pub config: Config,
    pub reference: Vec<[ReferenceSample; 2]>,
    pub segments: Vec<Segment>,
}

/// The most ticks an experiment may take: three hours at 1 kHz (a reference is 80 bytes a
/// tick, so 860 MB at most).
pub const MAX_EXPERIMENT_TICKS: usize = 3 * 3600 * 1000;

/// A logarithmic chirp with an amplitude that keeps the rate bounded, faded in and out: the
/// same law as the Python package's `identification.Chirp`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chirp {
    pub duration_s: f64,
    pub f0_hz: f64,
    pub f1_hz: f64,
    pub amplitude_rad: f64,
    pub rate_rad_s: f64,
    pub taper_s: f64,
}

impl Chirp {
    pub fn from_config(c: &IdentificationConfig) -> Self {
        Self {
            duration_s: c.chirp_duration_s,
            f0_hz: c.chirp_f0_hz,
            f1_hz: c.chirp_f1_hz,
            amplitude_rad: c.chirp_amplitude_rad,
            rate_rad_s: c.chirp_rate_rad_s,
            taper_s: c.chirp_taper_s,
        }
    }

    /// The angle at `t` s from the chirp's start; 0 outside it.
    pub fn angle(&self, t: f64) -> f64 {
        if !(0.0..=self.duration_s).contains(&t) {
            return 0.0;
        }
        let k = self.f1_hz / self.f0_hz;
        let big_t = self.duration_s;
        let phase = 2.0 * PI * self.f0_hz * big_t / k.ln() * (k.powf(t / big_t) - 1.0);
        let omega = 2.0 * PI * self.f0_hz * k.powf(t / big_t);
        let w_c = self.rate_rad_s / self.amplitude_rad;
        let amplitude = self.amplitude_rad / (1.0 + omega / w_c);
        let ramp = if self.taper_s > 0.0 {
            ((t.min(big_t - t)) / self.taper_s).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let window = 0.5 - 0.5 * (PI * ramp).cos();
        amplitude * window * phase.sin()
    }

    /// The angle and its four derivatives at `t`, by central differences of [`Chirp::angle`]
    /// (steps that balance truncation against rounding for each order). Only the motor loops
    /// follow this reference (motor-only mode), reading the angle and its rate; the higher
    /// derivatives are there for the record and the feed-forward of other modes.
    pub fn sample(&self, t: f64) -> ReferenceSample {
        let f = |x: f64| self.angle(x);
        let h1 = 1e-5;
        let h = 2e-4;
        let (a, b, c) = (f(t - h1), f(t), f(t + h1));
        let (m2, m1, p1, p2) = (f(t - 2.0 * h), f(t - h), f(t + h), f(t + 2.0 * h));
        ReferenceSample {
            position: b,
            velocity: (c - a) / (2.0 * h1),
            acceleration: (c - 2.0 * b + a) / (h1 * h1),
            jerk: (p2 - 2.0 * p1 + 2.0 * m1 - m2) / (2.0 * h * h * h),
            snap: (p2 - 4.0 * p1 + 6.0 * b - 4.0 * m1 + m2) / (h * h * h * h),
        }
    }
}

/// Builds an experiment tick by tick, keeping its segments.
struct Builder {
    tick_s: f64,
    at: [f64; 2],
    reference: Vec<[ReferenceSample; 2]>,
    segments: Vec<Segment>,
}

impl Builder {
    fn ticks(&self, seconds: f64) -> usize {
        (seconds / self.tick_s).round() as usize
    }

    fn open(&self) -> u64 {
        self.reference.len() as u64
    }

    fn close(&mut self, kind: SegmentKind, axis: Option<usize>, start_tick: u64) {
        self.segments.push(Segment {
            kind,
            axis,
            start_tick,
            end_tick: self.open(),
        });
    }

    fn hold(&mut self, seconds: f64) {
        let still = self.at.map(|position| ReferenceSample {
            position,
            ..Default::default()
        });
        let n = self.ticks(seconds);
        self.reference.extend(std::iter::repeat_n(still, n));
    }

    fn go_to(&mut self, end: [f64; 2], duration_s: f64) {
        // Validated durations and finite angles: the moves cannot be refused.
        let moves = [0, 1]
            .map(|i| PointToPoint::new(self.at[i], end[i], duration_s).expect("a validated move"));
        let n = self.ticks(duration_s);
        for k in 1..=n {
            // The last tick is the end itself (k tick_s may fall an ulp short of it).
            let t = if k == n {
                duration_s
            } else {
                k as f64 * self.tick_s
            };
            self.reference
                .push([moves[0].sample(t), moves[1].sample(t)]);
        }
        self.at = end;
    }

    fn chirp(&mut self, axis: usize, chirp: &Chirp) {
        let n = self.ticks(chirp.duration_s);
        for k in 1..=n {
            let mut r = [ReferenceSample::default(); 2];
            r[axis] = chirp.sample(k as f64 * self.tick_s);
            self.reference.push(r);
        }
    }
}

/// Why an experiment was not built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExperimentError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("the {kind} experiment would take {ticks} ticks, more than {max} (three hours)")]
    TooLong {
        kind: &'static str,
        ticks: usize,
        max: usize,
    },
}

impl Experiment {
    /// The experiment `kind` of `config` (validated first: a bad `[identification]` key is
    /// refused with its name).
    pub fn new(kind: ExperimentKind, config: &Config) -> Result<Self, ExperimentError> {
        config.validate()?;
        let c = &config.identification;
        c.check_travel(&config.motors)?;
        let tick_s = config.simulation.tick_s;
        let ticks = Self::duration_s(kind, c) / tick_s;
        if ticks > MAX_EXPERIMENT_TICKS as f64 {
            return Err(ExperimentError::TooLong {
                kind: kind.name(),
                ticks: ticks as usize,
                max: MAX_EXPERIMENT_TICKS,
            });
        }
        let mut b = Builder {
            tick_s,
            at: [0.0; 2],
            reference: Vec::with_capacity(ticks.ceil() as usize + 16),
            segments: Vec::new(),
        };
        let mode = match kind {
            ExperimentKind::Identify => {
                let chirp = Chirp::from_config(c);
                for axis in 0..2 {
                    let start = b.open();
                    b.hold(c.settle_s);
                    b.close(SegmentKind::Settle, None, start);
                    let start = b.open();
                    b.chirp(axis, &chirp);
                    b.close(SegmentKind::Chirp, Some(axis), start);
                    let start = b.open();
                    b.hold(c.settle_s);
                    b.close(SegmentKind::Settle, None, start);
                    let start = b.open();
                    for &d in &c.step_durations_s {
                        for target in [c.step_rad, 0.0, -c.step_rad, 0.0] {
                            let mut end = [0.0; 2];
                            end[axis] = target;
                            b.go_to(end, d);
                            b.hold(c.step_hold_s);
                        }
                    }
                    b.close(SegmentKind::Moves, Some(axis), start);
                }
                ControlMode::MotorOnly
            }
            ExperimentKind::FreeMoves => {
                let start = b.open();
                b.hold(c.settle_s);
                b.close(SegmentKind::Settle, None, start);
                let a = c.free_move_rad;
                for (axis, end) in [(Some(0), [a, 0.0]), (Some(1), [0.0, a]), (None, [a, a])] {
                    let start = b.open();
                    b.go_to(end, c.free_move_duration_s);
                    b.hold(c.rest_s);
                    b.go_to([0.0, 0.0], c.free_move_duration_s);
                    b.hold(c.rest_s);
                    b.close(SegmentKind::FreeMove, axis, start);
                }
                for &attitude in &c.rest_attitudes_rad {
                    b.go_to([0.0, attitude], c.free_move_duration_s);
                    let start = b.open();
                    b.hold(c.rest_s);
                    b.close(SegmentKind::Rest, Some(1), start);
                }
                b.go_to([0.0, 0.0], c.free_move_duration_s);
                let start = b.open();
                b.hold(c.settle_s);
                b.close(SegmentKind::Settle, None, start);
                ControlMode::Complete
            }
        };
        let mut run_config = config.clone();
        if kind == ExperimentKind::Identify {
            run_config.control.friction_learning_rate_per_s = 0.0;
        }
        Ok(Self {
            kind,
            mode,
            config: run_config,
            reference: b.reference,
            segments: b.segments,
        })
    }

    /// How long the experiment `kind` of `c` runs (s), before anything is built.
    fn duration_s(kind: ExperimentKind, c: &IdentificationConfig) -> f64 {
        match kind {
            ExperimentKind::Identify => {
                let moves: f64 = c
                    .step_durations_s
                    .iter()
                    .map(|d| 4.0 * (d + c.step_hold_s))
                    .sum();
                2.0 * (2.0 * c.settle_s + c.chirp_duration_s + moves)
            }
            ExperimentKind::FreeMoves => {
                let moves = 3.0 * 2.0 * (c.free_move_duration_s + c.rest_s);
                let rests = c.rest_attitudes_rad.len() as f64 * (c.free_move_duration_s + c.rest_s);
                2.0 * c.settle_s + moves + rests + c.free_move_duration_s
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_identify_experiment_chirps_then_moves_each_axis_in_motor_only_mode() {
        let config = Config::default();
        let e = Experiment::new(ExperimentKind::Identify, &config).unwrap();
        assert_eq!(e.mode, ControlMode::MotorOnly);
        assert_eq!(e.config.control.friction_learning_rate_per_s, 0.0);
        let mut back = e.config.clone();
        back.control.friction_learning_rate_per_s = config.control.friction_learning_rate_per_s;
        assert_eq!(back, config, "nothing else changes");
        let c = &config.identification;
        let expected = Experiment::duration_s(ExperimentKind::Identify, c) / 0.001;
        assert!(
            (e.reference.len() as f64 - expected).abs() < 4.0,
            "{}",
            e.reference.len()
        );
        let kinds: Vec<_> = e.segments.iter().map(|s| (s.kind, s.axis)).collect();
        use SegmentKind::*;
        assert_eq!(
            kinds,
            [
                (Settle, None),
                (Chirp, Some(0)),
                (Settle, None),
                (Moves, Some(0)),
                (Settle, None),
                (Chirp, Some(1)),
                (Settle, None),
                (Moves, Some(1)),
            ]
        );
        // Segments tile the reference, and in each only its axis moves.
        let mut next = 0;
        for s in &e.segments {
            assert_eq!(s.start_tick, next);
            next = s.end_tick;
            for r in &e.reference[s.start_tick as usize..s.end_tick as usize] {
                for axis in 0..2 {
                    if s.axis != Some(axis) {
                        assert_eq!(r[axis].position, 0.0, "{s:?}");
                    }
                }
            }
        }
        assert_eq!(next as usize, e.reference.len());
        let chirp = &e.segments[1];
        let peak = e.reference[chirp.start_tick as usize..chirp.end_tick as usize]
            .iter()
            .map(|r| r[0].position.abs())
            .fold(0.0, f64::max);
        assert!(
            peak < c.chirp_amplitude_rad && peak > 0.5 * c.chirp_amplitude_rad,
            "{peak}"
        );
        let moves = &e.segments[3];
        let reach = e.reference[moves.start_tick as usize..moves.end_tick as usize]
            .iter()
            .map(|r| r[0].position)
            .fold(f64::NEG_INFINITY, f64::max);
        // The quintic's rounding near its end is 1e-14 of the step.
        assert!((reach - c.step_rad).abs() < 1e-12, "{reach}");
    }

    #[test]
    fn the_chirps_derivatives_are_those_of_its_angle() {
        let chirp = Chirp::from_config(&IdentificationConfig::default());
        // Away from the fades and at low and high frequency: a finite difference of the
        // sampled derivatives agrees with the next one.
        let c = IdentificationConfig::default();
        for t in [3.0, 20.0, 50.0, 75.0] {
            // A hundredth of a radian of the chirp's phase: truncation and rounding both small.
            let omega = 2.0 * PI * c.chirp_f0_hz * (c.chirp_f1_hz / c.chirp_f0_hz).powf(t / 80.0);
            let h = 0.01 / omega;
            let (a, b, z) = (chirp.sample(t - h), chirp.sample(t), chirp.sample(t + h));
            let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(1e-3);
            assert!(
                rel((z.position - a.position) / (2.0 * h), b.velocity) < 1e-4,
                "{t}"
            );
            assert!(
                rel((z.velocity - a.velocity) / (2.0 * h), b.acceleration) < 1e-3,
                "{t}"
            );
            assert!(
                rel((z.acceleration - a.acceleration) / (2.0 * h), b.jerk) < 1e-2,
                "{t}"
            );
        }
        // The rate stays near its bound at high frequency (the amplitude law's purpose).
        let peak_rate = (0..80_000)
            .map(|k| chirp.sample(k as f64 * 1e-3).velocity.abs())
            .fold(0.0, f64::max);
        assert!(peak_rate < 1.05 * c.chirp_rate_rad_s, "{peak_rate}");
    }

    #[test]
    fn the_free_moves_run_under_complete_control_and_rest_at_each_attitude() {
        let config = Config::default();
        let e = Experiment::new(ExperimentKind::FreeMoves, &config).unwrap();
        assert_eq!(e.mode, ControlMode::Complete);
        let rests: Vec<f64> = e
            .segments
            .iter()
            .filter(|s| s.kind == SegmentKind::Rest)
            .map(|s| {
                let r = &e.reference[s.start_tick as usize..s.end_tick as usize];
                assert!(r.iter().all(|x| x[1].velocity == 0.0 && x == &r[0]));
                r[0][1].position
            })
            .collect();
        assert_eq!(rests, config.identification.rest_attitudes_rad);
        let last = e.reference.last().unwrap();
        assert_eq!([last[0].position, last[1].position], [0.0, 0.0]);
    }

    #[test]
    fn a_bad_experiment_is_refused_with_its_key() {
        let mut config = Config::default();
        config.identification.chirp_f1_hz = 900.0;
        let err = Experiment::new(ExperimentKind::Identify, &config).unwrap_err();
        let ExperimentError::Config(e) = err else {
            panic!("{err:?}")
        };
        assert_eq!(e.key, "identification.chirp_f1_hz");
        config = Config::default();
        config.identification.rest_attitudes_rad = vec![2.0];
        let ExperimentError::Config(e) =
            Experiment::new(ExperimentKind::FreeMoves, &config).unwrap_err()
        else {
            panic!()
        };
        assert_eq!(e.key, "identification.rest_attitudes_rad[0]");
        config = Config::default();
        config.identification.chirp_duration_s = 3000.0;
        config.identification.settle_s = 3000.0;
        assert!(matches!(
            Experiment::new(ExperimentKind::Identify, &config),
            Err(ExperimentError::TooLong { .. })
        ));
        assert_eq!(
            "chirp".parse::<ExperimentKind>(),
            Err(UnknownExperiment("chirp".into()))
        );
    }
}
