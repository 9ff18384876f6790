//! Contact: finding the points of the beam that touch an object, and the small linear
//! algebra of the contact update.

use super::*;

impl<B: BeamModel> Twin<B> {
    /// The points in contact: (object, arc length, normal force).
    pub(super) fn contact_set(&self) -> ([(usize, f64, f64); MAX_CONTACT_POINTS], usize) {
        let mut set = [(0, 0.0, 0.0); MAX_CONTACT_POINTS];
        for (dst, p) in set
            .iter_mut()
            .zip(&self.scratch.points[..self.active_points])
        {
            *dst = (p.object, p.arc, p.force);
        }
        (set, self.active_points)
    }

    /// Whether the contact lasted quasi-statically over the tick: the same points (same
    /// objects, each within a centimetre along the beam) with normal forces within 10 %.
    /// A bounce, an arrival or a departure fails this and is redone in substeps.
    pub(super) fn contact_set_matches(
        &self,
        before: &([(usize, f64, f64); MAX_CONTACT_POINTS], usize),
    ) -> bool {
        let (set, n) = before;
        *n == self.active_points
            && self.scratch.points[..self.active_points].iter().all(|p| {
                set[..*n].iter().any(|&(o, s, f)| {
                    o == p.object
                        && (s - p.arc).abs() < 0.01
                        && (f - p.force).abs() <= 0.1 * f.max(p.force) + 1e-5
                })
            })
    }

    /// Conservative test: could any point of the beam reach an object within this tick?
    pub(super) fn near_contact(&mut self) -> bool {
        let tick_s = self.config.simulation.tick_s;
        let l = self.beam.length();
        let tip = self.beam.interpolate(l);
        let tip_speed = tip
            .deflection(&self.planes[0].qd)
            .hypot(tip.deflection(&self.planes[1].qd));
        let reach =
            3.0 * (l * (self.theta_d[0].abs() + self.theta_d[1].abs()) + tip_speed) * tick_s + 5e-3;
        self.update_bounds(None);
        let r_beam = self.config.beam.radius_m;
        let bounds = &self.scratch.bounds_pos;
        let segs = bounds.len() - 1;
        let mut g0 = 0;
        while g0 < segs {
            let g1 = (g0 + GROUP).min(segs);
            let centre = bounds[(g0 + g1) / 2];
            let radius = (g0..=g1)
                .map(|i| (bounds[i] - centre).norm())
                .fold(0.0, f64::max)
                + 1e-3;
            for o in &self.objects {
                if o.distance(&centre).distance - r_beam - radius < reach {
                    return true;
                }
            }
            g0 = g1;
        }
        false
    }

    /// Positions (world) and slopes of the beam at the segment bounds, for the current state or
    /// for predicted coordinates and motor angles.
    pub(super) fn update_bounds(&mut self, predicted: Option<[f64; 2]>) {
        let (theta, qy, qz) = match predicted {
            Some(theta) => (theta, &self.scratch.pred_u[0], &self.scratch.pred_u[1]),
            None => (self.theta, &self.planes[0].q, &self.planes[1].q),
        };
        let r = frames::rotated_to_world(theta[0], theta[1]);
        let bounds = self.beam.segment_bounds();
        let mut shortening = 0.0;
        let mut prev_slope = [0.0; 2];
        let mut prev_s = 0.0;
        for (i, &s) in bounds.iter().enumerate() {
            let (vy, sy) = self.beam.at_bound(i, qy);
            let (vz, sz) = self.beam.at_bound(i, qz);
            let slope = [sy, sz];
            // Foreshortening of the inextensible beam: int 0.5 (v'^2 + w'^2) ds (trapezoid).
            let sq = |a: [f64; 2]| a[0] * a[0] + a[1] * a[1];
            shortening += 0.25 * (sq(slope) + sq(prev_slope)) * (s - prev_s);
            let local = Vector3::new(s - shortening, vy, vz);
            self.scratch.bounds_pos[i] = r * local;
            self.scratch.bounds_tangent[i] = r * Vector3::new(1.0, sy, sz);
            self.scratch.bounds_shortening[i] = shortening;
            prev_slope = slope;
            prev_s = s;
        }
    }

