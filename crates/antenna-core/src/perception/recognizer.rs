//! The recogniser: the taps so far, a fit of every class, and the choice of the next approach.
//!
//! After each tap it refits every class (warm-started from its last solution), weighs them by
//! Schwarz's criterion, and chooses the next approach among candidates around the object:
//! - **uniform**: today's tapping, horizontal sweeps at regular heights from alternate sides,
//!   in a fixed order;
//! - **active**: every candidate, planned to meet the surface along the best class's normal
//!   ([`super::planner`]), is scored by what it is expected to teach: how far apart the
//!   plausible classes predict its contact (in standard deviations), plus how much the tap
//!   would shrink the variances that the stopping rule tests, each over its tolerance squared
//!   (the linearised update of the best fit's covariance). The best is taken.
//!
//! An approach whose start, or the way there, enters a plausible class's object is not taken.
//! Crossing to the object's other side goes over it at `transit_attitude_rad`.
//!
//! The work is done in units ([`Recognizer::work`]), each one fit step or one candidate's
//! evaluation over every class, so the tick loop calls it once a tick while the beam retracts
//! and nothing in it allocates.

use super::fit::{
    Fit, FitData, Fitter, MAX_FREE, MAX_FREE_SWEEPS, MAX_TAPS, TapGeometry, best_class,
    class_weights, residuals,
};
use super::init::initial_shape;
use super::normal::{ContactEvidence, NormalEstimate, surface_normal};
use super::planner::{
    Approach, Workspace, approach_through, beam_direction, into_surface, point_motion,
};
use super::shapes::{MAX_PARAMETERS, Shape, ShapeClass};
use crate::config::{Config, ConfigError, RecognitionConfig, RecognitionStrategy};
use nalgebra::SMatrix;

/// Classes below this weight are not plausible: they do not vote on a candidate.
pub const PLAUSIBLE_WEIGHT: f64 = 0.01;
/// Classes from this weight block a candidate whose start or way there enters their object.
/// Not every plausible class: a few taps leave some classes free to bend into any pose, and
/// they would block every way (a collision in a transit is caught by the deflection limit).
pub const BLOCKING_WEIGHT: f64 = 0.2;
/// Before this many taps, and while no class has [`PLANNING_WEIGHT`], the recogniser taps the
/// side it found the object on, along the grid (its fits are too loose to plan by).
pub const PLANNING_TAPS: usize = 4;
pub const PLANNING_WEIGHT: f64 = 0.5;
/// A predicted contact counts as this many standard deviations from a predicted miss.
const MISS_DISAGREEMENT: f64 = 5.0;
/// Samples of an approach searched for the first contact (then bisected).
const SWEEP_SAMPLES: usize = 32;
/// A start pose is free when every plausible object is this far from the beam (m).
const START_CLEARANCE_M: f64 = 0.01;
/// How far before and past the expected contact a planned approach starts and ends (rad).
const BACK_RAD: f64 = 0.15;
const OVER_RAD: f64 = 0.1;
/// A groove explains at least this many taps, or the slotted cylinder is not a candidate: one
/// tap that reads deep (a late detection) is not a slot, and a slot the taps do not resolve is
/// not reported.
pub const MIN_GROOVE_TAPS: usize = 2;
/// The fewest taps before the recogniser may stop.
pub const MIN_TAPS: usize = 4;
/// Free beams taken from each approach (and its start).
const FREE_SAMPLES: usize = 3;
/// The recogniser gives up after this many approaches per tap it may make (misses included).
const MAX_APPROACHES_PER_TAP: usize = 3;
/// The keys of the slot's edge candidates (beyond any grid level's).
const SLOT_EDGE_KEY: usize = 1000;
/// How far past the grid's band a planned approach may lean (rad).
const BAND_MARGIN_RAD: f64 = 0.03;
/// A grid cell is tapped at most this many times (a repeat averages its noise).
const REPEATS: usize = 3;
/// The most candidates an evaluation holds.
const MAX_CANDIDATES: usize = 48;

/// The family of approaches, set by the sweep that found the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Sweeps across in azimuth, from the left (+1) or the right (-1).
    Across,
    /// Sweeps down in attitude.
    Down,
}

/// What one approach found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TapRecord {
    pub approach: Approach,
    /// None: the approach ended untouched.
    pub tap: Option<TapGeometry>,
    /// The local surface normal at the tap, from it and the taps before it from the same side
    /// ([`super::normal::surface_normal`]).
    pub normal: Option<NormalEstimate>,
}

