//! The live view in Foxglove: the Foxglove WebSocket protocol served by the official SDK (the
//! `foxglove` crate), off the real-time thread.
//!
//! The runner's observer, [`Feed`], copies each tick's state into a bounded queue and never
//! waits: a full queue drops the state and counts it. The view's own thread takes the states
//! from the queue, encodes them and hands them to the SDK's server, whose tokio tasks send them
//! to each client through a queue of its own that drops a slow client's oldest messages. A slow
//! or dead viewer therefore costs the tick one `try_send` of a copy of the state.
//!
//! Channels (the scene, the frames and the events in Foxglove's well-known protobuf schemas,
//! the signals as JSON with a JSON schema):
//! - [`STATE_TOPIC`]: the whole state, every field of [`STATE_FIELDS`] (NaN as null);
//! - [`JOINTS_TOPIC`]: the two motors' angles, velocities (the encoders' finite difference
//!   between the states received), references and voltages;
//! - [`WRENCH_TOPIC`]: the force/torque sensor's wrench in the sensor frame;
//! - [`SCENE_TOPIC`]: a `foxglove.SceneUpdate` of the scene [`crate::scene`] draws (the one the
//!   logs carry): the estimated beam (eq. 19 from the state's encoder angles and coupling
//!   torques) as a line strip, the observer's tip, the contact point with the sensor's force
//!   as an arrow, and the configuration's objects;
//! - [`FRAMES_TOPIC`]: `foxglove.FrameTransforms` world -> base_link -> sensor_link, the logs'
//!   frames;
//! - [`EVENTS_TOPIC`]: `foxglove.Log`: detectors latching, taps, task phases, faults, commands.
//!
//! Rates: the signals at the tick's full rate (1 kHz) while the view keeps up, since contact
//! transients and the detectors' signals last milliseconds; the scene and the frames at
//! [`SCENE_HZ`] of wall time, what a 3D panel draws. A channel nobody subscribes to is not
//! encoded at all.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use antenna_core::config::Config;
use foxglove::schemas::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms,
    KeyValuePair, LinePrimitive, Log, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    Timestamp, Vector3 as FgVector3, line_primitive, log,
};
use foxglove::{Channel, ChannelBuilder, Context, RawChannel, Schema, WebSocketServer};
use serde_json::{Map, Value, json};

use crate::protocol::state::{AntennaState, FieldType, STATE_FIELDS};
use crate::runtime::{Tick, TickObserver};
use crate::scene::{self, BeamScene, Primitive, SceneBuilder, Solid};
use crate::truth::TruthTap;

/// Where `antenna run --foxglove` serves without an address (Foxglove's default).
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";
/// States the queue holds: a second at 1 kHz, room for the view's thread to be descheduled.
pub const QUEUE_STATES: usize = 1024;
/// The scene's and the frames' rate (Hz of wall time; the logs draw it at the same rate of
/// their log time).
pub use crate::scene::SCENE_HZ;
/// How long the view's thread sleeps when its queue is empty: a viewer's latency, not a tick's.
const POLL: Duration = Duration::from_millis(2);
/// Messages the SDK queues for each client before it drops that client's oldest: about a third
/// of a second of the signals, so that a viewer that falls behind sees gaps, not a growing lag.
const CLIENT_BACKLOG: usize = 1024;
/// How long the end of a run waits for the viewers' connections to close.
const SHUTDOWN_WAIT: Duration = Duration::from_secs(1);

pub const STATE_TOPIC: &str = "/antenna/state";
pub const JOINTS_TOPIC: &str = "/antenna/joint_states";
pub const WRENCH_TOPIC: &str = "/antenna/wrench";
pub const SCENE_TOPIC: &str = "/antenna/scene";
pub const FRAMES_TOPIC: &str = "/tf";
pub const EVENTS_TOPIC: &str = "/antenna/events";

/// The frames of the transforms and the scene: the logs' (ROS 2's) names.
pub use crate::scene::{BASE_FRAME, SENSOR_FRAME, WORLD_FRAME};

/// Why the live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveViewError {
    #[error("the Foxglove server could not listen on {addr}: {reason}")]
    Serve { addr: SocketAddr, reason: String },
    #[error("the Foxglove channel {topic}: {reason}")]
    Channel { topic: &'static str, reason: String },
    #[error("the beam of the configuration: {0}")]
    Beam(String),
    #[error("the live view's thread could not start: {0}")]
    Thread(String),
}

