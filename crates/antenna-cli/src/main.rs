//! `antenna`: the engine on the robot (or on its twin) at 1 kHz, and its logs.
//!
//! A thin command line over `antenna-hw`: the backend comes from [`antenna_hw::backend`], the
//! run from [`antenna_hw::session`] (the same session the Python bindings and replay use),
//! logs from [`antenna_hw::logging`]. What is here parses the arguments, prints, and turns
//! each kind of error into its exit status (see `antenna --help`).

use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use antenna_core::config::{Config, ConfigError};
use antenna_core::engine::{Engine, EngineError};
use antenna_core::experiments::{Experiment, ExperimentError, ExperimentKind, UnknownExperiment};
use antenna_hw::backend::{Backend, BackendError, Drill};
use antenna_hw::logging::recorder::{self, RecordError};
use antenna_hw::logging::{self, LogError, LogSummary};
use antenna_hw::replay::ReplayError;
use antenna_hw::robot::DeviceCounts;
use antenna_hw::runtime::inject::Injection;
use antenna_hw::runtime::{RunReport, SimulatedClock, Stuck, StuckHandler, signals};
use antenna_hw::session::{self, ClockChoice, Drive, LogOutcome, Outcome, SessionError, Settings};
use antenna_hw::telemetry::foxglove;
use clap::{Args, Parser, Subcommand, ValueEnum};

