//! The engine and a run of it, for Python: the `Engine` (carried from one run to the next),
//! and a `Run`'s record: its `AntennaState` sequence as a numpy structured array (the states
//! the robot publishes, in the layout of `STATE_FIELDS`), the twin's truth beside it, the
//! taps, and how it ended.

use antenna_core::config::Config as CoreConfig;
use antenna_core::engine::Engine as CoreEngine;
use antenna_core::exploration::{ContactedPoint, TapOutcome};
use antenna_core::perception::planner::point_motion;
use antenna_core::perception::recognizer::tested_quantities;
use antenna_core::perception::{Fit, Recognizer, ShapeClass};
use antenna_hw::protocol::state::{AntennaState, FieldType, STATE_FIELDS};
use antenna_hw::runtime::{RunReport, SafetyFault};
use antenna_hw::session::Outcome;
use antenna_twin::TruthRun;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList};

use crate::control::mode_str;
use crate::errors;
use crate::exploration::phase_names;
use crate::{Config, recording_to_dict};

/// The engine: detectors, position estimator, exploration task and controller, stepped
/// together at every tick of a run. One engine carried through several runs keeps its state
/// (its filters, its mode, its task), as on the robot.
#[pyclass(module = "antenna._engine")]
pub(crate) struct Engine {
    pub(crate) inner: CoreEngine,
    pub(crate) config: CoreConfig,
}

#[pymethods]
impl Engine {
    /// A holding engine for `config` (the paper's antenna by default); a run's drive starts
    /// its exploration task or hands it a reference to follow.
    #[new]
    #[pyo3(signature = (config = None))]
    fn new(config: Option<&Config>) -> PyResult<Self> {
        let config = config.map(|c| c.inner.clone()).unwrap_or_default();
        let inner = CoreEngine::holding(&config).map_err(errors::engine)?;
        Ok(Self { inner, config })
    }

    #[getter]
    fn config(&self) -> Config {
        Config {
            inner: self.config.clone(),
        }
    }

    /// The control mode the engine holds under ("motor_only", "complete", "integer").
    #[getter]
    fn mode(&self) -> &'static str {
        mode_str(self.inner.controller().mode())
    }

    /// The controller's fault, if it latched one.
    #[getter]
    fn controller_fault(&self) -> Option<String> {
        crate::control::fault_str(self.inner.controller().fault())
    }

    /// The exploration task's phase, or None without a task.
    #[getter]
    fn task_phase(&self) -> Option<&'static str> {
        self.inner.task().map(|t| t.phase().name())
    }

    /// A task runs (it has not finished).
    #[getter]
    fn task_running(&self) -> bool {
        self.inner.task_running()
    }

    fn __repr__(&self) -> String {
        format!(
            "Engine(mode={:?}, task={:?}, controller_fault={:?})",
            self.mode(),
            self.task_phase(),
            self.controller_fault()
        )
    }
}

/// A run of the engine on the twin: the record of every tick.
#[pyclass(module = "antenna._engine", frozen)]
pub(crate) struct Run {
    /// Every tick's `AntennaState`, a numpy structured array (`antenna.logs.state_dtype()`).
    #[pyo3(get)]
    states: Py<PyAny>,
    /// The twin's ground truth beside the states (row k is the twin when the engine read its
    /// sensors at tick k): a dict of arrays, with the world positions of the recorded points.
    #[pyo3(get)]
    truth: Py<PyAny>,
    /// The taps the exploration task made, each with the twin's truth of its contact.
    #[pyo3(get)]
    taps: Py<PyAny>,
    /// How the run ended: ticks, end, fault, task figures.
    #[pyo3(get)]
    report: Py<PyAny>,
    /// The summary of the MCAP log the run wrote; {"error": why} when writing it failed (the
    /// run then raises a StorageError that carries it); None without a log.
    #[pyo3(get)]
    log: Py<PyAny>,
    ticks: usize,
}

#[pymethods]
impl Run {
    fn __len__(&self) -> usize {
        self.ticks
    }

