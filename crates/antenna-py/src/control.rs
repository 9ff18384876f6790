//! Bindings of the control system: the controller, the design tool, discretisations and
//! smooth references. Conversions only.

use antenna_core::config::{Config as CoreConfig, ControlMode};
use antenna_core::control::design::{self, LoopReport, OuterLoopPlant};
use antenna_core::control::inner::{DiscreteInnerDesign, InnerLoopGains};
use antenna_core::control::{ControlFault, ControlInput, Controller as CoreController};
use antenna_core::fractional::{Discretisation, FractionalLag, Generating};
use antenna_core::lti::TransferFunction;
use antenna_core::trajectory::{JointMove, ReferenceSample};
use numpy::{IntoPyArray, PyArrayMethods};

use crate::limits::{Array1, Array2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::{self, input};
use crate::limits;
use crate::{Config, from_json};

pub(crate) fn mode_from_str(s: &str) -> PyResult<ControlMode> {
    match s {
        "motor_only" => Ok(ControlMode::MotorOnly),
        "complete" => Ok(ControlMode::Complete),
        "integer" => Ok(ControlMode::Integer),
        other => Err(input(format!(
            "mode must be 'motor_only', 'complete' or 'integer', got {other:?}"
        ))),
    }
}

pub(crate) fn mode_str(m: ControlMode) -> &'static str {
    match m {
        ControlMode::MotorOnly => "motor_only",
        ControlMode::Complete => "complete",
        ControlMode::Integer => "integer",
    }
}

pub(crate) fn fault_str(f: Option<ControlFault>) -> Option<String> {
    f.map(|f| match f {
        ControlFault::NonFiniteInput => "non_finite_input".to_string(),
        ControlFault::ActuatorSaturated { axis } => format!("actuator_saturated_{axis}"),
        ControlFault::NonFiniteOutput => "non_finite_output".to_string(),
    })
}

/// A reference array of shape (ticks, 2, k) with k >= 3 columns (position, velocity,
/// acceleration[, jerk, snap]) per axis.
pub(crate) fn references(a: &Bound<'_, PyAny>) -> PyResult<Vec<[ReferenceSample; 2]>> {
    let bad = || input("reference must be a float array of shape (ticks, 2, k)");
    if let Ok(size) = a.getattr("size").and_then(|s| s.extract::<u128>()) {
        // The contiguous float copy numpy may make, and the samples made of it (80 bytes for
        // each 6 to 10 values).
        limits::sized("reference", size, 8 + 16)?;
    }
    let converted = a
        .py()
        .import("numpy")?
        .call_method1("ascontiguousarray", (a, "float64"))
        .map_err(|_| bad())?;
    let arr: numpy::PyReadonlyArray3<'_, f64> = converted.extract().map_err(|_| bad())?;
    let v = arr.as_array();
    let shape = v.shape();
    if shape[1] != 2 || shape[2] < 3 || shape[2] > 5 {
        return Err(input(format!(
            "reference must have shape (ticks, 2, 3..5): position, velocity, acceleration[, jerk, snap]; got {shape:?}"
        )));
    }
    Ok((0..shape[0])
        .map(|k| {
            [0, 1].map(|i| {
                let c = |j: usize| if j < shape[2] { v[[k, i, j]] } else { 0.0 };
                ReferenceSample {
                    position: c(0),
                    velocity: c(1),
                    acceleration: c(2),
                    jerk: c(3),
                    snap: c(4),
                }
            })
        })
        .collect())
}

/// A motor axis: 0 (azimuth) or 1 (attitude).
fn axis(axis: usize) -> PyResult<usize> {
    if axis > 1 {
        return Err(input(format!(
            "axis must be 0 (azimuth) or 1 (attitude), got {axis}"
        )));
    }
    Ok(axis)
}

fn pair(a: Array1<'_, f64>, name: &str) -> PyResult<[f64; 2]> {
    let v = a.as_array();
    if v.len() != 2 {
        return Err(input(format!("{name} needs 2 values, got {}", v.len())));
    }
    Ok([v[0], v[1]])
}

