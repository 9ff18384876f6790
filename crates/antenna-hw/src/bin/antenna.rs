//! `antenna`: the engine on the robot (or on its twin) at 1 kHz.
//!
//! ```text
//! antenna run     [--config FILE] [--duration SECONDS] [--stats-json PATH] [--explore]
//!                 [--clock monotonic|relative] [--inject KIND@TICK]
//! antenna explore [--config FILE] [--stats-json PATH]
//! antenna check   --config FILE
//! ```
//!
//! `run` holds the antenna still (or runs the exploration task with `--explore`) on the
//! hardware the configuration names (`[hardware] backend`; without `--config`, the twin of the
//! paper's antenna) until the duration, a fault, or SIGINT/SIGTERM; `explore` runs the
//! exploration task to its end and prints its taps; `check` validates a configuration and
//! probes the hardware without moving it. A configuration that is wrong is refused before
//! anything moves, with the key named. `--inject` is a drill on the twin: `non_finite`,
//! `stale`, `limit_switch`, `wrench_range`, `panic` or `stall_us=N` from tick TICK on.
//! `--clock relative` paces with a relative sleep instead of absolute deadlines (the
//! benchmark's baseline). Exit status: 0 after a clean end or a signal, 1 after a fault, 2 for
//! bad usage or configuration.

use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use antenna_core::config::{Config, HardwareBackend};
use antenna_core::engine::Engine;
use antenna_core::exploration::{ContactedPoint, TaskEvent};
use antenna_hw::Hardware;
use antenna_hw::runtime::inject::{FaultInjector, Injection};
use antenna_hw::runtime::rt::{self, RealTimeRequest};
use antenna_hw::runtime::{
    Clock, MonotonicClock, RelativeSleepClock, RunReport, RunnerConfig, SafetyMonitor,
    SimulatedClock, TimingStats, run, signals,
};
use antenna_hw::twin::Plant;

struct Args {
    command: String,
    config: Option<String>,
    duration_s: Option<f64>,
    stats_json: Option<String>,
    explore: bool,
    relative_clock: bool,
    inject: Option<(Injection, u64)>,
}

fn usage() -> String {
    "usage: antenna run [--config FILE] [--duration SECONDS] [--stats-json PATH] [--explore] \
     [--clock monotonic|relative] [--inject KIND@TICK]\n       antenna explore [--config FILE] \
     [--stats-json PATH]\n       antenna check --config FILE"
        .into()
}

fn parse(argv: &[String]) -> Result<Args, String> {
    let mut it = argv.iter();
    let command = it.next().ok_or_else(usage)?.clone();
    if !["run", "explore", "check"].contains(&command.as_str()) {
        return Err(format!("unknown command `{command}`\n{}", usage()));
    }
    let mut a = Args {
        explore: command == "explore",
        command,
        config: None,
        duration_s: None,
        stats_json: None,
        relative_clock: false,
        inject: None,
    };
    while let Some(flag) = it.next() {
        let mut value = || it.next().cloned().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--config" => a.config = Some(value()?),
            "--duration" => {
                let v = value()?;
                let d: f64 = v
                    .parse()
                    .map_err(|_| format!("--duration: not a number: {v}"))?;
                if !(d.is_finite() && d > 0.0) {
                    return Err(format!("--duration must be positive, got {v}"));
                }
                a.duration_s = Some(d);
            }
            "--stats-json" => a.stats_json = Some(value()?),
            "--explore" => a.explore = true,
            "--clock" => match value()?.as_str() {
                "monotonic" => a.relative_clock = false,
                "relative" => a.relative_clock = true,
                other => return Err(format!("--clock: monotonic or relative, got {other}")),
            },
            "--inject" => {
                let v = value()?;
                let (kind, tick) = v
                    .split_once('@')
                    .ok_or(format!("--inject KIND@TICK, got {v}"))?;
                let injection =
                    Injection::parse(kind).ok_or(format!("--inject: unknown kind {kind}"))?;
                let tick = tick
                    .parse()
                    .map_err(|_| format!("--inject: bad tick {tick}"))?;
                a.inject = Some((injection, tick));
            }
            other => return Err(format!("unknown option `{other}`\n{}", usage())),
        }
    }
    if a.command == "check" && a.config.is_none() {
        return Err("check needs --config FILE".into());
    }
    Ok(a)
}

fn load(path: Option<&str>) -> Result<Config, String> {
    let Some(path) = path else {
        return Ok(Config::default());
    };
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    Config::from_toml_str(&text).map_err(|e| format!("{path}: {e}"))
}

