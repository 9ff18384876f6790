//! The modal plant's contact-free tick, in closed form.
//!
//! With mass-normalised modes every matrix of the Newmark step is diagonal, so a tick without
//! contact is a few dozen flops; the general step (`step.rs`) spends most of a modal tick on
//! what it is general for (friction passes, contact columns, vectors of any length). This is
//! that step's contact-free first pass, operation for operation, on fixed-size arrays: the
//! tests below hold the two to the same bits. When a motor changes friction mode within the
//! tick (breaks away, or stops) the tick goes back to the general step untouched, since that
//! takes further passes.

use super::modal::{MODES, ModalBeam};
use super::*;

type Modes = [f64; MODES];

/// One plane's tick: its motor's new angle, rate, acceleration and friction hold, and its
/// modes' predictors and accelerations.
struct PlaneTick {
    motor: [f64; 3],
    stuck: bool,
    pred_u: Modes,
    pred_v: Modes,
    accel: Modes,
}

/// What both planes' ticks share.
struct TickInputs<'a> {
    beam: &'a ModalBeam,
    h: f64,
    cp: [f64; 2],
    e: [f64; 2],
    q_gravity: f64,
    ext_theta: [f64; 2],
    prescribed: Option<PrescribedMotion>,
    applied: &'a [f64; 2],
}

impl<B: BeamModel> Twin<B> {
    /// Take one contact-free tick of the modal beam; false, with nothing changed, for any
    /// other beam or when a motor changes friction mode within the tick.
    pub(super) fn modal_free_tick(&mut self, drive: Drive, applied: &[f64; 2]) -> bool {
        // Cached: the general step, if it takes the tick, reads the same values.
        let (s2, c2) = self.attitude_sin_cos();
        // Only the modal beam has a closed form; the test is on types, folded at compile time.
        let Some(beam) = (&self.beam as &dyn std::any::Any).downcast_ref::<ModalBeam>() else {
            return false;
        };
        let q_gravity = self.gravity_per_cos() * c2;
        let l = beam.length();
        let inputs = TickInputs {
            beam,
            h: self.config.simulation.tick_s,
            cp: [c2, 1.0],
            e: [
                -2.0 * self.theta_d[0] * self.theta_d[1] * s2,
                self.theta_d[0] * self.theta_d[0] * s2 * c2,
            ],
            q_gravity,
            ext_theta: [0.0, q_gravity * l * l / 2.0],
            prescribed: match drive {
                Drive::Prescribed(end) => Some(end),
                Drive::Voltage(_) => None,
            },
            applied,
        };
        let (Some(azimuth), Some(attitude)) =
            (self.plane_tick(&inputs, 0), self.plane_tick(&inputs, 1))
        else {
            return false;
        };
        // Commit (only now: a tick handed back to the general step must find the state as it
        // was).
        let h = inputs.h;
        let (b2, g) = (NEWMARK_BETA * h * h, NEWMARK_GAMMA * h);
        for (p, plane) in [azimuth, attitude].iter().enumerate() {
            [self.theta[p], self.theta_d[p], self.theta_dd[p]] = plane.motor;
            self.stuck[p] = plane.stuck;
            let st = &mut self.planes[p];
            for k in 0..MODES {
                st.q[k] = plane.pred_u[k] + b2 * plane.accel[k];
                st.qd[k] = plane.pred_v[k] + g * plane.accel[k];
                st.qdd[k] = plane.accel[k];
            }
        }
        self.active_points = 0;
        true
    }

