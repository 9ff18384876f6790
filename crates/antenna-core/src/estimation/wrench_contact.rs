//! Where a contact is, and how hard and how obliquely it pushes, from the whole six-axis wrench
//! and the beam's deflection: robust to friction along the rod (the paper's section 7).
//!
//! Eq. (18) reads x_c = |Gamma| / |F|, which holds for a force perpendicular to a straight beam.
//! A contact that slides along the rod adds friction mu N along it: force without torque, which
//! shortens x_c by up to 1 / sqrt(1 + mu^2); and the real beam is not straight: it sags under
//! its weight (6 cm at the tip of this one) and bends under the contact (several cm at the
//! press), so the contact point is off the sensor's X' axis and its lever arm is not x_c.
//!
//! One point force f at the beam's point p(a) gives, at the sensor, F = f and
//! `Gamma = p(a) x f + M_w(a, f)`, where M_w is the change of the weight's moment as the beam
//! bends under f (its points move sideways by centimetres; without it the residual of a real
//! contact is 5 % of the torque). Given the measured (mean) wrench, the arc length a is the one
//! whose predicted torque is closest to the measured: a one-dimensional Gauss-Newton from eq.
//! (18)'s value. The beam's shape is the cantilever's under the point load, F_perp x^2 (3a - x)
//! / (6 EI) up to a and straight beyond, plus its static sag under gravity; the foreshortening
//! is the shape's (exact Gauss-Legendre quadrature of the slopes' polynomial).
//!
//! At the point, the force splits into its part along the beam's tangent (friction along the
//! rod: a smooth convex object's normal is perpendicular to the beam at an interior contact)
//! and its part across it, the normal force (with any friction within the cross-section, which
//! no wrench can tell from it and which does not move the point).
//!
//! The confidence comes from the mean wrench's noise (the sensor's model over the samples
//! averaged): the arc length's standard deviation through the torque's sensitivity to a, and a
//! chi-square test of the torque the one point force does not explain. "Cannot tell" when the
//! force is too small to read, when it lies along the beam (the line of action then meets the
//! beam nowhere in particular), when one point force does not explain the wrench (two contacts,
//! or a wrench still ringing), when the point lies off the beam, or when the noise leaves it
//! more uncertain than the bound asked for.

use nalgebra::Vector3;

/// Why a wrench does not tell where the contact is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CannotTell {
    /// The contact force is below what the sensor reads.
    ForceTooSmall,
    /// The force lies (nearly) along the beam: its line of action does not cross it.
    AlongTheBeam,
    /// One point force does not explain the torque (more than one contact, or a dynamic
    /// wrench), by a chi-square test at the 0.1 % level.
    NotOnePoint,
    /// The best point lies beyond the beam's ends.
    OffTheBeam,
    /// The noise leaves the arc length more uncertain than asked.
    TooUncertain,
}

impl CannotTell {
    pub fn name(self) -> &'static str {
        match self {
            CannotTell::ForceTooSmall => "force_too_small",
            CannotTell::AlongTheBeam => "along_the_beam",
            CannotTell::NotOnePoint => "not_one_point",
            CannotTell::OffTheBeam => "off_the_beam",
            CannotTell::TooUncertain => "too_uncertain",
        }
    }
}

/// The beam's numbers the estimate needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamForWrench {
    pub mass_kg: f64,
    pub length_m: f64,
    pub flexural_rigidity_nm2: f64,
    pub gravity_m_s2: f64,
}

/// The standard deviations of the mean wrench's components (the sensor's noise over the
/// samples averaged).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WrenchNoise {
    pub force_std_n: f64,
    pub torque_std_nm: f64,
}

impl WrenchNoise {
    /// The per-sample noise of the configuration's force/torque sensor (its white and band
    /// noise when enabled, and its quantisation), averaged over the axes.
    pub fn per_sample(config: &crate::config::Config) -> Self {
        let ft = &config.sensors.force_torque;
        let on = if ft.noise_enabled { 1.0 } else { 0.0 };
        let mean = |v: [f64; 3]| v.iter().sum::<f64>() / 3.0;
        let force = mean(std::array::from_fn(|i| {
            (on * ft.force_noise_std_n[i].powi(2) + ft.force_resolution_n[i].powi(2) / 12.0).sqrt()
        }));
        let torque = mean(std::array::from_fn(|i| {
            (on * (ft.torque_noise_std_nm[i].powi(2) + ft.band_noise_std_nm.powi(2))
                + ft.torque_resolution_nm[i].powi(2) / 12.0)
                .sqrt()
        }));
        Self {
            force_std_n: force,
            torque_std_nm: torque,
        }
    }

