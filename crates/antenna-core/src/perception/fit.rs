//! Fitting the taps to a primitive: robust Levenberg-Marquardt on the beam's contact model,
//! stepped a bounded amount of work at a time, and the information criterion that chooses
//! among the classes.
//!
//! A tap is a straight beam from the base along its measured direction that touched the
//! surface at an arc length read with an uncertainty. Its two residuals are
//! - the smallest signed distance from the surface along the beam ([`Shape::segment_contact`]),
//!   less the beam's radius (its centre line is measured, its surface touches), over the
//!   lateral uncertainty: a beam that touched does not pass clear of the object nor
//!   through it, whatever its arc length;
//! - the arc length where the model's beam comes closest, less the measured one, over its
//!   uncertainty.
//!
//! Along a side the contact lies where the beam is tangent to the surface, so the direction,
//! which the encoders and the deflection estimate measure to a millimetre, carries the shape;
//! the arc length (centimetres) only places it along the beam, and so sets the scale, which the
//! directions from one base cannot. A beam that was free (an approach's start, the poses a
//! sweep passed untouched) adds one residual, the depth it would reach into the object over
//! the lateral uncertainty, zero when it passes clear. Residuals are weighted by Cauchy's loss (scale
//! [`CAUCHY_SCALE`] standard deviations), so a tap on an edge the primitive does not have does
//! not drag the fit.
//!
//! The Jacobian is numerical (forward differences, one parameter per work unit): the residuals
//! are minima over the beam and have no simpler derivative (their derivative is the distance's
//! at the minimum, the envelope theorem, which is what the difference measures).

use super::planner::{Approach, beam_direction};
use super::shapes::{MAX_PARAMETERS, Shape, ShapeClass};
use nalgebra::{SMatrix, SVector, Vector3};

/// The most taps a fit holds.
pub const MAX_TAPS: usize = 48;
/// The most prior rows a class has (the slotted cylinder's: the axis's two, radius, depth,
/// half width).
const MAX_PRIORS: usize = 5;
/// The most free beams a fit holds: poses the beam held or swept through untouched.
pub const MAX_FREE: usize = 192;
/// The most free sweeps (approaches that missed) a fit holds.
pub const MAX_FREE_SWEEPS: usize = 64;
/// A free sweep is checked at this many poses along it.
const SWEEP_CHECKS: usize = 24;
const MAX_RESIDUALS: usize = 2 * MAX_TAPS + MAX_FREE + MAX_FREE_SWEEPS + MAX_PRIORS;

/// The weak priors every fit carries, so that a few taps give a shape and not a degenerate one:
/// objects stand (their axis within about 30 degrees of the vertical), are of hand size
/// (radius or half width 4 cm give or take 6), and a groove is about 1 cm deep and 2 cm wide
/// give or take 2. A plane's normal and every place have none.
pub const PRIOR_TILT_STD_RAD: f64 = 0.5;
pub const PRIOR_SIZE_M: (f64, f64) = (0.04, 0.06);
pub const PRIOR_SLOT_M: (f64, f64) = (0.01, 0.02);

/// The prior rows of `shape` (in standard deviations) and their count.
pub fn prior_residuals(shape: &Shape) -> ([f64; MAX_PRIORS], usize) {
    let p = &shape.parameters;
    let mut r = [0.0; MAX_PRIORS];
    let size = |x: f64| (x.abs() - PRIOR_SIZE_M.0) / PRIOR_SIZE_M.1;
    let slot = |x: f64| (x.abs() - PRIOR_SLOT_M.0) / PRIOR_SLOT_M.1;
    let mut n = 0;
    let mut push = |v: f64| {
        r[n] = v;
        n += 1;
    };
    if shape.class != ShapeClass::Plane && shape.class.is_directed() {
        let d = shape.direction();
        // The direction's sense is free: its part across the vertical, whichever way it points.
        let d = if d.z < 0.0 { -d } else { d };
        push(d.x / PRIOR_TILT_STD_RAD);
        push(d.y / PRIOR_TILT_STD_RAD);
    }
    match shape.class {
        ShapeClass::Plane => {}
        ShapeClass::Sphere => push(size(p[3])),
        ShapeClass::Cylinder => push(size(p[4])),
        ShapeClass::Box => {
            push(size(p[5]));
            push(size(p[6]));
        }
        ShapeClass::SlottedCylinder => {
            push(size(p[4]));
            push(slot(p[7]));
            push(slot(2.0 * p[6]) * 0.5);
        }
    }
    (r, n)
}

