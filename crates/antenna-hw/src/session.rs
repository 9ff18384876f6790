//! A run, assembled once: the hardware, the clock, what drives the engine, the live state,
//! the operators' commands and the log. The `antenna` binary, the Python bindings and replay
//! all run through [`run`], so a simulated experiment is the robot's run on another backend.
//!
//! - What drives the engine is a [`Drive`]: hold still, run the exploration task to its end,
//!   follow a reference tick by tick (with mode switches), or replay a log's commands and
//!   references. With publishing on, the operators' commands come in beside it.
//! - A paced run (the monotonic clock) ticks on a thread of its own with the real-time setup
//!   the configuration asks for, and its log is written by a recorder thread subscribed to the
//!   published state, so the tick never waits for the disk. A simulated run ticks on the
//!   caller's thread, as fast as it goes, and writes its log there.
//! - A live Foxglove view ([`Settings::foxglove`], feature `foxglove`) is one more observer:
//!   it hands each state to the view's bounded queue and never waits (see
//!   [`crate::telemetry::foxglove`]), on a paced run and a simulated one alike.
//! - Every tick's state can be kept ([`Settings::keep_states`]): the record of a simulated
//!   experiment is the sequence of states the robot publishes.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};

use antenna_core::config::{Config, ControlMode};
use antenna_core::engine::{Engine, ReferenceSource};
use antenna_core::exploration::{ContactedPoint, TaskEvent};
use antenna_core::hardware::Hardware;
use antenna_core::trajectory::ReferenceSample;

use crate::logging::recorder::{self, RecordError, RecordReport};
use crate::logging::{LogError, LogStates, LogSummary, LogWriter};
use crate::protocol::command::{AntennaCommand, COMMAND_VERSION, kind};
use crate::protocol::meta::RunMeta;
use crate::protocol::state::{AntennaState, control_mode_code};
use crate::runtime::rt::{self, RealTimeRequest};
use crate::runtime::watchdog::{self, Stuck, StuckHandler, StuckLimits};
use crate::runtime::{
    Clock, MonotonicClock, RelativeSleepClock, RunReport, RunnerConfig, SafetyMonitor,
    SimulatedClock, Source, Step, Tick, TickObserver, TimingStats,
};
use crate::telemetry::ipc::{EngineEndpoint, IpcError, MAX_SUBSCRIBER_BUFFER, StateSubscriber};
use crate::telemetry::{Commands, Publish};
use crate::truth::{Probed, TellsTruth, TruthTap};

/// What drives the engine through a run.
#[derive(Debug, Clone, Copy)]
pub enum Drive<'a> {
    /// Hold still (an engine built with its task runs that task); operators may command.
    Hold,
    /// Start the exploration task of the engine's configuration (unless one runs) and end the
    /// run when it ends.
    Explore,
    /// Follow `reference` (one sample per tick: the tip angles phi* and their derivatives),
    /// switching the mode before the ticks `mode_switches` name; the run ends with the
    /// reference.
    Follow {
        reference: &'a [[ReferenceSample; 2]],
        mode_switches: &'a [(u64, ControlMode)],
    },
    /// Apply again what each recorded state says came before its tick: the operator's command
    /// and the followed reference. The run ends with the log.
    Replay(&'a [AntennaState]),
}

/// A drive that cannot be run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DriveError {
    #[error("a reference to follow needs at least one tick")]
    EmptyReference,
    #[error("a mode switch at tick {tick} lies beyond the reference's {ticks} ticks")]
    LateModeSwitch { tick: u64, ticks: usize },
    #[error("two mode switches at tick {tick}: a tick takes one command")]
    TwoModeSwitches { tick: u64 },
}