    /// The states as a pandas DataFrame indexed by `time_s` (array fields become columns).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("antenna.recording")?
            .getattr("states_frame")?
            .call1((self.states.bind(py),))
    }
    fn __repr__(&self, py: Python<'_>) -> String {
        let end = self
            .report
            .bind(py)
            .get_item("end")
            .map(|e| e.to_string())
            .unwrap_or_default();
        let taps = self.taps.bind(py).len().unwrap_or(0);
        format!("Run(ticks={}, end={end}, taps={taps})", self.ticks)
    }
}

static STATE_DTYPE: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

/// The numpy dtype of one `AntennaState`, as the engine lays it out.
#[pyfunction]
#[pyo3(name = "state_dtype")]
pub(crate) fn state_layout_dtype(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    state_dtype(py).cloned()
}

/// The numpy dtype of [`AntennaState`], from its field table (Python's ctypes mirror gives the
/// same one: a test holds them equal).
pub(crate) fn state_dtype(py: Python<'_>) -> PyResult<&Bound<'_, PyAny>> {
    let dtype = STATE_DTYPE.get_or_try_init(py, || -> PyResult<Py<PyAny>> {
        let spec = PyDict::new(py);
        let names: Vec<&str> = STATE_FIELDS.iter().map(|f| f.name).collect();
        let formats = PyList::empty(py);
        for f in STATE_FIELDS {
            let base = match f.ty {
                FieldType::F64 => "<f8",
                FieldType::U64 => "<u8",
                FieldType::U32 => "<u4",
            };
            if f.count == 1 {
                formats.append(base)?;
            } else {
                formats.append((base, (f.count,)))?;
            }
        }
        let offsets: Vec<usize> = STATE_FIELDS.iter().map(|f| f.offset).collect();
        spec.set_item("names", names)?;
        spec.set_item("formats", formats)?;
        spec.set_item("offsets", offsets)?;
        spec.set_item("itemsize", AntennaState::SIZE)?;
        Ok(py.import("numpy")?.call_method1("dtype", (spec,))?.unbind())
    })?;
    Ok(dtype.bind(py))
}

/// The states as a structured array (one copy of their bytes).
pub(crate) fn states_array<'py>(
    py: Python<'py>,
    states: &[AntennaState],
) -> PyResult<Bound<'py, PyAny>> {
    let bytes = PyArray1::<u8>::zeros(py, states.len() * AntennaState::SIZE, false);
    {
        let mut view = bytes.readwrite();
        let out = view.as_slice_mut()?;
        for (chunk, s) in out.chunks_exact_mut(AntennaState::SIZE).zip(states) {
            chunk.copy_from_slice(s.as_bytes());
        }
    }
    bytes.call_method1("view", (state_dtype(py)?,))
}

fn tap_dict<'py>(
    py: Python<'py>,
    t: &ContactedPoint,
    truth: Option<&TruthRun>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("index", t.index)?;
    d.set_item(
        "outcome",
        match t.outcome {
            TapOutcome::Touched => "touched",
            TapOutcome::Lost => "lost",
        },
    )?;
    d.set_item("detection_tick", t.detection_tick)?;
    d.set_item("motor_angles_rad", t.motor_angles_rad.to_vec())?;
    d.set_item("arc_length_m", t.contact.arc_length_m)?;
    d.set_item("confident", t.contact.confident)?;
    d.set_item("force_n", t.contact.force_n)?;
    d.set_item("deflection_m", t.contact.deflection_m)?;
    d.set_item("force_obliquity_rad", t.contact.force_obliquity_rad)?;
    d.set_item("position_m", t.position_m.to_vec())?;
    match t.located {
        Some(c) => {
            let ld = PyDict::new(py);
            ld.set_item("arc_length_m", c.arc_length_m)?;
            ld.set_item("arc_std_m", c.arc_std_m)?;
            ld.set_item("confident", c.confident())?;
            ld.set_item("cannot_tell", c.cannot_tell.map(|r| r.name()))?;
            ld.set_item("normal_force_n", c.normal_force_magnitude_n)?;
            ld.set_item("friction_force_n", c.friction_force_n)?;
            ld.set_item("residual_nm", c.residual_nm)?;
            ld.set_item("point_m", c.point_m.to_vec())?;
            d.set_item("located", ld)?;
        }
        None => d.set_item("located", py.None())?,
    }
    // The beam's motion at the detection, in the world (unit): the approach's joint direction
    // through the planner's kinematics.
    let motion = point_motion(t.motor_angles_rad, t.approach.direction());
    let motion = motion.try_normalize(1e-12).unwrap_or(motion);
    d.set_item("motion_direction", vec![motion.x, motion.y, motion.z])?;
    d.set_item("approach_start_rad", t.approach.start.to_vec())?;
    d.set_item("approach_end_rad", t.approach.end.to_vec())?;
    match truth.and_then(|r| r.contact_before(t.detection_tick)) {
        Some(c) => {
            let td = PyDict::new(py);
            td.set_item("onset_tick", c.onset_tick)?;
            td.set_item("arc_length_m", c.arc_length_m)?;
            td.set_item("point_m", c.point_m.to_vec())?;
            d.set_item("truth", td)?;
        }
        None => d.set_item("truth", py.None())?,
    }
    Ok(d)
}

