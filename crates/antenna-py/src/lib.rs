//! PyO3 bindings: conversions and error mapping only. Every number is computed by
//! `antenna-core`, `antenna-twin` and `antenna-hw`; every run goes through the session and the
//! runner of `antenna-hw`, as on the robot.

mod control;
mod errors;
mod estimation;
mod exploration;
mod limits;
mod logs;
mod pickling;
mod run;

use std::borrow::Cow;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use antenna_core::config::{Config as CoreConfig, ControlMode, ObjectConfig};
use antenna_core::engine::Engine as CoreEngine;
use antenna_core::hardware::HardwareError;
use antenna_hw::runtime::SafetyFault;
use antenna_hw::session::{self, Drive, Settings};
use antenna_twin::{
    Batch, Plant, Recording, SIGNALS_BOOL, SIGNALS_F64, SIGNALS_I64, Signals, TruthRecorder,
};
use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use errors::{Class, input};
use limits::{Array1, Array2};

/// Convert plain Python data (dicts, lists, numbers, strings) to JSON, refusing non-finite
/// numbers with the dotted key that holds them (JSON itself has no NaN to carry them), and
/// data nested deeper than [`limits::MAX_DEPTH`] (a recursive dict, say) before the stack
/// overflows.
fn to_value(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<serde_json::Value> {
    to_value_at(obj, path, 0)
}

fn to_value_at(obj: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<serde_json::Value> {
    use pyo3::types::{PyBool, PyFloat, PyInt, PyList, PyString, PyTuple};
    if depth > limits::MAX_DEPTH {
        return Err(errors::config_at(
            path,
            format!(
                "nested deeper than {} levels (a dict that holds itself?)",
                limits::MAX_DEPTH
            ),
        ));
    }
    if obj.is_none() {
        Ok(serde_json::Value::Null)
    } else if let Ok(b) = obj.cast::<PyBool>() {
        Ok(serde_json::Value::Bool(b.is_true()))
    } else if obj.is_instance_of::<PyInt>() {
        if let Ok(v) = obj.extract::<i64>() {
            Ok(serde_json::Value::from(v))
        } else if let Ok(v) = obj.extract::<u64>() {
            Ok(serde_json::Value::from(v))
        } else {
            Err(errors::config_at(
                path,
                format!("{} is out of range for any key", obj.repr()?),
            ))
        }
    } else if obj.is_instance_of::<PyFloat>() {
        let v: f64 = obj.extract()?;
        serde_json::Number::from_f64(v)
            .map(serde_json::Value::Number)
            .ok_or_else(|| errors::config_at(path, format!("must be a finite number, got {v}")))
    } else if let Ok(s) = obj.cast::<PyString>() {
        Ok(serde_json::Value::String(s.to_str()?.to_owned()))
    } else if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = serde_json::Map::new();
        // Over a copy of its items: code the conversion calls (a `__float__`) may change it.
        for (k, v) in d
            .items()
            .iter()
            .map(|kv| kv.extract::<(Bound<'_, PyAny>, Bound<'_, PyAny>)>())
            .collect::<PyResult<Vec<_>>>()?
        {
            let key: String = k
                .extract()
                .map_err(|_| errors::config_at(path, "keys must be strings"))?;
            let child = if path.is_empty() {
                key.clone()
            } else {
                format!("{path}.{key}")
            };
            map.insert(key, to_value_at(&v, &child, depth + 1)?);
        }
        Ok(serde_json::Value::Object(map))
    } else if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        values(path, obj.len()?)?;
        let mut out = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            out.push(to_value_at(&item?, &format!("{path}[{i}]"), depth + 1)?);
        }
        Ok(serde_json::Value::Array(out))
    } else if obj.hasattr("tolist")? {
        // A numpy array or scalar: its plain Python value (lists of floats, a float).
        if let Ok(size) = obj.getattr("size").and_then(|s| s.extract::<usize>()) {
            values(path, size)?;
        }
        to_value_at(&obj.call_method0("tolist")?, path, depth + 1)
    } else if obj.hasattr("__float__")? && !obj.is_instance_of::<PyString>() {
        let Ok(v) = obj.extract::<f64>() else {
            return Err(errors::config_at(
                path,
                format!("not a number: {}", obj.repr()?),
            ));
        };
        to_value_at(&PyFloat::new(obj.py(), v).into_any(), path, depth)
    } else {
        Err(errors::config_at(
            path,
            format!("unsupported value {}", obj.repr()?),
        ))
    }
}