/// The runner's observer: each tick's state into the view's queue, never waiting.
#[derive(Debug)]
pub struct Feed {
    queue: SyncSender<AntennaState>,
    /// States handed to the view, and those dropped because its queue was full (or it ended).
    pub queued: u64,
    pub dropped: u64,
}

impl Feed {
    /// A feed and the queue's other end, holding `capacity` states (at least one).
    pub fn bounded(capacity: usize) -> (Self, Receiver<AntennaState>) {
        let (queue, rx) = mpsc::sync_channel(capacity.max(1));
        let feed = Self {
            queue,
            queued: 0,
            dropped: 0,
        };
        (feed, rx)
    }
}

impl TickObserver for Feed {
    fn observe(&mut self, tick: &Tick<'_>) {
        // A bounded std channel's buffer is allocated up front: `try_send` copies the state
        // into it or refuses at once.
        match self.queue.try_send(*tick.state) {
            Ok(()) => self.queued += 1,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => self.dropped += 1,
        }
    }
}

/// What the view's thread did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ViewCounts {
    /// States taken from the queue, and messages handed to the server on each kind of channel.
    pub states: u64,
    pub signals: u64,
    pub scenes: u64,
    pub events: u64,
}

/// The live view of a run: the server and its thread. [`LiveView::finish`] after the run.
pub struct LiveView {
    addr: SocketAddr,
    thread: JoinHandle<ViewCounts>,
    server: foxglove::WebSocketServerHandle,
    // The server and the channels hold the context weakly: the view keeps it.
    _context: Arc<Context>,
}

/// How the live view came out: the feed's counts and the thread's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ViewReport {
    pub addr: SocketAddr,
    pub queued: u64,
    pub dropped: u64,
    pub view: ViewCounts,
}

impl LiveView {
    /// Serve the view of runs of `config` on `addr` (port 0: any free port), with its feed;
    /// `truth` is the tap of a twin's true beam, drawn beside the estimated one.
    pub fn start(
        addr: SocketAddr,
        config: &Config,
        truth: Option<Arc<TruthTap>>,
    ) -> Result<(Feed, LiveView), LiveViewError> {
        let builder =
            SceneBuilder::from_config(config).map_err(|e| LiveViewError::Beam(e.to_string()))?;
        // A context of its own: two runs of one process (Python) never share channels.
        let ctx = Context::new();
        let channels = Channels::new(&ctx)?;
        let server = WebSocketServer::new()
            .name("antenna")
            .bind(addr.ip().to_string(), addr.port())
            .context(&ctx)
            .message_backlog_size(CLIENT_BACKLOG)
            .start_blocking()
            .map_err(|e| LiveViewError::Serve {
                addr,
                reason: e.to_string(),
            })?;
        let bound = SocketAddr::new(addr.ip(), server.port());
        let (feed, rx) = Feed::bounded(QUEUE_STATES);
        let objects = objects_entity(builder.objects());
        let thread = std::thread::Builder::new()
            .name("foxglove-view".into())
            .spawn(move || {
                let mut view = View::new(channels, builder, objects, truth);
                view.serve(&rx);
                view.counts
            })
            .map_err(|e| LiveViewError::Thread(e.to_string()))?;
        Ok((
            feed,
            LiveView {
                addr: bound,
                thread,
                server,
                _context: ctx,
            },
        ))
    }

    /// The address the server listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// After the run (the feed dropped, or given back here): the view sends what is queued,
    /// then the server closes.
    pub fn finish(self, feed: Feed) -> ViewReport {
        let (queued, dropped) = (feed.queued, feed.dropped);
        drop(feed);
        let view = self.thread.join().unwrap_or_default();
        // A graceful close takes milliseconds; a viewer that stopped reading holds its close
        // frame until TCP gives up (tens of seconds), and the run's end must not wait for it.
        let shutdown = self.server.stop();
        let (done, closed) = mpsc::channel();
        let waiter = std::thread::Builder::new()
            .name("foxglove-close".into())
            .spawn(move || {
                shutdown.wait_blocking();
                let _ = done.send(());
            });
        if waiter.is_ok() {
            // Past the bound the closing thread is left to finish on its own (the process's
            // exit ends it).
            let _ = closed.recv_timeout(SHUTDOWN_WAIT);
        }
        ViewReport {
            addr: self.addr,
            queued,
            dropped,
            view,
        }
    }
}

/// The channels of the view.
struct Channels {
    state: Arc<RawChannel>,
    joints: Arc<RawChannel>,
    wrench: Arc<RawChannel>,
    scene: Channel<SceneUpdate>,
    frames: Channel<FrameTransforms>,
    events: Channel<Log>,
}

