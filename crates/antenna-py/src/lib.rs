//! PyO3 bindings: conversions and error mapping only. Every number is computed by
//! `antenna-core` and `antenna-hw`.

mod control;
mod estimation;
mod exploration;
mod logs;
mod runtime;

use std::borrow::Cow;

use antenna_core::config::{Config as CoreConfig, ConfigError as CoreConfigError, ObjectConfig};
use antenna_hw::twin::{
    Batch, CONTROL_SIGNALS_F64, ClosedLoopRun, ControlRecording, Plant, Recording, SIGNALS_BOOL,
    SIGNALS_F64, SIGNALS_I64, Signals, TwinError,
};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLike1, PyArrayLike2, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

create_exception!(
    _engine,
    ConfigError,
    PyValueError,
    "A configuration that could not be read or is not physical."
);
create_exception!(
    _engine,
    InputError,
    PyValueError,
    "An input the engine refuses (NaN, wrong shape, out of range)."
);
create_exception!(
    _engine,
    TwinStopped,
    PyRuntimeError,
    "The twin's state left the range its model holds in; `recording` holds the ticks run before."
);

fn config_err(e: CoreConfigError) -> PyErr {
    ConfigError::new_err(e.to_string())
}

fn twin_err(e: TwinError) -> PyErr {
    match e {
        TwinError::Config(c) => config_err(c),
        TwinError::Diverged(_) => TwinStopped::new_err(e.to_string()),
        other => InputError::new_err(other.to_string()),
    }
}

/// Convert plain Python data (dicts, lists, numbers, strings) to JSON, refusing non-finite
/// numbers with the dotted key that holds them (JSON itself has no NaN to carry them).
fn to_value(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<serde_json::Value> {
    use pyo3::types::{PyBool, PyFloat, PyInt, PyList, PyString, PyTuple};
    let at = |p: &str| {
        if p.is_empty() {
            "the document".to_string()
        } else {
            format!("key `{p}`")
        }
    };
    if obj.is_none() {
        Ok(serde_json::Value::Null)
    } else if let Ok(b) = obj.cast::<PyBool>() {
        Ok(serde_json::Value::Bool(b.is_true()))
    } else if obj.is_instance_of::<PyInt>() {
        let v: i64 = obj.extract()?;
        Ok(serde_json::Value::from(v))
    } else if obj.is_instance_of::<PyFloat>()
        || obj.hasattr("__float__")? && !obj.is_instance_of::<PyString>()
    {
        let v: f64 = obj.extract()?;
        serde_json::Number::from_f64(v)
            .map(serde_json::Value::Number)
            .ok_or_else(|| {
                ConfigError::new_err(format!(
                    "invalid configuration {}: must be a finite number, got {v}",
                    at(path)
                ))
            })
    } else if let Ok(s) = obj.cast::<PyString>() {
        Ok(serde_json::Value::String(s.to_str()?.to_owned()))
    } else if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = serde_json::Map::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| ConfigError::new_err(format!("{}: keys must be strings", at(path))))?;
            let child = if path.is_empty() {
                key.clone()
            } else {
                format!("{path}.{key}")
            };
            map.insert(key, to_value(&v, &child)?);
        }
        Ok(serde_json::Value::Object(map))
    } else if obj.is_instance_of::<PyList>()
        || obj.is_instance_of::<PyTuple>()
        || obj.hasattr("tolist")?
    {
        let seq = if obj.hasattr("tolist")? {
            obj.call_method0("tolist")?
        } else {
            obj.clone()
        };
        let mut out = Vec::new();
        for (i, item) in seq.try_iter()?.enumerate() {
            out.push(to_value(&item?, &format!("{path}[{i}]"))?);
        }
        Ok(serde_json::Value::Array(out))
    } else {
        Err(ConfigError::new_err(format!(
            "{}: unsupported value {}",
            at(path),
            obj.repr()?
        )))
    }
}

fn to_json(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    Ok(to_value(obj, "")?.to_string())
}

fn from_json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// Recursively merge `patch` into `base` (objects merge, everything else replaces).
fn merge(base: &mut serde_json::Value, patch: serde_json::Value) {
    match (base, patch) {
        (serde_json::Value::Object(b), serde_json::Value::Object(p)) => {
            for (k, v) in p {
                merge(b.entry(k).or_insert(serde_json::Value::Null), v);
            }
        }
        (b, p) => *b = p,
    }
}

