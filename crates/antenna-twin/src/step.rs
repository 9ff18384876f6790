//! Advancing the twin: the Newmark step of beam and motors together, substeps, the motors'
//! friction, and the stop when the state leaves the model's range.

use super::contact::solve_dense;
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

    pub(super) fn substep<const CONTACT: bool>(
        &mut self,
        slot: StepSlot,
        h: f64,
        applied: &[f64; 2],
        prescribed: Option<&PrescribedMotion>,
        time: f64,
    ) {
        let (b2, g) = (NEWMARK_BETA * h * h, NEWMARK_GAMMA * h);
        let n = self.beam.dofs();
        let (s2, c2) = self.attitude_sin_cos();
        let cp = [c2, 1.0];
        // Rigid-body transverse accelerations that do not involve the motor accelerations.
        let e = [
            -2.0 * self.theta_d[0] * self.theta_d[1] * s2,
            self.theta_d[0] * self.theta_d[0] * s2 * c2,
        ];
        // Newmark predictors.
        let mut theta_pred = [0.0; 2];
        let mut rate_pred = [0.0; 2];
        for p in 0..2 {
            theta_pred[p] = self.theta[p]
                + h * self.theta_d[p]
                + (0.5 - NEWMARK_BETA) * h * h * self.theta_dd[p];
            rate_pred[p] = self.theta_d[p] + (1.0 - NEWMARK_GAMMA) * h * self.theta_dd[p];
            let st = &self.planes[p];
            for i in 0..n {
                self.scratch.pred_u[p][i] =
                    st.q[i] + h * st.qd[i] + (0.5 - NEWMARK_BETA) * h * h * st.qdd[i];
                self.scratch.pred_v[p][i] = st.qd[i] + (1.0 - NEWMARK_GAMMA) * h * st.qdd[i];
            }
        }
        // Motor modes for this substep.
        let mut modes = [MotorMode::Free(0.0); 2];
        let mut theta_end = theta_pred;
        let mut rate_end = rate_pred;
        for p in 0..2 {
            modes[p] = match prescribed {
                Some(m) => {
                    theta_end[p] = m.theta_rad[p];
                    rate_end[p] = m.rate_rad_s[p];
                    MotorMode::Prescribed(m.accel_rad_s2[p])
                }
                // A motor at rest is held by static friction until the break-away check below
                // finds a torque that beats it; held, it does not move at all.
                None if self.stuck[p] || self.theta_d[p] == 0.0 => {
                    self.stuck[p] = true;
                    theta_pred[p] = self.theta[p];
                    rate_pred[p] = 0.0;
                    theta_end[p] = self.theta[p];
                    rate_end[p] = 0.0;
                    MotorMode::Prescribed(0.0)
                }
                None => MotorMode::Free(-self.motors[p].coulomb_torque * self.theta_d[p].signum()),
            };
        }
        // Loads that do not depend on the solution: gravity, rigid-body terms, internal forces.
        let q_gravity = self.gravity_per_cos() * c2;
        let l = self.beam.length();
        let ext_theta = [0.0, q_gravity * l * l / 2.0];
        // The step's own vectors leave the scratch for the substep (the solves below borrow the
        // twin whole): one pointer moved, where taking fixed-size vectors out copied them.
        let mut buffers = self
            .scratch
            .step
            .take()
            .expect("the step buffers are put back at the end of every substep");
        let StepBuffers {
            rhs: base_rhs,
            sol: y0,
            acc,
            columns,
        } = &mut *buffers;
        {
            let [i0, i1] = &mut self.scratch.internal;
            let (u, v) = (&self.scratch.pred_u, &self.scratch.pred_v);
            self.beam
                .internal_force_pair([&u[0], &u[1]], [&v[0], &v[1]], [i0, i1]);
        }
        for p in 0..2 {
            let o = self.block(p);
            let mr = self.beam.rigid_coupling();
            let fl = self.beam.unit_load();
            let load = if p == 1 { q_gravity } else { 0.0 };
            let dst = &mut base_rhs[o + 1..o + 1 + n];
            for (((d, f), m), k) in dst
                .iter_mut()
                .zip(fl)
                .zip(mr)
                .zip(self.scratch.internal[p].iter())
            {
                *d = load * f - m * e[p] - k;
            }
        }
        let motor_rhs = |twin: &Self, p: usize| -> f64 {
            let drive = if prescribed.is_some() {
                0.0
            } else {
                twin.motors[p].torque_per_volt * applied[p]
            };
            drive - twin.motors[p].viscous * rate_pred[p] - cp[p] * twin.beam.rigid_inertia() * e[p]
                + ext_theta[p]
        };
        // Contact candidates at the predicted configuration.
        let points = if CONTACT {
            self.find_contacts(theta_end)
        } else {
            0
        };
        let k_c = self.config.contact.stiffness_n_per_m;
        let c_c = self.config.contact.damping_n_s_per_m;
        let mu = self.config.contact.friction_coefficient;
        let v_reg = self.config.contact.friction_regularisation_m_s;

        // The active set and the forces of the contact columns live in the scratch: zeroing
        // them every substep was a tenth of a contact-free modal step. Entries below `m` are
        // written before they are read.
        let mut m = 0;
        let mut stopping = [false; 2];
        // Each motor changes mode at most twice (held -> breaking away, moving -> stopping); the
        // last pass only solves, so the committed state always comes from a solve with the
        // committed modes.
        const PASSES: usize = 6;
        for pass in 0..PASSES {
            let free = modes.map(|md| matches!(md, MotorMode::Free(_)));
            // y0 = A0^-1 R.
            y0.copy_from_slice(base_rhs);
            let mr = self.beam.rigid_coupling();
            for p in 0..2 {
                let o = self.block(p);
                match modes[p] {
                    MotorMode::Prescribed(a) => {
                        axpy(-cp[p] * a, mr, &mut y0[o + 1..o + 1 + n]);
                        y0[o] = 0.0;
                    }
                    MotorMode::Free(friction) => y0[o] = motor_rhs(self, p) + friction,
                }
            }
            self.solve_arrow(slot, y0, free, cp, h);
            // Contact columns (rebuilt each pass: their motor entries depend on `free`).
            m = 0;
            for pi in 0..points {
                let pt = self.scratch.points[pi];
                let interp = self.beam.interpolate(pt.arc);
                let mut col = Column {
                    interp: Some(interp),
                    arc: pt.arc,
                    dy: pt.normal.y,
                    dz: pt.normal.z,
                    unilateral: true,
                    point: pi,
                    ..Default::default()
                };
                let vel = self.column_velocity(&col, rate_end, cp);
                col.weight = k_c * b2 + c_c * g;
                col.force0 = -k_c * pt.gap - c_c * vel;
                columns[m] = col;
                m += 1;
                let transverse = (pt.normal.y * pt.normal.y + pt.normal.z * pt.normal.z).sqrt();
                if mu > 0.0 && transverse > 1e-6 {
                    let dy = -pt.normal.z / transverse;
                    let dz = pt.normal.y / transverse;
                    let mut tc = Column {
                        interp: Some(interp),
                        arc: pt.arc,
                        dy,
                        dz,
                        unilateral: false,
                        point: pi,
                        ..Default::default()
                    };
                    let slip = self.column_velocity(&tc, rate_end, cp);
                    // First guess of the friction damper; refined with the solution below.
                    let damping = mu * (-k_c * pt.gap).max(0.0) / slip.abs().max(v_reg);
                    tc.weight = damping * g;
                    tc.force0 = -damping * slip;
                    tc.slip = slip;
                    self.scratch.points[pi].tangent = Vector3::new(0.0, dy, dz);
                    columns[m] = tc;
                    m += 1;
                }
            }
            if m == 0 {
                // No contact: the arrow solve is the whole solution.
                acc.copy_from_slice(y0);
            } else {
                // A0^-1 b for every column. A point's columns share its shape functions, so one
                // solve per point, S^-1 N, gives them all: cols[point] holds that point's response
                // in each plane, [theta_p; q_p], which a column scales by its direction (dy, dz).
                let z = &self.coupling_solved[slot as usize];
                for pi in 0..points {
                    let mut unit = std::mem::take(&mut self.scratch.unit);
                    let interp = self.beam.interpolate(self.scratch.points[pi].arc);
                    unit.fill(0.0);
                    for i in 0..interp.count {
                        unit[interp.dofs[i]] += interp.value[i];
                    }
                    self.beam.solve(slot, &mut unit);
                    let arc = self.scratch.points[pi].arc;
                    let mut motor_accel = [0.0; 2];
                    for p in 0..2 {
                        if free[p] {
                            let sigma = self.motor_diagonal(p, cp[p], h)
                                - cp[p] * cp[p] * self.coupling_gain[slot as usize];
                            motor_accel[p] = (cp[p] * arc - cp[p] * dot(mr, &unit)) / sigma;
                        }
                    }
                    let col = &mut self.scratch.cols[pi];
                    for (p, &motor_accel) in motor_accel.iter().enumerate() {
                        let o = p * (n + 1);
                        col[o] = motor_accel;
                        let k = cp[p] * motor_accel;
                        for ((c, u), zi) in col[o + 1..o + 1 + n]
                            .iter_mut()
                            .zip(unit.iter())
                            .zip(z.iter())
                        {
                            *c = u - k * zi;
                        }
                    }
                    self.scratch.unit = unit;
                }
                for j in 0..m {
                    self.scratch.active[j] = true;
                }
                // Woodbury on the active columns, with an active set on the unilateral ones:
                // (A0 + B D B^T) a = R + B f0  =>  a = y - Y mu, (I + D B^T Y) mu = D B^T y,
                // y = y0 + Y f0. Everything but the final update lives in the m-dimensional space
                // of the columns: G = B^T Y from the points' plane responses, t0 = B^T y0.
                let mut plane_gram = [[[0.0; MAX_CONTACT_POINTS]; MAX_CONTACT_POINTS]; 2];
                let mut plane_y0 = [[0.0; MAX_CONTACT_POINTS]; 2];
                for pi in 0..points {
                    let it = self.beam.interpolate(self.scratch.points[pi].arc);
                    let arc = self.scratch.points[pi].arc;
                    for p in 0..2 {
                        plane_y0[p][pi] = self.plane_dot(&it, arc, p, y0, free[p], cp[p]);
                        for pj in 0..points {
                            plane_gram[p][pi][pj] =
                                self.plane_dot(&it, arc, p, &self.scratch.cols[pj], free[p], cp[p]);
                        }
                    }
                }
                let mut gram = [[0.0; MAX_COLUMNS]; MAX_COLUMNS];
                let mut t0 = [0.0; MAX_COLUMNS];
                for i in 0..m {
                    let (ci, pi) = (&columns[i], columns[i].point);
                    t0[i] = ci.dy * plane_y0[0][pi] + ci.dz * plane_y0[1][pi];
                    for j in 0..m {
                        let (cj, pj) = (&columns[j], columns[j].point);
                        gram[i][j] = ci.dy * cj.dy * plane_gram[0][pi][pj]
                            + ci.dz * cj.dz * plane_gram[1][pi][pj];
                    }
                }
                let mut mu_active = [0.0; MAX_COLUMNS];
                for _ in 0..4 * MAX_COLUMNS {
                    let mut t = [0.0; MAX_COLUMNS];
                    for i in 0..m {
                        t[i] = t0[i]
                            + (0..m)
                                .filter(|&j| self.scratch.active[j])
                                .map(|j| gram[i][j] * columns[j].force0)
                                .sum::<f64>();
                    }
                    let mut idx = [0; MAX_COLUMNS];
                    let mut k_active = 0;
                    for j in (0..m).filter(|&j| self.scratch.active[j]) {
                        idx[k_active] = j;
                        k_active += 1;
                    }
                    let mut mat = [[0.0; MAX_COLUMNS]; MAX_COLUMNS];
                    let mut rhs = [0.0; MAX_COLUMNS];
                    for (r, &i) in idx[..k_active].iter().enumerate() {
                        let d = columns[i].weight;
                        for (c, &j) in idx[..k_active].iter().enumerate() {
                            mat[r][c] = d * gram[i][j];
                        }
                        mat[r][r] += 1.0;
                        rhs[r] = d * t[i];
                    }
                    solve_dense(&mut mat, &mut rhs, k_active);
                    mu_active = [0.0; MAX_COLUMNS];
                    for (r, &j) in idx[..k_active].iter().enumerate() {
                        mu_active[j] = rhs[r];
                    }
                    let mut changed = false;
                    for j in 0..m {
                        let b_dot_a = t[j] - (0..m).map(|k| gram[j][k] * mu_active[k]).sum::<f64>();
                        self.scratch.forces[j] = if self.scratch.active[j] {
                            columns[j].force0 - columns[j].weight * b_dot_a
                        } else {
                            0.0
                        };
                    }
                    // Friction: the regularised Coulomb law as a damper whose coefficient,
                    // mu N / max(|slip|, v_reg), is iterated with the solution's own normal force and
                    // slip, so that |friction| <= mu N holds for the step actually taken.
                    for j in 0..m {
                        if !self.scratch.active[j] || columns[j].unilateral {
                            continue;
                        }
                        let normal = (0..m)
                            .find(|&k| {
                                columns[k].unilateral && columns[k].point == columns[j].point
                            })
                            .map_or(0.0, |k| self.scratch.forces[k].max(0.0));
                        let b_dot_a = t[j] - (0..m).map(|k| gram[j][k] * mu_active[k]).sum::<f64>();
                        let slip_end = columns[j].slip + g * b_dot_a;
                        let damping = mu * normal / slip_end.abs().max(v_reg);
                        let old = columns[j].weight / g;
                        if (damping - old).abs() > 1e-6 * (damping.abs() + old.abs()) + 1e-15 {
                            columns[j].weight = damping * g;
                            columns[j].force0 = -damping * columns[j].slip;
                            changed = true;
                        }
                    }
                    for j in 0..m {
                        if self.scratch.active[j]
                            && columns[j].unilateral
                            && self.scratch.forces[j] < 0.0
                        {
                            // Separating: release the point and its friction.
                            for k in 0..m {
                                if columns[k].point == columns[j].point {
                                    self.scratch.active[k] = false;
                                    self.scratch.forces[k] = 0.0;
                                }
                            }
                            changed = true;
                        }
                    }
                    if !changed {
                        break;
                    }
                }
                // a = y0 + Y (f0 - mu) on the active columns, one pass per point.
                acc.copy_from_slice(y0);
                for pi in 0..points {
                    let (mut cy, mut cz) = (0.0, 0.0);
                    for j in (0..m).filter(|&j| self.scratch.active[j] && columns[j].point == pi) {
                        let c = columns[j].force0 - mu_active[j];
                        cy += c * columns[j].dy;
                        cz += c * columns[j].dz;
                    }
                    if cy == 0.0 && cz == 0.0 {
                        continue;
                    }
                    let col = &self.scratch.cols[pi];
                    let (ay, az) = acc.split_at_mut(n + 1);
                    axpy(cy, &col[..n + 1], ay);
                    axpy(cz, &col[n + 1..], az);
                }
            }
            // Friction of the motors: stick, break away, or stop.
            let mut changed = false;
            if prescribed.is_none() && pass + 1 < PASSES {
                for p in 0..2 {
                    let o = self.block(p);
                    match modes[p] {
                        MotorMode::Prescribed(_) if self.stuck[p] && !stopping[p] => {
                            let mut contact_torque = 0.0;
                            for j in 0..m {
                                let d = if p == 0 { columns[j].dy } else { columns[j].dz };
                                contact_torque +=
                                    cp[p] * columns[j].arc * d * self.scratch.forces[j];
                            }
                            let needed = cp[p] * dot(mr, &acc[o + 1..o + 1 + n])
                                - motor_rhs(self, p)
                                - contact_torque;
                            if needed.abs() > self.motors[p].coulomb_torque {
                                modes[p] = MotorMode::Free(
                                    self.motors[p].coulomb_torque * needed.signum(),
                                );
                                self.stuck[p] = false;
                                changed = true;
                            }
                        }
                        MotorMode::Free(friction) => {
                            let rate = rate_pred[p] + g * acc[o];
                            let before = self.theta_d[p];
                            let reversed = if before != 0.0 {
                                rate * before < 0.0
                            } else {
                                rate * friction > 0.0
                            };
                            if reversed {
                                modes[p] = MotorMode::Prescribed(-rate_pred[p] / g);
                                stopping[p] = true;
                                changed = true;
                            }
                        }
                        MotorMode::Prescribed(_) => {}
                    }
                }
            }
            if !changed {
                break;
            }
        }
        // Commit.
        for p in 0..2 {
            let o = self.block(p);
            let a = match modes[p] {
                MotorMode::Prescribed(a) => a,
                MotorMode::Free(_) => acc[o],
            };
            if prescribed.is_some() {
                self.theta[p] = theta_end[p];
                self.theta_d[p] = rate_end[p];
                self.theta_dd[p] = a;
                // Voltages that follow start from this state: a motor left at rest is held.
                self.stuck[p] = rate_end[p] == 0.0;
            } else if stopping[p] {
                // Friction stopped it within the step: the deceleration is real (the beam and
                // the sensor felt it); from now on it is held.
                self.theta[p] = theta_pred[p] + b2 * a;
                self.theta_d[p] = 0.0;
                self.theta_dd[p] = a;
                self.stuck[p] = true;
            } else if self.stuck[p] {
                self.theta_d[p] = 0.0;
                self.theta_dd[p] = 0.0;
            } else {
                self.theta[p] = theta_pred[p] + b2 * a;
                self.theta_d[p] = rate_pred[p] + g * a;
                self.theta_dd[p] = a;
            }
            let st = &mut self.planes[p];
            let a = &acc[o + 1..o + 1 + n];
            let (pu, pv) = (&self.scratch.pred_u[p], &self.scratch.pred_v[p]);
            for (((((q, qd), qdd), a), u), v) in
                st.q.iter_mut()
                    .zip(st.qd.iter_mut())
                    .zip(st.qdd.iter_mut())
                    .zip(a)
                    .zip(pu.iter())
                    .zip(pv.iter())
            {
                *q = u + b2 * a;
                *qd = v + g * a;
                *qdd = *a;
            }
        }
        // Contact forces of this substep, for the sensor and the ground truth.
        let mut touching = 0;
        for pi in 0..points {
            self.scratch.points[pi].force = 0.0;
            self.scratch.points[pi].friction_force = 0.0;
        }
        for j in 0..m {
            let pt = &mut self.scratch.points[columns[j].point];
            if columns[j].unilateral {
                pt.force = self.scratch.forces[j].max(0.0);
            } else {
                pt.friction_force = self.scratch.forces[j];
            }
        }
        for pi in 0..points {
            if self.scratch.points[pi].force > 0.0 {
                self.scratch.points.swap(touching, pi);
                touching += 1;
            }
        }
        if touching > 0 && self.active_points == 0 && self.contact_onset.is_none() {
            self.contact_onset = Some((self.tick + 1, time));
        }
        self.active_points = touching;
        self.scratch.step = Some(buffers);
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
