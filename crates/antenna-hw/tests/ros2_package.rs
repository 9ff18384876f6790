//! The ROS 2 interface package `ros2/antenna_msgs` shipped beside the crates: its message file
//! is the one the engine's state table generates, which the logs carry as their schema.
//! `ANTENNA_WRITE_MSG=1 cargo test -p antenna-hw --test ros2_package` rewrites it after a
//! change of the state.

use std::path::PathBuf;

use antenna_hw::logging::ros2;
use antenna_hw::protocol::state::{STATE_FIELDS, ros2_message_definition};

fn shipped() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../ros2/antenna_msgs/msg/AntennaState.msg")
}

#[test]
fn the_shipped_message_file_is_the_one_the_state_table_generates() {
    let generated = ros2_message_definition();
    if std::env::var_os("ANTENNA_WRITE_MSG").is_some() {
        std::fs::write(shipped(), &generated).unwrap();
    }
    let file = std::fs::read_to_string(shipped()).unwrap();
    assert!(
        file == generated,
        "ros2/antenna_msgs/msg/AntennaState.msg differs from the state's table: rewrite it with \
         ANTENNA_WRITE_MSG=1 cargo test -p antenna-hw --test ros2_package"
    );
}

#[test]
fn the_logged_schema_is_the_message_file_followed_by_its_dependencies() {
    let schema = ros2::state_schema();
    let (main, deps) = schema
        .split_once(&format!("\n{}\n", "=".repeat(80)))
        .unwrap();
    assert_eq!(main, ros2_message_definition());
    assert!(deps.starts_with("MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\n"));
    // Every field after the header, in the table's order, and a constant for every code.
    let fields: Vec<&str> = main
        .lines()
        .skip_while(|l| *l != "std_msgs/Header header")
        .skip(1)
        .collect();
    assert_eq!(fields.len(), STATE_FIELDS.len());
    for (line, field) in fields.iter().zip(STATE_FIELDS) {
        assert!(line.ends_with(&format!(" {}", field.name)), "{line}");
    }
    for constant in [
        "CONTROL_MODE_INTEGER=2",
        "PHASE_STOPPED=12",
        "SAFETY_PANIC=8",
    ] {
        assert!(main.contains(&format!("uint32 {constant}\n")), "{constant}");
    }
}
