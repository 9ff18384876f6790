//! The runner's tick loop allocates nothing, with the session's sources and observers, on the
//! twin and on the robot's drivers (their fault paths and the bounded wait for the stop
//! included); iceoryx2 allocates one small block per published sample.

mod common;
mod fakes;
mod pty;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::*;

struct Counting;
thread_local! {
    // Per thread: the test harness runs tests on parallel threads.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(|a| a.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_runners_tick_loop_does_not_allocate() {
    use antenna_core::config::Config;
    use antenna_core::engine::Engine;
    use antenna_hw::runtime::{
        RunnerConfig, SafetyMonitor, SimulatedClock, TimingStats, observe_fn, run,
    };
    use antenna_hw::session::TapLog;
    let config = Config::default();
    let mut engine = Engine::new(&config).unwrap();
    let mut t = plant(config.clone());
    let monitor = SafetyMonitor::new(&config);
    let stats = TimingStats::new();
    let stop = std::sync::atomic::AtomicBool::new(false);
    let runner = RunnerConfig {
        period_ns: 1_000_000,
        max_ticks: Some(5_000),
        max_overruns: 100,
    };
    let mut clock = SimulatedClock::new();
    let mut last: f64 = 0.0;
    let mut taps = TapLog::with_room(16);
    let before = allocations();
    let report = run(
        &mut t,
        &mut engine,
        &mut clock,
        &runner,
        &monitor,
        &stats,
        &stop,
        (),
        (
            &mut taps,
            observe_fn(|tick| last = f64::max(last, tick.state.encoder_rad[0])),
        ),
    );
    let after = allocations();
    assert!(report.fault.is_none());
    assert_eq!(report.timing.ticks, 5_000);
    assert!(last > 0.1, "the exploration's sweep moved the antenna");
    assert_eq!(after - before, 0, "allocations in the runner's loop");
}

#[test]
fn the_twins_truth_probe_taps_every_tick_without_allocating() {
    use antenna_core::config::Config;
    use antenna_core::engine::Engine;
    use antenna_hw::runtime::{RunnerConfig, SafetyMonitor, SimulatedClock, TimingStats, run};
    use antenna_hw::truth::{Probed, TruthTap};
    let config = Config::default();
    let mut engine = Engine::new(&config).unwrap();
    let mut t = plant(config.clone());
    let tap = TruthTap::new();
    let mut probed = Probed::new(&mut t, tap.clone());
    let monitor = SafetyMonitor::new(&config);
    let stats = TimingStats::new();
    let stop = std::sync::atomic::AtomicBool::new(false);
    let runner = RunnerConfig {
        period_ns: 1_000_000,
        max_ticks: Some(2_000),
        max_overruns: 100,
    };
    let mut clock = SimulatedClock::new();
    let before = allocations();
    let report = run(
        &mut probed,
        &mut engine,
        &mut clock,
        &runner,
        &monitor,
        &stats,
        &stop,
        (),
        (),
    );
    let after = allocations();
    assert!(report.fault.is_none());
    assert_eq!((tap.written(), tap.skipped()), (2_000, 0));
    assert_eq!(after - before, 0, "allocations in the probed runner's loop");
}

/// Publishing every tick's state and polling for commands, through the runner as the robot
/// does: iceoryx2 0.10's loan allocates one small reference-counted block per published sample
/// (its `ChunkMutSharedState`), exactly one, served by the allocator's thread cache, and a new
/// subscriber's connection allocates once; nothing else allocates.
#[test]
fn telemetry_allocates_only_iceoryx2s_one_block_per_published_sample() {
    use antenna_core::config::Config;
    use antenna_core::engine::Engine;
    use antenna_hw::protocol::meta::RunMeta;
    use antenna_hw::runtime::{RunnerConfig, SafetyMonitor, SimulatedClock, TimingStats, run};
    use antenna_hw::telemetry::ipc::{EngineEndpoint, META_CONNECT_TICKS, StateSubscriber};
    use antenna_hw::telemetry::{Commands, Publish};
    let config = Config::default();
    let (monitor, stats) = (SafetyMonitor::new(&config), TimingStats::new());
    let stop = std::sync::atomic::AtomicBool::new(false);
    let prefix = format!("noalloc-{}", std::process::id());
    let endpoint = EngineEndpoint::create(&prefix, &RunMeta::new(&config, "test")).unwrap();
    let subscriber = StateSubscriber::open(&prefix, 4096).unwrap().unwrap();
    let mut engine = Engine::new(&config).unwrap();
    let mut t = plant(config.clone());
    let mut clock = SimulatedClock::new();
    let mut publish = Publish::new(&endpoint);
    let mut commands = Commands::new(&endpoint);
    // Connecting a new subscriber allocates (once per subscriber, in iceoryx2): the state's at
    // the first sample, the meta's within META_CONNECT_TICKS.
    let warm_up = 2 * META_CONNECT_TICKS as u64;
    let runner = |ticks| RunnerConfig {
        period_ns: 1_000_000,
        max_ticks: Some(ticks),
        max_overruns: 100,
    };
    run(
        &mut t,
        &mut engine,
        &mut clock,
        &runner(warm_up),
        &monitor,
        &stats,
        &stop,
        &mut commands,
        &mut publish,
    );
    let before = allocations();
    let report = run(
        &mut t,
        &mut engine,
        &mut clock,
        &runner(2_000),
        &monitor,
        &stats,
        &stop,
        &mut commands,
        &mut publish,
    );
    assert_eq!(
        allocations() - before,
        2_000,
        "one block per sample, none else"
    );
    assert!(report.fault.is_none() && publish.failures == 0);
    assert!(commands.first_error.is_none());
    let mut received = 0;
    while subscriber.receive().unwrap().is_some() {
        received += 1;
    }
    assert_eq!(received, 2_000 + warm_up);
}

