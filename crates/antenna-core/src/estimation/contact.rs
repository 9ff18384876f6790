//! The instant of contact (section 4.2, eqs. 15-17 and section 6.3) and the point of contact
//! (section 4.3, eq. 18).
//!
//! The first-mode observer of eq. (15), `Psi_i = r_1 s^2 / (s^2 + 2 sigma_1 s + omega_1^2) theta_i`
//! (the first term of eq. 2), predicts the coupling torques of a free beam; with the gravity
//! torque (0, m g l cos(theta2) / 2, 0) it predicts the sensor's torque in X', Y', Z'. The
//! residual r = Gamma_s' - (Psi_s' + Gamma_g) (eq. 16) is filtered by F(s) = 1/(1 + 0.004 s)^2
//! component by component; four detectors watch it:
//! - `r`: the magnitude |r^f| above epsilon' (the detector of [14]);
//! - `dr`: |d |r^f| / dt| above epsilon (eq. 17, the paper's);
//! - `s`, `ds`: the same on s = Gamma_s' - Gamma_g, without the observer (section 6.3).
//!
//! Each detector fires once and latches the tick at which it fired; it re-arms when its signal
//! has stayed below a fraction of its threshold for a while (the contact is over). A sample
//! that is not finite, or not newer than the last one (stale), raises the fault flag and is
//! not used: it never makes a detector fire.
//!
//! Signs: the sensor reads the beam-on-sensor torque, so with Gamma_i^coup as in `frames`
//! (Gamma_1 = -Gamma_z', Gamma_2 = +Gamma_y') the observer's torque in X', Y', Z' is
//! (0, Psi_2, -Psi_1). The azimuthal observer is fed theta_1 and scaled by cos(theta2): at an
//! attitude the azimuthal plane turns by cos(theta2) theta1.

use crate::config::Config;
use crate::lti::{LtiError, SecondOrderSections, TransferFunction};
use crate::paper::EQ2_MODES;

/// Why the detectors could not be built, with the settings that were refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DetectorError {
    #[error("contact detector: sample time must be positive, got {sample_time_s}")]
    SampleTime { sample_time_s: f64 },
    #[error("contact detector: thresholds must be positive, got {thresholds:?}")]
    Thresholds { thresholds: [f64; 4] },
    #[error(
        "contact detector: the filter time constant must be positive, got \
         {filter_time_constant_s}"
    )]
    FilterTimeConstant { filter_time_constant_s: f64 },
    /// The observer's or the filters' sections could not be built.
    #[error("contact detector: {0}")]
    Lti(#[from] LtiError),
}

/// The four detectors, in the order of every array here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Detector {
    Residual = 0,
    ResidualRate = 1,
    Sensor = 2,
    SensorRate = 3,
}

pub const DETECTORS: [Detector; 4] = [
    Detector::Residual,
    Detector::ResidualRate,
    Detector::Sensor,
    Detector::SensorRate,
];

/// Parameters of the detectors.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DetectorSettings {
    /// Thresholds of r, dr, s, ds (N m, N m/s, N m, N m/s).
    pub thresholds: [f64; 4],
    /// Time constant of F(s) = 1/(1 + tau s)^2 (s).
    pub filter_time_constant_s: f64,
    /// First mode of the observer: residue (N m/rad), 2 sigma (1/s), omega^2 (1/s^2).
    pub observer_residue_nm_per_rad: f64,
    pub observer_two_sigma: f64,
    pub observer_omega_squared: f64,
    /// m g l / 2: the gravity torque at theta2 = 0 (N m); m g for the force (N).
    pub gravity_torque_nm: f64,
    pub gravity_force_n: f64,
    /// A fired detector re-arms after its signal stays below this fraction of its threshold
    /// for `rearm_s`.
    pub rearm_fraction: f64,
    pub rearm_s: f64,
    pub sample_time_s: f64,
}

impl DetectorSettings {
    /// The paper's detectors (thresholds of section 5.2, eq. 15's observer) for a beam of mass
    /// `mass_kg` and length `length_m`.
    pub fn paper(mass_kg: f64, length_m: f64, gravity_m_s2: f64, sample_time_s: f64) -> Self {
        let m = EQ2_MODES[0];
        Self {
            thresholds: [0.0045, 0.25, 0.0045, 0.25],
            filter_time_constant_s: 0.004,
            observer_residue_nm_per_rad: m.residue_nm_per_rad,
            observer_two_sigma: 0.3,
            observer_omega_squared: 16.4 * 16.4,
            gravity_torque_nm: 0.5 * mass_kg * gravity_m_s2 * length_m,
            gravity_force_n: mass_kg * gravity_m_s2,
            rearm_fraction: 0.5,
            rearm_s: 0.2,
            sample_time_s,
        }
    }
}