/// How many taps before one count as its neighbours for the local normal.
const NORMAL_NEIGHBOURS: usize = 3;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Prediction {
    /// The approach's start is inside the object.
    Blocked,
    Miss,
    /// The first contact: the fraction along the approach, the pose and the arc length.
    Contact {
        pose: [f64; 2],
        arc_m: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Work {
    /// Fitting class `k` (and, for the box, the start `turn`).
    Fit {
        class: usize,
        turn: usize,
    },
    /// Evaluating candidate `i` of `count`.
    Plan {
        candidate: usize,
        count: usize,
    },
    Ready,
}

/// What the recogniser concluded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recognition {
    pub class: ShapeClass,
    /// Every class's weight, in [`ShapeClass::ALL`]'s order.
    pub weights: [f64; 5],
    pub fit: Option<Fit>,
    /// Taps that touched, and approaches made.
    pub taps: usize,
    pub approaches: usize,
    /// The class's weight and its tested variances met the tolerances.
    pub converged: bool,
}

/// The recogniser (see the module's docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Recognizer {
    config: RecognitionConfig,
    workspace: Workspace,
    length_m: f64,
    lateral_std_m: f64,
    beam_radius_m: f64,
    records: Vec<TapRecord>,
    taps: Vec<TapGeometry>,
    /// Beams known free: every approach's start, and the poses of a sweep that missed.
    free: Vec<[f64; 3]>,
    /// Approaches that missed: free all along.
    free_sweeps: Vec<Approach>,
    fits: [Option<Fit>; 5],
    fitter: Option<Fitter>,
    weights: [f64; 5],
    work: Work,
    family: Option<Family>,
    /// The first contact's pose (the grid's centre).
    anchor: [f64; 2],
    candidates: Vec<(Approach, bool)>,
    scores: Vec<f64>,
    used: Vec<(usize, i8)>,
    /// Cells whose approach missed: a miss has no noise to average, so it is not repeated.
    missed: Vec<(usize, i8)>,
    /// The cell of the approach being made.
    pending_key: Option<(usize, i8)>,
    candidate_keys: Vec<(usize, i8)>,
    next: Option<Approach>,
    search_index: usize,
    /// Whether the candidates being scored are the early ones (see [`PLANNING_TAPS`]).
    planning_early: bool,
    /// Where the beam rests before the task (free): the search starts there.
    rest: [f64; 2],
    converged: bool,
}

impl Recognizer {
    pub fn new(config: &Config) -> Result<Self, ConfigError> {
        config.validate()?;
        let r = config.recognition;
        let cap = r.max_taps.min(MAX_TAPS);
        Ok(Self {
            config: r,
            workspace: Workspace {
                azimuth_rad: r.workspace_azimuth_rad,
                attitude_rad: r.workspace_attitude_rad,
            },
            length_m: config.beam.length_m,
            lateral_std_m: r.lateral_std_m,
            beam_radius_m: config.beam.radius_m,
            records: Vec::with_capacity(MAX_APPROACHES_PER_TAP * r.max_taps),
            taps: Vec::with_capacity(cap),
            free: Vec::with_capacity(MAX_FREE),
            free_sweeps: Vec::with_capacity(MAX_FREE_SWEEPS),
            fits: [None; 5],
            fitter: None,
            weights: [0.0; 5],
            work: Work::Ready,
            family: None,
            anchor: [0.0; 2],
            candidates: Vec::with_capacity(MAX_CANDIDATES),
            scores: Vec::with_capacity(MAX_CANDIDATES),
            used: Vec::with_capacity(MAX_APPROACHES_PER_TAP * MAX_TAPS),
            missed: Vec::with_capacity(MAX_APPROACHES_PER_TAP * MAX_TAPS),
            pending_key: None,
            candidate_keys: Vec::with_capacity(MAX_CANDIDATES),
            next: None,
            search_index: 0,
            planning_early: false,
            rest: [
                config.exploration.start_azimuth_rad,
                config.exploration.first_attitude_rad,
            ],
            converged: false,
        }
        .with_first_search())
    }

    fn with_first_search(mut self) -> Self {
        self.next = self.search(0);
        self
    }

    /// The search's `i`-th sweep before anything is found. From the rest pose (`rest`, free)
    /// across to one end of the workspace and back across to the other, at the rest's attitude;
    /// then down at the middle azimuth and either side of it; then across, back and forth, at
    /// attitudes stepping up and down from the rest's. Each sweep across starts where a swept
    /// pose is (the workspace's ends), and the downward sweeps come before the lower levels
    /// across, so a surface below is met by the tip and not by a beam moved onto it.
    fn search(&self, i: usize) -> Option<Approach> {
        let ws = &self.workspace;
        let step = self.config.search_step_rad;
        let [az0, az1] = ws.azimuth_rad;
        let [att0, att1] = ws.attitude_rad;
        let rest = self.rest;
        let across = |a: f64, forward: bool| {
            let (from, to) = if forward { (az0, az1) } else { (az1, az0) };
            Approach {
                start: [from, a],
                end: [to, a],
            }
        };
        let down = |az: f64| Approach {
            start: [az, att1],
            end: [az, att0],
        };
        let mid_az = 0.5 * (az0 + az1);
        let mut k = 0;
        let mut take = |a: Approach| {
            let hit = k == i;
            k += 1;
            hit.then_some(a)
        };
        if let Some(a) = take(Approach {
            start: rest,
            end: [az1, rest[1]],
        }) {
            return Some(a);
        }
        if let Some(a) = take(across(rest[1], false)) {
            return Some(a);
        }
        for j in 0..3 {
            let az = mid_az + [0.0, -2.5, 2.5][j] * step;
            if (az0..=az1).contains(&az)
                && let Some(a) = take(down(az))
            {
                return Some(a);
            }
        }
        for level in 1usize..64 {
            let sign = if level % 2 == 1 { 1.0 } else { -1.0 };
            let reach = level.div_ceil(2) as f64 * step;
            let a = rest[1] + sign * reach;
            if a > att1 || a < att0 {
                if reach > att1 - att0 {
                    return None;
                }
                continue;
            }
            for forward in [true, false] {
                if let Some(x) = take(across(a, forward)) {
                    return Some(x);
                }
            }
        }
        None
    }