    /// This noise averaged over `samples` readings.
    pub fn averaged(self, samples: u64) -> Self {
        Self::of_mean(self.force_std_n, self.torque_std_nm, samples)
    }

    /// The noise of the mean of `samples` readings of a sensor with per-sample standard
    /// deviations `force_std_n` and `torque_std_nm` (white: the band-limited part is counted
    /// as white, which holds for averages much longer than its 50-80 Hz period).
    pub fn of_mean(force_std_n: f64, torque_std_nm: f64, samples: u64) -> Self {
        let n = (samples.max(1) as f64).sqrt();
        Self {
            force_std_n: force_std_n / n,
            torque_std_nm: torque_std_nm / n,
        }
    }
}

/// The estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchContact {
    /// Arc length a of the contact (m), NaN when the force is too small to read.
    pub arc_length_m: f64,
    /// Its standard deviation from the wrench's noise (m).
    pub arc_std_m: f64,
    /// The contact point in the sensor's frame X', Y', Z' (m).
    pub point_m: [f64; 3],
    /// The force across the beam at the point (N, in X', Y', Z'), and its magnitude.
    pub normal_force_n: [f64; 3],
    pub normal_force_magnitude_n: f64,
    /// The force along the beam's tangent at the point (N, positive toward the tip): friction
    /// along the rod.
    pub friction_force_n: f64,
    /// The torque one point force does not explain (N m).
    pub residual_nm: f64,
    /// Why the wrench does not tell, or None when the estimate is confident.
    pub cannot_tell: Option<CannotTell>,
}

impl WrenchContact {
    pub fn confident(&self) -> bool {
        self.cannot_tell.is_none()
    }
}

/// The gravity-free wrench at the sensor: the straight beam's weight, (-m g s2, 0, -m g c2) and
/// (0, m g l c2 / 2, 0), removed (`frames`); as eq. (18) removes it.
pub fn gravity_free_wrench(
    torque_nm: [f64; 3],
    force_n: [f64; 3],
    attitude_rad: f64,
    mass_kg: f64,
    length_m: f64,
    gravity_m_s2: f64,
) -> ([f64; 3], [f64; 3]) {
    let (s2, c2) = attitude_rad.sin_cos();
    let mg = mass_kg * gravity_m_s2;
    (
        [
            torque_nm[0],
            torque_nm[1] - 0.5 * mg * length_m * c2,
            torque_nm[2],
        ],
        [force_n[0] + mg * s2, force_n[1], force_n[2] + mg * c2],
    )
}

/// Gauss-Legendre nodes and weights on [-1, 1], 6 points: exact to degree 11, above the degree
/// of the slopes' squares (at most 6).
const GAUSS: [(f64, f64); 6] = [
    (-0.932_469_514_203_152, 0.171_324_492_379_170),
    (-0.661_209_386_466_265, 0.360_761_573_048_139),
    (-0.238_619_186_083_197, 0.467_913_934_572_691),
    (0.238_619_186_083_197, 0.467_913_934_572_691),
    (0.661_209_386_466_265, 0.360_761_573_048_139),
    (0.932_469_514_203_152, 0.171_324_492_379_170),
];

/// The model of the beam under one point force f at a.
struct Model {
    beam: BeamForWrench,
    /// Weight per length q (N/m) and the attitude's sine and cosine.
    q: f64,
    s2: f64,
    c2: f64,
    force: Vector3<f64>,
}

impl Model {
    fn ei(&self) -> f64 {
        self.beam.flexural_rigidity_nm2
    }

    /// The static sag's deflection and slope at x for a horizontal beam (positive down).
    fn sag(&self, x: f64) -> (f64, f64) {
        let (l, ei, q) = (self.beam.length_m, self.ei(), self.q);
        (
            q * x * x * (6.0 * l * l - 4.0 * l * x + x * x) / (24.0 * ei),
            q * x * (3.0 * l * l - 3.0 * l * x + x * x) / (6.0 * ei),
        )
    }