/// The antenna's configuration; its defaults are the paper's antenna.
#[pyclass(module = "antenna._engine", frozen, eq, skip_from_py_object)]
#[derive(Clone, PartialEq)]
struct Config {
    inner: CoreConfig,
}

#[pymethods]
impl Config {
    /// The paper's antenna.
    #[new]
    fn new() -> Self {
        Self {
            inner: CoreConfig::default(),
        }
    }

    #[staticmethod]
    fn default() -> Self {
        Self::new()
    }

    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        CoreConfig::from_toml_str(text)
            .map(|inner| Self { inner })
            .map_err(config_err)
    }

    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| ConfigError::new_err(format!("cannot read {}: {e}", path.display())))?;
        Self::from_toml(&text)
    }

    #[staticmethod]
    fn from_dict(data: &Bound<'_, PyDict>) -> PyResult<Self> {
        let text = to_json(data.as_any())?;
        CoreConfig::from_json_str(&text)
            .map(|inner| Self { inner })
            .map_err(config_err)
    }

    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.inner.to_json_string())
    }

    /// A copy with `overrides` (a nested dict, e.g. {"beam": {"length_m": 0.5}}) merged in.
    fn updated(&self, overrides: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut base: serde_json::Value = serde_json::from_str(&self.inner.to_json_string())
            .map_err(|e| ConfigError::new_err(e.to_string()))?;
        let patch = to_value(overrides.as_any(), "")?;
        merge(&mut base, patch);
        CoreConfig::from_json_str(&base.to_string())
            .map(|inner| Self { inner })
            .map_err(config_err)
    }

    fn __repr__(&self) -> String {
        format!(
            "Config(plant={:?}, elements={}, objects={})",
            self.inner.simulation.plant,
            self.inner.simulation.elements,
            self.inner.objects.len()
        )
    }
}

/// The digital twin of the antenna.
#[pyclass(module = "antenna._engine")]
struct Twin {
    plant: Plant,
}

/// One recorded signal as an array of shape (ticks,) or (ticks, components), without a copy.
fn signal_array<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    ticks: usize,
    components: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let a = data.into_pyarray(py);
    Ok(if components == 1 {
        a.into_any()
    } else {
        a.reshape([ticks, components])?.into_any()
    })
}

fn recording_to_dict<'py>(py: Python<'py>, rec: Recording) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let t = rec.ticks;
    let kept = |name: &str| rec.signals.keeps(name);
    for ((name, k), data) in SIGNALS_F64.iter().zip(rec.f64s) {
        if kept(name) {
            out.set_item(*name, signal_array(py, data, t, *k)?)?;
        }
    }
    for ((name, k), data) in SIGNALS_BOOL.iter().zip(rec.bools) {
        if kept(name) {
            out.set_item(*name, signal_array(py, data, t, *k)?)?;
        }
    }
    for ((name, _), data) in SIGNALS_I64.iter().zip(rec.i64s) {
        if kept(name) {
            out.set_item(*name, data.into_pyarray(py))?;
        }
    }
    let p = rec.point_arc_lengths_m.len();
    out.set_item(
        "point_arc_lengths_m",
        rec.point_arc_lengths_m.into_pyarray(py),
    )?;
    out.set_item(
        "point_positions_m",
        rec.point_positions_m.into_pyarray(py).reshape([t, p, 3])?,
    )?;
    Ok(out)
}

/// The recording as a dict, or the run's error carrying the recording of the ticks before it.
fn finish_run<'py>(
    py: Python<'py>,
    (rec, result): (Recording, Result<(), TwinError>),
) -> PyResult<Bound<'py, PyDict>> {
    dict_or_stopped(py, recording_to_dict(py, rec)?, result)
}

/// `dict` when the run went through, else the run's error carrying `dict` as its recording.
fn dict_or_stopped<'py>(
    py: Python<'py>,
    dict: Bound<'py, PyDict>,
    result: Result<(), TwinError>,
) -> PyResult<Bound<'py, PyDict>> {
    match result {
        Ok(()) => Ok(dict),
        Err(e) => {
            let err = twin_err(e);
            err.value(py).setattr("recording", dict)?;
            Err(err)
        }
    }
}

