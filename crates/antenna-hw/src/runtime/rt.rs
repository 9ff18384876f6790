//! Real-time setup of the calling thread: SCHED_FIFO priority, memory locking, CPU affinity.
//! Each is tried when asked for; one the system refuses (no privilege, no such CPU) becomes a
//! warning the caller reports, never a failure: the run goes on, with its jitter measured.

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