/// The robot backend against the fakes, through the runner: reads, writes, a device's fault,
/// the cut and the stop (its bounded wait too), counted on the tick thread alone (the fakes
/// run on their own threads).
#[test]
fn the_robot_drivers_allocate_nothing_on_the_tick_and_fault_paths() {
    use antenna_core::engine::Engine;
    use antenna_core::hardware::HardwareError;
    use antenna_hw::robot::SerialNetFtHardware;
    use antenna_hw::runtime::{
        MonotonicClock, RunnerConfig, SafetyFault, SafetyMonitor, TimingStats, observe_fn, run,
    };
    use fakes::{Sensor, rig};
    use std::sync::atomic::{AtomicBool, Ordering};
    for (sensor, deaf) in [(Sensor::Garbage, false), (Sensor::Good, true)] {
        let rig = rig(sensor, deaf, 0.05);
        let mut hw = SerialNetFtHardware::open(&rig.config).unwrap();
        let mut engine = Engine::holding(&rig.config).unwrap();
        let (monitor, stats) = (SafetyMonitor::new(&rig.config), TimingStats::new());
        let (stop, switch) = (AtomicBool::new(false), rig.switch.clone());
        let runner = RunnerConfig {
            period_ns: 1_000_000,
            max_ticks: Some(3_000),
            max_overruns: 100_000,
        };
        let before = allocations();
        let report = run(
            &mut hw,
            &mut engine,
            &mut MonotonicClock,
            &runner,
            &monitor,
            &stats,
            &stop,
            (),
            observe_fn(|t| {
                if t.info.index == 200 {
                    switch.store(true, Ordering::Relaxed);
                }
            }),
        );
        let after = allocations();
        rig.done.store(true, Ordering::Relaxed);
        rig.board.join().unwrap();
        rig.sensor.join().unwrap();
        // The garbage goes stale; on a loaded machine, whose tick thread falls behind the
        // fake's stream, the same garbage may first be a flood. Either is the fault path.
        assert!(
            matches!(
                report.fault,
                Some(SafetyFault::Hardware(
                    HardwareError::Stale { .. }
                        | HardwareError::Flooded { .. }
                        | HardwareError::CommandsDropped { .. }
                ))
            ),
            "{:?}",
            report.fault
        );
        assert_eq!(report.motors_stopped, !deaf, "{:?}", report.stop_error);
        assert_eq!(
            after - before,
            0,
            "allocations with {sensor:?}, deaf board {deaf}"
        );
    }
}

/// The live Foxglove view's feed on the tick: a full queue (a view that fell behind, or one
/// that never reads) drops the state and counts it, without waiting and without allocating;
/// a view that ended (its queue's other end gone) costs the same.
#[cfg(feature = "foxglove")]
#[test]
fn the_live_views_feed_drops_on_a_full_queue_without_waiting_or_allocating() {
    use antenna_core::config::Config;
    use antenna_core::engine::Engine;
    use antenna_hw::runtime::{RunnerConfig, SafetyMonitor, SimulatedClock, TimingStats, run};
    use antenna_hw::telemetry::foxglove::Feed;
    let config = Config::default();
    let runner = RunnerConfig {
        period_ns: 1_000_000,
        max_ticks: Some(5_000),
        max_overruns: 100,
    };
    let ticks = |feed: &mut Feed| {
        let mut engine = Engine::holding(&config).unwrap();
        let mut t = plant(config.clone());
        let (monitor, stats) = (SafetyMonitor::new(&config), TimingStats::new());
        let stop = std::sync::atomic::AtomicBool::new(false);
        // (A simulated clock's time line is shared: made before the count.)
        let mut clock = SimulatedClock::new();
        let before = allocations();
        let report = run(
            &mut t,
            &mut engine,
            &mut clock,
            &runner,
            &monitor,
            &stats,
            &stop,
            (),
            &mut *feed,
        );
        let allocated = allocations() - before;
        assert_eq!(report.timing.ticks, 5_000);
        allocated
    };
    // Nobody reads the queue: were a full queue to wait, this run would never end.
    let (mut feed, queue) = Feed::bounded(64);
    assert_eq!(ticks(&mut feed), 0, "allocations in the feed");
    assert_eq!((feed.queued, feed.dropped), (64, 5_000 - 64));
    let kept: Vec<u64> = queue.try_iter().map(|s| s.tick[0]).collect();
    assert_eq!(
        kept,
        (0..64).collect::<Vec<u64>>(),
        "the first states are kept, whole"
    );
    // The view is gone.
    let (mut feed, queue) = Feed::bounded(64);
    drop(queue);
    assert_eq!(ticks(&mut feed), 0, "allocations in the feed");
    assert_eq!((feed.queued, feed.dropped), (0, 5_000));
}
