//! The binary against hostile input and a stuck driver: values past what a duration holds, a
//! reader that goes away, files that are devices or pipes, a tick thread that never returns.
//! None of them panics, hangs or loses the run's statistics.

use std::process::Stdio;
use std::time::{Duration, Instant};

mod common;
use common::{antenna, subscribed};

fn temp(name: &str) -> std::path::PathBuf {
    common::temp("robustness", name)
}

fn prefix(test: &str) -> String {
    common::prefix("robustness", test)
}

fn stats(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Wait for `child` at most `limit`: a hang detector (what is tested takes far less).
fn wait_at_most(child: &mut std::process::Child, limit: Duration) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn durations_past_what_the_clock_holds_are_usage_errors_not_panics() {
    for args in [
        vec!["record", "x.mcap", "--wait", "1e300"],
        vec!["record", "x.mcap", "--duration", "inf"],
        vec!["run", "--duration", "1e20"],
        vec!["run", "--inject", "stall_us=18446744073709551615@1"],
    ] {
        let out = antenna().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("invalid value"), "{args:?}: {err}");
    }
}

#[test]
fn a_reader_that_goes_away_ends_the_printing_not_the_run_and_the_statistics_are_written() {
    let config = temp("free.toml");
    std::fs::write(&config, "[runtime]\npaced = false\n").unwrap();
    let path = temp("pipe.json");
    let _ = std::fs::remove_file(&path);
    let mut child = antenna()
        .args(["run", "--no-publish", "--duration", "2", "--config"])
        .arg(&config)
        .arg("--stats-json")
        .arg(&path)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // As `antenna run ... | true` does: the read end closes before anything is printed.
    drop(child.stdout.take());
    let status = wait_at_most(&mut child, Duration::from_secs(120));
    assert_eq!(status.code(), Some(0));
    let s = stats(&path);
    assert_eq!(s["ticks"], 2000);
    assert_eq!(s["motors_stopped"], true);
}

#[test]
fn a_configuration_that_is_a_device_or_a_pipe_is_refused_without_reading_it() {
    let fifo = temp("config.fifo");
    let _ = std::fs::remove_file(&fifo);
    let name = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path; mkfifo only creates the node.
    assert_eq!(unsafe { libc::mkfifo(name.as_ptr(), 0o600) }, 0);
    for path in [std::path::Path::new("/dev/zero"), fifo.as_path()] {
        let mut child = antenna()
            .args(["check", "--config"])
            .arg(path)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let status = wait_at_most(&mut child, Duration::from_secs(30));
        assert_eq!(status.code(), Some(3), "{}", path.display());
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert!(err.contains("not a regular file"), "{err}");
    }
}

#[test]
fn a_tick_that_never_returns_ends_the_run_with_its_statistics() {
    let path = temp("stuck.json");
    let mut child = antenna()
        .args([
            "run",
            "--prefix",
            &prefix("stuck"),
            "--duration",
            "100",
            // A read that takes a minute, from the 300th on.
            "--inject",
            "stall_us=60000000@300",
            "--stats-json",
        ])
        .arg(&path)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Half a second without a tick ends it (`runtime.stuck_tick_s`), not the stall's minute.
    let status = wait_at_most(&mut child, Duration::from_secs(30));
    assert_eq!(status.code(), Some(1));
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(err.contains("stuck"), "{err}");
    let s = stats(&path);
    assert_eq!(s["end"], "stuck");
    assert_eq!(s["stuck"]["ticks"], 300);
    assert_eq!(s["stuck"]["stopping"], false);
    assert_eq!(s["motors_stopped"], false);
}

#[test]
fn sigterm_during_a_stuck_tick_ends_the_run_at_once() {
    let config = temp("patient.toml");
    // A watchdog that waits a minute: only the stop can end this run early.
    std::fs::write(
        &config,
        "[runtime]\nstuck_tick_s = 60.0\nmax_overruns = 1000000000\n",
    )
    .unwrap();
    let path = temp("stuck-sigterm.json");
    let p = prefix("stuck-sigterm");
    let mut child = antenna()
        .args(["run", "--prefix", &p, "--duration", "100", "--config"])
        .arg(&config)
        .args(["--inject", "stall_us=60000000@300", "--stats-json"])
        .arg(&path)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let subscriber = subscribed(&p);
    // Wait for the stall: the states stop coming.
    let mut last = Instant::now();
    let start = Instant::now();
    while last.elapsed() < Duration::from_millis(300) {
        if subscriber.receive().unwrap().is_some() {
            last = Instant::now();
        }
        assert!(start.elapsed() < Duration::from_secs(30), "never stalled");
        std::thread::sleep(Duration::from_millis(1));
    }
    // SAFETY: plain kill of our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    // Within 100 ms of the stop; the bound here only tells it from the stall's minute.
    let status = wait_at_most(&mut child, Duration::from_secs(20));
    assert_eq!(status.code(), Some(1));
    let s = stats(&path);
    assert_eq!(s["end"], "stuck");
    assert_eq!(s["stuck"]["stopping"], true);
}
