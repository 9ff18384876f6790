//! The logs' ROS 2 conventions: the `ros2` profile, a `std_msgs/Header` before each state,
//! and beside the state the standard messages every ROS 2 and Foxglove tool understands:
//!
//! - `/joint_states` (`sensor_msgs/msg/JointState`, every tick): the joints `azimuth` and
//!   `attitude` (motors 1 and 2), position = the encoder angles (rad), velocity = their backward
//!   difference over the sensors' time (rad/s; NaN on the first tick, which has no previous
//!   one), effort = the motor voltages the tick commanded (V: the motors are voltage-driven,
//!   and the torque they apply is not measured; the coupling torques are in the wrench).
//! - `/antenna/wrench` (`geometry_msgs/msg/WrenchStamped`, every tick): the force/torque
//!   sensor's reading, in [`SENSOR_FRAME`] (X', Y', Z').
//! - `/tf` (`tf2_msgs/msg/TFMessage`, every tick): [`BASE_FRAME`] -> [`SENSOR_FRAME`], the
//!   motors' rotation (`frames::rotated_to_world`). At the full rate, because the wrench of a
//!   tick is in that tick's sensor frame: a tool that places it looks the transform up at its
//!   stamp, and an interpolated one would be off by up to a tick's motion.
//! - `/tf_static` (once, transient local): [`WORLD_FRAME`] -> [`BASE_FRAME`], the identity
//!   (the engine's world frame has its origin at the beam's base; a robot mounted elsewhere
//!   republishes this one).
//!
//! - `/antenna/scene` (`foxglove_msgs/msg/SceneUpdate`, [`scene::SCENE_HZ`] of the run's
//!   time, and the last tick): the beam of eq. (19) as a line strip, the observer's tip, the
//!   contact point with the sensor's force as an arrow, and the configuration's objects, all in
//!   [`WORLD_FRAME`] (the [`scene`] module draws them). Every update carries the objects, so a
//!   player that seeks shows them from the last update before the seek. Foxglove draws it; a
//!   ROS 2 system types it with the `foxglove_msgs` package.
//!
//! - `/rosout` (`rcl_interfaces/msg/Log`, at each event): the log's events (see `events`) as
//!   ROS 2 log lines, `KIND: DETAIL`, from node [`NODE_NAME`], so that a bag, which has no JSON
//!   channel, carries them too and `ros2 bag play` republishes them where every console shows
//!   them.
//!
//! Each message is CDR with its `ros2msg` schema, dependencies concatenated after `=` lines
//! and `MSG:` names as rosbag2's MCAP storage writes them.

use byteorder::LittleEndian;
use serde::Serialize;

use crate::protocol::state::{AntennaState, ros2_message_definition};
use crate::scene::{self, BeamScene, Primitive, Rgba, Solid};
pub use crate::scene::{BASE_FRAME, SENSOR_FRAME, WORLD_FRAME, sensor_rotation};

pub const PROFILE: &str = "ros2";
pub const JOINT_NAMES: [&str; 2] = ["azimuth", "attitude"];

pub const JOINT_STATES_TOPIC: &str = "/joint_states";
pub const WRENCH_TOPIC: &str = "/antenna/wrench";
pub const TF_TOPIC: &str = "/tf";
pub const TF_STATIC_TOPIC: &str = "/tf_static";
pub const SCENE_TOPIC: &str = "/antenna/scene";
pub const ROSOUT_TOPIC: &str = "/rosout";

pub const JOINT_STATE_TYPE: &str = "sensor_msgs/msg/JointState";
pub const WRENCH_TYPE: &str = "geometry_msgs/msg/WrenchStamped";
pub const TF_TYPE: &str = "tf2_msgs/msg/TFMessage";
pub const SCENE_TYPE: &str = "foxglove_msgs/msg/SceneUpdate";
pub const LOG_TYPE: &str = "rcl_interfaces/msg/Log";
/// The node name of the engine's `/rosout` messages.
pub const NODE_NAME: &str = "antenna";

