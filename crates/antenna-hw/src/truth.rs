//! The twin's true beam beside a run, for the 3D scene: where the beam really is, drawn next to
//! where the engine estimates it (eq. 19), live and in the logs.
//!
//! The runner's observers see the engine's state, not the plant, and on the robot nothing
//! knows the true beam. So the truth is tapped where the plant is: [`Probed`] wraps hardware
//! that [`TellsTruth`] (the twin) and, at every read of its sensors, writes the beam's points
//! at that instant into a [`TruthTap`], keyed by the frame's tick and time. The log writer and
//! the live view look a state's beam up by the same key when they draw a scene: in the tick
//! thread of a simulated run, or behind it in a recorder or viewer thread of a paced run (the
//! tap keeps the last [`TAP_TICKS`] ticks).
//!
//! The tick side never waits: it takes the tap's lock only if it is free, and a tick whose
//! truth could not be written is counted ([`TruthTap::skipped`]); its scene then draws no true
//! beam, as a scene whose tick has left the tap does.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, TryLockError};

use antenna_core::hardware::{Hardware, HardwareError, MotorCommand, SensorFrame};
use antenna_twin::{Plant, TruthRecorder};

use crate::backend::Backend;
use crate::runtime::inject::FaultInjector;
use crate::scene::BEAM_POINTS;

/// Ticks of truth the tap keeps: a second at 1 kHz, more than a recorder or a viewer thread
/// falls behind before it drops states of its own.
pub const TAP_TICKS: usize = 1024;

/// Hardware that knows where its beam truly is: the twin does, the robot does not.
pub trait TellsTruth {
    /// The beam's length (m), when the hardware knows its beam.
    fn true_length_m(&self) -> Option<f64>;
    /// The world positions (m) of the beam's points at `arc_lengths_m` (ascending) from the
    /// base, now, into `out` (as many); false when the hardware cannot tell them.
    fn true_points(&self, arc_lengths_m: &[f64], out: &mut [[f64; 3]]) -> bool;
}

impl TellsTruth for Plant {
    fn true_length_m(&self) -> Option<f64> {
        Some(self.config().beam.length_m)
    }
    fn true_points(&self, arc_lengths_m: &[f64], out: &mut [[f64; 3]]) -> bool {
        self.point_positions(arc_lengths_m, out).is_ok()
    }
}

impl TellsTruth for TruthRecorder<'_> {
    fn true_length_m(&self) -> Option<f64> {
        self.plant().true_length_m()
    }
    fn true_points(&self, arc_lengths_m: &[f64], out: &mut [[f64; 3]]) -> bool {
        self.plant().true_points(arc_lengths_m, out)
    }
}

impl<H: TellsTruth> TellsTruth for FaultInjector<H> {
    fn true_length_m(&self) -> Option<f64> {
        self.inner.true_length_m()
    }
    fn true_points(&self, arc_lengths_m: &[f64], out: &mut [[f64; 3]]) -> bool {
        self.inner.true_points(arc_lengths_m, out)
    }
}

impl TellsTruth for Backend {
    fn true_length_m(&self) -> Option<f64> {
        match self {
            Backend::Twin(t) => t.true_length_m(),
            _ => None,
        }
    }
    fn true_points(&self, arc_lengths_m: &[f64], out: &mut [[f64; 3]]) -> bool {
        match self {
            Backend::Twin(t) => t.true_points(arc_lengths_m, out),
            _ => false,
        }
    }
}

impl<H: TellsTruth + ?Sized> TellsTruth for &mut H {
    fn true_length_m(&self) -> Option<f64> {
        (**self).true_length_m()
    }
    fn true_points(&self, arc_lengths_m: &[f64], out: &mut [[f64; 3]]) -> bool {
        (**self).true_points(arc_lengths_m, out)
    }
}

/// The true beam at one read of the sensors: [`BEAM_POINTS`] points, base first, evenly
/// spaced along the beam as the scene's estimated beam is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueBeam {
    pub tick: u64,
    pub time_s: f64,
    pub points: [[f64; 3]; BEAM_POINTS],
}

