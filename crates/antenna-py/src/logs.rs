//! Logs and the state's layout, for Python: the layouts Python's ctypes structures are
//! checked against, and the Rust side of `antenna info`, `recover` and `replay`.

use std::path::PathBuf;

use antenna_hw::logging::{self, DamagedRecord, LogSummary};
use antenna_hw::protocol::command::{AntennaCommand, CommandReply, REASON_BYTES};
use antenna_hw::protocol::state::{
    AntennaState, STATE_FIELDS, STATE_TYPE_NAME, STATE_VERSION, legacy_message_definition,
};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::Config;
use crate::errors;

pub(crate) fn summary_to_dict<'py>(
    py: Python<'py>,
    s: &LogSummary,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("path", s.path.clone())?;
    d.set_item("states", s.states)?;
    d.set_item("events", s.events)?;
    d.set_item("lost_samples", s.lost_samples)?;
    d.set_item("bytes", s.bytes)?;
    Ok(d)
}

type FieldRow = (&'static str, &'static str, usize, usize);

fn layout<'py>(
    py: Python<'py>,
    type_name: &str,
    size: usize,
    alignment: usize,
    version: u32,
    fields: Vec<FieldRow>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("type_name", type_name)?;
    d.set_item("size", size)?;
    d.set_item("alignment", alignment)?;
    d.set_item("version", version)?;
    d.set_item("fields", fields)?;
    Ok(d)
}

/// The Rust layouts of the shared-memory payloads: for each, its iceoryx2 type name, size,
/// alignment, version and fields as (name, type, count, byte offset); types are "f64", "u64",
/// "u32" and "u8".
#[pyfunction]
pub(crate) fn layouts(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use antenna_hw::protocol::command::{COMMAND_TYPE_NAME, COMMAND_VERSION, REPLY_TYPE_NAME};
    use core::mem::{align_of, offset_of, size_of};
    let out = PyDict::new(py);
    let state_fields = STATE_FIELDS
        .iter()
        .map(|f| (f.name, f.ty.name(), f.count, f.offset))
        .collect();
    let state = layout(
        py,
        STATE_TYPE_NAME,
        size_of::<AntennaState>(),
        align_of::<AntennaState>(),
        STATE_VERSION,
        state_fields,
    )?;
    // How a log carries a state: its schema (this version's and the one before), and the
    // header before the state's bytes.
    state.set_item("log_version", logging::LOG_VERSION)?;
    state.set_item("ros2_schema", logging::ros2::state_schema())?;
    state.set_item("ros2_legacy_schema", legacy_message_definition())?;
    state.set_item("ros2_header_bytes", logging::ros2::STATE_PREFIX)?;
    state.set_item("ros2_frame_id", logging::ros2::BASE_FRAME)?;
    out.set_item("AntennaState", state)?;
    macro_rules! row {
        ($t:ty, $f:ident, $ty:literal, $n:expr) => {
            (stringify!($f), $ty, $n, offset_of!($t, $f))
        };
    }
    out.set_item(
        "AntennaCommand",
        layout(
            py,
            COMMAND_TYPE_NAME,
            size_of::<AntennaCommand>(),
            align_of::<AntennaCommand>(),
            COMMAND_VERSION,
            vec![
                row!(AntennaCommand, version, "u32", 1),
                row!(AntennaCommand, kind, "u32", 1),
                row!(AntennaCommand, id, "u64", 1),
                row!(AntennaCommand, mode, "u32", 1),
                row!(AntennaCommand, reserved, "u32", 1),
                row!(AntennaCommand, target_rad, "f64", 2),
                row!(AntennaCommand, duration_s, "f64", 1),
            ],
        )?,
    )?;
    out.set_item(
        "CommandReply",
        layout(
            py,
            REPLY_TYPE_NAME,
            size_of::<CommandReply>(),
            align_of::<CommandReply>(),
            COMMAND_VERSION,
            vec![
                row!(CommandReply, version, "u32", 1),
                row!(CommandReply, accepted, "u32", 1),
                row!(CommandReply, id, "u64", 1),
                row!(CommandReply, tick, "u64", 1),
                row!(CommandReply, code, "u32", 1),
                row!(CommandReply, reserved, "u32", 1),
                row!(CommandReply, reason, "u8", REASON_BYTES),
            ],
        )?,
    )?;
    Ok(out)
}

/// `antenna info`: a log's channels, counts, duration, gaps, truncation and damage, in words.
#[pyfunction]
pub(crate) fn describe_log(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    let contents = py
        .detach(|| logging::read_log(&path))
        .map_err(errors::log)?;
    Ok(logging::describe(&contents))
}

/// `antenna recover`: rewrite a cut or damaged log as a whole one, of every chunk that verifies.
#[pyfunction]
pub(crate) fn recover_log(
    py: Python<'_>,
    path: PathBuf,
    out: PathBuf,
) -> PyResult<Bound<'_, PyDict>> {
    let r = py
        .detach(|| logging::recover(&path, &out))
        .map_err(errors::log)?;
    let d = PyDict::new(py);
    d.set_item("messages", r.messages)?;
    d.set_item("states", r.states)?;
    d.set_item("whole_chunks", r.whole_chunks)?;
    d.set_item("damaged", damaged_to_list(py, &r.damaged)?)?;
    d.set_item("truncated", r.truncated.map(|t| t.to_string()))?;
    Ok(d)
}