/// The severity levels of `rcl_interfaces/msg/Log`.
pub mod level {
    pub const DEBUG: u8 = 10;
    pub const INFO: u8 = 20;
    pub const WARN: u8 = 30;
    pub const ERROR: u8 = 40;
}

/// The CDR body of a state message before the state's bytes: its header (stamp 8 bytes, the
/// frame id's length 4, [`BASE_FRAME`] and its NUL) padded to the first field's alignment.
pub const STATE_PREFIX: usize = (12 + BASE_FRAME.len() + 1).div_ceil(4) * 4;
// The state's fields are naturally aligned from an 8-byte boundary: they stay so after the
// header only if it ends on one, and then the state's bytes are its CDR as they are.
const _: () = assert!(STATE_PREFIX.is_multiple_of(8));

const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";

/// A message definition with its dependencies, as rosbag2 writes them in MCAP.
fn with_dependencies(main: &str, dependencies: &[(&str, &str)]) -> String {
    let mut text = main.to_string();
    for (name, definition) in dependencies {
        text += &format!("\n{}\nMSG: {name}\n{definition}", "=".repeat(80));
    }
    text
}

/// The schema of `/antenna/state`: `antenna_msgs/msg/AntennaState` and its header.
pub fn state_schema() -> String {
    with_dependencies(
        &ros2_message_definition(),
        &[
            ("std_msgs/Header", HEADER),
            ("builtin_interfaces/Time", TIME),
        ],
    )
}

pub fn joint_state_schema() -> String {
    with_dependencies(
        "std_msgs/Header header\n\nstring[] name\nfloat64[] position\nfloat64[] velocity\n\
         float64[] effort\n",
        &[
            ("std_msgs/Header", HEADER),
            ("builtin_interfaces/Time", TIME),
        ],
    )
}

pub fn wrench_schema() -> String {
    with_dependencies(
        "std_msgs/Header header\nWrench wrench\n",
        &[
            ("std_msgs/Header", HEADER),
            ("builtin_interfaces/Time", TIME),
            ("geometry_msgs/Wrench", "Vector3 force\nVector3 torque\n"),
            ("geometry_msgs/Vector3", VECTOR3),
        ],
    )
}

pub fn tf_schema() -> String {
    with_dependencies(
        "geometry_msgs/TransformStamped[] transforms\n",
        &[
            (
                "geometry_msgs/TransformStamped",
                "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
            ),
            ("std_msgs/Header", HEADER),
            ("builtin_interfaces/Time", TIME),
            (
                "geometry_msgs/Transform",
                "Vector3 translation\nQuaternion rotation\n",
            ),
            ("geometry_msgs/Vector3", VECTOR3),
            (
                "geometry_msgs/Quaternion",
                "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
            ),
        ],
    )
}

/// The schema of `/rosout`, as `rcl_interfaces/msg/Log` defines it.
pub fn log_schema() -> String {
    with_dependencies(
        "byte DEBUG=10\nbyte INFO=20\nbyte WARN=30\nbyte ERROR=40\nbyte FATAL=50\n\n\
         builtin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\n\
         string function\nuint32 line\n",
        &[("builtin_interfaces/Time", TIME)],
    )
}

#[derive(Serialize)]
struct LogMsg<'a> {
    stamp: Time,
    level: u8,
    name: &'a str,
    msg: &'a str,
    file: &'a str,
    function: &'a str,
    line: u32,
}

/// A `/rosout` line of [`NODE_NAME`] at `level`, stamped `stamp_ns`.
pub fn encode_log(message: &mut Vec<u8>, stamp_ns: u64, level: u8, text: &str) {
    let value = LogMsg {
        stamp: Time::of(stamp_ns),
        level,
        name: NODE_NAME,
        msg: text,
        file: "",
        function: "",
        line: 0,
    };
    encode(message, &value);
}

#[derive(Serialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

