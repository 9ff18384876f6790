//! The Rust fuzz suites for a number of seconds, split among them: the drivers (serial byte
//! streams and commands, Net F/T datagrams and sequences, a loopback socket: `tests/driver_fuzz`),
//! the configurations (TOML text, TOML and JSON documents: `tests/config_fuzz`) and the logs
//! (cuts, bit flips, overwritten runs, copied and dropped chunks: `tests/log_fuzz`). The tests
//! of the same names run a small fixed count of each.
//!
//! ```text
//! cargo run --release -p antenna-hw --example fuzz -- --seconds 60 [--json PATH] [--seed N]
//!     [--only drivers|configs|logs]
//! ```
//!
//! Prints, and with `--json PATH` writes, one JSON object: `{"seed", "seconds", "drivers":
//! {category: counts}, "configs": {category: counts}, "logs": counts}`, where counts hold
//! `inputs`, `crashes`, `hangs`, `unclear_errors` (and for logs `states_recoverable`,
//! `states_lost`, `wrong_states`). Exit status 0 when no count of a failure is above zero, 1
//! otherwise, 2 on bad usage, 3 on a hang (the watchdog ends the run). The same seed gives the
//! same inputs; how many there are depends on the machine. The default seed is the time.

#[path = "../tests/config_fuzz/mod.rs"]
mod config_fuzz;
#[path = "../tests/driver_fuzz/mod.rs"]
mod driver_fuzz;
#[path = "../tests/fuzzing/mod.rs"]
mod fuzzing;
#[path = "../tests/log_fuzz/mod.rs"]
mod log_fuzz;

use std::process::ExitCode;
use std::time::{Duration, Instant};

// The log suite notes each thread's largest allocation (a reader allocating what a damaged
// header claims shows there).
#[global_allocator]
static GLOBAL: log_fuzz::Largest = log_fuzz::Largest;

const SUITES: [&str; 3] = ["drivers", "configs", "logs"];

struct Args {
    seconds: f64,
    json: Option<std::path::PathBuf>,
    seed: u64,
    only: Option<String>,
}

fn parse() -> Result<Args, String> {
    let mut seconds = None;
    let mut args = Args {
        seconds: 0.0,
        json: None,
        seed: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64),
        only: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--seconds" => {
                let v = value()?;
                seconds = Some(
                    v.parse::<f64>()
                        .ok()
                        .filter(|s| s.is_finite() && *s > 0.0 && *s <= 1e6)
                        .ok_or(format!("--seconds must be a number in (0, 1e6], got {v}"))?,
                );
            }
            "--json" => args.json = Some(value()?.into()),
            "--seed" => {
                let v = value()?;
                args.seed = v
                    .parse()
                    .map_err(|_| format!("--seed must be a whole number, got {v}"))?;
            }
            "--only" => {
                let v = value()?;
                if !SUITES.contains(&v.as_str()) {
                    return Err(format!("--only takes one of {SUITES:?}, got {v}"));
                }
                args.only = Some(v);
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    args.seconds = seconds.ok_or("--seconds is required")?;
    Ok(args)
}

fn main() -> ExitCode {
    let args = match parse() {
        Ok(a) => a,
        Err(why) => {
            eprintln!(
                "fuzz: {why}\nusage: fuzz --seconds N [--json PATH] [--seed N] [--only SUITE]"
            );
            return ExitCode::from(2);
        }
    };
    let suites: Vec<&str> = SUITES
        .into_iter()
        .filter(|s| args.only.as_deref().is_none_or(|o| o == *s))
        .collect();
    let per_suite = args.seconds / suites.len() as f64;
    eprintln!(
        "fuzz: seed {}, {} s over {suites:?}",
        args.seed, args.seconds
    );
    let mut clean = true;
    let mut fields = vec![
        format!("  \"seed\": {}", args.seed),
        format!("  \"seconds\": {}", args.seconds),
    ];
    for suite in suites {
        let text = match suite {
            "drivers" | "configs" => {
                let tallies = if suite == "drivers" {
                    // Each category its share of the suite's time.
                    let t = per_suite / driver_fuzz::CATEGORIES.len() as f64;
                    driver_fuzz::run(args.seed, fuzzing::Budget::Time(Duration::from_secs_f64(t)))
                } else {
                    let t = per_suite / config_fuzz::CATEGORIES.len() as f64;
                    config_fuzz::run(args.seed, fuzzing::Budget::Time(Duration::from_secs_f64(t)))
                };
                for (name, t) in &tallies {
                    if let Some(f) = &t.first_failure {
                        eprintln!("fuzz: {suite} {name}: {f}");
                    }
                    clean &= t.clean();
                }
                fuzzing::json(&tallies)
            }
            _ => match logs(args.seed, per_suite) {
                Ok(counts) => {
                    clean &= counts.failures() == 0;
                    counts.json()
                }
                Err(why) => {
                    eprintln!("fuzz: logs: {why}");
                    return ExitCode::from(1);
                }
            },
        };
        fields.push(format!("  \"{suite}\": {text}"));
    }
    let text = format!("{{\n{}\n}}\n", fields.join(",\n"));
    print!("{text}");
    if let Some(path) = &args.json
        && let Err(e) = std::fs::write(path, &text)
    {
        eprintln!("fuzz: {}: {e}", path.display());
        return ExitCode::from(1);
    }
    if clean {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// The log suite for `seconds`: a log of 3000 states in 40 chunks written by the project's
/// writer, then mutated copies read (every fourth recovered and read back).
fn logs(seed: u64, seconds: f64) -> Result<log_fuzz::Counts, String> {
    let dir = std::env::temp_dir().join(format!("antenna-log-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let written = log_fuzz::write(
        &dir.join("written.mcap"),
        &log_fuzz::states(3_000, 1.0 / 75.0, seed),
    );
    let budget = Duration::from_secs_f64(seconds);
    let start = Instant::now();
    let counts = log_fuzz::run(&written, seed, &dir, |_| start.elapsed() < budget);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(counts)
}