fn fault_dict<'py>(py: Python<'py>, f: &SafetyFault) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", f.name())?;
    d.set_item("code", f.code())?;
    d.set_item("detail", f.to_string())?;
    Ok(d)
}

fn report_dict<'py>(
    py: Python<'py>,
    report: &RunReport,
    engine: &CoreEngine,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("ticks", report.timing.ticks)?;
    d.set_item("states", report.states)?;
    d.set_item("end", report.end.name())?;
    match &report.fault {
        Some(f) => d.set_item("fault", fault_dict(py, f)?)?,
        None => d.set_item("fault", py.None())?,
    }
    d.set_item("fault_tick", report.fault_tick)?;
    d.set_item("operator_stop", report.operator_stop)?;
    d.set_item("motors_stopped", report.motors_stopped)?;
    d.set_item("task_finished", report.task_finished)?;
    match engine.task() {
        Some(task) => {
            d.set_item("missed", task.missed().to_vec())?;
            d.set_item("stop_reason", task.stop_reason().map(|r| r.name()))?;
            d.set_item("sweep_direction", task.sweep_direction())?;
            match task.recognizer() {
                Some(r) => d.set_item("recognition", recognition_dict(py, r)?)?,
                None => d.set_item("recognition", py.None())?,
            }
        }
        None => {
            d.set_item("recognition", py.None())?;
            d.set_item("missed", Vec::<usize>::new())?;
            d.set_item("stop_reason", py.None())?;
            d.set_item("sweep_direction", py.None())?;
        }
    }
    d.set_item("phase_names", phase_names())?;
    Ok(d)
}

fn description_dict<'py>(py: Python<'py>, f: &Fit) -> PyResult<Bound<'py, PyDict>> {
    let x = f.describe();
    let d = PyDict::new(py);
    d.set_item("class", x.class.name())?;
    d.set_item("point_m", x.point_m.to_vec())?;
    d.set_item("direction", x.direction.to_vec())?;
    d.set_item("direction_std_rad", x.direction_std_rad)?;
    d.set_item("radius_m", x.radius_m)?;
    d.set_item("radius_std_m", x.radius_std_m)?;
    d.set_item("half_widths_m", x.half_widths_m.to_vec())?;
    d.set_item("half_widths_std_m", x.half_widths_std_m.to_vec())?;
    d.set_item("width_axis", x.width_axis.to_vec())?;
    d.set_item("slot_center_m", x.slot_center_m.to_vec())?;
    d.set_item("slot_center_std_m", x.slot_center_std_m)?;
    d.set_item("slot_width_m", x.slot_width_m)?;
    d.set_item("slot_width_std_m", x.slot_width_std_m)?;
    d.set_item("slot_depth_m", x.slot_depth_m)?;
    d.set_item("cost", f.cost)?;
    d.set_item("bic", f.bic())?;
    Ok(d)
}