impl Time {
    fn of(ns: u64) -> Self {
        // Unix seconds fit an int32 until 2038, as in ROS 2 itself.
        Self {
            sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Serialize)]
struct Header<'a> {
    stamp: Time,
    frame_id: &'a str,
}

#[derive(Serialize)]
struct JointState<'a> {
    header: Header<'a>,
    name: &'a [&'a str],
    position: &'a [f64],
    velocity: &'a [f64],
    effort: &'a [f64],
}

#[derive(Serialize)]
struct Vector3 {
    x: f64,
    y: f64,
    z: f64,
}

impl From<[f64; 3]> for Vector3 {
    fn from([x, y, z]: [f64; 3]) -> Self {
        Self { x, y, z }
    }
}

#[derive(Serialize)]
struct Wrench {
    force: Vector3,
    torque: Vector3,
}

#[derive(Serialize)]
struct WrenchStamped<'a> {
    header: Header<'a>,
    wrench: Wrench,
}

#[derive(Serialize)]
struct Quaternion {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Serialize)]
struct Transform {
    translation: Vector3,
    rotation: Quaternion,
}

#[derive(Serialize)]
struct TransformStamped<'a> {
    header: Header<'a>,
    child_frame_id: &'a str,
    transform: Transform,
}

#[derive(Serialize)]
struct TfMessage<'a> {
    transforms: &'a [TransformStamped<'a>],
}

/// `message` cleared, then the CDR of `value` behind the encapsulation header. The buffer is
/// reused message after message, so this allocates nothing once it has grown.
fn encode<T: Serialize>(message: &mut Vec<u8>, value: &T) {
    message.clear();
    message.extend_from_slice(&super::CDR_HEADER);
    // Writing to a Vec cannot fail, and these types are all CDR can encode.
    cdr_encoding::to_writer::<_, LittleEndian, _>(&mut *message, value)
        .expect("a ROS 2 message encodes");
}

/// A state message: the header, stamped `stamp_ns` in [`BASE_FRAME`], then the state's bytes.
pub fn encode_state(message: &mut Vec<u8>, state: &AntennaState, stamp_ns: u64) {
    let header = Header {
        stamp: Time::of(stamp_ns),
        frame_id: BASE_FRAME,
    };
    encode(message, &header);
    message.resize(super::CDR_HEADER.len() + STATE_PREFIX, 0);
    message.extend_from_slice(state.as_bytes());
}

/// The joint state of `state`; `previous` gives the velocity.
pub fn encode_joint_state(
    message: &mut Vec<u8>,
    state: &AntennaState,
    previous: Option<&AntennaState>,
    stamp_ns: u64,
) {
    let velocity = match previous {
        Some(p) if state.time_s[0] > p.time_s[0] => {
            let dt = state.time_s[0] - p.time_s[0];
            [0, 1].map(|i| (state.encoder_rad[i] - p.encoder_rad[i]) / dt)
        }
        _ => [f64::NAN; 2],
    };
    let value = JointState {
        header: Header {
            stamp: Time::of(stamp_ns),
            frame_id: BASE_FRAME,
        },
        name: &JOINT_NAMES,
        position: &state.encoder_rad,
        velocity: &velocity,
        effort: &state.voltage_v,
    };
    encode(message, &value);
}

pub fn encode_wrench(message: &mut Vec<u8>, state: &AntennaState, stamp_ns: u64) {
    let value = WrenchStamped {
        header: Header {
            stamp: Time::of(stamp_ns),
            frame_id: SENSOR_FRAME,
        },
        wrench: Wrench {
            force: state.force_n.into(),
            torque: state.torque_nm.into(),
        },
    };
    encode(message, &value);
}

fn transform(
    stamp_ns: u64,
    parent: &'static str,
    child: &'static str,
    q: [f64; 4],
) -> TransformStamped<'static> {
    TransformStamped {
        header: Header {
            stamp: Time::of(stamp_ns),
            frame_id: parent,
        },
        child_frame_id: child,
        transform: Transform {
            translation: [0.0; 3].into(),
            rotation: Quaternion {
                x: q[0],
                y: q[1],
                z: q[2],
                w: q[3],
            },
        },
    }
}

