//! What the real sensors would report: quantised encoders, and a force/torque sensor with the
//! Mini40's resolution and range, seeded white noise, optional band-limited noise and bias.

use antenna_core::config::{EncoderConfig, ForceTorqueConfig, MAX_SENSOR_DELAY_SAMPLES};
use antenna_core::filters::{Biquad, butterworth_bandpass};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use antenna_core::hardware::Wrench;

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SensorModel {
    encoder: EncoderConfig,
    ft: ForceTorqueConfig,
    rng: ChaCha8Rng,
    band: [[Biquad; 2]; 3],
    tick_s: f64,
    /// 1 / resolution of the encoders, the forces and the torques: a tick multiplies by them
    /// rather than divides (a division is several times a multiplication's latency).
    encoder_counts_per_rad: f64,
    force_counts_per_n: [f64; 3],
    torque_counts_per_nm: [f64; 3],
    /// The last readings, for a sensor read `delay_samples` late (a ring; unused at 0).
    delayed: [(Wrench, bool); MAX_SENSOR_DELAY_SAMPLES + 1],
    delayed_seen: usize,
}

/// Round to the nearest multiple of `step` (ties to even), given `per_step` = 1 / step.
/// Adding and removing 1.5 * 2^52 rounds in the FPU's own mode without a libm call; beyond
/// 2^51 steps (never, for a sensor) it falls back to `round`.
#[inline]
fn quantise(x: f64, step: f64, per_step: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    let q = x * per_step;
    let r = if q.abs() < 2_251_799_813_685_248.0 {
        (q + MAGIC) - MAGIC
    } else {
        q.round()
    };
    r * step
}

impl SensorModel {
    pub fn new(encoder: &EncoderConfig, ft: &ForceTorqueConfig, tick_s: f64) -> Self {
        let band = butterworth_bandpass(ft.band_noise_hz[0], ft.band_noise_hz[1], tick_s);
        Self {
            encoder: encoder.clone(),
            ft: ft.clone(),
            rng: ChaCha8Rng::seed_from_u64(ft.seed),
            band: [band; 3],
            tick_s,
            encoder_counts_per_rad: 1.0 / encoder.resolution_rad,
            force_counts_per_n: ft.force_resolution_n.map(|r| 1.0 / r),
            torque_counts_per_nm: ft.torque_resolution_nm.map(|r| 1.0 / r),
            delayed: [(Wrench::default(), false); MAX_SENSOR_DELAY_SAMPLES + 1],
            delayed_seen: 0,
        }
    }

    /// Back to the state right after construction (same seed, filters at rest).
    pub fn reset(&mut self) {
        *self = Self::new(&self.encoder, &self.ft, self.tick_s);
    }

    pub fn encoders(&self, theta: [f64; 2]) -> [f64; 2] {
        theta.map(|t| quantise(t, self.encoder.resolution_rad, self.encoder_counts_per_rad))
    }

    /// Measure a true wrench; returns the reading and whether a channel saturated. Inlined
    /// into the close of the tick, of which it is the larger part.
    #[inline(always)]
    pub fn measure(&mut self, truth: &Wrench) -> (Wrench, bool) {
        let ft = &self.ft;
        let mut force = truth.force_n;
        let mut torque = truth.torque_nm;
        if ft.noise_enabled {
            for i in 0..3 {
                let n: f64 = StandardNormal.sample(&mut self.rng);
                force[i] += ft.force_bias_n[i] + ft.force_noise_std_n[i] * n;
            }
            for i in 0..3 {
                let n: f64 = StandardNormal.sample(&mut self.rng);
                torque[i] += ft.torque_bias_nm[i] + ft.torque_noise_std_nm[i] * n;
            }
            if ft.band_noise_std_nm > 0.0 {
                // The band-pass keeps about sqrt(bandwidth / Nyquist) of white noise's std;
                // scale so that the band noise has the configured std.
                let nyquist = 0.5 / self.tick_s;
                let gain = ((nyquist) / (ft.band_noise_hz[1] - ft.band_noise_hz[0])).sqrt();
                for (i, sections) in self.band.iter_mut().enumerate() {
                    let n: f64 = StandardNormal.sample(&mut self.rng);
                    let first = sections[0].step(n);
                    let filtered = sections[1].step(first);
                    torque[i] += ft.band_noise_std_nm * gain * filtered;
                }
            }
        }
        let mut saturated = false;
        for i in 0..3 {
            let range = ft.force_range_n[i];
            if force[i].abs() >= range {
                saturated = true;
                force[i] = force[i].clamp(-range, range);
            }
            force[i] = quantise(
                force[i],
                ft.force_resolution_n[i],
                self.force_counts_per_n[i],
            );
            let range = ft.torque_range_nm[i];
            if torque[i].abs() >= range {
                saturated = true;
                torque[i] = torque[i].clamp(-range, range);
            }
            torque[i] = quantise(
                torque[i],
                ft.torque_resolution_nm[i],
                self.torque_counts_per_nm[i],
            );
        }
        let reading = (
            Wrench {
                force_n: force,
                torque_nm: torque,
            },
            saturated,
        );
        if ft.delay_samples == 0 {
            return reading;
        }
        self.delay(reading)
    }

    /// The reading of `delay_samples` ago; before there is one, the first reading.
    fn delay(&mut self, reading: (Wrench, bool)) -> (Wrench, bool) {
        // Validated: at most MAX_SENSOR_DELAY_SAMPLES, so the ring holds it.
        let d = self.ft.delay_samples.min(MAX_SENSOR_DELAY_SAMPLES);
        let len = d + 1;
        if self.delayed_seen == 0 {
            self.delayed[..len].fill(reading);
        }
        self.delayed[self.delayed_seen % len] = reading;
        self.delayed_seen += 1;
        self.delayed[self.delayed_seen % len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_delayed_sensor_reads_the_wrench_of_delay_samples_ago() {
        let ft = ForceTorqueConfig {
            noise_enabled: false,
            delay_samples: 3,
            ..Default::default()
        };
        let mut sensor = SensorModel::new(&EncoderConfig::default(), &ft, 1e-3);
        let wrench = |k: usize| Wrench {
            force_n: [0.1 * k as f64, 0.0, 0.0],
            torque_nm: [0.0, 0.0, 0.001 * k as f64],
        };
        for k in 0..10 {
            let (read, _) = sensor.measure(&wrench(k));
            // Before three samples have passed, the first one is all there is.
            let expected = wrench(k.saturating_sub(3));
            assert!(
                (read.force_n[0] - expected.force_n[0]).abs() < 1e-12,
                "sample {k}"
            );
            assert!(
                (read.torque_nm[2] - expected.torque_nm[2]).abs() < 1e-12,
                "sample {k}"
            );
        }
        let mut prompt = SensorModel::new(
            &EncoderConfig::default(),
            &ForceTorqueConfig {
                delay_samples: 0,
                ..ft
            },
            1e-3,
        );
        assert!((prompt.measure(&wrench(7)).0.force_n[0] - 0.7).abs() < 1e-12);
    }

    #[test]
    fn quantise_rounds_to_the_nearest_step() {
        let step = 1.0 / 4000.0;
        for k in [-8000_i64, -3, 0, 1, 7999] {
            let exact = k as f64 * step;
            for x in [exact, exact + 0.49 * step, exact - 0.49 * step] {
                assert_eq!(quantise(x, step, 1.0 / step), exact, "{x}");
            }
        }
    }
}
