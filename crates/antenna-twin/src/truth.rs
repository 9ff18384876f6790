//! Closing a tick: the sensor wrench from the balance of momentum, the sensor frame, and the
//! ground truth.

use super::*;

impl<B: BeamModel> Twin<B> {
    /// Position in the world frame of the point at arc length `s` (m, clamped to [0, l]).
    pub fn point_position(&self, s: f64) -> [f64; 3] {
        let l = self.beam.length();
        // A non-finite arc length is refused at the boundaries (Plant::run, the bindings).
        let s = if s.is_finite() { s.clamp(0.0, l) } else { l };
        let (qy, qz) = (&self.planes[0].q, &self.planes[1].q);
        // Foreshortening integrated up to s (two-point Gauss per segment).
        let mut shortening = 0.0;
        let bounds = self.beam.segment_bounds();
        let gauss = [0.5 - 0.5 / 3f64.sqrt(), 0.5 + 0.5 / 3f64.sqrt()];
        for w in bounds.windows(2) {
            let (a, b) = (w[0], w[1].min(s));
            if b <= a {
                break;
            }
            for gp in gauss {
                let it = self.beam.interpolate(a + gp * (b - a));
                let (vy, vz) = (it.slope_of(qy), it.slope_of(qz));
                shortening += 0.25 * (b - a) * (vy * vy + vz * vz);
            }
        }
        let it = self.beam.interpolate(s);
        let local = Vector3::new(s - shortening, it.deflection(qy), it.deflection(qz));
        let p = frames::rotated_to_world(self.theta[0], self.theta[1]) * local;
        [p.x, p.y, p.z]
    }

    /// [`Twin::point_position`] of each of `arc_lengths_m` into `out` (as many), bit for bit, in
    /// one pass along the beam when the arc lengths ascend (the foreshortening is integrated
    /// once, not once a point); otherwise point by point.
    pub fn point_positions(&self, arc_lengths_m: &[f64], out: &mut [[f64; 3]]) {
        let l = self.beam.length();
        let clamp = |s: f64| if s.is_finite() { s.clamp(0.0, l) } else { l };
        let ascending = arc_lengths_m.windows(2).all(|w| clamp(w[0]) <= clamp(w[1]));
        if !ascending {
            for (p, &s) in out.iter_mut().zip(arc_lengths_m) {
                *p = self.point_position(s);
            }
            return;
        }
        let (qy, qz) = (&self.planes[0].q, &self.planes[1].q);
        let rotation = frames::rotated_to_world(self.theta[0], self.theta[1]);
        let bounds = self.beam.segment_bounds();
        let gauss = [0.5 - 0.5 / 3f64.sqrt(), 0.5 + 0.5 / 3f64.sqrt()];
        // The shortening over [a, b], added to `total` in point_position's order.
        let add = |total: &mut f64, a: f64, b: f64| {
            for gp in gauss {
                let it = self.beam.interpolate(a + gp * (b - a));
                let (vy, vz) = (it.slope_of(qy), it.slope_of(qz));
                *total += 0.25 * (b - a) * (vy * vy + vz * vz);
            }
        };
        // Whole segments before the current point, and the segment the point is in.
        let (mut whole, mut segment) = (0.0, 0usize);
        for (p, &s) in out.iter_mut().zip(arc_lengths_m) {
            let s = clamp(s);
            while segment + 2 < bounds.len() && bounds[segment + 1] < s {
                add(&mut whole, bounds[segment], bounds[segment + 1]);
                segment += 1;
            }
            let mut shortening = whole;
            if segment + 1 < bounds.len() && s > bounds[segment] {
                add(&mut shortening, bounds[segment], bounds[segment + 1].min(s));
            }
            let it = self.beam.interpolate(s);
            let local = Vector3::new(s - shortening, it.deflection(qy), it.deflection(qz));
            let w = rotation * local;
            *p = [w.x, w.y, w.z];
        }
    }