/// A list of `len` values at `path`, refused when it is longer than any key holds.
fn values(path: &str, len: usize) -> PyResult<()> {
    if len > limits::MAX_CONFIG_VALUES {
        return Err(errors::config_at(
            path,
            format!(
                "{len} values; no key holds more than {}",
                limits::MAX_CONFIG_VALUES
            ),
        ));
    }
    Ok(())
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

    /// The laboratory profile (`config/paper-lab.toml`): the paper's antenna with the bench's
    /// physics that the ideal twin (the default, the paper's finite-element model) leaves out.
    #[staticmethod]
    fn paper_lab() -> Self {
        Self {
            inner: CoreConfig::paper_lab(),
        }
    }

    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        CoreConfig::from_toml_str(text)
            .map(|inner| Self { inner })
            .map_err(errors::config)
    }

    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let text = antenna_hw::files::read_config_text(&path)
            .map_err(|e| errors::new_err(Class::Storage, e.to_string()))?;
        Self::from_toml(&text)
    }

    #[staticmethod]
    fn from_dict(data: &Bound<'_, PyDict>) -> PyResult<Self> {
        CoreConfig::from_value(to_value(data.as_any(), "")?)
            .map(|inner| Self { inner })
            .map_err(errors::config)
    }

    /// The control period (s): the tick of every run.
    #[getter]
    fn tick_s(&self) -> f64 {
        self.inner.simulation.tick_s
    }

    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.inner.to_json_string())
    }

    /// A copy with `overrides` (a nested dict, e.g. {"beam": {"length_m": 0.5}}) merged in.
    fn updated(&self, overrides: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut base = serde_json::to_value(&self.inner).expect("a Config always serialises");
        let patch = to_value(overrides.as_any(), "")?;
        merge(&mut base, patch);
        CoreConfig::from_value(base)
            .map(|inner| Self { inner })
            .map_err(errors::config)
    }

    /// Pickles as its TOML, which reads back as the same configuration, to the bit.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let load = py.get_type::<Config>().getattr("from_toml")?;
        Ok((load, (self.to_toml(),)))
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
    as_recording(out)
}

/// `signals` as an `antenna.recording.Recording`: a dict that prints its shapes and becomes a
/// pandas table (the class is Python's: it is presentation, and pandas is an optional extra).
pub(crate) fn as_recording(signals: Bound<'_, PyDict>) -> PyResult<Bound<'_, PyDict>> {
    let py = signals.py();
    let class = py.import("antenna.recording")?.getattr("Recording")?;
    Ok(class.call1((signals,))?.cast_into::<PyDict>()?)
}

/// The recording as a dict, or the run's error carrying the recording of the ticks before it.
/// `rows`: the arguments the batch's rows came from, which a bad row's error notes.
fn finish_run<'py>(
    py: Python<'py>,
    (rec, result): (Recording, Result<(), antenna_twin::TwinError>),
    rows: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let bad_row = matches!(&result, Err(e) if errors::twin_class(e) == Class::Input);
    dict_or_stopped(py, recording_to_dict(py, rec)?, result).map_err(|e| {
        if bad_row {
            errors::for_argument(rows, e)
        } else {
            e
        }
    })
}

/// `dict` when the run went through, else the run's error carrying `dict` as its recording.
fn dict_or_stopped<'py>(
    py: Python<'py>,
    dict: Bound<'py, PyDict>,
    result: Result<(), antenna_twin::TwinError>,
) -> PyResult<Bound<'py, PyDict>> {
    match result {
        Ok(()) => Ok(dict),
        Err(e) => {
            let err = errors::twin(e);
            err.value(py).setattr("recording", dict)?;
            Err(err)
        }
    }
}