    /// The contact point p(a) in X', Y', Z'.
    fn point(&self, a: f64) -> Vector3<f64> {
        let (fy, fz) = (self.force.y, self.force.z);
        let ei = self.ei();
        // Foreshortening: half the integral of the squared slope (contact shape plus sag).
        let mut u = 0.0;
        for (g, w) in GAUSS {
            let x = 0.5 * a * (g + 1.0);
            let contact = x * (2.0 * a - x) / (2.0 * ei);
            let sag_slope = self.sag(x).1 * self.c2;
            let (sy, sz) = (fy * contact, fz * contact - sag_slope);
            u += 0.5 * a * w * 0.5 * (sy * sy + sz * sz);
        }
        let bend = a * a * a / (3.0 * ei);
        Vector3::new(a - u, fy * bend, fz * bend - self.sag(a).0 * self.c2)
    }

    /// The beam's unit tangent at a.
    fn tangent(&self, a: f64) -> Vector3<f64> {
        let slope = a * a / (2.0 * self.ei());
        Vector3::new(
            1.0,
            self.force.y * slope,
            self.force.z * slope - self.sag(a).1 * self.c2,
        )
        .normalize()
    }

    /// The change of the weight's moment when the beam bends under f at a: the weight
    /// (-q s2, 0, -q c2) per length on the points moved by the contact's shape
    /// (0, y(x), z(x)). int_0^l of the unit shape: a^4 / (8 EI) + a^3 (l - a) / (3 EI)
    /// + a^2 (l - a)^2 / (4 EI).
    fn weight_moment(&self, a: f64) -> Vector3<f64> {
        let (l, ei) = (self.beam.length_m, self.ei());
        let k = a.powi(4) / (8.0 * ei)
            + a.powi(3) * (l - a) / (3.0 * ei)
            + a * a * (l - a).powi(2) / (4.0 * ei);
        let (y, z) = (self.force.y * k, self.force.z * k);
        let qv = Vector3::new(-self.q * self.s2, 0.0, -self.q * self.c2);
        Vector3::new(0.0, y, z).cross(&qv)
    }

    fn torque(&self, a: f64) -> Vector3<f64> {
        self.point(a).cross(&self.force) + self.weight_moment(a)
    }
}

/// The contact from a (mean) wrench at the sensor, at attitude `attitude_rad`; None for an input
/// that is not finite. `max_arc_std_m` is the largest standard deviation called confident.
pub fn locate_contact(
    torque_nm: [f64; 3],
    force_n: [f64; 3],
    attitude_rad: f64,
    beam: BeamForWrench,
    noise: WrenchNoise,
    min_force_n: f64,
    max_arc_std_m: f64,
) -> Option<WrenchContact> {
    let inputs = torque_nm
        .iter()
        .chain(&force_n)
        .chain(&[
            attitude_rad,
            noise.force_std_n,
            noise.torque_std_nm,
            min_force_n,
            max_arc_std_m,
        ])
        .all(|v| v.is_finite());
    let beam_ok = beam.length_m > 0.0 && beam.flexural_rigidity_nm2 > 0.0;
    if !(inputs && beam_ok) {
        return None;
    }
    let l = beam.length_m;
    let (t, f) = gravity_free_wrench(
        torque_nm,
        force_n,
        attitude_rad,
        beam.mass_kg,
        l,
        beam.gravity_m_s2,
    );
    let (torque, force) = (Vector3::from(t), Vector3::from(f));
    let (s2, c2) = attitude_rad.sin_cos();
    let model = Model {
        beam,
        q: beam.mass_kg / l * beam.gravity_m_s2,
        s2,
        c2,
        force,
    };
    let nothing = WrenchContact {
        arc_length_m: f64::NAN,
        arc_std_m: f64::NAN,
        point_m: [f64::NAN; 3],
        normal_force_n: [f64::NAN; 3],
        normal_force_magnitude_n: f64::NAN,
        friction_force_n: f64::NAN,
        residual_nm: f64::NAN,
        cannot_tell: Some(CannotTell::ForceTooSmall),
    };
    let fm = force.norm();
    if fm < min_force_n.max(3.0 * noise.force_std_n) {
        return Some(nothing);
    }
    // From eq. (18)'s value, Gauss-Newton on |Gamma - Gamma(a)|^2, a kept on [l/1000, l].
    let (lo, hi) = (1e-3 * l, l);
    let mut a = (torque.norm() / fm).clamp(lo, hi);
    let h = 1e-6 * l;
    let mut sensitivity = Vector3::zeros();
    for _ in 0..30 {
        sensitivity = (model.torque(a + h) - model.torque(a - h)) / (2.0 * h);
        let s2norm = sensitivity.norm_squared();
        if s2norm <= f64::MIN_POSITIVE {
            break;
        }
        let step = (torque - model.torque(a)).dot(&sensitivity) / s2norm;
        let next = (a + step).clamp(lo, hi);
        let done = (next - a).abs() < 1e-9 * l;
        a = next;
        if done {
            break;
        }
    }
    let p = model.point(a);
    let residual = torque - model.torque(a);
    let tangent = model.tangent(a);
    let along = force.dot(&tangent);
    let normal = force - tangent * along;
    // The torque's noise, and the force's through the lever p: the residual's variance per
    // component (isotropic to first order).
    let variance = noise.torque_std_nm.powi(2) + p.norm_squared() * noise.force_std_n.powi(2);
    let sensitivity_norm = sensitivity.norm();
    let arc_std = variance.sqrt() / sensitivity_norm.max(f64::MIN_POSITIVE);
    // Two degrees of freedom: three torque components, one arc length fitted.
    let chi_square = residual.norm_squared() / variance.max(f64::MIN_POSITIVE);
    // The force across the beam carries the point's information: a force within 5 degrees of
    // the beam's axis crosses it nowhere in particular.
    let cannot_tell = if normal.norm() < fm * 5.0_f64.to_radians().sin() {
        Some(CannotTell::AlongTheBeam)
    } else if chi_square > CHI_SQUARE_2_DOF_0_1_PERCENT {
        Some(CannotTell::NotOnePoint)
    } else if a >= hi - 1e-6 * l || a <= lo + 1e-6 * l {
        Some(CannotTell::OffTheBeam)
    } else if arc_std > max_arc_std_m {
        Some(CannotTell::TooUncertain)
    } else {
        None
    };
    Some(WrenchContact {
        arc_length_m: a,
        arc_std_m: arc_std,
        point_m: [p.x, p.y, p.z],
        normal_force_n: [normal.x, normal.y, normal.z],
        normal_force_magnitude_n: normal.norm(),
        friction_force_n: along,
        residual_nm: residual.norm(),
        cannot_tell,
    })
}

