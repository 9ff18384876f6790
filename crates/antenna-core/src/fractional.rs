//! The fractional-order phase-lag operator of the outer loop and its discretisations.
//!
//! The operator (eq. 6 of the paper) is `C(s) = gain ((1 + Tz s) / (1 + Tp s))^alpha`, with
//! `gain = Kc^alpha`, `Tz = T`, `Tp = T f`; eq. (7) is its limit `Tz = 0`:
//! `rho (sqrt(1 + eta^2) / (1 + eta s / omega_c))^alpha`, and eq. (8) is
//! `2.16 / (1 + 0.14 s)^0.55`.
//!
//! No finite filter realises it exactly; two discretisations are offered, each able to report
//! its frequency-response error against the exact operator over a band:
//! - [`Discretisation::GrunwaldLetnikov`]: the binomial (power-series) expansion of the operator
//!   with s replaced by a generating function in z^-1, truncated to a short memory (an FIR
//!   filter). With the backward difference this is the classic Gruenwald-Letnikov scheme;
//!   with Tustin's generating function the phase stays exact up to the frequency warping.
//! - [`Discretisation::Oustaloup`]: Oustaloup's recursive distribution of real poles and zeros
//!   approximating s^beta over a band, shifted to (s + 1/tau)^beta for each factor
//!   (1 + tau s)^beta, then discretised factor by factor with Tustin (second-order sections).

use std::f64::consts::PI;

use nalgebra::Complex;

use crate::lti::{LtiError, SecondOrderSections};
use crate::numeric::dot;

/// Why an operator or its discretisation was refused, with the values that were.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FractionalError {
    #[error("fractional-order operator: gain must be positive, got {gain}")]
    Gain { gain: f64 },
    #[error("fractional-order operator: order must be in (0, 2], got {order}")]
    Order { order: f64 },
    #[error(
        "fractional-order operator: pole time constant must be positive, got \
         {pole_time_constant_s}"
    )]
    PoleTimeConstant { pole_time_constant_s: f64 },
    #[error(
        "fractional-order operator: zero time constant must be in [0, {pole_time_constant_s}] \
         (a lag, f >= 1), got {zero_time_constant_s}"
    )]
    ZeroTimeConstant {
        zero_time_constant_s: f64,
        pole_time_constant_s: f64,
    },
    #[error("fractional-order operator: f must be >= 1, got {f}")]
    LagRatio { f: f64 },
    #[error("fractional-order operator: Kc must be positive, got {kc}")]
    Kc { kc: f64 },
    #[error("fractional-order operator: eta and omega_c must be positive, got {eta} and {omega_c}")]
    Eq7 { eta: f64, omega_c: f64 },
    #[error("fractional-order operator: sample time must be positive, got {sample_time_s}")]
    SampleTime { sample_time_s: f64 },
    #[error("fractional-order operator: memory must be 2..=100000 samples, got {memory}")]
    Memory { memory: usize },
    #[error(
        "fractional-order operator: Oustaloup band must satisfy 0 < low < high, got \
         [{band_low_rad_s}, {band_high_rad_s}]"
    )]
    OustaloupBand {
        band_low_rad_s: f64,
        band_high_rad_s: f64,
    },
    #[error("fractional-order operator: Oustaloup order must be 1..=20, got {order}")]
    OustaloupOrder { order: usize },
    /// The sections of a discretisation could not be built.
    #[error("fractional-order operator: {0}")]
    Lti(#[from] LtiError),
}

/// `gain ((1 + zero_time_constant_s s) / (1 + pole_time_constant_s s))^order`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FractionalLag {
    pub gain: f64,
    pub zero_time_constant_s: f64,
    pub pole_time_constant_s: f64,
    pub order: f64,
}