/// The rows of a (ticks, 2) array: borrowed from numpy when the array is C-contiguous (no
/// copy, no fresh memory: a long run would otherwise spend a tenth of its time on it), else
/// copied.
fn rows2<'a>(
    a: &'a Array2<'_, f64>,
    name: &str,
    like_theta: Option<usize>,
) -> PyResult<Cow<'a, [[f64; 2]]>> {
    let v = a.as_array();
    if v.ncols() != 2 || like_theta.is_some_and(|t| t != v.nrows()) {
        let ticks = like_theta.map_or("ticks".into(), |t| format!("{t}, as theta"));
        return Err(input(format!(
            "{name} must have shape ({ticks}, 2), got {:?}",
            v.shape()
        )));
    }
    Ok(match a.as_slice() {
        Ok(flat) => Cow::Borrowed(bytemuck::cast_slice::<f64, [f64; 2]>(flat)),
        Err(_) => {
            limits::sized(name, v.nrows() as u128, 16)?;
            Cow::Owned(v.rows().into_iter().map(|r| [r[0], r[1]]).collect())
        }
    })
}

/// The signals a run keeps: all, or the named ones (an unknown name is an InputError).
fn signals(names: Option<Vec<String>>) -> PyResult<Signals> {
    match names {
        None => Ok(Signals::all()),
        Some(names) => Signals::only(&names).map_err(errors::twin),
    }
}