impl TrueBeam {
    const EMPTY: TrueBeam = TrueBeam {
        tick: u64::MAX,
        time_s: f64::NAN,
        points: [[f64::NAN; 3]; BEAM_POINTS],
    };

    /// Whether this is the beam of the frame (or state) of `tick` at `time_s`, bit for bit.
    fn is_of(&self, tick: u64, time_s: f64) -> bool {
        self.tick == tick && self.time_s.to_bits() == time_s.to_bits()
    }
}

/// The ring of the last [`TAP_TICKS`] true beams.
struct Ring {
    beams: Box<[TrueBeam]>,
    next: usize,
    len: usize,
}

/// Where [`Probed`] hardware leaves its true beams for the scene (see the module's docs).
pub struct TruthTap {
    ring: Mutex<Ring>,
    written: AtomicU64,
    skipped: AtomicU64,
}

impl std::fmt::Debug for TruthTap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TruthTap")
            .field("written", &self.written())
            .field("skipped", &self.skipped())
            .finish()
    }
}

impl TruthTap {
    /// An empty tap, its ring allocated once.
    pub fn new() -> Arc<Self> {
        Arc::new(Self {
            ring: Mutex::new(Ring {
                beams: vec![TrueBeam::EMPTY; TAP_TICKS].into_boxed_slice(),
                next: 0,
                len: 0,
            }),
            written: AtomicU64::new(0),
            skipped: AtomicU64::new(0),
        })
    }

    /// Keep `beam` unless a reader holds the ring now (then it is counted as skipped): the
    /// tick side never waits.
    pub fn offer(&self, beam: &TrueBeam) {
        let mut ring = match self.ring.try_lock() {
            Ok(r) => r,
            // A reader that panicked leaves a ring that is still whole (it only copies out).
            Err(TryLockError::Poisoned(p)) => p.into_inner(),
            Err(TryLockError::WouldBlock) => {
                self.skipped.fetch_add(1, Ordering::Relaxed);
                return;
            }
        };
        let i = ring.next;
        ring.beams[i] = *beam;
        ring.next = (i + 1) % TAP_TICKS;
        ring.len = (ring.len + 1).min(TAP_TICKS);
        self.written.fetch_add(1, Ordering::Relaxed);
    }

    /// The true beam of the state of `tick` at `time_s` into `points` (cleared first; its
    /// buffer reused): false, and `points` empty, when the tap does not hold it.
    pub fn find(&self, tick: u64, time_s: f64, points: &mut Vec<[f64; 3]>) -> bool {
        points.clear();
        let ring = self.ring.lock().unwrap_or_else(|p| p.into_inner());
        // Newest first: readers ask for recent ticks.
        let found = (1..=ring.len)
            .map(|back| &ring.beams[(ring.next + TAP_TICKS - back) % TAP_TICKS])
            .find(|b| b.is_of(tick, time_s));
        if let Some(b) = found {
            points.extend_from_slice(&b.points);
        }
        found.is_some()
    }

    /// Beams kept, and beams not kept because a reader held the ring.
    pub fn written(&self) -> u64 {
        self.written.load(Ordering::Relaxed)
    }
    pub fn skipped(&self) -> u64 {
        self.skipped.load(Ordering::Relaxed)
    }
}

/// Hardware whose true beam goes to a [`TruthTap`] at every read of its sensors; otherwise
/// `inner` itself. Hardware that tells no truth (the robot) passes through untouched.
#[derive(Debug)]
pub struct Probed<H> {
    pub inner: H,
    tap: Arc<TruthTap>,
    /// The arc lengths of the scene's points, when the hardware tells its beam.
    arc_lengths_m: Option<[f64; BEAM_POINTS]>,
    beam: TrueBeam,
}

impl<H: TellsTruth> Probed<H> {
    pub fn new(inner: H, tap: Arc<TruthTap>) -> Self {
        let length = inner.true_length_m().filter(|l| l.is_finite() && *l > 0.0);
        // Clamped: the last point's product may round past the tip, off the beam.
        let arc_lengths_m = length
            .map(|l| std::array::from_fn(|i| (l * i as f64 / (BEAM_POINTS - 1) as f64).min(l)));
        Self {
            inner,
            tap,
            arc_lengths_m,
            beam: TrueBeam::EMPTY,
        }
    }