    /// The ground truth of the last tick. The tip's world position and spherical angles cost
    /// three transcendental calls a tick that a sweep recording only the sensors does not
    /// need, so they are computed here, from the state, rather than in every tick.
    pub fn truth(&self) -> GroundTruth {
        let mut truth = self.truth;
        let l = self.beam.length();
        let (qy, qz) = (&self.planes[0].q, &self.planes[1].q);
        let local = Vector3::new(
            l - self.beam.foreshortening(qy, qz),
            self.tip.deflection(qy),
            self.tip.deflection(qz),
        );
        let tip = frames::rotated_to_world(self.theta[0], self.theta[1]) * local;
        truth.tip_position_m = [tip.x, tip.y, tip.z];
        let (phi1, phi2) = frames::spherical_angles(&tip);
        truth.tip_angles_rad = [phi1, phi2];
        truth
    }

    /// The truth of the last tick's contact (cheap: no world-frame tip).
    pub fn contact_truth(&self) -> &ContactTruth {
        &self.truth.contact
    }

    /// The ground truth of the last tick without the world-frame tip (NaN there): what a
    /// recording that keeps no world-frame tip signal reads.
    pub(super) fn tick_truth(&self) -> &GroundTruth {
        &self.truth
    }

    /// Close a tick: the sensor wrench from the balance of momentum, the sensor frame and the
    /// ground truth. Inlined into the step (with the sensor model), and the truth written in
    /// place: for the modal plant this is half of a tick, and the calls and the copies of the
    /// truth were a fifth of that.
    #[inline(always)]
    pub(super) fn finish_tick(&mut self, applied: [f64; 2], saturated: [bool; 2], substeps: usize) {
        let tick_s = self.config.simulation.tick_s;
        let (s2, c2) = self.attitude_sin_cos();
        let [w1, w2] = self.theta_d;
        let alpha = [
            c2 * self.theta_dd[0] - 2.0 * w1 * w2 * s2,
            self.theta_dd[1] + w1 * w1 * s2 * c2,
        ];
        let beam = &self.beam;
        let l = beam.length();
        let mass = self.config.beam.total_mass_kg();
        let tip_mass = self.config.beam.tip_mass_kg;
        let grav = self.config.simulation.gravity_m_s2;
        let r_beam = self.config.beam.radius_m;
        // Applied loads in the rotated frame: gravity (the rod's and the tip mass's), then the
        // contact points.
        let mut f_ext = Vector3::new(-mass * grav * s2, 0.0, -mass * grav * c2);
        let rod_mass = self.config.beam.mass_kg();
        let mut moment = [
            0.0,
            -rod_mass * grav * c2 * l / 2.0 - tip_mass * grav * c2 * l,
        ];
        let mut torsion = 0.0;
        let contact = if self.active_points > 0 {
            let mut contact = NO_CONTACT;
            let mut best = 0.0;
            let mut best_position = Vector3::zeros();
            for pt in &self.scratch.points[..self.active_points] {
                let f = pt.force * pt.normal + pt.friction_force * pt.tangent;
                f_ext += f;
                moment[0] += pt.arc * f.y;
                moment[1] += pt.arc * f.z;
                // Friction along the rod: its whole moment, p x f. The lever of its part along
                // X' is the deflection, and against the slope times the force across X' that
                // is of the same order (for a straight beam turned as a line they cancel).
                let axial = pt.axial_force * pt.axial_direction;
                f_ext += axial;
                let p = pt.position;
                moment[0] += p.x * axial.y - p.y * axial.x;
                moment[1] += p.x * axial.z - p.z * axial.x;
                // The sensor's torque about X' is the beam's twist at the base. A round rod
                // loaded through its centre line carries none (an isotropic rod keeps its
                // twisting moment constant along it, zero at the free tip), and in the linear
                // planes the moments about X' of contact, gravity and inertia on the deflected
                // beam cancel among themselves (q_y' K q_z = q_z' K q_y). Only friction, which
                // acts on the surface one radius off the centre line, twists the beam.
                let surface = -r_beam * pt.normal;
                torsion += surface.cross(&(pt.friction_force * pt.tangent)).x;
                if pt.force > best {
                    best = pt.force;
                    best_position = pt.position;
                    contact.object = pt.object as i64;
                    contact.arc_length_m = pt.arc;
                }
            }
            let r = frames::rotated_to_world_trig(self.theta[0].sin_cos(), (s2, c2));
            let pw = r * best_position;
            contact.point_m = [pw.x, pw.y, pw.z];
            let fw = r * (f_ext - Vector3::new(-mass * grav * s2, 0.0, -mass * grav * c2));
            contact.active = true;
            contact.points = self.active_points;
            contact.points_dropped = self.scratch.points_dropped;
            contact.force_n = [fw.x, fw.y, fw.z];
            contact.onset_tick = self.contact_onset.map(|o| o.tick);
            contact.onset_time_s = self.contact_onset.map(|o| o.time_s);
            Some(contact)
        } else {
            // A contact that began and ended within this tick (a bounce shorter than a tick,
            // on an edge, say) leaves no point at the tick's end, but the sensor felt it: the
            // truth keeps its onset and where it was, inactive.
            let brief = self.contact_onset.filter(|o| o.tick == self.tick).map(|o| {
                let r = frames::rotated_to_world_trig(self.theta[0].sin_cos(), (s2, c2));
                let pw = r * o.position;
                ContactTruth {
                    object: o.object as i64,
                    arc_length_m: o.arc,
                    point_m: [pw.x, pw.y, pw.z],
                    onset_tick: Some(o.tick),
                    onset_time_s: Some(o.time_s),
                    ..NO_CONTACT
                }
            });
            self.contact_onset = None;
            brief
        };
        let (mr, mt) = (beam.rigid_coupling(), beam.translation_coupling());
        let (jb, s1) = (beam.rigid_inertia(), beam.first_moment());
        let (ay, az) = (&self.planes[0].qdd, &self.planes[1].qdd);
        // Base on beam: torque about Z' (Gamma_1) and about -Y' (Gamma_2), and force.
        let gamma1 = dot(mr, ay) + jb * alpha[0] - moment[0];
        let gamma2 = dot(mr, az) + jb * alpha[1] - moment[1];
        let force_y = dot(mt, ay) + s1 * alpha[0] - f_ext.y;
        let force_z = dot(mt, az) + s1 * alpha[1] - f_ext.z;
        let force_x = -s1 * (w1 * w1 * c2 * c2 + w2 * w2) - f_ext.x;
        // The sensor reads the beam's wrench on it: the opposite of base-on-beam.
        let wrench = Wrench {
            force_n: [-force_x, -force_y, -force_z],
            torque_nm: [torsion, gamma2, -gamma1],
        };
        let truth = &mut self.truth;
        truth.tick = self.tick;
        truth.time_s = self.tick as f64 * tick_s;
        truth.theta_rad = self.theta;
        truth.theta_rate_rad_s = self.theta_d;
        truth.theta_accel_rad_s2 = self.theta_dd;
        truth.coupling_torque_nm = [gamma1, gamma2];
        truth.wrench = wrench;
        // World-frame fields are filled on demand by `truth()`.
        truth.tip_position_m = [f64::NAN; 3];
        truth.tip_angles_rad = [f64::NAN; 2];
        truth.tip_deflection_m = [
            self.tip.deflection(&self.planes[0].q),
            self.tip.deflection(&self.planes[1].q),
        ];
        truth.voltage_v = applied;
        truth.voltage_saturated = saturated;
        truth.motor_stuck = self.stuck;
        truth.substeps = substeps;
        match contact {
            Some(contact) => truth.contact = contact,
            // Written only when it changes: most ticks have no contact.
            None if truth.contact.active || truth.contact.object != NO_CONTACT.object => {
                truth.contact = NO_CONTACT;
            }
            None => {}
        }
        let (measured, wrench_saturated) = self.sensors.measure(&wrench);
        let limits = |i: usize| {
            (
                self.theta[i] <= self.motors[i].limits[0],
                self.theta[i] >= self.motors[i].limits[1],
            )
        };
        let (az_min, az_max) = limits(0);
        let (at_min, at_max) = limits(1);
        self.frame = SensorFrame {
            tick: self.tick,
            time_s: self.tick as f64 * tick_s,
            encoder_rad: self.sensors.encoders(self.theta),
            wrench: measured,
            limit_switches: LimitSwitches {
                azimuth_min: az_min,
                azimuth_max: az_max,
                attitude_min: at_min,
                attitude_max: at_max,
            },
            wrench_saturated,
        };
    }
}

/// The contact truth of a tick without contact.
const NO_CONTACT: ContactTruth = ContactTruth {
    active: false,
    object: -1,
    points: 0,
    points_dropped: 0,
    arc_length_m: 0.0,
    point_m: [0.0; 3],
    force_n: [0.0; 3],
    onset_tick: None,
    onset_time_s: None,
};
