//! The binary's live state: a process killed while publishing does not stop the next run, and
//! `antenna record` attaches to a running engine and records it to its end.

use std::process::Stdio;
use std::time::{Duration, Instant};

use antenna_hw::telemetry::ipc::StateSubscriber;

mod common;
use common::{antenna, succeeds};

fn prefix(test: &str) -> String {
    common::prefix("telemetry", test)
}

/// A configuration whose overrun limit a loaded machine cannot reach: these tests are about
/// the state, not this machine's timing (the cut is tested on a simulated clock).
fn loose_config() -> std::path::PathBuf {
    let path = common::temp("telemetry", "loose.toml");
    std::fs::write(
        &path,
        "[runtime]\nmax_overruns = 1000000000\nstuck_tick_s = 60.0\n",
    )
    .unwrap();
    path
}

#[test]
fn a_process_killed_while_publishing_does_not_stop_the_next_run() {
    let p = prefix("sigkill");
    let mut child = antenna()
        .args(["run", "--duration", "60", "--prefix", &p, "--config"])
        .arg(loose_config())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until it publishes.
    let start = Instant::now();
    let subscriber = loop {
        if let Some(s) = StateSubscriber::open(&p, 64).unwrap() {
            break s;
        }
        assert!(start.elapsed() < Duration::from_secs(20), "never published");
        std::thread::sleep(Duration::from_millis(20));
    };
    let start = Instant::now();
    while subscriber.receive().unwrap().is_none() {
        assert!(start.elapsed() < Duration::from_secs(20), "no sample");
        std::thread::sleep(Duration::from_millis(5));
    }
    drop(subscriber);
    child.kill().unwrap(); // SIGKILL: no destructor runs.
    child.wait().unwrap();
    let stats = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{p}.json"));
    succeeds(
        antenna()
            .args(["run", "--duration", "1", "--prefix", &p, "--stats-json"])
            .arg(&stats)
            .arg("--config")
            .arg(loose_config()),
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(v["published"], 1000);
    assert_eq!(v["publish_failures"], 0);
}

#[test]
fn antenna_record_attaches_to_a_running_engine_and_records_it_to_its_end() {
    let p = prefix("record");
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("antenna-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("attached.mcap");
    let mut engine = antenna()
        .args(["run", "--duration", "4", "--prefix", &p, "--config"])
        .arg(loose_config())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    succeeds(
        antenna()
            .args(["record", "--prefix", &p, "--wait", "20"])
            .arg(&log),
    );
    assert!(engine.wait().unwrap().success());
    let contents = antenna_hw::logging::read_log(&log).unwrap();
    assert!(contents.truncated.is_none());
    // From whenever it attached to the engine's last tick, nothing missing.
    assert!(contents.states.len() > 2_000, "{}", contents.states.len());
    assert!(contents.state_gaps().is_empty());
    assert_eq!(contents.states.last().unwrap().tick[0], 3_999);
    // The configuration came from the engine's meta service.
    assert!(contents.config().unwrap().is_ok());
}