    /// Whether the hardware tells its truth (a scene then has a true beam to draw).
    pub fn tells_truth(&self) -> bool {
        self.arc_lengths_m.is_some()
    }
}

impl<H: Hardware + TellsTruth> Hardware for Probed<H> {
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError> {
        let frame = self.inner.read_sensors()?;
        if let Some(arc_lengths) = &self.arc_lengths_m {
            self.beam.tick = frame.tick;
            self.beam.time_s = frame.time_s;
            if !self.inner.true_points(arc_lengths, &mut self.beam.points) {
                self.beam.points = [[f64::NAN; 3]; BEAM_POINTS];
            }
            self.tap.offer(&self.beam);
        }
        Ok(frame)
    }
    fn write_command(&mut self, command: &MotorCommand) -> Result<(), HardwareError> {
        self.inner.write_command(command)
    }
    fn stop_motors(&mut self) -> Result<(), HardwareError> {
        self.inner.stop_motors()
    }
    fn tick_s(&self) -> f64 {
        self.inner.tick_s()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use antenna_core::config::Config;

    fn beam(tick: u64) -> TrueBeam {
        TrueBeam {
            tick,
            time_s: tick as f64 * 1e-3,
            points: [[tick as f64, 0.0, 0.0]; BEAM_POINTS],
        }
    }

    #[test]
    fn a_beam_is_found_by_its_tick_and_time_until_the_ring_has_turned_past_it() {
        let tap = TruthTap::new();
        let mut points = Vec::new();
        for t in 0..(TAP_TICKS as u64 + 10) {
            tap.offer(&beam(t));
        }
        assert!(tap.find(15, 15e-3, &mut points));
        assert_eq!(points, vec![[15.0, 0.0, 0.0]; BEAM_POINTS]);
        // Tick 5 was overwritten by tick 5 + TAP_TICKS.
        assert!(!tap.find(5, 5e-3, &mut points));
        assert!(points.is_empty());
        // The same tick at another time is another run's (or another twin's) tick.
        assert!(!tap.find(15, 15.5e-3, &mut points));
        assert_eq!(tap.written(), TAP_TICKS as u64 + 10);
    }

    #[test]
    fn a_tick_offered_while_a_reader_holds_the_ring_is_skipped_not_waited_for() {
        let tap = TruthTap::new();
        let held = tap.ring.lock().unwrap();
        tap.offer(&beam(1));
        drop(held);
        assert_eq!((tap.written(), tap.skipped()), (0, 1));
        assert!(!tap.find(1, 1e-3, &mut Vec::new()));
    }

    #[test]
    fn the_probed_twin_taps_its_beam_at_each_read_as_the_plant_has_it() {
        let config = Config::default();
        let length = config.beam.length_m;
        let mut plant = Plant::new(config).unwrap();
        plant.apply_impulse(0, 0.3, 0.02).unwrap();
        let tap = TruthTap::new();
        let mut probed = Probed::new(&mut plant, tap.clone());
        assert!(probed.tells_truth());
        let mut points = Vec::new();
        let mut tips = Vec::new();
        for _ in 0..30 {
            let frame = probed.read_sensors().unwrap();
            let tip = probed.inner.point_position(length).unwrap();
            assert!(tap.find(frame.tick, frame.time_s, &mut points));
            assert_eq!(points.len(), BEAM_POINTS);
            assert_eq!(points[0], probed.inner.point_position(0.0).unwrap());
            assert_eq!(points[BEAM_POINTS - 1], tip);
            tips.push(tip);
            let command = MotorCommand {
                voltage_v: [0.5, -0.5],
            };
            probed.write_command(&command).unwrap();
        }
        // The beam rang and turned: each tap is of its own instant.
        assert!(tips.windows(2).all(|w| w[0] != w[1]));
    }
}
