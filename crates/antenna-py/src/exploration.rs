//! The exploration task's phases and the profile of its points, for Python.

use antenna_core::exploration::Phase;
use antenna_core::exploration::profile::Profile;
use numpy::IntoPyArray;

use crate::limits::Array2;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::{self, input};

/// The phases' names, indexed by their codes.
pub(crate) fn phase_names() -> Vec<&'static str> {
    Phase::ALL.iter().map(|p| p.name()).collect()
}

/// The profile of world points (n, 3) found by horizontal sweeps in `sweep_direction` (+1
/// toward larger azimuths): each point's height, depth along the sweep and depth beyond the
/// robust surface line, and the grooves deeper than `min_depth_m` (see
/// `antenna_core::exploration::profile`).
#[pyfunction]
pub(crate) fn profile<'py>(
    py: Python<'py>,
    points_m: Array2<'py, f64>,
    sweep_direction: f64,
    min_depth_m: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let v = points_m.as_array();
    if v.ncols() != 3 {
        return Err(input(format!(
            "points must have shape (n, 3), got {:?}",
            v.shape()
        )));
    }
    // The points, and the profile made of them.
    crate::limits::sized("points_m", v.nrows() as u128, 24 + 64)?;
    let pts: Vec<[f64; 3]> = v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let p = Profile::from_points(&pts, sweep_direction, min_depth_m).map_err(errors::profile)?;
    let out = PyDict::new(py);
    let col = |f: fn(&antenna_core::exploration::profile::ProfilePoint) -> f64| {
        p.points.iter().map(f).collect::<Vec<f64>>()
    };
    out.set_item(
        "index",
        p.points.iter().map(|q| q.index).collect::<Vec<_>>(),
    )?;
    out.set_item("height_m", col(|q| q.height_m).into_pyarray(py))?;
    out.set_item("depth_m", col(|q| q.depth_m).into_pyarray(py))?;
    out.set_item("residual_m", col(|q| q.residual_m).into_pyarray(py))?;
    out.set_item(
        "in_groove",
        p.points
            .iter()
            .map(|q| q.in_groove)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    out.set_item("surface_offset_m", p.surface_offset_m)?;
    out.set_item("surface_slope", p.surface_slope)?;
    let grooves = PyList::empty(py);
    for g in &p.grooves {
        let d = PyDict::new(py);
        d.set_item("bottom_m", g.bottom_m)?;
        d.set_item("top_m", g.top_m)?;
        d.set_item("below_m", g.below_m)?;
        d.set_item("above_m", g.above_m)?;
        d.set_item("depth_m", g.depth_m)?;
        d.set_item("points", g.points)?;
        grooves.append(d)?;
    }
    out.set_item("grooves", grooves)?;
    Ok(out)
}