    /// The approach to make next; None when the recogniser is done (or still working).
    pub fn next_approach(&self) -> Option<Approach> {
        if self.work == Work::Ready {
            self.next
        } else {
            None
        }
    }

    pub fn config(&self) -> &RecognitionConfig {
        &self.config
    }

    /// The azimuth of the first contact: crossing it is crossing the object.
    pub fn beam_radius_m(&self) -> f64 {
        self.beam_radius_m
    }

    pub fn anchor_azimuth_rad(&self) -> f64 {
        self.anchor[0]
    }

    pub fn is_ready(&self) -> bool {
        self.work == Work::Ready
    }

    /// The local normal at `tap`, made along `approach`: its evidence with that of up to
    /// [`NORMAL_NEIGHBOURS`] taps before it from the same side (their chords lie on the same
    /// patch of surface), faced against the approach's motion.
    fn local_normal(&self, approach: &Approach, tap: &TapGeometry) -> Option<NormalEstimate> {
        let evidence = |t: &TapGeometry| ContactEvidence {
            point_m: t.point().into(),
            point_std_m: t.lateral_std_m,
            // A contact short of the tip lies along the surface; a tip's does not.
            tangent: (t.arc_m < self.length_m - 2.0 * t.arc_std_m).then_some(t.direction),
            tangent_std_rad: t.lateral_std_m / t.arc_m.max(1e-3),
            force_direction: t.force_direction,
        };
        let side = approach.direction();
        let mut contacts = [evidence(tap); NORMAL_NEIGHBOURS + 1];
        let mut n = 0;
        for r in self.records.iter().rev() {
            if n == NORMAL_NEIGHBOURS {
                break;
            }
            let d = r.approach.direction();
            if let Some(t) = r.tap.filter(|_| d[0] * side[0] + d[1] * side[1] > 0.5) {
                contacts[NORMAL_NEIGHBOURS - 1 - n] = evidence(&t);
                n += 1;
            }
        }
        let (az, el) = crate::frames::spherical_angles(&tap.point());
        let motion = point_motion([az, el], side);
        let first = NORMAL_NEIGHBOURS - n;
        surface_normal(&contacts[first..], NORMAL_NEIGHBOURS, (-motion).into())
    }

    /// The approaches made so far.
    pub fn records(&self) -> &[TapRecord] {
        &self.records
    }

    /// Record what the last approach found; the recogniser then works toward the next one.
    pub fn record(&mut self, approach: Approach, tap: Option<TapGeometry>) {
        let tap = tap.filter(|t| t.is_valid());
        let normal = tap.and_then(|t| self.local_normal(&approach, &t));
        if self.records.len() < self.records.capacity() {
            self.records.push(TapRecord {
                approach,
                tap,
                normal,
            });
        }
        // The sweep was free up to its contact: its start and poses between, up to two thirds
        // of the way to the contact; one that missed was free all along.
        if tap.is_none() && self.free_sweeps.len() < self.free_sweeps.capacity() {
            self.free_sweeps.push(approach);
        }
        let reach = match tap {
            Some(t) => {
                let (az, el) = crate::frames::spherical_angles(&t.point());
                let d = approach.direction();
                let s = ((az - approach.start[0]) * d[0] + (el - approach.start[1]) * d[1])
                    / approach.length_rad().max(1e-9);
                (2.0 / 3.0) * s.clamp(0.0, 1.0)
            }
            None => 0.0,
        };
        for k in 0..=FREE_SAMPLES {
            let s = reach * k as f64 / FREE_SAMPLES as f64;
            if self.free.len() < self.free.capacity() && (k == 0 || reach > 0.0) {
                self.free.push(beam_direction(approach.at(s)).into());
            }
        }
        if let Some(key) = self.pending_key.take()
            && tap.is_none()
            && self.missed.len() < self.missed.capacity()
        {
            self.missed.push(key);
        }
        self.next = None;
        match tap {
            Some(t) if self.taps.len() < self.taps.capacity() => {
                if self.family.is_none() {
                    self.family = Some(if approach.direction()[1].abs() > 0.5 {
                        Family::Down
                    } else {
                        Family::Across
                    });
                    let (az, el) = crate::frames::spherical_angles(&t.point());
                    self.anchor = [az, el];
                }
                self.taps.push(t);
                self.start_fits();
            }
            _ if self.family.is_none() => {
                self.search_index += 1;
                self.next = self.search(self.search_index);
                self.work = Work::Ready;
            }
            // A miss is evidence too (the beam was free where a fit put the object): refit.
            _ => self.start_fits(),
        }
    }

    fn start_fits(&mut self) {
        self.work = Work::Fit { class: 0, turn: 0 };
        self.fitter = Some(self.fitter_for(0, 0));
    }

    /// The fits of a class: from its last solution (start 0), then afresh from the taps (1;
    /// a fit warm-started from a few taps can sit in a minimum the later taps do not want),
    /// and for the box afresh with its section turned by 45 degrees (2).
    fn fitter_for(&self, class: usize, start: usize) -> Fitter {
        let c = ShapeClass::ALL[class];
        let shape = match (&self.fits[class], start) {
            (Some(f), 0) => f.shape.recentred(),
            _ => initial_shape(
                c,
                &self.taps,
                self.fits[ShapeClass::Cylinder.code()].as_ref(),
                if start == 2 {
                    std::f64::consts::FRAC_PI_4
                } else {
                    0.0
                },
                self.length_m,
            ),
        };
        Fitter::new(shape, self.length_m)
    }