fn write_stats(path: &str, report: &RunReport, extra: serde_json::Value) -> Result<(), String> {
    let t = &report.timing;
    let mut v = serde_json::json!({
        "ticks": t.ticks,
        "overruns": t.overruns,
        "jitter_p50_us": t.jitter_p50_us,
        "jitter_p99_us": t.jitter_p99_us,
        "jitter_p999_us": t.jitter_p999_us,
        "jitter_max_us": t.jitter_max_us,
        "tick_work_p50_us": t.tick_work_p50_us,
        "tick_work_p999_us": t.tick_work_p999_us,
        "tick_work_max_us": t.tick_work_max_us,
        "fault": report.fault.as_ref().map(|f| f.name()),
        "fault_detail": report.fault.as_ref().map(|f| f.to_string()),
        "fault_tick": report.fault_tick,
        "signalled": report.signalled,
        "task_finished": report.task_finished,
        "last_command_v": report.last_command_v,
        "motors_stopped": report.motors_stopped,
    });
    if let (Some(obj), serde_json::Value::Object(more)) = (v.as_object_mut(), extra) {
        obj.extend(more);
    }
    if let Some(dir) = std::path::Path::new(path).parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{path}: {e}"))?;
    }
    std::fs::write(path, serde_json::to_string_pretty(&v).expect("json") + "\n")
        .map_err(|e| format!("{path}: {e}"))
}

/// Run on a dedicated thread with the real-time setup; the report and what the taps were.
fn go<H: Hardware + Send, C: Clock + Send>(
    hardware: &mut H,
    clock: &mut C,
    config: &Config,
    args: &Args,
) -> Result<(RunReport, Vec<String>), String> {
    let mut engine = if args.explore {
        Engine::new(config)
    } else {
        Engine::holding(config)
    }
    .map_err(|e| e.to_string())?;
    let period_ns = (config.simulation.tick_s * 1e9).round() as u64;
    let runner = RunnerConfig {
        period_ns,
        max_ticks: args
            .duration_s
            .map(|d| (d / config.simulation.tick_s).round() as u64),
        max_overruns: config.runtime.max_overruns,
        end_with_task: args.explore,
    };
    let monitor = SafetyMonitor::new(config);
    let stats = TimingStats::new();
    let stop: &AtomicBool = signals::stop_flag();
    let request = RealTimeRequest {
        priority: config.runtime.realtime_priority,
        cpu: config.runtime.cpu,
        lock_memory: config.runtime.lock_memory,
    };
    let paced = config.runtime.paced;
    std::thread::scope(|s| {
        s.spawn(|| {
            if paced {
                for w in rt::apply(request) {
                    eprintln!("antenna: warning: {w}");
                }
            }
            // Sized before the run: the tick path does not allocate.
            let mut taps: Vec<ContactedPoint> = Vec::with_capacity(config.exploration.points + 16);
            let report = run(
                hardware,
                &mut engine,
                clock,
                &runner,
                &monitor,
                &stats,
                stop,
                |_, _, out| {
                    if let Some(TaskEvent::Tapped(p)) = out.task.and_then(|t| t.event)
                        && taps.len() < taps.capacity()
                    {
                        taps.push(p);
                    }
                },
            );
            let taps = taps
                .iter()
                .map(|p| {
                    format!(
                        "tap {}: x_c {:.3} m, point [{:.4}, {:.4}, {:.4}] m",
                        p.index,
                        p.contact.arc_length_m,
                        p.position_m[0],
                        p.position_m[1],
                        p.position_m[2]
                    )
                })
                .collect();
            (report, taps)
        })
        .join()
        .map_err(|_| "the tick thread panicked outside the runner".to_string())
    })
}

