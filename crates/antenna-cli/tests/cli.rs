//! The `antenna` binary: its help and version, exit statuses by the kind of failure,
//! configurations refused with the key named, a paced minute with its statistics, and the
//! motors at zero after SIGTERM and after a panic.

use std::process::Stdio;
use std::time::{Duration, Instant};

mod common;
use common::{antenna, succeeds};

fn temp(name: &str) -> std::path::PathBuf {
    common::temp("cli", name)
}

fn prefix(test: &str) -> String {
    common::prefix("cli", test)
}

fn stats(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_wrong_configuration_is_refused_before_anything_moves_with_the_key_named() {
    let bad = temp("bad.toml");
    std::fs::write(&bad, "[exploration]\npress_max_deflection = 0.9\n").unwrap();
    for cmd in ["check", "run"] {
        let out = antenna()
            .args([cmd, "--config"])
            .arg(&bad)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(3), "a configuration's error");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("exploration.press_max_deflection"), "{err}");
    }
    std::fs::write(
        &bad,
        "[hardware]\nbackend = \"serial_netft\"\nnetft_address = \"nowhere\"\n",
    )
    .unwrap();
    let out = antenna()
        .args(["check", "--config"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("hardware.netft_address"));
    assert_eq!(out.status.code(), Some(3));
    let missing = antenna()
        .args(["run", "--config"])
        .arg(temp("not-there.toml"))
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("not-there.toml"));
}

const SUBCOMMANDS: [&str; 7] = [
    "run", "explore", "check", "record", "info", "recover", "replay",
];

#[test]
fn help_and_version_print_and_exit_zero() {
    for args in [vec!["--help"], vec!["-h"], vec!["help"]] {
        let out = antenna().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("Usage: antenna <COMMAND>"), "{text}");
        for sub in SUBCOMMANDS {
            assert!(text.contains(sub), "{sub} missing from the help");
        }
    }
    let out = antenna().arg("--help").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    // The exit statuses, as the binary returns them.
    for code in [
        "0  the run ended cleanly",
        "1  the run ended on a fault",
        "2  bad usage",
    ] {
        assert!(text.contains(code), "{code}: {text}");
    }
    for code in [
        "3  a configuration",
        "4  a log",
        "5  a device, a service or a file",
    ] {
        assert!(text.contains(code), "{code}: {text}");
    }
    let out = antenna().arg("--version").output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        format!("antenna {}", env!("CARGO_PKG_VERSION"))
    );
    for sub in SUBCOMMANDS {
        let out = antenna().args([sub, "--help"]).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{sub}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains(&format!("Usage: antenna {sub}")), "{text}");
    }
    let out = antenna().args(["run", "--help"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    for flag in [
        "--config",
        "--duration",
        "--stats-json",
        "--clock",
        "--inject",
        "--record",
        "--prefix",
        "--no-publish",
        "--explore",
    ] {
        assert!(text.contains(flag), "{flag}: {text}");
    }
    // Every drill the twin takes is named in the help.
    for kind in [
        "non_finite",
        "stale",
        "limit_switch",
        "wrench_range",
        "panic",
        "stall_us=N",
    ] {
        assert!(text.contains(kind), "{kind}: {text}");
    }
}

#[test]
fn bad_usage_prints_the_usage_and_exits_two() {
    // An unknown flag or subcommand, or one missing: the usage.
    for args in [
        vec!["run", "--bogus"],
        vec!["fly"],
        vec![],
        vec!["info"],
        vec!["recover", "only-one.mcap"],
        vec!["check"],
    ] {
        let out = antenna().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("Usage: antenna"), "{args:?}: {err}");
    }
    // A bad value: what is wrong with it, by its flag.
    for (args, why) in [
        (
            vec!["run", "--duration=-1"],
            "number of seconds in (0, 1e7]",
        ),
        (
            vec!["run", "--duration", "NaN"],
            "number of seconds in (0, 1e7]",
        ),
        (vec!["run", "--inject", "meteor@10"], "unknown kind"),
        (vec!["run", "--inject", "panic"], "KIND@TICK"),
        (vec!["run", "--inject", "panic@soon"], "whole number"),
        (vec!["run", "--clock", "sundial"], "monotonic, relative"),
    ] {
        let out = antenna().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        let flag = args[1].split('=').next().unwrap();
        assert!(err.contains(flag) && err.contains(why), "{args:?}: {err}");
    }
    // A drill on hardware that is not the twin is bad usage too.
    let robot = temp("robot.toml");
    std::fs::write(&robot, "[hardware]\nbackend = \"serial_netft\"\n").unwrap();
    let out = antenna()
        .args(["run", "--inject", "stale@5", "--config"])
        .arg(&robot)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn an_unreadable_log_exits_four_and_a_device_that_is_not_there_five() {
    let junk = temp("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    for sub in ["info", "replay"] {
        let out = antenna().arg(sub).arg(&junk).output().unwrap();
        assert_eq!(out.status.code(), Some(4), "{sub}");
    }
    let out = antenna()
        .arg("recover")
        .arg(temp("absent.mcap"))
        .arg(temp("out.mcap"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(4));
    // The robot's serial port is not on this machine: the device cannot be opened.
    let robot = temp("robot-absent.toml");
    std::fs::write(
        &robot,
        "[hardware]\nbackend = \"serial_netft\"\nserial_port = \"/dev/antenna-not-here\"\n",
    )
    .unwrap();
    let out = antenna()
        .args(["check", "--config"])
        .arg(&robot)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(5));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/dev/antenna-not-here"));
}

#[test]
fn the_example_configurations_are_valid() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config");
    for name in ["twin.toml", "robot-serial-netft.toml", "robot-comedi.toml"] {
        let text = std::fs::read_to_string(root.join(name)).unwrap();
        antenna_core::config::Config::from_toml_str(&text)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    succeeds(
        antenna()
            .args(["check", "--config"])
            .arg(root.join("twin.toml")),
    );
}

#[test]
fn a_paced_minute_at_1khz_reports_jitter_and_overruns() {
    let path = temp("minute.json");
    // This test is about the statistics, not this machine's timing: a loaded machine may
    // overrun more than the default safety limit (whose cut is tested on a simulated clock).
    let config = temp("minute.toml");
    std::fs::write(&config, "[runtime]\nmax_overruns = 1000000000\n").unwrap();
    let out = antenna()
        .args([
            "run",
            "--duration",
            "60",
            "--prefix",
            &prefix("minute"),
            "--config",
        ])
        .arg(&config)
        .arg("--stats-json")
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = stats(&path);
    for key in [
        "ticks",
        "overruns",
        "jitter_p50_us",
        "jitter_p99_us",
        "jitter_p999_us",
        "jitter_max_us",
        "tick_work_p999_us",
    ] {
        assert!(s[key].is_number(), "{key}: {s}");
    }
    // 60,000 ticks ran (periods skipped by overruns, if any, are counted apart).
    assert_eq!(s["ticks"].as_u64().unwrap(), 60_000);
    let p = |k: &str| s[k].as_f64().unwrap();
    assert!(p("jitter_p50_us") <= p("jitter_p99_us") && p("jitter_p99_us") <= p("jitter_p999_us"));
    assert!(p("jitter_p999_us") <= p("jitter_max_us"));
    assert_eq!(s["last_command_v"].as_array().unwrap().len(), 2);
    assert_eq!(s["motors_stopped"], true);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("60000 ticks"), "{stdout}");
}