impl Channels {
    fn new(ctx: &Arc<Context>) -> Result<Self, LiveViewError> {
        let json_channel = |topic: &'static str, name: &str, schema: Value| {
            ChannelBuilder::new(topic)
                .context(ctx)
                .message_encoding("json")
                .schema(Schema::new(
                    name,
                    "jsonschema",
                    schema.to_string().into_bytes(),
                ))
                .build_raw()
                .map_err(|e| LiveViewError::Channel {
                    topic,
                    reason: e.to_string(),
                })
        };
        Ok(Self {
            state: json_channel(STATE_TOPIC, "antenna.AntennaState", state_schema())?,
            joints: json_channel(JOINTS_TOPIC, "antenna.JointStates", joints_schema())?,
            wrench: json_channel(WRENCH_TOPIC, "antenna.WrenchStamped", wrench_schema())?,
            scene: ChannelBuilder::new(SCENE_TOPIC).context(ctx).build(),
            frames: ChannelBuilder::new(FRAMES_TOPIC).context(ctx).build(),
            events: ChannelBuilder::new(EVENTS_TOPIC).context(ctx).build(),
        })
    }
}

/// The JSON schema of a number that may be null (NaN: "not available").
fn number() -> Value {
    json!({ "type": ["number", "null"] })
}

fn numbers(n: usize) -> Value {
    json!({ "type": "array", "items": number(), "minItems": n, "maxItems": n })
}

fn vector3_schema() -> Value {
    json!({
        "type": "object",
        "properties": { "x": number(), "y": number(), "z": number() },
        "required": ["x", "y", "z"],
    })
}

fn stamp_schema() -> Value {
    json!({
        "type": "object",
        "properties": { "sec": { "type": "integer" }, "nsec": { "type": "integer" } },
        "required": ["sec", "nsec"],
    })
}

/// The state's JSON schema, from its field table (the two cannot disagree).
fn state_schema() -> Value {
    let mut properties = Map::new();
    for f in STATE_FIELDS {
        let element = match f.ty {
            FieldType::F64 => number(),
            FieldType::U32 | FieldType::U64 => json!({ "type": "integer", "minimum": 0 }),
        };
        let schema = if f.count == 1 {
            element
        } else {
            json!({ "type": "array", "items": element, "minItems": f.count, "maxItems": f.count })
        };
        properties.insert(f.name.into(), schema);
    }
    let required: Vec<&str> = STATE_FIELDS.iter().map(|f| f.name).collect();
    json!({
        "title": "antenna.AntennaState",
        "description": "One tick of the engine (SI units; null: not available)",
        "type": "object",
        "properties": properties,
        "required": required,
    })
}

fn joints_schema() -> Value {
    json!({
        "title": "antenna.JointStates",
        "description": "The two motors (azimuth, attitude), as sensor_msgs/JointState names them, \
                        with the motor references and the command's voltages",
        "type": "object",
        "properties": {
            "timestamp": stamp_schema(),
            "tick": { "type": "integer" },
            "wake_ns": { "type": "integer" },
            "name": { "type": "array", "items": { "type": "string" } },
            "position": numbers(2),
            "velocity": numbers(2),
            "reference": numbers(2),
            "voltage": numbers(2),
        },
        "required": ["timestamp", "tick", "name", "position", "velocity", "reference", "voltage"],
    })
}

fn wrench_schema() -> Value {
    json!({
        "title": "antenna.WrenchStamped",
        "description": "The force/torque sensor's reading in the sensor frame (N, N m), \
                        as geometry_msgs/WrenchStamped lays it out",
        "type": "object",
        "properties": {
            "timestamp": stamp_schema(),
            "frame_id": { "type": "string" },
            "tick": { "type": "integer" },
            "wake_ns": { "type": "integer" },
            "force": vector3_schema(),
            "torque": vector3_schema(),
        },
        "required": ["timestamp", "frame_id", "tick", "force", "torque"],
    })
}

/// A JSON number, NaN and infinities as null (JSON has neither).
fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn nums(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|&x| num(x)).collect())
}

fn vec3_json(v: &[f64; 3]) -> Value {
    json!({ "x": num(v[0]), "y": num(v[1]), "z": num(v[2]) })
}

fn stamp_json(t: &Timestamp) -> Value {
    json!({ "sec": t.sec(), "nsec": t.nsec() })
}