impl FractionalLag {
    pub fn new(
        gain: f64,
        zero_time_constant_s: f64,
        pole_time_constant_s: f64,
        order: f64,
    ) -> Result<Self, FractionalError> {
        if !(gain.is_finite() && gain > 0.0) {
            return Err(FractionalError::Gain { gain });
        }
        if !(order.is_finite() && order > 0.0 && order <= 2.0) {
            return Err(FractionalError::Order { order });
        }
        if !(pole_time_constant_s.is_finite() && pole_time_constant_s > 0.0) {
            return Err(FractionalError::PoleTimeConstant {
                pole_time_constant_s,
            });
        }
        if !(zero_time_constant_s.is_finite()
            && (0.0..=pole_time_constant_s).contains(&zero_time_constant_s))
        {
            return Err(FractionalError::ZeroTimeConstant {
                zero_time_constant_s,
                pole_time_constant_s,
            });
        }
        Ok(Self {
            gain,
            zero_time_constant_s,
            pole_time_constant_s,
            order,
        })
    }

    /// Eq. (6): (Kc (1 + T s) / (1 + T f s))^alpha.
    pub fn from_eq6(kc: f64, t: f64, f: f64, alpha: f64) -> Result<Self, FractionalError> {
        if !(f.is_finite() && f >= 1.0) {
            return Err(FractionalError::LagRatio { f });
        }
        if !(kc.is_finite() && kc > 0.0) {
            return Err(FractionalError::Kc { kc });
        }
        Self::new(kc.powf(alpha), t, t * f, alpha)
    }

    /// Eq. (7): rho (sqrt(1 + eta^2) / (1 + eta s / omega_c))^alpha.
    pub fn from_eq7(rho: f64, eta: f64, omega_c: f64, alpha: f64) -> Result<Self, FractionalError> {
        if !(eta.is_finite() && eta > 0.0 && omega_c.is_finite() && omega_c > 0.0) {
            return Err(FractionalError::Eq7 { eta, omega_c });
        }
        Self::new(
            rho * (1.0 + eta * eta).powf(alpha / 2.0),
            0.0,
            eta / omega_c,
            alpha,
        )
    }

    /// The paper's controller, eq. (8): 2.16 / (1 + 0.14 s)^0.55.
    pub fn paper_eq8() -> Self {
        Self {
            gain: 2.16,
            zero_time_constant_s: 0.0,
            pole_time_constant_s: 0.14,
            order: 0.55,
        }
    }

    /// (rho, eta) of eq. (7) for a crossover omega_c (only for Tz = 0).
    pub fn eq7_parameters(&self, omega_c: f64) -> Option<(f64, f64)> {
        (self.zero_time_constant_s == 0.0).then(|| {
            let eta = self.pole_time_constant_s * omega_c;
            (self.gain / (1.0 + eta * eta).powf(self.order / 2.0), eta)
        })
    }

    /// C(s) at a point of the right half plane or the imaginary axis (principal branch).
    pub fn evaluate(&self, s: Complex<f64>) -> Complex<f64> {
        let ratio = (Complex::new(1.0, 0.0) + s * self.zero_time_constant_s)
            / (Complex::new(1.0, 0.0) + s * self.pole_time_constant_s);
        ratio.powf(self.order) * self.gain
    }

    /// The exact response C(j omega).
    pub fn frequency_response(&self, omega_rad_s: f64) -> Complex<f64> {
        self.evaluate(Complex::new(0.0, omega_rad_s))
    }