/// The chi-square value exceeded with probability 0.001 at two degrees of freedom: -2 ln 0.001.
const CHI_SQUARE_2_DOF_0_1_PERCENT: f64 = 13.815_510_557_964_274;

#[cfg(test)]
mod tests {
    use super::*;

    fn beam() -> BeamForWrench {
        BeamForWrench {
            mass_kg: 4.606e-3,
            length_m: 0.98,
            flexural_rigidity_nm2: 0.0953,
            gravity_m_s2: 9.81,
        }
    }

    /// The wrench the sensor reads from a point force f at arc a (the model's own physics,
    /// with the weight of the straight beam added back).
    fn reading(a: f64, f: Vector3<f64>, attitude: f64) -> ([f64; 3], [f64; 3]) {
        let b = beam();
        let (s2, c2) = attitude.sin_cos();
        let m = Model {
            beam: b,
            q: b.mass_kg / b.length_m * b.gravity_m_s2,
            s2,
            c2,
            force: f,
        };
        let t = m.torque(a);
        let mg = b.mass_kg * b.gravity_m_s2;
        (
            [t.x, t.y + 0.5 * mg * b.length_m * c2, t.z],
            [f.x - mg * s2, f.y, f.z - mg * c2],
        )
    }

    fn quiet() -> WrenchNoise {
        WrenchNoise::of_mean(0.015, 0.0005, 3000)
    }