impl DetectorSettings {
    /// The detectors of `config.detection` for the beam of `config`.
    pub fn from_config(config: &Config) -> Self {
        let b = &config.beam;
        let d = &config.detection;
        Self {
            thresholds: d.thresholds,
            filter_time_constant_s: d.filter_time_constant_s,
            rearm_fraction: d.rearm_fraction,
            rearm_s: d.rearm_s,
            observer_residue_nm_per_rad: d.observer_residue_nm_per_rad,
            observer_two_sigma: d.observer_two_sigma_per_s,
            observer_omega_squared: d.observer_omega_rad_s * d.observer_omega_rad_s,
            gravity_torque_nm: b.weight_moment_nm(config.simulation.gravity_m_s2),
            gravity_force_n: b.total_mass_kg() * config.simulation.gravity_m_s2,
            ..Self::paper(
                b.mass_kg(),
                b.length_m,
                config.simulation.gravity_m_s2,
                config.simulation.tick_s,
            )
        }
    }
}

/// One sample of the sensors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DetectorInput {
    pub tick: u64,
    pub encoder_rad: [f64; 2],
    /// The sensor's torque and force in X', Y', Z'.
    pub torque_nm: [f64; 3],
    pub force_n: [f64; 3],
}

/// What the detectors computed at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DetectorOutput {
    /// |r^f|, |d|r^f|/dt|, |s^f|, |d|s^f|/dt|.
    pub signals: [f64; 4],
    /// Fired at this tick.
    pub fired: [bool; 4],
    /// The tick at which each detector last fired (latched until it re-arms), if any.
    pub latched_tick: [Option<u64>; 4],
    /// The sample was not finite or stale, and was not used.
    pub fault: bool,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Latch {
    latched: Option<u64>,
    quiet_ticks: u64,
}

/// The four contact detectors of the paper.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactDetector {
    settings: DetectorSettings,
    observer: [SecondOrderSections; 2],
    residual_filter: [SecondOrderSections; 3],
    sensor_filter: [SecondOrderSections; 3],
    last_magnitude: [f64; 2],
    latches: [Latch; 4],
    last_tick: Option<u64>,
    /// The filters hold a state settled on a good sample.
    started: bool,
    rearm_ticks: u64,
    faults: u64,
}

impl ContactDetector {
    pub fn new(settings: DetectorSettings) -> Result<Self, DetectorError> {
        let s = &settings;
        let ts = s.sample_time_s;
        if !(ts.is_finite() && ts > 0.0) {
            return Err(DetectorError::SampleTime { sample_time_s: ts });
        }
        if s.thresholds.iter().any(|t| !(t.is_finite() && *t > 0.0)) {
            return Err(DetectorError::Thresholds {
                thresholds: s.thresholds,
            });
        }
        if !(s.filter_time_constant_s.is_finite() && s.filter_time_constant_s > 0.0) {
            return Err(DetectorError::FilterTimeConstant {
                filter_time_constant_s: s.filter_time_constant_s,
            });
        }
        let tau = s.filter_time_constant_s;
        let f = TransferFunction::continuous(&[1.0], &[tau * tau, 2.0 * tau, 1.0])?
            .tustin(ts, None)?
            .to_sos()?;
        let g = TransferFunction::continuous(
            &[s.observer_residue_nm_per_rad, 0.0, 0.0],
            &[1.0, s.observer_two_sigma, s.observer_omega_squared],
        )?
        .tustin(ts, None)?
        .to_sos()?;
        let latch = Latch {
            latched: None,
            quiet_ticks: 0,
        };
        Ok(Self {
            settings,
            observer: [g.clone(), g],
            residual_filter: [f.clone(), f.clone(), f.clone()],
            sensor_filter: [f.clone(), f.clone(), f],
            last_magnitude: [0.0; 2],
            latches: [latch.clone(), latch.clone(), latch.clone(), latch],
            last_tick: None,
            started: false,
            rearm_ticks: (s.rearm_s / ts).ceil() as u64,
            faults: 0,
        })
    }

    pub fn settings(&self) -> &DetectorSettings {
        &self.settings
    }

