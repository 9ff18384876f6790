//! The runner's clock, injectable: the monotonic clock with absolute-deadline sleeps on the
//! robot, a simulated clock for runs with the twin that go as fast as possible and stay
//! deterministic, and a naive relative-sleep clock as the benchmark's baseline.

/// Nanoseconds on a monotonic time line.
pub trait Clock {
    fn now_ns(&self) -> u64;
    /// Sleep until `deadline_ns` (return at once if it has passed).
    fn sleep_until(&mut self, deadline_ns: u64);
}

/// CLOCK_MONOTONIC in ns (the clock subscribers in other processes read too).
#[cfg(target_os = "linux")]
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: ts is a valid timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Off Linux, `portable::monotonic_ns`.
#[cfg(not(target_os = "linux"))]
pub fn monotonic_ns() -> u64 {
    portable::monotonic_ns()
}

/// The fallback off Linux (macOS, Windows: analysis, not the robot), built and tested on Linux
/// too, since those targets cannot be compiled here.
#[cfg_attr(target_os = "linux", allow(dead_code))]
mod portable {
    /// ns of std's monotonic clock since this process first asked: monotonic and portable,
    /// but not other processes' time line (no live view's latency off Linux).
    pub fn monotonic_ns() -> u64 {
        static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
        START
            .get_or_init(std::time::Instant::now)
            .elapsed()
            .as_nanos() as u64
    }

    /// Relative sleeps toward an absolute deadline: each is computed from the deadline, so
    /// ticks do not drift (only their jitter is larger than `clock_nanosleep`'s).
    pub fn sleep_until(deadline_ns: u64) {
        loop {
            let now = monotonic_ns();
            if now >= deadline_ns {
                break;
            }
            std::thread::sleep(std::time::Duration::from_nanos(deadline_ns - now));
        }
    }
}

/// CLOCK_MONOTONIC with `clock_nanosleep(TIMER_ABSTIME)`: deadlines do not drift with the
/// time each tick takes, and a signal's interruption resumes the same deadline. Linux's
/// calls; elsewhere `portable`'s std sleeps toward the same deadline.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock;

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        monotonic_ns()
    }
    #[cfg(target_os = "linux")]
    fn sleep_until(&mut self, deadline_ns: u64) {
        let ts = libc::timespec {
            tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
            tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: ts is a valid timespec; the remainder is unused with TIMER_ABSTIME.
            let r = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            if r != libc::EINTR {
                break;
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    fn sleep_until(&mut self, deadline_ns: u64) {
        portable::sleep_until(deadline_ns);
    }
}

/// The baseline: sleep for the time left, relative (`std::thread::sleep`), as a naive loop does.
#[derive(Debug, Clone, Copy, Default)]
pub struct RelativeSleepClock;

impl Clock for RelativeSleepClock {
    fn now_ns(&self) -> u64 {
        monotonic_ns()
    }
    fn sleep_until(&mut self, deadline_ns: u64) {
        let now = monotonic_ns();
        if deadline_ns > now {
            std::thread::sleep(std::time::Duration::from_nanos(deadline_ns - now));
        }
    }
}

/// Simulated time: a sleep jumps to its deadline, and work takes the time the caller says
/// ([`SimulatedClock::spend`]), so a run is as fast as the machine and bit-for-bit repeatable.
/// Clones share one time line (a test's fault injector can stall the tick it runs in).
#[derive(Debug, Clone, Default)]
pub struct SimulatedClock {
    now_ns: std::sync::Arc<std::sync::atomic::AtomicU64>,
}

impl SimulatedClock {
    pub fn new() -> Self {
        Self::default()
    }
    /// Let `ns` pass (a tick's work, or a stall).
    pub fn spend(&self, ns: u64) {
        self.now_ns
            .fetch_add(ns, std::sync::atomic::Ordering::Relaxed);
    }
}

impl Clock for SimulatedClock {
    fn now_ns(&self) -> u64 {
        self.now_ns.load(std::sync::atomic::Ordering::Relaxed)
    }
    fn sleep_until(&mut self, deadline_ns: u64) {
        self.now_ns
            .fetch_max(deadline_ns, std::sync::atomic::Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_monotonic_clock_wakes_at_or_after_its_deadline() {
        let mut c = MonotonicClock;
        for _ in 0..20 {
            let deadline = c.now_ns() + 200_000;
            c.sleep_until(deadline);
            assert!(c.now_ns() >= deadline);
        }
        // A deadline in the past returns at once.
        let before = c.now_ns();
        c.sleep_until(before - 1_000_000);
        assert!(c.now_ns() - before < 50_000_000);
    }

    #[test]
    fn the_portable_clock_wakes_at_or_after_its_deadline_and_never_goes_back() {
        let mut last = portable::monotonic_ns();
        for _ in 0..20 {
            let deadline = portable::monotonic_ns() + 200_000;
            portable::sleep_until(deadline);
            let now = portable::monotonic_ns();
            assert!(now >= deadline && now >= last);
            last = now;
        }
    }

    #[test]
    fn simulated_time_jumps_to_deadlines_and_never_back() {
        let mut c = SimulatedClock::new();
        let shared = c.clone();
        c.sleep_until(1_000);
        assert_eq!(c.now_ns(), 1_000);
        shared.spend(5_000);
        c.sleep_until(2_000);
        assert_eq!(c.now_ns(), 6_000);
    }
}