    fn starts_of(&self, class: usize) -> usize {
        let fresh = if self.taps.len() > 1 { 2 } else { 1 };
        if ShapeClass::ALL[class] == ShapeClass::Box {
            fresh + 1
        } else {
            fresh
        }
    }

    /// One unit of work (call once a tick until [`Self::is_ready`]).
    pub fn work(&mut self) {
        match self.work {
            Work::Ready => {}
            Work::Fit { class, turn } => {
                let fitter = self
                    .fitter
                    .as_mut()
                    .expect("a fit in progress has a fitter");
                if !fitter.is_done() {
                    fitter.work(&FitData {
                        taps: &self.taps,
                        free: &self.free,
                        free_sweeps: &self.free_sweeps,
                        free_std_m: self.lateral_std_m,
                        beam_radius_m: self.beam_radius_m,
                    });
                    return;
                }
                let fit = fitter.fit();
                let better = self.fits[class]
                    .as_ref()
                    .is_none_or(|old| turn == 0 || fit.cost < old.cost);
                if better && fit.cost.is_finite() {
                    self.fits[class] = Some(fit);
                }
                let turns = self.starts_of(class);
                let (class, turn) = if turn + 1 < turns {
                    (class, turn + 1)
                } else {
                    (class + 1, 0)
                };
                if class < ShapeClass::ALL.len() {
                    self.work = Work::Fit { class, turn };
                    self.fitter = Some(self.fitter_for(class, turn));
                } else {
                    self.fitter = None;
                    let mut eligible = self.fits;
                    let slotted = ShapeClass::SlottedCylinder.code();
                    if eligible[slotted]
                        .as_ref()
                        .is_some_and(|f| self.groove_taps(f) < MIN_GROOVE_TAPS)
                    {
                        eligible[slotted] = None;
                    }
                    self.weights = class_weights(&eligible);
                    self.converged = self.tolerances_met();
                    if self.converged || self.taps.len() >= self.taps.capacity() {
                        self.next = None;
                        self.work = Work::Ready;
                    } else {
                        self.start_plan();
                    }
                }
            }
            Work::Plan { candidate, count } => {
                if candidate < count {
                    let score = self.score(candidate);
                    self.scores.push(score);
                    self.work = Work::Plan {
                        candidate: candidate + 1,
                        count,
                    };
                } else {
                    self.finish_plan();
                }
            }
        }
    }

    /// The taps a slotted cylinder's fit explains by its groove: those that reach deeper than
    /// its outer surface by more than half the groove's depth.
    fn groove_taps(&self, fit: &Fit) -> usize {
        let outer = Shape {
            class: ShapeClass::Cylinder,
            ..fit.shape
        };
        let depth = fit.shape.parameters[7].abs();
        self.taps
            .iter()
            .filter(|t| {
                let (gap, _) = outer.segment_contact_from(
                    &nalgebra::Vector3::from(t.origin_m),
                    &nalgebra::Vector3::from(t.direction),
                    self.length_m,
                );
                gap - t.beam_radius_m < -0.5 * depth
            })
            .count()
    }

