//! Bindings of the estimators. Conversions only.

use antenna_core::estimation::position::{BeamPositionEstimator as Core, DeflectionModel};
use antenna_twin::calibration;
use numpy::{IntoPyArray, PyArrayMethods};

use crate::limits::{Array1, Array2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::Config;
use crate::errors::{self, input};

/// mu of eq. (13), fitted against the twin of `config` resting under gravity at several
/// attitudes (the paper fitted it against its finite-element model).
#[pyfunction]
pub(crate) fn calibrate_gravity_coefficient(config: &Config) -> PyResult<f64> {
    calibration::gravity_coefficient(&config.inner).map_err(errors::twin)
}

/// The beam position estimator of eqs. (14)/(19), or the lumped-mass one of eq. (20).
#[pyclass(module = "antenna._engine", frozen)]
pub(crate) struct BeamPositionEstimator {
    inner: Core,
}

#[pymethods]
impl BeamPositionEstimator {
    /// `model` is "first_mode" (eq. 19) or "lumped" (eq. 20); `gravity_coefficient` is mu of
    /// eq. (13), calibrated on the twin of `config` when omitted.
    #[new]
    #[pyo3(signature = (config = None, model = "first_mode", gravity_coefficient = None))]
    fn new(
        config: Option<&Config>,
        model: &str,
        gravity_coefficient: Option<f64>,
    ) -> PyResult<Self> {
        let c = config.map(|c| c.inner.clone()).unwrap_or_default();
        let model = match model {
            "first_mode" => DeflectionModel::FirstMode,
            "lumped" => DeflectionModel::LumpedTip,
            other => {
                return Err(input(format!(
                    "model must be 'first_mode' or 'lumped', got {other:?}"
                )));
            }
        };
        let mu = match gravity_coefficient {
            Some(mu) => errors::finite("gravity_coefficient", mu)?,
            None if model == DeflectionModel::FirstMode => {
                calibration::gravity_coefficient(&c).map_err(errors::twin)?
            }
            None => 0.0,
        };
        Core::new(&c.beam, model, mu)
            .map(|inner| Self { inner })
            .map_err(errors::estimator)
    }

    #[getter]
    fn gravity_coefficient(&self) -> f64 {
        self.inner.gravity_coefficient()
    }

    /// Pickles its whole state: the copy goes on as this one would.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<crate::pickling::Reduced<'py>> {
        crate::pickling::reduce(py, "BeamPositionEstimator", &self.inner)
    }

    fn __repr__(&self) -> String {
        let model = match self.inner.model() {
            DeflectionModel::FirstMode => "first_mode",
            DeflectionModel::LumpedTip => "lumped",
        };
        format!(
            "BeamPositionEstimator(model={model:?}, gravity_coefficient={})",
            self.inner.gravity_coefficient()
        )
    }

    /// c(x): deflection per N m of coupling torque at arc length x (m/(N m)).
    fn coefficient(&self, x: f64) -> f64 {
        self.inner.coefficient(x)
    }

    /// (c(x), gravity correction at x for theta2 = 0): w1 = -c Gamma_1,
    /// w2 = -c Gamma_2 + correction cos(theta2).
    fn deflection_terms(&self, x: f64) -> (f64, f64) {
        self.inner.deflection_terms(x)
    }

    /// (phi(x) = c(x)/c(l), int_0^x phi'^2, c(l)): the foreshortening's terms.
    fn shape_terms(&self, x: f64) -> (f64, f64, f64) {
        let [a, b] = self.inner.shape_terms(x);
        (a, b, self.inner.tip_coefficient())
    }

    /// The nanoseconds of each estimate of the tip over recorded samples, measured in Rust
    /// (beside the observer's [`BeamObserver::time_ticks`]).
    fn time_ticks<'py>(
        &self,
        py: Python<'py>,
        motor_angles_rad: Array2<'py, f64>,
        coupling_torque_nm: Array2<'py, f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let (a, g) = (motor_angles_rad.as_array(), coupling_torque_nm.as_array());
        if a.ncols() != 2 || g.shape() != a.shape() {
            return Err(input(
                "motor_angles_rad and coupling_torque_nm must both have shape (ticks, 2)",
            ));
        }
        let n = crate::limits::timed("motor_angles_rad", a.nrows())?;
        let samples: Vec<([f64; 2], [f64; 2])> =
            (0..n).map(|k| (rows(&a, k), rows(&g, k))).collect();
        let est = &self.inner;
        let l = est.tip_length_m();
        let times = py.detach(|| {
            samples
                .iter()
                .map(|(angles, torque)| {
                    let start = std::time::Instant::now();
                    std::hint::black_box(est.estimate(l, *angles, *torque));
                    start.elapsed().as_nanos() as f64
                })
                .collect::<Vec<f64>>()
        });
        Ok(times.into_pyarray(py))
    }

    /// Estimates at arc length `x` for every row of `motor_angles_rad` and `coupling_torque_nm`
    /// (shape (ticks, 2)): {"deflection_m": (ticks, 2), "position_m": (ticks, 3), "valid":
    /// (ticks,)}; a row with a non-finite input is NaN and not valid.
    fn estimate<'py>(
        &self,
        py: Python<'py>,
        x: f64,
        motor_angles_rad: Array2<'py, f64>,
        coupling_torque_nm: Array2<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (a, g) = (motor_angles_rad.as_array(), coupling_torque_nm.as_array());
        if a.ncols() != 2 || g.shape() != a.shape() {
            return Err(input(
                "motor_angles_rad and coupling_torque_nm must both have shape (ticks, 2)",
            ));
        }
        let n = a.nrows();
        let (mut defl, mut pos, mut valid) = (
            Vec::with_capacity(2 * n),
            Vec::with_capacity(3 * n),
            Vec::with_capacity(n),
        );
        for k in 0..n {
            match self
                .inner
                .estimate(x, [a[[k, 0]], a[[k, 1]]], [g[[k, 0]], g[[k, 1]]])
            {
                Some(e) => {
                    defl.extend_from_slice(&e.deflection_m);
                    pos.extend_from_slice(&e.position_m);
                    valid.push(true);
                }
                None => {
                    defl.extend_from_slice(&[f64::NAN; 2]);
                    pos.extend_from_slice(&[f64::NAN; 3]);
                    valid.push(false);
                }
            }
        }
        let d = PyDict::new(py);
        d.set_item("deflection_m", defl.into_pyarray(py).reshape([n, 2])?)?;
        d.set_item("position_m", pos.into_pyarray(py).reshape([n, 3])?)?;
        d.set_item("valid", valid.into_pyarray(py))?;
        crate::as_recording(d)
    }
}