/// The rows of a (ticks, 2) array: borrowed from numpy when the array is C-contiguous (no
/// copy, no fresh memory: a long run would otherwise spend a tenth of its time on it), else
/// copied.
fn rows2<'a>(
    a: &'a PyArrayLike2<'_, f64, AllowTypeChange>,
    name: &str,
    ticks: Option<usize>,
) -> PyResult<Cow<'a, [[f64; 2]]>> {
    let v = a.as_array();
    if v.ncols() != 2 || ticks.is_some_and(|t| t != v.nrows()) {
        return Err(InputError::new_err(format!(
            "{name} must have shape (ticks, 2), got {:?}",
            v.shape()
        )));
    }
    Ok(match a.as_slice() {
        Ok(flat) => Cow::Borrowed(bytemuck::cast_slice::<f64, [f64; 2]>(flat)),
        Err(_) => Cow::Owned(v.rows().into_iter().map(|r| [r[0], r[1]]).collect()),
    })
}

/// The signals a run keeps: all, or the named ones (an unknown name is an InputError).
fn signals(names: Option<Vec<String>>) -> PyResult<Signals> {
    match names {
        None => Ok(Signals::all()),
        Some(names) => Signals::only(&names).map_err(twin_err),
    }
}

fn points(a: Option<PyArrayLike1<'_, f64, AllowTypeChange>>) -> PyResult<Vec<f64>> {
    let p: Vec<f64> = a.map(|a| a.as_array().to_vec()).unwrap_or_default();
    if p.iter().any(|x| !x.is_finite()) {
        return Err(InputError::new_err("points must be finite arc lengths"));
    }
    Ok(p)
}

#[pymethods]
impl Twin {
    #[new]
    #[pyo3(signature = (config = None))]
    fn new(config: Option<&Config>) -> PyResult<Self> {
        let inner = config.map(|c| c.inner.clone()).unwrap_or_default();
        Plant::new(inner)
            .map(|plant| Self { plant })
            .map_err(twin_err)
    }

    #[getter]
    fn config(&self) -> Config {
        Config {
            inner: self.plant.config().clone(),
        }
    }

