//! Advancing the twin: the Newmark step of beam and motors together, substeps, the motors'
//! friction, and the stop when the state leaves the model's range.

use super::*;

impl<B: BeamModel> Twin<B> {
    pub(super) fn advance(&mut self, drive: Drive) -> Result<(), TwinError> {
        self.advance_with(drive, true)
    }

    /// One tick; `closed_form` lets the modal beam take its contact-free ticks in closed form
    /// (`modal_step.rs`), and is false only where tests compare that with this general step.
    pub(super) fn advance_with(
        &mut self,
        drive: Drive,
        closed_form: bool,
    ) -> Result<(), TwinError> {
        if let Some((tick, cause)) = self.fault {
            return Err(TwinError::Diverged { tick, cause });
        }
        let mut applied = [0.0; 2];
        let mut saturated = [false; 2];
        if let Drive::Voltage(v) = drive {
            for i in 0..2 {
                let s = self.motors[i].saturation_v;
                applied[i] = v[i].clamp(-s, s);
                saturated[i] = v[i].abs() > s;
            }
        }
        let near = !self.objects.is_empty() && (self.active_points > 0 || self.near_contact());
        let substeps = self.config.simulation.contact_substeps;
        let count = if !near {
            if !(closed_form && self.modal_free_tick(drive, &applied)) {
                self.run_substeps::<false>(drive, StepSlot::Tick, 1, &applied);
            }
            1
        } else if self.active_points > 0
            && substeps > 1
            && self.config.simulation.adaptive_contact_steps
        {
            // A contact that lasts: try the whole tick as one implicit step and keep it when
            // the same points are in contact at its end; when a point arrives or leaves, redo
            // the tick in substeps so that the event is resolved in time.
            let mut backup = std::mem::take(&mut self.backup);
            backup.save(self);
            self.backup = backup;
            let before = self.contact_set();
            self.run_substeps::<true>(drive, StepSlot::Tick, 1, &applied);
            if self.contact_set_matches(&before) {
                1
            } else {
                self.restore_backup();
                self.run_substeps::<true>(drive, StepSlot::Substep, substeps, &applied);
                substeps
            }
        } else {
            self.run_substeps::<true>(drive, StepSlot::Substep, substeps, &applied);
            substeps
        };
        if let Drive::Prescribed(end) = drive {
            // Land exactly on the imposed angles and rates.
            self.theta = end.theta_rad;
            self.theta_d = end.rate_rad_s;
            self.theta_dd = end.accel_rad_s2;
        }
        self.tick += 1;
        self.finish_tick(applied, saturated, count);
        self.check_state()
    }

    /// Advance one tick in `count` equal steps, with or without looking for contacts (a
    /// compile-time choice: without, the contact solver is compiled out of the step).
    pub(super) fn run_substeps<const CONTACT: bool>(
        &mut self,
        drive: Drive,
        slot: StepSlot,
        count: usize,
        applied: &[f64; 2],
    ) {
        let tick_s = self.config.simulation.tick_s;
        let h = tick_s / count as f64;
        // Prescribed motion is interpolated from the state at the tick's start.
        let start = PrescribedMotion {
            theta_rad: self.theta,
            rate_rad_s: self.theta_d,
            accel_rad_s2: self.theta_dd,
        };
        for sub in 0..count {
            let motion = match drive {
                Drive::Voltage(_) => None,
                Drive::Prescribed(end) => Some(interpolate_motion(
                    &start,
                    &end,
                    (sub + 1) as f64 / count as f64,
                    tick_s,
                )),
            };
            let time = self.tick as f64 * tick_s + (sub + 1) as f64 * h;
            self.substep::<CONTACT>(slot, h, applied, motion.as_ref(), time);
        }
    }

    /// Back to the state saved in `backup`.
    pub(super) fn restore_backup(&mut self) {
        let b = std::mem::take(&mut self.backup);
        [self.theta, self.theta_d, self.theta_dd] = b.theta;
        self.stuck = b.stuck;
        for (dst, src) in self.planes.iter_mut().zip(&b.planes) {
            dst.q.copy_from_slice(&src.q);
            dst.qd.copy_from_slice(&src.qd);
            dst.qdd.copy_from_slice(&src.qdd);
        }
        self.scratch.points = b.points;
        self.active_points = b.active_points;
        self.contact_onset = b.contact_onset;
        self.backup = b;
    }