fn points(a: Option<Array1<'_, f64>>) -> PyResult<Vec<f64>> {
    if let Some(a) = &a {
        limits::sized("points", a.as_array().len() as u128, 8)?;
    }
    let p: Vec<f64> = a.map(|a| a.as_array().to_vec()).unwrap_or_default();
    if p.iter().any(|x| !x.is_finite()) {
        return Err(input("points must be finite arc lengths"));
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
            .map_err(errors::twin)
    }

    #[getter]
    fn config(&self) -> Config {
        Config {
            inner: self.plant.config().clone(),
        }
    }

    /// Pickles its whole state: the unpickled twin goes on bit for bit as this one would.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<pickling::Reduced<'py>> {
        pickling::reduce(py, "Twin", &self.plant)
    }

    fn __repr__(&self) -> String {
        let c = self.plant.config();
        format!(
            "Twin(plant={:?}, elements={}, objects={}, tick={}, time_s={:.3})",
            c.simulation.plant,
            c.simulation.elements,
            c.objects.len(),
            self.plant.truth().tick,
            self.plant.truth().time_s
        )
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
        let obj = ObjectConfig::from_value(to_value(object.as_any(), "object")?, "object")
            .map_err(errors::config)?;
        self.plant.add_object(obj).map_err(errors::twin)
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
        voltages: Array2<'py, f64>,
        points: Option<Array1<'py, f64>>,
        #[pyo3(from_py_with = limits::optional_names)] signals: Option<Vec<String>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let v = rows2(&voltages, "voltages", None)?;
        let p = self::points(points)?;
        let signals = self::signals(signals)?;
        record_size("voltages", v.len() as u64, &signals, p.len())?;
        let plant = &mut self.plant;
        let outcome = py.detach(|| plant.run(Batch::Voltages(&v), &p, signals));
        finish_run(py, outcome, "voltages")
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
        theta: Array2<'py, f64>,
        rate: Option<Array2<'py, f64>>,
        accel: Option<Array2<'py, f64>>,
        points: Option<Array1<'py, f64>>,
        #[pyo3(from_py_with = limits::optional_names)] signals: Option<Vec<String>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let th = rows2(&theta, "theta", None)?;
        let t = th.len();
        // The derivatives this makes when they are not given.
        limits::sized("theta", t as u128, 32)?;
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
        record_size("theta", t as u64, &signals, p.len())?;
        let plant = &mut self.plant;
        let batch = Batch::Prescribed {
            theta: &th,
            rate: &rate,
            accel: &accel,
        };
        let outcome = py.detach(|| plant.run(batch, &p, signals));
        finish_run(py, outcome, "theta, rate, accel")
    }

    /// World position of the point at arc length `s` (m, clamped to the beam).
    fn point_position<'py>(
        &self,
        py: Python<'py>,
        s: f64,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let s = errors::finite("s", s)?;
        let p = self
            .plant
            .point_position(s)
            .map_err(|e| errors::for_argument("s", errors::twin(e)))?;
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
            return Err(input(format!("n must be at least 2 points, got {n}")));
        }
        limits::sized("n", n as u128, 24)?;
        let l = self.plant.config().beam.length_m;
        let mut data = Vec::with_capacity(3 * n);
        for i in 0..n {
            data.extend(
                self.plant
                    .point_position(l * i as f64 / (n - 1) as f64)
                    .map_err(errors::twin)?,
            );
        }
        data.into_pyarray(py).reshape([n, 3])
    }

    /// Impose a deflection (plane 0: azimuth, 1: attitude) in the model's coordinates.
    fn set_deflection(
        &mut self,
        plane: usize,
        q: Array1<'_, f64>,
        qd: Array1<'_, f64>,
    ) -> PyResult<()> {
        let plane = errors::plane(plane)?;
        let n = self.plant.dofs_per_plane();
        for (name, a) in [("q", &q), ("qd", &qd)] {
            let a = a.as_array();
            if a.len() != n || !a.iter().all(|x| x.is_finite()) {
                return Err(input(format!(
                    "{name} must be {n} finite coordinates (dofs_per_plane), got {} values",
                    a.len()
                )));
            }
        }
        let (q, qd) = (q.as_array().to_vec(), qd.as_array().to_vec());
        self.plant
            .set_deflection(plane, &q, &qd)
            .map_err(errors::twin)
    }

    /// Model coordinates of the static deflection under a transverse tip force (N).
    fn tip_load_deflection<'py>(
        &self,
        py: Python<'py>,
        plane: usize,
        force_n: f64,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let (plane, force_n) = (errors::plane(plane)?, errors::finite("force_n", force_n)?);
        let q = self
            .plant
            .tip_load_deflection(plane, force_n)
            .map_err(errors::twin)?;
        Ok(q.into_pyarray(py))
    }

    /// Kinetic plus elastic energy of the deflection (J).
    fn deflection_energy(&self) -> f64 {
        self.plant.deflection_energy()
    }

    /// Strike the beam: a transverse impulse (N s) at `arc_length_m` in `plane` (0 azimuth,
    /// 1 attitude), taken with the base held; the motors are left at rest.
    fn apply_impulse(&mut self, plane: usize, arc_length_m: f64, impulse_n_s: f64) -> PyResult<()> {
        let plane = errors::plane(plane)?;
        let impulse_n_s = errors::finite("impulse_n_s", impulse_n_s)?;
        let arc_length_m = errors::finite("arc_length_m", arc_length_m)?;
        // What is left to refuse is where the impulse is.
        self.plant
            .apply_impulse(plane, arc_length_m, impulse_n_s)
            .map_err(|e| errors::for_argument("arc_length_m", errors::twin(e)))
    }

    /// Run the engine on the twin, tick by tick, through the robot's runner on a simulated
    /// clock (deterministic: a seed gives the same states bit for bit, whoever starts the run).
    /// What drives the engine: a `reference` to follow (shape (ticks, 2, 3..5): per axis the
    /// tip angle phi* and its derivatives; jerk and snap are not used), with `mode_switches`
    /// (a list of (tick, mode), the mode switched before that tick); or the exploration task
    /// (`explore`, until it ends); or neither: the engine holds still for `seconds`.
    /// `seconds` also bounds the other two (default: the reference's length; 600 s for a
    /// task). `engine` carries the engine from one run to the next (default: a new holding
    /// engine of the twin's configuration). `truth` names the twin's signals recorded beside
    /// the states (default: every signal no sensor sees; `[]` for none) and `points` the arc
    /// lengths whose world positions are recorded. `log` writes the run to an MCAP file as the
    /// robot's recorder would, `bag` as a rosbag2 directory (`metadata.yaml` and the MCAP file,
    /// without the JSON events; not both); `prefix` publishes it on iceoryx2; `foxglove`
    /// ("ADDR:PORT" or a port) serves the live view in Foxglove for the run's length. Releases
    /// the GIL.
    #[pyo3(signature = (seconds = None, *, engine = None, reference = None, mode_switches = None, explore = false, points = None, truth = None, log = None, prefix = None, bag = None, foxglove = None))]
    #[allow(clippy::too_many_arguments)]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        seconds: Option<f64>,
        engine: Option<PyRefMut<'py, run::Engine>>,
        reference: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = limits::mode_switches)] mode_switches: Option<Vec<(u64, String)>>,
        explore: bool,
        points: Option<Array1<'py, f64>>,
        #[pyo3(from_py_with = limits::optional_names)] truth: Option<Vec<String>>,
        log: Option<PathBuf>,
        prefix: Option<String>,
        bag: Option<PathBuf>,
        foxglove: Option<String>,
    ) -> PyResult<run::Run> {
        if log.is_some() && bag.is_some() {
            return Err(input("a run writes a log or a bag, not both"));
        }
        let foxglove = foxglove
            .map(|a| antenna_hw::telemetry::foxglove::parse_addr(&a))
            .transpose()
            .map_err(|e| errors::for_argument("foxglove", input(e)))?;
        let tick_s = self.plant.config().simulation.tick_s;
        if let Some(s) = seconds
            && !(s.is_finite() && s > 0.0 && s <= MAX_RUN_S)
        {
            return Err(input(format!(
                "seconds must be in (0, {MAX_RUN_S}], got {s}"
            )));
        }
        let reference = reference.map(control::references).transpose()?;
        let switches = mode_switches
            .unwrap_or_default()
            .into_iter()
            .map(|(t, m)| control::mode_from_str(&m).map(|m| (t, m)))
            .collect::<PyResult<Vec<(u64, ControlMode)>>>()?;
        if reference.is_none() && !switches.is_empty() {
            return Err(input("mode_switches need a reference to follow"));
        }
        let ticks = match (seconds, &reference, explore) {
            (_, Some(_), true) => {
                return Err(input("a run follows a reference or explores, not both"));
            }
            (Some(s), _, _) => (s / tick_s).round().max(1.0) as u64,
            (None, Some(r), _) => r.len() as u64,
            (None, None, true) => (DEFAULT_TASK_S / tick_s).round() as u64,
            (None, None, false) => {
                return Err(input("a run that holds still needs `seconds`"));
            }
        };
        let signals = match truth {
            None => Signals::truth(),
            Some(names) => Signals::only(&names).map_err(errors::twin)?,
        };
        let points = self::points(points)?;
        let argument = if seconds.is_some() {
            "seconds"
        } else if reference.is_some() {
            "reference"
        } else {
            "explore"
        };
        record_size(argument, ticks, &signals, points.len())?;
        let mut own;
        let mut given;
        let (core, config) = match engine {
            Some(e) => {
                given = e;
                let config = given.config.clone();
                (&mut given.inner, config)
            }
            None => {
                let config = self.plant.config().clone();
                own = CoreEngine::holding(&config).map_err(errors::engine)?;
                (&mut own, config)
            }
        };
        let drive = match &reference {
            Some(r) => Drive::Follow {
                reference: r,
                mode_switches: &switches,
            },
            None if explore => Drive::Explore,
            None => Drive::Hold,
        };
        let settings = Settings {
            max_ticks: Some(ticks),
            publish: prefix.as_deref(),
            log_as_bag: bag.is_some(),
            log: log.or(bag),
            foxglove,
            ..Settings::simulated(&config)
        };
        let plant = &mut self.plant;
        let done = py.detach(|| {
            let mut twin = TruthRecorder::new(plant, &points, signals, ticks as usize)?;
            let outcome = session::run_telling_truth(
                &mut twin,
                core,
                drive,
                &settings,
                &AtomicBool::new(false),
                (),
            );
            Ok::<_, RunFailure>((outcome, twin.finish()))
        });
        let (outcome, truth) = done.map_err(|e| match e {
            RunFailure::Twin(t) => errors::twin(t),
        })?;
        let outcome = outcome.map_err(errors::session)?;
        // A twin that stopped itself is an exception, as in an open-loop run; the run's other
        // faults (a safety cut, the controller's) are states, in its report, as on the robot.
        let stopped = match &outcome.report.fault {
            Some(SafetyFault::Hardware(h @ HardwareError::Diverged { .. })) => {
                Some(errors::hardware(*h))
            }
            _ => None,
        };
        let log_failed = match &outcome.log {
            Some(Err(e)) => Some(errors::new_err(errors::session_class(e), e.to_string())),
            _ => None,
        };
        let run = run::run_of(py, outcome, Some(truth), core)?;
        match stopped.or(log_failed) {
            None => Ok(run),
            Some(err) => {
                err.value(py).setattr("run", Py::new(py, run)?)?;
                Err(err)
            }
        }
    }
}