/// Residuals beyond this many standard deviations weigh less and less (Cauchy's loss).
pub const CAUCHY_SCALE: f64 = 3.0;
/// A fit stops after this many accepted or rejected steps.
pub const MAX_ITERATIONS: usize = 60;

type Square = SMatrix<f64, MAX_PARAMETERS, MAX_PARAMETERS>;
type Column = SVector<f64, MAX_PARAMETERS>;

/// One tap as the recogniser reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TapGeometry {
    /// The beam's line at the contact: its direction there (unit, world frame), and where the
    /// line is at arc length zero (the base for a straight beam; a sagging or pressed beam's
    /// tangent at the contact passes a little off it).
    pub direction: [f64; 3],
    pub origin_m: [f64; 3],
    /// The contact's arc length and its standard deviation (m).
    pub arc_m: f64,
    pub arc_std_m: f64,
    /// The standard deviation of the beam's place across its direction (m).
    pub lateral_std_m: f64,
    /// The beam's radius (m): its centre line touches a surface this far from it.
    pub beam_radius_m: f64,
    /// The contact force's direction across the beam (unit, world; the force on the beam), when
    /// the hold's wrench read it.
    pub force_direction: Option<[f64; 3]>,
}

impl TapGeometry {
    pub fn is_valid(&self) -> bool {
        let d = Vector3::from(self.direction);
        d.iter().all(|x| x.is_finite())
            && self.origin_m.iter().all(|x| x.is_finite())
            && (d.norm() - 1.0).abs() < 1e-6
            && self.arc_m.is_finite()
            && self.arc_m > 0.0
            && self.arc_std_m.is_finite()
            && self.arc_std_m > 0.0
            && self.lateral_std_m.is_finite()
            && self.lateral_std_m > 0.0
            && self.beam_radius_m.is_finite()
            && self.beam_radius_m >= 0.0
    }
    pub fn point(&self) -> Vector3<f64> {
        Vector3::from(self.origin_m) + self.arc_m * Vector3::from(self.direction)
    }
}

/// A free beam's residual (standard deviations): how deep into `shape` its surface (its centre
/// line `beam_radius_m` out) would reach.
pub fn free_residual(
    shape: &Shape,
    direction: &[f64; 3],
    length_m: f64,
    lateral_std_m: f64,
    beam_radius_m: f64,
) -> f64 {
    let (gap, _) = shape.segment_contact(&Vector3::from(*direction), length_m);
    (gap - beam_radius_m).min(0.0) / lateral_std_m
}

/// A sweep that missed: how deep into `shape` the beam would have reached at its deepest pose
/// along it (standard deviations; zero when the whole sweep passes clear).
pub fn free_sweep_residual(
    shape: &Shape,
    sweep: &Approach,
    length_m: f64,
    lateral_std_m: f64,
    beam_radius_m: f64,
) -> f64 {
    let deepest = (0..=SWEEP_CHECKS)
        .map(|k| {
            let b = beam_direction(sweep.at(k as f64 / SWEEP_CHECKS as f64));
            shape.segment_contact(&b, length_m).0
        })
        .fold(f64::INFINITY, f64::min);
    (deepest - beam_radius_m).min(0.0) / lateral_std_m
}

/// A tap's two residuals (in standard deviations) under `shape`, for a beam `length_m` long.
pub fn residuals(shape: &Shape, tap: &TapGeometry, length_m: f64) -> [f64; 2] {
    let (gap, t) = shape.segment_contact_from(
        &Vector3::from(tap.origin_m),
        &Vector3::from(tap.direction),
        length_m,
    );
    [
        (gap - tap.beam_radius_m) / tap.lateral_std_m,
        (t - tap.arc_m) / tap.arc_std_m,
    ]
}

