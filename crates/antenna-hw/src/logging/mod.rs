//! Logs in MCAP: the writer the recorder and simulated runs use, a reader that survives a cut
//! or damaged file (every chunk that verifies is read, the rest reported: [`read`]), `info`
//! and `recover`.
//!
//! A log (profile `ros2`, [`LOG_VERSION`]) holds:
//! - `/antenna/state`: one [`AntennaState`] per tick, encoded `cdr` with a `ros2msg` schema,
//!   `antenna_msgs/msg/AntennaState` (the shipped `ros2/antenna_msgs` package's): a
//!   `std_msgs/Header` then the struct's bytes, behind the 4-byte CDR header (Foxglove and
//!   `mcap-ros2-support` decode it, numpy reads it as a structured array at a fixed offset);
//! - the standard messages of [`ros2`]: `/joint_states`, `/antenna/wrench`, `/tf`, `/tf_static`;
//! - `/antenna/scene`: the beam (on the twin, its true beam too), the contact and the objects as
//!   a `foxglove_msgs/msg/SceneUpdate` at [`scene::SCENE_HZ`] of log time and at the last tick
//!   ([`crate::scene`] draws them);
//! - `/antenna/events`: what happened, as JSON with a JSON Schema (task phases, taps,
//!   contacts the task acted on, detector latches it did not, commands, faults, lost samples),
//!   derived from the states as they are written ([`events`]);
//! - `/rosout`: the events as `rcl_interfaces/msg/Log` lines, which bags carry too;
//! - metadata `antenna`: the software version, the configuration (TOML) and the run.
//!
//! Chunks are zstd-compressed and closed at least every second of log time, so a crash loses
//! at most the last second. [`LogWriter::create_bag`] writes the same as a rosbag2 directory
//! (`metadata.yaml` and the MCAP file, without the JSON events: its events are on `/rosout`).

pub mod bag;
pub mod events;
pub mod read;
pub mod recorder;
pub mod ros2;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{MessageHeader, Metadata, Record};
use mcap::{Compression, WriteOptions, Writer};

use self::events::events_between;
pub use self::read::{BadState, Damage, DamagedRecord, RecordError, Truncation};
use self::read::{Item, Tail, Walk};
use crate::files::{self, FileError};
use crate::protocol::meta::RunMeta;
use crate::protocol::state::{
    AntennaState, STATE_SCHEMA_NAME, STATE_TYPE_NAME, STATE_VERSION, legacy_message_definition,
};
use crate::scene::{self, BeamScene, SceneBuilder};
use crate::truth::TruthTap;

pub const STATE_TOPIC: &str = "/antenna/state";
pub const EVENTS_TOPIC: &str = "/antenna/events";
pub const METADATA_NAME: &str = "antenna";
/// The CDR encapsulation header: little-endian plain CDR.
pub const CDR_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// The layout of the logs: 1 (unsaid) the state's bytes alone and no profile; 2 the `ros2`
/// profile, a header before the state's bytes, the standard messages beside them. Both are read.
pub const LOG_VERSION: u32 = 2;
/// A chunk is closed at least this often (log time, ns).
pub const FLUSH_INTERVAL_NS: u64 = 1_000_000_000;

const EVENTS_SCHEMA: &str = r#"{
  "title": "antenna.Event",
  "description": "Something that happened in a run of the antenna's engine",
  "type": "object",
  "properties": {
    "tick": {"type": "integer", "description": "the engine's tick"},
    "time_s": {"type": "number", "description": "the sensors' time"},
    "kind": {"type": "string", "enum": ["phase", "tap", "contact", "detector_latched", "command", "fault", "cut", "lost_samples"]},
    "detail": {"type": "string", "description": "the event in words"},
    "values": {"type": "object", "description": "the event's numbers"}
  },
  "required": ["tick", "time_s", "kind", "detail"]
}"#;

#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: mcap: {}", Chain(source))]
    Mcap {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error("{path}: not an antenna log: {detail}")]
    NotAntennaLog { path: PathBuf, detail: String },
    /// A device, a pipe or a directory, or a file larger than [`MAX_LOG_BYTES`].
    #[error("{0}")]
    NotALogFile(FileError),
    /// Writing failed at a tick (a full disk, say): the log ends there, the run went on.
    #[error("the log stopped at tick {tick}: {source}")]
    StoppedAt { tick: u64, source: Box<LogError> },
}

/// The largest log read: it is read whole into memory (at 1 kHz, about 10 hours of states).
pub const MAX_LOG_BYTES: u64 = 4 << 30;

/// The bytes of the log at `path`, refused before reading when it is no regular file.
fn log_bytes(path: &Path) -> Result<Vec<u8>, LogError> {
    files::read(path, MAX_LOG_BYTES, "log").map_err(|e| match e {
        FileError::Io { path, source } => LogError::Io { path, source },
        other => LogError::NotALogFile(other),
    })
}

/// An error and its sources in one line: `mcap`'s I/O error says only "I/O error from writing,
/// or reading a compression stream" and keeps what went wrong (a full disk) as its source.
struct Chain<'a>(&'a dyn std::error::Error);