/// The state as JSON, field by field from its table.
pub fn state_json(s: &AntennaState) -> Value {
    let bytes = s.as_bytes();
    let mut out = Map::new();
    for f in STATE_FIELDS {
        let element = |i: usize| -> Value {
            let at = f.offset + i * f.ty.size();
            let raw = &bytes[at..at + f.ty.size()];
            match f.ty {
                FieldType::F64 => num(f64::from_ne_bytes(raw.try_into().expect("8 bytes"))),
                FieldType::U64 => json!(u64::from_ne_bytes(raw.try_into().expect("8 bytes"))),
                FieldType::U32 => json!(u32::from_ne_bytes(raw.try_into().expect("4 bytes"))),
            }
        };
        let v = if f.count == 1 {
            element(0)
        } else {
            Value::Array((0..f.count).map(element).collect())
        };
        out.insert(f.name.into(), v);
    }
    Value::Object(out)
}

fn v3([x, y, z]: [f64; 3]) -> FgVector3 {
    FgVector3 { x, y, z }
}

fn pose(p: &scene::Pose) -> Pose {
    let [x, y, z, w] = p.orientation;
    Pose {
        position: Some(v3(p.position)),
        orientation: Some(Quaternion { x, y, z, w }),
    }
}

fn color([r, g, b, a]: scene::Rgba) -> Color {
    Color { r, g, b, a }
}

fn solid(p: &Primitive) -> (Option<Pose>, Option<FgVector3>, Option<Color>) {
    (Some(pose(&p.pose)), Some(v3(p.size)), Some(color(p.color)))
}

fn sphere(p: &Primitive) -> SpherePrimitive {
    let (pose, size, color) = solid(p);
    SpherePrimitive { pose, size, color }
}

/// The scene's primitives into `entity`, each by its kind.
fn add_primitives(entity: &mut SceneEntity, primitives: &[Primitive]) {
    for p in primitives {
        let (pose, size, color) = solid(p);
        match p.solid {
            Solid::Cube => entity.cubes.push(CubePrimitive { pose, size, color }),
            Solid::Sphere => entity.spheres.push(SpherePrimitive { pose, size, color }),
            Solid::Cylinder => entity.cylinders.push(CylinderPrimitive {
                pose,
                size,
                bottom_scale: 1.0,
                top_scale: 1.0,
                color,
            }),
        }
    }
}

/// The configuration's objects as one entity, in the world frame.
fn objects_entity(objects: &[Primitive]) -> SceneEntity {
    let mut e = SceneEntity {
        frame_id: WORLD_FRAME.into(),
        id: "objects".into(),
        ..Default::default()
    };
    add_primitives(&mut e, objects);
    e
}

/// The view's thread: the queue's states to the channels.
struct View {
    ch: Channels,
    builder: SceneBuilder,
    scene: BeamScene,
    objects: SceneEntity,
    truth: Option<Arc<TruthTap>>,
    last: Option<AntennaState>,
    next_scene: Instant,
    counts: ViewCounts,
}

const NAMES: [&str; 2] = ["azimuth", "attitude"];
const DETECTORS: [&str; 4] = ["r", "dr", "s", "ds"];

impl View {
    fn new(
        ch: Channels,
        builder: SceneBuilder,
        objects: SceneEntity,
        truth: Option<Arc<TruthTap>>,
    ) -> Self {
        Self {
            ch,
            builder,
            scene: BeamScene::default(),
            objects,
            truth,
            last: None,
            next_scene: Instant::now(),
            counts: ViewCounts::default(),
        }
    }

    fn serve(&mut self, rx: &Receiver<AntennaState>) {
        let period = Duration::from_secs_f64(1.0 / SCENE_HZ);
        // Polled, not waited on: a receiver blocked in `recv` would make every tick's
        // `try_send` wake it, a system call on the tick. Until the feed is dropped (the run
        // ended) and the queue is empty.
        loop {
            let s = match rx.try_recv() {
                Ok(s) => s,
                Err(TryRecvError::Empty) => {
                    std::thread::sleep(POLL);
                    continue;
                }
                Err(TryRecvError::Disconnected) => break,
            };
            self.counts.states += 1;
            let now = Timestamp::now();
            self.signals(&s, &now);
            self.events(&s, &now);
            let wall = Instant::now();
            if wall >= self.next_scene {
                self.next_scene = wall + period;
                self.scene(&s, &now);
            }
            self.last = Some(s);
        }
        // The run's last state, so that a viewer sees where it ended.
        if let Some(s) = self.last {
            self.scene(&s, &Timestamp::now());
        }
    }

