//! Linear time-invariant building blocks: transfer functions and state-space models, continuous
//! or discrete, their Tustin and zero-order-hold discretisations, and cascades of second-order
//! sections for real-time filtering.
//!
//! Conventions follow python-control and SciPy so that a model printed here can be pasted
//! there: polynomials list their coefficients from the highest power down; a model with
//! `sample_time_s = None` is continuous (in s), otherwise discrete (in z). Every model reports
//! its own frequency response, so any controller built from these blocks can be checked against
//! its continuous design.
//!
//! Design-time objects (`TransferFunction`, `StateSpace`) may allocate; the real-time
//! [`SecondOrderSections`] allocates only when built and never in `step`.

use std::fmt;

use nalgebra::{Complex, DMatrix, DVector};

/// Complex numbers as the models' responses use them.
pub type Complex64 = Complex<f64>;

use crate::filters::Biquad;

/// The highest degree of a model's polynomials.
pub const MAX_DEGREE: usize = 64;

/// The largest 1-norm of `[A B] Ts` [`StateSpace::zoh`] takes (see there).
const MAX_EXP_NORM: f64 = 1e30;

/// Why a model could not be built or transformed, with the values that were refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LtiError {
    #[error("LTI model: coefficients must be finite")]
    NonFiniteCoefficients,
    #[error("LTI model: the denominator is zero")]
    ZeroDenominator,
    /// Past this degree a polynomial's coefficients are lost to rounding (and the work of a
    /// discretisation, quadratic in it, becomes a hang).
    #[error("LTI model: degree {degree} exceeds the {max} a model in doubles keeps")]
    Degree { degree: usize, max: usize },
    #[error(
        "LTI model: improper: numerator degree {numerator_degree} exceeds denominator degree \
         {denominator_degree}"
    )]
    Improper {
        numerator_degree: usize,
        denominator_degree: usize,
    },
    #[error("LTI model: sample time must be positive, got {sample_time_s}")]
    SampleTime { sample_time_s: f64 },
    #[error(
        "LTI model: series connection of models with different sample times, {left:?} and \
         {right:?}"
    )]
    SampleTimeMismatch {
        left: Option<f64>,
        right: Option<f64>,
    },
    /// `operation` names the discretisation that was asked of a discrete model.
    #[error("LTI model: {operation}: the model is already discrete")]
    AlreadyDiscrete { operation: &'static str },
    /// `operation` names what needs a discrete model.
    #[error("LTI model: {operation} needs a discrete model")]
    NotDiscrete { operation: &'static str },
    #[error(
        "LTI model: prewarp frequency {prewarp_rad_s} is outside (0, pi/Ts), Ts = {sample_time_s}"
    )]
    PrewarpFrequency {
        prewarp_rad_s: f64,
        sample_time_s: f64,
    },
    #[error(
        "LTI model: inconsistent sizes: A {}x{}, B {}x{}, C {}x{}, D {}x{}",
        .a[0], .a[1], .b[0], .b[1], .c[0], .c[1], .d[0], .d[1]
    )]
    InconsistentSizes {
        a: [usize; 2],
        b: [usize; 2],
        c: [usize; 2],
        d: [usize; 2],
    },
    #[error("LTI model: matrices must be finite")]
    NonFiniteMatrices,
    #[error(
        "LTI model: zoh: the step Ts = {sample_time_s} s is too long for this model (|[A B] Ts| \
         is {norm:e}; the matrix exponential takes at most 1e30)"
    )]
    StepOverflows { sample_time_s: f64, norm: f64 },
    #[error(
        "LTI model: tustin: I - A Ts/2 is singular (a pole at 2/Ts = {})",
        2.0 / .sample_time_s
    )]
    SingularTustin { sample_time_s: f64 },
    #[error(
        "LTI model: to_transfer_function needs a single-input single-output model, got \
         {inputs} inputs and {outputs} outputs"
    )]
    NotSiso { inputs: usize, outputs: usize },
    #[error(
        "LTI model: from_first_order needs as many zeros as poles, got {zeros} zeros and \
         {poles} poles"
    )]
    FactorCounts { zeros: usize, poles: usize },
    #[error("LTI model: zeros, poles and gain must be finite")]
    NonFiniteFactors,
}

/// Polynomial helpers (coefficients from the highest power down).
pub mod poly {
    use nalgebra::{Complex, DMatrix};