    /// A real-time filter that approximates the operator at `sample_time_s`.
    pub fn discretise(
        &self,
        method: Discretisation,
        sample_time_s: f64,
    ) -> Result<FractionalFilter, FractionalError> {
        if !(sample_time_s.is_finite() && sample_time_s > 0.0) {
            return Err(FractionalError::SampleTime { sample_time_s });
        }
        let form = match method {
            Discretisation::GrunwaldLetnikov { memory, generating } => {
                if !(2..=100_000).contains(&memory) {
                    return Err(FractionalError::Memory { memory });
                }
                Form::Fir(Fir::new(self.binomial_series(
                    memory,
                    generating,
                    sample_time_s,
                )))
            }
            Discretisation::Oustaloup {
                band_low_rad_s,
                band_high_rad_s,
                order,
            } => {
                if !(band_low_rad_s > 0.0
                    && band_high_rad_s > band_low_rad_s
                    && band_high_rad_s.is_finite())
                {
                    return Err(FractionalError::OustaloupBand {
                        band_low_rad_s,
                        band_high_rad_s,
                    });
                }
                if !(1..=20).contains(&order) {
                    return Err(FractionalError::OustaloupOrder { order });
                }
                Form::Sections(self.oustaloup(
                    band_low_rad_s,
                    band_high_rad_s,
                    order,
                    sample_time_s,
                )?)
            }
        };
        Ok(FractionalFilter {
            operator: *self,
            method,
            sample_time_s,
            form,
        })
    }

    /// Impulse response of the operator with s replaced by the generating function, truncated
    /// to `memory` terms and scaled so that its sum equals the exact DC gain.
    fn binomial_series(&self, memory: usize, generating: Generating, ts: f64) -> Vec<f64> {
        // (1 + tau s)^beta as a series in z^-1:
        // backward difference: ((ts + tau)/ts)^beta (1 - c z^-1)^beta, c = tau / (ts + tau);
        // Tustin: (1 + a)^beta (1 - c z^-1)^beta (1 + z^-1)^-beta, a = 2 tau / ts,
        // c = (a - 1)/(a + 1).
        let factor = |tau: f64, beta: f64| -> (f64, Vec<f64>) {
            match generating {
                Generating::BackwardDifference => {
                    let c = tau / (ts + tau);
                    (((ts + tau) / ts).powf(beta), power_series(c, beta, memory))
                }
                Generating::Tustin => {
                    let a = 2.0 * tau / ts;
                    let c = (a - 1.0) / (a + 1.0);
                    let k = (1.0 + a).powf(beta);
                    (
                        k,
                        convolve(
                            &power_series(c, beta, memory),
                            &power_series(-1.0, -beta, memory),
                            memory,
                        ),
                    )
                }
            }
        };
        let (k_pole, pole) = factor(self.pole_time_constant_s, -self.order);
        let (k_zero, mut series) = if self.zero_time_constant_s > 0.0 {
            let (k, zero) = factor(self.zero_time_constant_s, self.order);
            (k, convolve(&zero, &pole, memory))
        } else {
            (1.0, pole)
        };
        let k = self.gain * k_pole * k_zero;
        for x in &mut series {
            *x *= k;
        }
        // Short memory loses the tail of the impulse response; restore the DC gain.
        let sum: f64 = series.iter().sum();
        let dc = self.gain;
        for x in &mut series {
            *x *= dc / sum;
        }
        series
    }