    /// Stop (and stay stopped) when the state is not finite or the beam is deflected beyond
    /// what the linear model can represent. Inlined: it runs every tick.
    #[inline(always)]
    pub(super) fn check_state(&mut self) -> Result<(), TwinError> {
        let truth = &self.truth;
        let [dy, dz] = truth.tip_deflection_m;
        let limit = MAX_DEFLECTION_FRACTION * self.beam.length();
        // A sum is finite only if every term is (inf - inf is NaN): one test a tick instead of
        // one per value. The deflection's q covers every coordinate through the wrench's qdd.
        let sum = self.theta.iter().chain(&self.theta_d).sum::<f64>()
            + dy
            + dz
            + truth
                .wrench
                .force_n
                .iter()
                .chain(&truth.wrench.torque_nm)
                .sum::<f64>();
        if sum.is_finite() && dy * dy + dz * dz <= limit * limit {
            return Ok(());
        }
        let cause = if !sum.is_finite() {
            Divergence::NonFinite
        } else {
            Divergence::Deflection {
                deflection_m: (dy * dy + dz * dz).sqrt(),
                limit_m: limit,
            }
        };
        let tick = truth.tick;
        self.fault = Some((tick, cause));
        Err(TwinError::Diverged { tick, cause })
    }

    /// sin and cos of the current attitude angle, computed once per value.
    pub(super) fn attitude_sin_cos(&mut self) -> (f64, f64) {
        let (angle, s, c) = self.attitude_trig;
        if angle.to_bits() == self.theta[1].to_bits() {
            return (s, c);
        }
        let (s, c) = self.theta[1].sin_cos();
        self.attitude_trig = (self.theta[1], s, c);
        (s, c)
    }

    /// Offset of plane p's block [theta_p, q_p...] in the unknown vector.
    #[inline]
    pub(super) fn block(&self, p: usize) -> usize {
        p * (self.beam.dofs() + 1)
    }

    /// Diagonal entry of the motor row of plane p in the Newmark matrix.
    pub(super) fn motor_diagonal(&self, p: usize, cp: f64, h: f64) -> f64 {
        self.motors[p].inertia
            + cp * cp * self.beam.rigid_inertia()
            + NEWMARK_GAMMA * h * self.motors[p].viscous
    }

    /// x <- A0^-1 x for the block-arrow matrix (both planes; motors free where `free`).
    pub(super) fn solve_arrow(
        &self,
        slot: StepSlot,
        x: &mut [f64],
        free: [bool; 2],
        cp: [f64; 2],
        h: f64,
    ) {
        let n = self.beam.dofs();
        let z = &self.coupling_solved[slot as usize];
        let mr = self.beam.rigid_coupling();
        let (first, second) = x.split_at_mut(n + 1);
        let (head_y, qy) = first.split_at_mut(1);
        let (head_z, qz) = second.split_at_mut(1);
        self.beam.solve_pair(slot, qy, qz);
        for (p, head, q) in [(0, head_y, qy), (1, head_z, qz)] {
            if free[p] {
                let sigma = self.motor_diagonal(p, cp[p], h)
                    - cp[p] * cp[p] * self.coupling_gain[slot as usize];
                let a = (head[0] - cp[p] * dot(mr, q)) / sigma;
                axpy(-cp[p] * a, z, q);
                head[0] = a;
            } else {
                head[0] = 0.0;
            }
        }
    }
}

/// Cubic Hermite interpolation of prescribed motion between two ticks (angle and rate), with
/// the acceleration interpolated linearly.
pub(super) fn interpolate_motion(
    start: &PrescribedMotion,
    end: &PrescribedMotion,
    frac: f64,
    dt: f64,
) -> PrescribedMotion {
    let mut out = *end;
    if frac >= 1.0 {
        return out;
    }
    let (t, t2, t3) = (frac, frac * frac, frac * frac * frac);
    for i in 0..2 {
        let (p0, p1) = (start.theta_rad[i], end.theta_rad[i]);
        let (m0, m1) = (start.rate_rad_s[i] * dt, end.rate_rad_s[i] * dt);
        out.theta_rad[i] = (2.0 * t3 - 3.0 * t2 + 1.0) * p0
            + (t3 - 2.0 * t2 + t) * m0
            + (-2.0 * t3 + 3.0 * t2) * p1
            + (t3 - t2) * m1;
        out.rate_rad_s[i] = ((6.0 * t2 - 6.0 * t) * p0
            + (3.0 * t2 - 4.0 * t + 1.0) * m0
            + (-6.0 * t2 + 6.0 * t) * p1
            + (3.0 * t2 - 2.0 * t) * m1)
            / dt;
        out.accel_rad_s2[i] = start.accel_rad_s2[i] * (1.0 - t) + end.accel_rad_s2[i] * t;
    }
    out
}