    /// p(x) at a complex point (Horner).
    pub fn eval(p: &[f64], x: Complex<f64>) -> Complex<f64> {
        p.iter().fold(Complex::new(0.0, 0.0), |acc, &c| acc * x + c)
    }

    pub fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
        if a.is_empty() || b.is_empty() {
            return Vec::new();
        }
        let mut out = vec![0.0; a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                out[i + j] += x * y;
            }
        }
        out
    }

    pub fn add(a: &[f64], b: &[f64]) -> Vec<f64> {
        let n = a.len().max(b.len());
        let mut out = vec![0.0; n];
        for (i, x) in a.iter().rev().enumerate() {
            out[n - 1 - i] += x;
        }
        for (i, x) in b.iter().rev().enumerate() {
            out[n - 1 - i] += x;
        }
        out
    }

    pub fn scale(a: &[f64], k: f64) -> Vec<f64> {
        a.iter().map(|x| x * k).collect()
    }

    /// p(x)^n.
    pub fn pow(p: &[f64], n: usize) -> Vec<f64> {
        (0..n).fold(vec![1.0], |acc, _| mul(&acc, p))
    }

    /// Drop leading zeros (keeps at least one coefficient).
    pub fn trim(p: &[f64]) -> Vec<f64> {
        let first = p
            .iter()
            .position(|&c| c != 0.0)
            .unwrap_or(p.len().saturating_sub(1));
        if p.is_empty() {
            vec![0.0]
        } else {
            p[first..].to_vec()
        }
    }

    /// The monic polynomial with the given roots; complex roots must come in conjugate pairs
    /// (the imaginary parts left by rounding are dropped).
    pub fn from_roots(roots: &[Complex<f64>]) -> Vec<f64> {
        let mut c = vec![Complex::new(1.0, 0.0)];
        for r in roots {
            let mut next = vec![Complex::new(0.0, 0.0); c.len() + 1];
            for (i, ci) in c.iter().enumerate() {
                next[i] += ci;
                next[i + 1] -= ci * r;
            }
            c = next;
        }
        c.iter().map(|x| x.re).collect()
    }

    /// Roots as the eigenvalues of the companion matrix.
    pub fn roots(p: &[f64]) -> Vec<Complex<f64>> {
        let p = trim(p);
        let n = p.len() - 1;
        if n == 0 {
            return Vec::new();
        }
        let mut companion = DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            companion[(0, j)] = -p[j + 1] / p[0];
        }
        for i in 1..n {
            companion[(i, i - 1)] = 1.0;
        }
        companion.complex_eigenvalues().iter().copied().collect()
    }
}

/// A SISO transfer function num/den, continuous (`sample_time_s = None`, in s) or discrete
/// (in z).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TransferFunction {
    pub num: Vec<f64>,
    pub den: Vec<f64>,
    pub sample_time_s: Option<f64>,
}

impl TransferFunction {
    pub fn new(num: &[f64], den: &[f64], sample_time_s: Option<f64>) -> Result<Self, LtiError> {
        if num.iter().chain(den).any(|c| !c.is_finite()) {
            return Err(LtiError::NonFiniteCoefficients);
        }
        let (num, den) = (poly::trim(num), poly::trim(den));
        let degree = num.len().max(den.len()).saturating_sub(1);
        if degree > MAX_DEGREE {
            return Err(LtiError::Degree {
                degree,
                max: MAX_DEGREE,
            });
        }
        if den.iter().all(|&c| c == 0.0) {
            return Err(LtiError::ZeroDenominator);
        }
        if num.len() > den.len() {
            return Err(LtiError::Improper {
                numerator_degree: num.len() - 1,
                denominator_degree: den.len() - 1,
            });
        }
        if let Some(ts) = sample_time_s
            && !(ts.is_finite() && ts > 0.0)
        {
            return Err(LtiError::SampleTime { sample_time_s: ts });
        }
        // Normalise to a monic denominator.
        let lead = den[0];
        Ok(Self {
            num: poly::scale(&num, 1.0 / lead),
            den: poly::scale(&den, 1.0 / lead),
            sample_time_s,
        })
    }

    pub fn continuous(num: &[f64], den: &[f64]) -> Result<Self, LtiError> {
        Self::new(num, den, None)
    }

    pub fn is_discrete(&self) -> bool {
        self.sample_time_s.is_some()
    }

