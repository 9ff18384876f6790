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
//! Each message is CDR with its `ros2msg` schema, dependencies concatenated after `=` lines
//! and `MSG:` names as rosbag2's MCAP storage writes them.

use antenna_core::frames;
use byteorder::LittleEndian;
use nalgebra::{Rotation3, UnitQuaternion};
use serde::Serialize;

use crate::protocol::state::{AntennaState, ros2_message_definition};

pub const PROFILE: &str = "ros2";
pub const WORLD_FRAME: &str = "world";
/// The frame of the state's positions: the engine's world frame, at the beam's base. Its
/// length matters: the header it is in then ends on an 8-byte boundary (see [`STATE_PREFIX`]).
pub const BASE_FRAME: &str = "base_link";
pub const SENSOR_FRAME: &str = "sensor_link";
pub const JOINT_NAMES: [&str; 2] = ["azimuth", "attitude"];

pub const JOINT_STATES_TOPIC: &str = "/joint_states";
pub const WRENCH_TOPIC: &str = "/antenna/wrench";
pub const TF_TOPIC: &str = "/tf";
pub const TF_STATIC_TOPIC: &str = "/tf_static";

pub const JOINT_STATE_TYPE: &str = "sensor_msgs/msg/JointState";
pub const WRENCH_TYPE: &str = "geometry_msgs/msg/WrenchStamped";
pub const TF_TYPE: &str = "tf2_msgs/msg/TFMessage";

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

/// The rotation of the sensor frame in the base frame, as a unit quaternion (x, y, z, w).
pub fn sensor_rotation(encoder_rad: [f64; 2]) -> [f64; 4] {
    let m = frames::rotated_to_world(encoder_rad[0], encoder_rad[1]);
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    [q.i, q.j, q.k, q.w]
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
