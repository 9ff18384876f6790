//! SIGINT and SIGTERM end a run cleanly: the handler only sets a flag, which the runner reads
//! every tick; the runner then commands zero volts and returns.

use std::sync::atomic::AtomicBool;

static STOP: AtomicBool = AtomicBool::new(false);

#[cfg(unix)]
extern "C" fn on_signal(_: libc::c_int) {
    // Async-signal-safe: one atomic store.
    STOP.store(true, std::sync::atomic::Ordering::SeqCst);
}

/// Install the handlers (idempotent).
#[cfg(unix)]
pub fn install() -> std::io::Result<()> {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: sigaction with a handler that only touches an atomic.
        let r = unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut())
        };
        if r != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// Off Unix (Windows: analysis, not the robot) no handler is installed: Ctrl-C ends the
/// process as the system does by default, and only code holding [`stop_flag`] sets the flag.
#[cfg(not(unix))]
pub fn install() -> std::io::Result<()> {
    Ok(())
}

/// The stop flag the handlers set.
pub fn stop_flag() -> &'static AtomicBool {
    &STOP
}