    /// The response at angular frequency omega (rad/s): G(j omega), or G(e^{j omega Ts}).
    pub fn frequency_response(&self, omega_rad_s: f64) -> Complex<f64> {
        let x = match self.sample_time_s {
            None => Complex::new(0.0, omega_rad_s),
            Some(ts) => Complex::from_polar(1.0, omega_rad_s * ts),
        };
        poly::eval(&self.num, x) / poly::eval(&self.den, x)
    }

    /// The response at a complex point of the s- (or z-) plane.
    pub fn evaluate(&self, x: Complex<f64>) -> Complex<f64> {
        poly::eval(&self.num, x) / poly::eval(&self.den, x)
    }

    pub fn dc_gain(&self) -> f64 {
        let x = if self.is_discrete() { 1.0 } else { 0.0 };
        self.evaluate(Complex::new(x, 0.0)).re
    }

    pub fn poles(&self) -> Vec<Complex<f64>> {
        poly::roots(&self.den)
    }

    pub fn zeros(&self) -> Vec<Complex<f64>> {
        poly::roots(&self.num)
    }

    /// Series connection self * other.
    pub fn series(&self, other: &Self) -> Result<Self, LtiError> {
        if self.sample_time_s != other.sample_time_s {
            return Err(LtiError::SampleTimeMismatch {
                left: self.sample_time_s,
                right: other.sample_time_s,
            });
        }
        Self::new(
            &poly::mul(&self.num, &other.num),
            &poly::mul(&self.den, &other.den),
            self.sample_time_s,
        )
    }

    /// Tustin (bilinear) discretisation, s = (2/Ts)(z - 1)/(z + 1); with `prewarp_rad_s`, the
    /// response at that frequency is kept exact.
    pub fn tustin(&self, ts: f64, prewarp_rad_s: Option<f64>) -> Result<Self, LtiError> {
        if self.is_discrete() {
            return Err(LtiError::AlreadyDiscrete {
                operation: "tustin",
            });
        }
        if !(ts.is_finite() && ts > 0.0) {
            return Err(LtiError::SampleTime { sample_time_s: ts });
        }
        let k = match prewarp_rad_s {
            None => 2.0 / ts,
            Some(w) if w > 0.0 && w * ts < std::f64::consts::PI => w / (w * ts / 2.0).tan(),
            Some(w) => {
                return Err(LtiError::PrewarpFrequency {
                    prewarp_rad_s: w,
                    sample_time_s: ts,
                });
            }
        };
        // Substitute s = k (z - 1)/(z + 1) and multiply through by (z + 1)^n.
        let n = self.den.len() - 1;
        let substitute = |p: &[f64]| -> Vec<f64> {
            let deg = p.len() - 1;
            let mut out = vec![0.0; n + 1];
            for (i, &c) in p.iter().enumerate() {
                let power = deg - i; // s^power
                let term = poly::mul(
                    &poly::pow(&[k, -k], power),
                    &poly::pow(&[1.0, 1.0], n - power),
                );
                out = poly::add(&out, &poly::scale(&term, c));
            }
            out
        };
        Self::new(&substitute(&self.num), &substitute(&self.den), Some(ts))
    }

    /// Zero-order-hold discretisation (exact for piecewise-constant inputs), through the
    /// state-space model.
    pub fn zoh(&self, ts: f64) -> Result<Self, LtiError> {
        StateSpace::from_transfer_function(self)?
            .zoh(ts)?
            .to_transfer_function()
    }

    /// Second-order sections for real-time filtering (discrete models only).
    pub fn to_sos(&self) -> Result<SecondOrderSections, LtiError> {
        SecondOrderSections::from_transfer_function(self)
    }
}

impl fmt::Display for TransferFunction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let var = if self.is_discrete() { "z" } else { "s" };
        let show = |p: &[f64]| -> String {
            let deg = p.len() - 1;
            let terms: Vec<String> = p
                .iter()
                .enumerate()
                .filter(|(_, c)| **c != 0.0)
                .map(|(i, c)| match deg - i {
                    0 => format!("{c:.6}"),
                    1 => format!("{c:.6} {var}"),
                    e => format!("{c:.6} {var}^{e}"),
                })
                .collect();
            if terms.is_empty() {
                "0".into()
            } else {
                terms.join(" + ")
            }
        };
        write!(f, "({}) / ({})", show(&self.num), show(&self.den))?;
        if let Some(ts) = self.sample_time_s {
            write!(f, ", Ts = {ts} s")?;
        }
        Ok(())
    }
}