/// `/tf` of a tick: base -> sensor.
pub fn encode_tf(message: &mut Vec<u8>, state: &AntennaState, stamp_ns: u64) {
    let q = sensor_rotation(state.encoder_rad);
    let transforms = [transform(stamp_ns, BASE_FRAME, SENSOR_FRAME, q)];
    encode(
        message,
        &TfMessage {
            transforms: &transforms,
        },
    );
}

/// `/tf_static`: world -> base, the identity.
pub fn encode_tf_static(message: &mut Vec<u8>, stamp_ns: u64) {
    let transforms = [transform(
        stamp_ns,
        WORLD_FRAME,
        BASE_FRAME,
        [0.0, 0.0, 0.0, 1.0],
    )];
    encode(
        message,
        &TfMessage {
            transforms: &transforms,
        },
    );
}

const DURATION: &str = "int32 sec\nuint32 nanosec\n";
const POSE: &str = "Point position\nQuaternion orientation\n";
const QUATERNION: &str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
const COLOR: &str = "float64 r\nfloat64 g\nfloat64 b\nfloat64 a\n";

/// The schema of `/antenna/scene`: `foxglove_msgs/msg/SceneUpdate` with its dependencies, the
/// fields of the `foxglove_msgs` package's definitions (its comments left out).
pub fn scene_schema() -> String {
    with_dependencies(
        "foxglove_msgs/SceneEntityDeletion[] deletions\nfoxglove_msgs/SceneEntity[] entities\n",
        &[
            (
                "foxglove_msgs/SceneEntityDeletion",
                "builtin_interfaces/Time timestamp\nuint8 MATCHING_ID=0\nuint8 ALL=1\nuint8 type\n\
                 string id\n",
            ),
            ("builtin_interfaces/Time", TIME),
            (
                "foxglove_msgs/SceneEntity",
                "builtin_interfaces/Time timestamp\nstring frame_id\nstring id\n\
                 builtin_interfaces/Duration lifetime\nbool frame_locked\n\
                 foxglove_msgs/KeyValuePair[] metadata\nfoxglove_msgs/ArrowPrimitive[] arrows\n\
                 foxglove_msgs/CubePrimitive[] cubes\nfoxglove_msgs/SpherePrimitive[] spheres\n\
                 foxglove_msgs/CylinderPrimitive[] cylinders\n\
                 foxglove_msgs/LinePrimitive[] lines\n\
                 foxglove_msgs/TriangleListPrimitive[] triangles\n\
                 foxglove_msgs/TextPrimitive[] texts\nfoxglove_msgs/ModelPrimitive[] models\n",
            ),
            ("builtin_interfaces/Duration", DURATION),
            ("foxglove_msgs/KeyValuePair", "string key\nstring value\n"),
            (
                "foxglove_msgs/ArrowPrimitive",
                "geometry_msgs/Pose pose\nfloat64 shaft_length\nfloat64 shaft_diameter\n\
                 float64 head_length\nfloat64 head_diameter\nfoxglove_msgs/Color color\n",
            ),
            ("geometry_msgs/Pose", POSE),
            ("geometry_msgs/Point", VECTOR3),
            ("geometry_msgs/Quaternion", QUATERNION),
            ("foxglove_msgs/Color", COLOR),
            (
                "foxglove_msgs/CubePrimitive",
                "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\nfoxglove_msgs/Color color\n",
            ),
            ("geometry_msgs/Vector3", VECTOR3),
            (
                "foxglove_msgs/SpherePrimitive",
                "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\nfoxglove_msgs/Color color\n",
            ),
            (
                "foxglove_msgs/CylinderPrimitive",
                "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\nfloat64 bottom_scale\n\
                 float64 top_scale\nfoxglove_msgs/Color color\n",
            ),
            (
                "foxglove_msgs/LinePrimitive",
                "uint8 LINE_STRIP=0\nuint8 LINE_LOOP=1\nuint8 LINE_LIST=2\nuint8 type\n\
                 geometry_msgs/Pose pose\nfloat64 thickness\nbool scale_invariant\n\
                 geometry_msgs/Point[] points\nfoxglove_msgs/Color color\n\
                 foxglove_msgs/Color[] colors\nuint32[] indices\n",
            ),
            (
                "foxglove_msgs/TriangleListPrimitive",
                "geometry_msgs/Pose pose\ngeometry_msgs/Point[] points\nfoxglove_msgs/Color color\n\
                 foxglove_msgs/Color[] colors\nuint32[] indices\n",
            ),
            (
                "foxglove_msgs/TextPrimitive",
                "geometry_msgs/Pose pose\nbool billboard\nfloat64 font_size\nbool scale_invariant\n\
                 foxglove_msgs/Color color\nstring text\n",
            ),
            (
                "foxglove_msgs/ModelPrimitive",
                "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nfoxglove_msgs/Color color\n\
                 bool override_color\nstring url\nstring media_type\nuint8[] data\n",
            ),
        ],
    )
}