use antenna_core::estimation::contact::{
    ContactDetector as CoreDetector, DetectorInput, DetectorSettings, contact_point,
};
use antenna_core::estimation::wrench_contact::{BeamForWrench, WrenchNoise, locate_contact};

/// The four contact detectors of section 4.2 (r, dr, s, ds), run over a stream of samples.
#[pyclass(module = "antenna._engine")]
pub(crate) struct ContactDetector {
    inner: CoreDetector,
    mass_kg: f64,
    length_m: f64,
    flexural_rigidity_nm2: f64,
    gravity_m_s2: f64,
    noise: WrenchNoise,
}

fn rows<const N: usize>(a: &numpy::ndarray::ArrayView2<'_, f64>, k: usize) -> [f64; N] {
    std::array::from_fn(|j| a[[k, j]])
}

/// The rows of a wrench's arguments, torque and force (n, 3) and attitude (n,), checked, with
/// the result's size (`bytes_each` a row) within the limits.
fn wrench_rows(
    torque: &numpy::ndarray::ArrayView2<'_, f64>,
    force: &numpy::ndarray::ArrayView2<'_, f64>,
    attitude: &numpy::ndarray::ArrayView1<'_, f64>,
    bytes_each: u128,
) -> PyResult<usize> {
    let n = attitude.len();
    if torque.shape() != [n, 3] || force.shape() != [n, 3] {
        return Err(input(
            "need torque_nm (n, 3), force_n (n, 3), attitude_rad (n,)",
        ));
    }
    crate::limits::sized("attitude_rad", n as u128, bytes_each)
}

