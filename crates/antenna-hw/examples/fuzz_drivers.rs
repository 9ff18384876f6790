//! The drivers' fuzz for a number of seconds: serial byte streams and commands, Net F/T
//! datagrams and sequences, the loopback among them (see `tests/fuzz/mod.rs`). Prints, and
//! with `--json PATH` writes, each category's counts:
//! `{"serial_stream": {"inputs": n, "crashes": 0, "hangs": 0, "unclear_errors": 0}, ...}`.
//! Exit status 0 when every count but the inputs is zero, 1 otherwise, 2 on bad usage, 3 on
//! a hang (the watchdog ends the run).
//!
//! `cargo run --release -p antenna-hw --example fuzz_drivers -- --seconds 60 --json out.json`
//! (`--seed N` repeats a run; the default seed is the time).

#[path = "../tests/fuzz/mod.rs"]
mod fuzz;

use std::process::ExitCode;
use std::time::Duration;

fn usage(why: &str) -> ExitCode {
    eprintln!("fuzz_drivers: {why}\nusage: fuzz_drivers --seconds N [--json PATH] [--seed N]");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let mut seconds = None;
    let mut json_path = None;
    let mut seed = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        let parsed = match a.as_str() {
            "--seconds" => value().and_then(|v| {
                v.parse::<f64>()
                    .ok()
                    .filter(|s| s.is_finite() && *s > 0.0)
                    .map(|s| seconds = Some(s))
                    .ok_or(format!("--seconds must be a positive number, got {v}"))
            }),
            "--json" => value().map(|v| json_path = Some(v)),
            "--seed" => value().and_then(|v| {
                v.parse::<u64>()
                    .map(|s| seed = Some(s))
                    .map_err(|_| format!("--seed must be a whole number, got {v}"))
            }),
            _ => Err(format!("unknown argument {a}")),
        };
        if let Err(why) = parsed {
            return usage(&why);
        }
    }
    let Some(seconds) = seconds else {
        return usage("--seconds is required");
    };
    let seed = seed.unwrap_or_else(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64)
    });
    eprintln!("fuzz_drivers: seed {seed}, {seconds} s");
    let per_category = Duration::from_secs_f64(seconds / fuzz::CATEGORIES.len() as f64);
    let tallies = fuzz::run(seed, fuzz::Budget::Time(per_category));
    let text = fuzz::json(&tallies);
    print!("{text}");
    if let Some(path) = json_path
        && let Err(e) = std::fs::write(&path, &text)
    {
        eprintln!("fuzz_drivers: {path}: {e}");
        return ExitCode::from(1);
    }
    let mut clean = true;
    for (name, t) in &tallies {
        if let Some(f) = &t.first_failure {
            eprintln!("fuzz_drivers: {name}: {f}");
        }
        clean &= t.clean();
    }
    if clean {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
