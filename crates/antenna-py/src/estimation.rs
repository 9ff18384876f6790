//! Bindings of the estimators. Conversions only.

use antenna_core::estimation::position::{BeamPositionEstimator as Core, DeflectionModel};
use antenna_hw::twin::calibration;
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLike2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::{Config, InputError, twin_err};

/// mu of eq. (13), fitted against the twin of `config` resting under gravity at several
/// attitudes (the paper fitted it against its finite-element model).
#[pyfunction]
pub(crate) fn calibrate_gravity_coefficient(config: &Config) -> PyResult<f64> {
    calibration::gravity_coefficient(&config.inner).map_err(twin_err)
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
                return Err(InputError::new_err(format!(
                    "model must be 'first_mode' or 'lumped', got {other:?}"
                )));
            }
        };
        let mu = match gravity_coefficient {
            Some(mu) => mu,
            None if model == DeflectionModel::FirstMode => {
                calibration::gravity_coefficient(&c).map_err(twin_err)?
            }
            None => 0.0,
        };
        Core::new(&c.beam, model, mu)
            .map(|inner| Self { inner })
            .map_err(|e| InputError::new_err(e.to_string()))
    }

    #[getter]
    fn gravity_coefficient(&self) -> f64 {
        self.inner.gravity_coefficient()
    }

    /// c(x): deflection per N m of coupling torque at arc length x (m/(N m)).
    fn coefficient(&self, x: f64) -> f64 {
        self.inner.coefficient(x)
    }

    /// Estimates at arc length `x` for every row of `motor_angles_rad` and `coupling_torque_nm`
    /// (shape (ticks, 2)): {"deflection_m": (ticks, 2), "position_m": (ticks, 3), "valid":
    /// (ticks,)}; a row with a non-finite input is NaN and not valid.
    fn estimate<'py>(
        &self,
        py: Python<'py>,
        x: f64,
        motor_angles_rad: PyArrayLike2<'py, f64, AllowTypeChange>,
        coupling_torque_nm: PyArrayLike2<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (a, g) = (motor_angles_rad.as_array(), coupling_torque_nm.as_array());
        if a.ncols() != 2 || g.shape() != a.shape() {
            return Err(InputError::new_err(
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
        Ok(d)
    }
}