/// Samples for the detectors from tick (n,), encoder (n, 2), torque and force (n, 3).
fn detector_inputs(
    tick: Array1<'_, i64>,
    encoder_rad: Array2<'_, f64>,
    torque_nm: Array2<'_, f64>,
    force_n: Array2<'_, f64>,
) -> PyResult<Vec<DetectorInput>> {
    let (t, e, tq, f) = (
        tick.as_array(),
        encoder_rad.as_array(),
        torque_nm.as_array(),
        force_n.as_array(),
    );
    let n = t.len();
    if e.shape() != [n, 2] || tq.shape() != [n, 3] || f.shape() != [n, 3] || n == 0 {
        return Err(input(
            "need tick (n,), encoder_rad (n, 2), torque_nm (n, 3), force_n (n, 3), n > 0",
        ));
    }
    // The samples, and the detectors' outputs made of them.
    crate::limits::sized("tick", n as u128, 72 + 72)?;
    if t.iter().any(|x| *x < 0) {
        return Err(input("tick must not be negative"));
    }
    Ok((0..n)
        .map(|k| DetectorInput {
            tick: t[k] as u64,
            encoder_rad: rows(&e, k),
            torque_nm: rows(&tq, k),
            force_n: rows(&f, k),
        })
        .collect())
}

#[pymethods]
impl ContactDetector {
    /// Thresholds of r, dr, s, ds (default: the configuration's `detection.thresholds`, the
    /// paper's 0.0045 N m and 0.25 N m/s for both).
    #[new]
    #[pyo3(signature = (config = None, thresholds = None))]
    fn new(config: Option<&Config>, thresholds: Option<[f64; 4]>) -> PyResult<Self> {
        let c = config.map(|c| c.inner.clone()).unwrap_or_default();
        let (m, l, g) = (c.beam.mass_kg(), c.beam.length_m, c.simulation.gravity_m_s2);
        let mut s = DetectorSettings::from_config(&c);
        if let Some(t) = thresholds {
            s.thresholds = t;
        }
        CoreDetector::new(s)
            .map(|inner| Self {
                inner,
                mass_kg: m,
                length_m: l,
                flexural_rigidity_nm2: c.beam.flexural_rigidity(),
                gravity_m_s2: g,
                noise: WrenchNoise::per_sample(&c),
            })
            .map_err(errors::detector)
    }

    #[getter]
    fn thresholds(&self) -> [f64; 4] {
        self.inner.settings().thresholds
    }

