//! One loop for the robot and the twin: the same configuration and seed give the same
//! `AntennaState` sequence, bit for bit, whether the run is started by `antenna explore`, by the
//! session in process (as the Python bindings start it), or replayed from its own log; and a
//! ten-minute run of the binary logs every tick.

use std::sync::atomic::AtomicBool;

use antenna_core::config::{Config, ObjectConfig};
use antenna_core::engine::Engine;
use antenna_core::trajectory::JointMove;
use antenna_hw::logging::{self, STATE_TOPIC};
use antenna_hw::protocol::state::AntennaState;
use antenna_hw::replay::replay;
use antenna_hw::session::{self, Drive, Settings};
use antenna_twin::{Plant, Signals, TruthRecorder};

mod common;
use common::{antenna, succeeds};

fn temp(name: &str) -> std::path::PathBuf {
    common::temp("logs", name)
}

/// The twin on the simulated clock, two taps on a cylinder, the sensor's noise on and seeded.
fn exploration_config() -> Config {
    let mut c = Config::default();
    c.runtime.paced = false;
    c.exploration.points = 2;
    c.sensors.force_torque.seed = 11;
    let (r, arc, azimuth) = (0.03, 0.74_f64, 0.4_f64);
    let (s, co) = azimuth.sin_cos();
    c.objects.push(ObjectConfig::Cylinder {
        base_m: [arc * co - r * s, arc * s + r * co, -0.2],
        axis: [0.0, 0.0, 1.0],
        radius_m: r,
        length_m: 0.4,
    });
    c
}

/// The run as the bindings make it: the session on the twin behind its truth recorder.
fn in_process(
    config: &Config,
    drive: Drive<'_>,
    log: Option<std::path::PathBuf>,
) -> Vec<AntennaState> {
    let mut plant = Plant::new(config.clone()).unwrap();
    let mut twin = TruthRecorder::new(&mut plant, &[], Signals::truth(), 0).unwrap();
    let mut engine = Engine::holding(config).unwrap();
    let settings = Settings {
        log,
        ..Settings::simulated(config)
    };
    let outcome = session::run(
        &mut twin,
        &mut engine,
        drive,
        &settings,
        &AtomicBool::new(false),
        (),
    )
    .unwrap();
    assert!(outcome.report.fault.is_none(), "{:?}", outcome.report);
    outcome.states
}

fn bytes(states: &[AntennaState]) -> Vec<u8> {
    states.iter().flat_map(|s| s.as_bytes().to_vec()).collect()
}

#[test]
fn an_exploration_is_the_same_from_the_binary_in_process_and_replayed() {
    let config = exploration_config();
    let path = temp("explore.toml");
    std::fs::write(&path, config.to_toml_string()).unwrap();
    let log = temp("explore.mcap");
    let out = succeeds(
        antenna()
            .args(["explore", "--no-publish", "--config"])
            .arg(&path)
            .arg("--record")
            .arg(&log),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.matches("tap ").count(), 2, "{stdout}");
    let recorded = logging::read_log(&log).unwrap().states;
    let here = in_process(&config, Drive::Explore, None);
    assert!(recorded.len() > 10_000 && recorded.last().unwrap().taps[0] == 2);
    // Every field of every tick, the timing ones included (both on the simulated clock).
    assert_eq!(recorded.len(), here.len());
    assert!(
        bytes(&recorded) == bytes(&here),
        "the binary and the session differ"
    );
    let contents = logging::read_log(&log).unwrap();
    let r = replay(&contents, None).unwrap();
    assert_eq!(r.mismatched_ticks, 0, "{:?}", r.first_mismatch);
    assert!(
        bytes(&r.states) == bytes(&recorded),
        "the replay differs from the recording"
    );
}

#[test]
fn a_closed_loop_move_with_mode_switches_replays_from_its_log_bit_for_bit() {
    use antenna_core::config::ControlMode;
    let mut config = Config::default();
    config.control.mode = ControlMode::MotorOnly;
    let mv = JointMove::new([0.0, 0.0], [0.6, 0.3], 1.2, 0.2).unwrap();
    let reference = mv.references(2_500, config.simulation.tick_s);
    let switches = [(800, ControlMode::Complete), (1_600, ControlMode::Integer)];
    let log = temp("move.mcap");
    let drive = Drive::Follow {
        reference: &reference,
        mode_switches: &switches,
    };
    let here = in_process(&config, drive, Some(log.clone()));
    assert_eq!(here.len(), 2_500);
    assert_eq!(here[1_000].control_mode[0], 1);
    assert_eq!(here[2_000].control_mode[0], 2);
    let contents = logging::read_log(&log).unwrap();
    assert!(
        bytes(&contents.states) == bytes(&here),
        "the log holds the run's states"
    );
    let r = replay(&contents, None).unwrap();
    assert_eq!(r.mismatched_ticks, 0, "{:?}", r.first_mismatch);
    assert!(bytes(&r.states) == bytes(&here));
    // And the replay sees a change: another outer-loop gain, once the outer loop drives.
    let mut changed = config.clone();
    changed.control.outer_gain_rad_per_nm *= 1.2;
    let r = replay(&contents, Some(&changed)).unwrap();
    assert!(r.mismatched_ticks > 0 && r.first_mismatch.is_some());
}