fn lag_to_dict<'py>(py: Python<'py>, c: &FractionalLag) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("gain", c.gain)?;
    d.set_item("zero_time_constant_s", c.zero_time_constant_s)?;
    d.set_item("pole_time_constant_s", c.pole_time_constant_s)?;
    d.set_item("order", c.order)?;
    Ok(d)
}

fn lag_from_dict(d: Option<&Bound<'_, PyDict>>) -> PyResult<FractionalLag> {
    let Some(d) = d else {
        return Ok(FractionalLag::paper_eq8());
    };
    let get = |k: &str, default: Option<f64>| -> PyResult<f64> {
        match d.get_item(k)? {
            Some(v) => v.extract(),
            None => default.ok_or_else(|| input(format!("controller needs `{k}`"))),
        }
    };
    FractionalLag::new(
        get("gain", None)?,
        get("zero_time_constant_s", Some(0.0))?,
        get("pole_time_constant_s", None)?,
        get("order", None)?,
    )
    .map_err(errors::fractional)
}

fn plant_from(obj: Option<&Bound<'_, PyAny>>) -> PyResult<OuterLoopPlant> {
    match obj {
        None => Ok(OuterLoopPlant::paper()),
        Some(o) => {
            if let Ok(s) = o.extract::<String>() {
                if s == "paper" {
                    return Ok(OuterLoopPlant::paper());
                }
                return Err(input(format!(
                    "plant must be 'paper' or a Config, got {s:?}"
                )));
            }
            if let Ok(d) = o.cast::<PyDict>() {
                return plant_of_modes(d);
            }
            let c: PyRef<'_, Config> = o.extract().map_err(|_| {
                input("plant must be 'paper', a Config or a dict of identified modes")
            })?;
            Ok(OuterLoopPlant::from_config(&c.inner))
        }
    }
}

/// `{"modes": [(omega_n, zeta, residue), ...], "inner_pole_rad_s": p}`: identified modes
/// (an antenna whose modes are not a uniform rod's, a tip mass's, say).
fn plant_of_modes(d: &Bound<'_, PyDict>) -> PyResult<OuterLoopPlant> {
    const WHAT: &str = "plant {\"modes\": [(omega_n_rad_s, damping_ratio, residue), ...], \
                        \"inner_pole_rad_s\": p}";
    for key in d.keys() {
        let k: String = key.extract()?;
        if k != "modes" && k != "inner_pole_rad_s" {
            return Err(input(format!("{WHAT}: unknown key {k:?}")));
        }
    }
    let modes: Vec<(f64, f64, f64)> = d
        .get_item("modes")?
        .ok_or_else(|| input(format!("{WHAT}: `modes` is missing")))?
        .extract()
        .map_err(|_| {
            input(format!(
                "{WHAT}: `modes` must be a list of 3-tuples of floats"
            ))
        })?;
    let inner: f64 = d
        .get_item("inner_pole_rad_s")?
        .ok_or_else(|| input(format!("{WHAT}: `inner_pole_rad_s` is missing")))?
        .extract()?;
    if modes.is_empty() || modes.len() > 12 {
        return Err(input(format!("{WHAT}: 1 to 12 modes, got {}", modes.len())));
    }
    errors::positive("inner_pole_rad_s", inner)?;
    let modes = modes
        .iter()
        .enumerate()
        .map(|(i, &(w, z, r))| {
            if !(w.is_finite() && w > 0.0 && (0.0..1.0).contains(&z) && r.is_finite()) {
                return Err(input(format!(
                    "{WHAT}: mode {i} must have omega_n > 0, zeta in [0, 1) and a finite \
                     residue, got ({w}, {z}, {r})"
                )));
            }
            Ok([w, z, r])
        })
        .collect::<PyResult<Vec<_>>>()?;
    Ok(OuterLoopPlant::from_modes(&modes, inner))
}