    /// Where a slotted cylinder's groove edges can lie: between the taps that reached into the
    /// groove and the nearest that did not, along its axis. A groove's residuals jump at its
    /// edges, so the fit's linearised covariance says nothing about them; the brackets do. Each
    /// edge's standard deviation is its bracket's width over sqrt(12) (a uniform position within
    /// it), infinite when no tap bounds it; returned as (lower, upper).
    pub fn groove_edge_stds(&self, fit: &Fit) -> (f64, f64) {
        let s = fit.shape.recentred();
        let p = s.parameters;
        let a = s.direction();
        let axis_point = s.origin + p[2] * s.frame.column(0) + p[3] * s.frame.column(1);
        let outer = Shape {
            class: ShapeClass::Cylinder,
            ..s
        };
        let depth = p[7].abs();
        let (mut in_lo, mut in_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut heights = [(0.0, false); MAX_TAPS];
        let n = self.taps.len().min(MAX_TAPS);
        for (k, t) in self.taps.iter().take(n).enumerate() {
            let (gap, _) = outer.segment_contact_from(
                &nalgebra::Vector3::from(t.origin_m),
                &nalgebra::Vector3::from(t.direction),
                self.length_m,
            );
            let inside = gap - t.beam_radius_m < -0.5 * depth;
            let h = (t.point() - axis_point).dot(&a);
            heights[k] = (h, inside);
            if inside {
                in_lo = in_lo.min(h);
                in_hi = in_hi.max(h);
            }
        }
        if in_lo > in_hi {
            return (f64::INFINITY, f64::INFINITY);
        }
        let below = heights[..n]
            .iter()
            .filter(|(h, inside)| !inside && *h < in_lo)
            .map(|x| x.0)
            .fold(f64::NEG_INFINITY, f64::max);
        let above = heights[..n]
            .iter()
            .filter(|(h, inside)| !inside && *h > in_hi)
            .map(|x| x.0)
            .fold(f64::INFINITY, f64::min);
        let twelve = 12.0_f64.sqrt();
        ((in_lo - below) / twelve, (above - in_hi) / twelve)
    }

    /// Run [`Self::work`] until ready (tests and offline analysis).
    pub fn work_until_ready(&mut self) {
        let mut budget = 1_000_000;
        while !self.is_ready() && budget > 0 {
            self.work();
            budget -= 1;
        }
    }

    fn best_fit(&self) -> Option<&Fit> {
        self.fits[best_class(&self.weights).code()].as_ref()
    }

    /// Whether the best class is confident and its tested standard deviations are within half
    /// their tolerances (two standard deviations within the tolerance).
    fn tolerances_met(&self) -> bool {
        if self.taps.len() < MIN_TAPS {
            return false;
        }
        let class = best_class(&self.weights);
        if self.weights[class.code()] < self.config.confidence {
            return false;
        }
        let Some(fit) = self.fits[class.code()].as_ref() else {
            return false;
        };
        // A standard deviation of zero is a degenerate fit's, not a certain one.
        let stds = self.tested_stds(class, fit);
        tested_quantities(class, &self.config)
            .iter()
            .zip(stds)
            .all(|(q, s)| q.is_none_or(|q| s > 0.0 && 2.0 * s <= q.tolerance))
    }

    /// The standard deviations of `class`'s tested quantities ([`tested_quantities`]'s order):
    /// the fit's linearised ones, but for a slotted cylinder its cylinder's (the plain
    /// cylinder's fit: a groove's jumps make the slotted fit's own meaningless) and its groove's
    /// brackets ([`Self::groove_edge_stds`]).
    pub fn tested_stds(&self, class: ShapeClass, fit: &Fit) -> [f64; 4] {
        let quantities = tested_quantities(class, &self.config);
        let mut out = [f64::NAN; 4];
        for (o, q) in out.iter_mut().zip(&quantities) {
            if let Some(q) = q {
                *o = q.std(&fit.covariance);
            }
        }
        if class == ShapeClass::SlottedCylinder {
            let cylinder = self.fits[ShapeClass::Cylinder.code()].as_ref();
            out[0] = cylinder.map_or(f64::INFINITY, |c| c.std(4));
            out[1] = cylinder.map_or(f64::INFINITY, |c| c.direction_std_rad());
            let (lo, hi) = self.groove_edge_stds(fit);
            out[2] = 0.5 * lo.hypot(hi);
            out[3] = lo.hypot(hi);
        }
        out
    }

    /// The recogniser's conclusion so far.
    pub fn recognition(&self) -> Recognition {
        let class = best_class(&self.weights);
        Recognition {
            class,
            weights: self.weights,
            fit: self.fits[class.code()],
            taps: self.taps.len(),
            approaches: self.records.len(),
            converged: self.converged,
        }
    }

    /// Every class's fit (None where it has not run or failed).
    pub fn fits(&self) -> &[Option<Fit>; 5] {
        &self.fits
    }

    fn plausible(&self) -> impl Iterator<Item = (f64, &Fit)> {
        self.fits
            .iter()
            .zip(self.weights)
            .filter_map(|(f, w)| f.as_ref().filter(|_| w >= PLAUSIBLE_WEIGHT).map(|f| (w, f)))
    }

    fn start_plan(&mut self) {
        self.fill_candidates(false);
        if self.candidates.is_empty() {
            // The first side's cells are spent before the fits are firm: plan anyway.
            self.fill_candidates(true);
        }
        self.work = Work::Plan {
            candidate: 0,
            count: self.candidates.len(),
        };
    }

    fn fill_candidates(&mut self, late: bool) {
        self.candidates.clear();
        self.candidate_keys.clear();
        self.scores.clear();
        let Some(family) = self.family else {
            return;
        };
        let levels = self.config.levels.max(2);
        let band = match family {
            Family::Across => self.config.attitude_band_rad,
            Family::Down => self.config.azimuth_band_rad,
        };
        let early = !late
            && (self.taps.len() < PLANNING_TAPS
                || self.weights.iter().all(|&w| w < PLANNING_WEIGHT));
        self.planning_early = early;
        let first_side = if self
            .records
            .iter()
            .find(|r| r.tap.is_some())
            .is_some_and(|r| r.approach.direction()[0] < 0.0)
        {
            -1
        } else {
            1
        };
        let sides: &[i8] = match family {
            Family::Across if early => {
                if first_side > 0 {
                    &[1]
                } else {
                    &[-1]
                }
            }
            Family::Across => &[1, -1],
            Family::Down => &[1],
        };
        // Uniform: the grid in its fixed order, bottom to top, the sides alternating.
        for j in 0..levels {
            for &side in sides {
                // Early, every tap a new cell: the fits cannot yet say which is worth repeating.
                let repeats = if early { 1 } else { REPEATS };
                if self.is_spent((j, side), repeats) {
                    continue;
                }
                let offset = band * (2.0 * j as f64 / (levels - 1) as f64 - 1.0);
                let planned = self.config.strategy == RecognitionStrategy::Active && !early;
                if let Some(a) = self.candidate(family, side, offset, planned)
                    && self.candidates.len() < MAX_CANDIDATES
                {
                    self.candidates.push((a, planned));
                    self.candidate_keys.push((j, side));
                }
            }
        }
        // The slot's edges, where a plausible slotted cylinder puts them: the grid's levels are
        // too coarse to place a groove of a centimetre or two to the millimetres asked.
        let slotted = ShapeClass::SlottedCylinder.code();
        if family == Family::Across
            && self.config.strategy == RecognitionStrategy::Active
            && !early
            && self.weights[slotted] >= PLAUSIBLE_WEIGHT
            && let Some(f) = self.fits[slotted].as_ref()
        {
            let s = f.shape.recentred();
            let p = s.parameters;
            let a = s.direction();
            let axis_point = s.origin + p[2] * s.frame.column(0) + p[3] * s.frame.column(1);
            for (e, along) in [p[5] - p[6].abs(), p[5] + p[6].abs()]
                .into_iter()
                .enumerate()
            {
                let (_, el) = crate::frames::spherical_angles(&(axis_point + along * a));
                for &side in sides {
                    let key = (SLOT_EDGE_KEY + e, side);
                    if self.is_spent(key, REPEATS) {
                        continue;
                    }
                    if let Some(c) = self.candidate(family, side, el - self.anchor[1], true)
                        && self.candidates.len() < MAX_CANDIDATES
                    {
                        self.candidates.push((c, true));
                        self.candidate_keys.push(key);
                    }
                }
            }
        }
    }

    /// Whether a cell was tapped `repeats` times or missed.
    fn is_spent(&self, key: (usize, i8), repeats: usize) -> bool {
        self.missed.contains(&key) || self.used.iter().filter(|&&u| u == key).count() >= repeats
    }

    /// The grid's approach at `offset` from the anchor on `side`, expected to touch where the
    /// best class predicts (planned along its normal when `planned`), clipped to the workspace.
    fn candidate(&self, family: Family, side: i8, offset: f64, planned: bool) -> Option<Approach> {
        let ws = &self.workspace;
        let band = match family {
            Family::Across => self.config.attitude_band_rad,
            Family::Down => self.config.azimuth_band_rad,
        };
        let s = f64::from(side);
        let sweep = match family {
            Family::Across => {
                let a = self.anchor[1] + offset;
                let (from, to) = if side > 0 {
                    (ws.azimuth_rad[0], ws.azimuth_rad[1])
                } else {
                    (ws.azimuth_rad[1], ws.azimuth_rad[0])
                };
                Approach {
                    start: [from, a],
                    end: [to, a],
                }
            }
            Family::Down => {
                let az = self.anchor[0] + offset;
                Approach {
                    start: [az, ws.attitude_rad[1]],
                    end: [az, ws.attitude_rad[0]],
                }
            }
        };
        if !ws.contains(sweep.start) || !ws.contains(sweep.end) {
            return None;
        }
        // Only a firm fit shortens a sweep: one from a few taps can put the surface anywhere,
        // and a sweep started past where the surface really is starts in it. A side not yet
        // touched is swept whole first: a fit of the other side's taps says little about it.
        let Some(best) = self
            .best_fit()
            .filter(|_| planned && self.touched_from(family, side))
        else {
            return Some(sweep);
        };
        match predict(&best.shape, &sweep, self.length_m) {
            // Down onto a surface the tip meets it: the normal's part along the beam cannot be
            // followed, and a sideways lean would start the beam below a tilted surface's
            // level. Straight down, from just above where the tip is expected.
            Prediction::Contact { pose, .. } if family == Family::Down => Some(Approach {
                start: [pose[0], (pose[1] + BACK_RAD).min(ws.attitude_rad[1])],
                end: [pose[0], (pose[1] - OVER_RAD).max(ws.attitude_rad[0])],
            }),
            Prediction::Contact { pose, arc_m } => {
                let d = if planned {
                    let q = arc_m * beam_direction(pose);
                    let n = best.shape.normal(&q);
                    into_surface(pose, &n).map(|(d, _)| d)
                } else {
                    None
                };
                let dir = d.unwrap_or(sweep.direction());
                // Keep the family's sense: from the left to larger azimuths, and so on.
                let wrong = match family {
                    Family::Across => dir[0] * s < 0.0,
                    Family::Down => dir[1] > 0.0,
                };
                let dir = if wrong { [-dir[0], -dir[1]] } else { dir };
                let band_limits = match family {
                    // The grid's band (and a level's margin): a planned approach that leaned
                    // out of it would meet the object's ends, which the primitives do not have.
                    Family::Across => Workspace {
                        azimuth_rad: ws.azimuth_rad,
                        attitude_rad: [
                            (self.anchor[1] - band - BAND_MARGIN_RAD).max(ws.attitude_rad[0]),
                            (self.anchor[1] + band + BAND_MARGIN_RAD).min(ws.attitude_rad[1]),
                        ],
                    },
                    Family::Down => *ws,
                };
                approach_through(pose, dir, BACK_RAD, OVER_RAD, &band_limits).or(Some(sweep))
            }
            _ => Some(sweep),
        }
    }

    /// Whether an approach of `family` from `side` has touched the object.
    fn touched_from(&self, family: Family, side: i8) -> bool {
        family == Family::Down
            || self
                .records
                .iter()
                .any(|r| r.tap.is_some() && r.approach.direction()[0] * f64::from(side) > 0.0)
    }

    /// A candidate's score (see the module's docs); minus infinity when it is unsafe.
    fn score(&self, i: usize) -> f64 {
        let (a, _) = self.candidates[i];
        let plausible: [(f64, Option<Prediction>); 5] = core::array::from_fn(|k| {
            let w = self.weights[k];
            match &self.fits[k] {
                Some(f) if w >= PLAUSIBLE_WEIGHT => (w, Some(predict(&f.shape, &a, self.length_m))),
                _ => (w, None),
            }
        });
        // Early, the family's sweeps start at the workspace's edge, as the search's did, and the
        // loose fits of a few taps would block them all: they are not checked against the fits.
        if !self.planning_early
            && (plausible
                .iter()
                .any(|(w, p)| *w >= BLOCKING_WEIGHT && matches!(p, Some(Prediction::Blocked)))
                || !self.way_is_free(&a))
        {
            return f64::NEG_INFINITY;
        }
        let best_class = best_class(&self.weights);
        let Some(reference) = plausible[best_class.code()].1 else {
            return 0.0;
        };
        let sigma_arc = self.config.arc_std_m;
        let mut disagreement = 0.0;
        for (w, p) in plausible.iter() {
            let Some(p) = p else { continue };
            let d2 = match (reference, *p) {
                (
                    Prediction::Contact {
                        pose: p0,
                        arc_m: t0,
                    },
                    Prediction::Contact {
                        pose: p1,
                        arc_m: t1,
                    },
                ) => {
                    let lateral = beam_direction(p0).angle(&beam_direction(p1)) * t0;
                    (lateral / self.lateral_std_m).powi(2) + ((t1 - t0) / sigma_arc).powi(2)
                }
                (Prediction::Contact { .. }, _) | (_, Prediction::Contact { .. }) => {
                    MISS_DISAGREEMENT * MISS_DISAGREEMENT
                }
                _ => 0.0,
            };
            disagreement += w * d2.min(MISS_DISAGREEMENT * MISS_DISAGREEMENT);
        }
        let information = match (reference, self.best_fit()) {
            (Prediction::Contact { pose, arc_m }, Some(fit)) => {
                let tap = TapGeometry {
                    direction: beam_direction(pose).into(),
                    origin_m: [0.0; 3],
                    force_direction: None,
                    arc_m,
                    arc_std_m: sigma_arc,
                    lateral_std_m: self.lateral_std_m,
                    beam_radius_m: 0.0,
                };
                variance_reduction(fit, &tap, self.length_m, &self.config)
            }
            _ => 0.0,
        };
        // A slot edge's candidate splits its bracket: what it teaches is the bracket's width.
        let edge = match self.candidate_keys[i].0 {
            k if k >= SLOT_EDGE_KEY => self.fits[ShapeClass::SlottedCylinder.code()]
                .as_ref()
                .map_or(0.0, |f| {
                    let (lo, hi) = self.groove_edge_stds(f);
                    let s = if k == SLOT_EDGE_KEY { lo } else { hi };
                    (2.0 * s.min(1.0) / self.config.slot_tolerance_m).powi(2)
                }),
            _ => 0.0,
        };
        disagreement + information + edge
    }

    /// Whether the way from the last approach's start to `a`'s start keeps clear of the
    /// blocking classes' objects. A crossing's poses above the grid's band are checked against
    /// the bounded primitives (plane, sphere) only: the others are infinite along their axis,
    /// and the transit attitude is the workspace's clearance over the objects it explores (a
    /// configured assumption, as a robot's safe height is). Within the band (the way down to
    /// the new start) every blocking class is checked: a sphere's far side is met there.
    fn way_is_free(&self, a: &Approach) -> bool {
        let from = self.records.last().map_or(a.start, |r| r.approach.start);
        let legs = transit(
            from,
            a.start,
            self.anchor[0],
            self.config.transit_attitude_rad,
        );
        let crossing = legs[1].is_some();
        for (l, leg) in legs.iter().flatten().enumerate() {
            for k in 0..=8 {
                // The way's first pose is where the beam is now: free, whatever a fit says.
                if l == 0 && k == 0 {
                    continue;
                }
                let pose = leg.at(k as f64 / 8.0);
                let b = beam_direction(pose);
                // The new start needs a margin; the way there must only not enter.
                let margin = if pose == a.start {
                    START_CLEARANCE_M
                } else {
                    0.0
                };
                let in_band = self.family == Some(Family::Across)
                    && pose[1] <= self.anchor[1] + self.config.attitude_band_rad + BAND_MARGIN_RAD;
                for (w, f) in self.plausible() {
                    let bounded = matches!(f.shape.class, ShapeClass::Plane | ShapeClass::Sphere);
                    let checked = !crossing || bounded || in_band;
                    if w >= BLOCKING_WEIGHT
                        && checked
                        && f.shape.segment_contact(&b, self.length_m).0 < margin
                    {
                        return false;
                    }
                }
            }
        }
        true
    }

    fn finish_plan(&mut self) {
        let mut safe = self
            .scores
            .iter()
            .enumerate()
            .filter(|(_, s)| s.is_finite());
        // Uniform: the first safe one in the grid's order; active: the best.
        let pick = match self.config.strategy {
            RecognitionStrategy::Uniform => safe.next().map(|p| p.0),
            RecognitionStrategy::Active => safe
                .fold(None::<(usize, f64)>, |b, (i, &s)| match b {
                    Some((_, bs)) if bs >= s => b,
                    _ => Some((i, s)),
                })
                .map(|p| p.0),
        };
        self.next = pick.map(|i| self.candidates[i].0);
        self.pending_key = pick.map(|i| self.candidate_keys[i]);
        if let Some(i) = pick
            && self.used.len() < self.used.capacity()
        {
            self.used.push(self.candidate_keys[i]);
        }
        self.work = Work::Ready;
    }
}

/// The legs from one start pose to another: straight when the azimuth stays on one side of
/// `anchor_rad`, else up to `transit_rad`, across, and down.
pub fn transit(
    from: [f64; 2],
    to: [f64; 2],
    anchor_rad: f64,
    transit_rad: f64,
) -> [Option<Approach>; 3] {
    let crosses = (from[0] - anchor_rad) * (to[0] - anchor_rad) < 0.0;
    if !crosses {
        return [
            Some(Approach {
                start: from,
                end: to,
            }),
            None,
            None,
        ];
    }
    let up = [from[0], transit_rad.max(from[1])];
    let over = [to[0], transit_rad.max(to[1])];
    [
        Some(Approach {
            start: from,
            end: up,
        }),
        Some(Approach {
            start: up,
            end: over,
        }),
        Some(Approach {
            start: over,
            end: to,
        }),
    ]
}

/// The first contact along `a` with `shape`, a straight beam `length_m` long.
fn predict(shape: &Shape, a: &Approach, length_m: f64) -> Prediction {
    let gap = |s: f64| shape.segment_contact(&beam_direction(a.at(s)), length_m).0;
    if gap(0.0) <= 0.0 {
        return Prediction::Blocked;
    }
    let mut prev = 0.0;
    for k in 1..=SWEEP_SAMPLES {
        let s = k as f64 / SWEEP_SAMPLES as f64;
        if gap(s) <= 0.0 {
            let (mut lo, mut hi) = (prev, s);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                if gap(mid) <= 0.0 { hi = mid } else { lo = mid }
            }
            let pose = a.at(hi);
            let (_, arc_m) = shape.segment_contact(&beam_direction(pose), length_m);
            return Prediction::Contact { pose, arc_m };
        }
        prev = s;
    }
    Prediction::Miss
}