    /// The sensors as of now: encoder_rad, force_n, torque_nm (arrays), wrench_saturated.
    fn frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let f = self.plant.frame();
        let d = PyDict::new(py);
        d.set_item("encoder_rad", f.encoder_rad.to_vec().into_pyarray(py))?;
        d.set_item("force_n", f.wrench.force_n.to_vec().into_pyarray(py))?;
        d.set_item("torque_nm", f.wrench.torque_nm.to_vec().into_pyarray(py))?;
        d.set_item("wrench_saturated", f.wrench_saturated)?;
        Ok(d)
    }

    #[getter]
    fn tick(&self) -> u64 {
        self.plant.truth().tick
    }

    #[getter]
    fn time_s(&self) -> f64 {
        self.plant.truth().time_s
    }

    #[getter]
    fn tick_s(&self) -> f64 {
        self.plant.config().simulation.tick_s
    }

    #[getter]
    fn dofs_per_plane(&self) -> usize {
        self.plant.dofs_per_plane()
    }

    /// Natural frequencies of the first clamped-beam modes of the model (rad/s).
    fn natural_frequencies<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        self.plant.natural_frequencies().into_pyarray(py)
    }

    /// Place a rigid object (a dict in the configuration's `objects` format).
    fn add_object(&mut self, object: &Bound<'_, PyDict>) -> PyResult<()> {
        let text = to_json(object.as_any())?;
        let obj: ObjectConfig = serde_json::from_str(&text)
            .map_err(|e| ConfigError::new_err(format!("object: {e}")))?;
        self.plant.add_object(obj).map_err(twin_err)
    }

    fn clear_objects(&mut self) {
        self.plant.clear_objects();
    }

    /// Back to the initial state (objects stay, noise reseeded).
    fn reset(&mut self) {
        self.plant.reset();
    }

    /// Run one tick per row of `voltages` (shape (ticks, 2), volts). `signals` names the
    /// signals to keep (all when omitted). Releases the GIL.
    #[pyo3(signature = (voltages, points = None, signals = None))]
    fn run_voltages<'py>(
        &mut self,
        py: Python<'py>,
        voltages: PyArrayLike2<'py, f64, AllowTypeChange>,
        points: Option<PyArrayLike1<'py, f64, AllowTypeChange>>,
        signals: Option<Vec<String>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let v = rows2(&voltages, "voltages", None)?;
        let p = self::points(points)?;
        let signals = self::signals(signals)?;
        let plant = &mut self.plant;
        let outcome = py.detach(|| plant.run(Batch::Voltages(&v), &p, signals));
        finish_run(py, outcome)
    }

    /// Run one tick per row with the motor motion imposed: angles (ticks, 2), and optionally
    /// rates and accelerations. Omitted, the rates are central differences of the angles and
    /// the accelerations central differences of the rates (given or derived); pass analytic
    /// derivatives when you have them. `signals` names the signals to keep (all when
    /// omitted). Releases the GIL.
    #[pyo3(signature = (theta, rate = None, accel = None, points = None, signals = None))]
    fn run_prescribed<'py>(
        &mut self,
        py: Python<'py>,
        theta: PyArrayLike2<'py, f64, AllowTypeChange>,
        rate: Option<PyArrayLike2<'py, f64, AllowTypeChange>>,
        accel: Option<PyArrayLike2<'py, f64, AllowTypeChange>>,
        points: Option<PyArrayLike1<'py, f64, AllowTypeChange>>,
        signals: Option<Vec<String>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let th = rows2(&theta, "theta", None)?;
        let t = th.len();
        let dt = self.plant.config().simulation.tick_s;
        let start = self.plant.truth().theta_rad;
        let rate = match &rate {
            Some(r) => rows2(r, "rate", Some(t))?,
            None => Cow::Owned(differentiate(start, &th, dt)),
        };
        let accel = match &accel {
            Some(a) => rows2(a, "accel", Some(t))?,
            None => Cow::Owned(differentiate(
                self.plant.truth().theta_rate_rad_s,
                &rate,
                dt,
            )),
        };
        let p = self::points(points)?;
        let signals = self::signals(signals)?;
        let plant = &mut self.plant;
        let batch = Batch::Prescribed {
            theta: &th,
            rate: &rate,
            accel: &accel,
        };
        let outcome = py.detach(|| plant.run(batch, &p, signals));
        finish_run(py, outcome)
    }

    /// World position of the point at arc length `s` (m, clamped to the beam).
    fn point_position<'py>(
        &self,
        py: Python<'py>,
        s: f64,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let p = self.plant.point_position(s).map_err(twin_err)?;
        Ok(p.to_vec().into_pyarray(py))
    }

    /// World positions of `n` points evenly spread along the beam, shape (n, 3).
    #[pyo3(signature = (n = 50))]
    fn beam_shape<'py>(
        &self,
        py: Python<'py>,
        n: usize,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        if n < 2 {
            return Err(InputError::new_err("beam_shape needs at least 2 points"));
        }
        let l = self.plant.config().beam.length_m;
        let mut data = Vec::with_capacity(3 * n);
        for i in 0..n {
            data.extend(
                self.plant
                    .point_position(l * i as f64 / (n - 1) as f64)
                    .map_err(twin_err)?,
            );
        }
        data.into_pyarray(py).reshape([n, 3])
    }

    /// Impose a deflection (plane 0: azimuth, 1: attitude) in the model's coordinates.
    fn set_deflection(
        &mut self,
        plane: usize,
        q: PyArrayLike1<'_, f64, AllowTypeChange>,
        qd: PyArrayLike1<'_, f64, AllowTypeChange>,
    ) -> PyResult<()> {
        let (q, qd) = (q.as_array().to_vec(), qd.as_array().to_vec());
        self.plant.set_deflection(plane, &q, &qd).map_err(twin_err)
    }

    /// Model coordinates of the static deflection under a transverse tip force (N).
    fn tip_load_deflection<'py>(
        &self,
        py: Python<'py>,
        plane: usize,
        force_n: f64,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let q = self
            .plant
            .tip_load_deflection(plane, force_n)
            .map_err(twin_err)?;
        Ok(q.into_pyarray(py))
    }

    /// Kinetic plus elastic energy of the deflection (J).
    fn deflection_energy(&self) -> f64 {
        self.plant.deflection_energy()
    }

    /// Strike the beam: a transverse impulse (N s) at `arc_length_m` in `plane` (0 azimuth,
    /// 1 attitude), taken with the base held; the motors are left at rest.
    fn apply_impulse(&mut self, plane: usize, arc_length_m: f64, impulse_n_s: f64) -> PyResult<()> {
        self.plant
            .apply_impulse(plane, arc_length_m, impulse_n_s)
            .map_err(twin_err)
    }

    /// Run `controller` against the twin for one tick per row of `reference` (shape
    /// (ticks, 2, 3..5): per axis the tip angle reference phi* and its derivatives).
    /// `mode_switches` is a list of (tick, mode). Returns the recording with a "control"
    /// entry (motor_reference_rad, torque_error_nm, commanded_voltage_v, saturated, fault,
    /// mode per tick). Releases the GIL.
    #[pyo3(signature = (controller, reference, mode_switches = None, points = None))]
    fn run_closed_loop<'py>(
        &mut self,
        py: Python<'py>,
        controller: &mut control::Controller,
        reference: &Bound<'py, PyAny>,
        mode_switches: Option<Vec<(usize, String)>>,
        points: Option<PyArrayLike1<'py, f64, AllowTypeChange>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let r = control::references(reference)?;
        let switches = mode_switches
            .unwrap_or_default()
            .into_iter()
            .map(|(t, m)| control::mode_from_str(&m).map(|m| (t, m)))
            .collect::<PyResult<Vec<_>>>()?;
        let p = self::points(points)?;
        let plant = &mut self.plant;
        let core = &mut controller.inner;
        let (rec, ctl, result) = py.detach(|| {
            plant.run_closed_loop(
                core,
                ClosedLoopRun {
                    reference: &r,
                    mode_switches: &switches,
                    point_arc_lengths_m: &p,
                },
            )
        });
        let dict = recording_to_dict(py, rec)?;
        dict.set_item("control", control_to_dict(py, ctl)?)?;
        dict_or_stopped(py, dict, result)
    }

    /// Run the exploration task of `config` (default: the twin's own configuration) on the
    /// twin, the whole engine stepping every tick, until the task ends or `max_seconds` of
    /// simulated time pass. Returns the taps (each with the twin's truth), the missed heights,
    /// the stop reason, and with `record` every tick's signals under "recording" (the twin's)
    /// with an "engine" entry. `points` are arc lengths whose positions are recorded. With
    /// `log`, every tick's state is written to that MCAP file as the robot's recorder writes
    /// it (its summary under "log"). Releases the GIL.
    #[pyo3(signature = (config = None, max_seconds = 600.0, points = None, record = true, log = None))]
    fn explore<'py>(
        &mut self,
        py: Python<'py>,
        config: Option<&Config>,
        max_seconds: f64,
        points: Option<PyArrayLike1<'py, f64, AllowTypeChange>>,
        record: bool,
        log: Option<std::path::PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let c = config
            .map(|c| c.inner.clone())
            .unwrap_or_else(|| self.plant.config().clone());
        if !(max_seconds.is_finite() && max_seconds > 0.0 && max_seconds <= 86_400.0) {
            return Err(InputError::new_err(format!(
                "max_seconds must be in (0, 86400], got {max_seconds}"
            )));
        }
        let mut engine = antenna_core::engine::Engine::new(&c)
            .map_err(|e| ConfigError::new_err(e.to_string()))?;
        let ticks = (max_seconds / c.simulation.tick_s).ceil() as usize;
        let p = self::points(points)?;
        let mut writer = match &log {
            Some(path) => {
                let meta = antenna_hw::telemetry::ipc::RunMeta::new(&c, "twin");
                Some(
                    antenna_hw::logging::LogWriter::create(path, &meta)
                        .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))?,
                )
            }
            None => None,
        };
        let plant = &mut self.plant;
        let (rec, eng, found, result) = py.detach(|| {
            plant.run_exploration_logged(&mut engine, ticks, &p, record, writer.as_mut())
        });
        let log_error = found.log_error.clone();
        let out = exploration::exploration_to_dict(py, found)?;
        if let Some(w) = writer {
            let summary = py
                .detach(|| w.finish())
                .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))?;
            if let Some(e) = log_error {
                return Err(pyo3::exceptions::PyOSError::new_err(e));
            }
            out.set_item("log", logs::summary_to_dict(py, &summary)?)?;
        }
        if record {
            let dict = recording_to_dict(py, rec)?;
            dict.set_item("engine", exploration::engine_to_dict(py, eng)?)?;
            out.set_item("recording", dict)?;
        }
        match result {
            Ok(()) => Ok(out),
            Err(e) => {
                let err = twin_err(e);
                err.value(py).setattr("recording", out)?;
                Err(err)
            }
        }
    }
}