/// A state-space model x' = A x + B u, y = C x + D u (or x[k+1] = A x[k] + B u[k]).
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    pub sample_time_s: Option<f64>,
}

impl StateSpace {
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
        sample_time_s: Option<f64>,
    ) -> Result<Self, LtiError> {
        let n = a.nrows();
        if a.ncols() != n
            || b.nrows() != n
            || c.ncols() != n
            || d.nrows() != c.nrows()
            || d.ncols() != b.ncols()
        {
            return Err(LtiError::InconsistentSizes {
                a: [a.nrows(), a.ncols()],
                b: [b.nrows(), b.ncols()],
                c: [c.nrows(), c.ncols()],
                d: [d.nrows(), d.ncols()],
            });
        }
        if a.iter()
            .chain(&b)
            .chain(&c)
            .chain(&d)
            .any(|x| !x.is_finite())
        {
            return Err(LtiError::NonFiniteMatrices);
        }
        Ok(Self {
            a,
            b,
            c,
            d,
            sample_time_s,
        })
    }

    /// Controllable canonical realisation of a transfer function.
    pub fn from_transfer_function(tf: &TransferFunction) -> Result<Self, LtiError> {
        let n = tf.den.len() - 1;
        let mut num = vec![0.0; n + 1 - tf.num.len()];
        num.extend_from_slice(&tf.num);
        let d0 = num[0]; // den is monic
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, 1);
        let mut c = DMatrix::zeros(1, n);
        if n > 0 {
            for j in 0..n {
                a[(0, j)] = -tf.den[j + 1];
                c[(0, j)] = num[j + 1] - d0 * tf.den[j + 1];
            }
            for i in 1..n {
                a[(i, i - 1)] = 1.0;
            }
            b[(0, 0)] = 1.0;
        }
        Self::new(a, b, c, DMatrix::from_element(1, 1, d0), tf.sample_time_s)
    }

    pub fn states(&self) -> usize {
        self.a.nrows()
    }

    /// Zero-order-hold discretisation: exp([[A, B], [0, 0]] Ts).
    pub fn zoh(&self, ts: f64) -> Result<Self, LtiError> {
        if self.sample_time_s.is_some() {
            return Err(LtiError::AlreadyDiscrete { operation: "zoh" });
        }
        if !(ts.is_finite() && ts > 0.0) {
            return Err(LtiError::SampleTime { sample_time_s: ts });
        }
        let (n, m) = (self.states(), self.b.ncols());
        let mut big = DMatrix::zeros(n + m, n + m);
        big.view_mut((0, 0), (n, n)).copy_from(&(&self.a * ts));
        big.view_mut((0, n), (n, m)).copy_from(&(&self.b * ts));
        // nalgebra's scaling and squaring bounds the norm of the tenth power: past 1e30 that
        // overflows to infinity, and it then squares without end (log2 of infinity squarings).
        let norm = (0..big.ncols())
            .map(|j| big.column(j).iter().map(|x| x.abs()).sum::<f64>())
            .fold(0.0, f64::max);
        if norm.is_nan() || norm > MAX_EXP_NORM {
            return Err(LtiError::StepOverflows {
                sample_time_s: ts,
                norm,
            });
        }
        let e = big.exp();
        Self::new(
            e.view((0, 0), (n, n)).into_owned(),
            e.view((0, n), (n, m)).into_owned(),
            self.c.clone(),
            self.d.clone(),
            Some(ts),
        )
    }

    /// Tustin discretisation (no prewarping), in the realisation that keeps the states'
    /// meaning up to the factor (I - A Ts/2): Ad = (I - A T/2)^-1 (I + A T/2),
    /// Bd = (I - A T/2)^-1 B T, Cd = C (I - A T/2)^-1, Dd = D + C (I - A T/2)^-1 B T/2.
    pub fn tustin(&self, ts: f64) -> Result<Self, LtiError> {
        if self.sample_time_s.is_some() {
            return Err(LtiError::AlreadyDiscrete {
                operation: "tustin",
            });
        }
        let n = self.states();
        let eye = DMatrix::<f64>::identity(n, n);
        let Some(inv) = (&eye - &self.a * (ts / 2.0)).try_inverse() else {
            return Err(LtiError::SingularTustin { sample_time_s: ts });
        };
        let ad = &inv * (&eye + &self.a * (ts / 2.0));
        let bd = &inv * &self.b * ts;
        let cd = &self.c * &inv;
        let dd = &self.d + &cd * &self.b * (ts / 2.0);
        Self::new(ad, bd, cd, dd, Some(ts))
    }

    /// Frequency response matrix at omega (rad/s).
    pub fn frequency_response(&self, omega_rad_s: f64) -> DMatrix<Complex<f64>> {
        let x = match self.sample_time_s {
            None => Complex::new(0.0, omega_rad_s),
            Some(ts) => Complex::from_polar(1.0, omega_rad_s * ts),
        };
        let n = self.states();
        let cplx = |m: &DMatrix<f64>| m.map(|v| Complex::new(v, 0.0));
        let lhs = DMatrix::<Complex<f64>>::identity(n, n) * x - cplx(&self.a);
        let solved = lhs.lu().solve(&cplx(&self.b)).unwrap_or_else(|| {
            DMatrix::from_element(n, self.b.ncols(), Complex::new(f64::NAN, 0.0))
        });
        cplx(&self.c) * solved + cplx(&self.d)
    }

    /// The SISO transfer function (Faddeev-LeVerrier: characteristic polynomial and
    /// adjugate together, exact for the small models used here).
    pub fn to_transfer_function(&self) -> Result<TransferFunction, LtiError> {
        if self.b.ncols() != 1 || self.c.nrows() != 1 {
            return Err(LtiError::NotSiso {
                inputs: self.b.ncols(),
                outputs: self.c.nrows(),
            });
        }
        let n = self.states();
        let mut den = vec![1.0];
        // adj(xI - A) = sum_k M_k x^(n-1-k); M_0 = I, M_k = A M_{k-1} + c_k I.
        let mut m = DMatrix::<f64>::identity(n, n);
        let mut num = vec![0.0; n + 1];
        let d = self.d[(0, 0)];
        for k in 1..=n {
            num[k] = (&self.c * &m * &self.b)[(0, 0)];
            let am = &self.a * &m;
            let ck = -am.trace() / k as f64;
            den.push(ck);
            m = am + DMatrix::identity(n, n) * ck;
        }
        for (i, c) in den.iter().enumerate() {
            num[i] += d * c;
        }
        TransferFunction::new(&num, &den, self.sample_time_s)
    }

    /// Simulate a discrete model from rest for a sequence of (single) inputs.
    pub fn simulate(&self, inputs: &[DVector<f64>]) -> Result<Vec<DVector<f64>>, LtiError> {
        if self.sample_time_s.is_none() {
            return Err(LtiError::NotDiscrete {
                operation: "simulate",
            });
        }
        let mut x = DVector::zeros(self.states());
        Ok(inputs
            .iter()
            .map(|u| {
                let y = &self.c * &x + &self.d * u;
                x = &self.a * &x + &self.b * u;
                y
            })
            .collect())
    }
}