    /// Position in the rotated frame of arc length s, given the coordinates, and the shortening
    /// interpolated between the segment bounds computed by `update_bounds`.
    pub(super) fn local_position(
        &self,
        s: f64,
        seg: usize,
        qy: &[f64],
        qz: &[f64],
    ) -> (Vector3<f64>, Interpolation) {
        let bounds = self.beam.segment_bounds();
        let (s0, s1) = (bounds[seg], bounds[seg + 1]);
        let t = ((s - s0) / (s1 - s0)).clamp(0.0, 1.0);
        let short = self.scratch.bounds_shortening[seg] * (1.0 - t)
            + self.scratch.bounds_shortening[seg + 1] * t;
        let it = self.beam.interpolate(s);
        (
            Vector3::new(s - short, it.deflection(qy), it.deflection(qz)),
            it,
        )
    }

    /// Contact candidates at the predicted configuration: the local minima of the gap along the
    /// beam that are below the candidate margin. Returns the number found.
    pub(super) fn find_contacts(&mut self, theta: [f64; 2]) -> usize {
        self.update_bounds(Some(theta));
        let r = frames::rotated_to_world(theta[0], theta[1]);
        let r_beam = self.config.beam.radius_m;
        let segs = self.beam.segment_bounds().len() - 1;
        let mut count = 0;
        self.scratch.points_dropped = 0;
        for (oi, object) in self.objects.iter().enumerate() {
            let mut g0 = 0;
            while g0 < segs {
                let g1 = (g0 + GROUP).min(segs);
                let bounds = &self.scratch.bounds_pos;
                let centre = bounds[(g0 + g1) / 2];
                let radius = (g0..=g1)
                    .map(|i| (bounds[i] - centre).norm())
                    .fold(0.0, f64::max)
                    + 1e-3;
                if object.distance(&centre).distance - r_beam - radius > CANDIDATE_MARGIN_M {
                    g0 = g1;
                    continue;
                }
                // Narrow phase: the gap and its derivative along s at each bound, then the
                // interior minima by false position on the derivative.
                let eval =
                    |twin: &Self, s: f64, seg: usize| -> (f64, f64, Vector3<f64>, Vector3<f64>) {
                        let (local, it) = twin.local_position(
                            s,
                            seg,
                            &twin.scratch.pred_u[0],
                            &twin.scratch.pred_u[1],
                        );
                        let world = r * local;
                        let sd = object.distance(&world);
                        let tangent_local = Vector3::new(
                            1.0,
                            it.slope_of(&twin.scratch.pred_u[0]),
                            it.slope_of(&twin.scratch.pred_u[1]),
                        );
                        let dg = sd.normal.dot(&(r * tangent_local));
                        (sd.distance - r_beam, dg, r.transpose() * sd.normal, local)
                    };
                // At the bounds the positions and tangents are known already: one distance each.
                let at_bound = |twin: &Self, i: usize| -> (f64, f64, f64) {
                    let sd = object.distance(&twin.scratch.bounds_pos[i]);
                    let dg = sd.normal.dot(&twin.scratch.bounds_tangent[i]);
                    (twin.beam.segment_bounds()[i], sd.distance - r_beam, dg)
                };
                let mut prev: Option<(f64, f64, f64)> = None; // (s, gap, dgap)
                for seg in g0..g1 {
                    let a = match prev {
                        Some(p) => p,
                        None => at_bound(self, seg),
                    };
                    let b = at_bound(self, seg + 1);
                    let (s0, s1) = (a.0, b.0);
                    let (gb, dgb) = (b.1, b.2);
                    prev = Some(b);
                    // The gap is 1-Lipschitz in s: no point of the segment is closer than this.
                    let lower_bound = 0.5 * (a.1 + b.1 - (s1 - s0));
                    if lower_bound > CANDIDATE_MARGIN_M {
                        continue;
                    }
                    // Interior minimum: the derivative goes from negative to non-negative (a kink
                    // of a non-convex object shows up the same way).
                    if a.2 < 0.0 && b.2 >= 0.0 {
                        let (mut lo, mut hi) = ((a.0, a.2), (b.0, b.2));
                        let mut best = if a.1 < b.1 { a.0 } else { b.0 };
                        let mut side = 0i32;
                        for _ in 0..20 {
                            let s = (lo.0 * hi.1 - hi.0 * lo.1) / (hi.1 - lo.1);
                            let step = (s - best).abs();
                            best = s;
                            let (_, dg, _, _) = eval(self, s, seg);
                            // A tenth of a micrometre along the beam is far below any gap change.
                            if dg == 0.0 || step < 1e-7 {
                                break;
                            }
                            if dg < 0.0 {
                                lo = (s, dg);
                                if side == -1 {
                                    hi.1 *= 0.5;
                                }
                                side = -1;
                            } else {
                                hi = (s, dg);
                                if side == 1 {
                                    lo.1 *= 0.5;
                                }
                                side = 1;
                            }
                        }
                        let (gap, _, normal, position) = eval(self, best, seg);
                        if gap < CANDIDATE_MARGIN_M {
                            self.scratch
                                .add_candidate(&mut count, oi, best, gap, normal, position);
                        }
                    }
                    // Minimum at the tip: the gap still decreases there.
                    if seg + 1 == segs && dgb < 0.0 && gb < CANDIDATE_MARGIN_M {
                        let (gap, _, normal, position) = eval(self, s1, seg);
                        self.scratch
                            .add_candidate(&mut count, oi, s1, gap, normal, position);
                    }
                }
                g0 = g1;
            }
        }
        count
    }