fn report_to_dict<'py>(py: Python<'py>, r: &LoopReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let crossovers = PyList::empty(py);
    for c in &r.crossovers {
        let e = PyDict::new(py);
        e.set_item("omega_rad_s", c.omega_rad_s)?;
        e.set_item("phase_margin_deg", c.phase_margin_deg)?;
        crossovers.append(e)?;
    }
    d.set_item("crossovers", crossovers)?;
    d.set_item("spillover_frequency_rad_s", r.spillover_frequency_rad_s)?;
    d.set_item("max_gain_above_spillover", r.max_gain_above_spillover)?;
    d.set_item("spillover_free", r.spillover_free)?;
    d.set_item("min_return_difference", r.min_return_difference)?;
    d.set_item("min_return_difference_rad_s", r.min_return_difference_rad_s)?;
    d.set_item("encirclements", r.encirclements)?;
    d.set_item("stable", r.stable)?;
    let modes = PyList::empty(py);
    for m in &r.closed_loop_modes {
        let e = PyDict::new(py);
        e.set_item("natural_frequency_rad_s", m.natural_frequency_rad_s)?;
        e.set_item("damping_ratio", m.damping_ratio)?;
        e.set_item(
            "pole",
            pyo3::types::PyComplex::from_doubles(py, m.pole.re, m.pole.im),
        )?;
        modes.append(e)?;
    }
    d.set_item("closed_loop_modes", modes)?;
    Ok(d)
}

/// Nanoseconds per tick and the voltages commanded.
type Timings<'py> = (
    Bound<'py, numpy::PyArray1<f64>>,
    Bound<'py, numpy::PyArray2<f64>>,
);

/// The controllers of section 3.2 for both axes.
#[pyclass(module = "antenna._engine")]
pub(crate) struct Controller {
    pub(crate) inner: CoreController,
}