/// What the recogniser concluded, every class's fit, and the approaches it made.
fn recognition_dict<'py>(py: Python<'py>, r: &Recognizer) -> PyResult<Bound<'py, PyDict>> {
    let rec = r.recognition();
    let d = PyDict::new(py);
    d.set_item("class", rec.class.name())?;
    d.set_item("converged", rec.converged)?;
    d.set_item("taps", rec.taps)?;
    d.set_item("approaches", rec.approaches)?;
    let weights = PyDict::new(py);
    let fits = PyDict::new(py);
    for (i, c) in ShapeClass::ALL.iter().enumerate() {
        weights.set_item(c.name(), rec.weights[i])?;
        match &r.fits()[i] {
            Some(f) => fits.set_item(c.name(), description_dict(py, f)?)?,
            None => fits.set_item(c.name(), py.None())?,
        }
    }
    d.set_item("weights", weights)?;
    d.set_item("fits", fits)?;
    match &rec.fit {
        Some(f) => {
            d.set_item("shape", description_dict(py, f)?)?;
            // The standard deviations the stopping rule tests, by quantity.
            let tested = PyDict::new(py);
            let quantities = tested_quantities(rec.class, r.config());
            for (q, s) in quantities.iter().zip(r.tested_stds(rec.class, f)) {
                if let Some(q) = q {
                    tested.set_item(q.name, s)?;
                }
            }
            d.set_item("tested_std", tested)?;
        }
        None => {
            d.set_item("shape", py.None())?;
            d.set_item("tested_std", py.None())?;
        }
    }
    let records = PyList::empty(py);
    for rec in r.records() {
        let a = PyDict::new(py);
        a.set_item("start_rad", rec.approach.start.to_vec())?;
        a.set_item("end_rad", rec.approach.end.to_vec())?;
        match rec.tap {
            Some(t) => {
                a.set_item("touched", true)?;
                a.set_item("direction", t.direction.to_vec())?;
                a.set_item("origin_m", t.origin_m.to_vec())?;
                a.set_item("arc_m", t.arc_m)?;
                a.set_item("arc_std_m", t.arc_std_m)?;
            }
            None => a.set_item("touched", false)?,
        }
        match rec.normal {
            Some(n) => {
                a.set_item("normal", n.normal.to_vec())?;
                a.set_item("normal_std_rad", n.std_rad)?;
            }
            None => {
                a.set_item("normal", py.None())?;
                a.set_item("normal_std_rad", py.None())?;
            }
        }
        records.append(a)?;
    }
    d.set_item("approaches_made", records)?;
    Ok(d)
}

/// The Python record of a run.
pub(crate) fn run_of(
    py: Python<'_>,
    outcome: Outcome,
    truth: Option<TruthRun>,
    engine: &CoreEngine,
) -> PyResult<Run> {
    let log = match &outcome.log {
        Some(Ok(l)) => crate::logs::summary_to_dict(py, l.summary())?
            .into_any()
            .unbind(),
        // The run's results stay; the log's failure is told beside them, with its cause.
        Some(Err(e)) => {
            let d = pyo3::types::PyDict::new(py);
            d.set_item("error", e.to_string())?;
            d.into_any().unbind()
        }
        None => py.None(),
    };
    let taps = PyList::empty(py);
    for t in &outcome.taps {
        taps.append(tap_dict(py, t, truth.as_ref())?)?;
    }
    let report = report_dict(py, &outcome.report, engine)?;
    if let Some(v) = &outcome.live_view {
        let d = pyo3::types::PyDict::new(py);
        d.set_item("addr", v.addr.to_string())?;
        d.set_item("queued", v.queued)?;
        d.set_item("dropped", v.dropped)?;
        d.set_item("signals", v.signals)?;
        d.set_item("scenes", v.scenes)?;
        d.set_item("events", v.events)?;
        report.set_item("live_view", d)?;
    }
    let truth = match truth {
        Some(t) => recording_to_dict(py, t.recording)?.into_any().unbind(),
        None => py.None(),
    };
    Ok(Run {
        states: states_array(py, &outcome.states)?.unbind(),
        truth,
        taps: taps.into_any().unbind(),
        report: report.into_any().unbind(),
        log,
        ticks: outcome.states.len(),
    })
}