/// The damaged records as dicts: "offset", "opcode" (None: the magic), "kind" (as Python's
/// reader names it), "reason" (in words), "resumed_at".
fn damaged_to_list<'py>(
    py: Python<'py>,
    damaged: &[DamagedRecord],
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    damaged
        .iter()
        .map(|r| {
            let d = PyDict::new(py);
            d.set_item("offset", r.offset)?;
            d.set_item("opcode", r.opcode)?;
            d.set_item("kind", r.reason.kind())?;
            d.set_item("reason", r.reason.to_string())?;
            d.set_item("resumed_at", r.resumed_at)?;
            Ok(d)
        })
        .collect()
}

/// The Rust reader's reading of a log (`antenna info`'s): its states' bytes, one
/// `AntennaState` after another; the number of events and of chunks read; the damaged records
/// skipped; why a cut file's reading stopped. `antenna.read_log` must read the same.
#[pyfunction]
pub(crate) fn log_contents(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let c = py
        .detach(|| logging::read_log(&path))
        .map_err(errors::log)?;
    let states: Vec<u8> = c
        .states
        .iter()
        .flat_map(|s| s.as_bytes())
        .copied()
        .collect();
    let d = PyDict::new(py);
    d.set_item("states", PyBytes::new(py, &states))?;
    d.set_item("events", c.events.len())?;
    d.set_item("whole_chunks", c.whole_chunks)?;
    d.set_item("damaged", damaged_to_list(py, &c.damaged)?)?;
    d.set_item("truncated", c.truncated.map(|t| t.to_string()))?;
    Ok(d)
}

/// Replay a log's sensor readings through a new engine (built from `config`, or from the
/// log's own) and compare each tick's computed state with the recording.
#[pyfunction]
#[pyo3(signature = (path, config = None))]
pub(crate) fn replay_log<'py>(
    py: Python<'py>,
    path: PathBuf,
    config: Option<&Config>,
) -> PyResult<Bound<'py, PyDict>> {
    let config = config.map(|c| c.inner.clone());
    let contents = py
        .detach(|| logging::read_log(&path))
        .map_err(errors::log)?;
    let r = py
        .detach(|| antenna_hw::replay::replay(&contents, config.as_ref()))
        .map_err(errors::replay)?;
    let d = PyDict::new(py);
    d.set_item("ticks", r.ticks)?;
    d.set_item("recorded_ticks", contents.states.len())?;
    d.set_item("mismatched_ticks", r.mismatched_ticks)?;
    match &r.stopped_at_gap {
        Some(gap) => d.set_item("stopped_at_gap", (gap.after_tick, gap.missing))?,
        None => d.set_item("stopped_at_gap", py.None())?,
    }
    match &r.first_mismatch {
        Some((tick, fields)) => {
            d.set_item("first_mismatch_tick", *tick)?;
            d.set_item("first_mismatch_fields", fields.clone())?;
        }
        None => {
            d.set_item("first_mismatch_tick", py.None())?;
            d.set_item("first_mismatch_fields", Vec::<&str>::new())?;
        }
    }
    Ok(d)
}

/// A scene message: its log time (ns) and its CDR bytes.
type SceneMessage<'py> = (u64, Bound<'py, PyBytes>);

/// The 3D scene of a run's states as a log carries it (`write_runs` exports it beside the
/// states): the schema text of `foxglove_msgs/msg/SceneUpdate`, and each scene's log time
/// (ns, from the states' `time_s`) and CDR bytes, at 50 Hz of that time and at the last state.
/// `states` is the bytes of an `AntennaState` array.
#[pyfunction]
pub(crate) fn scene_messages<'py>(
    py: Python<'py>,
    config: &Config,
    states: &[u8],
) -> PyResult<(String, Vec<SceneMessage<'py>>)> {
    if !states.len().is_multiple_of(AntennaState::SIZE) {
        return Err(errors::input(format!(
            "states of {} bytes are not whole AntennaStates of {} bytes",
            states.len(),
            AntennaState::SIZE
        )));
    }
    let Some(mut drawer) = logging::SceneDrawer::new(&config.inner) else {
        return Err(errors::input(
            "the configuration's beam cannot be estimated: no scene to draw",
        ));
    };
    let stamp = |s: &AntennaState| (s.time_s[0].max(0.0) * 1e9).round() as u64;
    let mut message = Vec::new();
    let mut out = Vec::new();
    let mut last = None;
    for bytes in states.chunks_exact(AntennaState::SIZE) {
        let s = AntennaState::from_bytes(bytes).expect("a chunk of the state's size");
        let t = stamp(&s);
        if drawer.due(t) {
            drawer.encode(&s, t, &mut message);
            out.push((t, PyBytes::new(py, &message)));
        }
        last = Some(s);
    }
    if let Some(s) = last
        && drawer.wants_last(&s)
    {
        let t = stamp(&s);
        drawer.encode(&s, t, &mut message);
        out.push((t, PyBytes::new(py, &message)));
    }
    Ok((logging::ros2::scene_schema(), out))
}