fn cauchy(r: f64) -> f64 {
    let c2 = CAUCHY_SCALE * CAUCHY_SCALE;
    c2 * (r * r / c2).ln_1p()
}

fn cauchy_weight(r: f64) -> f64 {
    1.0 / (1.0 + r * r / (CAUCHY_SCALE * CAUCHY_SCALE))
}

/// What a fit reads: the taps and the free beams (their lateral uncertainty `free_std_m`, the
/// beam's radius `beam_radius_m`).
#[derive(Debug, Clone, Copy)]
pub struct FitData<'a> {
    pub taps: &'a [TapGeometry],
    pub free: &'a [[f64; 3]],
    pub free_sweeps: &'a [Approach],
    pub free_std_m: f64,
    pub beam_radius_m: f64,
}

impl FitData<'_> {
    fn bounded(&self) -> Self {
        Self {
            taps: &self.taps[..self.taps.len().min(MAX_TAPS)],
            free: &self.free[..self.free.len().min(MAX_FREE)],
            free_sweeps: &self.free_sweeps[..self.free_sweeps.len().min(MAX_FREE_SWEEPS)],
            free_std_m: self.free_std_m,
            beam_radius_m: self.beam_radius_m,
        }
    }
    fn measured_rows(&self) -> usize {
        2 * self.taps.len() + self.free.len() + self.free_sweeps.len()
    }
}

/// A finished (or best so far) fit of one class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    pub shape: Shape,
    /// The robust sum of squares: the sum of Cauchy's loss over the residuals.
    pub cost: f64,
    /// The parameters' covariance (top-left `class.parameter_count()` block; the rest zero),
    /// scaled up by the residuals' spread when that exceeds one.
    pub covariance: Square,
    pub residual_count: usize,
    pub iterations: usize,
}

impl Fit {
    /// Schwarz's criterion: the cost plus the parameters' count times ln(residuals). The class
    /// with the least wins; a difference of 10 is very strong evidence (Kass and Raftery).
    pub fn bic(&self) -> f64 {
        let n = self.residual_count.max(1) as f64;
        self.cost + self.shape.class.parameter_count() as f64 * n.ln()
    }
    /// The standard deviation of parameter `i`.
    pub fn std(&self, i: usize) -> f64 {
        self.covariance[(i, i)].max(0.0).sqrt()
    }
    /// The standard deviation of the direction (rad): the tilts' combined (a directed class).
    pub fn direction_std_rad(&self) -> f64 {
        (self.covariance[(0, 0)] + self.covariance[(1, 1)])
            .max(0.0)
            .sqrt()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    /// Evaluate the residuals at the current parameters.
    Base,
    /// Evaluate the Jacobian's column `j`.
    Column(usize),
    /// Evaluate the step's parameters.
    Trial,
    Done,
}

/// A Levenberg-Marquardt fit advanced by [`Fitter::work`], one evaluation of every tap's
/// residuals per call: a bounded, allocation-free unit of work the tick loop can afford.
#[derive(Debug, Clone, PartialEq)]
pub struct Fitter {
    shape: Shape,
    trial: Shape,
    length_m: f64,
    stage: Stage,
    lambda: f64,
    iterations: usize,
    cost: f64,
    /// The rows of the taps (Cauchy-weighted) and of all measurements, at the last evaluation.
    tap_rows: usize,
    measured_rows: usize,
    r: [f64; MAX_RESIDUALS],
    weights: [f64; MAX_RESIDUALS],
    jacobian: [[f64; MAX_RESIDUALS]; MAX_PARAMETERS],
    steps: Column,
}

impl Fitter {
    pub fn new(start: Shape, length_m: f64) -> Self {
        Self {
            shape: start,
            trial: start,
            length_m,
            stage: Stage::Base,
            lambda: 1e-3,
            iterations: 0,
            cost: f64::INFINITY,
            tap_rows: 0,
            measured_rows: 0,
            r: [0.0; MAX_RESIDUALS],
            weights: [1.0; MAX_RESIDUALS],
            jacobian: [[0.0; MAX_RESIDUALS]; MAX_PARAMETERS],
            steps: Column::zeros(),
        }
    }

