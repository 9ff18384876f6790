//! Timing statistics of a run, readable from any thread while it runs: lock-free counters and
//! histograms (one atomic per microsecond bin), updated by the tick with relaxed atomics.

use std::sync::atomic::{AtomicU64, Ordering};

/// Histogram bins of one microsecond, up to this many; longer values land in the last.
pub const BINS_US: usize = 20_000;

/// A histogram of durations in microseconds.
#[derive(Debug)]
pub struct Histogram {
    bins: Vec<AtomicU64>,
    count: AtomicU64,
    max_ns: AtomicU64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    pub fn new() -> Self {
        Self {
            bins: (0..BINS_US).map(|_| AtomicU64::new(0)).collect(),
            count: AtomicU64::new(0),
            max_ns: AtomicU64::new(0),
        }
    }
    /// Record one duration. Allocation and lock free.
    pub fn record(&self, ns: u64) {
        let bin = ((ns / 1_000) as usize).min(BINS_US - 1);
        self.bins[bin].fetch_add(1, Ordering::Relaxed);
        self.count.fetch_add(1, Ordering::Relaxed);
        self.max_ns.fetch_max(ns, Ordering::Relaxed);
    }
    pub fn count(&self) -> u64 {
        self.count.load(Ordering::Relaxed)
    }
    pub fn max_us(&self) -> f64 {
        self.max_ns.load(Ordering::Relaxed) as f64 / 1e3
    }
    /// The q-quantile (0..=1) in microseconds: the upper edge of its bin, or the maximum when
    /// that is smaller (NaN when empty).
    pub fn quantile_us(&self, q: f64) -> f64 {
        let n = self.count();
        if n == 0 {
            return f64::NAN;
        }
        let rank = ((q.clamp(0.0, 1.0) * n as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (i, b) in self.bins.iter().enumerate() {
            seen += b.load(Ordering::Relaxed);
            if seen >= rank {
                return ((i + 1) as f64).min(self.max_us());
            }
        }
        BINS_US as f64
    }
}

/// Everything a run measures about its timing.
#[derive(Debug, Default)]
pub struct TimingStats {
    /// Wake-up lateness after each deadline.
    pub jitter: Histogram,
    /// Time from the wake-up to the command written.
    pub work: Histogram,
    pub ticks: AtomicU64,
    /// Periods skipped because a tick ran past the next deadline.
    pub overruns: AtomicU64,
}

/// A copy of the statistics at one moment.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TimingSnapshot {
    pub ticks: u64,
    pub overruns: u64,
    pub jitter_p50_us: f64,
    pub jitter_p99_us: f64,
    pub jitter_p999_us: f64,
    pub jitter_max_us: f64,
    pub tick_work_p50_us: f64,
    pub tick_work_p999_us: f64,
    pub tick_work_max_us: f64,
}

impl TimingStats {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn snapshot(&self) -> TimingSnapshot {
        TimingSnapshot {
            ticks: self.ticks.load(Ordering::Relaxed),
            overruns: self.overruns.load(Ordering::Relaxed),
            jitter_p50_us: self.jitter.quantile_us(0.5),
            jitter_p99_us: self.jitter.quantile_us(0.99),
            jitter_p999_us: self.jitter.quantile_us(0.999),
            jitter_max_us: self.jitter.max_us(),
            tick_work_p50_us: self.work.quantile_us(0.5),
            tick_work_p999_us: self.work.quantile_us(0.999),
            tick_work_max_us: self.work.max_us(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_come_from_the_bins() {
        let h = Histogram::new();
        assert!(h.quantile_us(0.5).is_nan());
        for us in 0..1000u64 {
            h.record(us * 1_000 + 500);
        }
        assert_eq!(h.count(), 1000);
        assert_eq!(h.quantile_us(0.5), 500.0);
        assert_eq!(h.quantile_us(0.999), 999.0);
        assert_eq!(h.max_us(), 999.5);
        h.record(10_000_000_000);
        assert_eq!(h.quantile_us(1.0), BINS_US as f64);
        let zeros = Histogram::new();
        zeros.record(0);
        assert_eq!(zeros.quantile_us(0.5), 0.0);
    }
}
