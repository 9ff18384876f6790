//! One Newmark substep of beam and motors together, in its parts:
//!
//! 1. the predictors, and each motor's friction mode (held, free with Coulomb friction, or
//!    imposed);
//! 2. the loads that do not depend on the solution (gravity, rigid-body terms, internal forces);
//! 3. up to [`PASSES`] solves: the block-arrow solve without contact; the contact columns at
//!    the predicted configuration and the Woodbury update with an active set (normal forces
//!    compressive, friction bounded by mu N); then the motors' friction (break away, or stop),
//!    which changes their modes and asks for another pass;
//! 4. the commit of the state, and the contact forces the sensor and the truth read.
//!
//! Allocation free: the step's vectors are the scratch's.

use super::contact::solve_dense;
use super::*;

/// Each motor changes mode at most twice (held -> breaking away, moving -> stopping); the last
/// pass only solves, so the committed state always comes from a solve with the committed modes.
const PASSES: usize = 6;

/// What every pass of a substep reads: its step, the plane couplings, and the loads that do
/// not depend on the solution.
#[derive(Clone, Copy)]
struct Loads<'a> {
    slot: StepSlot,
    h: f64,
    /// beta h^2 and gamma h.
    b2: f64,
    g: f64,
    /// At attitude theta2 the azimuthal plane turns by cos(theta2): its coupling.
    cp: [f64; 2],
    /// Rigid-body transverse accelerations that do not involve the motor accelerations.
    e: [f64; 2],
    /// Gravity's moment on each motor.
    ext_theta: [f64; 2],
    applied: &'a [f64; 2],
    prescribed: Option<&'a PrescribedMotion>,
}

/// The motors through a substep.
struct Motors {
    theta_pred: [f64; 2],
    rate_pred: [f64; 2],
    theta_end: [f64; 2],
    rate_end: [f64; 2],
    modes: [MotorMode; 2],
    /// Friction stopped the motor within the substep.
    stopping: [bool; 2],
}

impl<B: BeamModel> Twin<B> {
    pub(super) fn substep<const CONTACT: bool>(
        &mut self,
        slot: StepSlot,
        h: f64,
        applied: &[f64; 2],
        prescribed: Option<&PrescribedMotion>,
        time: f64,
    ) {
        let (b2, g) = (NEWMARK_BETA * h * h, NEWMARK_GAMMA * h);
        let (s2, c2) = self.attitude_sin_cos();
        let e = [
            -2.0 * self.theta_d[0] * self.theta_d[1] * s2,
            self.theta_d[0] * self.theta_d[0] * s2 * c2,
        ];
        let mut motors = self.predict(h);
        self.motor_modes(&mut motors, prescribed);
        let q_gravity = self.gravity_per_cos() * c2;
        let l = self.beam.length();
        let loads = Loads {
            slot,
            h,
            b2,
            g,
            cp: [c2, 1.0],
            e,
            // The weight's moment on the motor: the rod's, and the tip mass's at arm l.
            ext_theta: [
                0.0,
                q_gravity * l * l / 2.0
                    + q_gravity
                        * (self.config.beam.tip_mass_kg / self.config.beam.density_kg_per_m)
                        * l,
            ],
            applied,
            prescribed,
        };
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
        self.beam_loads(base_rhs, e, q_gravity);
        // The stretch of the points stuck along the rod, before the search replaces them.
        let rod_friction = CONTACT && self.config.contact.friction_coefficient > 0.0;
        let stuck_along_rod = if rod_friction {
            self.stretch_along_rod()
        } else {
            Default::default()
        };
        // Contact candidates at the predicted configuration.
        let points = if CONTACT {
            self.find_contacts(motors.theta_end)
        } else {
            0
        };
        // The active set and the forces of the contact columns live in the scratch: zeroing
        // them every substep was a tenth of a contact-free modal step. Entries below `m` are
        // written before they are read.
        let mut m = 0;
        for pass in 0..PASSES {
            let free = motors.modes.map(|md| matches!(md, MotorMode::Free(_)));
            self.free_solution(&loads, &motors, free, base_rhs, y0);
            m = self.contact_columns(&loads, &motors, points, columns);
            if m == 0 {
                // No contact: the arrow solve is the whole solution.
                acc.copy_from_slice(y0);
            } else {
                self.contact_solution(&loads, free, points, m, y0, acc, columns);
            }
            let changed = prescribed.is_none()
                && pass + 1 < PASSES
                && self.motor_friction(&loads, &mut motors, acc, &columns[..m]);
            if !changed {
                break;
            }
        }
        self.commit_substep(&loads, &motors, acc);
        self.contact_forces(&columns[..m], points, time);
        if rod_friction && self.active_points > 0 {
            self.friction_along_rod(h, &stuck_along_rod);
        }
        self.scratch.step = Some(buffers);
    }

