//! A log as a rosbag2 directory: the MCAP file and the `metadata.yaml` that `ros2 bag info` and
//! `ros2 bag play` read first (the format rosbag2 writes, version 5: Humble's, which every
//! later rosbag2 reads).
//!
//! The YAML is written here rather than by a YAML crate: it is one fixed document, and every
//! string in it is quoted as JSON, which YAML reads as the same string (`serde_json` escapes
//! it), so no value can break its structure. `rosbags` parses it in the tests.

use std::path::Path;

use super::ros2;
use super::{STATE_SCHEMA_NAME, STATE_TOPIC};

/// The QoS a publisher of the state, the joints, the wrench and `/tf` offers (reliable,
/// volatile), in rosbag2's words: a YAML list as a string.
pub const QOS_VOLATILE: &str = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  \
    deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    \
    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n    \
    nsec: 854775807\n  avoid_ros_namespace_conventions: false";
/// `/tf_static`'s: transient local, so that a late subscriber still gets the static frames.
pub const QOS_LATCHED: &str = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n  \
    deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    \
    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n    \
    nsec: 854775807\n  avoid_ros_namespace_conventions: false";

/// The MCAP file of the bag `dir`: `NAME_0.mcap`, as rosbag2 names its first file.
pub fn file_name(dir: &Path) -> String {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .filter(|n| !n.is_empty() && n != "." && n != "..")
        .unwrap_or_else(|| "antenna".into());
    format!("{name}_0.mcap")
}

/// What `metadata.yaml` says of a finished log.
#[derive(Debug, Clone, PartialEq)]
pub struct BagInfo {
    pub file: String,
    /// The first message's log time (ns since the Unix epoch).
    pub start_ns: u64,
    pub duration_ns: u64,
    /// States written: one message a state on each channel but `/tf_static` (one in all) and
    /// the scene's.
    pub states: u64,
    /// Scenes written, None when the log has no scene channel.
    pub scenes: Option<u64>,
    /// Events written (on `/rosout`).
    pub events: u64,
}

/// The topics of a bag, with their types and QoS; the scene's when `scene`.
pub fn topics(scene: bool) -> Vec<(&'static str, &'static str, &'static str)> {
    let mut topics = vec![
        (STATE_TOPIC, STATE_SCHEMA_NAME, QOS_VOLATILE),
        (
            ros2::JOINT_STATES_TOPIC,
            ros2::JOINT_STATE_TYPE,
            QOS_VOLATILE,
        ),
        (ros2::WRENCH_TOPIC, ros2::WRENCH_TYPE, QOS_VOLATILE),
        (ros2::TF_TOPIC, ros2::TF_TYPE, QOS_VOLATILE),
        (ros2::TF_STATIC_TOPIC, ros2::TF_TYPE, QOS_LATCHED),
        (ros2::ROSOUT_TOPIC, ros2::LOG_TYPE, QOS_VOLATILE),
    ];
    if scene {
        topics.push((ros2::SCENE_TOPIC, ros2::SCENE_TYPE, QOS_VOLATILE));
    }
    topics
}

fn quoted(s: &str) -> String {
    serde_json::to_string(s).expect("a string serialises")
}

/// `metadata.yaml` of a bag.
pub fn metadata_yaml(info: &BagInfo) -> String {
    let count = |topic: &str| match (topic, info.states) {
        (ros2::ROSOUT_TOPIC, _) => info.events,
        (_, 0) => 0,
        (ros2::TF_STATIC_TOPIC, _) => 1,
        (ros2::SCENE_TOPIC, _) => info.scenes.unwrap_or(0),
        _ => info.states,
    };
    let topics = topics(info.scenes.is_some());
    let total: u64 = topics.iter().map(|t| count(t.0)).sum();
    let mut y = String::from("rosbag2_bagfile_information:\n");
    y += "  version: 5\n  storage_identifier: mcap\n";
    y += &format!("  duration:\n    nanoseconds: {}\n", info.duration_ns);
    y += &format!(
        "  starting_time:\n    nanoseconds_since_epoch: {}\n",
        info.start_ns
    );
    y += &format!("  message_count: {total}\n  topics_with_message_count:\n");
    for (topic, ty, qos) in topics {
        y += &format!(
            "    - topic_metadata:\n        name: {}\n        type: {}\n        \
             serialization_format: cdr\n        offered_qos_profiles: {}\n      \
             message_count: {}\n",
            quoted(topic),
            quoted(ty),
            quoted(qos),
            count(topic)
        );
    }
    y += "  compression_format: \"\"\n  compression_mode: \"\"\n";
    y += &format!("  relative_file_paths:\n    - {}\n", quoted(&info.file));
    y += &format!(
        "  files:\n    - path: {}\n      starting_time:\n        \
         nanoseconds_since_epoch: {}\n      \
         duration:\n        nanoseconds: {}\n      message_count: {total}\n",
        quoted(&info.file),
        info.start_ns,
        info.duration_ns
    );
    y
}