/// One tested quantity: the parameters whose variances it sums (times `scale`), and its
/// tolerance (the parameters' units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantity {
    pub name: &'static str,
    pub parameters: [usize; 2],
    pub count: usize,
    pub scale: f64,
    pub tolerance: f64,
}

impl Quantity {
    pub fn std(&self, cov: &SMatrix<f64, MAX_PARAMETERS, MAX_PARAMETERS>) -> f64 {
        let v: f64 = self.parameters[..self.count]
            .iter()
            .map(|&i| cov[(i, i)])
            .sum();
        self.scale * v.max(0.0).sqrt()
    }
}

/// The quantities the stopping rule tests for `class`, with the configured tolerances.
pub fn tested_quantities(class: ShapeClass, c: &RecognitionConfig) -> [Option<Quantity>; 4] {
    let q = |name, parameters: [usize; 2], count, scale, tolerance| {
        Some(Quantity {
            name,
            parameters,
            count,
            scale,
            tolerance,
        })
    };
    let axis = c.axis_tolerance_deg.to_radians();
    match class {
        ShapeClass::Plane => [
            q(
                "normal",
                [0, 1],
                2,
                1.0,
                c.normal_tolerance_deg.to_radians(),
            ),
            None,
            None,
            None,
        ],
        ShapeClass::Sphere => [
            q("radius", [3, 0], 1, 1.0, c.radius_tolerance_m),
            None,
            None,
            None,
        ],
        ShapeClass::Cylinder => [
            q("radius", [4, 0], 1, 1.0, c.radius_tolerance_m),
            q("axis", [0, 1], 2, 1.0, axis),
            None,
            None,
        ],
        ShapeClass::Box => [
            q("axis", [0, 1], 2, 1.0, axis),
            q("half_width_u", [5, 0], 1, 1.0, c.radius_tolerance_m),
            q("half_width_v", [6, 0], 1, 1.0, c.radius_tolerance_m),
            None,
        ],
        ShapeClass::SlottedCylinder => [
            q("radius", [4, 0], 1, 1.0, c.radius_tolerance_m),
            q("axis", [0, 1], 2, 1.0, axis),
            q("slot_position", [5, 0], 1, 1.0, c.slot_tolerance_m),
            q("slot_width", [6, 0], 1, 2.0, c.slot_tolerance_m),
        ],
    }
}

