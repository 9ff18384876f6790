//! The runner with the twin: timing statistics, the overrun policy, and every safety fault's
//! reaction within one tick, the motors at zero on every way out.

use std::sync::atomic::AtomicBool;

use antenna_core::config::{Config, PlantKind};
use antenna_core::engine::Engine;
use antenna_core::exploration::StopReason;
use antenna_hw::Hardware;
use antenna_hw::runtime::inject::{FaultInjector, Injection};
use antenna_hw::runtime::{
    MonotonicClock, Reaction, RunReport, RunnerConfig, SafetyFault, SafetyMonitor, SimulatedClock,
    Source, Step, TickInfo, TimingStats, observe_fn, run,
};
use antenna_twin::Plant;

const PERIOD: u64 = 1_000_000;

fn runner(ticks: u64) -> RunnerConfig {
    RunnerConfig {
        period_ns: PERIOD,
        max_ticks: Some(ticks),
        max_overruns: 100,
    }
}

/// Ends the run when the engine's task has ended (the engine is built with its task).
struct UntilTheTaskEnds;

impl Source for UntilTheTaskEnds {
    fn before_step(&mut self, _: &mut Step<'_>) {}
    fn done(&self, engine: &Engine) -> bool {
        engine.task().is_some_and(|t| t.is_finished())
    }
}

/// Run `engine` on the (possibly faulty) twin with a simulated clock; the report, the timing
/// of the ticks that wrote their command, and the twin's commanded voltage after.
fn simulate(
    config: &Config,
    engine: &mut Engine,
    injection: Option<(Injection, u64)>,
    runner_config: RunnerConfig,
) -> (RunReport, Vec<TickInfo>, [f64; 2]) {
    let clock = SimulatedClock::new();
    let plant = Plant::new(config.clone()).unwrap();
    let mut hw = match injection {
        Some((i, at)) => FaultInjector::new(plant, i, at, Some(clock.clone())),
        None => FaultInjector::new(plant, Injection::Stall(0), u64::MAX, None),
    };
    let stats = TimingStats::new();
    let stop = AtomicBool::new(false);
    let mut ticks = Vec::new();
    let report = run(
        &mut hw,
        engine,
        &mut clock.clone(),
        &runner_config,
        &SafetyMonitor::new(config),
        &stats,
        &stop,
        UntilTheTaskEnds,
        observe_fn(|t| {
            if !t.verdict.cut {
                ticks.push(t.info)
            }
        }),
    );
    let commanded = hw.inner.commanded_voltage_v();
    (report, ticks, commanded)
}

#[test]
fn a_minute_at_1khz_reports_its_timing() {
    let config = Config::default();
    let mut engine = Engine::holding(&config).unwrap();
    let (report, ticks, commanded) = simulate(&config, &mut engine, None, runner(60_000));
    assert!(report.fault.is_none(), "{:?}", report.fault);
    let t = report.timing;
    assert_eq!(t.ticks, 60_000);
    assert_eq!(t.overruns, 0);
    // Simulated time: every wake-up on its deadline.
    assert_eq!(
        (t.jitter_p50_us, t.jitter_p999_us, t.jitter_max_us),
        (0.0, 0.0, 0.0)
    );
    assert!(
        ticks
            .windows(2)
            .all(|w| w[1].deadline_ns - w[0].deadline_ns == PERIOD)
    );
    assert!(report.motors_stopped);
    assert_eq!(commanded, [0.0, 0.0]);
}

#[test]
fn a_slow_tick_skips_whole_periods_and_never_bursts() {
    let config = Config::default();
    let mut engine = Engine::holding(&config).unwrap();
    // Tick 100 takes 3.5 periods: the deadlines of ticks 101, 102 and 103 have passed when it
    // ends, so those 3 periods are skipped and tick 101 runs at the 4th.
    let stall = Some((Injection::Stall(3 * PERIOD + PERIOD / 2), 100));
    let (report, ticks, _) = simulate(&config, &mut engine, stall, runner(1_000));
    assert!(report.fault.is_none());
    assert_eq!(report.timing.overruns, 3);
    let gaps: Vec<u64> = ticks
        .windows(2)
        .map(|w| w[1].deadline_ns - w[0].deadline_ns)
        .collect();
    assert_eq!(gaps[100], 4 * PERIOD);
    assert!(
        gaps.iter()
            .enumerate()
            .all(|(i, &g)| i == 100 || g == PERIOD)
    );
    // No catch-up: consecutive wake-ups are never closer than a period.
    assert!(
        ticks
            .windows(2)
            .all(|w| w[1].wake_ns - w[0].wake_ns >= PERIOD)
    );
    assert_eq!(
        ticks[101].wake_ns, ticks[101].deadline_ns,
        "on time after the skip"
    );
}

#[test]
fn overruns_beyond_the_limit_cut_the_motors() {
    let config = Config::default();
    let mut engine = Engine::holding(&config).unwrap();
    let mut r = runner(1_000);
    r.max_overruns = 2;
    let stall = Some((Injection::Stall(5 * PERIOD), 50));
    let (report, ticks, commanded) = simulate(&config, &mut engine, stall, r);
    assert_eq!(report.fault, Some(SafetyFault::Overruns(5)));
    assert_eq!(ticks.len(), 51);
    assert_eq!(commanded, [0.0, 0.0]);
}

/// An injected fault at tick 300 of a run holding the antenna: cut at that tick.
fn cut_at_300(injection: Injection) -> (RunReport, Vec<TickInfo>, [f64; 2]) {
    let mut config = Config::default();
    config.simulation.plant = PlantKind::Modal;
    let mut engine = Engine::holding(&config).unwrap();
    simulate(&config, &mut engine, Some((injection, 300)), runner(1_000))
}

#[test]
fn sensor_faults_cut_the_motors_within_the_tick() {
    for (injection, name) in [
        (Injection::NonFinite, "non_finite_sensor"),
        (Injection::Stale, "hardware"),
        (Injection::LimitSwitch, "limit_switch"),
        (Injection::Panic, "panic"),
    ] {
        let (report, ticks, commanded) = cut_at_300(injection);
        let fault = report.fault.clone().unwrap();
        assert_eq!(fault.name(), name);
        assert_eq!(fault.reaction(), Reaction::Cut);
        // Ticks 0-299 wrote their commands; at 300 nothing more was written.
        assert_eq!(ticks.len(), 300, "{name}");
        assert!(
            report.fault_tick.is_none_or(|t| t == 300),
            "{name}: {:?}",
            report.fault_tick
        );
        assert!(report.motors_stopped && commanded == [0.0, 0.0], "{name}");
    }
}

#[test]
fn a_saturated_actuator_cuts_the_motors() {
    let mut config = Config::default();
    config.simulation.plant = PlantKind::Modal;
    // A motor that cannot follow: 0.05 V of authority against 0.48 V of friction.
    config.motors.azimuth.saturation_v = 0.05;
    config.exploration.settle_s = 0.0;
    let mut engine = Engine::new(&config).unwrap();
    let (report, ticks, commanded) = simulate(&config, &mut engine, None, runner(5_000));
    assert_eq!(report.fault.as_ref().map(|f| f.name()), Some("controller"));
    // Cut at the tick the controller faulted: it wrote nothing then.
    assert_eq!(ticks.len() as u64, report.fault_tick.unwrap());
    assert_eq!(commanded, [0.0, 0.0]);
}

#[test]
fn a_wrench_at_the_end_of_its_range_retracts_the_exploration() {
    let mut config = Config::default();
    config.simulation.plant = PlantKind::Modal;
    let mut engine = Engine::new(&config).unwrap();
    let r = runner(20_000);
    let (report, ticks, commanded) = simulate(
        &config,
        &mut engine,
        Some((Injection::WrenchRange, 1500)),
        r,
    );
    assert_eq!(
        report.fault.as_ref().map(|f| f.name()),
        Some("wrench_range")
    );
    let task = engine.task().unwrap();
    assert_eq!(task.stop_reason(), Some(StopReason::Safety));
    assert!(report.task_finished, "the task backed away and ended");
    assert!(ticks.len() > 1500);
    assert_eq!(commanded, [0.0, 0.0]);
}

#[test]
fn an_over_deflected_beam_retracts_the_exploration() {
    let mut config = Config::default();
    config.exploration.press_torque_nm = 1.0;
    config.exploration.press_max_deflection = 0.5;
    config.exploration.max_press_rad = 0.5;
    config.exploration.points = 1;
    let (s, c) = 0.4f64.sin_cos();
    config
        .objects
        .push(antenna_core::config::ObjectConfig::Cylinder {
            base_m: [0.74 * c - 0.03 * s, 0.74 * s + 0.03 * c, -0.2],
            axis: [0.0, 0.0, 1.0],
            radius_m: 0.03,
            length_m: 0.4,
        });
    let mut engine = Engine::new(&config).unwrap();
    let r = runner(30_000);
    let (report, _, commanded) = simulate(&config, &mut engine, None, r);
    assert_eq!(report.fault.as_ref().map(|f| f.name()), Some("deflection"));
    assert_eq!(
        engine.task().unwrap().stop_reason(),
        Some(StopReason::DeflectionLimit)
    );
    assert!(report.task_finished);
    assert_eq!(commanded, [0.0, 0.0]);
}

#[test]
fn a_paced_second_keeps_its_period_on_the_monotonic_clock() {
    let config = Config::default();
    let mut engine = Engine::holding(&config).unwrap();
    let mut plant = Plant::new(config.clone()).unwrap();
    let stats = TimingStats::new();
    let mut deadlines = Vec::new();
    let report = run(
        &mut plant,
        &mut engine,
        &mut MonotonicClock,
        // About the period grid, not this machine's load: no overrun limit.
        &RunnerConfig {
            max_overruns: u64::MAX,
            ..runner(1_000)
        },
        &SafetyMonitor::new(&config),
        &stats,
        &AtomicBool::new(false),
        (),
        observe_fn(|t| deadlines.push((t.info.deadline_ns, t.info.wake_ns))),
    );
    let t = report.timing;
    // Whatever the machine's load, deadlines stay on the period grid: every tick ran or was
    // counted as an overrun.
    assert_eq!(t.ticks, 1_000);
    let span = deadlines.last().unwrap().0 - deadlines[0].0;
    assert_eq!(span, (999 + t.overruns) * PERIOD);
    assert!(deadlines.iter().all(|(d, w)| w >= d), "never woken early");
    assert!(t.jitter_p50_us.is_finite() && t.jitter_max_us >= t.jitter_p999_us);
    assert_eq!(plant.commanded_voltage_v(), [0.0, 0.0]);
    assert!(plant.tick_s() > 0.0);
}

#[test]
fn the_statistics_can_be_read_while_the_run_goes() {
    let config = Config::default();
    let mut engine = Engine::holding(&config).unwrap();
    let mut plant = Plant::new(config.clone()).unwrap();
    let stats = TimingStats::new();
    let stop = AtomicBool::new(false);
    let monitor = SafetyMonitor::new(&config);
    let seen = std::thread::scope(|s| {
        let runner = s.spawn(|| {
            run(
                &mut plant,
                &mut engine,
                &mut MonotonicClock,
                &RunnerConfig {
                    max_overruns: u64::MAX,
                    ..runner(100_000)
                },
                &monitor,
                &stats,
                &stop,
                (),
                (),
            )
        });
        let mut seen = Vec::new();
        for _ in 0..5 {
            std::thread::sleep(std::time::Duration::from_millis(100));
            seen.push(stats.snapshot().ticks);
        }
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let report = runner.join().unwrap();
        assert!(report.signalled && report.motors_stopped);
        seen
    });
    assert!(seen.windows(2).all(|w| w[1] > w[0]), "{seen:?}");
    assert_eq!(plant.commanded_voltage_v(), [0.0, 0.0]);
}
