//! Contact: finding the points of the beam that touch an object, and the small linear
//! algebra of the contact update.

use super::*;

/// Two points (object, arc length) are the same contact from one step to the next when they
/// touch the same object within a centimetre along the beam.
fn same_contact(a: (usize, f64), b: (usize, f64)) -> bool {
    a.0 == b.0 && (a.1 - b.1).abs() < 0.01
}

/// The contact points' stretch along the rod at the end of the last substep: (object, arc
/// length, stretch), and their count.
pub(super) type StretchAlongRod = ([(usize, f64, f64); MAX_CONTACT_POINTS], usize);

impl<B: BeamModel> Twin<B> {
    /// The stretch along the rod of the points in contact now (see [`Self::friction_along_rod`]).
    pub(super) fn stretch_along_rod(&self) -> StretchAlongRod {
        let mut set = [(0, 0.0, 0.0); MAX_CONTACT_POINTS];
        for (dst, p) in set
            .iter_mut()
            .zip(&self.scratch.points[..self.active_points])
        {
            *dst = (p.object, p.arc, p.axial_stretch);
        }
        (set, self.active_points)
    }

    /// Coulomb friction along the rod, with stick and slip: the beam's material point at the
    /// contact moves along the rod as the beam bends (its foreshortening) and turns, and the
    /// object's friction resists that. Each contact is an elastic spring-slider along the rod
    /// (Cundall and Strack's, as in discrete-element contact): its stretch grows with the
    /// slip, its force is the tangential stiffness (Mindlin's ratio of the normal one) times
    /// the stretch, and where that force would leave the Coulomb cone, whose part along the
    /// rod is what the cross-section's friction leaves of mu N, the point slides and the stretch
    /// is cut back to the cone. A point that stops slipping keeps its force (it sticks), which a
    /// friction law of the slip speed alone would let fall to zero.
    ///
    /// Explicit, from the committed substep. The force acts along the beam's line at the point,
    /// and the sensor reads it whole, with its moment about the base (`finish_tick`). Its work
    /// on the bending is left out, as gravity's pull along the rod is: a force f along the line
    /// at s loads the planes by f (v'(s) N(s) - int_0^s v' N'), an axial load on [0, s] whose
    /// scale is f over the buckling load pi^2 EI / (4 s^2), 0.3 N at 0.74 m, against a
    /// friction of about 0.01 N (mu 0.3 on a press of 0.03 N): 3 % of the segment's bending
    /// stiffness, at the second order of the slopes. A point is the same contact as one of the
    /// last substep by [`same_contact`] (as in `contact_set_matches`); a new contact starts
    /// unstretched.
    pub(super) fn friction_along_rod(&mut self, h: f64, before: &StretchAlongRod) {
        let c = &self.config.contact;
        let (mu, k_t) = (
            c.friction_coefficient,
            c.tangential_stiffness_ratio * c.stiffness_n_per_m,
        );
        let (set, n) = before;
        for pi in 0..self.active_points {
            let pt = self.scratch.points[pi];
            let previous = set[..*n]
                .iter()
                .find(|&&(o, s, _)| same_contact((o, s), (pt.object, pt.arc)))
                .map_or(0.0, |&(_, _, stretch)| stretch);
            let (slip, direction) = self.axial_slip(pt.arc);
            let mut stretch = previous + slip * h;
            let cone = ((mu * pt.force).powi(2) - pt.friction_force.powi(2))
                .max(0.0)
                .sqrt();
            let mut force = -k_t * stretch;
            if force.abs() > cone {
                force = cone.copysign(force);
                stretch = -force / k_t;
            }
            let pt = &mut self.scratch.points[pi];
            pt.axial_force = force;
            pt.axial_stretch = stretch;
            pt.axial_direction = direction;
        }
    }

    /// The velocity along the rod (to second order in the slopes and rates) of the beam's
    /// material point at arc length s, in the committed state, relative to a fixed object:
    /// the foreshortening's rate up to s, the turn of the deflected point about the base, and
    /// the lateral velocity's part along the sloped rod; zero for any rigid turn of a straight
    /// beam, however it is deflected as a line. With the rod's direction there (unit).
    pub(super) fn axial_slip(&mut self, s: f64) -> (f64, Vector3<f64>) {
        let (_, c2) = self.attitude_sin_cos();
        let [w1, w2] = self.theta_d;
        let (qy, qz) = (&self.planes[0].q, &self.planes[1].q);
        let (ry, rz) = (&self.planes[0].qd, &self.planes[1].qd);
        // d/dt int_0^s (v'^2 + w'^2) / 2 = int_0^s (v' v'_t + w' w'_t), by trapezoids over the
        // segment bounds as `update_bounds` integrates the shortening itself.
        let mut rate = 0.0;
        let (mut prev_f, mut prev_s) = (0.0, 0.0);
        for (i, &b) in self.beam.segment_bounds().iter().enumerate() {
            let (b, f) = if b < s {
                let (_, sy) = self.beam.at_bound(i, qy);
                let (_, sz) = self.beam.at_bound(i, qz);
                let (_, dy) = self.beam.at_bound(i, ry);
                let (_, dz) = self.beam.at_bound(i, rz);
                (b, sy * dy + sz * dz)
            } else {
                let it = self.beam.interpolate(s);
                (
                    s,
                    it.slope_of(qy) * it.slope_of(ry) + it.slope_of(qz) * it.slope_of(rz),
                )
            };
            rate += 0.5 * (f + prev_f) * (b - prev_s);
            (prev_f, prev_s) = (f, b);
            if b >= s {
                break;
            }
        }
        let it = self.beam.interpolate(s);
        let (v, w) = (it.deflection(qy), it.deflection(qz));
        let (slope_v, slope_w) = (it.slope_of(qy), it.slope_of(qz));
        // The point's velocity across the rod, to first order: its bending plus the turn.
        let (across_v, across_w) = (it.deflection(ry) + w1 * c2 * s, it.deflection(rz) + w2 * s);
        let slip = -rate - w2 * w - w1 * c2 * v + slope_v * across_v + slope_w * across_w;
        (slip, Vector3::new(1.0, slope_v, slope_w).normalize())
    }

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
                    same_contact((o, s), (p.object, p.arc))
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
