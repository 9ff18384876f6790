//! The harness the fuzz suites share (`driver_fuzz`, `config_fuzz`): categories of seeded,
//! repeatable inputs, each run under `catch_unwind` (a panic is a crash) and a watchdog (an
//! input longer than [`HANG`] ends the process with status 3: a hang), its outcome judged by
//! the category (a named, expected outcome, or an unclear one described).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand::rngs::StdRng;

/// An input that takes longer than this is a hang: every loop the suites reach is bounded, so
/// one can only be slow, and this is far beyond slow.
pub const HANG: Duration = Duration::from_secs(10);

/// One input's outcome: the name of an expected one ("refused", "accepted", ...), counted, or
/// an unclear one, described.
pub type Check = Result<&'static str, String>;

/// A category: its name and one input's run, from the suite's context and the generator.
pub type Category<C> = (&'static str, fn(&C, &mut StdRng) -> Check);

/// What one category's inputs gave.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Tally {
    pub inputs: u64,
    /// The expected outcomes by name: a suite shows it reaches each.
    pub outcomes: BTreeMap<&'static str, u64>,
    pub crashes: u64,
    pub hangs: u64,
    pub unclear_errors: u64,
    /// The first unclear outcome or crash, described.
    pub first_failure: Option<String>,
}

impl Tally {
    pub fn clean(&self) -> bool {
        self.crashes == 0 && self.hangs == 0 && self.unclear_errors == 0
    }

    pub fn outcome(&self, name: &str) -> u64 {
        self.outcomes.get(name).copied().unwrap_or(0)
    }

    pub fn json(&self) -> String {
        let outcomes: Vec<String> = self
            .outcomes
            .iter()
            .map(|(k, n)| format!("\"{k}\": {n}"))
            .collect();
        format!(
            "{{\"inputs\": {}, \"crashes\": {}, \"hangs\": {}, \"unclear_errors\": {}, \
             \"outcomes\": {{{}}}}}",
            self.inputs,
            self.crashes,
            self.hangs,
            self.unclear_errors,
            outcomes.join(", ")
        )
    }
}

/// How much to run of each category.
#[derive(Debug, Clone, Copy)]
pub enum Budget {
    Inputs(u64),
    Time(Duration),
}

/// Run every category of `suite` with `seed`; each category's tally, in order. The watchdog
/// ends the process (status 3, the hang's JSON on stdout) if an input outlasts [`HANG`].
pub fn run<C>(
    suite: &'static str,
    categories: &[Category<C>],
    context: &C,
    seed: u64,
    budget: Budget,
) -> Vec<(&'static str, Tally)> {
    let started = Arc::new(AtomicU64::new(0));
    let running = Arc::new(std::sync::Mutex::new(""));
    let epoch = Instant::now();
    let done = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let watchdog = {
        let (started, running, done) = (started.clone(), running.clone(), done.clone());
        std::thread::spawn(move || {
            while !done.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(100));
                let at = started.load(Ordering::Relaxed);
                let now = epoch.elapsed().as_nanos() as u64;
                if at != 0 && now.saturating_sub(at) > HANG.as_nanos() as u64 {
                    let name = *running.lock().unwrap_or_else(|p| p.into_inner());
                    println!(
                        "{{\"{suite}\": {{\"{name}\": {{\"inputs\": 1, \"crashes\": 0, \
                         \"hangs\": 1, \"unclear_errors\": 0}}}}}}"
                    );
                    eprintln!("fuzz: a {suite} {name} input hung (seed {seed})");
                    std::process::exit(3);
                }
            }
        })
    };
    let mut out = Vec::new();
    for (k, &(name, input)) in categories.iter().enumerate() {
        *running.lock().unwrap_or_else(|p| p.into_inner()) = name;
        // Each category its own stream: adding one does not change the others' inputs.
        let mut rng = StdRng::seed_from_u64(seed ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let mut tally = Tally::default();
        let begin = Instant::now();
        loop {
            match budget {
                Budget::Inputs(n) if tally.inputs >= n => break,
                Budget::Time(t) if begin.elapsed() >= t => break,
                _ => {}
            }
            started.store(epoch.elapsed().as_nanos().max(1) as u64, Ordering::Relaxed);
            let outcome = catch_unwind(AssertUnwindSafe(|| input(context, &mut rng)));
            started.store(0, Ordering::Relaxed);
            tally.inputs += 1;
            match outcome {
                Ok(Ok(expected)) => *tally.outcomes.entry(expected).or_default() += 1,
                Ok(Err(why)) => {
                    tally.unclear_errors += 1;
                    tally.first_failure.get_or_insert(why);
                }
                Err(_) => {
                    tally.crashes += 1;
                    tally
                        .first_failure
                        .get_or_insert(format!("a panic at input {}", tally.inputs));
                }
            }
        }
        out.push((name, tally));
    }
    done.store(true, Ordering::Relaxed);
    let _ = watchdog.join();
    out
}

/// The tallies as one JSON object, a category's counts under its name.
pub fn json(tallies: &[(&'static str, Tally)]) -> String {
    let fields: Vec<String> = tallies
        .iter()
        .map(|(name, t)| format!("    \"{name}\": {}", t.json()))
        .collect();
    format!("{{\n{}\n  }}", fields.join(",\n"))
}
