//! The twin's ground truth beside an engine's run: a [`Hardware`] wrapper, as a fault injector
//! is one, so the engine's runner (the robot's loop) drives the twin and the truth comes out
//! without a loop of its own.
//!
//! Each tick, when the runner reads the sensors, the wrapper records the twin's truth at that
//! same instant: row `k` of the truth is the state of the twin whose sensors the engine read
//! at tick `k`, so it lines up with the engine's state of tick `k` (same tick, same time).
//! It also keeps every contact's onset (a bounce makes several per tap), so that a tap the
//! engine reported can be matched with the contact behind it ([`TruthRun::contact_before`]).

use antenna_core::hardware::{Hardware, HardwareError, MotorCommand, SensorFrame};

use crate::{Plant, Recording, Signals, TwinError};

/// Where and when the twin's beam first touched an object, for one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueContact {
    pub onset_tick: u64,
    /// Arc length along the beam and world point of the contact at its onset (m).
    pub arc_length_m: f64,
    pub point_m: [f64; 3],
}

/// How long before a detection a contact's onset may lie to be that detection's truth.
pub const TRUTH_WINDOW_TICKS: u64 = 100;

/// A run's truth: the recording (one row per tick the engine read) and the contacts.
#[derive(Debug, Clone)]
pub struct TruthRun {
    pub recording: Recording,
    /// Every contact's onset, in order.
    pub contacts: Vec<TrueContact>,
}

impl TruthRun {
    /// The contact whose onset came last at or before `detection_tick`, within
    /// [`TRUTH_WINDOW_TICKS`]; None for a detection with no contact behind it.
    pub fn contact_before(&self, detection_tick: u64) -> Option<TrueContact> {
        self.contacts
            .iter()
            .rev()
            .find(|c| c.onset_tick <= detection_tick)
            .filter(|c| detection_tick - c.onset_tick <= TRUTH_WINDOW_TICKS)
            .copied()
    }
}

/// Rows reserved up front: a longer run grows its recording as it goes (a simulated run has no
/// deadline to keep).
const RESERVED_TICKS: usize = 100_000;

/// The twin, recording its truth at every read of its sensors (see the module's docs).
#[derive(Debug)]
pub struct TruthRecorder<'a> {
    plant: &'a mut Plant,
    run: TruthRun,
    last_onset_tick: Option<u64>,
}

impl<'a> TruthRecorder<'a> {
    /// Record `signals` (by default [`Signals::truth`]: the sensors are in the engine's
    /// states) and the world positions of the points at `point_arc_lengths_m`, for a run of
    /// about `expected_ticks`.
    pub fn new(
        plant: &'a mut Plant,
        point_arc_lengths_m: &[f64],
        signals: Signals,
        expected_ticks: usize,
    ) -> Result<Self, TwinError> {
        if let Some(&bad) = point_arc_lengths_m.iter().find(|s| !s.is_finite()) {
            return Err(TwinError::NonFiniteArcLength(bad));
        }
        let rows = expected_ticks.min(RESERVED_TICKS);
        Ok(Self {
            plant,
            run: TruthRun {
                recording: Recording::with_capacity(rows, point_arc_lengths_m, signals),
                contacts: Vec::new(),
            },
            last_onset_tick: None,
        })
    }

    pub fn plant(&self) -> &Plant {
        self.plant
    }

    /// The truth recorded so far.
    pub fn finish(self) -> TruthRun {
        self.run
    }
}

impl Hardware for TruthRecorder<'_> {
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError> {
        self.plant.record(&mut self.run.recording);
        let c = self.plant.contact_truth();
        // An inactive contact with an onset began and ended within the tick: a contact too.
        if c.onset_tick.is_some() && c.onset_tick != self.last_onset_tick {
            self.last_onset_tick = c.onset_tick;
            if let Some(t) = c.onset_tick {
                self.run.contacts.push(TrueContact {
                    onset_tick: t,
                    arc_length_m: c.arc_length_m,
                    point_m: c.point_m,
                });
            }
        }
        self.plant.read_sensors()
    }
    fn write_command(&mut self, command: &MotorCommand) -> Result<(), HardwareError> {
        self.plant.write_command(command)
    }
    fn stop_motors(&mut self) -> Result<(), HardwareError> {
        self.plant.stop_motors()
    }
    fn tick_s(&self) -> f64 {
        self.plant.tick_s()
    }
}
