//! Helpers the binary's integration tests share.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// The `antenna` binary cargo built for these tests.
pub fn antenna() -> Command {
    Command::new(env!("CARGO_BIN_EXE_antenna"))
}

/// A path in a directory of this test process alone (`suite` keeps the test binaries apart).
pub fn temp(suite: &str, name: &str) -> PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("antenna-cli-{suite}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// An iceoryx2 prefix of this test alone (tests run in parallel, each engine publishes).
pub fn prefix(suite: &str, test: &str) -> String {
    format!("cli-{suite}-{}-{test}", std::process::id())
}

/// Run `command` to its end and insist it succeeded, its standard error shown when not.
pub fn succeeds(command: &mut Command) -> std::process::Output {
    let out = command.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The engine publishing under `prefix`, subscribed once it has sent a state (a run's signal
/// handlers are in place before it publishes).
pub fn subscribed(prefix: &str) -> antenna_hw::telemetry::ipc::StateSubscriber {
    use std::time::{Duration, Instant};
    let start = Instant::now();
    let subscriber = loop {
        if let Some(s) = antenna_hw::telemetry::ipc::StateSubscriber::open(prefix, 64).unwrap() {
            break s;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "never published");
        std::thread::sleep(Duration::from_millis(20));
    };
    while subscriber.receive().unwrap().is_none() {
        assert!(start.elapsed() < Duration::from_secs(30), "no state");
        std::thread::sleep(Duration::from_millis(5));
    }
    subscriber
}