/// A cascade of biquads with an overall gain: the real-time form of a discrete SISO model.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SecondOrderSections {
    pub gain: f64,
    pub sections: Vec<Biquad>,
    pub sample_time_s: f64,
}

impl SecondOrderSections {
    /// Factor a discrete transfer function into sections: conjugate pairs of poles (and of
    /// zeros) share a section, real ones are paired by size. Roots of an expanded polynomial
    /// near a multiple root are only found to about sqrt(eps); designs with clustered roots
    /// should build their sections from factors ([`Self::from_first_order`]).
    pub fn from_transfer_function(tf: &TransferFunction) -> Result<Self, LtiError> {
        let Some(ts) = tf.sample_time_s else {
            return Err(LtiError::NotDiscrete {
                operation: "the second-order-section form",
            });
        };
        let zeros = tf.zeros();
        let poles = tf.poles();
        let gain = tf.num.iter().find(|c| **c != 0.0).copied().unwrap_or(0.0);
        // In z^-1 form G = g z^-(n-m) prod(1 - z_i z^-1) / prod(1 - p_i z^-1): the numerator is
        // made of conjugate pairs of zeros, real zeros and (n - m) delays; linear factors are
        // paired two by two, so there are as many numerator groups as pole sections.
        let delays = poles.len() - zeros.len();
        let (zero_pairs, real_zeros) = split_roots(&zeros);
        let mut numerators: Vec<[f64; 3]> = zero_pairs.iter().map(|c| [1.0, c[0], c[1]]).collect();
        let mut linear: Vec<[f64; 2]> = real_zeros.iter().map(|r| [1.0, -r]).collect();
        linear.extend(std::iter::repeat_n([0.0, 1.0], delays));
        for pair in linear.chunks(2) {
            numerators.push(match pair {
                [a, b] => [a[0] * b[0], a[0] * b[1] + a[1] * b[0], a[1] * b[1]],
                [a] => [a[0], a[1], 0.0],
                _ => unreachable!(),
            });
        }
        let (pole_pairs, real_poles) = split_roots(&poles);
        let mut denominators: Vec<[f64; 2]> = pole_pairs;
        for pair in real_poles.chunks(2) {
            denominators.push(match pair {
                [a, b] => [-(a + b), a * b],
                [a] => [-a, 0.0],
                _ => unreachable!(),
            });
        }
        numerators.resize(denominators.len(), [1.0, 0.0, 0.0]);
        let sections = numerators
            .iter()
            .zip(&denominators)
            .map(|(b, a)| Biquad::new(*b, *a))
            .collect();
        Ok(Self {
            gain,
            sections,
            sample_time_s: ts,
        })
    }