fn control_to_dict<'py>(py: Python<'py>, ctl: ControlRecording) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let t = ctl.ticks;
    for ((name, k), data) in CONTROL_SIGNALS_F64.iter().zip(ctl.f64s) {
        out.set_item(*name, signal_array(py, data, t, *k)?)?;
    }
    out.set_item("saturated", signal_array(py, ctl.saturated, t, 2)?)?;
    out.set_item("fault", ctl.fault.into_pyarray(py))?;
    out.set_item("mode", ctl.mode.into_pyarray(py))?;
    Ok(out)
}

/// Central-difference derivative of rows sampled every `dt`, with `first` the value one
/// sample before row 0 (the twin's current state); the last row takes a backward difference.
fn differentiate(first: [f64; 2], rows: &[[f64; 2]], dt: f64) -> Vec<[f64; 2]> {
    let n = rows.len();
    (0..n)
        .map(|k| {
            let before = if k == 0 { first } else { rows[k - 1] };
            let (after, span) = if k + 1 < n {
                (rows[k + 1], 2.0 * dt)
            } else {
                (rows[k], dt)
            };
            [(after[0] - before[0]) / span, (after[1] - before[1]) / span]
        })
        .collect()
}

/// The modes of the paper's identified model, eq. (2): natural frequency (rad/s), damping
/// ratio and residue (N m/rad) of each.
#[pyfunction]
fn paper_eq2_modes() -> Vec<(f64, f64, f64)> {
    antenna_core::paper::EQ2_MODES
        .iter()
        .map(|m| {
            (
                m.natural_frequency(),
                m.damping_ratio(),
                m.residue_nm_per_rad,
            )
        })
        .collect()
}