    /// Plane p's tick, or None when its motor changes friction mode within it.
    #[inline(always)]
    fn plane_tick(&self, inputs: &TickInputs, p: usize) -> Option<PlaneTick> {
        let TickInputs { beam, h, cp, e, .. } = *inputs;
        let g = NEWMARK_GAMMA * h;
        let st = &self.planes[p];
        let q = Modes::try_from(&st.q[..]).ok()?;
        let qd = Modes::try_from(&st.qd[..]).ok()?;
        let qdd = Modes::try_from(&st.qdd[..]).ok()?;
        let pred_u: Modes =
            std::array::from_fn(|k| q[k] + h * qd[k] + (0.5 - NEWMARK_BETA) * h * h * qdd[k]);
        let pred_v: Modes = std::array::from_fn(|k| qd[k] + (1.0 - NEWMARK_GAMMA) * h * qdd[k]);
        let mut internal = [0.0; MODES];
        beam.internal_force(&pred_u, &pred_v, &mut internal);
        let (mr, fl) = (beam.rigid_coupling(), beam.unit_load());
        let load = if p == 1 { inputs.q_gravity } else { 0.0 };
        let mut y: Modes = std::array::from_fn(|k| load * fl[k] - mr[k] * e[p] - internal[k]);

        // A motor at rest is held by static friction (see `substep`).
        let held = inputs.prescribed.is_none() && (self.stuck[p] || self.theta_d[p] == 0.0);
        let rate_pred = if held {
            0.0
        } else {
            self.theta_d[p] + (1.0 - NEWMARK_GAMMA) * h * self.theta_dd[p]
        };
        let motor_rhs = || -> f64 {
            let drive = if inputs.prescribed.is_some() {
                0.0
            } else {
                self.motors[p].torque_per_volt * inputs.applied[p]
            };
            drive - self.motors[p].viscous * rate_pred - cp[p] * beam.rigid_inertia() * e[p]
                + inputs.ext_theta[p]
        };
        let (motor, stuck) = match (inputs.prescribed, held) {
            (Some(m), _) => {
                let a = m.accel_rad_s2[p];
                axpy(-cp[p] * a, mr, &mut y);
                beam.solve(StepSlot::Tick, &mut y);
                let rate = m.rate_rad_s[p];
                ([m.theta_rad[p], rate, a], rate == 0.0)
            }
            (None, true) => {
                // Held: an imposed zero acceleration, and no contact torque, written as the
                // general step computes them (adding a signed zero keeps its bits).
                axpy(-cp[p] * 0.0, mr, &mut y);
                beam.solve(StepSlot::Tick, &mut y);
                let contact_torque = 0.0;
                let needed = cp[p] * dot(mr, &y) - motor_rhs() - contact_torque;
                if needed.abs() > self.motors[p].coulomb_torque {
                    // The motor breaks away within the tick.
                    return None;
                }
                ([self.theta[p], 0.0, 0.0], true)
            }
            (None, false) => {
                let friction = -self.motors[p].coulomb_torque * self.theta_d[p].signum();
                let head = motor_rhs() + friction;
                beam.solve(StepSlot::Tick, &mut y);
                let sigma = self.motor_diagonal(p, cp[p], h)
                    - cp[p] * cp[p] * self.coupling_gain[StepSlot::Tick as usize];
                let a = (head - cp[p] * dot(mr, &y)) / sigma;
                let z = &self.coupling_solved[StepSlot::Tick as usize];
                axpy(-cp[p] * a, z, &mut y);
                let rate = rate_pred + g * a;
                if rate * self.theta_d[p] < 0.0 {
                    // Friction stops the motor within the tick.
                    return None;
                }
                let theta_pred = self.theta[p]
                    + h * self.theta_d[p]
                    + (0.5 - NEWMARK_BETA) * h * h * self.theta_dd[p];
                ([theta_pred + NEWMARK_BETA * h * h * a, rate, a], false)
            }
        };
        Some(PlaneTick {
            motor,
            stuck,
            pred_u,
            pred_v,
            accel: y,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use antenna_core::config::PlantKind;

    fn modal_twin() -> Twin<ModalBeam> {
        let mut config = Config::default();
        config.simulation.plant = PlantKind::Modal;
        let beam = ModalBeam::new(&config.beam);
        Twin::with_beam(config, beam).unwrap()
    }

    /// Every bit of the state and of what the sensors read.
    fn bits(twin: &Twin<ModalBeam>) -> Vec<u64> {
        let mut out: Vec<f64> = [twin.theta, twin.theta_d, twin.theta_dd].concat();
        for st in &twin.planes {
            out.extend(st.q.0.iter().chain(&st.qd.0).chain(&st.qdd.0));
        }
        out.extend(twin.frame.encoder_rad);
        out.extend(
            twin.frame
                .wrench
                .force_n
                .iter()
                .chain(&twin.frame.wrench.torque_nm),
        );
        out.extend(twin.truth.coupling_torque_nm);
        let mut bits: Vec<u64> = out.iter().map(|x| x.to_bits()).collect();
        bits.extend(twin.stuck.map(u64::from));
        bits
    }

    /// Drive a closed-form twin and a general-step twin alike; returns the ticks the closed
    /// form took and those it handed back.
    fn compare(drives: impl Iterator<Item = Drive>) -> (usize, usize) {
        let mut closed = modal_twin();
        let mut general = closed.clone();
        let (mut taken, mut handed_back) = (0, 0);
        for (tick, drive) in drives.enumerate() {
            let applied = match drive {
                Drive::Voltage(v) => v,
                Drive::Prescribed(_) => [0.0; 2],
            };
            if closed.clone().modal_free_tick(drive, &applied) {
                taken += 1;
            } else {
                handed_back += 1;
            }
            closed.advance_with(drive, true).unwrap();
            general.advance_with(drive, false).unwrap();
            assert_eq!(bits(&closed), bits(&general), "tick {tick}");
        }
        (taken, handed_back)
    }

    #[test]
    fn voltage_ticks_match_the_general_step_bit_for_bit() {
        // Below the saturation; above the Coulomb voltage most of the time, with a pause in
        // which both motors stop and stick, so that every friction event happens.
        let voltage = |k: usize| {
            let t = k as f64 * 1e-3;
            let on = if (1.5..2.5).contains(&t) { 0.0 } else { 1.0 };
            Drive::Voltage([
                on * 1.1 * (2.0 * std::f64::consts::PI * 0.7 * t).sin(),
                on * 1.0 * (2.0 * std::f64::consts::PI * 1.1 * t + 1.0).sin(),
            ])
        };
        let (taken, handed_back) = compare((0..4000).map(voltage));
        assert!(taken > 3900, "closed form took {taken} of 4000 ticks");
        // Break-aways from rest and stops at each reversal and in the pause.
        assert!(handed_back >= 6, "only {handed_back} ticks handed back");
    }

    #[test]
    fn prescribed_ticks_match_the_general_step_bit_for_bit() {
        // A chirp in azimuth and a move then hold in attitude (rate exactly zero at the end).
        let motion = |k: usize| {
            let t = k as f64 * 1e-3;
            let w = 2.0 * std::f64::consts::PI * (1.0 + 5.0 * t);
            let s = (t / 1.5).min(1.0);
            let (a, ds, dds) = if t < 1.5 {
                (0.6, (6.0 * s - 6.0 * s * s) / 1.5, (6.0 - 12.0 * s) / 2.25)
            } else {
                (0.6, 0.0, 0.0)
            };
            Drive::Prescribed(PrescribedMotion {
                theta_rad: [0.05 * (w * t).sin(), a * s * s * (3.0 - 2.0 * s)],
                rate_rad_s: [0.05 * w * (w * t).cos(), a * ds],
                accel_rad_s2: [-0.05 * w * w * (w * t).sin(), a * dds],
            })
        };
        let (taken, handed_back) = compare((0..3000).map(motion));
        assert_eq!((taken, handed_back), (3000, 0));
    }

    #[test]
    fn the_finite_element_beam_keeps_the_general_step() {
        let config = Config::default();
        let beam = FiniteElementBeam::new(&config.beam, 10).unwrap();
        let mut twin = Twin::with_beam(config, beam).unwrap();
        assert!(!twin.modal_free_tick(Drive::Voltage([1.0, 1.0]), &[1.0, 1.0]));
    }
}