    fn oustaloup(
        &self,
        low: f64,
        high: f64,
        n: usize,
        ts: f64,
    ) -> Result<SecondOrderSections, FractionalError> {
        let mut zeros_s = Vec::new();
        let mut poles_s = Vec::new();
        let mut gain = self.gain;
        let mut factor = |tau: f64, beta: f64| {
            // Integer part exactly, fractional part in [-0.5, 0.5] by Oustaloup.
            let whole = beta.round();
            let frac = beta - whole;
            let b = 1.0 / tau;
            gain *= tau.powf(beta);
            for _ in 0..whole.abs() as usize {
                if whole > 0.0 {
                    zeros_s.push(b);
                } else {
                    poles_s.push(b);
                }
            }
            if frac.abs() > 1e-12 {
                let span = high / low;
                let count = (2 * n + 1) as f64;
                gain *= high.powf(frac);
                for k in -(n as i64)..=(n as i64) {
                    let kk = k as f64 + n as f64;
                    let zero = low * span.powf((kk + 0.5 * (1.0 - frac)) / count);
                    let pole = low * span.powf((kk + 0.5 * (1.0 + frac)) / count);
                    // s^frac ~ high^frac prod (s + zero)/(s + pole); shifted by b.
                    zeros_s.push(b + zero);
                    poles_s.push(b + pole);
                }
            }
        };
        factor(self.pole_time_constant_s, -self.order);
        if self.zero_time_constant_s > 0.0 {
            factor(self.zero_time_constant_s, self.order);
        }
        // Balance the counts with factors that are 1 (a zero and a pole at the same place
        // would cancel; a proper model needs as many zeros as poles for Tustin).
        while zeros_s.len() < poles_s.len() {
            zeros_s.push(f64::INFINITY);
        }
        while poles_s.len() < zeros_s.len() {
            poles_s.push(f64::INFINITY);
        }
        // Continuous factors (s + z)/(s + p) with the gain written as prod over factors of
        // (s + z)/(s + p) -> Tustin: ((k + z)/(k + p)) (zd - (k - z)/(k + z))/(zd - (k - p)/(k + p)).
        let k = 2.0 / ts;
        let mut zd = Vec::with_capacity(zeros_s.len());
        let mut pd = Vec::with_capacity(poles_s.len());
        for (&z, &p) in zeros_s.iter().zip(&poles_s) {
            let (gz, rz) = tustin_root(z, k);
            let (gp, rp) = tustin_root(p, k);
            gain *= gz / gp;
            zd.push(rz);
            pd.push(rp);
        }
        let mut sections = SecondOrderSections::from_first_order(gain, &zd, &pd, ts)?;
        // Oustaloup's gain high^beta is exact only at the band's geometric centre; set the DC
        // gain (where the operator equals `gain`) exactly instead.
        sections.gain *= self.gain / sections.frequency_response(0.0).re;
        Ok(sections)
    }
}

/// Tustin image of a factor (s + r): (k + r)(zd - (k - r)/(k + r)) / (zd + 1); for r = inf the
/// factor stands for a constant, kept as (zd + 1)/(zd + 1) up to the gain 1.
fn tustin_root(r: f64, k: f64) -> (f64, f64) {
    if r.is_infinite() {
        (1.0, -1.0)
    } else {
        (k + r, (k - r) / (k + r))
    }
}

/// Coefficients of (1 - c x)^beta up to x^(n-1).
fn power_series(c: f64, beta: f64, n: usize) -> Vec<f64> {
    let mut w = Vec::with_capacity(n);
    w.push(1.0);
    for k in 1..n {
        let prev = w[k - 1];
        w.push(prev * c * (k as f64 - 1.0 - beta) / k as f64);
    }
    w
}

fn convolve(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| (0..=k).map(|i| a[i] * b[k - i]).sum())
        .collect()
}

/// The generating function that replaces s in the binomial series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Generating {
    /// s = (1 - z^-1)/Ts: the classic Gruenwald-Letnikov scheme; its phase lags by about
    /// order * omega Ts / 2 at high frequencies.
    BackwardDifference,
    /// s = (2/Ts)(1 - z^-1)/(1 + z^-1).
    Tustin,
}

/// How to realise the operator in discrete time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Discretisation {
    /// Truncated binomial series (FIR) of `memory` samples.
    GrunwaldLetnikov {
        memory: usize,
        generating: Generating,
    },
    /// Oustaloup's recursive approximation with 2 `order` + 1 pole-zero pairs per fractional
    /// factor over [band_low, band_high] (rad/s), then Tustin.
    Oustaloup {
        band_low_rad_s: f64,
        band_high_rad_s: f64,
        order: usize,
    },
}