    fn signals(&mut self, s: &AntennaState, now: &Timestamp) {
        if self.ch.state.has_sinks() {
            let mut v = state_json(s);
            v["timestamp"] = stamp_json(now);
            self.ch.state.log(v.to_string().as_bytes());
            self.counts.signals += 1;
        }
        if self.ch.joints.has_sinks() {
            // The state carries no motor rates: the encoders' difference over the states
            // received (consecutive ticks unless the queue dropped some).
            let velocity = match &self.last {
                Some(p) if s.time_s[0] > p.time_s[0] => {
                    let dt = s.time_s[0] - p.time_s[0];
                    [0, 1].map(|i| (s.encoder_rad[i] - p.encoder_rad[i]) / dt)
                }
                _ => [f64::NAN; 2],
            };
            let v = json!({
                "timestamp": stamp_json(now),
                "tick": s.tick[0],
                "wake_ns": s.wake_ns[0],
                "name": NAMES,
                "position": nums(&s.encoder_rad),
                "velocity": nums(&velocity),
                "reference": nums(&s.motor_reference_rad),
                "voltage": nums(&s.voltage_v),
            });
            self.ch.joints.log(v.to_string().as_bytes());
            self.counts.signals += 1;
        }
        if self.ch.wrench.has_sinks() {
            let v = json!({
                "timestamp": stamp_json(now),
                "frame_id": SENSOR_FRAME,
                "tick": s.tick[0],
                "wake_ns": s.wake_ns[0],
                "force": vec3_json(&s.force_n),
                "torque": vec3_json(&s.torque_nm),
            });
            self.ch.wrench.log(v.to_string().as_bytes());
            self.counts.signals += 1;
        }
    }

    /// Events from the change between the last state received and this one: counters and
    /// latches, so that a dropped state loses no event (a one-tick flag could be lost).
    fn events(&mut self, s: &AntennaState, now: &Timestamp) {
        let Some(p) = self.last else { return };
        let mut say = |level: log::Level, message: String| {
            self.ch.events.log(&Log {
                timestamp: Some(*now),
                level: level as i32,
                message,
                name: "antenna".into(),
                file: String::new(),
                line: 0,
            });
            self.counts.events += 1;
        };
        let latched = s.detector_latched[0] & !p.detector_latched[0];
        for (i, d) in DETECTORS.iter().enumerate() {
            if latched & (1 << i) != 0 {
                say(
                    log::Level::Info,
                    format!("tick {}: detector {d} fired", s.detector_latched_tick[i]),
                );
            }
        }
        if s.taps[0] > p.taps[0] {
            let c = &s.contact_point_m;
            say(
                log::Level::Info,
                format!(
                    "tick {}: tap {} at x_c {:.3} m, point [{:.4}, {:.4}, {:.4}] m",
                    s.contact_tick[0], s.taps[0], s.contact_arc_length_m[0], c[0], c[1], c[2]
                ),
            );
        }
        if s.task_phase[0] != p.task_phase[0] {
            say(
                log::Level::Debug,
                format!("tick {}: task phase {}", s.tick[0], s.task_phase[0]),
            );
        }
        if s.task_stop_reason[0] != 0 && p.task_stop_reason[0] == 0 {
            say(
                log::Level::Info,
                format!(
                    "tick {}: task stopped (reason {})",
                    s.tick[0], s.task_stop_reason[0]
                ),
            );
        }
        if s.commands[0] > p.commands[0] {
            let refused = s.command_refusal[0];
            let (level, outcome) = if refused == 0 {
                (log::Level::Info, "accepted".to_string())
            } else {
                (log::Level::Warning, format!("refused ({refused})"))
            };
            say(
                level,
                format!(
                    "tick {}: command {} {outcome}",
                    s.tick[0], s.command_kind[0]
                ),
            );
        }
        if s.safety_fault[0] != 0 && p.safety_fault[0] == 0 {
            say(
                log::Level::Error,
                format!("tick {}: safety fault {}", s.tick[0], s.safety_fault[0]),
            );
        }
    }

