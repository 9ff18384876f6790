//! The recorder: a subscriber to an engine's state that writes it to a log, off the real-time
//! thread (its own thread in `antenna run --record`, its own process in `antenna record`).

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::{LogError, LogSummary, LogWriter};
use crate::protocol::meta::RunMeta;
use crate::telemetry::ipc::{IpcError, MAX_SUBSCRIBER_BUFFER, StateSubscriber};
use crate::truth::TruthTap;

/// How often the recorder drains its buffer when it is empty.
pub const POLL: Duration = Duration::from_millis(10);

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("no engine published under `{prefix}` within {waited_s:.1} s")]
    NoEngine { prefix: String, waited_s: f64 },
}

/// What a recording did.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordReport {
    pub summary: LogSummary,
    /// Samples refused (a wrong version, or torn).
    pub refused: u64,
    /// The recorder thread's CPU time and the wall time it ran (s).
    pub cpu_s: f64,
    pub wall_s: f64,
}

/// The calling thread's CPU time (s); NaN where POSIX's thread clock is missing (Windows).
#[cfg(unix)]
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid pointer to a timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

#[cfg(not(unix))]
fn thread_cpu_s() -> f64 {
    f64::NAN
}

/// Open the engine's services under `prefix`, waiting up to `wait` for them to appear.
pub fn attach(prefix: &str, wait: Duration) -> Result<StateSubscriber, RecordError> {
    let start = Instant::now();
    loop {
        if let Some(s) = StateSubscriber::open(prefix, MAX_SUBSCRIBER_BUFFER)? {
            return Ok(s);
        }
        if start.elapsed() >= wait {
            return Err(RecordError::NoEngine {
                prefix: prefix.into(),
                waited_s: wait.as_secs_f64(),
            });
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Record from `subscriber` into `path` (a rosbag2 directory when `bag`) until `stop` is set
/// (then drain what is buffered) or the engine's publisher has gone and nothing is left.
/// `meta` is the run's, when known; else the recorder waits for it on the meta service.
/// `truth` is the tap of a twin's true beam in the same process (none in `antenna record`).
pub fn record(
    subscriber: &StateSubscriber,
    path: &Path,
    bag: bool,
    meta: Option<RunMeta>,
    truth: Option<Arc<TruthTap>>,
    stop: &AtomicBool,
) -> Result<RecordReport, RecordError> {
    let start = Instant::now();
    let cpu0 = thread_cpu_s();
    let meta = match meta {
        Some(m) => m,
        None => loop {
            if let Some(m) = subscriber.meta()? {
                break m;
            }
            if stop.load(Ordering::Relaxed) || start.elapsed() > Duration::from_secs(5) {
                return Err(RecordError::NoEngine {
                    prefix: "(its meta service)".into(),
                    waited_s: start.elapsed().as_secs_f64(),
                });
            }
            std::thread::sleep(POLL);
        },
    };
    let mut log = LogWriter::create_as(path, &meta, bag)?;
    if let Some(tap) = truth {
        log = log.with_truth(tap);
    }
    let mut refused = 0u64;
    let mut seen_any = false;
    loop {
        let mut got = 0usize;
        while let Some(state) = subscriber.receive()? {
            got += 1;
            if state.check().is_err() {
                refused += 1;
                continue;
            }
            seen_any = true;
            log.write_state(&state)?;
        }
        if got > 0 {
            continue;
        }
        if stop.load(Ordering::Relaxed) || (seen_any && !subscriber.has_publisher()) {
            // One last drain: samples sent between the check and now.
            while let Some(state) = subscriber.receive()? {
                if state.check().is_ok() {
                    log.write_state(&state)?;
                } else {
                    refused += 1;
                }
            }
            break;
        }
        std::thread::sleep(POLL);
    }
    let summary = log.finish()?;
    Ok(RecordReport {
        summary,
        refused,
        cpu_s: thread_cpu_s() - cpu0,
        wall_s: start.elapsed().as_secs_f64(),
    })
}