    /// From first-order factors (z - zero_k)/(z - pole_k) and a gain, as a discretised
    /// zero-pole-gain model gives them; pairs consecutive factors into biquads.
    pub fn from_first_order(
        gain: f64,
        zeros: &[f64],
        poles: &[f64],
        sample_time_s: f64,
    ) -> Result<Self, LtiError> {
        if zeros.len() != poles.len() {
            return Err(LtiError::FactorCounts {
                zeros: zeros.len(),
                poles: poles.len(),
            });
        }
        if zeros.iter().chain(poles).any(|x| !x.is_finite()) || !gain.is_finite() {
            return Err(LtiError::NonFiniteFactors);
        }
        let sections = zeros
            .chunks(2)
            .zip(poles.chunks(2))
            .map(|(z, p)| {
                if z.len() == 2 {
                    Biquad::new(
                        [1.0, -(z[0] + z[1]), z[0] * z[1]],
                        [-(p[0] + p[1]), p[0] * p[1]],
                    )
                } else {
                    Biquad::new([1.0, -z[0], 0.0], [-p[0], 0.0])
                }
            })
            .collect();
        Ok(Self {
            gain,
            sections,
            sample_time_s,
        })
    }

    #[inline]
    pub fn step(&mut self, u: f64) -> f64 {
        let mut y = self.gain * u;
        for s in &mut self.sections {
            y = s.step(y);
        }
        y
    }

    pub fn reset(&mut self) {
        for s in &mut self.sections {
            s.reset();
        }
    }

    /// Set the internal states to the steady state of a constant input u (so a filter that
    /// starts in the middle of a run starts without a transient).
    pub fn settle_to(&mut self, u: f64) {
        let mut x = self.gain * u;
        for s in &mut self.sections {
            let dc = (s.b[0] + s.b[1] + s.b[2]) / (1.0 + s.a[0] + s.a[1]);
            let y = dc * x;
            // Direct form II transposed at rest: y = b0 u + s0, s0 = b1 u - a1 y + s1,
            // s1 = b2 u - a2 y.
            let s1 = s.b[2] * x - s.a[1] * y;
            let s0 = s.b[1] * x - s.a[0] * y + s1;
            s.set_state([s0, s1]);
            x = y;
        }
    }

    /// The biquads as [b0, b1, b2, a1, a2] (the gain apart).
    pub fn coefficients(&self) -> Vec<[f64; 5]> {
        self.sections
            .iter()
            .map(|q| [q.b[0], q.b[1], q.b[2], q.a[0], q.a[1]])
            .collect()
    }

    pub fn frequency_response(&self, omega_rad_s: f64) -> Complex<f64> {
        self.sections
            .iter()
            .fold(Complex::new(self.gain, 0.0), |acc, s| {
                let (mag, phase) = s.frequency_response(omega_rad_s, self.sample_time_s);
                acc * Complex::from_polar(mag, phase)
            })
    }
}