const EXIT_CODES: &str = "\
Exit status:
  0  the run ended cleanly (its duration, the task's end, a signal, an operator's stop);
     a log was read, recorded or recovered; a replay matched its recording
  1  the run ended on a fault (a safety cut, too many overruns, a device's error), the motors
     could not be confirmed at zero, the run's log failed, or a replay differs
  2  bad usage: an unknown subcommand or flag, a bad value (clap prints the usage)
  3  a configuration that cannot be read or is not physical (its key is named)
  4  a log that cannot be read, is not an antenna log, or cannot be replayed
  5  a device, a service or a file that could not be opened: the hardware, the iceoryx2
     prefix (another engine runs under it), the log to write, the signal handlers, the
     Foxglove view's address (taken or refused)";

/// Print a line to standard output. A reader that went away (`antenna info x.mcap | head`)
/// ends the printing, not the command: its outcome is in the exit status and `--stats-json`.
macro_rules! say {
    ($($arg:tt)*) => {{
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// Print a line to standard error, as [`say!`] does to standard output.
macro_rules! tell {
    ($($arg:tt)*) => {{
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

/// The longest duration or wait the command line takes (s): about four months, and well
/// inside what a `Duration` and a tick count hold.
const MAX_SECONDS: f64 = 1e7;

#[derive(Parser)]
#[command(
    name = "antenna",
    version,
    about = "The 2-DOF sensing antenna's engine at 1 kHz, on the robot or its digital twin, and its logs",
    long_about = "The 2-DOF sensing antenna's engine at 1 kHz (Feliu-Batlle et al., Sensors 2017): \
the inner motor loops, the fractional-order vibration damping, the contact detectors and the \
exploration task, on the hardware a configuration names (`[hardware] backend`: the twin, the \
serial board with the Net F/T, or the NI cards through comedi). Every tick's state is published \
on iceoryx2 and can be recorded to MCAP.",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Hold the antenna under its control mode (or explore with --explore) until the duration,
    /// a fault, an operator's stop or SIGINT/SIGTERM.
    #[command(after_help = EXIT_CODES)]
    Run {
        #[command(flatten)]
        run: RunArgs,
        /// Run the exploration task of the configuration; the run ends with it.
        #[arg(long, conflicts_with = "experiment")]
        explore: bool,
        /// Follow a bring-up experiment of the configuration's `[identification]` and end
        /// with it: `identify` (each motor's chirp and moves, motor control only: what
        /// `python -m antenna identify LOG` fits) or `free_moves` (the 45 degree moves and the
        /// rests under complete control: what `python -m antenna calibrate LOG` reads). Record
        /// it with --record.
        #[arg(long, value_name = "KIND", value_parser = experiment_kind)]
        experiment: Option<ExperimentKind>,
    },
    /// Run the exploration task of the configuration to its end and print its taps.
    #[command(after_help = EXIT_CODES)]
    Explore {
        #[command(flatten)]
        run: RunArgs,
    },
    /// Validate a configuration (a wrong one is refused with its key named) and probe its
    /// hardware without moving it.
    #[command(after_help = EXIT_CODES)]
    Check {
        /// The configuration (TOML).
        #[arg(long, value_name = "FILE")]
        config: PathBuf,
    },
    /// Attach to a running engine and record its states and events to an MCAP log until it
    /// ends, the duration passes, or SIGINT/SIGTERM.
    #[command(after_help = EXIT_CODES)]
    Record {
        /// The log to write.
        #[arg(value_name = "LOG.mcap")]
        log: PathBuf,
        /// The engine's iceoryx2 prefix.
        #[arg(long, value_name = "NAME", default_value = "antenna")]
        prefix: String,
        /// Stop recording after this many seconds.
        #[arg(long, value_name = "SECONDS", value_parser = positive_seconds)]
        duration: Option<f64>,
        /// Wait this long for an engine to appear.
        #[arg(long, value_name = "SECONDS", value_parser = positive_seconds, default_value = "10")]
        wait: f64,
    },
    /// Describe a log: its channels, counts, duration, gaps, where it was cut, and the damaged
    /// records its reading skipped.
    #[command(after_help = EXIT_CODES)]
    Info {
        #[arg(value_name = "LOG.mcap")]
        log: PathBuf,
    },
    /// Rewrite a cut or damaged log as a whole one: every chunk of it that verifies, with a
    /// summary.
    #[command(after_help = EXIT_CODES)]
    Recover {
        #[arg(value_name = "LOG.mcap")]
        log: PathBuf,
        /// The whole log to write.
        #[arg(value_name = "OUT.mcap")]
        out: PathBuf,
    },
    /// Play a log's sensor readings, commands and followed references through a new engine
    /// and compare every computed field of every tick with the recording (a damaged log: up to
    /// the first gap its skipped chunks left).
    #[command(after_help = EXIT_CODES)]
    Replay {
        #[arg(value_name = "LOG.mcap")]
        log: PathBuf,
        /// Another configuration for the new engine (default: the log's own).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
    },
}

#[derive(Args)]
struct RunArgs {
    /// The configuration (TOML); without it, the twin of the paper's antenna, paced in real
    /// time. `[runtime] paced = false` runs the twin on a simulated clock, as fast as it goes.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Stop after this many seconds (of the run's clock).
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds)]
    duration: Option<f64>,
    /// Write the run's timing and outcome as JSON: ticks, overruns, wake-up jitter and tick
    /// work percentiles (us), the fault, the taps, what was published and recorded.
    #[arg(long, value_name = "PATH")]
    stats_json: Option<PathBuf>,
    /// How a paced run sleeps: to absolute deadlines, or (the benchmark's naive baseline) for
    /// the time left each tick.
    #[arg(long, value_enum, default_value_t = ClockArg::Monotonic)]
    clock: ClockArg,
    /// A drill on the twin, from the TICK-th read of the sensors on. KIND is one of:
    /// `non_finite` (encoder 0 reads NaN), `stale` (the read fails), `limit_switch` (the
    /// azimuth's upper switch closes), `wrench_range` (the force/torque sensor saturates),
    /// `panic` (the read panics), `stall_us=N` (that read takes N microseconds, once).
    #[arg(long, value_name = "KIND@TICK", value_parser = drill)]
    inject: Option<Drill>,
    /// Record the run to this MCAP log (from a recorder thread on a paced run, in the tick
    /// thread on a simulated one).
    #[arg(long, value_name = "LOG.mcap", conflicts_with = "record_bag")]
    record: Option<PathBuf>,
    /// Record the run as a rosbag2 directory (made if missing): DIR/metadata.yaml and the
    /// MCAP file DIR/NAME_0.mcap, which `ros2 bag info` and `ros2 bag play` read (the same
    /// log, without the JSON events).
    #[arg(long, value_name = "DIR")]
    record_bag: Option<PathBuf>,
    /// The iceoryx2 prefix of the state, meta and command services.
    #[arg(long, value_name = "NAME", default_value = "antenna")]
    prefix: String,
    /// Publish nothing and take no commands.
    #[arg(long)]
    no_publish: bool,
    /// Serve the live view in Foxglove (its WebSocket protocol) on ADDR:PORT, or a port alone
    /// on 127.0.0.1 (default 127.0.0.1:8765): open it with Foxglove's "Open connection" and the
    /// layout of foxglove/. The tick never waits for a viewer.
    #[arg(
        long,
        value_name = "ADDR:PORT",
        num_args = 0..=1,
        default_missing_value = foxglove::DEFAULT_ADDR,
        value_parser = foxglove::parse_addr
    )]
    foxglove: Option<SocketAddr>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ClockArg {
    Monotonic,
    Relative,
}

fn positive_seconds(v: &str) -> Result<f64, String> {
    let d: f64 = v.parse().map_err(|_| format!("not a number: {v}"))?;
    if !(d.is_finite() && d > 0.0 && d <= MAX_SECONDS) {
        return Err(format!(
            "must be a number of seconds in (0, {MAX_SECONDS:e}], got {v}"
        ));
    }
    Ok(d)
}

fn drill(v: &str) -> Result<Drill, String> {
    let (kind, tick) = v
        .split_once('@')
        .ok_or_else(|| format!("KIND@TICK, got {v}"))?;
    let injection = Injection::parse(kind).ok_or_else(|| {
        if kind.starts_with("stall_us=") {
            format!(
                "stall_us=N takes a whole number of microseconds up to {}, got {kind:?}",
                u64::MAX / 1_000
            )
        } else {
            format!(
                "unknown kind {kind:?}: non_finite, stale, limit_switch, wrench_range, panic or stall_us=N"
            )
        }
    })?;
    let tick = tick
        .parse()
        .map_err(|_| format!("the tick must be a whole number, got {tick:?}"))?;
    Ok((injection, tick))
}

/// Why a command failed, by the kind its exit status tells.
#[derive(Debug)]
enum Failure {
    Config { path: PathBuf, source: ConfigSource },
    Engine(EngineError),
    Log(LogError),
    Replay(ReplayError),
    Backend(BackendError),
    Session(SessionError),
    Record(RecordError),
    Signals(std::io::Error),
    Experiment(ExperimentError),
}

#[derive(Debug)]
enum ConfigSource {
    Read(antenna_hw::files::FileError),
    Invalid(ConfigError),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Config { path, source } => match source {
                ConfigSource::Read(e) => write!(f, "{e}"),
                ConfigSource::Invalid(e) => write!(f, "{}: {e}", path.display()),
            },
            Failure::Engine(e) => write!(f, "{e}"),
            Failure::Log(e) => write!(f, "{e}"),
            Failure::Replay(e) => write!(f, "{e}"),
            Failure::Backend(e) => write!(f, "{e}"),
            Failure::Session(e) => write!(f, "{e}"),
            Failure::Record(e) => write!(f, "{e}"),
            Failure::Signals(e) => write!(f, "the signal handlers: {e}"),
            Failure::Experiment(e) => write!(f, "{e}"),
        }
    }
}

impl Failure {
    /// The exit status of this kind of failure (see [`EXIT_CODES`]).
    fn exit_code(&self) -> u8 {
        match self {
            Failure::Config { .. } | Failure::Engine(_) | Failure::Experiment(_) => 3,
            Failure::Log(_) => 4,
            Failure::Replay(e) => match e {
                ReplayError::Config(_) | ReplayError::Engine(_) => 3,
                ReplayError::Session(s) => session_code(s),
                _ => 4,
            },
            Failure::Backend(BackendError::DrillNeedsTwin(_)) => 2,
            Failure::Backend(BackendError::Twin(_)) => 3,
            Failure::Backend(_) | Failure::Record(_) | Failure::Signals(_) => 5,
            Failure::Session(s) => session_code(s),
        }
    }
}

fn session_code(e: &SessionError) -> u8 {
    match e {
        SessionError::Drive(_) | SessionError::RecordWithoutPublishing => 2,
        SessionError::NoLiveView => 2,
        SessionError::ThreadPanicked(_) => 1,
        SessionError::Ipc(_) | SessionError::Log(_) | SessionError::Record(_) => 5,
        SessionError::LiveView(_) => 5,
    }
}

fn load(path: &Path) -> Result<Config, Failure> {
    let err = |source| Failure::Config {
        path: path.to_path_buf(),
        source,
    };
    let text = antenna_hw::files::read_config_text(path).map_err(|e| err(ConfigSource::Read(e)))?;
    Config::from_toml_str(&text).map_err(|e| err(ConfigSource::Invalid(e)))
}

fn experiment_kind(s: &str) -> Result<ExperimentKind, String> {
    s.parse().map_err(|e: UnknownExperiment| e.to_string())
}

fn run_command(
    args: &RunArgs,
    explore: bool,
    experiment: Option<ExperimentKind>,
) -> Result<ExitCode, Failure> {
    let config = match &args.config {
        Some(path) => load(path)?,
        None => Config::default(),
    };
    signals::install().map_err(Failure::Signals)?;
    let clock = match (config.runtime.paced, args.clock) {
        (false, _) => ClockChoice::Simulated(SimulatedClock::new()),
        (true, ClockArg::Relative) => ClockChoice::RelativeSleep,
        (true, ClockArg::Monotonic) => ClockChoice::Monotonic,
    };
    let simulated = match &clock {
        ClockChoice::Simulated(c) => Some(c.clone()),
        _ => None,
    };
    let experiment = experiment
        .map(|kind| Experiment::new(kind, &config))
        .transpose()
        .map_err(|e| match e {
            ExperimentError::Config(source) => Failure::Config {
                path: args.config.clone().unwrap_or_default(),
                source: ConfigSource::Invalid(source),
            },
            too_long => Failure::Experiment(too_long),
        })?;
    // An experiment runs under its own configuration (the engine, the twin and the log's).
    let config = experiment.as_ref().map_or(config, |e| e.config.clone());
    let mut hardware = Backend::open(&config, args.inject, simulated).map_err(Failure::Backend)?;
    let mut engine = Engine::holding(&config).map_err(Failure::Engine)?;
    let on_stuck = |stuck: &Stuck| {
        tell!(
            "antenna: {stuck}; exiting, which closes the devices (the motor board's watchdog then stops the motors)"
        );
        if let Some(path) = &args.stats_json {
            let v = serde_json::json!({
                "end": "stuck",
                "stuck": stuck_json(stuck),
                "motors_stopped": false,
            });
            let _ = std::fs::write(path, v.to_string() + "\n");
        }
        std::process::exit(1);
    };
    let settings = Settings {
        config: &config,
        backend: hardware.name(),
        clock,
        max_ticks: args
            .duration
            .map(|d| (d / config.simulation.tick_s).round() as u64),
        publish: (!args.no_publish).then_some(args.prefix.as_str()),
        log: args.record.clone().or_else(|| args.record_bag.clone()),
        log_as_bag: args.record_bag.is_some(),
        keep_states: false,
        warn: |w| tell!("antenna: warning: {w}"),
        on_stuck: Some(StuckHandler(&on_stuck)),
        foxglove: args.foxglove,
    };
    if let Some(addr) = args.foxglove {
        tell!("antenna: serving the live view on ws://{addr} (Foxglove)");
    }
    let switches = experiment.as_ref().map(|e| [(0, e.mode)]);
    let drive = match (&experiment, &switches) {
        (Some(e), Some(switches)) => Drive::Follow {
            reference: &e.reference,
            mode_switches: switches,
        },
        _ if explore => Drive::Explore,
        _ => Drive::Hold,
    };
    // On the twin, the scenes of the log and the live view draw its true beam too.
    let outcome = session::run_telling_truth(
        &mut hardware,
        &mut engine,
        drive,
        &settings,
        signals::stop_flag(),
        (),
    )
    .map_err(Failure::Session)?;
    let devices = hardware.device_counts();
    // The statistics first: printing can fail (a closed pipe), the file must not be lost to it.
    if let Some(path) = &args.stats_json {
        write_stats(path, &outcome, &settings, args, devices.as_ref()).map_err(|e| {
            Failure::Log(LogError::Io {
                path: path.clone(),
                source: e,
            })
        })?;
    }
    let mut failed = print_outcome(&outcome);
    if let Some(d) = &devices {
        print_devices(d);
    }
    if hardware.motors_at_rest() == Some(false) {
        tell!("antenna: the twin's motors were not stopped");
        failed = true;
    }
    Ok(if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// Print the run's taps, timing and ending; true when it ended badly (exit status 1).
fn print_outcome(outcome: &Outcome) -> bool {
    let report = &outcome.report;
    for p in &outcome.taps {
        say!(
            "tap {}: x_c {:.3} m, point [{:.4}, {:.4}, {:.4}] m",
            p.index,
            p.contact.arc_length_m,
            p.position_m[0],
            p.position_m[1],
            p.position_m[2]
        );
    }
    let t = &report.timing;
    say!(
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
        tell!(
            "antenna: fault at tick {}: {f}; reaction: {:?}; motors stopped: {}",
            report.fault_tick.unwrap_or(0),
            f.reaction(),
            report.motors_stopped
        );
    }
    if let Some(e) = &report.stop_error {
        tell!("antenna: the motors could not be confirmed stopped: {e}");
    }
    if report.signalled {
        tell!(
            "antenna: stopped by a signal; motors stopped: {}",
            report.motors_stopped
        );
    }
    if report.operator_stop {
        tell!(
            "antenna: the operator stopped the motors; motors stopped: {}",
            report.motors_stopped
        );
    }
    if outcome.publish_failures > 0 {
        tell!(
            "antenna: warning: {} of {} states could not be published",
            outcome.publish_failures,
            outcome.published + outcome.publish_failures
        );
    }
    if let Some(v) = &outcome.live_view {
        say!(
            "antenna: live view on ws://{}: {} states queued, {} dropped (the view was behind)",
            v.addr,
            v.queued,
            v.dropped
        );
    }
    let mut log_failed = false;
    match &outcome.log {
        Some(Ok(LogOutcome::Written(s))) => say!(
            "antenna: recorded {} states and {} events to {} ({} bytes)",
            s.states,
            s.events,
            s.path.display(),
            s.bytes
        ),
        Some(Ok(LogOutcome::Recorded(r))) => say!(
            "antenna: recorded {} states and {} events to {} ({} bytes, {} lost, recorder CPU {:.2} % of a core)",
            r.summary.states,
            r.summary.events,
            r.summary.path.display(),
            r.summary.bytes,
            r.summary.lost_samples,
            100.0 * r.cpu_s / r.wall_s.max(1e-9)
        ),
        Some(Err(e)) => {
            tell!("antenna: the recording failed: {e}");
            log_failed = true;
        }
        None => {}
    }
    report.fault.is_some() || !report.motors_stopped || log_failed || outcome.stuck.is_some()
}

/// The robot's devices: what each sent, and what was made of it.
fn print_devices(d: &DeviceCounts) {
    let (b, n) = (&d.board, &d.netft);
    say!(
        "antenna: motor board: {} states ({} missed, {} repeated, {} malformed); {} commands sent ({} late), {} dropped (at most {} of 64)",
        b.states,
        b.missed,
        b.repeated,
        b.malformed,
        b.commands_sent,
        b.commands_late,
        b.commands_dropped,
        b.max_dropped_in_window
    );
    say!(
        "antenna: Net F/T: {} records ({} lost, {} restarts); not data: {} short, {} oversized, {} duplicated, {} late, {} out of sequence; at most {} datagrams a tick ({} ticks at the bound)",
        n.received,
        n.lost,
        n.restarts,
        n.short,
        n.oversized,
        n.duplicated,
        n.late,
        n.out_of_sequence,
        n.max_per_poll,
        n.polls_at_bound
    );
}

fn summary_json(s: &LogSummary) -> serde_json::Value {
    serde_json::json!({
        "path": s.path.display().to_string(),
        "states": s.states,
        "events": s.events,
        "lost_samples": s.lost_samples,
        "bytes": s.bytes,
    })
}

fn report_json(report: &RunReport) -> serde_json::Value {
    let t = &report.timing;
    serde_json::json!({
        "ticks": t.ticks,
        "overruns": t.overruns,
        "jitter_p50_us": t.jitter_p50_us,
        "jitter_p99_us": t.jitter_p99_us,
        "jitter_p999_us": t.jitter_p999_us,
        "jitter_max_us": t.jitter_max_us,
        "tick_work_p50_us": t.tick_work_p50_us,
        "tick_work_p999_us": t.tick_work_p999_us,
        "tick_work_max_us": t.tick_work_max_us,
        "end": report.end.name(),
        "fault": report.fault.as_ref().map(|f| f.name()),
        "fault_detail": report.fault.as_ref().map(|f| f.to_string()),
        "fault_tick": report.fault_tick,
        "signalled": report.signalled,
        "operator_stop": report.operator_stop,
        "task_finished": report.task_finished,
        "last_command_v": report.last_command_v,
        "motors_stopped": report.motors_stopped,
        "stop_error": report.stop_error.as_ref().map(|e| e.to_string()),
    })
}

fn stuck_json(stuck: &Stuck) -> serde_json::Value {
    serde_json::json!({
        "ticks": stuck.ticks,
        "for_s": stuck.for_s,
        "stopping": stuck.stopping,
    })
}

fn write_stats(
    path: &Path,
    outcome: &Outcome,
    settings: &Settings<'_>,
    args: &RunArgs,
    devices: Option<&DeviceCounts>,
) -> std::io::Result<()> {
    let mut v = report_json(&outcome.report);
    let recording = match &outcome.log {
        Some(Ok(LogOutcome::Written(s))) => summary_json(s),
        Some(Ok(LogOutcome::Recorded(r))) => {
            let mut j = summary_json(&r.summary);
            j["refused"] = r.refused.into();
            j["recorder_cpu_s"] = r.cpu_s.into();
            j["recorder_wall_s"] = r.wall_s.into();
            j
        }
        // The run went on; the log's failure, with its cause, is the recording's entry.
        Some(Err(e)) => serde_json::json!({ "error": e.to_string() }),
        None => serde_json::Value::Null,
    };
    let more = serde_json::json!({
        "backend": settings.backend,
        "paced": settings.config.runtime.paced,
        "clock": match args.clock { ClockArg::Relative => "relative", ClockArg::Monotonic => "monotonic" },
        "taps": outcome.taps.len(),
        "published": outcome.published,
        "publish_failures": outcome.publish_failures,
        "dead_nodes_cleaned": outcome.dead_nodes_cleaned,
        "stuck": outcome.stuck.as_ref().map(stuck_json),
        "live_view": outcome.live_view.map(|v| serde_json::json!({
            "addr": v.addr.to_string(),
            "queued": v.queued,
            "dropped": v.dropped,
            "signals": v.signals,
            "scenes": v.scenes,
            "events": v.events,
        })),
        "recording": recording,
        "devices": devices.map(|d| serde_json::to_value(d).expect("plain counters")),
    });
    if let (Some(obj), serde_json::Value::Object(more)) = (v.as_object_mut(), more) {
        obj.extend(more);
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let text = serde_json::to_string_pretty(&v).expect("plain JSON values");
    std::fs::write(path, text + "\n")
}

fn check_command(path: &Path) -> Result<ExitCode, Failure> {
    let config = load(path)?;
    say!(
        "configuration: valid ({} backend)",
        antenna_hw::backend::name_of(config.hardware.backend)
    );
    let mut hardware = Backend::open(&config, None, None).map_err(Failure::Backend)?;
    say!("{}", hardware.probe(1.0).map_err(Failure::Backend)?);
    Ok(ExitCode::SUCCESS)
}

fn record_command(
    log: &Path,
    prefix: &str,
    duration_s: Option<f64>,
    wait_s: f64,
) -> Result<ExitCode, Failure> {
    signals::install().map_err(Failure::Signals)?;
    let subscriber =
        recorder::attach(prefix, Duration::from_secs_f64(wait_s)).map_err(Failure::Record)?;
    let stop = AtomicBool::new(false);
    let r = std::thread::scope(|s| {
        let watch = s.spawn(|| {
            let start = std::time::Instant::now();
            while !stop.load(Ordering::Relaxed) {
                if signals::stop_flag().load(Ordering::Relaxed)
                    || duration_s.is_some_and(|d| start.elapsed().as_secs_f64() >= d)
                {
                    stop.store(true, Ordering::Relaxed);
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        });
        let r = recorder::record(&subscriber, log, false, None, None, &stop);
        stop.store(true, Ordering::Relaxed);
        let _ = watch.join();
        r
    })
    .map_err(Failure::Record)?;
    say!(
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

fn info_command(log: &Path) -> Result<ExitCode, Failure> {
    let contents = logging::read_log(log).map_err(Failure::Log)?;
    let _ = write!(std::io::stdout().lock(), "{}", logging::describe(&contents));
    Ok(ExitCode::SUCCESS)
}

fn recover_command(log: &Path, out: &Path) -> Result<ExitCode, Failure> {
    let r = logging::recover(log, out).map_err(Failure::Log)?;
    say!(
        "antenna: {} messages ({} states) from {} whole chunks written to {}{}",
        r.messages,
        r.states,
        r.whole_chunks,
        out.display(),
        match (&r.truncated, r.damaged.is_empty()) {
            (Some(why), _) => format!("; the input was cut: {why}"),
            (None, true) => "; the input was whole".into(),
            (None, false) => "; the input ended whole".into(),
        }
    );
    for d in &r.damaged {
        println!("antenna: skipped {d}");
    }
    Ok(ExitCode::SUCCESS)
}

fn replay_command(log: &Path, config: Option<&Path>) -> Result<ExitCode, Failure> {
    let contents = logging::read_log(log).map_err(Failure::Log)?;
    let config = config.map(load).transpose()?;
    let r = antenna_hw::replay::replay(&contents, config.as_ref()).map_err(Failure::Replay)?;
    say!(
        "antenna: replayed {} of {} ticks; {} differ from the recording",
        r.ticks,
        contents.states.len(),
        r.mismatched_ticks
    );
    if let Some(gap) = &r.stopped_at_gap {
        println!(
            "antenna: the replay stopped after tick {}: {} states after it were lost with the \
             log's damaged chunks ({} skipped; `antenna info` lists them)",
            gap.after_tick,
            gap.missing,
            contents.damaged.len()
        );
    }
    if let Some((tick, fields)) = &r.first_mismatch {
        say!(
            "antenna: first difference at tick {tick}: {}",
            fields.join(", ")
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run {
            run,
            explore,
            experiment,
        } => run_command(run, *explore, *experiment),
        Command::Explore { run } => run_command(run, true, None),
        Command::Check { config } => check_command(config),
        Command::Record {
            log,
            prefix,
            duration,
            wait,
        } => record_command(log, prefix, *duration, *wait),
        Command::Info { log } => info_command(log),
        Command::Recover { log, out } => recover_command(log, out),
        Command::Replay { log, config } => replay_command(log, config.as_deref()),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            tell!("antenna: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
