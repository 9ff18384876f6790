//! The state in shared memory: a publisher and a subscriber exchange every sample in order, a
//! subscriber of another type is refused, a process killed while publishing does not stop the
//! next run, and commands are validated in the tick.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use antenna_core::config::Config;
use antenna_core::engine::{CommandRefusal, Engine, EngineCommand};
use antenna_hw::Plant;
use antenna_hw::telemetry::AntennaState;
use antenna_hw::telemetry::ipc::{EngineEndpoint, IpcError, RunMeta, StateSubscriber, node};
use iceoryx2::prelude::*;

fn prefix(test: &str) -> String {
    format!("telemetry-{}-{test}", std::process::id())
}

/// A configuration whose overrun limit a loaded machine cannot reach: these tests are about
/// the state, not this machine's timing (the cut is tested on a simulated clock).
fn loose_config() -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("telemetry-{}-loose.toml", std::process::id()));
    std::fs::write(&path, "[runtime]\nmax_overruns = 1000000000\n").unwrap();
    path
}

fn state(sequence: u64) -> AntennaState {
    AntennaState {
        tick: [sequence],
        sequence: [sequence],
        sequence_check: [sequence],
        time_s: [sequence as f64 * 1e-3],
        encoder_rad: [sequence as f64, -(sequence as f64)],
        ..Default::default()
    }
}

#[test]
fn every_sample_arrives_whole_and_in_order() {
    let p = prefix("order");
    let endpoint = EngineEndpoint::create(&p, &RunMeta::new(&Config::default(), "test")).unwrap();
    let subscriber = StateSubscriber::open(&p, 4096)
        .unwrap()
        .expect("the services exist");
    let meta = subscriber.meta().unwrap();
    // The meta is sent before the subscriber came: it arrives once the publisher connects.
    for k in 0..3000 {
        endpoint.publish(&state(k)).unwrap();
    }
    let meta = meta
        .or_else(|| subscriber.meta().unwrap())
        .expect("the run's meta");
    assert_eq!(meta.backend, "test");
    assert!(meta.config_toml.contains("[beam]"));
    let mut got = Vec::new();
    while let Some(s) = subscriber.receive().unwrap() {
        got.push(s);
    }
    assert_eq!(got.len(), 3000);
    for (k, s) in got.iter().enumerate() {
        s.check().unwrap();
        assert_eq!(s.sequence[0], k as u64);
        assert_eq!(s.encoder_rad, [k as f64, -(k as f64)]);
    }
    assert!(subscriber.has_publisher());
    drop(endpoint);
    assert!(!subscriber.has_publisher());
}

#[test]
fn a_second_engine_under_the_same_prefix_is_refused() {
    let p = prefix("twice");
    let meta = RunMeta::new(&Config::default(), "test");
    let _first = EngineEndpoint::create(&p, &meta).unwrap();
    match EngineEndpoint::create(&p, &meta) {
        Err(IpcError::AlreadyPublishing(name)) => assert!(name.ends_with("/state")),
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("two engines publish the same state"),
    }
}

/// A payload of another layout under the same service: refused when the port opens.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("antenna::AntennaState")]
#[repr(C)]
struct OlderState {
    version: u32,
    tick: u64,
}

#[test]
fn a_subscriber_of_another_layout_is_refused() {
    let p = prefix("layout");
    let _endpoint = EngineEndpoint::create(&p, &RunMeta::new(&Config::default(), "test")).unwrap();
    let (node, _) = node("antenna_test").unwrap();
    let name = ServiceName::new(&format!("{p}/state")).unwrap();
    let wrong = node
        .service_builder(&name)
        .publish_subscribe::<OlderState>()
        .open();
    let Err(e) = wrong else {
        panic!("another layout must be refused");
    };
    assert!(format!("{e:?}").contains("Incompatible"), "{e:?}");
    // The right type opens.
    assert!(StateSubscriber::open(&p, 16).unwrap().is_some());
}

#[test]
fn a_process_killed_while_publishing_does_not_stop_the_next_run() {
    let p = prefix("sigkill");
    let mut child = Command::new(env!("CARGO_BIN_EXE_antenna"))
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
    let stats = std::env::temp_dir().join(format!("{p}.json"));
    let out = Command::new(env!("CARGO_BIN_EXE_antenna"))
        .args(["run", "--duration", "1", "--prefix", &p, "--stats-json"])
        .arg(&stats)
        .arg("--config")
        .arg(loose_config())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(v["published"], 1000);
    assert_eq!(v["publish_failures"], 0);
}