fn run_command(args: &Args) -> Result<ExitCode, String> {
    let config = load(args.config.as_deref())?;
    signals::install()?;
    let backend = config.hardware.backend;
    let sim_clock = SimulatedClock::new();
    let (report, taps) = match backend {
        HardwareBackend::Twin => {
            let plant = Plant::new(config.clone()).map_err(|e| e.to_string())?;
            let stall_clock = (!config.runtime.paced).then(|| sim_clock.clone());
            let mut hw = match args.inject {
                Some((kind, at)) => FaultInjector::new(plant, kind, at, stall_clock),
                None => FaultInjector::new(plant, Injection::Stall(0), u64::MAX, None),
            };
            let r = if !config.runtime.paced {
                go(&mut hw, &mut sim_clock.clone(), &config, args)?
            } else if args.relative_clock {
                go(&mut hw, &mut RelativeSleepClock, &config, args)?
            } else {
                go(&mut hw, &mut MonotonicClock, &config, args)?
            };
            if hw.inner.commanded_voltage_v() != [0.0; 2] {
                return Err("the twin's motors were not stopped".into());
            }
            r
        }
        HardwareBackend::SerialNetft => {
            if args.inject.is_some() {
                return Err("--inject is a drill for the twin".into());
            }
            let mut hw =
                antenna_hw::robot::SerialNetFtHardware::open(&config).map_err(|e| e.to_string())?;
            go(&mut hw, &mut MonotonicClock, &config, args)?
        }
        HardwareBackend::Comedi => comedi_run(&config, args)?,
    };
    for t in &taps {
        println!("{t}");
    }
    let t = &report.timing;
    println!(
        "antenna: {} ticks, {} overruns; wake-up jitter p50 {:.0} us, p99 {:.0} us, p99.9 {:.0} us, max {:.0} us; tick work p99.9 {:.0} us",
        t.ticks,
        t.overruns,
        t.jitter_p50_us,
        t.jitter_p99_us,
        t.jitter_p999_us,
        t.jitter_max_us,
        t.tick_work_p999_us
    );
    if let Some(f) = &report.fault {
        eprintln!(
            "antenna: fault at tick {}: {f}; reaction: {:?}; motors stopped: {}",
            report.fault_tick.unwrap_or(0),
            f.reaction(),
            report.motors_stopped
        );
    }
    if report.signalled {
        eprintln!(
            "antenna: stopped by a signal; motors stopped: {}",
            report.motors_stopped
        );
    }
    if let Some(path) = &args.stats_json {
        let extra = serde_json::json!({
            "backend": format!("{backend:?}"),
            "paced": config.runtime.paced,
            "clock": if args.relative_clock { "relative" } else { "monotonic" },
            "taps": taps.len(),
        });
        write_stats(path, &report, extra)?;
    }
    Ok(if report.fault.is_some() || !report.motors_stopped {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

#[cfg(feature = "comedi")]
fn comedi_run(config: &Config, args: &Args) -> Result<(RunReport, Vec<String>), String> {
    let mut hw =
        antenna_hw::drivers::comedi::ComediHardware::open(config).map_err(|e| e.to_string())?;
    go(&mut hw, &mut MonotonicClock, config, args)
}

#[cfg(not(feature = "comedi"))]
fn comedi_run(_: &Config, _: &Args) -> Result<(RunReport, Vec<String>), String> {
    Err(
        "this antenna was built without the `comedi` feature (cargo build --features comedi)"
            .into(),
    )
}

fn check_command(args: &Args) -> Result<ExitCode, String> {
    let config = load(args.config.as_deref())?;
    println!(
        "configuration: valid ({} backend)",
        format!("{:?}", config.hardware.backend).to_lowercase()
    );
    match config.hardware.backend {
        HardwareBackend::Twin => {
            let plant = Plant::new(config.clone()).map_err(|e| e.to_string())?;
            let f = plant.frame();
            println!(
                "twin: {} elements, encoders {:?} rad, torque {:?} N m",
                config.simulation.elements, f.encoder_rad, f.wrench.torque_nm
            );
        }
        HardwareBackend::SerialNetft => {
            let mut hw =
                antenna_hw::robot::SerialNetFtHardware::open(&config).map_err(|e| e.to_string())?;
            println!("{}", hw.probe(1.0).map_err(|e| e.to_string())?);
        }
        HardwareBackend::Comedi => {
            comedi_check(&config)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(feature = "comedi")]
fn comedi_check(config: &Config) -> Result<(), String> {
    let hw =
        antenna_hw::drivers::comedi::ComediHardware::open(config).map_err(|e| e.to_string())?;
    println!("comedi: opened {:?}", hw.devices());
    Ok(())
}

#[cfg(not(feature = "comedi"))]
fn comedi_check(_: &Config) -> Result<(), String> {
    Err(
        "this antenna was built without the `comedi` feature (cargo build --features comedi)"
            .into(),
    )
}

fn main() -> ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let args = match parse(&argv) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("antenna: {e}");
            return ExitCode::from(2);
        }
    };
    let result = match args.command.as_str() {
        "check" => check_command(&args),
        _ => run_command(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("antenna: {e}");
            ExitCode::from(2)
        }
    }
}