impl Discretisation {
    /// Short-memory Gruenwald-Letnikov with Tustin's generating function, 1 s of memory.
    pub const GRUNWALD_LETNIKOV: Self = Self::GrunwaldLetnikov {
        memory: 1000,
        generating: Generating::Tustin,
    };
    /// Oustaloup, 9 pole-zero pairs over 0.1 rad/s to 10^5 rad/s: on eq. (8) within 0.12 dB
    /// and 0.3 degrees from 0.1 to 300 rad/s (most of the magnitude error is Tustin's frequency
    /// warping, 0.04 dB at 300 rad/s). Narrower bands leave the shifted arguments
    /// 1/tau + j omega near the band's edges, where Oustaloup's ripple grows.
    pub const OUSTALOUP: Self = Self::Oustaloup {
        band_low_rad_s: 0.1,
        band_high_rad_s: 1e5,
        order: 4,
    };
}

/// The realisation of a discretised operator.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
enum Form {
    Fir(Fir),
    Sections(SecondOrderSections),
}

/// A finite impulse response filter over a doubled ring buffer, so that the history is always
/// one contiguous slice (newest first) for the dot product.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Fir {
    taps: Vec<f64>,
    history: Vec<f64>,
    head: usize,
}

impl Fir {
    fn new(taps: Vec<f64>) -> Self {
        let n = taps.len();
        Self {
            taps,
            history: vec![0.0; 2 * n],
            head: 0,
        }
    }
    #[inline]
    fn step(&mut self, u: f64) -> f64 {
        let n = self.taps.len();
        self.head = if self.head == 0 { n - 1 } else { self.head - 1 };
        self.history[self.head] = u;
        self.history[self.head + n] = u;
        dot(&self.taps, &self.history[self.head..self.head + n])
    }
    fn fill(&mut self, u: f64) {
        self.history.fill(u);
    }
    fn frequency_response(&self, omega_rad_s: f64, ts: f64) -> Complex<f64> {
        let step = Complex::from_polar(1.0, -omega_rad_s * ts);
        let mut z = Complex::new(1.0, 0.0);
        let mut acc = Complex::new(0.0, 0.0);
        for &t in &self.taps {
            acc += z * t;
            z *= step;
        }
        acc
    }
}

/// A discretised fractional-order operator, ready for real time: `step` neither allocates nor
/// branches on the data.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FractionalFilter {
    operator: FractionalLag,
    method: Discretisation,
    sample_time_s: f64,
    form: Form,
}

/// Worst deviation of a discretisation from the exact operator over a band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscretisationError {
    pub band_low_rad_s: f64,
    pub band_high_rad_s: f64,
    pub max_magnitude_db: f64,
    pub max_phase_deg: f64,
}

impl FractionalFilter {
    pub fn operator(&self) -> &FractionalLag {
        &self.operator
    }
    pub fn method(&self) -> Discretisation {
        self.method
    }
    pub fn sample_time_s(&self) -> f64 {
        self.sample_time_s
    }

    #[inline]
    pub fn step(&mut self, u: f64) -> f64 {
        match &mut self.form {
            Form::Fir(f) => f.step(u),
            Form::Sections(s) => s.step(u),
        }
    }

    pub fn reset(&mut self) {
        self.settle_to(0.0);
    }

    /// Start at the steady state of a constant input.
    pub fn settle_to(&mut self, u: f64) {
        match &mut self.form {
            Form::Fir(f) => f.fill(u),
            Form::Sections(s) => s.settle_to(u),
        }
    }

    /// The filter's coefficients: FIR taps (newest sample first), or second-order sections
    /// as (gain, [b0, b1, b2, a1, a2] per section).
    pub fn coefficients(&self) -> (Vec<f64>, f64, Vec<[f64; 5]>) {
        match &self.form {
            Form::Fir(f) => (f.taps.clone(), 1.0, Vec::new()),
            Form::Sections(s) => (Vec::new(), s.gain, s.coefficients()),
        }
    }

    /// Multiply-adds per sample, a machine-independent cost.
    pub fn multiply_adds_per_sample(&self) -> usize {
        match &self.form {
            Form::Fir(f) => f.taps.len(),
            Form::Sections(s) => 1 + 5 * s.sections.len(),
        }
    }