#[test]
fn sigterm_stops_the_run_with_the_motors_at_zero() {
    let path = temp("sigterm.json");
    let mut child = antenna()
        .args([
            "run",
            "--duration",
            "30",
            "--prefix",
            &prefix("sigterm"),
            "--stats-json",
        ])
        .arg(&path)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Publishing, so running with its handlers installed (a fixed sleep was too short for a
    // loaded machine: the default action of SIGTERM killed the child before they were).
    let _subscriber = common::subscribed(&prefix("sigterm"));
    // SAFETY: plain kill of our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let start = Instant::now();
    let status = child.wait().unwrap();
    // Within two ticks or 100 ms; the bound only tells a stop from the run's 30 s.
    assert!(start.elapsed() < Duration::from_secs(20));
    assert!(status.success());
    let s = stats(&path);
    assert_eq!(s["signalled"], true);
    assert_eq!(s["motors_stopped"], true);
    assert!(s["ticks"].as_u64().unwrap() < 30_000);
}

#[test]
fn a_panic_on_the_tick_path_stops_the_motors_and_is_reported() {
    let path = temp("panic.json");
    // Without a backtrace: symbolising one in a debug build, on a loaded machine, can hold the
    // tick thread past the stuck-tick watchdog (0.5 s), which then ends the run first (safe: the
    // devices close, but the panic goes unreported, which is what this test checks).
    let out = antenna()
        .env("RUST_BACKTRACE", "0")
        .args([
            "run",
            "--prefix",
            &prefix("panic"),
            "--duration",
            "2",
            "--inject",
            "panic@200",
            "--stats-json",
        ])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let s = stats(&path);
    assert_eq!(s["fault"], "panic");
    assert_eq!(s["motors_stopped"], true);
    assert_eq!(s["ticks"].as_u64().unwrap(), 200);
    // (The binary also checks the twin's commanded voltage is zero before it reports.)
    assert!(String::from_utf8_lossy(&out.stderr).contains("injected panic"));
}