    #[test]
    fn a_force_with_friction_along_the_rod_is_placed_where_it_acts() {
        // Friction 0.3 along the rod, toward the base and toward the tip, across the range of
        // the paper's contact points and with a vertical part: the point is recovered exactly,
        // and the friction and the normal force are split as they were applied. Eq. (18)
        // shortens x_c by the factor 1 / sqrt(1 + 0.3^2), 4 %.
        for a in [0.4, 0.56, 0.74, 0.95] {
            for (sign, vertical) in [(1.0, 0.0), (-1.0, 0.3)] {
                let normal = Vector3::new(0.0, -0.03, 0.03 * vertical);
                // Along the beam's tangent at a: first the shape for the normal force alone.
                let b = beam();
                let probe = Model {
                    beam: b,
                    q: b.mass_kg / b.length_m * b.gravity_m_s2,
                    s2: 0.0,
                    c2: 1.0,
                    force: normal,
                };
                let tangent = probe.tangent(a);
                let normal = normal - tangent * normal.dot(&tangent);
                let f = normal + tangent * (sign * 0.3 * normal.norm());
                let (t, force) = reading(a, f, 0.0);
                let c = locate_contact(t, force, 0.0, b, quiet(), 0.005, 0.02).unwrap();
                assert!((c.arc_length_m - a).abs() < 2e-4, "a {a}: {c:?}");
                assert!(c.confident(), "{c:?}");
                let ratio = c.friction_force_n / c.normal_force_magnitude_n;
                assert!(
                    (ratio - sign * 0.3).abs() < 0.01,
                    "a {a}: friction ratio {ratio}"
                );
                let (tg, fg) = gravity_free_wrench(t, force, 0.0, b.mass_kg, b.length_m, 9.81);
                let eq18 = Vector3::from(tg).norm() / Vector3::from(fg).norm();
                assert!(eq18 < a * 0.99, "eq. (18) {eq18} at {a}");
            }
        }
    }

    #[test]
    fn a_raised_beam_is_placed_as_well() {
        let f = Vector3::new(0.0, 0.02, -0.01);
        for attitude in [-0.4_f64, 0.3, 0.7] {
            let (t, force) = reading(0.7, f, attitude);
            let c = locate_contact(t, force, attitude, beam(), quiet(), 0.005, 0.02).unwrap();
            assert!((c.arc_length_m - 0.7).abs() < 2e-4, "{attitude}: {c:?}");
        }
    }

    #[test]
    fn wrenches_that_do_not_tell_say_why() {
        let b = beam();
        // Too small: below the minimum (or three times the mean's noise).
        let (t, f) = reading(0.7, Vector3::new(0.0, 0.001, 0.0), 0.0);
        let c = locate_contact(t, f, 0.0, b, quiet(), 0.005, 0.02).unwrap();
        assert_eq!(c.cannot_tell, Some(CannotTell::ForceTooSmall));
        assert!(c.arc_length_m.is_nan());
        // Along the beam: a push on the tip's end.
        let (t, f) = reading(0.98, Vector3::new(-0.05, 0.0005, 0.0), 0.0);
        let c = locate_contact(t, f, 0.0, b, quiet(), 0.005, 0.02).unwrap();
        assert_eq!(c.cannot_tell, Some(CannotTell::AlongTheBeam));
        // Two contacts pushing opposite ways: a couple one force cannot make.
        let (t1, f1) = reading(0.4, Vector3::new(0.0, -0.03, 0.0), 0.0);
        let (t2, f2) = reading(0.9, Vector3::new(0.0, 0.02, 0.0), 0.0);
        let weight = [0.0, 0.5 * b.mass_kg * 9.81 * b.length_m, 0.0];
        let t: [f64; 3] = std::array::from_fn(|i| t1[i] + t2[i] - weight[i]);
        let f: [f64; 3] = std::array::from_fn(|i| f1[i] + f2[i] + [0.0, 0.0, b.mass_kg * 9.81][i]);
        let c = locate_contact(t, f, 0.0, b, quiet(), 0.005, 0.02).unwrap();
        assert!(
            matches!(
                c.cannot_tell,
                Some(CannotTell::NotOnePoint | CannotTell::OffTheBeam)
            ),
            "{c:?}"
        );
        // One noisy sample: a force of 0.03 N is not read (three standard deviations are
        // 0.045 N), and at 0.1 N the point is anywhere within some centimetres.
        let (t, f) = reading(0.7, Vector3::new(0.0, -0.03, 0.0), 0.0);
        let one = WrenchNoise::of_mean(0.015, 0.0005, 1);
        let c = locate_contact(t, f, 0.0, b, one, 0.005, 0.02).unwrap();
        assert_eq!(c.cannot_tell, Some(CannotTell::ForceTooSmall));
        let (t, f) = reading(0.7, Vector3::new(0.0, -0.1, 0.0), 0.0);
        let one = WrenchNoise::of_mean(0.015, 0.0005, 1);
        let c = locate_contact(t, f, 0.0, b, one, 0.005, 0.02).unwrap();
        assert_eq!(c.cannot_tell, Some(CannotTell::TooUncertain), "{c:?}");
        assert!(c.arc_std_m > 0.05, "{c:?}");
        // Not finite: no estimate.
        assert!(locate_contact([f64::NAN; 3], f, 0.0, b, quiet(), 0.005, 0.02).is_none());
    }
}
