//! `antenna`: the engine on the robot (or on its twin) at 1 kHz.
//!
//! ```text
//! antenna run     [--config FILE] [--duration SECONDS] [--stats-json PATH] [--explore]
//!                 [--clock monotonic|relative] [--inject KIND@TICK]
//!                 [--record LOG.mcap] [--prefix NAME] [--no-publish]
//! antenna explore [same options as run]
//! antenna check   --config FILE
//! antenna record  LOG.mcap [--prefix NAME] [--duration SECONDS] [--wait SECONDS]
//! antenna info    LOG.mcap
//! antenna recover LOG.mcap OUT.mcap
//! antenna replay  LOG.mcap [--config FILE]
//! ```
//!
//! `run` and `explore` publish the state of every tick on the iceoryx2 service
//! `PREFIX/state` (`antenna` by default; `--no-publish` turns it off) and take operator
//! commands on `PREFIX/command`; `--record` writes the run to an MCAP log (from a recorder
//! thread subscribed to the state on a paced run, in the tick thread on a simulated one).
//! `record` attaches to a running engine and records it until it ends (or SIGINT); `info`
//! describes a log (channels, counts, duration, gaps, truncation); `recover` rewrites a
//! truncated log up to its last whole chunk; `replay` runs a log's sensor readings through a
//! new engine and reports the first tick whose computed state differs from the recording.
//!
//! `run` holds the antenna still (or runs the exploration task with `--explore`) on the
//! hardware the configuration names (`[hardware] backend`; without `--config`, the twin of the
//! paper's antenna) until the duration, a fault, or SIGINT/SIGTERM; `explore` runs the
//! exploration task to its end and prints its taps; `check` validates a configuration and
//! probes the hardware without moving it. A configuration that is wrong is refused before
//! anything moves, with the key named. `--inject` is a drill on the twin: `non_finite`,
//! `stale`, `limit_switch`, `wrench_range`, `panic` or `stall_us=N` from tick TICK on.
//! `--clock relative` paces with a relative sleep instead of absolute deadlines (the
//! benchmark's baseline). Exit status: 0 after a clean end or a signal, 1 after a fault (or a
//! replay that differs), 2 for bad usage, configuration or an unreadable log.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use antenna_core::config::{Config, HardwareBackend};
use antenna_core::engine::Engine;
use antenna_hw::Hardware;
use antenna_hw::logging::recorder::{self, RecordReport};
use antenna_hw::logging::{self, LogSummary, LogWriter};
use antenna_hw::runtime::inject::{FaultInjector, Injection};
use antenna_hw::runtime::rt::{self, RealTimeRequest};
use antenna_hw::runtime::{
    Clock, MonotonicClock, RelativeSleepClock, RunReport, RunnerConfig, SafetyMonitor,
    SimulatedClock, TimingStats, run, signals,
};
use antenna_hw::telemetry::Telemetry;
use antenna_hw::telemetry::ipc::{EngineEndpoint, RunMeta, StateSubscriber};
use antenna_hw::twin::Plant;

const COMMANDS: [&str; 8] = [
    "run", "explore", "check", "record", "info", "recover", "replay", "help",
];

struct Args {
    command: String,
    /// Positional arguments (logs).
    paths: Vec<String>,
    config: Option<String>,
    duration_s: Option<f64>,
    wait_s: f64,
    stats_json: Option<String>,
    explore: bool,
    relative_clock: bool,
    inject: Option<(Injection, u64)>,
    record: Option<PathBuf>,
    prefix: String,
    publish: bool,
}

fn usage() -> String {
    "usage: antenna run [--config FILE] [--duration SECONDS] [--stats-json PATH] [--explore] \
     [--clock monotonic|relative] [--inject KIND@TICK] [--record LOG.mcap] [--prefix NAME] \
     [--no-publish]\n       antenna explore [the options of run]\n       antenna check --config FILE\n       \
     antenna record LOG.mcap [--prefix NAME] [--duration SECONDS] [--wait SECONDS]\n       \
     antenna info LOG.mcap\n       antenna recover LOG.mcap OUT.mcap\n       \
     antenna replay LOG.mcap [--config FILE]"
        .into()
}

fn positive(flag: &str, v: &str) -> Result<f64, String> {
    let d: f64 = v
        .parse()
        .map_err(|_| format!("{flag}: not a number: {v}"))?;
    if !(d.is_finite() && d > 0.0) {
        return Err(format!("{flag} must be positive, got {v}"));
    }
    Ok(d)
}