/// A pickled controller (see `pickling`).
pub(crate) fn restore(py: Python<'_>, state: &[u8]) -> PyResult<Py<PyAny>> {
    let inner = crate::pickling::load("Controller", state)?;
    Ok(Py::new(py, Controller { inner })?.into_any())
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (config = None))]
    fn new(config: Option<&Config>) -> PyResult<Self> {
        let c = config.map(|c| c.inner.clone()).unwrap_or_default();
        CoreController::new(&c)
            .map(|inner| Self { inner })
            .map_err(errors::control)
    }

    #[getter]
    fn mode(&self) -> &'static str {
        mode_str(self.inner.mode())
    }

    #[setter]
    fn set_mode(&mut self, mode: &str) -> PyResult<()> {
        self.inner.set_mode(mode_from_str(mode)?);
        Ok(())
    }

    /// The latched fault, or None.
    #[getter]
    fn fault(&self) -> Option<String> {
        fault_str(self.inner.fault())
    }

    #[getter]
    fn tick_s(&self) -> f64 {
        self.inner.tick_s()
    }

    /// Pickles its whole state (filters, latches, mode): the copy goes on as this one would.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<crate::pickling::Reduced<'py>> {
        crate::pickling::reduce(py, "Controller", &self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "Controller(mode={:?}, fault={:?}, tick_s={})",
            self.mode(),
            self.fault(),
            self.tick_s()
        )
    }

    /// Rest at the motor angles `theta` (rad), faults cleared.
    fn start_at(&mut self, theta: Array1<'_, f64>) -> PyResult<()> {
        self.inner.start_at(pair(theta, "theta")?);
        Ok(())
    }

    /// One tick: `reference` of shape (2, k >= 3) per axis (position, velocity,
    /// acceleration[, jerk, snap]), the encoder angles and the coupling torques.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        reference: &Bound<'py, PyAny>,
        encoder_rad: Array1<'py, f64>,
        coupling_torque_nm: Array1<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let np = py.import("numpy")?;
        let r2 = np
            .call_method1("asarray", (reference, "float64"))
            .map_err(|e| errors::for_argument("reference", e))?;
        let shape: Vec<usize> = r2.getattr("shape")?.extract()?;
        if shape.len() != 2 || shape[0] != 2 {
            return Err(input(format!(
                "reference must have shape (2, 3..5): per axis position, velocity, acceleration[, jerk, snap]; got {shape:?}"
            )));
        }
        let r = references(&r2.call_method1("reshape", ((1, 2, -1),))?)?;
        let input = ControlInput {
            reference: r[0],
            encoder_rad: pair(encoder_rad, "encoder_rad")?,
            coupling_torque_nm: pair(coupling_torque_nm, "coupling_torque_nm")?,
        };
        let out = self.inner.step(&input);
        let d = PyDict::new(py);
        d.set_item("voltage_v", out.voltage_v.to_vec().into_pyarray(py))?;
        d.set_item(
            "motor_reference_rad",
            out.motor_reference_rad.to_vec().into_pyarray(py),
        )?;
        d.set_item(
            "torque_error_nm",
            out.torque_error_nm.to_vec().into_pyarray(py),
        )?;
        d.set_item("saturated", out.saturated.to_vec())?;
        d.set_item("fault", fault_str(out.fault))?;
        Ok(d)
    }

    /// R(s) of the complete mode: {gain, zero_time_constant_s, pole_time_constant_s, order}.
    fn fractional_controller<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        lag_to_dict(py, self.inner.fractional_controller())
    }

    /// The integer-order (alpha = 1) equivalent used by the integer mode.
    fn integer_controller<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        lag_to_dict(py, self.inner.integer_controller())
    }

    /// The continuous design of eq. (4) for motor `axis`: a0, a1, a2, b0, b1, h (Table 3),
    /// and the plant's k = K/(nJ), c = v/J.
    fn inner_gains<'py>(&self, py: Python<'py>, axis: usize) -> PyResult<Bound<'py, PyDict>> {
        gains_to_dict(py, self.inner.inner_gains(self::axis(axis)?))
    }

    /// The discrete C1(z), C2(z) the inner loop of `axis` runs: numerators and denominators.
    fn inner_discrete<'py>(&self, py: Python<'py>, axis: usize) -> PyResult<Bound<'py, PyDict>> {
        discrete_to_dict(py, self.inner.inner_design(self::axis(axis)?))
    }

    /// Every coefficient and state the controller steps with (nested dicts and lists).
    fn coefficients<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text =
            serde_json::to_string(&self.inner.coefficients()).map_err(|e| input(e.to_string()))?;
        from_json(py, &text)
    }

    /// The friction compensation's learnt amplitudes (V).
    #[getter]
    fn friction_estimate_v(&self) -> (f64, f64) {
        let f = self.inner.friction_estimate_v();
        (f[0], f[1])
    }

    /// Step through recorded inputs (reference (ticks, 2, 3..5), encoder and coupling torque
    /// (ticks, 2)) and return the nanoseconds of each tick, measured around `step` in Rust, and
    /// the voltages commanded (ticks, 2). Releases the GIL.
    fn time_ticks<'py>(
        &mut self,
        py: Python<'py>,
        reference: &Bound<'py, PyAny>,
        encoder_rad: Array2<'py, f64>,
        coupling_torque_nm: Array2<'py, f64>,
    ) -> PyResult<Timings<'py>> {
        let r = references(reference)?;
        let (e, g) = (encoder_rad.as_array(), coupling_torque_nm.as_array());
        if e.shape() != [r.len(), 2] || g.shape() != [r.len(), 2] {
            return Err(input(
                "encoder_rad and coupling_torque_nm must have shape (ticks, 2) like the reference",
            ));
        }
        let inputs: Vec<ControlInput> = (0..r.len())
            .map(|k| ControlInput {
                reference: r[k],
                encoder_rad: [e[[k, 0]], e[[k, 1]]],
                coupling_torque_nm: [g[[k, 0]], g[[k, 1]]],
            })
            .collect();
        let controller = &mut self.inner;
        let (times, volts) = py.detach(|| {
            let mut times = Vec::with_capacity(inputs.len());
            let mut volts = Vec::with_capacity(2 * inputs.len());
            for input in &inputs {
                let start = std::time::Instant::now();
                let o = controller.step(std::hint::black_box(input));
                let o = std::hint::black_box(o);
                times.push(start.elapsed().as_nanos() as f64);
                volts.extend_from_slice(&o.voltage_v);
            }
            (times, volts)
        });
        let n = times.len();
        Ok((
            times.into_pyarray(py),
            volts.into_pyarray(py).reshape([n, 2])?,
        ))
    }
}