    pub fn frequency_response(&self, omega_rad_s: f64) -> Complex<f64> {
        match &self.form {
            Form::Fir(f) => f.frequency_response(omega_rad_s, self.sample_time_s),
            Form::Sections(s) => s.frequency_response(omega_rad_s),
        }
    }

    /// Worst magnitude (dB) and phase (degrees) error against the exact operator on a
    /// logarithmic grid of `points` frequencies over [low, high] rad/s (high below Nyquist).
    pub fn error_over_band(&self, low: f64, high: f64, points: usize) -> DiscretisationError {
        let nyquist = PI / self.sample_time_s;
        let high = high.min(nyquist * 0.999);
        let mut out = DiscretisationError {
            band_low_rad_s: low,
            band_high_rad_s: high,
            max_magnitude_db: 0.0,
            max_phase_deg: 0.0,
        };
        let points = points.max(2);
        for i in 0..points {
            let w = low * (high / low).powf(i as f64 / (points - 1) as f64);
            let ratio = self.frequency_response(w) / self.operator.frequency_response(w);
            out.max_magnitude_db = out
                .max_magnitude_db
                .max((20.0 * ratio.norm().log10()).abs());
            out.max_phase_deg = out.max_phase_deg.max(ratio.arg().to_degrees().abs());
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TS: f64 = 1e-3;

    #[test]
    fn eq7_and_eq8_are_the_same_operator() {
        let r = FractionalLag::paper_eq8();
        let wc = 13.35;
        let (rho, eta) = r.eq7_parameters(wc).unwrap();
        let again = FractionalLag::from_eq7(rho, eta, wc, 0.55).unwrap();
        for w in [0.1, 5.0, 13.35, 100.0, 1000.0] {
            let (a, b) = (r.frequency_response(w), again.frequency_response(w));
            assert!((a - b).norm() < 1e-12 * a.norm());
        }
        // At the crossover the gain of eq. (7) is rho and its phase -alpha atan(eta).
        let c = r.frequency_response(wc);
        assert!((c.norm() - rho).abs() < 1e-12);
        assert!((c.arg() + 0.55 * eta.atan()).abs() < 1e-12);
        // With alpha = 1 eq. (6) is the ordinary lag Kc (1 + T s)/(1 + T f s).
        let lag = FractionalLag::from_eq6(2.0, 0.1, 5.0, 1.0).unwrap();
        let w = 7.0;
        let exact = Complex::new(1.0, w * 0.1) / Complex::new(1.0, w * 0.5) * 2.0;
        assert!((lag.frequency_response(w) - exact).norm() < 1e-12);
    }

    #[test]
    fn both_discretisations_of_eq8_meet_the_band_from_0p1_to_300_rad_s() {
        let r = FractionalLag::paper_eq8();
        for method in [Discretisation::GRUNWALD_LETNIKOV, Discretisation::OUSTALOUP] {
            let f = r.discretise(method, TS).unwrap();
            let e = f.error_over_band(0.1, 300.0, 400);
            assert!(
                e.max_magnitude_db < 0.2 && e.max_phase_deg < 2.0,
                "{method:?}: {e:?}"
            );
        }
    }

    #[test]
    fn classic_gruenwald_letnikov_lags_by_its_half_sample() {
        // The backward difference s = (1 - z^-1)/Ts has phase -omega Ts / 2 relative to j omega;
        // at high frequency (1 + tau s)^-alpha inherits about alpha times it.
        let r = FractionalLag::paper_eq8();
        let f = r
            .discretise(
                Discretisation::GrunwaldLetnikov {
                    memory: 1000,
                    generating: Generating::BackwardDifference,
                },
                TS,
            )
            .unwrap();
        let w: f64 = 300.0;
        let ratio = f.frequency_response(w) / r.frequency_response(w);
        let expected = 0.55 * w * TS / 2.0;
        assert!(
            (ratio.arg() - expected).abs() < 0.2 * expected,
            "{}",
            ratio.arg()
        );
        let e = f.error_over_band(0.1, 100.0, 200);
        assert!(e.max_phase_deg < 2.0, "{e:?}");
    }

    #[test]
    fn the_filters_step_as_their_frequency_response_says() {
        // A sine through the filter settles to |C| and arg C of its response.
        let r = FractionalLag::paper_eq8();
        for method in [Discretisation::GRUNWALD_LETNIKOV, Discretisation::OUSTALOUP] {
            let mut f = r.discretise(method, TS).unwrap();
            let w: f64 = 40.0;
            let h = f.frequency_response(w);
            let n = 6000;
            let mut max_err: f64 = 0.0;
            for k in 0..n {
                let t = k as f64 * TS;
                let y = f.step((w * t).sin());
                if k > 4000 {
                    max_err = max_err.max((y - h.norm() * (w * t + h.arg()).sin()).abs());
                }
            }
            assert!(max_err < 1e-3 * h.norm(), "{method:?}: {max_err}");
        }
    }

    #[test]
    fn settled_filters_output_the_dc_gain() {
        let r = FractionalLag::paper_eq8();
        for method in [Discretisation::GRUNWALD_LETNIKOV, Discretisation::OUSTALOUP] {
            let mut f = r.discretise(method, TS).unwrap();
            f.settle_to(0.01);
            for _ in 0..10 {
                assert!((f.step(0.01) - 0.0216).abs() < 1e-9, "{method:?}");
            }
        }
    }

    #[test]
    fn a_lead_lag_with_both_factors_is_approximated_too() {
        let c = FractionalLag::from_eq6(1.5, 0.02, 8.0, 0.7).unwrap();
        for method in [Discretisation::GRUNWALD_LETNIKOV, Discretisation::OUSTALOUP] {
            let e = c
                .discretise(method, TS)
                .unwrap()
                .error_over_band(0.1, 300.0, 300);
            assert!(
                e.max_magnitude_db < 0.2 && e.max_phase_deg < 2.0,
                "{method:?} {e:?}"
            );
        }
    }

    #[test]
    fn bad_parameters_are_refused() {
        assert_eq!(
            FractionalLag::new(-1.0, 0.0, 0.1, 0.5),
            Err(FractionalError::Gain { gain: -1.0 })
        );
        assert_eq!(
            FractionalLag::new(1.0, 0.0, 0.1, 2.5),
            Err(FractionalError::Order { order: 2.5 })
        );
        assert_eq!(
            FractionalLag::new(1.0, 0.2, 0.1, 0.5),
            Err(FractionalError::ZeroTimeConstant {
                zero_time_constant_s: 0.2,
                pole_time_constant_s: 0.1
            })
        );
        assert!(matches!(
            FractionalLag::new(1.0, 0.0, f64::NAN, 0.5),
            Err(FractionalError::PoleTimeConstant { .. })
        ));
        let r = FractionalLag::paper_eq8();
        assert!(matches!(
            r.discretise(Discretisation::OUSTALOUP, 0.0),
            Err(FractionalError::SampleTime { .. })
        ));
        assert!(matches!(
            r.discretise(
                Discretisation::GrunwaldLetnikov {
                    memory: 1,
                    generating: Generating::Tustin
                },
                TS
            ),
            Err(FractionalError::Memory { memory: 1 })
        ));
        let e = r
            .discretise(
                Discretisation::Oustaloup {
                    band_low_rad_s: 10.0,
                    band_high_rad_s: 1.0,
                    order: 2,
                },
                TS,
            )
            .unwrap_err();
        assert!(matches!(e, FractionalError::OustaloupBand { .. }), "{e}");
        assert!(
            e.to_string().starts_with("fractional-order operator: "),
            "{e}"
        );
    }
}