impl std::fmt::Display for Chain<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)?;
        let mut source = self.0.source();
        while let Some(e) = source {
            write!(f, ": {e}")?;
            source = e.source();
        }
        Ok(())
    }
}

/// What a finished log holds.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LogSummary {
    pub path: PathBuf,
    pub states: u64,
    pub events: u64,
    /// Samples missing from the state sequence.
    pub lost_samples: u64,
    pub bytes: u64,
}

/// The scenes of a log, drawn at [`scene::SCENE_HZ`] of log time and at the last state: the
/// log writer's, and `write_runs`' (Python) for the runs it exports.
pub struct SceneDrawer {
    builder: SceneBuilder,
    objects: ros2::SceneObjects,
    /// Redrawn at each scene, its buffers reused.
    scene: BeamScene,
    /// Where a run of the twin leaves its true beam ([`LogWriter::with_truth`]).
    truth: Option<Arc<TruthTap>>,
    /// The log time the next scene is due at (ns).
    next_ns: u64,
    /// The sequence number of the last state drawn.
    drawn: Option<u64>,
    count: u64,
    tick: String,
    wake_ns: String,
}

impl SceneDrawer {
    /// The drawer of runs of `config`; None when its beam cannot be estimated.
    pub fn new(config: &antenna_core::config::Config) -> Option<Self> {
        let builder = SceneBuilder::from_config(config).ok()?;
        Some(Self {
            objects: ros2::SceneObjects::new(builder.objects()),
            builder,
            scene: BeamScene::default(),
            truth: None,
            next_ns: 0,
            drawn: None,
            count: 0,
            tick: String::new(),
            wake_ns: String::new(),
        })
    }

    /// Whether a state logged at `log_time` gets a scene.
    pub fn due(&self, log_time: u64) -> bool {
        log_time >= self.next_ns
    }

    /// Whether `last`, the log's last state, still needs its scene (one that shows where the
    /// run ended).
    pub fn wants_last(&self, last: &AntennaState) -> bool {
        self.drawn != Some(last.sequence[0])
    }

    /// The scene of `state` into `message` (CDR), and the next one due [`scene::SCENE_HZ`]
    /// later.
    pub fn encode(&mut self, state: &AntennaState, log_time: u64, message: &mut Vec<u8>) {
        self.builder.update(state, &mut self.scene);
        self.scene.take_truth(self.truth.as_deref(), state);
        self.tick.clear();
        self.wake_ns.clear();
        // Writing to a String cannot fail.
        let _ = write!(self.tick, "{}", state.tick[0]);
        let _ = write!(self.wake_ns, "{}", state.wake_ns[0]);
        ros2::encode_scene(
            message,
            &self.scene,
            &self.objects,
            log_time,
            &self.tick,
            &self.wake_ns,
        );
        self.next_ns = log_time + (1e9 / scene::SCENE_HZ) as u64;
        self.drawn = Some(state.sequence[0]);
        self.count += 1;
    }

    /// Scenes drawn.
    pub fn count(&self) -> u64 {
        self.count
    }
}

/// The scene's channel of a log and what draws it.
struct SceneLog {
    channel: u16,
    drawer: SceneDrawer,
}

/// Writes an antenna log (see the module's docs).
pub struct LogWriter {
    writer: Writer<BufWriter<File>>,
    path: PathBuf,
    state_channel: u16,
    /// None in a rosbag2 bag.
    events_channel: Option<u16>,
    rosout_channel: u16,
    joint_channel: u16,
    wrench_channel: u16,
    tf_channel: u16,
    tf_static_channel: u16,
    /// None when the run's configuration does not parse (a log from a foreign writer's
    /// metadata): the states are logged all the same.
    scene: Option<SceneLog>,
    /// The rosbag2 directory whose `metadata.yaml` [`Self::finish`] writes.
    bag_dir: Option<PathBuf>,
    first_log_time: Option<u64>,
    last_log_time: u64,
    start_unix_ns: u64,
    last_flush_ns: Option<u64>,
    previous: Option<AntennaState>,
    states: u64,
    events: u64,
    lost_samples: u64,
    message: Vec<u8>,
}

impl LogWriter {
    pub fn create(path: impl AsRef<Path>, meta: &RunMeta) -> Result<Self, LogError> {
        Self::open(path.as_ref().to_path_buf(), meta, None)
    }

    /// [`Self::create`], or [`Self::create_bag`] when `bag`.
    pub fn create_as(path: impl AsRef<Path>, meta: &RunMeta, bag: bool) -> Result<Self, LogError> {
        if bag {
            Self::create_bag(path, meta)
        } else {
            Self::create(path, meta)
        }
    }

    /// A rosbag2 directory `dir` (made if missing): `DIR_0.mcap` in it now, and its
    /// `metadata.yaml` when the log is finished.
    pub fn create_bag(dir: impl AsRef<Path>, meta: &RunMeta) -> Result<Self, LogError> {
        let dir = dir.as_ref().to_path_buf();
        let path = dir.join(bag::file_name(&dir));
        std::fs::create_dir_all(&dir).map_err(|source| LogError::Io {
            path: dir.clone(),
            source,
        })?;
        Self::open(path, meta, Some(dir))
    }