    /// The plane-p part of a unit column at arc length `arc` dotted with x (sparse):
    /// cp x x_theta (when the motor is free) + N . x_q.
    pub(super) fn plane_dot(
        &self,
        it: &Interpolation,
        arc: f64,
        p: usize,
        x: &[f64],
        free: bool,
        cp: f64,
    ) -> f64 {
        let o = self.block(p);
        let mut s = if free { cp * arc * x[o] } else { 0.0 };
        for i in 0..it.count {
            s += it.value[i] * x[o + 1 + it.dofs[i]];
        }
        s
    }

    /// b^T v at the predicted velocities (with imposed motor rates where prescribed).
    pub(super) fn column_velocity(&self, c: &Column, rate: [f64; 2], cp: [f64; 2]) -> f64 {
        let it = c.interp.expect("column has an interpolation");
        let mut s = cp[0] * c.arc * c.dy * rate[0] + cp[1] * c.arc * c.dz * rate[1];
        for i in 0..it.count {
            s += it.value[i]
                * (c.dy * self.scratch.pred_v[0][it.dofs[i]]
                    + c.dz * self.scratch.pred_v[1][it.dofs[i]]);
        }
        s
    }
}

impl<B: BeamModel> Scratch<B> {
    /// Keep a contact candidate, or count it as dropped when the list is full.
    fn add_candidate(
        &mut self,
        count: &mut usize,
        object: usize,
        arc: f64,
        gap: f64,
        normal: Vector3<f64>,
        position: Vector3<f64>,
    ) {
        if *count == MAX_CONTACT_POINTS {
            self.points_dropped += 1;
            return;
        }
        self.points[*count] = ContactPoint {
            object,
            arc,
            gap,
            normal,
            position,
            ..Default::default()
        };
        *count += 1;
    }
}

/// Solve a small dense system in place by Gaussian elimination with partial pivoting.
pub(super) fn solve_dense(
    a: &mut [[f64; MAX_COLUMNS]; MAX_COLUMNS],
    b: &mut [f64; MAX_COLUMNS],
    m: usize,
) {
    for k in 0..m {
        let p = (k..m)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .unwrap_or(k);
        a.swap(k, p);
        b.swap(k, p);
        let pivot = a[k][k];
        if pivot.abs() < 1e-300 {
            continue;
        }
        for i in k + 1..m {
            let f = a[i][k] / pivot;
            if f != 0.0 {
                for j in k..m {
                    a[i][j] -= f * a[k][j];
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..m).rev() {
        let mut s = b[k];
        for j in k + 1..m {
            s -= a[k][j] * b[j];
        }
        b[k] = if a[k][k].abs() < 1e-300 {
            0.0
        } else {
            s / a[k][k]
        };
    }
}
