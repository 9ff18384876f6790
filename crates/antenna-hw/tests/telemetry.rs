//! The state in shared memory: a publisher and a subscriber exchange every sample in order, a
//! subscriber of another type is refused, and commands are validated in the tick. (A process
//! killed while publishing, and `antenna record`, are in `antenna-cli`'s tests.)

mod common;

use antenna_core::config::Config;
use antenna_core::engine::{CommandRefusal, Engine, EngineCommand, ReferenceSource};
use antenna_hw::protocol::meta::RunMeta;
use antenna_hw::protocol::state::AntennaState;
use antenna_hw::session::Drive;
use antenna_hw::telemetry::ipc::{EngineEndpoint, IpcError, StateSubscriber, node};
use antenna_twin::Plant;
use common::simulate;
use iceoryx2::prelude::*;

fn prefix(test: &str) -> String {
    format!("telemetry-{}-{test}", std::process::id())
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
fn the_live_state_serves_its_sixteen_subscribers_and_the_next_is_told_the_limit() {
    use antenna_hw::telemetry::ipc::MAX_SUBSCRIBERS;
    let p = prefix("limit");
    let _endpoint = EngineEndpoint::create(&p, &RunMeta::new(&Config::default(), "test")).unwrap();
    let mut subscribers: Vec<_> = (0..MAX_SUBSCRIBERS)
        .map(|k| {
            StateSubscriber::open(&p, 16)
                .unwrap_or_else(|e| panic!("subscriber {k}: {e}"))
                .expect("the services exist")
        })
        .collect();
    assert_eq!(subscribers.len(), 16);
    let Err(err) = StateSubscriber::open(&p, 16) else {
        panic!("a seventeenth subscriber was admitted");
    };
    assert_eq!(
        err,
        IpcError::TooManySubscribers {
            service: format!("{p}/state"),
            max: 16
        }
    );
    assert!(err.to_string().contains("16 subscribers"), "{err}");
    // One leaves, another comes.
    subscribers.pop();
    assert!(StateSubscriber::open(&p, 16).unwrap().is_some());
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
fn commands_are_validated_and_a_target_is_reached_smoothly() {
    let config = Config::default();
    let mut engine = Engine::holding(&config).unwrap();
    let mut plant = Plant::new(config.clone()).unwrap();
    simulate(&mut plant, &mut engine, Drive::Hold, Some(1), &[]);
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
    let (outcome, _) = simulate(&mut plant, &mut engine, Drive::Hold, Some(1500), &[]);
    assert!(outcome.report.fault.is_none());
    let mut last = 0.0;
    for (k, s) in outcome.states.iter().enumerate() {
        let r = s.reference_rad[0];
        assert!(r >= last - 1e-12, "the reference went back at tick {k}");
        last = r;
        if k == 500 {
            assert!(r > 0.05 && r < 0.25, "halfway: {r}");
        }
    }
    // The move's ticks say where their reference came from; after it, the engine holds.
    assert_eq!(
        outcome.states[500].reference_source[0],
        ReferenceSource::Target.code()
    );
    assert_eq!(
        outcome.states[1499].reference_source[0],
        ReferenceSource::Hold.code()
    );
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
