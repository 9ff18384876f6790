//! Real-time setup of the calling thread: SCHED_FIFO priority, memory locking, CPU affinity.
//! Each is tried when asked for; one the system refuses (no privilege, no such CPU) becomes a
//! warning the caller reports, never a failure: the run goes on, with its jitter measured.
//! The calls are Linux's; elsewhere (macOS, Windows: analysis, not the robot) each request is
//! a warning that the set-up is unavailable.

/// What to ask of the system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RealTimeRequest {
    /// SCHED_FIFO priority 1-99; 0 leaves the scheduler alone.
    pub priority: i32,
    /// Pin the thread to this CPU.
    pub cpu: Option<usize>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE): no page faults on the tick path.
    pub lock_memory: bool,
}

/// Apply `request` to the calling thread; the warnings of what was refused.
#[cfg(target_os = "linux")]
pub fn apply(request: RealTimeRequest) -> Vec<String> {
    let mut warnings = Vec::new();
    let os = || std::io::Error::last_os_error();
    if request.priority > 0 {
        let param = libc::sched_param {
            sched_priority: request.priority.clamp(1, 99),
        };
        // SAFETY: param is valid; pthread_self is the calling thread.
        let r =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if r != 0 {
            warnings.push(format!(
                "real-time priority {} refused ({}): running at normal priority",
                request.priority,
                std::io::Error::from_raw_os_error(r)
            ));
        }
    }
    if request.lock_memory {
        // SAFETY: plain call.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
            warnings.push(format!(
                "memory locking refused ({}): page faults may add jitter",
                os()
            ));
        }
    }
    if let Some(cpu) = request.cpu {
        // SAFETY: cpu_set_t is plain data, zeroed then set with the libc macros' functions.
        let r = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_ZERO(&mut set);
            if cpu < libc::CPU_SETSIZE as usize {
                libc::CPU_SET(cpu, &mut set);
            }
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
        };
        if r != 0 {
            warnings.push(format!(
                "CPU affinity to CPU {cpu} refused ({}): not pinned",
                os()
            ));
        }
    }
    warnings
}

/// Apply `request` to the calling thread: off Linux, `unavailable`.
#[cfg(not(target_os = "linux"))]
pub fn apply(request: RealTimeRequest) -> Vec<String> {
    unavailable(request)
}

/// The warnings off Linux, one for each part asked for (nothing is applied). Built and tested
/// on Linux too, since the other targets cannot be compiled here.
#[cfg_attr(target_os = "linux", allow(dead_code))]
fn unavailable(request: RealTimeRequest) -> Vec<String> {
    let mut warnings = Vec::new();
    if request.priority > 0 {
        warnings.push(format!(
            "real-time priority {} unavailable on this system (Linux only): running at normal \
             priority",
            request.priority
        ));
    }
    if request.lock_memory {
        warnings.push(
            "memory locking unavailable on this system (Linux only): page faults may add jitter"
                .to_string(),
        );
    }
    if let Some(cpu) = request.cpu {
        warnings.push(format!(
            "CPU affinity to CPU {cpu} unavailable on this system (Linux only): not pinned"
        ));
    }
    warnings
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_request_asks_nothing_and_warns_of_nothing() {
        assert!(apply(RealTimeRequest::default()).is_empty());
        assert!(unavailable(RealTimeRequest::default()).is_empty());
    }

    #[test]
    fn off_linux_each_part_asked_for_is_one_warning_that_names_it() {
        let warnings = unavailable(RealTimeRequest {
            priority: 80,
            cpu: Some(1),
            lock_memory: true,
        });
        assert_eq!(warnings.len(), 3);
        assert!(warnings[0].contains("priority 80") && warnings[0].contains("unavailable"));
        assert!(warnings[1].contains("memory locking"));
        assert!(warnings[2].contains("CPU 1"));
    }
}