fn gains_to_dict<'py>(py: Python<'py>, g: &InnerLoopGains) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [
        ("a0", g.a0),
        ("a1", g.a1),
        ("a2", g.a2),
        ("b0", g.b0),
        ("b1", g.b1),
        ("h", g.h),
        ("pole_rad_s", g.pole_rad_s),
        ("plant_gain", g.plant_gain),
        ("plant_pole", g.plant_pole),
    ] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

fn discrete_to_dict<'py>(py: Python<'py>, d: &DiscreteInnerDesign) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("c1_num", d.c1.num.clone())?;
    out.set_item("c1_den", d.c1.den.clone())?;
    out.set_item("c2_num", d.c2.num.clone())?;
    out.set_item("c2_den", d.c2.den.clone())?;
    out.set_item("sample_time_s", d.sample_time_s)?;
    Ok(out)
}

/// The inner-loop design of eq. (4) for the configuration's motor `axis` and pole.
#[pyfunction]
#[pyo3(signature = (config, axis))]
pub(crate) fn inner_loop_gains<'py>(
    py: Python<'py>,
    config: &Config,
    axis: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let axis = self::axis(axis)?;
    let c = &config.inner;
    let g = InnerLoopGains::place(c.motors.get(axis), c.control.inner_pole_rad_s)
        .map_err(errors::inner_design)?;
    gains_to_dict(py, &g)
}

/// Loop analysis of L = G M R: crossovers and phase margins, spillover, return difference,
/// encirclements and closed-loop modes. `controller` as from `Controller.fractional_controller`
/// (default eq. 8), `plant` 'paper' (eq. 2) or a Config (its beam's first three modes).
#[pyfunction]
#[pyo3(signature = (controller = None, plant = None))]
pub(crate) fn outer_loop_analysis<'py>(
    py: Python<'py>,
    controller: Option<&Bound<'py, PyDict>>,
    plant: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let c = lag_from_dict(controller)?;
    let p = plant_from(plant)?;
    let r = py.detach(|| design::analyse(&p, &c));
    report_to_dict(py, &r)
}

/// L(j omega) at `omegas` (rad/s): Nyquist and Bode data, complex.
#[pyfunction]
#[pyo3(signature = (omegas, controller = None, plant = None))]
pub(crate) fn open_loop_response<'py>(
    py: Python<'py>,
    omegas: Array1<'py, f64>,
    controller: Option<&Bound<'py, PyDict>>,
    plant: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, numpy::PyArray1<numpy::Complex64>>> {
    let c = lag_from_dict(controller)?;
    let p = plant_from(plant)?;
    limits::sized("omegas", omegas.as_array().len() as u128, 8 + 16)?;
    let w = omegas.as_array().to_vec();
    if w.iter().any(|x| !x.is_finite()) {
        return Err(input("omegas must be finite frequencies"));
    }
    let l: Vec<numpy::Complex64> = design::open_loop_response(&p, &c, &w)
        .into_iter()
        .map(|z| numpy::Complex64::new(z.re, z.im))
        .collect();
    Ok(l.into_pyarray(py))
}

/// A frequency grid that resolves the plant's resonances (rad/s).
#[pyfunction]
#[pyo3(signature = (low, high, points, plant = None))]
pub(crate) fn frequency_grid<'py>(
    py: Python<'py>,
    low: f64,
    high: f64,
    points: usize,
    plant: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    if !(low > 0.0 && high > low && points >= 2) {
        return Err(input("need 0 < low < high and points >= 2"));
    }
    limits::sized("points", points as u128, 8)?;
    let p = plant_from(plant)?;
    Ok(design::frequency_grid(&p, low, high, points).into_pyarray(py))
}

