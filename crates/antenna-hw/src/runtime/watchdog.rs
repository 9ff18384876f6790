//! The watchdog of a paced run: a thread beside the tick thread that notices when no tick
//! completes (a driver stuck in a read, a stall) and when a stop is asked and the tick thread
//! does not end. It cannot touch the hardware the tick thread holds; it tells the run's
//! [`StuckHandler`], and the binary's ends the process, which closes the devices (the motor
//! board's own watchdog then stops the motors).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::stats::TimingStats;

/// A tick thread that stopped making progress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stuck {
    /// Ticks completed when it stopped.
    pub ticks: u64,
    /// How long no tick had completed (s).
    pub for_s: f64,
    /// A stop had been asked and not obeyed.
    pub stopping: bool,
}

impl std::fmt::Display for Stuck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the tick thread is stuck: no tick completed for {:.2} s after tick {}",
            self.for_s, self.ticks
        )?;
        if self.stopping {
            write!(f, ", and it did not obey the stop")?;
        }
        Ok(())
    }
}

/// What to do with a stuck tick thread (the binary: say so and exit).
#[derive(Clone, Copy)]
pub struct StuckHandler<'a>(pub &'a (dyn Fn(&Stuck) + Sync));

impl std::fmt::Debug for StuckHandler<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("StuckHandler")
    }
}

/// When the watchdog calls a tick thread stuck.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StuckLimits {
    /// No tick completed this long while running (s): `runtime.stuck_tick_s`.
    pub running_s: f64,
    /// A stop asked and the tick thread not ended this long after (s): two ticks or 100 ms,
    /// whichever is longer.
    pub stopping_s: f64,
}

impl StuckLimits {
    pub fn new(stuck_tick_s: f64, tick_s: f64) -> Self {
        Self {
            running_s: stuck_tick_s,
            stopping_s: (2.0 * tick_s).max(0.1),
        }
    }
}

/// The watchdog's reckoning, apart from its thread and clock (so a test can feed it times).
#[derive(Debug, Clone)]
pub struct Watch {
    limits: StuckLimits,
    ticks: u64,
    progress_s: f64,
    stop_s: Option<f64>,
}

impl Watch {
    pub fn new(limits: StuckLimits) -> Self {
        Self {
            limits,
            ticks: 0,
            progress_s: 0.0,
            stop_s: None,
        }
    }

    /// At `now_s`, with `ticks` completed and a stop asked or not: stuck? It is armed by the
    /// first tick (setting up, the endpoint and the real-time requests, is not a tick).
    pub fn observe(&mut self, now_s: f64, ticks: u64, stop: bool) -> Option<Stuck> {
        if ticks != self.ticks {
            self.ticks = ticks;
            self.progress_s = now_s;
        }
        if stop && self.stop_s.is_none() {
            self.stop_s = Some(now_s);
        }
        if ticks == 0 {
            return None;
        }
        let idle = now_s - self.progress_s;
        // A stop ends the run at the next tick: ticking on past the limit disobeys it too.
        let disobeyed = self
            .stop_s
            .is_some_and(|s| now_s - s > self.limits.stopping_s);
        (idle > self.limits.running_s || disobeyed).then_some(Stuck {
            ticks,
            for_s: idle,
            stopping: self.stop_s.is_some(),
        })
    }
}

/// How often the watchdog looks.
const POLL: Duration = Duration::from_millis(5);

/// Watch `stats` until `done`, calling `handler` once if the tick thread is stuck. Returns
/// what it found.
pub fn watch(
    stats: &TimingStats,
    stop: &AtomicBool,
    done: &AtomicBool,
    limits: StuckLimits,
    handler: Option<StuckHandler<'_>>,
) -> Option<Stuck> {
    let start = Instant::now();
    let mut w = Watch::new(limits);
    while !done.load(Ordering::Acquire) {
        std::thread::sleep(POLL);
        let now = start.elapsed().as_secs_f64();
        let ticks = stats.ticks.load(Ordering::Relaxed);
        if let Some(stuck) = w.observe(now, ticks, stop.load(Ordering::Relaxed)) {
            if let Some(h) = handler {
                (h.0)(&stuck);
            }
            return Some(stuck);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: StuckLimits = StuckLimits {
        running_s: 0.5,
        stopping_s: 0.1,
    };

    #[test]
    fn a_thread_that_ticks_is_never_stuck_and_setting_up_is_not_a_tick() {
        let mut w = Watch::new(LIMITS);
        // Ten seconds of setting up: not armed.
        assert_eq!(w.observe(10.0, 0, false), None);
        for k in 1..10_000u64 {
            assert_eq!(w.observe(10.0 + k as f64 * 1e-3, k, false), None);
        }
    }

    #[test]
    fn no_tick_for_longer_than_the_limit_is_stuck() {
        let mut w = Watch::new(LIMITS);
        assert_eq!(w.observe(1.0, 5, false), None);
        assert_eq!(w.observe(1.49, 5, false), None);
        let stuck = w.observe(1.51, 5, false).expect("stuck");
        assert_eq!(stuck.ticks, 5);
        assert!(!stuck.stopping && (stuck.for_s - 0.51).abs() < 1e-9);
    }

    #[test]
    fn a_stop_not_obeyed_within_two_ticks_or_100_ms_is_stuck() {
        let mut w = Watch::new(LIMITS);
        assert_eq!(w.observe(1.0, 7, false), None);
        assert_eq!(w.observe(1.2, 7, true), None);
        assert_eq!(w.observe(1.29, 7, true), None);
        let stuck = w.observe(1.31, 7, true).expect("the stop was not obeyed");
        assert!(stuck.stopping);
        // Ticking on after the stop still counts from the stop.
        let mut w = Watch::new(LIMITS);
        w.observe(1.0, 1, true);
        assert_eq!(w.observe(1.05, 2, true), None);
        assert!(w.observe(1.16, 3, true).is_some());
    }

    #[test]
    fn the_stop_limit_is_two_ticks_or_100_ms_whichever_is_longer() {
        assert_eq!(StuckLimits::new(0.5, 1e-3).stopping_s, 0.1);
        assert_eq!(StuckLimits::new(0.5, 0.08).stopping_s, 0.16);
    }
}