    /// Pickles its whole state: the copy goes on as this one would.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<crate::pickling::Reduced<'py>> {
        let parts = (
            &self.inner,
            [
                self.mass_kg,
                self.length_m,
                self.flexural_rigidity_nm2,
                self.gravity_m_s2,
            ],
            &self.noise,
        );
        crate::pickling::reduce(py, "ContactDetector", &parts)
    }

    fn __repr__(&self) -> String {
        let [r, dr, s, ds] = self.thresholds();
        format!("ContactDetector(thresholds: r={r} N m, dr={dr} N m/s, s={s} N m, ds={ds} N m/s)")
    }

    /// {"observer": (gain, sections), "filter": (gain, sections), "gravity_torque_nm",
    /// "sample_time_s"}; sections are [b0, b1, b2, a1, a2].
    fn coefficients<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let [observer, filter] = self.inner.coefficients();
        let d = PyDict::new(py);
        d.set_item("observer", observer)?;
        d.set_item("filter", filter)?;
        d.set_item("gravity_torque_nm", self.inner.settings().gravity_torque_nm)?;
        d.set_item("sample_time_s", self.inner.settings().sample_time_s)?;
        Ok(d)
    }

    /// The nanoseconds of each tick of the estimation (the position estimator at the tip and
    /// at l/2, and the four detectors) over recorded samples, measured in Rust. The detector
    /// starts at rest on the first sample.
    fn time_ticks<'py>(
        &mut self,
        py: Python<'py>,
        estimator: &BeamPositionEstimator,
        tick: Array1<'py, i64>,
        encoder_rad: Array2<'py, f64>,
        torque_nm: Array2<'py, f64>,
        force_n: Array2<'py, f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let inputs = detector_inputs(tick, encoder_rad, torque_nm, force_n)?;
        let n = inputs.len();
        let l = self.length_m;
        let detector = &mut self.inner;
        let est = &estimator.inner;
        let times = py.detach(|| {
            detector.start_at(&inputs[0]);
            let mut out = Vec::with_capacity(n - 1);
            for input in &inputs[1..] {
                let start = std::time::Instant::now();
                let gamma = antenna_core::frames::coupling_torques(&input.torque_nm);
                let tip = est.estimate(l, input.encoder_rad, gamma);
                let mid = est.estimate(0.5 * l, input.encoder_rad, gamma);
                let o = detector.step(std::hint::black_box(input));
                std::hint::black_box((tip, mid, o));
                out.push(start.elapsed().as_nanos() as f64);
            }
            out
        });
        Ok(times.into_pyarray(py))
    }

    /// Run over samples: `tick` (n,), `encoder_rad` (n, 2), `torque_nm` and `force_n` (n, 3) in
    /// X', Y', Z'. With `start` the detector starts at rest on the first sample; without, it
    /// goes on from the samples of the previous call. Returns {"signals": (n, 4), "fired":
    /// (n, 4), "latched_tick": (n, 4) (-1 when not latched), "fault": (n,)}.
    #[pyo3(signature = (tick, encoder_rad, torque_nm, force_n, start = true))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        tick: Array1<'py, i64>,
        encoder_rad: Array2<'py, f64>,
        torque_nm: Array2<'py, f64>,
        force_n: Array2<'py, f64>,
        start: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let inputs = detector_inputs(tick, encoder_rad, torque_nm, force_n)?;
        let n = inputs.len();
        let input = |k: usize| inputs[k];
        let (mut signals, mut fired, mut latched, mut fault) = (
            Vec::with_capacity(4 * n),
            Vec::with_capacity(4 * n),
            Vec::with_capacity(4 * n),
            Vec::with_capacity(n),
        );
        if start {
            self.inner.start_at(&input(0));
        }
        for k in 0..n {
            let o = if k == 0 && start {
                Default::default()
            } else {
                self.inner.step(&input(k))
            };
            signals.extend_from_slice(&o.signals);
            fired.extend_from_slice(&o.fired);
            latched.extend(
                o.latched_tick
                    .iter()
                    .map(|t| t.map(|t| t as i64).unwrap_or(-1)),
            );
            fault.push(o.fault);
        }
        let d = PyDict::new(py);
        d.set_item("signals", signals.into_pyarray(py).reshape([n, 4])?)?;
        d.set_item("fired", fired.into_pyarray(py).reshape([n, 4])?)?;
        d.set_item("latched_tick", latched.into_pyarray(py).reshape([n, 4])?)?;
        d.set_item("fault", fault.into_pyarray(py))?;
        crate::as_recording(d)
    }

    /// The contact from the whole wrench and the beam's deflection, robust to friction along
    /// the rod (`estimation::wrench_contact`), for each row of `torque_nm`, `force_n` (n, 3)
    /// and `attitude_rad` (n,), each the mean of `samples` readings of the configuration's
    /// sensor. Returns {"arc_length_m", "arc_std_m", "normal_force_n" (magnitude),
    /// "friction_force_n", "residual_nm", "confident": (n,), "point_m": (n, 3),
    /// "cannot_tell": list of None or the reason's name}.
    #[pyo3(signature = (torque_nm, force_n, attitude_rad, samples = 1, min_force_n = 0.005, max_arc_std_m = 0.02))]
    #[allow(clippy::too_many_arguments)]
    fn locate_contact<'py>(
        &self,
        py: Python<'py>,
        torque_nm: Array2<'py, f64>,
        force_n: Array2<'py, f64>,
        attitude_rad: Array1<'py, f64>,
        samples: u64,
        min_force_n: f64,
        max_arc_std_m: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (tq, f, a) = (
            torque_nm.as_array(),
            force_n.as_array(),
            attitude_rad.as_array(),
        );
        let n = wrench_rows(&tq, &f, &a, 120)?;
        let beam = BeamForWrench {
            mass_kg: self.mass_kg,
            length_m: self.length_m,
            flexural_rigidity_nm2: self.flexural_rigidity_nm2,
            gravity_m_s2: self.gravity_m_s2,
        };
        let noise = self.noise.averaged(samples);
        let mut cols: [Vec<f64>; 6] = Default::default();
        let (mut ok, mut point, mut why) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..n {
            let c = locate_contact(
                rows(&tq, k),
                rows(&f, k),
                a[k],
                beam,
                noise,
                min_force_n,
                max_arc_std_m,
            );
            let values = c.map_or([f64::NAN; 6], |c| {
                [
                    c.arc_length_m,
                    c.arc_std_m,
                    c.normal_force_magnitude_n,
                    c.friction_force_n,
                    c.residual_nm,
                    0.0,
                ]
            });
            for (col, v) in cols.iter_mut().zip(values) {
                col.push(v);
            }
            ok.push(c.is_some_and(|c| c.confident()));
            point.extend_from_slice(&c.map_or([f64::NAN; 3], |c| c.point_m));
            why.push(match c {
                None => Some("not_finite"),
                Some(c) => c.cannot_tell.map(|r| r.name()),
            });
        }
        let d = PyDict::new(py);
        let [arc, std, normal, friction, residual, _] = cols;
        d.set_item("arc_length_m", arc.into_pyarray(py))?;
        d.set_item("arc_std_m", std.into_pyarray(py))?;
        d.set_item("normal_force_n", normal.into_pyarray(py))?;
        d.set_item("friction_force_n", friction.into_pyarray(py))?;
        d.set_item("residual_nm", residual.into_pyarray(py))?;
        d.set_item("confident", ok.into_pyarray(py))?;
        d.set_item("point_m", point.into_pyarray(py).reshape([n, 3])?)?;
        d.set_item("cannot_tell", why)?;
        crate::as_recording(d)
    }

    /// Eq. (18) on each sample: {"arc_length_m", "confident", "deflection_m",
    /// "force_obliquity_rad", "force_n"}
    /// (NaN and not confident where it cannot be computed, or where the contact force is below
    /// `min_force_n`).
    #[pyo3(signature = (torque_nm, force_n, attitude_rad, min_force_n = 0.02))]
    fn contact_point<'py>(
        &self,
        py: Python<'py>,
        torque_nm: Array2<'py, f64>,
        force_n: Array2<'py, f64>,
        attitude_rad: Array1<'py, f64>,
        min_force_n: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (tq, f, a) = (
            torque_nm.as_array(),
            force_n.as_array(),
            attitude_rad.as_array(),
        );
        let n = wrench_rows(&tq, &f, &a, 40)?;
        let (mut x, mut ok, mut ob, mut fm) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut dm = Vec::new();
        for k in 0..n {
            let p = contact_point(
                rows(&tq, k),
                rows(&f, k),
                a[k],
                (
                    self.mass_kg,
                    self.length_m,
                    self.flexural_rigidity_nm2,
                    self.gravity_m_s2,
                ),
                min_force_n,
            );
            x.push(p.map(|p| p.arc_length_m).unwrap_or(f64::NAN));
            ok.push(p.is_some_and(|p| p.confident));
            ob.push(p.map(|p| p.force_obliquity_rad).unwrap_or(f64::NAN));
            fm.push(p.map(|p| p.force_n).unwrap_or(f64::NAN));
            dm.push(p.map(|p| p.deflection_m).unwrap_or(f64::NAN));
        }
        let d = PyDict::new(py);
        d.set_item("arc_length_m", x.into_pyarray(py))?;
        d.set_item("confident", ok.into_pyarray(py))?;
        d.set_item("force_obliquity_rad", ob.into_pyarray(py))?;
        d.set_item("force_n", fm.into_pyarray(py))?;
        d.set_item("deflection_m", dm.into_pyarray(py))?;
        crate::as_recording(d)
    }
}