/// Eq. (7) for an order, a phase margin (deg) and a crossover (rad/s) of the first mode.
#[pyfunction]
#[pyo3(signature = (order, phase_margin_deg, crossover_rad_s, plant = None))]
pub(crate) fn design_eq7<'py>(
    py: Python<'py>,
    order: f64,
    phase_margin_deg: f64,
    crossover_rad_s: f64,
    plant: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = plant_from(plant)?;
    errors::finite("order", order)?;
    if !(phase_margin_deg > 0.0 && phase_margin_deg < 180.0) {
        return Err(input(format!(
            "phase_margin_deg must be in (0, 180) degrees, got {phase_margin_deg}"
        )));
    }
    errors::positive("crossover_rad_s", crossover_rad_s)?;
    // What is left is a design no controller of eq. (7) meets: it names the three values.
    let c = design::design_eq7(&p, order, phase_margin_deg, crossover_rad_s).map_err(|e| {
        errors::for_argument(
            "order, phase_margin_deg, crossover_rad_s",
            errors::design(e),
        )
    })?;
    let d = lag_to_dict(py, &c)?;
    if let Some((rho, eta)) = c.eq7_parameters(crossover_rad_s) {
        d.set_item("rho", rho)?;
        d.set_item("eta", eta)?;
    }
    Ok(d)
}

/// The alpha = 1 controller with the same phase margin and crossover of the first mode.
#[pyfunction]
#[pyo3(signature = (controller = None, plant = None))]
pub(crate) fn integer_equivalent<'py>(
    py: Python<'py>,
    controller: Option<&Bound<'py, PyDict>>,
    plant: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let c = lag_from_dict(controller)?;
    let p = plant_from(plant)?;
    let i = design::integer_equivalent(&p, &c).map_err(errors::design)?;
    lag_to_dict(py, &i)
}

fn discretisation(method: &str, memory: usize) -> PyResult<Discretisation> {
    match method {
        "oustaloup" => Ok(Discretisation::OUSTALOUP),
        "grunwald_letnikov" => Ok(Discretisation::GrunwaldLetnikov {
            memory,
            generating: Generating::Tustin,
        }),
        "grunwald_letnikov_backward" => Ok(Discretisation::GrunwaldLetnikov {
            memory,
            generating: Generating::BackwardDifference,
        }),
        other => Err(input(format!(
            "method must be 'oustaloup', 'grunwald_letnikov' or 'grunwald_letnikov_backward', got {other:?}"
        ))),
    }
}