/// Split roots into conjugate pairs, as quadratic factors z^2 + c1 z + c0 given by [c1, c0],
/// and real roots (sorted by size, so that neighbours share a section).
fn split_roots(roots: &[Complex<f64>]) -> (Vec<[f64; 2]>, Vec<f64>) {
    const IMAG_TOL: f64 = 1e-9;
    let is_real = |r: &Complex<f64>| r.im.abs() <= IMAG_TOL * r.norm().max(1.0);
    let mut complex: Vec<Complex<f64>> = roots
        .iter()
        .filter(|r| !is_real(r) && r.im > 0.0)
        .copied()
        .collect();
    let mut real: Vec<f64> = roots.iter().filter(|r| is_real(r)).map(|r| r.re).collect();
    complex.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    real.sort_by(|a, b| b.abs().total_cmp(&a.abs()));
    let pairs = complex
        .iter()
        .map(|r| [-2.0 * r.re, r.norm_sqr()])
        .collect();
    (pairs, real)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + b.abs())
    }

    #[test]
    fn tustin_of_a_first_order_lag_is_the_bilinear_formula() {
        // 1/(1 + tau s) -> T (z + 1) / ((T + 2 tau) z + (T - 2 tau)).
        let (tau, ts) = (0.14, 1e-3);
        let g = TransferFunction::continuous(&[1.0], &[tau, 1.0]).unwrap();
        let d = g.tustin(ts, None).unwrap();
        let lead = ts + 2.0 * tau;
        assert!(close(d.num[0], ts / lead, 1e-12));
        assert!(close(d.num[1], ts / lead, 1e-12));
        assert!(close(d.den[1], (ts - 2.0 * tau) / lead, 1e-12));
        // Frequency warping: the discrete response at w equals the continuous one at
        // (2/T) tan(w T / 2).
        let w = 300.0;
        let warped = 2.0 / ts * (w * ts / 2.0).tan();
        let (hd, hc) = (d.frequency_response(w), g.frequency_response(warped));
        assert!((hd - hc).norm() < 1e-12);
    }

    #[test]
    fn prewarped_tustin_is_exact_at_the_prewarp_frequency() {
        let g = TransferFunction::continuous(&[1.0, 0.0, 0.0], &[1.0, 0.3, 269.0]).unwrap();
        let w = 1500.0;
        let d = g.tustin(1e-3, Some(w)).unwrap();
        assert!((d.frequency_response(w) - g.frequency_response(w)).norm() < 1e-9);
    }

    #[test]
    fn zoh_of_an_integrator_and_a_lag_match_their_closed_forms() {
        let ts = 1e-3;
        // 1/s -> Ts/(z - 1).
        let i = TransferFunction::continuous(&[1.0], &[1.0, 0.0])
            .unwrap()
            .zoh(ts)
            .unwrap();
        assert!(close(i.num[i.num.len() - 1], ts, 1e-12) && close(i.den[1], -1.0, 1e-12));
        // a/(s + a) -> (1 - e^{-a T}) / (z - e^{-a T}).
        let a = 60.0;
        let lag = TransferFunction::continuous(&[a], &[1.0, a])
            .unwrap()
            .zoh(ts)
            .unwrap();
        let p = (-a * ts).exp();
        assert!(close(lag.den[1], -p, 1e-12));
        assert!(close(lag.num[lag.num.len() - 1], 1.0 - p, 1e-10));
        // Second order 1/(1 + s/60)^2 keeps its DC gain and its double pole.
        let m = TransferFunction::continuous(&[3600.0], &[1.0, 120.0, 3600.0])
            .unwrap()
            .zoh(ts)
            .unwrap();
        assert!(close(m.dc_gain(), 1.0, 1e-10));
        for pole in m.poles() {
            assert!((pole - Complex::new(p, 0.0)).norm() < 1e-6);
        }
    }

    #[test]
    fn a_zoh_step_that_overflows_is_refused_and_a_long_finite_one_decays() {
        let lag = TransferFunction::continuous(&[3.0], &[1.0, 3.0]).unwrap();
        // e^{-3 Ts} underflows to zero: the lag settles within the step.
        let settled = lag.zoh(1e20).unwrap();
        assert!(settled.den[1].abs() < 1e-300 && close(settled.dc_gain(), 1.0, 1e-12));
        // Before, nalgebra squared without end: its tenth power of A Ts overflowed.
        for ts in [2.5e41, 1e308] {
            assert!(
                matches!(lag.zoh(ts), Err(LtiError::StepOverflows { sample_time_s, .. }) if sample_time_s == ts)
            );
        }
    }

    #[test]
    fn state_space_round_trip_keeps_the_response() {
        let g =
            TransferFunction::continuous(&[74.2, 8904.0, 267000.0], &[1.0, 235.08, 0.0]).unwrap();
        let ss = StateSpace::from_transfer_function(&g).unwrap();
        let back = ss.to_transfer_function().unwrap();
        for w in [0.5, 10.0, 100.0, 1e3] {
            let (a, b, c) = (
                g.frequency_response(w),
                back.frequency_response(w),
                ss.frequency_response(w)[(0, 0)],
            );
            assert!((a - b).norm() < 1e-9 * a.norm() && (a - c).norm() < 1e-9 * a.norm());
        }
        // Tustin through the state space equals Tustin of the transfer function.
        let (ts, w) = (1e-3, 42.0);
        let a = ss.tustin(ts).unwrap().frequency_response(w)[(0, 0)];
        let b = g.tustin(ts, None).unwrap().frequency_response(w);
        assert!((a - b).norm() < 1e-9 * b.norm());
    }

    #[test]
    fn sections_reproduce_the_transfer_function_and_its_impulse_response() {
        let g = TransferFunction::continuous(&[0.37, 0.0, 0.0], &[1.0, 0.3, 16.4 * 16.4 + 0.0225])
            .unwrap()
            .series(&TransferFunction::continuous(&[3600.0], &[1.0, 120.0, 3600.0]).unwrap())
            .unwrap()
            .tustin(1e-3, None)
            .unwrap();
        let mut sos = g.to_sos().unwrap();
        assert_eq!(sos.sections.len(), 2);
        for w in [1.0, 16.4, 200.0, 2000.0] {
            let (a, b) = (sos.frequency_response(w), g.frequency_response(w));
            // The double zero at z = 1 (from s^2) is found only to sqrt(eps) by any root finder.
            assert!(
                (a - b).norm() < 1e-6 * b.norm().max(1e-6),
                "w {w}: {a} vs {b}"
            );
        }
        let ss = StateSpace::from_transfer_function(&g).unwrap();
        let impulse: Vec<DVector<f64>> = (0..200)
            .map(|k| DVector::from_element(1, if k == 0 { 1.0 } else { 0.0 }))
            .collect();
        let reference = ss.simulate(&impulse).unwrap();
        for (k, r) in reference.iter().enumerate() {
            let y = sos.step(if k == 0 { 1.0 } else { 0.0 });
            assert!((y - r[0]).abs() < 1e-8, "tick {k}: {y} vs {}", r[0]);
        }
    }

    #[test]
    fn settled_sections_hold_their_output_for_a_constant_input() {
        let g = TransferFunction::continuous(&[3600.0], &[1.0, 120.0, 3600.0])
            .unwrap()
            .tustin(1e-3, None)
            .unwrap();
        let mut sos = g.to_sos().unwrap();
        sos.settle_to(0.7);
        for _ in 0..50 {
            assert!((sos.step(0.7) - 0.7).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_models_are_refused() {
        assert!(TransferFunction::continuous(&[1.0, 0.0, 0.0], &[1.0, 1.0]).is_err());
        assert!(TransferFunction::continuous(&[1.0], &[0.0]).is_err());
        assert!(TransferFunction::continuous(&[f64::NAN], &[1.0]).is_err());
        assert_eq!(
            TransferFunction::continuous(&[1.0], &vec![1.0; 100_000]),
            Err(LtiError::Degree {
                degree: 99_999,
                max: MAX_DEGREE
            })
        );
        let g = TransferFunction::continuous(&[1.0], &[1.0, 1.0]).unwrap();
        assert!(g.tustin(-1.0, None).is_err());
        assert!(g.tustin(1e-3, Some(1e4)).is_err());
        assert!(g.to_sos().is_err());
    }

    #[test]
    fn display_prints_the_polynomials() {
        let g = TransferFunction::continuous(&[2.0], &[1.0, 3.0]).unwrap();
        assert_eq!(g.to_string(), "(2.000000) / (1.000000 s + 3.000000)");
    }
}