/// The primitives the scene never draws (triangles, texts, models): always empty, and so of a
/// type with no values.
#[derive(Serialize)]
enum Unused {}

#[derive(Serialize)]
struct Duration {
    sec: i32,
    nanosec: u32,
}

#[derive(Serialize)]
struct PoseMsg {
    position: [f64; 3],
    orientation: [f64; 4],
}

impl From<scene::Pose> for PoseMsg {
    fn from(p: scene::Pose) -> Self {
        Self {
            position: p.position,
            orientation: p.orientation,
        }
    }
}

/// A cube or a sphere.
#[derive(Serialize)]
struct SolidMsg {
    pose: PoseMsg,
    size: [f64; 3],
    color: Rgba,
}

#[derive(Serialize)]
struct CylinderMsg {
    pose: PoseMsg,
    size: [f64; 3],
    bottom_scale: f64,
    top_scale: f64,
    color: Rgba,
}

#[derive(Serialize)]
struct ArrowMsg {
    pose: PoseMsg,
    shaft_length: f64,
    shaft_diameter: f64,
    head_length: f64,
    head_diameter: f64,
    color: Rgba,
}

#[derive(Serialize)]
struct LineMsg<'a> {
    #[serde(rename = "type")]
    kind: u8,
    pose: PoseMsg,
    thickness: f64,
    scale_invariant: bool,
    /// geometry_msgs/Point[]: three float64 each, as an array of three encodes in CDR.
    points: &'a [[f64; 3]],
    color: Rgba,
    colors: &'a [Rgba],
    indices: &'a [u32],
}

#[derive(Serialize)]
struct KeyValue<'a> {
    key: &'a str,
    value: &'a str,
}

#[derive(Serialize)]
struct Entity<'a> {
    timestamp: Time,
    frame_id: &'a str,
    id: &'a str,
    lifetime: Duration,
    frame_locked: bool,
    metadata: &'a [KeyValue<'a>],
    arrows: &'a [ArrowMsg],
    cubes: &'a [SolidMsg],
    spheres: &'a [SolidMsg],
    cylinders: &'a [CylinderMsg],
    lines: &'a [LineMsg<'a>],
    triangles: &'a [Unused],
    texts: &'a [Unused],
    models: &'a [Unused],
}

#[derive(Serialize)]
struct SceneUpdateMsg<'a> {
    deletions: &'a [Unused],
    entities: &'a [Entity<'a>],
}

/// The configuration's objects, encoded once for every scene of a log.
pub struct SceneObjects {
    cubes: Vec<SolidMsg>,
    spheres: Vec<SolidMsg>,
    cylinders: Vec<CylinderMsg>,
}

