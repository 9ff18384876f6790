//! `log_fuzz` (an example of antenna-hw: `cargo run --release --example log_fuzz -- --seconds
//! 60 --json out.json`): the log reader's fuzz (`tests/log_fuzz/mod.rs` says what an input is
//! and what is counted) for a number of seconds instead of the test's fixed number of inputs.
//!
//! ```text
//! log_fuzz [--seconds N] [--json PATH] [--seed S]
//! ```
//!
//! Writes a log of 3000 states in 40 chunks with the project's writer, then reads mutated copies
//! of it until N seconds (default 10) have passed, and prints the counts as one JSON object
//! (also written to PATH): `{"inputs", "crashes", "hangs", "unclear_errors", "states_lost",
//! "wrong_states", "read", "damaged_records", "largest_allocation_bytes"}`. The inputs are the
//! same for the same seed (default 1); how many there are depends on the machine.
//!
//! Exit status: 0 when every count of a failure is 0, 1 when one is not, 2 for bad usage.

#[path = "../tests/log_fuzz/mod.rs"]
mod log_fuzz;

use std::process::ExitCode;
use std::time::{Duration, Instant};

#[global_allocator]
static GLOBAL: log_fuzz::Largest = log_fuzz::Largest;

struct Args {
    seconds: f64,
    json: Option<std::path::PathBuf>,
    seed: u64,
}

fn parse() -> Result<Args, String> {
    let mut args = Args {
        seconds: 10.0,
        json: None,
        seed: 1,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--seconds" => {
                args.seconds = value()?
                    .parse()
                    .ok()
                    .filter(|s: &f64| s.is_finite() && *s >= 0.0)
                    .ok_or("--seconds takes a number of seconds")?;
            }
            "--json" => args.json = Some(value()?.into()),
            "--seed" => {
                args.seed = value()?
                    .parse()
                    .map_err(|_| "--seed takes an integer".to_string())?;
            }
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    Ok(args)
}

fn main() -> ExitCode {
    let args = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("log_fuzz: {e}\nusage: log_fuzz [--seconds N] [--json PATH] [--seed S]");
            return ExitCode::from(2);
        }
    };
    let dir = std::env::temp_dir().join(format!("antenna-log-fuzz-{}", std::process::id()));
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("log_fuzz: {}: {e}", dir.display());
        return ExitCode::from(1);
    }
    let written = log_fuzz::write(
        &dir.join("written.mcap"),
        &log_fuzz::states(3_000, 1.0 / 75.0, args.seed),
    );
    let budget = Duration::from_secs_f64(args.seconds);
    let start = Instant::now();
    let counts = log_fuzz::run(&written, args.seed, &dir, |_| start.elapsed() < budget);
    let _ = std::fs::remove_dir_all(&dir);
    let json = counts.json();
    println!("{json}");
    if let Some(path) = &args.json
        && let Err(e) = std::fs::write(path, format!("{json}\n"))
    {
        eprintln!("log_fuzz: {}: {e}", path.display());
        return ExitCode::from(1);
    }
    if counts.failures() == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