    /// Newmark predictors of the motors (returned) and of both planes' coordinates (into the
    /// scratch).
    fn predict(&mut self, h: f64) -> Motors {
        let n = self.beam.dofs();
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
        Motors {
            theta_pred,
            rate_pred,
            theta_end: theta_pred,
            rate_end: rate_pred,
            modes: [MotorMode::Free(0.0); 2],
            stopping: [false; 2],
        }
    }

    /// Each motor's mode for the substep: imposed, held by static friction, or free.
    fn motor_modes(&mut self, motors: &mut Motors, prescribed: Option<&PrescribedMotion>) {
        for p in 0..2 {
            motors.modes[p] = match prescribed {
                Some(m) => {
                    motors.theta_end[p] = m.theta_rad[p];
                    motors.rate_end[p] = m.rate_rad_s[p];
                    MotorMode::Prescribed(m.accel_rad_s2[p])
                }
                // A motor at rest is held by static friction until the break-away check finds
                // a torque that beats it; held, it does not move at all.
                None if self.stuck[p] || self.theta_d[p] == 0.0 => {
                    self.stuck[p] = true;
                    motors.theta_pred[p] = self.theta[p];
                    motors.rate_pred[p] = 0.0;
                    motors.theta_end[p] = self.theta[p];
                    motors.rate_end[p] = 0.0;
                    MotorMode::Prescribed(0.0)
                }
                None => MotorMode::Free(-self.motors[p].coulomb_torque * self.theta_d[p].signum()),
            };
        }
    }

    /// The planes' loads that do not depend on the solution: gravity, the rigid-body terms and
    /// the internal forces at the predictors.
    fn beam_loads(&mut self, base_rhs: &mut [f64], e: [f64; 2], q_gravity: f64) {
        let n = self.beam.dofs();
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
    }

    /// The torque on motor p that does not depend on the solution: its drive, its viscous
    /// friction at the predicted rate, the rigid-body term and gravity's moment.
    fn motor_rhs(&self, loads: &Loads<'_>, rate_pred: &[f64; 2], p: usize) -> f64 {
        let drive = if loads.prescribed.is_some() {
            0.0
        } else {
            self.motors[p].torque_per_volt * loads.applied[p]
        };
        drive
            - self.motors[p].viscous * rate_pred[p]
            - loads.cp[p] * self.beam.rigid_inertia() * loads.e[p]
            + loads.ext_theta[p]
    }

    /// y0 = A0^-1 R: the solution without contact.
    fn free_solution(
        &self,
        loads: &Loads<'_>,
        motors: &Motors,
        free: [bool; 2],
        base_rhs: &[f64],
        y0: &mut [f64],
    ) {
        let n = self.beam.dofs();
        y0.copy_from_slice(base_rhs);
        let mr = self.beam.rigid_coupling();
        for p in 0..2 {
            let o = self.block(p);
            match motors.modes[p] {
                MotorMode::Prescribed(a) => {
                    axpy(-loads.cp[p] * a, mr, &mut y0[o + 1..o + 1 + n]);
                    y0[o] = 0.0;
                }
                MotorMode::Free(friction) => {
                    y0[o] = self.motor_rhs(loads, &motors.rate_pred, p) + friction
                }
            }
        }
        self.solve_arrow(loads.slot, y0, free, loads.cp, loads.h);
    }

