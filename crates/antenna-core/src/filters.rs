//! Small discrete filters: a biquad section and a Butterworth band-pass design (bilinear
//! transform with pre-warping), used by the twin for band-limited sensor noise.

use std::f64::consts::PI;

/// One second-order section, direct form II transposed:
/// `y = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2) u`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Biquad {
    pub b: [f64; 3],
    pub a: [f64; 2],
    state: [f64; 2],
}

impl Biquad {
    pub fn new(b: [f64; 3], a: [f64; 2]) -> Self {
        Self {
            b,
            a,
            state: [0.0; 2],
        }
    }

    #[inline]
    pub fn step(&mut self, u: f64) -> f64 {
        let y = self.b[0] * u + self.state[0];
        self.state[0] = self.b[1] * u - self.a[0] * y + self.state[1];
        self.state[1] = self.b[2] * u - self.a[1] * y;
        y
    }

    pub fn reset(&mut self) {
        self.state = [0.0; 2];
    }

    /// The direct form II transposed state (for starting a filter at a steady state).
    pub fn set_state(&mut self, state: [f64; 2]) {
        self.state = state;
    }

    /// Frequency response at `omega_rad_s` for sample time `ts`: (magnitude, phase in rad).
    pub fn frequency_response(&self, omega_rad_s: f64, ts: f64) -> (f64, f64) {
        let w = omega_rad_s * ts;
        let (z1r, z1i) = (w.cos(), -w.sin()); // z^-1
        let (z2r, z2i) = ((2.0 * w).cos(), -(2.0 * w).sin()); // z^-2
        let nr = self.b[0] + self.b[1] * z1r + self.b[2] * z2r;
        let ni = self.b[1] * z1i + self.b[2] * z2i;
        let dr = 1.0 + self.a[0] * z1r + self.a[1] * z2r;
        let di = self.a[0] * z1i + self.a[1] * z2i;
        let mag = (nr.hypot(ni)) / (dr.hypot(di));
        (mag, ni.atan2(nr) - di.atan2(dr))
    }
}

/// A 4th-order Butterworth band-pass (two biquads) between `low_hz` and `high_hz`, sampled at
/// `ts`. Built from a 2nd-order low-pass prototype by the low-pass to band-pass transform and
/// the bilinear transform with the band edges pre-warped.
pub fn butterworth_bandpass(low_hz: f64, high_hz: f64, ts: f64) -> [Biquad; 2] {
    let warp = |f: f64| 2.0 / ts * (PI * f * ts).tan();
    let (w1, w2) = (warp(low_hz), warp(high_hz));
    let w0 = (w1 * w2).sqrt();
    let bw = w2 - w1;
    // Prototype poles of a 2nd-order Butterworth: exp(j(pi/2 + pi/4)), exp(j(pi/2 + 3pi/4)).
    // Each prototype pole p maps to two band-pass poles, roots of s^2 - p bw s + w0^2 = 0.
    let p: C = (-(0.5_f64).sqrt(), (0.5_f64).sqrt());
    let disc = csub(cscale(cmul(p, p), bw * bw), (4.0 * w0 * w0, 0.0));
    let root = csqrt(disc);
    let s1 = cscale(cadd(cscale(p, bw), root), 0.5);
    let s2 = cscale(csub(cscale(p, bw), root), 0.5);
    // Each analog section: H(s) = bw s / ((s - s_i)(s - conj s_i)); overall gain bw^2 s^2 / ...
    // which has unit gain at w0 for the Butterworth prototype.
    let section = |pole: (f64, f64)| {
        // Analog denominator s^2 + a1 s + a0 with a1 = -2 Re(pole), a0 = |pole|^2.
        let a1 = -2.0 * pole.0;
        let a0 = pole.0 * pole.0 + pole.1 * pole.1;
        let k = 2.0 / ts;
        // Bilinear: s = k (1 - z^-1)/(1 + z^-1); numerator bw s.
        let d0 = k * k + a1 * k + a0;
        let d1 = 2.0 * a0 - 2.0 * k * k;
        let d2 = k * k - a1 * k + a0;
        let n0 = bw * k;
        Biquad::new([n0 / d0, 0.0, -n0 / d0], [d1 / d0, d2 / d0])
    };
    [section(s1), section(s2)]
}

/// A complex number as (re, im); the design needs only these few operations.
type C = (f64, f64);
fn cadd(a: C, b: C) -> C {
    (a.0 + b.0, a.1 + b.1)
}
fn csub(a: C, b: C) -> C {
    (a.0 - b.0, a.1 - b.1)
}
fn cmul(a: C, b: C) -> C {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}
fn cscale(a: C, k: f64) -> C {
    (a.0 * k, a.1 * k)
}
fn csqrt(a: C) -> C {
    let r = a.0.hypot(a.1);
    let re = ((r + a.0) / 2.0).sqrt();
    let im = ((r - a.0) / 2.0).sqrt().copysign(a.1);
    (re, im)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cascade_gain(sections: &[Biquad; 2], hz: f64, ts: f64) -> f64 {
        sections
            .iter()
            .map(|s| s.frequency_response(2.0 * PI * hz, ts).0)
            .product()
    }

    #[test]
    fn bandpass_passes_the_band_and_rejects_outside() {
        let ts = 1e-3;
        let f = butterworth_bandpass(50.0, 80.0, ts);
        let centre = (50.0_f64 * 80.0).sqrt();
        assert!((cascade_gain(&f, centre, ts) - 1.0).abs() < 1e-6);
        // Band edges at -3 dB.
        for edge in [50.0, 80.0] {
            let g = cascade_gain(&f, edge, ts);
            assert!((g - 0.5_f64.sqrt()).abs() < 1e-6, "{edge} Hz: {g}");
        }
        assert!(cascade_gain(&f, 5.0, ts) < 0.01);
        assert!(cascade_gain(&f, 300.0, ts) < 0.05);
    }

    #[test]
    fn biquad_step_matches_its_frequency_response() {
        let ts = 1e-3;
        let [mut a, mut b] = butterworth_bandpass(50.0, 80.0, ts);
        let w = 2.0 * PI * 65.0;
        let mut peak: f64 = 0.0;
        for k in 0..4000 {
            let y = b.step(a.step((w * k as f64 * ts).sin()));
            if k > 3000 {
                peak = peak.max(y.abs());
            }
        }
        let [a2, b2] = butterworth_bandpass(50.0, 80.0, ts);
        let g = a2.frequency_response(w, ts).0 * b2.frequency_response(w, ts).0;
        assert!((peak - g).abs() < 0.01, "{peak} vs {g}");
    }
}