/// One engine tick on the twin.
fn tick(engine: &mut Engine, plant: &mut Plant) -> antenna_core::engine::EngineOutput {
    let f = *plant.frame();
    let out = engine.step(&f.engine_input());
    plant.step_voltage(out.voltage_v).unwrap();
    out
}

#[test]
fn commands_are_validated_and_a_target_is_reached_smoothly() {
    let config = Config::default();
    let mut engine = Engine::holding(&config).unwrap();
    let mut plant = Plant::new(config.clone()).unwrap();
    tick(&mut engine, &mut plant);
    let go = |target: [f64; 2], duration_s: f64| EngineCommand::SetTarget {
        target_rad: target,
        duration_s,
    };
    assert_eq!(
        engine.command(go([f64::NAN, 0.0], 1.0)),
        Err(CommandRefusal::NonFiniteTarget)
    );
    assert_eq!(
        engine.command(go([1.6, 0.0], 1.0)),
        Err(CommandRefusal::TargetOutOfRange)
    );
    assert_eq!(
        engine.command(go([0.5, 0.0], 0.05)),
        Err(CommandRefusal::MoveTooFast)
    );
    assert_eq!(
        engine.command(go([1.0, 0.0], 0.2)),
        Err(CommandRefusal::MoveTooFast)
    );
    assert_eq!(
        engine.command(EngineCommand::StopTask),
        Err(CommandRefusal::NoTask)
    );
    engine.command(go([0.3, -0.1], 1.0)).unwrap();
    // The reference moves from where it was to the target in the move's time, monotonically,
    // and the motors follow.
    let mut last = 0.0;
    for k in 1..=1500u64 {
        let out = tick(&mut engine, &mut plant);
        assert!(out.control.fault.is_none());
        let r = out.reference[0].position;
        assert!(r >= last - 1e-12, "the reference went back at tick {k}");
        last = r;
        if k == 500 {
            assert!(r > 0.05 && r < 0.25, "halfway: {r}");
        }
    }
    assert!((last - 0.3).abs() < 1e-12);
    let theta = plant.frame().encoder_rad;
    assert!(
        (theta[0] - 0.3).abs() < 0.01 && (theta[1] + 0.1).abs() < 0.01,
        "{theta:?}"
    );
    // A task owns the mode and the target while it runs.
    engine.command(EngineCommand::StartTask).unwrap();
    assert!(engine.task_running());
    assert_eq!(
        engine.command(EngineCommand::SetMode(
            antenna_core::config::ControlMode::MotorOnly
        )),
        Err(CommandRefusal::TaskRunning)
    );
    assert_eq!(
        engine.command(go([0.1, 0.0], 1.0)),
        Err(CommandRefusal::TaskRunning)
    );
    engine.command(EngineCommand::StopTask).unwrap();
}

#[test]
fn antenna_record_attaches_to_a_running_engine_and_records_it_to_its_end() {
    let p = prefix("record");
    let dir = std::env::temp_dir().join(format!("antenna-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("attached.mcap");
    let mut engine = Command::new(env!("CARGO_BIN_EXE_antenna"))
        .args(["run", "--duration", "4", "--prefix", &p, "--config"])
        .arg(loose_config())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let recorder = Command::new(env!("CARGO_BIN_EXE_antenna"))
        .args(["record", "--prefix", &p, "--wait", "20"])
        .arg(&log)
        .output()
        .unwrap();
    assert!(engine.wait().unwrap().success());
    assert!(
        recorder.status.success(),
        "{}",
        String::from_utf8_lossy(&recorder.stderr)
    );
    let contents = antenna_hw::logging::read_log(&log).unwrap();
    assert!(contents.truncated.is_none());
    // From whenever it attached to the engine's last tick, nothing missing.
    assert!(contents.states.len() > 2_000, "{}", contents.states.len());
    assert!(contents.state_gaps().is_empty());
    assert_eq!(contents.states.last().unwrap().tick[0], 3_999);
    // The configuration came from the engine's meta service.
    assert!(contents.config().unwrap().is_ok());
}