/// The longest run one call takes (s of simulated time).
const MAX_RUN_S: f64 = 86_400.0;
/// A task's run ends after this long unless `seconds` says otherwise (s).
const DEFAULT_TASK_S: f64 = 600.0;
/// Refuse a run of `ticks` (set by `argument`) whose record would not fit in memory, before
/// anything runs.
fn record_size(argument: &str, ticks: u64, signals: &Signals, points: usize) -> PyResult<()> {
    let per_tick = antenna_hw::protocol::state::AntennaState::SIZE as u128
        + signals.bytes_per_tick() as u128
        + 24 * points as u128;
    // The record grows with the ticks and with the points: the error names both.
    let what = if points > 0 {
        format!("{argument} ({ticks} ticks) with points ({points})")
    } else {
        format!("{argument} ({ticks} ticks)")
    };
    limits::sized(&what, ticks as u128, per_tick).map(|_| ())
}

/// What can stop a run before it starts, inside the released GIL.
enum RunFailure {
    Twin(antenna_twin::TwinError),
}

impl From<antenna_twin::TwinError> for RunFailure {
    fn from(e: antenna_twin::TwinError) -> Self {
        RunFailure::Twin(e)
    }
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

/// The coupling torques Gamma_1, Gamma_2 (N m, signed as `antenna_core::frames`) of sensor
/// torques about X', Y', Z' (shape (n, 3) or (3,)), as the engine reads them.
#[pyfunction]
fn coupling_torques<'py>(
    py: Python<'py>,
    torque_nm: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    if let Ok(size) = torque_nm.getattr("size").and_then(|s| s.extract::<u128>()) {
        // The float copy numpy may make, and the result.
        limits::sized("torque_nm", size, 8 + 8)?;
    }
    let a = np
        .call_method1("asarray", (torque_nm, "float64"))
        .map_err(|e| errors::for_argument("torque_nm", e))?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    // A reshape alone would take (3, 2) for two rows of three: the shape itself must say so.
    let single = shape.len() == 1;
    if !matches!(shape.as_slice(), [3] | [_, 3]) {
        return Err(input(format!(
            "torque_nm must have shape (n, 3) or (3,), got {shape:?}"
        )));
    }
    let rows: numpy::PyReadonlyArray2<'_, f64> = a
        .call_method1("reshape", ((-1i64, 3i64),))
        .map_err(|_| input("torque_nm must have shape (n, 3) or (3,)"))?
        .extract()
        .map_err(|_| input("torque_nm must have shape (n, 3) or (3,)"))?;
    let v = rows.as_array();
    let mut out = Vec::with_capacity(2 * v.nrows());
    for r in v.rows() {
        out.extend(antenna_core::frames::coupling_torques(&[r[0], r[1], r[2]]));
    }
    let n = v.nrows();
    let arr = out.into_pyarray(py).reshape([n, 2])?.into_any();
    if single { arr.get_item(0) } else { Ok(arr) }
}