/// A discretisation of the fractional operator: its worst error against the exact operator
/// over [band_low, band_high] rad/s, its multiply-adds per sample, its response and the exact
/// one at `omegas` (complex arrays) when given, and with `time_samples` the median cost of a
/// sample in nanoseconds (100 samples per timing, in Rust).
#[pyfunction]
#[pyo3(signature = (method, controller = None, sample_time_s = 1e-3, memory = 1000, band_low_rad_s = 0.1, band_high_rad_s = 300.0, omegas = None, time_samples = 0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn fractional_discretisation<'py>(
    py: Python<'py>,
    method: &str,
    controller: Option<&Bound<'py, PyDict>>,
    sample_time_s: f64,
    memory: usize,
    band_low_rad_s: f64,
    band_high_rad_s: f64,
    omegas: Option<Array1<'py, f64>>,
    time_samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let c = lag_from_dict(controller)?;
    let m = discretisation(method, memory)?;
    errors::positive("sample_time_s", sample_time_s)?;
    let f = c
        .discretise(m, sample_time_s)
        .map_err(|e| errors::for_argument("controller", errors::fractional(e)))?;
    if !(band_low_rad_s > 0.0 && band_high_rad_s > band_low_rad_s) {
        return Err(input("need 0 < band_low_rad_s < band_high_rad_s"));
    }
    let e = f.error_over_band(band_low_rad_s, band_high_rad_s, 400);
    let d = PyDict::new(py);
    d.set_item("band_low_rad_s", e.band_low_rad_s)?;
    d.set_item("band_high_rad_s", e.band_high_rad_s)?;
    d.set_item("max_magnitude_db", e.max_magnitude_db)?;
    d.set_item("max_phase_deg", e.max_phase_deg)?;
    d.set_item("multiply_adds_per_sample", f.multiply_adds_per_sample())?;
    limits::timed("time_samples", time_samples)?;
    if time_samples > 0 {
        let mut filter = f.clone();
        let ns = py.detach(|| {
            let mut batches: Vec<f64> = (0..time_samples.div_ceil(100))
                .map(|b| {
                    let start = std::time::Instant::now();
                    for k in 0..100 {
                        let u = ((b * 100 + k) as f64 * 0.01).sin();
                        std::hint::black_box(filter.step(std::hint::black_box(u)));
                    }
                    start.elapsed().as_nanos() as f64 / 100.0
                })
                .collect();
            batches.sort_by(f64::total_cmp);
            batches[batches.len() / 2]
        });
        d.set_item("ns_per_sample", ns)?;
    }
    if let Some(w) = omegas {
        limits::sized("omegas", w.as_array().len() as u128, 8 + 2 * 16)?;
        let w = w.as_array().to_vec();
        let to = |z: antenna_core::lti::Complex64| numpy::Complex64::new(z.re, z.im);
        let discrete: Vec<_> = w.iter().map(|&x| to(f.frequency_response(x))).collect();
        let exact: Vec<_> = w.iter().map(|&x| to(c.frequency_response(x))).collect();
        d.set_item("discrete", discrete.into_pyarray(py))?;
        d.set_item("exact", exact.into_pyarray(py))?;
    }
    Ok(d)
}

/// The continuous model num/den to discretise every `sample_time_s`, refused naming the
/// argument at fault.
fn model(num: &[f64], den: &[f64], sample_time_s: f64) -> PyResult<TransferFunction> {
    for (name, c) in [("num", num), ("den", den)] {
        if !c.iter().all(|x| x.is_finite()) {
            return Err(input(format!(
                "{name} must be finite coefficients, got {c:?}"
            )));
        }
    }
    errors::positive("sample_time_s", sample_time_s)?;
    // What is left is the pair: an improper model, a zero denominator.
    TransferFunction::continuous(num, den)
        .map_err(|e| errors::for_argument("num, den", errors::lti(e)))
}

/// Tustin (bilinear) discretisation of num/den (highest power first): (num, den) in z.
#[pyfunction]
#[pyo3(signature = (num, den, sample_time_s, prewarp_rad_s = None))]
pub(crate) fn tustin(
    #[pyo3(from_py_with = crate::limits::coefficients)] num: Vec<f64>,
    #[pyo3(from_py_with = crate::limits::coefficients)] den: Vec<f64>,
    sample_time_s: f64,
    prewarp_rad_s: Option<f64>,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let g = model(&num, &den, sample_time_s)?;
    if let Some(w) = prewarp_rad_s
        && !(w.is_finite() && w > 0.0 && w < std::f64::consts::PI / sample_time_s)
    {
        return Err(input(format!(
            "prewarp_rad_s must be in (0, pi / sample_time_s), got {w}"
        )));
    }
    let d = g
        .tustin(sample_time_s, prewarp_rad_s)
        .map_err(errors::lti)?;
    Ok((d.num, d.den))
}

/// Zero-order-hold discretisation of num/den (highest power first): (num, den) in z.
#[pyfunction]
pub(crate) fn zoh(
    #[pyo3(from_py_with = crate::limits::coefficients)] num: Vec<f64>,
    #[pyo3(from_py_with = crate::limits::coefficients)] den: Vec<f64>,
    sample_time_s: f64,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    // A model that is fine may still not hold over a step this long (its exponential
    // overflows): then the step is at fault.
    let d = model(&num, &den, sample_time_s)?
        .zoh(sample_time_s)
        .map_err(|e| errors::for_argument("sample_time_s", errors::lti(e)))?;
    Ok((d.num, d.den))
}