use antenna_core::estimation::observer::{BeamObserver as CoreObserver, ObserverInput};

pub(crate) fn observer(e: antenna_core::estimation::observer::ObserverError) -> PyErr {
    input(e.to_string())
}

/// The dynamic observer of the beam (a Kalman filter on three modes of each plane), run over
/// recorded samples.
#[pyclass(module = "antenna._engine")]
pub(crate) struct BeamObserver {
    inner: CoreObserver,
}

/// Rows of the observer's inputs: encoders, voltages applied since the previous row (the row
/// before's command), coupling torques, and the contact's arc length (NaN: free).
fn observer_inputs(
    encoder_rad: Array2<'_, f64>,
    voltage_v: Array2<'_, f64>,
    coupling_torque_nm: Array2<'_, f64>,
    contact_arc_m: Option<Array1<'_, f64>>,
) -> PyResult<Vec<ObserverInput>> {
    let (e, v, g) = (
        encoder_rad.as_array(),
        voltage_v.as_array(),
        coupling_torque_nm.as_array(),
    );
    let n = e.nrows();
    if e.ncols() != 2 || v.shape() != e.shape() || g.shape() != e.shape() || n == 0 {
        return Err(input(
            "encoder_rad, voltage_v and coupling_torque_nm must all have shape (ticks, 2), \
             ticks > 0",
        ));
    }
    let contact = contact_arc_m.map(|c| c.as_array().to_vec());
    if contact.as_ref().is_some_and(|c| c.len() != n) {
        return Err(input("contact_arc_m must have shape (ticks,)"));
    }
    Ok((0..n)
        .map(|k| ObserverInput {
            encoder_rad: rows(&e, k),
            voltage_v: if k == 0 { [0.0; 2] } else { rows(&v, k - 1) },
            coupling_torque_nm: rows(&g, k),
            contact_arc_m: contact.as_ref().map(|c| c[k]).filter(|a| !a.is_nan()),
        })
        .collect())
}