    fn scene(&mut self, s: &AntennaState, now: &Timestamp) {
        self.builder.update(s, &mut self.scene);
        self.scene.take_truth(self.truth.as_deref(), s);
        let drawn = &self.scene;
        if self.ch.frames.has_sinks() {
            let tf = |parent: &str, child: &str, [x, y, z, w]: [f64; 4]| FrameTransform {
                timestamp: Some(*now),
                parent_frame_id: parent.into(),
                child_frame_id: child.into(),
                translation: Some(v3([0.0; 3])),
                rotation: Some(Quaternion { x, y, z, w }),
            };
            self.ch.frames.log(&FrameTransforms {
                transforms: vec![
                    // The base sits at the world's origin (frames.rs); the sensor frame turns
                    // with the motors about it.
                    tf(WORLD_FRAME, BASE_FRAME, [0.0, 0.0, 0.0, 1.0]),
                    tf(BASE_FRAME, SENSOR_FRAME, drawn.sensor_rotation),
                ],
            });
            self.counts.scenes += 1;
        }
        if !self.ch.scene.has_sinks() {
            return;
        }
        let meta = vec![
            KeyValuePair {
                key: "tick".into(),
                value: drawn.tick.to_string(),
            },
            KeyValuePair {
                key: "wake_ns".into(),
                value: drawn.wake_ns.to_string(),
            },
        ];
        // Every entity in every update, empty when there is nothing to draw: an entity left
        // out would stay drawn as it was (a contact that ended would keep its arrow).
        let entity = |id: &str| SceneEntity {
            timestamp: Some(*now),
            frame_id: WORLD_FRAME.into(),
            id: id.into(),
            metadata: meta.clone(),
            ..Default::default()
        };
        let strip = |points: &[[f64; 3]], thickness: f64, rgba: scene::Rgba| LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            pose: Some(pose(&scene::Pose::at([0.0; 3]))),
            thickness,
            scale_invariant: false,
            points: points
                .iter()
                .map(|&[x, y, z]| foxglove::schemas::Point3 { x, y, z })
                .collect(),
            color: Some(color(rgba)),
            ..Default::default()
        };
        let mut beam = entity("beam");
        if !drawn.beam.is_empty() {
            beam.lines.push(strip(
                &drawn.beam,
                scene::BEAM_THICKNESS_M,
                scene::BEAM_COLOR,
            ));
        }
        let mut tip = entity("observed_tip");
        tip.spheres.extend(drawn.observed_tip.as_ref().map(sphere));
        let mut contact = entity("contact");
        if let Some(c) = &drawn.contact {
            let a = &c.force;
            contact.arrows.push(ArrowPrimitive {
                pose: Some(pose(&a.pose)),
                shaft_length: a.shaft_length,
                shaft_diameter: a.shaft_diameter,
                head_length: a.head_length,
                head_diameter: a.head_diameter,
                color: Some(color(a.color)),
            });
            contact.spheres.push(sphere(&c.point));
        }
        let mut objects = self.objects.clone();
        objects.timestamp = Some(*now);
        objects.metadata = meta.clone();
        let mut entities = vec![beam, tip, contact, objects];
        // The true beam only where the run tells it (the twin's), as in the logs.
        if drawn.tells_truth {
            let mut truth = entity("true_beam");
            if !drawn.true_beam.is_empty() {
                truth.lines.push(strip(
                    &drawn.true_beam,
                    scene::TRUE_BEAM_THICKNESS_M,
                    scene::TRUE_BEAM_COLOR,
                ));
            }
            entities.push(truth);
        }
        self.ch.scene.log(&SceneUpdate {
            deletions: Vec::new(),
            entities,
        });
        self.counts.scenes += 1;
    }
}

/// The address of `--foxglove [ADDR:PORT]`: a socket address, or a port alone (on 127.0.0.1).
pub fn parse_addr(text: &str) -> Result<SocketAddr, String> {
    if let Ok(port) = text.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    text.parse::<SocketAddr>()
        .map_err(|_| format!("not an ADDR:PORT (such as {DEFAULT_ADDR}): {text}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_port_alone_is_served_on_the_loopback() {
        assert_eq!(
            parse_addr("9001").unwrap(),
            "127.0.0.1:9001".parse().unwrap()
        );
        assert_eq!(
            parse_addr("0.0.0.0:8765").unwrap(),
            "0.0.0.0:8765".parse().unwrap()
        );
        assert!(parse_addr("localhost:x").is_err());
    }

    #[test]
    fn the_state_schema_names_every_field_of_the_state() {
        let schema = state_schema();
        let json = state_json(&AntennaState::default());
        for f in STATE_FIELDS {
            assert!(schema["properties"].get(f.name).is_some(), "{}", f.name);
            assert!(json.get(f.name).is_some(), "{}", f.name);
        }
    }
}