/// A tip move of both axes from `start` to `end` (rad) in `duration` s from `start_time_s`,
/// sampled at t = k tick_s for k < ticks (the tick of the paper's antenna's configuration
/// unless given): shape (ticks, 2, 5) with position, velocity, acceleration, jerk and snap.
#[pyfunction]
#[pyo3(signature = (start, end, duration, ticks, start_time_s = 0.0, tick_s = None))]
pub(crate) fn joint_move<'py>(
    py: Python<'py>,
    start: Array1<'py, f64>,
    end: Array1<'py, f64>,
    duration: f64,
    ticks: usize,
    start_time_s: f64,
    tick_s: Option<f64>,
) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
    let tick_s = tick_s.unwrap_or_else(|| CoreConfig::default().simulation.tick_s);
    errors::positive("tick_s", tick_s)?;
    errors::positive("duration", duration)?;
    errors::finite("start_time_s", start_time_s)?;
    // A sensor's NaN is the controller's to fault on; a move's end points must be numbers.
    let finite_pair = |a, name: &str| {
        let p = pair(a, name)?;
        match p.iter().all(|x| x.is_finite()) {
            true => Ok(p),
            false => Err(input(format!("{name} must be 2 finite angles, got {p:?}"))),
        }
    };
    let mv = JointMove::new(
        finite_pair(start, "start")?,
        finite_pair(end, "end")?,
        duration,
        start_time_s,
    )
    .map_err(|e| errors::for_argument("start, end", errors::trajectory(e)))?;
    // The samples, then the array made of them.
    limits::sized("ticks", ticks as u128, 2 * 80)?;
    let data: Vec<f64> = mv
        .references(ticks, tick_s)
        .iter()
        .flat_map(|r| {
            r.iter()
                .flat_map(|s| [s.position, s.velocity, s.acceleration, s.jerk, s.snap])
                .collect::<Vec<_>>()
        })
        .collect();
    data.into_pyarray(py).reshape([ticks, 2, 5])
}

/// The bring-up experiment `kind` ("identify" or "free_moves") of `config`: its reference, the
/// control mode it runs in from tick 0, and its segments, as `antenna run --experiment KIND`
/// follows them on the robot.
#[pyfunction]
pub(crate) fn experiment<'py>(
    py: Python<'py>,
    config: &Config,
    kind: &str,
) -> PyResult<Bound<'py, PyDict>> {
    use antenna_core::experiments::{Experiment, ExperimentError, ExperimentKind};
    let kind: ExperimentKind = kind.parse().map_err(|e| input(format!("{e}")))?;
    let e = py
        .detach(|| Experiment::new(kind, &config.inner))
        .map_err(|e| match e {
            ExperimentError::Config(c) => errors::config(c),
            too_long => input(too_long.to_string()),
        })?;
    let ticks = e.reference.len();
    let data: Vec<f64> = e
        .reference
        .iter()
        .flat_map(|r| {
            r.iter()
                .flat_map(|s| [s.position, s.velocity, s.acceleration, s.jerk, s.snap])
        })
        .collect();
    let d = PyDict::new(py);
    d.set_item("kind", kind.name())?;
    d.set_item("reference", data.into_pyarray(py).reshape([ticks, 2, 5])?)?;
    d.set_item("mode", mode_str(e.mode))?;
    d.set_item("config", Config { inner: e.config })?;
    let segments = PyList::empty(py);
    for s in &e.segments {
        let x = PyDict::new(py);
        x.set_item("name", s.kind.name())?;
        x.set_item("axis", s.axis)?;
        x.set_item("start_tick", s.start_tick)?;
        x.set_item("end_tick", s.end_tick)?;
        segments.append(x)?;
    }
    d.set_item("segments", segments)?;
    Ok(d)
}