/// How much a tap would shrink the tested variances of `fit`, each over its tolerance squared
/// (the covariance's linearised update by the tap's two residuals, unit variance each).
fn variance_reduction(fit: &Fit, tap: &TapGeometry, length_m: f64, c: &RecognitionConfig) -> f64 {
    let k = fit.shape.class.parameter_count();
    let base = residuals(&fit.shape, tap, length_m);
    let mut j = SMatrix::<f64, 2, MAX_PARAMETERS>::zeros();
    for p in 0..k {
        let h = 1e-6 * (1.0 + fit.shape.parameters[p].abs());
        let mut s = fit.shape;
        s.parameters[p] += h;
        let r = residuals(&s, tap, length_m);
        j[(0, p)] = (r[0] - base[0]) / h;
        j[(1, p)] = (r[1] - base[1]) / h;
    }
    let cov = fit.covariance;
    if !cov.iter().all(|x| x.is_finite()) {
        return 0.0;
    }
    let sj = cov * j.transpose();
    let inner = SMatrix::<f64, 2, 2>::identity() + j * sj;
    let Some(inv) = inner.try_inverse() else {
        return 0.0;
    };
    let updated = cov - sj * inv * sj.transpose();
    tested_quantities(fit.shape.class, c)
        .iter()
        .flatten()
        .map(|q| {
            let before = q.std(&cov).powi(2);
            let after = q.std(&updated).powi(2);
            ((before - after) / (q.tolerance * q.tolerance)).max(0.0)
        })
        .sum()
}