/// World vectors (shape (n, 3)) in the rotated frame X', Y', Z' of the motor angles (shape
/// (n, 2): azimuth, attitude), as `antenna_core::frames` turns them.
#[pyfunction]
fn world_to_rotated<'py>(
    py: Python<'py>,
    theta_rad: Array2<'py, f64>,
    world: Array2<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let (theta, world) = (theta_rad.as_array(), world.as_array());
    if theta.ncols() != 2 || world.ncols() != 3 || theta.nrows() != world.nrows() {
        return Err(input(format!(
            "theta_rad must have shape (n, 2) and world (n, 3), got {:?} and {:?}",
            theta.shape(),
            world.shape()
        )));
    }
    limits::sized("world", world.nrows() as u128, 24)?;
    let mut out = Vec::with_capacity(3 * world.nrows());
    for (t, w) in theta.rows().into_iter().zip(world.rows()) {
        let r = antenna_core::frames::rotated_to_world(t[0], t[1]);
        let local = r.transpose() * nalgebra::Vector3::new(w[0], w[1], w[2]);
        out.extend([local.x, local.y, local.z]);
    }
    out.into_pyarray(py).reshape([world.nrows(), 3])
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

/// Euler-Bernoulli theory for the configured beam, clamped at the base, with its tip mass: for
/// the first `modes` modes, (natural frequency rad/s, coupling residue N m/rad, rotational
/// modal inertia kg m^2).
#[pyfunction]
#[pyo3(signature = (config, modes = 3))]
fn beam_theory(config: &Config, modes: usize) -> PyResult<Vec<(f64, f64, f64)>> {
    limits::sized("modes", modes as u128, 24)?;
    let beam = config.inner.beam.with_tip_mass();
    Ok((1..=modes)
        .map(|k| {
            (
                beam.natural_frequency(k),
                beam.coupling_residue(k),
                beam.rotational_modal_inertia(k),
            )
        })
        .collect())
}