impl Drive<'_> {
    fn check(&self) -> Result<(), DriveError> {
        let Drive::Follow {
            reference,
            mode_switches,
        } = self
        else {
            return Ok(());
        };
        if reference.is_empty() {
            return Err(DriveError::EmptyReference);
        }
        for (i, &(tick, _)) in mode_switches.iter().enumerate() {
            if tick >= reference.len() as u64 {
                return Err(DriveError::LateModeSwitch {
                    tick,
                    ticks: reference.len(),
                });
            }
            if mode_switches[..i].iter().any(|(t, _)| *t == tick) {
                return Err(DriveError::TwoModeSwitches { tick });
            }
        }
        Ok(())
    }

    /// The ticks the drive lasts, if it has an end of its own.
    fn ticks(&self) -> Option<u64> {
        match self {
            Drive::Follow { reference, .. } => Some(reference.len() as u64),
            Drive::Replay(states) => Some(states.len() as u64),
            Drive::Hold | Drive::Explore => None,
        }
    }
}

/// The recorded command a state says came before its tick.
pub fn command_of(s: &AntennaState) -> Option<AntennaCommand> {
    (s.command_kind[0] != 0).then(|| AntennaCommand {
        version: COMMAND_VERSION,
        kind: s.command_kind[0],
        id: s.command_id[0],
        mode: s.command_mode[0],
        reserved: 0,
        target_rad: s.command_target_rad,
        duration_s: s.command_duration_s[0],
    })
}

/// The reference a state says its tick followed, when it followed one.
pub fn followed_reference_of(s: &AntennaState) -> Option<[ReferenceSample; 2]> {
    (s.reference_source[0] == ReferenceSource::Followed.code()).then(|| {
        [0, 1].map(|i| ReferenceSample {
            position: s.reference_rad[i],
            velocity: s.reference_rate_rad_s[i],
            acceleration: s.reference_accel_rad_s2[i],
            ..Default::default()
        })
    })
}

/// The [`Source`] of a [`Drive`].
struct DriveSource<'a> {
    drive: Drive<'a>,
    /// Ticks begun.
    begun: u64,
}

impl Source for DriveSource<'_> {
    fn before_step(&mut self, step: &mut Step<'_>) {
        let i = step.index();
        self.begun = i + 1;
        // The drive's own commands come first in their tick; what they refuse is in the
        // tick's state (its command and refusal fields).
        match self.drive {
            Drive::Hold => {}
            Drive::Explore => {
                if i == 0 && !step.engine().task_running() {
                    let _ = step.command(&AntennaCommand::new(kind::START_TASK, 0));
                }
            }
            Drive::Follow {
                reference,
                mode_switches,
            } => {
                if let Some(&(_, mode)) = mode_switches.iter().find(|(t, _)| *t == i) {
                    let mut c = AntennaCommand::new(kind::SET_MODE, 0);
                    c.mode = control_mode_code(mode);
                    let _ = step.command(&c);
                }
                if let Some(r) = reference.get(i as usize) {
                    let _ = step.follow(*r);
                }
            }
            Drive::Replay(states) => {
                if let Some(s) = states.get(i as usize) {
                    if let Some(c) = command_of(s) {
                        let _ = step.command(&c);
                    }
                    if let Some(r) = followed_reference_of(s) {
                        let _ = step.follow(r);
                    }
                }
            }
        }
    }

    fn done(&self, engine: &Engine) -> bool {
        match self.drive {
            Drive::Hold => false,
            Drive::Explore => engine.task().is_none_or(|t| t.is_finished()),
            Drive::Follow { .. } | Drive::Replay(_) => {
                self.drive.ticks().is_some_and(|n| self.begun >= n)
            }
        }
    }
}

/// The clock a run ticks on.
#[derive(Debug, Clone)]
pub enum ClockChoice {
    /// Simulated time, as fast as the machine goes, deterministic (clones share a time line:
    /// a fault injector's stall can spend it).
    Simulated(SimulatedClock),
    /// CLOCK_MONOTONIC with absolute deadlines: the robot's.
    Monotonic,
    /// A relative sleep each tick: the benchmark's naive baseline.
    RelativeSleep,
}

impl ClockChoice {
    fn paced(&self) -> bool {
        !matches!(self, ClockChoice::Simulated(_))
    }
}

