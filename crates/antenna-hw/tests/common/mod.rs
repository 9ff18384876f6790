//! Helpers the runtime's integration tests share.
#![allow(dead_code)]
use antenna_core::config::Config;
use antenna_twin::Plant;

pub fn plant(c: Config) -> Plant {
    Plant::new(c).expect("valid configuration")
}

/// Run `engine` on `plant` as the bindings and `antenna explore` do: through the session and
/// the runner on a simulated clock, the twin's truth (every signal) recorded beside the states,
/// with the world positions of the points at `points`.
pub fn simulate(
    plant: &mut Plant,
    engine: &mut antenna_core::engine::Engine,
    drive: antenna_hw::session::Drive<'_>,
    max_ticks: Option<u64>,
    points: &[f64],
) -> (antenna_hw::session::Outcome, antenna_twin::TruthRun) {
    let config = plant.config().clone();
    let settings = antenna_hw::session::Settings {
        max_ticks,
        ..antenna_hw::session::Settings::simulated(&config)
    };
    let mut twin = antenna_twin::TruthRecorder::new(
        plant,
        points,
        antenna_twin::Signals::all(),
        max_ticks.unwrap_or(0) as usize,
    )
    .unwrap();
    let outcome = antenna_hw::session::run(
        &mut twin,
        engine,
        drive,
        &settings,
        &std::sync::atomic::AtomicBool::new(false),
        (),
    )
    .unwrap();
    (outcome, twin.finish())
}
