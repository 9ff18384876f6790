//! The exploration task on the twin, and the profile of its points, for Python.

use antenna_core::exploration::profile::Profile;
use antenna_core::exploration::{Phase, TapOutcome};
use antenna_hw::twin::{
    ENGINE_SIGNALS_BOOL, ENGINE_SIGNALS_F64, ENGINE_SIGNALS_I64, EngineRecording, Exploration,
};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLike2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::{InputError, signal_array};

pub(crate) fn engine_to_dict<'py>(
    py: Python<'py>,
    rec: EngineRecording,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let t = rec.ticks;
    for ((name, k), data) in ENGINE_SIGNALS_F64.iter().zip(rec.f64s) {
        out.set_item(*name, signal_array(py, data, t, *k)?)?;
    }
    for ((name, _), data) in ENGINE_SIGNALS_I64.iter().zip(rec.i64s) {
        out.set_item(*name, data.into_pyarray(py))?;
    }
    for ((name, k), data) in ENGINE_SIGNALS_BOOL.iter().zip(rec.bools) {
        out.set_item(*name, signal_array(py, data, t, *k)?)?;
    }
    Ok(out)
}

/// The phases' names, indexed by their codes.
pub(crate) fn phase_names() -> Vec<&'static str> {
    Phase::ALL.iter().map(|p| p.name()).collect()
}

pub(crate) fn exploration_to_dict<'py>(
    py: Python<'py>,
    found: Exploration,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let points = PyList::empty(py);
    for p in &found.points {
        let d = PyDict::new(py);
        let t = &p.tap;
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
        match &p.truth {
            Some(truth) => {
                let td = PyDict::new(py);
                td.set_item("onset_tick", truth.onset_tick)?;
                td.set_item("arc_length_m", truth.arc_length_m)?;
                td.set_item("point_m", truth.point_m.to_vec())?;
                d.set_item("truth", td)?;
            }
            None => d.set_item("truth", py.None())?,
        }
        points.append(d)?;
    }
    out.set_item("points", points)?;
    out.set_item("missed", found.missed.clone())?;
    out.set_item("stop_reason", found.stop_reason.map(|r| r.name()))?;
    out.set_item("finished", found.finished)?;
    out.set_item("ticks", found.ticks)?;
    out.set_item("sweep_direction", found.sweep_direction)?;
    out.set_item("phase_names", phase_names())?;
    Ok(out)
}

/// The profile of world points (n, 3) found by horizontal sweeps in `sweep_direction` (+1
/// toward larger azimuths): each point's height, depth along the sweep and depth beyond the
/// robust surface line, and the grooves deeper than `min_depth_m` (see
/// `antenna_core::exploration::profile`).
#[pyfunction]
pub(crate) fn profile<'py>(
    py: Python<'py>,
    points_m: PyArrayLike2<'py, f64, AllowTypeChange>,
    sweep_direction: f64,
    min_depth_m: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let v = points_m.as_array();
    if v.ncols() != 3 {
        return Err(InputError::new_err(format!(
            "points must have shape (n, 3), got {:?}",
            v.shape()
        )));
    }
    let pts: Vec<[f64; 3]> = v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let p = Profile::from_points(&pts, sweep_direction, min_depth_m)
        .map_err(|e| InputError::new_err(e.to_string()))?;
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