/// How to run (besides the hardware, the engine and the drive).
#[derive(Debug, Clone)]
pub struct Settings<'a> {
    /// The run's configuration: its tick, safety limits, real-time requests and the metadata
    /// that subscribers and logs get.
    pub config: &'a Config,
    /// What runs, for the metadata: "twin", "serial_netft", "comedi", "replay".
    pub backend: &'a str,
    pub clock: ClockChoice,
    /// At most this many ticks (the drive may end the run sooner).
    pub max_ticks: Option<u64>,
    /// Publish the state and take commands under this iceoryx2 prefix.
    pub publish: Option<&'a str>,
    /// Write the run to this MCAP log.
    pub log: Option<PathBuf>,
    /// Write `log` as a rosbag2 directory instead (see [`LogWriter::create_bag`]).
    pub log_as_bag: bool,
    /// Keep every tick's state in [`Outcome::states`].
    pub keep_states: bool,
    /// Told each real-time request the system refuses, as the run starts (the binary prints
    /// them); they are in [`Outcome::warnings`] too.
    pub warn: fn(&str),
    /// Told once when a paced run's tick thread is stuck (see [`watchdog`]); the binary ends
    /// the process there. Without one the run goes on, and [`Outcome::stuck`] says so.
    pub on_stuck: Option<StuckHandler<'a>>,
    /// Serve the live view in Foxglove on this address (feature `foxglove`; port 0: any free
    /// port, [`Outcome::live_view`] says which).
    pub foxglove: Option<SocketAddr>,
}

impl<'a> Settings<'a> {
    /// A simulated run of `config` that publishes nothing, logs nothing and keeps its states.
    pub fn simulated(config: &'a Config) -> Self {
        Self {
            config,
            backend: "twin",
            clock: ClockChoice::Simulated(SimulatedClock::new()),
            max_ticks: None,
            publish: None,
            log: None,
            log_as_bag: false,
            keep_states: true,
            warn: |_| {},
            on_stuck: None,
            foxglove: None,
        }
    }
}