    pub fn is_done(&self) -> bool {
        self.stage == Stage::Done
    }

    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// Every row's residual into `out` (the taps' two each, then the priors'), and the cost:
    /// Cauchy's loss on the taps' rows, squares on the priors' (they are Gaussian).
    fn evaluate(&self, shape: &Shape, data: &FitData, out: &mut [f64; MAX_RESIDUALS]) -> f64 {
        let mut cost = 0.0;
        for (k, tap) in data.taps.iter().enumerate() {
            let [a, b] = residuals(shape, tap, self.length_m);
            out[2 * k] = a;
            out[2 * k + 1] = b;
            cost += cauchy(a) + cauchy(b);
        }
        let first = 2 * data.taps.len();
        for (k, d) in data.free.iter().enumerate() {
            let r = free_residual(shape, d, self.length_m, data.free_std_m, data.beam_radius_m);
            out[first + k] = r;
            cost += cauchy(r);
        }
        let first = first + data.free.len();
        for (k, a) in data.free_sweeps.iter().enumerate() {
            let r =
                free_sweep_residual(shape, a, self.length_m, data.free_std_m, data.beam_radius_m);
            out[first + k] = r;
            cost += cauchy(r);
        }
        let first = first + data.free_sweeps.len();
        let (prior, count) = prior_residuals(shape);
        for i in 0..count {
            out[first + i] = prior[i];
            cost += prior[i] * prior[i];
        }
        if cost.is_finite() {
            cost
        } else {
            f64::INFINITY
        }
    }

    /// The rows of `data`: two a tap, one a free beam, and the shape's priors.
    fn rows(&self, data: &FitData) -> usize {
        data.measured_rows() + prior_residuals(&self.shape).1
    }

    /// The difference step of each parameter: angles and lengths alike, a micro-unit.
    fn step_of(&self, j: usize) -> f64 {
        1e-6 * (1.0 + self.shape.parameters[j].abs())
    }

    /// One unit of work on `data` (the same every call until done).
    pub fn work(&mut self, data: &FitData) {
        let data = &data.bounded();
        let k = self.shape.class.parameter_count();
        let n = self.rows(data);
        match self.stage {
            Stage::Done => {}
            Stage::Base => {
                let mut r = [0.0; MAX_RESIDUALS];
                self.cost = self.evaluate(&self.shape, data, &mut r);
                self.r = r;
                self.tap_rows = 2 * data.taps.len();
                self.measured_rows = data.measured_rows();
                self.stage = if self.cost.is_finite() && !data.taps.is_empty() {
                    Stage::Column(0)
                } else {
                    Stage::Done
                };
            }
            Stage::Column(j) => {
                let h = self.step_of(j);
                let mut moved = self.shape;
                moved.parameters[j] += h;
                let mut r = [0.0; MAX_RESIDUALS];
                self.evaluate(&moved, data, &mut r);
                for i in 0..n {
                    self.jacobian[j][i] = (r[i] - self.r[i]) / h;
                }
                if j + 1 < k {
                    self.stage = Stage::Column(j + 1);
                } else {
                    for i in 0..n {
                        self.weights[i] = cauchy_weight(self.r[i]);
                    }
                    self.propose(k, n);
                }
            }
            Stage::Trial => {
                let mut r = [0.0; MAX_RESIDUALS];
                let cost = self.evaluate(&self.trial, data, &mut r);
                self.iterations += 1;
                if cost < self.cost {
                    let gain = self.cost - cost;
                    self.shape = self.trial;
                    self.r = r;
                    self.cost = cost;
                    self.lambda = (self.lambda / 3.0).max(1e-9);
                    let small = self.steps.iter().take(k).all(|s| s.abs() < 1e-9);
                    self.stage = if gain < 1e-9 * (1.0 + cost) || small {
                        Stage::Done
                    } else {
                        Stage::Column(0)
                    };
                } else {
                    self.lambda *= 4.0;
                    self.propose(k, n);
                }
                if self.iterations >= MAX_ITERATIONS || self.lambda > 1e12 {
                    self.stage = Stage::Done;
                }
            }
        }
    }