    /// The contact columns of the candidate points: a normal column per point and, with
    /// friction, a tangential one (rebuilt each pass: their motor entries depend on the modes).
    /// Their count.
    fn contact_columns(
        &mut self,
        loads: &Loads<'_>,
        motors: &Motors,
        points: usize,
        columns: &mut [Column],
    ) -> usize {
        let k_c = self.config.contact.stiffness_n_per_m;
        let c_c = self.config.contact.damping_n_s_per_m;
        let mu = self.config.contact.friction_coefficient;
        let v_reg = self.config.contact.friction_regularisation_m_s;
        let (b2, g, cp) = (loads.b2, loads.g, loads.cp);
        let mut m = 0;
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
            let vel = self.column_velocity(&col, motors.rate_end, cp);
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
                let slip = self.column_velocity(&tc, motors.rate_end, cp);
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
        m
    }

    /// The solution with the `m` contact columns: each point's response A0^-1 N, then the
    /// Woodbury update with its active set, into `acc`.
    #[allow(clippy::too_many_arguments)]
    fn contact_solution(
        &mut self,
        loads: &Loads<'_>,
        free: [bool; 2],
        points: usize,
        m: usize,
        y0: &[f64],
        acc: &mut [f64],
        columns: &mut [Column],
    ) {
        self.point_responses(loads, free, points);
        let mu_active = self.active_set(loads, free, points, m, y0, columns);
        // a = y0 + Y (f0 - mu) on the active columns, one pass per point.
        let n = self.beam.dofs();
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

    /// A0^-1 b for every column. A point's columns share its shape functions, so one solve per
    /// point, S^-1 N, gives them all: cols[point] holds that point's response in each plane,
    /// [theta_p; q_p], which a column scales by its direction (dy, dz).
    fn point_responses(&mut self, loads: &Loads<'_>, free: [bool; 2], points: usize) {
        let (slot, cp, h) = (loads.slot, loads.cp, loads.h);
        let n = self.beam.dofs();
        let mr = self.beam.rigid_coupling();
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
    }

    /// Woodbury on the active columns, with an active set on the unilateral ones:
    /// (A0 + B D B^T) a = R + B f0  =>  a = y - Y mu, (I + D B^T Y) mu = D B^T y,
    /// y = y0 + Y f0. Everything lives in the m-dimensional space of the columns: G = B^T Y from
    /// the points' plane responses, t0 = B^T y0. The columns' forces go to the scratch; the
    /// multipliers mu come back.
    fn active_set(
        &mut self,
        loads: &Loads<'_>,
        free: [bool; 2],
        points: usize,
        m: usize,
        y0: &[f64],
        columns: &mut [Column],
    ) -> [f64; MAX_COLUMNS] {
        let (cp, g) = (loads.cp, loads.g);
        let mu = self.config.contact.friction_coefficient;
        let v_reg = self.config.contact.friction_regularisation_m_s;
        for j in 0..m {
            self.scratch.active[j] = true;
        }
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
                gram[i][j] =
                    ci.dy * cj.dy * plane_gram[0][pi][pj] + ci.dz * cj.dz * plane_gram[1][pi][pj];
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
                    .find(|&k| columns[k].unilateral && columns[k].point == columns[j].point)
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
                if self.scratch.active[j] && columns[j].unilateral && self.scratch.forces[j] < 0.0 {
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
        mu_active
    }

    /// The motors' friction after a solve: a held motor breaks away when the torque it needs
    /// beats static friction, a moving one stops when its rate would reverse. True when a mode
    /// changed (the substep solves again).
    fn motor_friction(
        &mut self,
        loads: &Loads<'_>,
        motors: &mut Motors,
        acc: &[f64],
        columns: &[Column],
    ) -> bool {
        let n = self.beam.dofs();
        let (cp, g) = (loads.cp, loads.g);
        let mr = self.beam.rigid_coupling();
        let mut changed = false;
        for p in 0..2 {
            let o = self.block(p);
            match motors.modes[p] {
                MotorMode::Prescribed(_) if self.stuck[p] && !motors.stopping[p] => {
                    let mut contact_torque = 0.0;
                    for (j, c) in columns.iter().enumerate() {
                        let d = if p == 0 { c.dy } else { c.dz };
                        contact_torque += cp[p] * c.arc * d * self.scratch.forces[j];
                    }
                    let needed = cp[p] * dot(mr, &acc[o + 1..o + 1 + n])
                        - self.motor_rhs(loads, &motors.rate_pred, p)
                        - contact_torque;
                    if needed.abs() > self.motors[p].coulomb_torque {
                        motors.modes[p] =
                            MotorMode::Free(self.motors[p].coulomb_torque * needed.signum());
                        self.stuck[p] = false;
                        changed = true;
                    }
                }
                MotorMode::Free(friction) => {
                    let rate = motors.rate_pred[p] + g * acc[o];
                    let before = self.theta_d[p];
                    let reversed = if before != 0.0 {
                        rate * before < 0.0
                    } else {
                        rate * friction > 0.0
                    };
                    if reversed {
                        motors.modes[p] = MotorMode::Prescribed(-motors.rate_pred[p] / g);
                        motors.stopping[p] = true;
                        changed = true;
                    }
                }
                MotorMode::Prescribed(_) => {}
            }
        }
        changed
    }

    /// The substep's state, from the accelerations of the last solve.
    fn commit_substep(&mut self, loads: &Loads<'_>, motors: &Motors, acc: &[f64]) {
        let n = self.beam.dofs();
        let (b2, g) = (loads.b2, loads.g);
        for p in 0..2 {
            let o = self.block(p);
            let a = match motors.modes[p] {
                MotorMode::Prescribed(a) => a,
                MotorMode::Free(_) => acc[o],
            };
            if loads.prescribed.is_some() {
                self.theta[p] = motors.theta_end[p];
                self.theta_d[p] = motors.rate_end[p];
                self.theta_dd[p] = a;
                // Voltages that follow start from this state: a motor left at rest is held.
                self.stuck[p] = motors.rate_end[p] == 0.0;
            } else if motors.stopping[p] {
                // Friction stopped it within the step: the deceleration is real (the beam and
                // the sensor felt it); from now on it is held.
                self.theta[p] = motors.theta_pred[p] + b2 * a;
                self.theta_d[p] = 0.0;
                self.theta_dd[p] = a;
                self.stuck[p] = true;
            } else if self.stuck[p] {
                self.theta_d[p] = 0.0;
                self.theta_dd[p] = 0.0;
            } else {
                self.theta[p] = motors.theta_pred[p] + b2 * a;
                self.theta_d[p] = motors.rate_pred[p] + g * a;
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
    }

    /// The substep's contact forces, for the sensor and the ground truth: the touching points
    /// first, and the contact's onset when it begins.
    fn contact_forces(&mut self, columns: &[Column], points: usize, time: f64) {
        let mut touching = 0;
        for pi in 0..points {
            let pt = &mut self.scratch.points[pi];
            pt.force = 0.0;
            pt.friction_force = 0.0;
            pt.axial_force = 0.0;
            pt.axial_stretch = 0.0;
        }
        for (j, c) in columns.iter().enumerate() {
            let pt = &mut self.scratch.points[c.point];
            if c.unilateral {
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
            let first = self.scratch.points[..touching]
                .iter()
                .max_by(|a, b| a.force.total_cmp(&b.force))
                .copied()
                .unwrap_or_default();
            self.contact_onset = Some(Onset {
                tick: self.tick + 1,
                time_s: time,
                object: first.object,
                arc: first.arc,
                position: first.position,
            });
        }
        self.active_points = touching;
    }
}