#[pymethods]
impl BeamObserver {
    #[new]
    #[pyo3(signature = (config = None))]
    fn new(config: Option<&Config>) -> PyResult<Self> {
        let c = config.map(|c| c.inner.clone()).unwrap_or_default();
        CoreObserver::new(&c)
            .map(|inner| Self { inner })
            .map_err(observer)
    }

    /// Pickles its whole state: the copy goes on as this one would.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<crate::pickling::Reduced<'py>> {
        crate::pickling::reduce(py, "BeamObserver", &self.inner)
    }

    fn __repr__(&self) -> &'static str {
        "BeamObserver(three Euler-Bernoulli modes per bending plane, steady-state Kalman gains)"
    }

    /// The steady-state Kalman gains, (2 planes, 6 states) per N m of innovation.
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let g = self.inner.gains();
        let flat: Vec<f64> = g.iter().flatten().copied().collect();
        flat.into_pyarray(py).reshape([2, g[0].len()])
    }

    /// Run from rest over recorded samples, as the engine does: `encoder_rad`, `voltage_v`
    /// (each row's command, applied until the next row), `coupling_torque_nm` (ticks, 2), and
    /// `contact_arc_m` (ticks,), NaN where the beam is free. Returns, at the arc lengths
    /// `points`: {"position_m", "velocity_m_s": (ticks, points, 3), "deflection_m",
    /// "deflection_rate_m_s": (ticks, points, 2), "modal_torque_nm": (ticks, 2, 3)}; NaN where
    /// a sample was not finite.
    #[pyo3(signature = (encoder_rad, voltage_v, coupling_torque_nm, points, contact_arc_m = None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        encoder_rad: Array2<'py, f64>,
        voltage_v: Array2<'py, f64>,
        coupling_torque_nm: Array2<'py, f64>,
        points: Vec<f64>,
        contact_arc_m: Option<Array1<'py, f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let inputs = observer_inputs(encoder_rad, voltage_v, coupling_torque_nm, contact_arc_m)?;
        let n = inputs.len();
        let p = points.len();
        crate::limits::sized("points", (n as u128) * (p as u128).max(1), 10 * 8)?;
        if let Some(x) = points.iter().find(|x| !x.is_finite()) {
            return Err(input(format!("points must be finite, got {x}")));
        }
        let observer = &mut self.inner;
        let (pos, vel, defl, rate, modal, chi, ratio) = py.detach(|| {
            let mut pos = Vec::with_capacity(3 * n * p);
            let mut vel = Vec::with_capacity(3 * n * p);
            let mut defl = Vec::with_capacity(2 * n * p);
            let mut rate = Vec::with_capacity(2 * n * p);
            let mut modal = Vec::with_capacity(6 * n);
            let (mut chi, mut ratio) = (Vec::with_capacity(n), Vec::with_capacity(n));
            if let Some(first) = inputs.first() {
                observer.start_at(first.encoder_rad);
            }
            for i in &inputs {
                let out = observer.step(i);
                for &x in &points {
                    match observer.point(x).filter(|_| !out.fault) {
                        Some(q) => {
                            pos.extend_from_slice(&q.position_m);
                            vel.extend_from_slice(&q.velocity_m_s);
                            defl.extend_from_slice(&q.deflection_m);
                            rate.extend_from_slice(&q.deflection_rate_m_s);
                        }
                        None => {
                            pos.extend_from_slice(&[f64::NAN; 3]);
                            vel.extend_from_slice(&[f64::NAN; 3]);
                            defl.extend_from_slice(&[f64::NAN; 2]);
                            rate.extend_from_slice(&[f64::NAN; 2]);
                        }
                    }
                }
                for plane in out.modal_torque_nm {
                    modal.extend_from_slice(&plane);
                }
                chi.push(out.innovation_chi_square());
                ratio.push(out.uncertainty_ratio);
            }
            (pos, vel, defl, rate, modal, chi, ratio)
        });
        let d = PyDict::new(py);
        d.set_item("position_m", pos.into_pyarray(py).reshape([n, p, 3])?)?;
        d.set_item("velocity_m_s", vel.into_pyarray(py).reshape([n, p, 3])?)?;
        d.set_item("deflection_m", defl.into_pyarray(py).reshape([n, p, 2])?)?;
        d.set_item(
            "deflection_rate_m_s",
            rate.into_pyarray(py).reshape([n, p, 2])?,
        )?;
        d.set_item(
            "modal_torque_nm",
            modal.into_pyarray(py).reshape([n, 2, 3])?,
        )?;
        d.set_item("innovation_chi_square", chi.into_pyarray(py))?;
        d.set_item("uncertainty_ratio", ratio.into_pyarray(py))?;
        crate::as_recording(d)
    }

    /// The nanoseconds of each observer tick (the filter and its tip with the tip's velocity)
    /// over recorded samples, measured in Rust; from rest on the first sample.
    fn time_ticks<'py>(
        &mut self,
        py: Python<'py>,
        encoder_rad: Array2<'py, f64>,
        voltage_v: Array2<'py, f64>,
        coupling_torque_nm: Array2<'py, f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let inputs = observer_inputs(encoder_rad, voltage_v, coupling_torque_nm, None)?;
        crate::limits::timed("encoder_rad", inputs.len())?;
        let observer = &mut self.inner;
        let times = py.detach(|| {
            observer.start_at(inputs[0].encoder_rad);
            let l = observer.shapes().length_m();
            let mut out = Vec::with_capacity(inputs.len());
            for i in &inputs {
                let start = std::time::Instant::now();
                let o = observer.step(std::hint::black_box(i));
                let tip = observer.point(l);
                std::hint::black_box((o, tip));
                out.push(start.elapsed().as_nanos() as f64);
            }
            out
        });
        Ok(times.into_pyarray(py))
    }
}

/// A pickled estimator or detector (see `pickling`).
pub(crate) fn restore(py: Python<'_>, kind: &str, state: &[u8]) -> PyResult<Py<PyAny>> {
    use crate::pickling::load;
    Ok(match kind {
        "BeamPositionEstimator" => Py::new(
            py,
            BeamPositionEstimator {
                inner: load(kind, state)?,
            },
        )?
        .into_any(),
        "ContactDetector" => {
            let (inner, [mass_kg, length_m, flexural_rigidity_nm2, gravity_m_s2], noise) =
                load(kind, state)?;
            let detector = ContactDetector {
                inner,
                mass_kg,
                length_m,
                flexural_rigidity_nm2,
                gravity_m_s2,
                noise,
            };
            Py::new(py, detector)?.into_any()
        }
        "BeamObserver" => Py::new(
            py,
            BeamObserver {
                inner: load(kind, state)?,
            },
        )?
        .into_any(),
        _ => {
            let message = format!("no engine value is pickled as a {kind:?}");
            return Err(crate::errors::new_err(crate::errors::Class::Input, message));
        }
    })
}