    fn normal_equations(&self, k: usize, n: usize) -> (Square, Column) {
        let mut a = Square::zeros();
        let mut g = Column::zeros();
        for i in 0..n {
            let w = self.weights[i];
            for p in 0..k {
                g[p] += w * self.jacobian[p][i] * self.r[i];
                for q in 0..k {
                    a[(p, q)] += w * self.jacobian[p][i] * self.jacobian[q][i];
                }
            }
        }
        // The unused block is the identity, so the padded system solves for zeros there.
        for p in k..MAX_PARAMETERS {
            a[(p, p)] = 1.0;
        }
        (a, g)
    }

    fn propose(&mut self, k: usize, n: usize) {
        let (mut a, g) = self.normal_equations(k, n);
        for p in 0..k {
            a[(p, p)] += self.lambda * a[(p, p)].max(1e-12);
        }
        match a.cholesky() {
            Some(ch) => {
                self.steps = -ch.solve(&g);
                self.trial = self.shape;
                for p in 0..k {
                    self.trial.parameters[p] += self.steps[p];
                }
                self.stage = Stage::Trial;
            }
            None => {
                self.lambda *= 4.0;
                self.stage = if self.lambda > 1e12 {
                    Stage::Done
                } else {
                    Stage::Column(0)
                };
            }
        }
    }

    /// The fit as it stands (its covariance from the last Jacobian).
    pub fn fit(&self) -> Fit {
        let k = self.shape.class.parameter_count();
        let n = self.measured_rows + prior_residuals(&self.shape).1;
        let (a, _) = self.normal_equations(k, n);
        let data = self.tap_rows;
        let dof = data.saturating_sub(k).max(1) as f64;
        let spread: f64 = (0..data)
            .map(|i| self.weights[i] * self.r[i] * self.r[i])
            .sum::<f64>()
            / dof;
        // A direction the taps do not determine keeps a variance of about 1/RIDGE (huge), not
        // the zero a pseudo-inverse would give it: an unobserved parameter is not a known one.
        const RIDGE: f64 = 1e-9;
        let mut covariance = (a + Square::identity() * RIDGE)
            .try_inverse()
            .unwrap_or_else(|| Square::from_diagonal_element(f64::INFINITY));
        covariance *= spread.max(1.0);
        for p in k..MAX_PARAMETERS {
            covariance[(p, p)] = 0.0;
        }
        Fit {
            shape: self.shape,
            cost: self.cost,
            covariance,
            residual_count: self.measured_rows,
            iterations: self.iterations,
        }
    }
}

/// Fit `start` to `data` at once (tests and offline analysis; the task steps a [`Fitter`]).
pub fn fit_now(start: Shape, data: &FitData, length_m: f64) -> Fit {
    let mut f = Fitter::new(start, length_m);
    let mut budget = (MAX_ITERATIONS + 2) * (MAX_PARAMETERS + 2);
    while !f.is_done() && budget > 0 {
        f.work(data);
        budget -= 1;
    }
    f.fit()
}

/// Which classes, from the taps' [`Fit::bic`]: the winner, and each class's weight
/// exp(-BIC / 2) normalised (the posterior under equal priors, to Schwarz's approximation).
pub fn class_weights(fits: &[Option<Fit>; 5]) -> [f64; 5] {
    let best = fits
        .iter()
        .flatten()
        .map(|f| f.bic())
        .fold(f64::INFINITY, f64::min);
    let mut w = [0.0; 5];
    if !best.is_finite() {
        return w;
    }
    for (i, f) in fits.iter().enumerate() {
        if let Some(f) = f {
            w[i] = (-(f.bic() - best) / 2.0).exp();
        }
    }
    let total: f64 = w.iter().sum();
    w.map(|x| x / total)
}

/// The class with the largest weight.
pub fn best_class(weights: &[f64; 5]) -> ShapeClass {
    let (i, _) =
        weights.iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |b, (i, &w)| if w > b.1 { (i, w) } else { b },
        );
    ShapeClass::ALL[i]
}

