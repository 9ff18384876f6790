//! The robot's runner on the twin, from Python: the same loop, observer and log writer as
//! `antenna run` on a simulated clock.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use antenna_core::engine::Engine;
use antenna_hw::logging::LogWriter;
use antenna_hw::runtime::{RunnerConfig, SafetyMonitor, SimulatedClock, TimingStats, run};
use antenna_hw::telemetry::Telemetry;
use antenna_hw::telemetry::ipc::{EngineEndpoint, RunMeta};
use antenna_hw::twin::Plant;
use pyo3::exceptions::{PyOSError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::{Config, InputError, config_err};

/// Run the engine (holding still, or the exploration task with `explore`) on the twin for
/// `seconds` of simulated time on the runner of the robot, writing every tick's state to the
/// MCAP file `log` and, with `prefix`, publishing it on iceoryx2 under that prefix. Returns
/// the run's report ("ticks", "fault", "task_finished", "taps") and the log's summary.
/// Releases the GIL.
#[pyfunction]
#[pyo3(signature = (config = None, seconds = 10.0, explore = false, log = None, prefix = None))]
pub(crate) fn run_engine<'py>(
    py: Python<'py>,
    config: Option<&Config>,
    seconds: f64,
    explore: bool,
    log: Option<PathBuf>,
    prefix: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let config = config.map(|c| c.inner.clone()).unwrap_or_default();
    config.validate().map_err(config_err)?;
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 86_400.0) {
        return Err(InputError::new_err(format!(
            "seconds must be in (0, 86400], got {seconds}"
        )));
    }
    let mut engine = if explore {
        Engine::new(&config)
    } else {
        Engine::holding(&config)
    }
    .map_err(|e| InputError::new_err(e.to_string()))?;
    let mut plant = Plant::new(config.clone()).map_err(|e| InputError::new_err(e.to_string()))?;
    let meta = RunMeta::new(&config, "twin");
    let writer = match &log {
        Some(path) => {
            Some(LogWriter::create(path, &meta).map_err(|e| PyOSError::new_err(e.to_string()))?)
        }
        None => None,
    };
    let runner = RunnerConfig {
        period_ns: (config.simulation.tick_s * 1e9).round() as u64,
        max_ticks: Some((seconds / config.simulation.tick_s).round() as u64),
        max_overruns: u64::MAX,
        end_with_task: explore,
    };
    let done = py.detach(|| {
        // iceoryx2's ports stay on the thread that made them: this one.
        let endpoint = match &prefix {
            Some(p) => Some(EngineEndpoint::create(p, &meta).map_err(|e| e.to_string())?),
            None => None,
        };
        let mut telemetry = Telemetry::new(endpoint, writer, config.exploration.points + 16);
        let report = run(
            &mut plant,
            &mut engine,
            &mut SimulatedClock::new(),
            &runner,
            &SafetyMonitor::new(&config),
            &TimingStats::new(),
            &AtomicBool::new(false),
            &mut telemetry,
        );
        let taps = telemetry.taps().len();
        Ok::<_, String>((report, telemetry.finish(), taps))
    });
    let (report, summary, taps) = done.map_err(PyRuntimeError::new_err)?;
    let out = PyDict::new(py);
    out.set_item("ticks", report.timing.ticks)?;
    out.set_item("fault", report.fault.as_ref().map(|f| f.to_string()))?;
    out.set_item("task_finished", report.task_finished)?;
    out.set_item("motors_stopped", report.motors_stopped)?;
    out.set_item("taps", taps)?;
    match summary {
        Ok(Some(s)) => out.set_item("log", crate::logs::summary_to_dict(py, &s)?)?,
        Ok(None) => out.set_item("log", py.None())?,
        Err(e) => return Err(PyOSError::new_err(e)),
    }
    Ok(out)
}