    fn open(path: PathBuf, meta: &RunMeta, bag_dir: Option<PathBuf>) -> Result<Self, LogError> {
        let mcap_err = |source| LogError::Mcap {
            path: path.clone(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| LogError::Io {
                path: path.clone(),
                source,
            })?;
        }
        let file = File::create(&path).map_err(|source| LogError::Io {
            path: path.clone(),
            source,
        })?;
        let mut writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .chunk_size(Some(16 << 20))
            .profile(ros2::PROFILE)
            .library(format!("antenna {}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        let mut info = BTreeMap::new();
        info.insert("software_version".into(), meta.software_version.clone());
        info.insert("config_toml".into(), meta.config_toml.clone());
        info.insert("backend".into(), meta.backend.clone());
        info.insert("started_unix_ns".into(), meta.started_unix_ns.to_string());
        info.insert("state_type_name".into(), STATE_TYPE_NAME.into());
        info.insert("state_version".into(), STATE_VERSION.to_string());
        info.insert("state_size".into(), AntennaState::SIZE.to_string());
        info.insert("log_version".into(), LOG_VERSION.to_string());
        writer
            .write_metadata(&Metadata {
                name: METADATA_NAME.into(),
                metadata: info,
            })
            .map_err(mcap_err)?;
        let mut add = |name: &str, schema: &str, topic: &str, qos: &str| {
            let schema = writer.add_schema(name, "ros2msg", schema.as_bytes())?;
            let mut channel_meta = BTreeMap::new();
            // What rosbag2 writes on a channel: the QoS its publisher offered.
            channel_meta.insert("offered_qos_profiles".into(), qos.to_string());
            if topic == STATE_TOPIC {
                channel_meta.insert("state_version".into(), STATE_VERSION.to_string());
                channel_meta.insert("log_version".into(), LOG_VERSION.to_string());
            }
            writer.add_channel(schema, topic, "cdr", &channel_meta)
        };
        let state_channel = add(
            STATE_SCHEMA_NAME,
            &ros2::state_schema(),
            STATE_TOPIC,
            bag::QOS_VOLATILE,
        )
        .map_err(mcap_err)?;
        let joint_channel = add(
            ros2::JOINT_STATE_TYPE,
            &ros2::joint_state_schema(),
            ros2::JOINT_STATES_TOPIC,
            bag::QOS_VOLATILE,
        )
        .map_err(mcap_err)?;
        let wrench_channel = add(
            ros2::WRENCH_TYPE,
            &ros2::wrench_schema(),
            ros2::WRENCH_TOPIC,
            bag::QOS_VOLATILE,
        )
        .map_err(mcap_err)?;
        let tf_channel = add(
            ros2::TF_TYPE,
            &ros2::tf_schema(),
            ros2::TF_TOPIC,
            bag::QOS_VOLATILE,
        )
        .map_err(mcap_err)?;
        let tf_static_channel = add(
            ros2::TF_TYPE,
            &ros2::tf_schema(),
            ros2::TF_STATIC_TOPIC,
            bag::QOS_LATCHED,
        )
        .map_err(mcap_err)?;
        let scene = match antenna_core::config::Config::from_toml_str(&meta.config_toml)
            .ok()
            .and_then(|c| SceneDrawer::new(&c))
        {
            Some(drawer) => Some(SceneLog {
                channel: add(
                    ros2::SCENE_TYPE,
                    &ros2::scene_schema(),
                    ros2::SCENE_TOPIC,
                    bag::QOS_VOLATILE,
                )
                .map_err(mcap_err)?,
                drawer,
            }),
            None => None,
        };
        let rosout_channel = add(
            ros2::LOG_TYPE,
            &ros2::log_schema(),
            ros2::ROSOUT_TOPIC,
            bag::QOS_VOLATILE,
        )
        .map_err(mcap_err)?;
        let events_channel = if bag_dir.is_none() {
            let events_schema = writer
                .add_schema("antenna.Event", "jsonschema", EVENTS_SCHEMA.as_bytes())
                .map_err(mcap_err)?;
            Some(
                writer
                    .add_channel(events_schema, EVENTS_TOPIC, "json", &BTreeMap::new())
                    .map_err(mcap_err)?,
            )
        } else {
            None
        };
        Ok(Self {
            writer,
            path,
            state_channel,
            events_channel,
            rosout_channel,
            joint_channel,
            wrench_channel,
            tf_channel,
            tf_static_channel,
            scene,
            bag_dir,
            first_log_time: None,
            last_log_time: 0,
            start_unix_ns: meta.started_unix_ns,
            last_flush_ns: None,
            previous: None,
            states: 0,
            events: 0,
            lost_samples: 0,
            message: Vec::with_capacity(CDR_HEADER.len() + ros2::STATE_PREFIX + AntennaState::SIZE),
        })
    }

    fn mcap_err(&self, source: mcap::McapError) -> LogError {
        LogError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    /// Draw the true beam from `tap` in the scenes (a run of the twin, whose hardware is
    /// [`crate::truth::Probed`] on `tap`).
    pub fn with_truth(mut self, tap: Arc<TruthTap>) -> Self {
        if let Some(s) = self.scene.as_mut() {
            s.drawer.truth = Some(tap);
        }
        self
    }

    /// One tick's state, and the events it brings.
    pub fn write_state(&mut self, state: &AntennaState) -> Result<(), LogError> {
        let log_time = self.start_unix_ns + (state.time_s[0].max(0.0) * 1e9).round() as u64;
        for (kind, detail, values) in events_between(self.previous.as_ref(), state) {
            self.write_event(state, log_time, kind, &detail, values)?;
        }
        if let Some(p) = &self.previous {
            self.lost_samples += state.sequence[0].saturating_sub(p.sequence[0] + 1);
        }
        if self.first_log_time.is_none() {
            ros2::encode_tf_static(&mut self.message, log_time);
            self.write_message(self.tf_static_channel, 0, log_time)?;
        }
        self.first_log_time.get_or_insert(log_time);
        self.last_log_time = log_time;
        let sequence = state.sequence[0] as u32;
        ros2::encode_state(&mut self.message, state, log_time);
        self.write_message(self.state_channel, sequence, log_time)?;
        ros2::encode_joint_state(&mut self.message, state, self.previous.as_ref(), log_time);
        self.write_message(self.joint_channel, sequence, log_time)?;
        ros2::encode_wrench(&mut self.message, state, log_time);
        self.write_message(self.wrench_channel, sequence, log_time)?;
        ros2::encode_tf(&mut self.message, state, log_time);
        self.write_message(self.tf_channel, sequence, log_time)?;
        if self.scene.as_ref().is_some_and(|s| s.drawer.due(log_time)) {
            self.write_scene(state, log_time)?;
        }
        self.states += 1;
        self.previous = Some(*state);
        let last = *self.last_flush_ns.get_or_insert(log_time);
        if log_time.saturating_sub(last) >= FLUSH_INTERVAL_NS {
            self.writer.flush().map_err(|e| self.mcap_err(e))?;
            self.last_flush_ns = Some(log_time);
        }
        Ok(())
    }

    /// The scene of `state`.
    fn write_scene(&mut self, state: &AntennaState, log_time: u64) -> Result<(), LogError> {
        let Some(s) = self.scene.as_mut() else {
            return Ok(());
        };
        let sequence = s.drawer.count() as u32;
        s.drawer.encode(state, log_time, &mut self.message);
        let channel = s.channel;
        self.write_message(channel, sequence, log_time)
    }

    /// `self.message` on `channel`.
    fn write_message(
        &mut self,
        channel: u16,
        sequence: u32,
        log_time: u64,
    ) -> Result<(), LogError> {
        let header = MessageHeader {
            channel_id: channel,
            sequence,
            log_time,
            publish_time: log_time,
        };
        self.writer
            .write_to_known_channel(&header, &self.message)
            .map_err(|e| self.mcap_err(e))
    }

    fn write_event(
        &mut self,
        state: &AntennaState,
        log_time: u64,
        kind: &str,
        detail: &str,
        values: serde_json::Value,
    ) -> Result<(), LogError> {
        let level = match kind {
            "fault" | "cut" => ros2::level::ERROR,
            "lost_samples" => ros2::level::WARN,
            "command" if state.command_refusal[0] != 0 => ros2::level::WARN,
            "phase" => ros2::level::DEBUG,
            _ => ros2::level::INFO,
        };
        ros2::encode_log(
            &mut self.message,
            log_time,
            level,
            &format!("{kind}: {detail}"),
        );
        self.write_message(self.rosout_channel, self.events as u32, log_time)?;
        if let Some(events_channel) = self.events_channel {
            let event = serde_json::json!({
                "tick": state.tick[0],
                "time_s": state.time_s[0],
                "kind": kind,
                "detail": detail,
                "values": values,
            });
            let data = serde_json::to_vec(&event).expect("an event serialises");
            let header = MessageHeader {
                channel_id: events_channel,
                sequence: self.events as u32,
                log_time,
                publish_time: log_time,
            };
            self.writer
                .write_to_known_channel(&header, &data)
                .map_err(|e| self.mcap_err(e))?;
        }
        self.events += 1;
        Ok(())
    }

    /// Close the last chunk and write the summary.
    pub fn finish(mut self) -> Result<LogSummary, LogError> {
        // The last tick's scene, so that a player shows where the run ended.
        if let Some(last) = self.previous
            && self
                .scene
                .as_ref()
                .is_some_and(|s| s.drawer.wants_last(&last))
        {
            self.write_scene(&last, self.last_log_time)?;
        }
        self.writer.finish().map_err(|e| self.mcap_err(e))?;
        let mut inner = self.writer.into_inner();
        inner.flush().map_err(|source| LogError::Io {
            path: self.path.clone(),
            source,
        })?;
        let bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
        if let Some(dir) = &self.bag_dir {
            let first = self.first_log_time.unwrap_or(self.start_unix_ns);
            let metadata = bag::metadata_yaml(&bag::BagInfo {
                file: bag::file_name(dir),
                start_ns: first,
                duration_ns: self.last_log_time.saturating_sub(first),
                states: self.states,
                scenes: self.scene.as_ref().map(|s| s.drawer.count()),
                events: self.events,
            });
            let path = dir.join("metadata.yaml");
            std::fs::write(&path, metadata).map_err(|source| LogError::Io { path, source })?;
        }
        Ok(LogSummary {
            path: self.path,
            states: self.states,
            events: self.events,
            lost_samples: self.lost_samples,
            bytes,
        })
    }
}

/// The runner's observer that writes every tick's state to a log in the tick thread: for a
/// simulated run, which has no deadline to keep (a paced run records from a subscriber thread,
/// `recorder`). A failure to write ends the log, never the run: the antenna must not stop
/// because a disk is full.
pub struct LogStates {
    writer: Option<LogWriter>,
    error: Option<LogError>,
}

impl LogStates {
    pub fn new(writer: LogWriter) -> Self {
        Self {
            writer: Some(writer),
            error: None,
        }
    }

    /// Close the log: its summary, or the error that stopped it.
    pub fn finish(self) -> Result<LogSummary, LogError> {
        match (self.error, self.writer) {
            (Some(e), _) => Err(e),
            (None, Some(w)) => w.finish(),
            (None, None) => unreachable!("a log stops only with an error"),
        }
    }
}

impl crate::runtime::TickObserver for LogStates {
    fn observe(&mut self, tick: &crate::runtime::Tick<'_>) {
        if let Some(writer) = self.writer.as_mut()
            && let Err(e) = writer.write_state(tick.state)
        {
            self.error = Some(LogError::StoppedAt {
                tick: tick.frame.tick,
                source: Box::new(e),
            });
            self.writer = None;
        }
    }
}

/// A channel as read back.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelLog {
    pub topic: String,
    pub schema_name: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    pub messages: u64,
    pub first_log_time_ns: Option<u64>,
    pub last_log_time_ns: Option<u64>,
}

/// A log read back: every record and chunk that verified, in the file's order (a chunk is
/// read whole or not at all); the records skipped as damaged; where a cut file ends.
#[derive(Debug, Clone, Default)]
pub struct LogContents {
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    pub channels: Vec<ChannelLog>,
    pub states: Vec<AntennaState>,
    /// The events as JSON text.
    pub events: Vec<(u64, String)>,
    /// The chunks read.
    pub whole_chunks: u64,
    /// The records skipped as damaged (most are chunks), by their offset in the file.
    pub damaged: Vec<DamagedRecord>,
    /// The file ended before its summary: why the reading stopped.
    pub truncated: Option<Truncation>,
    /// The header's length before each state (see [`state_of`]), once its channel is read.
    state_prefix: Option<usize>,
    /// Every message read, kept only for `recover`.
    raw: Vec<RawMessage>,
    schemas: BTreeMap<u16, (String, String, Vec<u8>)>,
    channel_defs: BTreeMap<u16, (u16, String, String, BTreeMap<String, String>)>,
}

#[derive(Debug, Clone)]
struct RawMessage {
    channel_id: u16,
    sequence: u32,
    log_time: u64,
    publish_time: u64,
    data: Vec<u8>,
}

impl LogContents {
    /// The run's configuration from the metadata.
    pub fn config(
        &self,
    ) -> Option<Result<antenna_core::config::Config, antenna_core::config::ConfigError>> {
        let toml = self.metadata.get(METADATA_NAME)?.get("config_toml")?;
        Some(antenna_core::config::Config::from_toml_str(toml))
    }
    /// Samples missing from the state sequence, as (after this sequence, how many).
    pub fn state_gaps(&self) -> Vec<(u64, u64)> {
        self.states
            .windows(2)
            .filter_map(|w| {
                let missing = w[1].sequence[0].saturating_sub(w[0].sequence[0] + 1);
                (missing > 0).then_some((w[0].sequence[0], missing))
            })
            .collect()
    }
    pub fn duration_s(&self) -> f64 {
        match (self.states.first(), self.states.last()) {
            (Some(a), Some(b)) => b.time_s[0] - a.time_s[0],
            _ => 0.0,
        }
    }
}

/// Read a log: all of it, or every chunk that verifies of a cut or damaged one (see [`read`]).
/// A state whose layout is not this build's is an error, not a misreading.
pub fn read_log(path: impl AsRef<Path>) -> Result<LogContents, LogError> {
    let path = path.as_ref();
    read_log_bytes(path, &log_bytes(path)?, false)
}

/// [`read_log`] of a log in memory (received over a network, say).
pub fn read_log_from_bytes(bytes: &[u8]) -> Result<LogContents, LogError> {
    read_log_bytes(Path::new("(memory)"), bytes, false)
}

/// `keep_messages`: also keep every message's bytes (for `recover`).
fn read_log_bytes(path: &Path, bytes: &[u8], keep_messages: bool) -> Result<LogContents, LogError> {
    let mut out = LogContents::default();
    let tail = read::summary(bytes).unwrap_or_else(|damaged| {
        out.damaged.push(damaged);
        Tail::NoSummary
    });
    let no_footer = matches!(tail, Tail::NoFooter);
    let summary = match tail {
        Tail::Summary(s) => Some(s),
        _ => None,
    };
    let index = summary.as_ref().map(|s| s.chunks.clone());
    let Some((mut walk, magic)) = Walk::new(bytes, index) else {
        return Err(LogError::NotAntennaLog {
            path: path.to_path_buf(),
            detail: "no MCAP magic at its start, and no chunk in it".into(),
        });
    };
    out.damaged.extend(magic);
    // The summary's schemas and channels first: the first chunk holds them too, but it may be
    // the damaged one.
    for r in summary.into_iter().flat_map(|s| s.records) {
        take(&mut out, r, path, keep_messages)?;
    }
    for item in &mut walk {
        let (offset, opcode, records, verified) = match item {
            Item::Damaged(d) => {
                out.damaged.push(d);
                continue;
            }
            // Nothing vouches for a record outside the chunks.
            Item::Record {
                offset,
                opcode,
                record,
            } => (offset, opcode, vec![record], false),
            Item::Chunk(c) => {
                let records =
                    read::chunk_records(&c.data).map_err(|e| LogError::NotAntennaLog {
                        path: path.to_path_buf(),
                        detail: format!("a chunk that verified does not parse: {e}"),
                    })?;
                let taken = take_all(&mut out, records, c.verified, path, keep_messages)?;
                match taken {
                    None => out.whole_chunks += 1,
                    Some(reason) => out.damaged.push(DamagedRecord {
                        offset: c.offset,
                        opcode: Some(mcap::records::op::CHUNK),
                        reason,
                        resumed_at: None,
                    }),
                }
                continue;
            }
        };
        if let Some(reason) = take_all(&mut out, records, verified, path, keep_messages)? {
            out.damaged.push(DamagedRecord {
                offset,
                opcode: Some(opcode),
                reason,
                resumed_at: None,
            });
        }
    }
    if let Some((at, _)) = walk.data_end
        && no_footer
    {
        // The data section is whole, but what should follow it is not.
        out.damaged.push(DamagedRecord {
            offset: (at + read::DATA_END_RECORD) as u64,
            opcode: Some(mcap::records::op::FOOTER),
            reason: Damage::NoFooter,
            resumed_at: None,
        });
    }
    if let Some((at, saved)) = walk.data_end
        && saved != 0
        && out.damaged.iter().all(|d| d.offset >= at as u64)
    {
        // Damage the chunks' CRCs cannot see: in the metadata, say.
        let calculated = crc32fast::hash(&bytes[..at]);
        if calculated != saved {
            out.damaged.push(DamagedRecord {
                offset: at as u64,
                opcode: Some(mcap::records::op::DATA_END),
                reason: Damage::DataSectionCrc { saved, calculated },
                resumed_at: None,
            });
        }
    }
    out.damaged.sort_by_key(|d| d.offset);
    out.truncated = walk.truncated;
    Ok(out)
}

/// A state message's state, after `prefix` bytes of header ([`ros2::STATE_PREFIX`] in a log
/// of version 2, none in one of version 1).
fn state_of(data: &[u8], prefix: usize) -> Result<AntennaState, BadState> {
    let expected = CDR_HEADER.len() + prefix + AntennaState::SIZE;
    let body = data
        .strip_prefix(&CDR_HEADER)
        .filter(|_| data.len() == expected);
    let Some(body) = body else {
        return Err(BadState::Size {
            bytes: data.len(),
            expected,
        });
    };
    let (header, state) = body.split_at(prefix);
    // The stamp is the log's; the frame id (its length, its text, the padding) is fixed.
    if prefix > 0 && !is_state_header_tail(&header[8..]) {
        return Err(BadState::Header);
    }
    let state = AntennaState::from_bytes(state).ok_or(BadState::Size {
        bytes: data.len(),
        expected,
    })?;
    state.check()?;
    Ok(state)
}

/// Whether `tail` is a version 2 state header's bytes after its stamp: the frame id's length
/// with its NUL, [`ros2::BASE_FRAME`], then NULs up to the state.
fn is_state_header_tail(tail: &[u8]) -> bool {
    let frame = ros2::BASE_FRAME.as_bytes();
    let Some((length, rest)) = tail.split_first_chunk::<4>() else {
        return false;
    };
    u32::from_le_bytes(*length) as usize == frame.len() + 1
        && rest.starts_with(frame)
        && rest[frame.len()..].iter().all(|&b| b == 0)
}

/// The header's length before a state of a log whose state schema is `schema`: None for a
/// schema this build does not read.
fn state_prefix(schema: &[u8]) -> Option<usize> {
    if schema == ros2::state_schema().as_bytes() {
        Some(ros2::STATE_PREFIX)
    } else if schema == legacy_message_definition().as_bytes() {
        Some(0)
    } else {
        None
    }
}

/// Take a chunk's records (or one outside the chunks) whole, or none of them: the damage that
/// skips them when their bytes were not vouched for by a CRC (`verified`), or when they are on
/// a channel whose definition was lost with a damaged record. An error when a verified chunk
/// holds what this build cannot read.
fn take_all(
    out: &mut LogContents,
    records: Vec<Record<'_>>,
    verified: bool,
    path: &Path,
    keep_messages: bool,
) -> Result<Option<Damage>, LogError> {
    let mut defined = Vec::new();
    for r in &records {
        match r {
            Record::Channel(c) => defined.push((c.id, c.topic.as_str())),
            Record::Message { header, data } => {
                let id = header.channel_id;
                let topic = defined
                    .iter()
                    .rev()
                    .find(|(c, _)| *c == id)
                    .map(|(_, t)| *t)
                    .or_else(|| out.channel_defs.get(&id).map(|d| d.1.as_str()));
                match topic {
                    None if !out.damaged.is_empty() => {
                        return Ok(Some(Damage::UndefinedChannel { channel_id: id }));
                    }
                    // `take` says what is wrong.
                    None => break,
                    Some(STATE_TOPIC) if !verified => {
                        // Before its channel is taken, a state's layout is its size's.
                        let prefix = out.state_prefix.unwrap_or(
                            if data.len() == CDR_HEADER.len() + AntennaState::SIZE {
                                0
                            } else {
                                ros2::STATE_PREFIX
                            },
                        );
                        if let Err(bad) = state_of(data, prefix) {
                            return Ok(Some(Damage::BadState(bad)));
                        }
                    }
                    Some(_) => {}
                }
            }
            _ => {}
        }
    }
    for r in records {
        take(out, r, path, keep_messages)?;
    }
    Ok(None)
}

fn take(
    out: &mut LogContents,
    record: Record<'_>,
    path: &Path,
    keep_messages: bool,
) -> Result<(), LogError> {
    match record {
        Record::Metadata(m) => {
            out.metadata.insert(m.name, m.metadata);
        }
        Record::Schema { header, data } => {
            out.schemas
                .insert(header.id, (header.name, header.encoding, data.into_owned()));
        }
        Record::Channel(c) => {
            if c.topic == STATE_TOPIC {
                let prefix = out
                    .schemas
                    .get(&c.schema_id)
                    .and_then(|(_, _, data)| state_prefix(data));
                out.state_prefix = prefix;
                if prefix.is_none() {
                    return Err(LogError::NotAntennaLog {
                        path: path.to_path_buf(),
                        detail: format!(
                            "its states have another layout than this build's (version {STATE_VERSION})"
                        ),
                    });
                }
            }
            let (schema_name, schema_encoding) = out
                .schemas
                .get(&c.schema_id)
                .map(|(n, e, _)| (n.clone(), e.clone()))
                .unwrap_or_default();
            if !out.channels.iter().any(|x| x.topic == c.topic) {
                out.channels.push(ChannelLog {
                    topic: c.topic.clone(),
                    schema_name,
                    schema_encoding,
                    message_encoding: c.message_encoding.clone(),
                    messages: 0,
                    first_log_time_ns: None,
                    last_log_time_ns: None,
                });
            }
            out.channel_defs
                .insert(c.id, (c.schema_id, c.topic, c.message_encoding, c.metadata));
        }
        Record::Message { header, data } => {
            let Some((_, topic, _, _)) = out.channel_defs.get(&header.channel_id) else {
                return Err(LogError::NotAntennaLog {
                    path: path.to_path_buf(),
                    detail: format!("a message on unknown channel {}", header.channel_id),
                });
            };
            let topic = topic.clone();
            if let Some(c) = out.channels.iter_mut().find(|c| c.topic == topic) {
                c.messages += 1;
                c.first_log_time_ns.get_or_insert(header.log_time);
                c.last_log_time_ns = Some(header.log_time);
            }
            if topic == STATE_TOPIC {
                let prefix = out.state_prefix.unwrap_or(ros2::STATE_PREFIX);
                let state = state_of(&data, prefix).map_err(|e| LogError::NotAntennaLog {
                    path: path.to_path_buf(),
                    detail: format!("{e} (this build reads state version {STATE_VERSION})"),
                })?;
                out.states.push(state);
            } else if topic == EVENTS_TOPIC {
                out.events
                    .push((header.log_time, String::from_utf8_lossy(&data).into_owned()));
            }
            if !keep_messages {
                return Ok(());
            }
            out.raw.push(RawMessage {
                channel_id: header.channel_id,
                sequence: header.sequence,
                log_time: header.log_time,
                publish_time: header.publish_time,
                data: data.into_owned(),
            });
        }
        _ => {}
    }
    Ok(())
}

/// What `recover` saved.
#[derive(Debug, Clone, PartialEq)]
pub struct RecoverReport {
    pub messages: u64,
    pub states: u64,
    pub whole_chunks: u64,
    /// The input's records skipped as damaged.
    pub damaged: Vec<DamagedRecord>,
    /// Why the input's reading stopped (None: it was whole).
    pub truncated: Option<Truncation>,
}

/// Rewrite `input` (cut or damaged, say) as a whole log at `output`: every message of every
/// chunk of it that verifies (see [`read_log`]), with a summary.
pub fn recover(
    input: impl AsRef<Path>,
    output: impl AsRef<Path>,
) -> Result<RecoverReport, LogError> {
    let input = input.as_ref();
    let contents = read_log_bytes(input, &log_bytes(input)?, true)?;
    let output = output.as_ref();
    let mcap_err = |source| LogError::Mcap {
        path: output.to_path_buf(),
        source,
    };
    let file = File::create(output).map_err(|source| LogError::Io {
        path: output.to_path_buf(),
        source,
    })?;
    let mut writer = WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .profile(ros2::PROFILE)
        .create(BufWriter::new(file))
        .map_err(mcap_err)?;
    for (name, metadata) in &contents.metadata {
        writer
            .write_metadata(&Metadata {
                name: name.clone(),
                metadata: metadata.clone(),
            })
            .map_err(mcap_err)?;
    }
    let mut schema_ids = BTreeMap::new();
    for (id, (name, encoding, data)) in &contents.schemas {
        schema_ids.insert(
            *id,
            writer.add_schema(name, encoding, data).map_err(mcap_err)?,
        );
    }
    let mut channel_ids = BTreeMap::new();
    for (id, (schema, topic, encoding, metadata)) in &contents.channel_defs {
        let schema = schema_ids.get(schema).copied().unwrap_or(0);
        channel_ids.insert(
            *id,
            writer
                .add_channel(schema, topic, encoding, metadata)
                .map_err(mcap_err)?,
        );
    }
    for m in &contents.raw {
        // Every message taken is on a channel taken (`take` refuses any other).
        let Some(&channel_id) = channel_ids.get(&m.channel_id) else {
            return Err(LogError::NotAntennaLog {
                path: input.to_path_buf(),
                detail: format!("a message on unknown channel {}", m.channel_id),
            });
        };
        let header = MessageHeader {
            channel_id,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        writer
            .write_to_known_channel(&header, &m.data)
            .map_err(mcap_err)?;
    }
    writer.finish().map_err(mcap_err)?;
    writer.into_inner().flush().map_err(|source| LogError::Io {
        path: output.to_path_buf(),
        source,
    })?;
    Ok(RecoverReport {
        messages: contents.raw.len() as u64,
        states: contents.states.len() as u64,
        whole_chunks: contents.whole_chunks,
        damaged: contents.damaged,
        truncated: contents.truncated,
    })
}

/// `antenna info`: channels, counts, duration, gaps, in words.
pub fn describe(contents: &LogContents) -> String {
    let mut text = String::new();
    if let Some(m) = contents.metadata.get(METADATA_NAME) {
        let get = |k: &str| m.get(k).map(|s| s.as_str());
        text += &format!("antenna {}", get("software_version").unwrap_or("?"));
        if let Some(b) = get("backend") {
            text += &format!(" on {b}");
        }
        if let Some(v) = get("state_version") {
            text += &format!(", state version {v}");
        }
        if let Some(d) = get("description").filter(|d| !d.is_empty()) {
            text += &format!(": {d}");
        }
        text += "\n";
    }
    for c in &contents.channels {
        let span = match (c.first_log_time_ns, c.last_log_time_ns) {
            (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
            _ => 0.0,
        };
        text += &format!(
            "{:<18} {:>9} messages over {:>9.3} s  ({} / {}: {})\n",
            c.topic, c.messages, span, c.message_encoding, c.schema_encoding, c.schema_name
        );
    }
    if let (Some(a), Some(b)) = (contents.states.first(), contents.states.last()) {
        text += &format!(
            "ticks {} .. {}, {:.3} s\n",
            a.tick[0],
            b.tick[0],
            contents.duration_s()
        );
    }
    let gaps = contents.state_gaps();
    let missing: u64 = gaps.iter().map(|g| g.1).sum();
    text += &format!("gaps: {} ({} samples missing)\n", gaps.len(), missing);
    for (after, n) in gaps.iter().take(10) {
        text += &format!("  {n} missing after sequence {after}\n");
    }
    text += &format!("whole chunks: {}\n", contents.whole_chunks);
    if !contents.damaged.is_empty() {
        text += &format!(
            "damaged: {} records skipped, every chunk that verified read\n",
            contents.damaged.len()
        );
        for d in contents.damaged.iter().take(10) {
            text += &format!("  {d}\n");
        }
        if contents.damaged.len() > 10 {
            text += &format!("  ... and {} more\n", contents.damaged.len() - 10);
        }
    }
    if let Some(why) = &contents.truncated {
        text += &format!("truncated: read up to the last whole chunk ({why})\n");
    }
    text
}