    /// The filters as (gain, [b0, b1, b2, a1, a2] per section): the observer of eq. (15) and
    /// F(s), for inspection and re-implementations to check against.
    pub fn coefficients(&self) -> [(f64, Vec<[f64; 5]>); 2] {
        let sections = |s: &SecondOrderSections| (s.gain, s.coefficients());
        [
            sections(&self.observer[0]),
            sections(&self.residual_filter[0]),
        ]
    }

    /// Samples refused (not finite or stale) so far.
    pub fn faults(&self) -> u64 {
        self.faults
    }

    /// Start at rest at the motor angles, with the filters settled on `input` (no transient).
    /// A non-finite sample cannot be a start: it counts as a fault, and the detector starts on
    /// the next good sample [`Self::step`] gets (which then fires nothing).
    pub fn start_at(&mut self, input: &DetectorInput) {
        if !Self::finite(input) {
            self.faults += 1;
            self.started = false;
            self.last_tick = None;
            return;
        }
        self.started = true;
        let (r, s) = self.vectors(input, true);
        for i in 0..3 {
            self.residual_filter[i].settle_to(r[i]);
            self.sensor_filter[i].settle_to(s[i]);
        }
        self.last_magnitude = [norm(&r), norm(&s)];
        for l in &mut self.latches {
            l.latched = None;
            l.quiet_ticks = 0;
        }
        self.last_tick = Some(input.tick);
    }

    /// The residual and the gravity-free sensor torque; `settle` puts the observers at rest.
    fn vectors(&mut self, input: &DetectorInput, settle: bool) -> ([f64; 3], [f64; 3]) {
        let [t1, t2] = input.encoder_rad;
        let c2 = t2.cos();
        let psi = if settle {
            // At rest the observer (s^2 in its numerator) outputs zero for any angle.
            for (o, t) in self.observer.iter_mut().zip([t1, t2]) {
                o.settle_to(t);
            }
            [0.0, 0.0]
        } else {
            [self.observer[0].step(t1) * c2, self.observer[1].step(t2)]
        };
        let gravity = [0.0, self.settings.gravity_torque_nm * c2, 0.0];
        let observed = [0.0, psi[1], -psi[0]];
        let mut r = [0.0; 3];
        let mut s = [0.0; 3];
        for i in 0..3 {
            s[i] = input.torque_nm[i] - gravity[i];
            r[i] = s[i] - observed[i];
        }
        (r, s)
    }

    fn finite(input: &DetectorInput) -> bool {
        input
            .encoder_rad
            .iter()
            .chain(&input.torque_nm)
            .chain(&input.force_n)
            .all(|x| x.is_finite())
    }

    /// One tick. Allocation free.
    pub fn step(&mut self, input: &DetectorInput) -> DetectorOutput {
        let finite = Self::finite(input);
        let fresh = self.last_tick.is_none_or(|t| input.tick > t);
        let mut out = DetectorOutput {
            latched_tick: self.latches.each_ref().map(|l| l.latched),
            ..Default::default()
        };
        if !(finite && fresh) {
            self.faults += 1;
            out.fault = true;
            return out;
        }
        if !self.started {
            self.start_at(input);
            return out;
        }
        let ticks_since = self.last_tick.map(|t| input.tick - t).unwrap_or(1).max(1);
        self.last_tick = Some(input.tick);
        let (r, s) = self.vectors(input, false);
        let mut rf = [0.0; 3];
        let mut sf = [0.0; 3];
        for i in 0..3 {
            rf[i] = self.residual_filter[i].step(r[i]);
            sf[i] = self.sensor_filter[i].step(s[i]);
        }
        let (rm, sm) = (norm(&rf), norm(&sf));
        let dt = ticks_since as f64 * self.settings.sample_time_s;
        out.signals = [
            rm,
            ((rm - self.last_magnitude[0]) / dt).abs(),
            sm,
            ((sm - self.last_magnitude[1]) / dt).abs(),
        ];
        self.last_magnitude = [rm, sm];
        for (k, latch) in self.latches.iter_mut().enumerate() {
            let threshold = self.settings.thresholds[k];
            let value = out.signals[k];
            match latch.latched {
                None if value > threshold => {
                    latch.latched = Some(input.tick);
                    latch.quiet_ticks = 0;
                    out.fired[k] = true;
                }
                Some(_) => {
                    if value < self.settings.rearm_fraction * threshold {
                        latch.quiet_ticks += 1;
                        if latch.quiet_ticks >= self.rearm_ticks {
                            latch.latched = None;
                        }
                    } else {
                        latch.quiet_ticks = 0;
                    }
                }
                None => {}
            }
            out.latched_tick[k] = latch.latched;
        }
        out
    }
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The point of contact along the beam, eq. (18), from a quasi-static wrench.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// x_c = |Gamma - Gamma_g| / |F - F_g| (m).
    pub arc_length_m: f64,
    /// The assumptions of eq. (18) hold: the contact force is nearly perpendicular to the beam
    /// (no friction along it, at most 45 degrees off the normal plane) and large enough to
    /// read, x_c lies on the beam, and the deflection it implies is small (under 10 % of l).
    pub confident: bool,
    /// The cantilever's static deflection at x_c under that force, F x_c^3 / (3 EI) (m).
    pub deflection_m: f64,
    /// Angle of the contact force from the plane perpendicular to the beam (rad).
    pub force_obliquity_rad: f64,
    pub force_n: f64,
}