/// A fit in the terms a user reads: where the object is, how it is turned, its dimensions, and
/// their standard deviations (NaN where a class has no such dimension).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Description {
    pub class: ShapeClass,
    /// The point nearest the base of the plane, the axis, or the sphere's centre (m).
    pub point_m: [f64; 3],
    /// The plane's outward normal or the axis (unit; the axis points up).
    pub direction: [f64; 3],
    pub direction_std_rad: f64,
    /// The radius of a sphere or cylinder (m).
    pub radius_m: f64,
    pub radius_std_m: f64,
    /// A box's half widths across its axis, and the first's direction (m).
    pub half_widths_m: [f64; 2],
    pub half_widths_std_m: [f64; 2],
    pub width_axis: [f64; 3],
    /// A slot's centre on the axis (m), its width and depth (m).
    pub slot_center_m: [f64; 3],
    pub slot_center_std_m: f64,
    pub slot_width_m: f64,
    pub slot_width_std_m: f64,
    pub slot_depth_m: f64,
}

impl Fit {
    pub fn describe(&self) -> Description {
        let s = self.shape.recentred();
        let p = s.parameters;
        let nan = f64::NAN;
        let mut d = Description {
            class: s.class,
            point_m: [nan; 3],
            direction: [nan; 3],
            direction_std_rad: nan,
            radius_m: nan,
            radius_std_m: nan,
            half_widths_m: [nan; 2],
            half_widths_std_m: [nan; 2],
            width_axis: [nan; 3],
            slot_center_m: [nan; 3],
            slot_center_std_m: nan,
            slot_width_m: nan,
            slot_width_std_m: nan,
            slot_depth_m: nan,
        };
        // The recentred fit's covariance is about the same solution with its tilts near zero:
        // its tilt block is that of two small angles about the direction.
        if s.class.is_directed() {
            let a = s.direction();
            let a = if s.class != ShapeClass::Plane && a.z < 0.0 {
                -a
            } else {
                a
            };
            d.direction = a.into();
            d.direction_std_rad = self.direction_std_rad();
        }
        match s.class {
            ShapeClass::Plane => {
                d.point_m = (p[2] * s.direction()).into();
            }
            ShapeClass::Sphere => {
                d.point_m = [p[0], p[1], p[2]];
                d.radius_m = p[3].abs();
                d.radius_std_m = self.std(3);
            }
            _ => {
                let a = s.direction();
                let c = s.origin + p[2] * s.frame.column(0) + p[3] * s.frame.column(1);
                let foot = c - c.dot(&a) * a;
                d.point_m = foot.into();
                if s.class == ShapeClass::Box {
                    d.half_widths_m = [p[5].abs(), p[6].abs()];
                    d.half_widths_std_m = [self.std(5), self.std(6)];
                    let x0 = s.frame.column(0).into_owned();
                    let e1 = (x0 - x0.dot(&a) * a).normalize();
                    let e2 = a.cross(&e1);
                    d.width_axis = (p[4].cos() * e1 + p[4].sin() * e2).into();
                } else {
                    d.radius_m = p[4].abs();
                    d.radius_std_m = self.std(4);
                }
                if s.class == ShapeClass::SlottedCylinder {
                    d.slot_center_m = (c + p[5] * a).into();
                    d.slot_center_std_m = self.std(5);
                    d.slot_width_m = 2.0 * p[6].abs();
                    d.slot_width_std_m = 2.0 * self.std(6);
                    d.slot_depth_m = p[7].abs();
                }
            }
        }
        d
    }
}