/// Why a run could not be made (its faults are in its report instead).
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error(transparent)]
    Drive(#[from] DriveError),
    #[error("the engine's services: {0}")]
    Ipc(#[from] IpcError),
    #[error("the log: {0}")]
    Log(#[from] LogError),
    #[error("the recorder: {0}")]
    Record(#[from] RecordError),
    #[error("a paced run records the published state: it cannot record without publishing")]
    RecordWithoutPublishing,
    #[error("the live view: {0}")]
    LiveView(String),
    #[error("this build has no live Foxglove view (the `foxglove` feature of antenna-hw)")]
    NoLiveView,
    #[error("the {0} thread panicked outside the runner")]
    ThreadPanicked(&'static str),
}

/// How the run's log came out.
#[derive(Debug)]
pub enum LogOutcome {
    /// Written in the tick thread (a simulated run).
    Written(LogSummary),
    /// Written by the recorder thread (a paced run), with its figures.
    Recorded(RecordReport),
}

impl LogOutcome {
    pub fn summary(&self) -> &LogSummary {
        match self {
            LogOutcome::Written(s) => s,
            LogOutcome::Recorded(r) => &r.summary,
        }
    }
}

/// What a run produced.
#[derive(Debug)]
pub struct Outcome {
    pub report: RunReport,
    /// Every tick's state, when [`Settings::keep_states`] asked for them.
    pub states: Vec<AntennaState>,
    /// The taps the engine's task made, in order.
    pub taps: Vec<ContactedPoint>,
    /// States published, those iceoryx2 refused, and the first refusal.
    pub published: u64,
    pub publish_failures: u64,
    pub publish_error: Option<IpcError>,
    /// The first failure to serve commands.
    pub command_error: Option<IpcError>,
    /// Resources of dead engines removed when this one started.
    pub dead_nodes_cleaned: u64,
    /// Real-time requests the system refused (the run went on).
    pub warnings: Vec<String>,
    /// The log, when one was asked for: its summary, or why it failed (the run went on).
    pub log: Option<Result<LogOutcome, SessionError>>,
    /// The watchdog found the tick thread stuck (a paced run whose handler let it go on).
    pub stuck: Option<Stuck>,
    /// The live Foxglove view, when one was served.
    pub live_view: Option<LiveViewSummary>,
}

/// How a run's live view came out: where it was served, the states its queue took and
/// dropped (full: the view was behind), and what its thread sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LiveViewSummary {
    pub addr: SocketAddr,
    pub queued: u64,
    pub dropped: u64,
    pub signals: u64,
    pub scenes: u64,
    pub events: u64,
}

#[cfg(feature = "foxglove")]
mod live {
    use super::{LiveViewSummary, SessionError};
    use crate::telemetry::foxglove::{Feed, LiveView};
    use crate::truth::TruthTap;
    use antenna_core::config::Config;
    use std::net::SocketAddr;
    use std::sync::Arc;

    pub(super) struct Live(LiveView);
    pub(super) type LiveFeed = Feed;

    pub(super) fn start(
        addr: SocketAddr,
        config: &Config,
        truth: Option<Arc<TruthTap>>,
    ) -> Result<(LiveFeed, Live), SessionError> {
        LiveView::start(addr, config, truth)
            .map(|(feed, view)| (feed, Live(view)))
            .map_err(|e| SessionError::LiveView(e.to_string()))
    }

    pub(super) fn finish(live: Live, feed: LiveFeed) -> LiveViewSummary {
        let r = live.0.finish(feed);
        LiveViewSummary {
            addr: r.addr,
            queued: r.queued,
            dropped: r.dropped,
            signals: r.view.signals,
            scenes: r.view.scenes,
            events: r.view.events,
        }
    }
}

#[cfg(not(feature = "foxglove"))]
mod live {
    use super::{LiveViewSummary, SessionError};
    use crate::runtime::{Tick, TickObserver};
    use crate::truth::TruthTap;
    use antenna_core::config::Config;
    use std::net::SocketAddr;
    use std::sync::Arc;

    pub(super) enum Live {}
    pub(super) enum LiveFeed {}

    impl TickObserver for LiveFeed {
        fn observe(&mut self, _: &Tick<'_>) {
            match *self {}
        }
    }

    pub(super) fn start(
        _: SocketAddr,
        _: &Config,
        _: Option<Arc<TruthTap>>,
    ) -> Result<(LiveFeed, Live), SessionError> {
        Err(SessionError::NoLiveView)
    }

    pub(super) fn finish(live: Live, _: LiveFeed) -> LiveViewSummary {
        match live {}
    }
}

/// Keeps every tick's state.
#[derive(Debug, Default)]
pub struct StateLog {
    pub states: Vec<AntennaState>,
}

impl TickObserver for StateLog {
    fn observe(&mut self, tick: &Tick<'_>) {
        self.states.push(*tick.state);
    }
}

/// Keeps the taps, up to the room given (sized before the run: the tick does not allocate).
#[derive(Debug)]
pub struct TapLog {
    pub taps: Vec<ContactedPoint>,
    /// Taps beyond the room.
    pub dropped: u64,
}

impl TapLog {
    pub fn with_room(taps: usize) -> Self {
        Self {
            taps: Vec::with_capacity(taps),
            dropped: 0,
        }
    }
}

impl TickObserver for TapLog {
    fn observe(&mut self, tick: &Tick<'_>) {
        if let Some(TaskEvent::Tapped(p)) = tick.out.task.and_then(|t| t.event) {
            if self.taps.len() < self.taps.capacity() {
                self.taps.push(p);
            } else {
                self.dropped += 1;
            }
        }
    }
}

/// States reserved up front when they are kept; a longer run grows the vector.
const RESERVED_STATES: u64 = 100_000;

/// What the tick side of a run hands back.
struct Ticked {
    report: RunReport,
    states: Vec<AntennaState>,
    taps: Vec<ContactedPoint>,
    published: u64,
    publish_failures: u64,
    publish_error: Option<IpcError>,
    command_error: Option<IpcError>,
    dead_nodes_cleaned: u64,
    warnings: Vec<String>,
    log: Option<Result<LogSummary, LogError>>,
}

/// Run `engine` on `hardware` as `drive` says (see the module's docs). `stop` ends the run
/// at the next tick (SIGINT/SIGTERM set it); `extra` observes every tick beside the session's
/// own observers.
pub fn run<H: Hardware + Send>(
    hardware: &mut H,
    engine: &mut Engine,
    drive: Drive<'_>,
    settings: &Settings<'_>,
    stop: &AtomicBool,
    extra: impl TickObserver + Send,
) -> Result<Outcome, SessionError> {
    run_with_truth(hardware, engine, drive, settings, stop, extra, None)
}

/// [`run`], with the true beam of hardware that tells it (the twin) drawn in the scenes of the
/// log and the live view beside the estimated one ([`crate::truth`]). Hardware that does not
/// tell it, or a run with neither a log nor a live view, runs as [`run`] does.
pub fn run_telling_truth<H: Hardware + TellsTruth + Send>(
    hardware: &mut H,
    engine: &mut Engine,
    drive: Drive<'_>,
    settings: &Settings<'_>,
    stop: &AtomicBool,
    extra: impl TickObserver + Send,
) -> Result<Outcome, SessionError> {
    let drawn = settings.log.is_some() || settings.foxglove.is_some();
    if !drawn || hardware.true_length_m().is_none() {
        return run(hardware, engine, drive, settings, stop, extra);
    }
    let tap = TruthTap::new();
    let mut probed = Probed::new(&mut *hardware, tap.clone());
    run_with_truth(&mut probed, engine, drive, settings, stop, extra, Some(tap))
}

fn run_with_truth<H: Hardware + Send>(
    hardware: &mut H,
    engine: &mut Engine,
    drive: Drive<'_>,
    settings: &Settings<'_>,
    stop: &AtomicBool,
    extra: impl TickObserver + Send,
    truth: Option<Arc<TruthTap>>,
) -> Result<Outcome, SessionError> {
    drive.check()?;
    // Listening before the first tick, so that a viewer can be there from the start.
    let (mut feed, live) = match settings.foxglove {
        Some(addr) => {
            let (feed, live) = live::start(addr, settings.config, truth.clone())?;
            (Some(feed), Some(live))
        }
        None => (None, None),
    };
    let outcome = run_observed(
        hardware,
        engine,
        drive,
        settings,
        stop,
        (extra, feed.as_mut()),
        truth,
    );
    let summary = live.zip(feed).map(|(live, feed)| live::finish(live, feed));
    outcome.map(|mut o| {
        o.live_view = summary;
        o
    })
}

fn run_observed<H: Hardware + Send>(
    hardware: &mut H,
    engine: &mut Engine,
    drive: Drive<'_>,
    settings: &Settings<'_>,
    stop: &AtomicBool,
    extra: impl TickObserver + Send,
    truth: Option<Arc<TruthTap>>,
) -> Result<Outcome, SessionError> {
    let meta = RunMeta::new(settings.config, settings.backend);
    let paced = settings.clock.paced();
    let record_in_thread = settings.log.is_some() && paced;
    if record_in_thread && settings.publish.is_none() {
        return Err(SessionError::RecordWithoutPublishing);
    }
    // A simulated run writes its log in the tick thread: nothing there is real time, and no
    // sample can be outrun.
    let direct_log = match (&settings.log, paced) {
        (Some(path), false) => {
            let log = LogWriter::create_as(path, &meta, settings.log_as_bag)?;
            Some(match &truth {
                Some(tap) => log.with_truth(tap.clone()),
                None => log,
            })
        }
        _ => None,
    };
    // Shared with the watchdog of a paced run, which reads the ticks from another thread.
    let stats = TimingStats::new();
    let tick = TickSide {
        drive,
        settings,
        meta: &meta,
        stop,
        stats: &stats,
    };
    if !paced {
        let ClockChoice::Simulated(clock) = &settings.clock else {
            unreachable!("a run that is not paced is simulated")
        };
        let ticked = tick.go(
            hardware,
            engine,
            &mut clock.clone(),
            direct_log,
            None,
            extra,
        )?;
        return Ok(ticked.into_outcome(None, None));
    }
    let tick_done = AtomicBool::new(false);
    let recorder_done = AtomicBool::new(false);
    let (ready_tx, ready_rx) = mpsc::channel::<bool>();
    let (subscribed_tx, subscribed_rx) = mpsc::channel::<Result<(), RecordError>>();
    std::thread::scope(|s| {
        let recorder = record_in_thread.then(|| {
            let path = settings.log.clone().expect("record_in_thread");
            let prefix = settings.publish.expect("checked above").to_string();
            let (meta, done, bag) = (meta.clone(), &recorder_done, settings.log_as_bag);
            let truth = truth.clone();
            s.spawn(move || {
                let target = (path.as_path(), bag);
                record_published(
                    &prefix,
                    target,
                    (meta, truth),
                    done,
                    ready_rx,
                    subscribed_tx,
                )
            })
        });
        let sync = record_in_thread.then_some((ready_tx, subscribed_rx));
        let clock = settings.clock.clone();
        let (stats, done) = (&stats, &tick_done);
        let limits = StuckLimits::new(
            settings.config.runtime.stuck_tick_s,
            settings.config.simulation.tick_s,
        );
        let watchdog =
            s.spawn(move || watchdog::watch(stats, stop, done, limits, settings.on_stuck));
        let tick_thread = s.spawn(move || {
            let request = RealTimeRequest {
                priority: settings.config.runtime.realtime_priority,
                cpu: settings.config.runtime.cpu,
                lock_memory: settings.config.runtime.lock_memory,
            };
            let ticked = match clock {
                ClockChoice::RelativeSleep => {
                    tick.go_realtime(hardware, engine, RelativeSleepClock, request, sync, extra)
                }
                _ => tick.go_realtime(hardware, engine, MonotonicClock, request, sync, extra),
            };
            done.store(true, Ordering::Release);
            ticked
        });
        let ticked = tick_thread.join().map_err(|_| {
            done.store(true, Ordering::Release);
            SessionError::ThreadPanicked("tick")
        });
        let stuck = watchdog.join().unwrap_or(None);
        recorder_done.store(true, Ordering::Relaxed);
        let recording = recorder.map(|r| {
            r.join()
                .map_err(|_| SessionError::ThreadPanicked("recorder"))
                .and_then(|r| r.map_err(SessionError::from))
        });
        Ok(ticked??.into_outcome(recording, stuck))
    })
}

/// The recorder thread of a paced run: subscribe once the engine's services exist, tell the
/// tick thread, record until the run ends.
fn record_published(
    prefix: &str,
    (path, bag): (&std::path::Path, bool),
    (meta, truth): (RunMeta, Option<Arc<TruthTap>>),
    done: &AtomicBool,
    ready: mpsc::Receiver<bool>,
    subscribed: mpsc::Sender<Result<(), RecordError>>,
) -> Result<RecordReport, RecordError> {
    // The tick thread creates the services; a failure there is its own to report.
    if !ready.recv().unwrap_or(false) {
        return Err(RecordError::NoEngine {
            prefix: prefix.into(),
            waited_s: 0.0,
        });
    }
    let subscriber = match StateSubscriber::open(prefix, MAX_SUBSCRIBER_BUFFER) {
        Ok(Some(sub)) => sub,
        Ok(None) => {
            let _ = subscribed.send(Err(RecordError::NoEngine {
                prefix: prefix.into(),
                waited_s: 0.0,
            }));
            return Err(RecordError::NoEngine {
                prefix: prefix.into(),
                waited_s: 0.0,
            });
        }
        Err(e) => {
            let _ = subscribed.send(Err(RecordError::Ipc(e.clone())));
            return Err(RecordError::Ipc(e));
        }
    };
    let _ = subscribed.send(Ok(()));
    recorder::record(&subscriber, path, bag, Some(meta), truth, done)
}

/// The tick thread's part of a run.
struct TickSide<'s, 'd> {
    drive: Drive<'d>,
    settings: &'s Settings<'s>,
    meta: &'s RunMeta,
    stop: &'s AtomicBool,
    stats: &'s TimingStats,
}

type RecorderSync = (mpsc::Sender<bool>, mpsc::Receiver<Result<(), RecordError>>);

impl TickSide<'_, '_> {
    /// A paced run: the endpoint first (the recorder waits for it), then the real-time setup.
    fn go_realtime<H: Hardware, C: Clock>(
        self,
        hardware: &mut H,
        engine: &mut Engine,
        mut clock: C,
        request: RealTimeRequest,
        sync: Option<RecorderSync>,
        extra: impl TickObserver,
    ) -> Result<Ticked, SessionError> {
        let warnings = rt::apply(request);
        for w in &warnings {
            (self.settings.warn)(w);
        }
        let mut ticked = self.go(hardware, engine, &mut clock, None, sync, extra)?;
        ticked.warnings = warnings;
        Ok(ticked)
    }

    fn go<H: Hardware, C: Clock>(
        self,
        hardware: &mut H,
        engine: &mut Engine,
        clock: &mut C,
        direct_log: Option<LogWriter>,
        sync: Option<RecorderSync>,
        extra: impl TickObserver,
    ) -> Result<Ticked, SessionError> {
        let settings = self.settings;
        // iceoryx2's ports stay on the thread that made them: this one.
        let endpoint = match settings.publish {
            Some(prefix) => match EngineEndpoint::create(prefix, self.meta) {
                Ok(e) => Some(e),
                Err(e) => {
                    if let Some((ready, _)) = &sync {
                        let _ = ready.send(false);
                    }
                    return Err(e.into());
                }
            },
            None => None,
        };
        if let Some((ready, subscribed)) = &sync {
            let _ = ready.send(true);
            subscribed
                .recv()
                .map_err(|_| SessionError::ThreadPanicked("recorder"))??;
        }
        let config = settings.config;
        let max_ticks = match (settings.max_ticks, self.drive.ticks()) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        let runner = RunnerConfig::new(
            config.simulation.tick_s,
            max_ticks,
            config.runtime.max_overruns,
        );
        let mut publish = endpoint.as_ref().map(Publish::new);
        let mut commands = endpoint.as_ref().map(Commands::new);
        let mut log = direct_log.map(LogStates::new);
        let mut states = settings.keep_states.then(|| StateLog {
            states: Vec::with_capacity(max_ticks.unwrap_or(0).min(RESERVED_STATES) as usize),
        });
        // Sized before the run: the tick path does not allocate.
        let mut taps = TapLog::with_room(config.exploration.points + 16);
        let source = (
            DriveSource {
                drive: self.drive,
                begun: 0,
            },
            commands.as_mut(),
        );
        let report = crate::runtime::run(
            hardware,
            engine,
            clock,
            &runner,
            &SafetyMonitor::new(config),
            self.stats,
            self.stop,
            source,
            (
                publish.as_mut(),
                log.as_mut(),
                states.as_mut(),
                (&mut taps, extra),
            ),
        );
        Ok(Ticked {
            report,
            states: states.map(|s| s.states).unwrap_or_default(),
            taps: taps.taps,
            published: publish.as_ref().map_or(0, |p| p.published),
            publish_failures: publish.as_ref().map_or(0, |p| p.failures),
            publish_error: publish.and_then(|p| p.first_error),
            command_error: commands.and_then(|c| c.first_error),
            dead_nodes_cleaned: endpoint.as_ref().map_or(0, |e| e.dead_nodes_cleaned),
            warnings: Vec::new(),
            log: log.map(LogStates::finish),
        })
        // The endpoint goes here: a recorder sees the publisher leave and ends.
    }
}

impl Ticked {
    fn into_outcome(
        self,
        recording: Option<Result<RecordReport, SessionError>>,
        stuck: Option<Stuck>,
    ) -> Outcome {
        let log = match (self.log, recording) {
            (Some(direct), _) => Some(direct.map(LogOutcome::Written).map_err(SessionError::from)),
            (None, Some(r)) => Some(r.map(LogOutcome::Recorded)),
            (None, None) => None,
        };
        Outcome {
            report: self.report,
            states: self.states,
            taps: self.taps,
            published: self.published,
            publish_failures: self.publish_failures,
            publish_error: self.publish_error,
            command_error: self.command_error,
            dead_nodes_cleaned: self.dead_nodes_cleaned,
            warnings: self.warnings,
            log,
            stuck,
            live_view: None,
        }
    }
}