impl SceneObjects {
    pub fn new(objects: &[Primitive]) -> Self {
        let mut out = Self {
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
        };
        for p in objects {
            let solid = || SolidMsg {
                pose: p.pose.into(),
                size: p.size,
                color: p.color,
            };
            match p.solid {
                Solid::Cube => out.cubes.push(solid()),
                Solid::Sphere => out.spheres.push(solid()),
                Solid::Cylinder => out.cylinders.push(CylinderMsg {
                    pose: p.pose.into(),
                    size: p.size,
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: p.color,
                }),
            }
        }
        out
    }
}

/// A scene update of `scene` and `objects`, stamped `stamp_ns`: the entities `beam`,
/// `observed_tip`, `contact`, `objects` and, on a run that tells its truth, `true_beam`, each
/// always sent (empty when there is nothing to draw), so that a contact that ended leaves no
/// arrow behind. `tick` and `wake_ns` are the texts of the entities' metadata, buffers the
/// caller reuses.
pub fn encode_scene(
    message: &mut Vec<u8>,
    scene: &BeamScene,
    objects: &SceneObjects,
    stamp_ns: u64,
    tick: &str,
    wake_ns: &str,
) {
    let metadata = [
        KeyValue {
            key: "tick",
            value: tick,
        },
        KeyValue {
            key: "wake_ns",
            value: wake_ns,
        },
    ];
    let entity = |id: &'static str| Entity {
        timestamp: Time::of(stamp_ns),
        frame_id: WORLD_FRAME,
        id,
        lifetime: Duration { sec: 0, nanosec: 0 },
        frame_locked: false,
        metadata: &metadata,
        arrows: &[],
        cubes: &[],
        spheres: &[],
        cylinders: &[],
        lines: &[],
        triangles: &[],
        texts: &[],
        models: &[],
    };
    let strip = [LineMsg {
        kind: 0, // LINE_STRIP
        pose: scene::Pose::at([0.0; 3]).into(),
        thickness: scene::BEAM_THICKNESS_M,
        scale_invariant: false,
        points: &scene.beam,
        color: scene::BEAM_COLOR,
        colors: &[],
        indices: &[],
    }];
    let true_strip = [LineMsg {
        kind: 0, // LINE_STRIP
        pose: scene::Pose::at([0.0; 3]).into(),
        thickness: scene::TRUE_BEAM_THICKNESS_M,
        scale_invariant: false,
        points: &scene.true_beam,
        color: scene::TRUE_BEAM_COLOR,
        colors: &[],
        indices: &[],
    }];
    let sphere = |p: &Primitive| SolidMsg {
        pose: p.pose.into(),
        size: p.size,
        color: p.color,
    };
    let tip = scene.observed_tip.as_ref().map(sphere);
    let (mark, arrow) = match &scene.contact {
        Some(c) => (
            Some(sphere(&c.point)),
            Some(ArrowMsg {
                pose: c.force.pose.into(),
                shaft_length: c.force.shaft_length,
                shaft_diameter: c.force.shaft_diameter,
                head_length: c.force.head_length,
                head_diameter: c.force.head_diameter,
                color: c.force.color,
            }),
        ),
        None => (None, None),
    };
    let entities = [
        Entity {
            lines: if scene.beam.is_empty() { &[] } else { &strip },
            ..entity("beam")
        },
        Entity {
            spheres: tip.as_slice(),
            ..entity("observed_tip")
        },
        Entity {
            arrows: arrow.as_slice(),
            spheres: mark.as_slice(),
            ..entity("contact")
        },
        Entity {
            cubes: &objects.cubes,
            spheres: &objects.spheres,
            cylinders: &objects.cylinders,
            ..entity("objects")
        },
        Entity {
            lines: if scene.true_beam.is_empty() {
                &[]
            } else {
                &true_strip
            },
            ..entity("true_beam")
        },
    ];
    // The true beam only where the run tells it (the twin's): the robot's scenes have none.
    let drawn = if scene.tells_truth {
        &entities[..]
    } else {
        &entities[..entities.len() - 1]
    };
    encode(
        message,
        &SceneUpdateMsg {
            deletions: &[],
            entities: drawn,
        },
    );
}