fn parse(argv: &[String]) -> Result<Args, String> {
    let mut it = argv.iter();
    let command = it.next().ok_or_else(usage)?.clone();
    if !COMMANDS.contains(&command.as_str()) {
        return Err(format!("unknown command `{command}`\n{}", usage()));
    }
    let mut a = Args {
        explore: command == "explore",
        command,
        paths: Vec::new(),
        config: None,
        duration_s: None,
        wait_s: 10.0,
        stats_json: None,
        relative_clock: false,
        inject: None,
        record: None,
        prefix: "antenna".into(),
        publish: true,
    };
    while let Some(flag) = it.next() {
        let mut value = || it.next().cloned().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--config" => a.config = Some(value()?),
            "--duration" => a.duration_s = Some(positive(flag, &value()?)?),
            "--wait" => a.wait_s = positive(flag, &value()?)?,
            "--stats-json" => a.stats_json = Some(value()?),
            "--explore" => a.explore = true,
            "--record" => a.record = Some(PathBuf::from(value()?)),
            "--prefix" => a.prefix = value()?,
            "--no-publish" => a.publish = false,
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
            other if other.starts_with("--") => {
                return Err(format!("unknown option `{other}`\n{}", usage()));
            }
            path => a.paths.push(path.to_string()),
        }
    }
    let wanted = match a.command.as_str() {
        "record" | "info" | "replay" => 1,
        "recover" => 2,
        _ => 0,
    };
    if a.paths.len() != wanted {
        return Err(format!(
            "`{}` takes {wanted} path(s), got {}\n{}",
            a.command,
            a.paths.len(),
            usage()
        ));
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

/// What a run produced besides its report.
struct RunOutcome {
    report: RunReport,
    taps: Vec<String>,
    published: u64,
    publish_failures: u64,
    dead_nodes_cleaned: u64,
    /// The log written in the tick thread (a simulated run).
    direct_log: Option<Result<LogSummary, String>>,
    /// The recorder thread's report (a paced run).
    recording: Option<Result<RecordReport, String>>,
}

/// Run on a dedicated thread with the real-time setup, publishing (and recording) each tick.
fn go<H: Hardware + Send, C: Clock + Send>(
    hardware: &mut H,
    clock: &mut C,
    config: &Config,
    args: &Args,
    backend: &str,
) -> Result<RunOutcome, String> {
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
    let meta = RunMeta::new(config, backend);
    // A paced run records from a subscriber thread; a simulated one in the tick thread (no
    // deadline to keep, and no sample can be outrun).
    let record_in_thread = args.record.is_some() && paced;
    if record_in_thread && !args.publish {
        return Err(
            "--record on a paced run records the published state: drop --no-publish".into(),
        );
    }
    let direct_log = match (&args.record, paced) {
        (Some(path), false) => Some(LogWriter::create(path, &meta).map_err(|e| e.to_string())?),
        _ => None,
    };
    let recorder_done = AtomicBool::new(false);
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
    let (subscribed_tx, subscribed_rx) = mpsc::channel::<Result<(), String>>();
    std::thread::scope(|s| {
        let recorder = record_in_thread.then(|| {
            let path = args.record.clone().expect("record_in_thread");
            let (meta, prefix, done) = (meta.clone(), args.prefix.clone(), &recorder_done);
            s.spawn(move || -> Result<RecordReport, String> {
                // The engine's services exist once the tick thread says so.
                ready_rx.recv().map_err(|e| e.to_string())??;
                let subscriber = match StateSubscriber::open(
                    &prefix,
                    antenna_hw::telemetry::ipc::MAX_SUBSCRIBER_BUFFER,
                ) {
                    Ok(Some(sub)) => sub,
                    Ok(None) => {
                        let e = "the engine's services vanished".to_string();
                        let _ = subscribed_tx.send(Err(e.clone()));
                        return Err(e);
                    }
                    Err(e) => {
                        let _ = subscribed_tx.send(Err(e.to_string()));
                        return Err(e.to_string());
                    }
                };
                let _ = subscribed_tx.send(Ok(()));
                recorder::record(&subscriber, &path, Some(meta), done).map_err(|e| e.to_string())
            })
        });
        let tick_thread = s.spawn(move || -> Result<_, String> {
            let endpoint = if args.publish {
                match EngineEndpoint::create(&args.prefix, &meta) {
                    Ok(e) => Some(e),
                    Err(e) => {
                        let _ = ready_tx.send(Err(e.to_string()));
                        return Err(e.to_string());
                    }
                }
            } else {
                None
            };
            let dead_nodes_cleaned = endpoint.as_ref().map_or(0, |e| e.dead_nodes_cleaned);
            if record_in_thread {
                let _ = ready_tx.send(Ok(()));
                subscribed_rx
                    .recv()
                    .map_err(|e| format!("the recorder: {e}"))??;
            }
            if paced {
                for w in rt::apply(request) {
                    eprintln!("antenna: warning: {w}");
                }
            }
            // Sized before the run: the tick path does not allocate.
            let mut telemetry =
                Telemetry::new(endpoint, direct_log, config.exploration.points + 16);
            let report = run(
                hardware,
                &mut engine,
                clock,
                &runner,
                &monitor,
                &stats,
                stop,
                &mut telemetry,
            );
            let taps = telemetry
                .taps()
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
            let direct_log = match telemetry.finish() {
                Ok(Some(summary)) => Some(Ok(summary)),
                Ok(None) => None,
                Err(e) => Some(Err(e)),
            };
            Ok((
                report,
                taps,
                telemetry.samples(),
                telemetry.publish_failures,
                dead_nodes_cleaned,
                direct_log,
            ))
            // The endpoint goes with the telemetry: the recorder sees the publisher leave.
        });
        let ticked = tick_thread
            .join()
            .map_err(|_| "the tick thread panicked outside the runner".to_string());
        recorder_done.store(true, Ordering::Relaxed);
        let recording = recorder.map(|r| {
            r.join()
                .unwrap_or_else(|_| Err("the recorder thread panicked".into()))
        });
        let (report, taps, published, publish_failures, dead_nodes_cleaned, direct_log) = ticked??;
        Ok(RunOutcome {
            report,
            taps,
            published,
            publish_failures,
            dead_nodes_cleaned,
            direct_log,
            recording,
        })
    })
}

fn run_command(args: &Args) -> Result<ExitCode, String> {
    let config = load(args.config.as_deref())?;
    signals::install()?;
    let backend = config.hardware.backend;
    let sim_clock = SimulatedClock::new();
    let backend_name = format!("{backend:?}").to_lowercase();
    let outcome = match backend {
        HardwareBackend::Twin => {
            let plant = Plant::new(config.clone()).map_err(|e| e.to_string())?;
            let stall_clock = (!config.runtime.paced).then(|| sim_clock.clone());
            let mut hw = match args.inject {
                Some((kind, at)) => FaultInjector::new(plant, kind, at, stall_clock),
                None => FaultInjector::new(plant, Injection::Stall(0), u64::MAX, None),
            };
            let r = if !config.runtime.paced {
                go(
                    &mut hw,
                    &mut sim_clock.clone(),
                    &config,
                    args,
                    &backend_name,
                )?
            } else if args.relative_clock {
                go(
                    &mut hw,
                    &mut RelativeSleepClock,
                    &config,
                    args,
                    &backend_name,
                )?
            } else {
                go(&mut hw, &mut MonotonicClock, &config, args, &backend_name)?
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
            go(&mut hw, &mut MonotonicClock, &config, args, &backend_name)?
        }
        HardwareBackend::Comedi => comedi_run(&config, args)?,
    };
    let report = &outcome.report;
    for t in &outcome.taps {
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
    if report.operator_stop {
        eprintln!(
            "antenna: the operator stopped the motors; motors stopped: {}",
            report.motors_stopped
        );
    }
    if outcome.publish_failures > 0 {
        eprintln!(
            "antenna: warning: {} of {} states could not be published",
            outcome.publish_failures, outcome.published
        );
    }
    let mut log_failed = false;
    let mut recording = serde_json::Value::Null;
    match (&outcome.direct_log, &outcome.recording) {
        (Some(Ok(summary)), _) => {
            println!(
                "antenna: recorded {} states and {} events to {} ({} bytes)",
                summary.states,
                summary.events,
                summary.path.display(),
                summary.bytes
            );
            recording = summary_json(summary, None);
        }
        (_, Some(Ok(r))) => {
            println!(
                "antenna: recorded {} states and {} events to {} ({} bytes, {} lost, recorder CPU {:.2} % of a core)",
                r.summary.states,
                r.summary.events,
                r.summary.path.display(),
                r.summary.bytes,
                r.summary.lost_samples,
                100.0 * r.cpu_s / r.wall_s.max(1e-9)
            );
            recording = summary_json(&r.summary, Some(r));
        }
        (Some(Err(e)), _) | (_, Some(Err(e))) => {
            eprintln!("antenna: the recording failed: {e}");
            log_failed = true;
        }
        _ => {}
    }
    if let Some(path) = &args.stats_json {
        let extra = serde_json::json!({
            "backend": backend_name,
            "paced": config.runtime.paced,
            "clock": if args.relative_clock { "relative" } else { "monotonic" },
            "taps": outcome.taps.len(),
            "operator_stop": report.operator_stop,
            "published": if args.publish { outcome.published } else { 0 },
            "publish_failures": outcome.publish_failures,
            "dead_nodes_cleaned": outcome.dead_nodes_cleaned,
            "recording": recording,
        });
        write_stats(path, report, extra)?;
    }
    Ok(
        if report.fault.is_some() || !report.motors_stopped || log_failed {
            ExitCode::from(1)
        } else {
            ExitCode::SUCCESS
        },
    )
}

fn summary_json(s: &LogSummary, recorder: Option<&RecordReport>) -> serde_json::Value {
    serde_json::json!({
        "path": s.path.display().to_string(),
        "states": s.states,
        "events": s.events,
        "lost_samples": s.lost_samples,
        "bytes": s.bytes,
        "refused": recorder.map(|r| r.refused),
        "recorder_cpu_s": recorder.map(|r| r.cpu_s),
        "recorder_wall_s": recorder.map(|r| r.wall_s),
    })
}

#[cfg(feature = "comedi")]
fn comedi_run(config: &Config, args: &Args) -> Result<RunOutcome, String> {
    let mut hw =
        antenna_hw::drivers::comedi::ComediHardware::open(config).map_err(|e| e.to_string())?;
    go(&mut hw, &mut MonotonicClock, config, args, "comedi")
}

#[cfg(not(feature = "comedi"))]
fn comedi_run(_: &Config, _: &Args) -> Result<RunOutcome, String> {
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

/// `antenna record`: attach to a running engine and record it until it ends.
fn record_command(args: &Args) -> Result<ExitCode, String> {
    signals::install()?;
    let wait = Duration::from_secs_f64(args.wait_s);
    let subscriber = recorder::attach(&args.prefix, wait).map_err(|e| e.to_string())?;
    let stop = AtomicBool::new(false);
    let path = PathBuf::from(&args.paths[0]);
    let r = std::thread::scope(|s| {
        let watch = s.spawn(|| {
            let start = std::time::Instant::now();
            while !stop.load(Ordering::Relaxed) {
                if signals::stop_flag().load(Ordering::Relaxed)
                    || args
                        .duration_s
                        .is_some_and(|d| start.elapsed().as_secs_f64() >= d)
                {
                    stop.store(true, Ordering::Relaxed);
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        });
        let r = recorder::record(&subscriber, &path, None, &stop);
        stop.store(true, Ordering::Relaxed);
        let _ = watch.join();
        r
    })
    .map_err(|e| e.to_string())?;
    println!(
        "antenna: recorded {} states and {} events to {} ({} bytes, {} lost, {} refused, recorder CPU {:.2} % of a core)",
        r.summary.states,
        r.summary.events,
        r.summary.path.display(),
        r.summary.bytes,
        r.summary.lost_samples,
        r.refused,
        100.0 * r.cpu_s / r.wall_s.max(1e-9)
    );
    Ok(ExitCode::SUCCESS)
}

fn info_command(args: &Args) -> Result<ExitCode, String> {
    let contents = logging::read_log(&args.paths[0]).map_err(|e| e.to_string())?;
    print!("{}", logging::describe(&contents));
    Ok(ExitCode::SUCCESS)
}

fn recover_command(args: &Args) -> Result<ExitCode, String> {
    let r = logging::recover(&args.paths[0], &args.paths[1]).map_err(|e| e.to_string())?;
    println!(
        "antenna: {} messages ({} states) from {} whole chunks written to {}{}",
        r.messages,
        r.states,
        r.whole_chunks,
        args.paths[1],
        r.truncated
            .map(|why| format!("; the input was cut: {why}"))
            .unwrap_or_else(|| "; the input was whole".into())
    );
    Ok(ExitCode::SUCCESS)
}

fn replay_command(args: &Args) -> Result<ExitCode, String> {
    let contents = logging::read_log(&args.paths[0]).map_err(|e| e.to_string())?;
    let config = match &args.config {
        Some(path) => Some(load(Some(path))?),
        None => None,
    };
    let r = antenna_hw::replay::replay(&contents, config.as_ref()).map_err(|e| e.to_string())?;
    println!(
        "antenna: replayed {} of {} ticks; {} differ from the recording",
        r.ticks,
        contents.states.len(),
        r.mismatched_ticks
    );
    if let Some((tick, fields)) = &r.first_mismatch {
        println!(
            "antenna: first difference at tick {tick}: {}",
            fields.join(", ")
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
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
        "record" => record_command(&args),
        "info" => info_command(&args),
        "recover" => recover_command(&args),
        "replay" => replay_command(&args),
        "help" => {
            println!("{}", usage());
            Ok(ExitCode::SUCCESS)
        }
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