/// Euler-Bernoulli theory for the configured beam, clamped at the base: for the first `modes`
/// modes, (natural frequency rad/s, coupling residue N m/rad, rotational modal inertia kg m^2).
#[pyfunction]
#[pyo3(signature = (config, modes = 3))]
fn beam_theory(config: &Config, modes: usize) -> Vec<(f64, f64, f64)> {
    let beam = config.inner.beam.uniform();
    (1..=modes)
        .map(|k| {
            (
                beam.natural_frequency(k),
                beam.coupling_residue(k),
                beam.rotational_modal_inertia(k),
            )
        })
        .collect()
}

/// A smooth point-to-point move from `start` to `end` in `duration` s, sampled at `times` (s):
/// columns are position, velocity, acceleration, jerk and snap.
#[pyfunction]
fn point_to_point<'py>(
    py: Python<'py>,
    start: f64,
    end: f64,
    duration: f64,
    times: PyArrayLike1<'py, f64, AllowTypeChange>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let m = antenna_core::trajectory::PointToPoint::new(start, end, duration)
        .map_err(|e| InputError::new_err(e.to_string()))?;
    let t = times.as_array();
    let data: Vec<f64> = t
        .iter()
        .flat_map(|&t| {
            let s = m.sample(t);
            [s.position, s.velocity, s.acceleration, s.jerk, s.snap]
        })
        .collect();
    data.into_pyarray(py).reshape([t.len(), 5])
}

#[pymodule]
fn _engine(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Config>()?;
    m.add_class::<Twin>()?;
    m.add_function(wrap_pyfunction!(paper_eq2_modes, m)?)?;
    m.add_function(wrap_pyfunction!(point_to_point, m)?)?;
    m.add_function(wrap_pyfunction!(beam_theory, m)?)?;
    m.add_class::<control::Controller>()?;
    m.add_class::<estimation::BeamPositionEstimator>()?;
    m.add_class::<estimation::ContactDetector>()?;
    m.add_function(wrap_pyfunction!(
        estimation::calibrate_gravity_coefficient,
        m
    )?)?;
    m.add_function(wrap_pyfunction!(control::inner_loop_gains, m)?)?;
    m.add_function(wrap_pyfunction!(control::outer_loop_analysis, m)?)?;
    m.add_function(wrap_pyfunction!(control::open_loop_response, m)?)?;
    m.add_function(wrap_pyfunction!(control::frequency_grid, m)?)?;
    m.add_function(wrap_pyfunction!(control::design_eq7, m)?)?;
    m.add_function(wrap_pyfunction!(control::integer_equivalent, m)?)?;
    m.add_function(wrap_pyfunction!(control::fractional_discretisation, m)?)?;
    m.add_function(wrap_pyfunction!(control::tustin, m)?)?;
    m.add_function(wrap_pyfunction!(control::zoh, m)?)?;
    m.add_function(wrap_pyfunction!(control::joint_move, m)?)?;
    m.add_function(wrap_pyfunction!(exploration::profile, m)?)?;
    m.add_function(wrap_pyfunction!(logs::layouts, m)?)?;
    m.add_function(wrap_pyfunction!(runtime::run_engine, m)?)?;
    m.add_function(wrap_pyfunction!(logs::describe_log, m)?)?;
    m.add_function(wrap_pyfunction!(logs::recover_log, m)?)?;
    m.add_function(wrap_pyfunction!(logs::replay_log, m)?)?;
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add("TwinStopped", m.py().get_type::<TwinStopped>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