#[test]
fn a_ten_minute_run_at_1khz_records_every_tick() {
    let config = temp("sim.toml");
    std::fs::write(&config, "[runtime]\npaced = false\n").unwrap();
    let log = temp("ten-minutes.mcap");
    succeeds(
        antenna()
            .args(["run", "--duration", "600", "--no-publish", "--record"])
            .arg(&log)
            .arg("--config")
            .arg(&config),
    );
    let contents = logging::read_log(&log).unwrap();
    assert!(contents.truncated.is_none());
    assert_eq!(contents.states.len(), 600_000);
    assert!(contents.state_gaps().is_empty());
    for (k, s) in contents.states.iter().enumerate() {
        assert_eq!(s.tick[0], k as u64);
        assert_eq!(s.sequence[0], k as u64);
    }
    let state = contents
        .channels
        .iter()
        .find(|c| c.topic == STATE_TOPIC)
        .unwrap();
    assert_eq!(state.messages, 600_000);
    assert_eq!(state.schema_encoding, "ros2msg");
    // At least one chunk per second, so a crash would have lost at most one.
    assert!(contents.whole_chunks >= 599, "{}", contents.whole_chunks);
    let info = antenna().arg("info").arg(&log).output().unwrap();
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(
        text.contains("600000 messages") && text.contains("gaps: 0"),
        "{text}"
    );
}

#[test]
fn info_recover_and_replay_go_on_past_a_damaged_chunk() {
    let config = temp("sim-damaged.toml");
    std::fs::write(&config, "[runtime]\npaced = false\n").unwrap();
    let log = temp("to-damage.mcap");
    succeeds(
        antenna()
            .args(["run", "--duration", "4", "--no-publish", "--record"])
            .arg(&log)
            .arg("--config")
            .arg(&config),
    );
    let whole = logging::read_log(&log).unwrap();
    // A bit flipped in the second chunk's data (found by walking MCAP's opcode/length framing).
    let mut bytes = std::fs::read(&log).unwrap();
    let mut at = 8;
    let mut chunks = Vec::new();
    while chunks.len() < 2 {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        if bytes[at] == 0x06 {
            chunks.push(at);
        }
        at += 9 + len;
    }
    bytes[chunks[1] + 300] ^= 0x08;
    std::fs::write(&log, &bytes).unwrap();
    let text = String::from_utf8(succeeds(antenna().arg("info").arg(&log)).stdout).unwrap();
    assert!(text.contains("damaged: 1 records skipped"), "{text}");
    assert!(
        text.contains(&format!("a chunk at byte {}", chunks[1])),
        "{text}"
    );
    let out = temp("recovered-damaged.mcap");
    let text =
        String::from_utf8(succeeds(antenna().arg("recover").arg(&log).arg(&out)).stdout).unwrap();
    assert!(text.contains("skipped a chunk at byte"), "{text}");
    let back = logging::read_log(&out).unwrap();
    assert!(back.damaged.is_empty() && back.states.len() < whole.states.len());
    assert!(back.states.len() >= whole.states.len() - 1001);
    // The replay runs from the first tick to the gap, and says so.
    let text = String::from_utf8(succeeds(antenna().arg("replay").arg(&log)).stdout).unwrap();
    assert!(text.contains("0 differ"), "{text}");
    assert!(text.contains("the replay stopped after tick"), "{text}");
}

#[test]
fn run_records_a_rosbag2_directory_with_its_metadata_and_refuses_two_logs() {
    let config = temp("sim-bag.toml");
    std::fs::write(&config, "[runtime]\npaced = false\n").unwrap();
    let dir = temp("run_bag");
    let _ = std::fs::remove_dir_all(&dir);
    succeeds(
        antenna()
            .args(["run", "--duration", "0.5", "--no-publish", "--record-bag"])
            .arg(&dir)
            .arg("--config")
            .arg(&config),
    );
    let states = logging::read_log(dir.join("run_bag_0.mcap"))
        .unwrap()
        .states;
    assert_eq!(states.len(), 500);
    // rosbags reads the bag in the Python tests; here, the counts the metadata states.
    let yaml = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    assert!(
        yaml.starts_with("rosbag2_bagfile_information:\n  version: 5\n"),
        "{yaml}"
    );
    assert!(yaml.contains("storage_identifier: mcap\n"), "{yaml}");
    // Four topics a tick, /tf_static once, and the scene every 20 ticks and at the last one.
    let scenes = 500_usize.div_ceil(20) + usize::from(499 % 20 != 0);
    assert!(
        yaml.contains(&format!("  message_count: {}\n", 4 * 500 + 1 + scenes)),
        "{yaml}"
    );
    assert!(
        yaml.contains(
            "name: \"/antenna/scene\"\n        type: \"foxglove_msgs/msg/SceneUpdate\"\n"
        ),
        "{yaml}"
    );
    assert!(
        yaml.contains("  relative_file_paths:\n    - \"run_bag_0.mcap\"\n"),
        "{yaml}"
    );
    let both = antenna()
        .args([
            "run",
            "--duration",
            "0.1",
            "--no-publish",
            "--record",
            "x.mcap",
        ])
        .arg("--record-bag")
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(both.status.code(), Some(2));
}