/// A smooth point-to-point move from `start` to `end` in `duration` s, sampled at `times` (s):
/// columns are position, velocity, acceleration, jerk and snap.
#[pyfunction]
fn point_to_point<'py>(
    py: Python<'py>,
    start: f64,
    end: f64,
    duration: f64,
    times: Array1<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let m = antenna_core::trajectory::PointToPoint::new(start, end, duration)
        .map_err(errors::trajectory)?;
    let t = times.as_array();
    limits::sized("times", t.len() as u128, 40)?;
    let data: Vec<f64> = t
        .iter()
        .flat_map(|&t| {
            let s = m.sample(t);
            [s.position, s.velocity, s.acceleration, s.jerk, s.snap]
        })
        .collect();
    data.into_pyarray(py).reshape([t.len(), 5])
}

/// The value a `__reduce__` pickled: see `pickling`.
#[pyfunction]
fn _restore(py: Python<'_>, kind: &str, state: &[u8]) -> PyResult<Py<PyAny>> {
    match kind {
        "Twin" => {
            let plant = pickling::load(kind, state)?;
            Ok(Py::new(py, Twin { plant })?.into_any())
        }
        "Controller" => control::restore(py, state),
        _ => estimation::restore(py, kind, state),
    }
}

#[pymodule]
fn _engine(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Config>()?;
    m.add_class::<Twin>()?;
    m.add_function(wrap_pyfunction!(_restore, m)?)?;
    m.add_function(wrap_pyfunction!(paper_eq2_modes, m)?)?;
    m.add_function(wrap_pyfunction!(point_to_point, m)?)?;
    m.add_function(wrap_pyfunction!(beam_theory, m)?)?;
    m.add_class::<control::Controller>()?;
    m.add_class::<estimation::BeamPositionEstimator>()?;
    m.add_class::<estimation::ContactDetector>()?;
    m.add_class::<estimation::BeamObserver>()?;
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
    m.add_function(wrap_pyfunction!(control::experiment, m)?)?;
    m.add_function(wrap_pyfunction!(exploration::profile, m)?)?;
    m.add_function(wrap_pyfunction!(logs::layouts, m)?)?;
    m.add_function(wrap_pyfunction!(logs::describe_log, m)?)?;
    m.add_function(wrap_pyfunction!(logs::log_contents, m)?)?;
    m.add_function(wrap_pyfunction!(logs::recover_log, m)?)?;
    m.add_function(wrap_pyfunction!(logs::replay_log, m)?)?;
    m.add_function(wrap_pyfunction!(logs::scene_messages, m)?)?;
    m.add_class::<run::Engine>()?;
    m.add_class::<run::Run>()?;
    m.add_function(wrap_pyfunction!(run::state_layout_dtype, m)?)?;
    m.add_function(wrap_pyfunction!(coupling_torques, m)?)?;
    m.add_function(wrap_pyfunction!(world_to_rotated, m)?)?;
    errors::add_to(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