/// Eq. (18) with the gravity wrench of a beam of `mass_kg`, `length_m` and flexural rigidity
/// `flexural_rigidity_nm2` removed, at attitude `attitude_rad`; None for a non-finite input. A contact force below `min_force_n` is too small
/// to read (x_c is NaN and not confident): two resolution steps of the Mini40 for one sample,
/// less for a wrench averaged over many noisy samples.
pub fn contact_point(
    torque_nm: [f64; 3],
    force_n: [f64; 3],
    attitude_rad: f64,
    (mass_kg, length_m, flexural_rigidity_nm2, gravity_m_s2): (f64, f64, f64, f64),
    min_force_n: f64,
) -> Option<ContactPoint> {
    if !(torque_nm.iter().chain(&force_n).all(|x| x.is_finite())
        && attitude_rad.is_finite()
        && min_force_n.is_finite())
    {
        return None;
    }
    let (t, f) = crate::estimation::wrench_contact::gravity_free_wrench(
        torque_nm,
        force_n,
        attitude_rad,
        mass_kg,
        length_m,
        gravity_m_s2,
    );
    let fm = norm(&f);
    let tm = norm(&t);
    if fm < min_force_n {
        return Some(ContactPoint {
            arc_length_m: f64::NAN,
            confident: false,
            deflection_m: f64::NAN,
            force_obliquity_rad: f64::NAN,
            force_n: fm,
        });
    }
    let x = tm / fm;
    let transverse = (f[1] * f[1] + f[2] * f[2]).sqrt();
    let obliquity = f[0].abs().atan2(transverse);
    let deflection = fm * x.powi(3) / (3.0 * flexural_rigidity_nm2);
    // One point force on the beam gives a torque r x F perpendicular to the force; several
    // contacts or friction along the beam do not.
    let alignment =
        (t[0] * f[0] + t[1] * f[1] + t[2] * f[2]).abs() / (tm * fm).max(f64::MIN_POSITIVE);
    Some(ContactPoint {
        arc_length_m: x,
        confident: obliquity <= std::f64::consts::FRAC_PI_4
            && x <= length_m
            && deflection < 0.1 * length_m
            && alignment < 0.3,
        deflection_m: deflection,
        force_obliquity_rad: obliquity,
        force_n: fm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> DetectorSettings {
        DetectorSettings::paper(4.606e-3, 0.98, 9.81, 1e-3)
    }

    fn at_rest(tick: u64) -> DetectorInput {
        DetectorInput {
            tick,
            encoder_rad: [0.0, 0.0],
            torque_nm: [0.0, 0.5 * 4.606e-3 * 9.81 * 0.98, 0.0],
            force_n: [0.0, 0.0, -4.606e-3 * 9.81],
        }
    }

    #[test]
    fn a_beam_at_rest_under_gravity_raises_no_detection() {
        let mut d = ContactDetector::new(settings()).unwrap();
        d.start_at(&at_rest(0));
        for k in 1..500 {
            let out = d.step(&at_rest(k));
            assert!(out.signals.iter().all(|s| s.abs() < 1e-12), "{out:?}");
            assert!(!out.fired.iter().any(|f| *f));
        }
    }

    #[test]
    fn a_torque_step_fires_the_rate_detectors_first_then_latches_and_rearms() {
        let mut d = ContactDetector::new(settings()).unwrap();
        d.start_at(&at_rest(0));
        let mut fired_at = [None; 4];
        for k in 1..450u64 {
            let mut input = at_rest(k);
            if (100..200).contains(&k) {
                input.torque_nm[2] -= 0.02; // a contact's reaction about Z'
            }
            let out = d.step(&input);
            for i in 0..4 {
                if out.fired[i] {
                    assert!(
                        fired_at[i].is_none(),
                        "detector {i} fired twice in one contact"
                    );
                    fired_at[i] = Some(k);
                }
            }
            if k == 150 {
                assert!(out.latched_tick.iter().all(|t| t.is_some()));
            }
            if k == 449 {
                // 0.2 s after the contact ended every detector is armed again.
                assert!(out.latched_tick.iter().all(|t| t.is_none()), "{out:?}");
            }
        }
        let [r, dr, s, ds] = fired_at.map(|t| t.unwrap() as i64 - 100);
        assert!(dr <= 2 && ds <= 2, "rate detectors at {dr}, {ds}");
        assert!(r >= dr && s >= ds);
        // F(s) with tau = 4 ms reaches 0.0045 of a 0.02 step in under 10 ms.
        assert!(r < 10, "{r}");
    }

    #[test]
    fn nan_and_stale_samples_raise_a_fault_and_never_fire() {
        let mut d = ContactDetector::new(settings()).unwrap();
        d.start_at(&at_rest(0));
        let mut bad = at_rest(1);
        bad.torque_nm[0] = f64::NAN;
        let out = d.step(&bad);
        assert!(out.fault && !out.fired.iter().any(|f| *f));
        assert!(!d.step(&at_rest(1)).fault);
        // The same tick again: stale.
        let mut stale = at_rest(1);
        stale.torque_nm[2] = -1.0;
        let out = d.step(&stale);
        assert!(out.fault && !out.fired.iter().any(|f| *f));
        assert_eq!(d.faults(), 2);
    }

    #[test]
    fn a_non_finite_first_sample_delays_the_start_instead_of_poisoning_the_filters() {
        let mut d = ContactDetector::new(settings()).unwrap();
        let mut bad = at_rest(0);
        bad.encoder_rad[0] = f64::NAN;
        d.start_at(&bad);
        assert_eq!(d.faults(), 1);
        let mut fired = [false; 4];
        for k in 1..200u64 {
            let mut input = at_rest(k);
            if k >= 100 {
                input.torque_nm[2] -= 0.02;
            }
            let out = d.step(&input);
            assert!(out.signals.iter().all(|x| x.is_finite()));
            for i in 0..4 {
                fired[i] |= out.fired[i];
            }
        }
        assert_eq!(
            fired, [true; 4],
            "every detector sees the contact after a bad start"
        );
    }

    #[test]
    fn eq18_finds_a_perpendicular_point_load() {
        // A force of 0.05 N along -Y' at x = 0.7 m (it bends this beam by 6 cm): torque about Z'
        // of the beam-on-sensor wrench.
        let (m, l, g) = (4.606e-3, 0.98, 9.81);
        let f = 0.05;
        let x = 0.7;
        let force = [0.0, -f, -m * g];
        let torque = [0.0, 0.5 * m * g * l, -f * x];
        let p = contact_point(torque, force, 0.0, (m, l, 0.0953, g), 0.02).unwrap();
        assert!((p.arc_length_m - x).abs() < 1e-12 && p.confident);
        // Along the beam (friction) the assumption fails.
        let p = contact_point(torque, [0.06, -f, -m * g], 0.0, (m, l, 0.0953, g), 0.02).unwrap();
        assert!(!p.confident);
        assert!(contact_point([f64::NAN, 0.0, 0.0], force, 0.0, (m, l, 0.0953, g), 0.02).is_none());
        // Too small a force to read.
        let p = contact_point(torque, [0.0, -0.005, -m * g], 0.0, (m, l, 0.0953, g), 0.02).unwrap();
        assert!(p.arc_length_m.is_nan() && !p.confident);
        // A force that would bend the beam beyond 10 % of its length: beyond eq. (18)'s model.
        let big = 2.0;
        let p = contact_point(
            [0.0, 0.5 * m * g * l, -big * x],
            [0.0, -big, -m * g],
            0.0,
            (m, l, 0.0953, g),
            0.02,
        )
        .unwrap();
        assert!((p.arc_length_m - x).abs() < 1e-9 && !p.confident, "{p:?}");
    }
}
