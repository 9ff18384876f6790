//! Every error the engine raises in Python, in one place: the exception tree under
//! `antenna.AntennaError`, and each Rust error, variant by variant, mapped to its class.
//!
//! ```text
//! AntennaError (Exception)
//! ├── ConfigError (also ValueError): a configuration that cannot be read or is not physical
//! ├── InputError (also ValueError): an argument the engine refuses
//! │   └── TooLargeError (also MemoryError): a result that would not fit, refused before it is made
//! ├── TwinStopped (also RuntimeError): the twin's state left its model's range
//! ├── LogError (also ValueError): a log that is not an antenna log, or cannot be replayed
//! ├── StorageError (also OSError): a file that cannot be read or written
//! └── IpcError (also RuntimeError): the engine's iceoryx2 services
//! ```
//!
//! Each class also derives from the built-in exception a Python user would catch for that kind
//! of failure, so `except ValueError` still catches a bad configuration. The classes are made
//! with `type()` at import (PyO3's exceptions take one base).

use antenna_core::config::ConfigError as CoreConfigError;
use antenna_hw::logging::LogError as CoreLogError;
use antenna_hw::logging::recorder::RecordError;
use antenna_hw::replay::ReplayError;
use antenna_hw::session::SessionError;
use antenna_hw::telemetry::ipc::IpcError as CoreIpcError;
use antenna_twin::TwinError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyType};

/// A class of the tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Class {
    Antenna,
    Config,
    Input,
    TooLarge,
    TwinStopped,
    Log,
    Storage,
    Ipc,
}

/// Each class: its name, its parent in the tree (itself for the root), its built-in second
/// base, and its docstring. A parent comes before its children.
const TREE: [(Class, &str, Class, &str, &str); 8] = [
    (
        Class::Antenna,
        "AntennaError",
        Class::Antenna,
        "Exception",
        "The base of every error the antenna's engine raises.",
    ),
    (
        Class::Config,
        "ConfigError",
        Class::Antenna,
        "ValueError",
        "A configuration that cannot be read or is not physical; `key` is its dotted key.",
    ),
    (
        Class::Input,
        "InputError",
        Class::Antenna,
        "ValueError",
        "An argument the engine refuses (NaN, a wrong shape, out of range, too large).",
    ),
    (
        Class::TooLarge,
        "TooLargeError",
        Class::Input,
        "MemoryError",
        "A result that would not fit in memory, refused before any of it is allocated.",
    ),
    (
        Class::TwinStopped,
        "TwinStopped",
        Class::Antenna,
        "RuntimeError",
        "The twin's state left the range its model holds in; `run` holds what ran before.",
    ),
    (
        Class::Log,
        "LogError",
        Class::Antenna,
        "ValueError",
        "A log that cannot be read as an antenna log, or cannot be replayed.",
    ),
    (
        Class::Storage,
        "StorageError",
        Class::Antenna,
        "OSError",
        "A file that cannot be read or written.",
    ),
    (
        Class::Ipc,
        "IpcError",
        Class::Antenna,
        "RuntimeError",
        "The engine's iceoryx2 services (a prefix another engine holds, say).",
    ),
];

static CLASSES: PyOnceLock<Vec<Py<PyType>>> = PyOnceLock::new();

fn classes(py: Python<'_>) -> &Vec<Py<PyType>> {
    CLASSES
        .get_or_try_init(py, || -> PyResult<Vec<Py<PyType>>> {
            let builtins = py.import("builtins")?;
            let make = builtins.getattr("type")?;
            let mut out: Vec<Py<PyType>> = Vec::new();
            for (class, name, parent, builtin, doc) in TREE {
                let namespace = PyDict::new(py);
                namespace.set_item("__module__", "antenna._engine")?;
                namespace.set_item("__doc__", doc)?;
                let builtin = builtins.getattr(builtin)?;
                let bases = if class == Class::Antenna {
                    vec![builtin]
                } else {
                    let parent = TREE
                        .iter()
                        .position(|t| t.0 == parent)
                        .expect("in the tree");
                    vec![out[parent].bind(py).clone().into_any(), builtin]
                };
                let ty = make.call1((name, pyo3::types::PyTuple::new(py, bases)?, namespace))?;
                out.push(ty.cast_into::<PyType>()?.unbind());
            }
            Ok(out)
        })
        .expect("the exception classes are made of built-in types")
}

/// Put the classes in the module.
pub(crate) fn add_to(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    for ((_, name, _, _, _), ty) in TREE.iter().zip(classes(py)) {
        m.add(*name, ty.bind(py))?;
    }
    Ok(())
}

/// The error of `class` with `message`. A `TwinStopped` comes with `run` and `recording`
/// None until the caller attaches what ran before the stop.
pub(crate) fn new_err(class: Class, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| {
        let i = TREE.iter().position(|t| t.0 == class).expect("in the tree");
        let err = PyErr::from_type(classes(py)[i].bind(py).clone(), message);
        if class == Class::TwinStopped {
            let value = err.value(py);
            let _ = value.setattr("run", py.None());
            let _ = value.setattr("recording", py.None());
        }
        err
    })
}

/// An argument the bindings refuse.
pub(crate) fn input(message: impl Into<String>) -> PyErr {
    new_err(Class::Input, message)
}

/// `e` with a note naming the argument it stems from, in the words pyo3 notes its own
/// conversion errors with, for an error the engine words in its own terms.
pub(crate) fn for_argument(argument: &str, e: PyErr) -> PyErr {
    Python::attach(|py| {
        let _ = e
            .value(py)
            .call_method1("add_note", (format!("while processing '{argument}'"),));
    });
    e
}

/// `value` if it is finite, else an InputError naming `argument`.
pub(crate) fn finite(argument: &str, value: f64) -> PyResult<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(input(format!("{argument} must be finite, got {value}")))
    }
}

/// `value` if it is finite and positive, else an InputError naming `argument`.
pub(crate) fn positive(argument: &str, value: f64) -> PyResult<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(input(format!(
            "{argument} must be positive and finite, got {value}"
        )))
    }
}

/// `plane` if it is one (0: azimuth, 1: attitude), else an InputError naming it.
pub(crate) fn plane(plane: usize) -> PyResult<usize> {
    if plane < 2 {
        Ok(plane)
    } else {
        Err(input(format!(
            "plane must be 0 (azimuth) or 1 (attitude), got {plane}"
        )))
    }
}

/// A configuration error, with its dotted key as `key`.
pub(crate) fn config(e: CoreConfigError) -> PyErr {
    let err = new_err(Class::Config, e.to_string());
    Python::attach(|py| {
        let _ = err.value(py).setattr("key", e.key.clone());
    });
    err
}

/// A configuration refused at dotted `key` before the core saw it (its shape, say).
pub(crate) fn config_at(key: &str, message: impl Into<String>) -> PyErr {
    config(CoreConfigError {
        key: key.to_owned(),
        message: message.into(),
    })
}

pub(crate) fn twin_class(e: &TwinError) -> Class {
    match e {
        TwinError::Config(_) | TwinError::Fem(_) => Class::Config,
        TwinError::Diverged { .. } => Class::TwinStopped,
        TwinError::Tick(_)
        | TwinError::BatchRow { .. }
        | TwinError::UnequalLengths { .. }
        | TwinError::NonFiniteArcLength(_)
        | TwinError::ArcLengthOffTheBeam { .. }
        | TwinError::NoSuchPlane(_)
        | TwinError::DeflectionSize { .. }
        | TwinError::NonFiniteDeflection
        | TwinError::NonFiniteImpulse(_)
        | TwinError::NonFiniteForce(_)
        | TwinError::UnknownSignal { .. }
        | TwinError::Calibration(_) => Class::Input,
    }
}

pub(crate) fn twin(e: TwinError) -> PyErr {
    match e {
        TwinError::Config(c) => config(c),
        e => new_err(twin_class(&e), e.to_string()),
    }
}

pub(crate) fn log_class(e: &CoreLogError) -> Class {
    match e {
        CoreLogError::Io { .. } | CoreLogError::StoppedAt { .. } => Class::Storage,
        CoreLogError::Mcap { .. }
        | CoreLogError::NotAntennaLog { .. }
        | CoreLogError::NotALogFile(_) => Class::Log,
    }
}

pub(crate) fn log(e: CoreLogError) -> PyErr {
    new_err(log_class(&e), e.to_string())
}

pub(crate) fn ipc_class(_: &CoreIpcError) -> Class {
    Class::Ipc
}

pub(crate) fn record_class(e: &RecordError) -> Class {
    match e {
        RecordError::Ipc(i) => ipc_class(i),
        RecordError::Log(l) => log_class(l),
        RecordError::NoEngine { .. } => Class::Ipc,
    }
}

pub(crate) fn session_class(e: &SessionError) -> Class {
    match e {
        SessionError::Drive(_) | SessionError::RecordWithoutPublishing => Class::Input,
        SessionError::Ipc(i) => ipc_class(i),
        SessionError::Log(l) => log_class(l),
        SessionError::Record(r) => record_class(r),
        // The view's server could not listen (its address taken or refused): communication.
        SessionError::LiveView(_) => Class::Ipc,
        SessionError::ThreadPanicked(_) | SessionError::NoLiveView => Class::Antenna,
    }
}

pub(crate) fn session(e: SessionError) -> PyErr {
    new_err(session_class(&e), e.to_string())
}

pub(crate) fn replay_class(e: &ReplayError) -> Class {
    match e {
        ReplayError::Empty
        | ReplayError::NotFromTheStart(_)
        | ReplayError::Gaps(_)
        | ReplayError::NoConfig => Class::Log,
        ReplayError::Config(_) | ReplayError::Engine(_) => Class::Config,
        ReplayError::Session(s) => session_class(s),
    }
}

pub(crate) fn replay(e: ReplayError) -> PyErr {
    match e {
        ReplayError::Config(c) => config(c),
        e => new_err(replay_class(&e), e.to_string()),
    }
}

/// The engine is built from a configuration: whatever it refuses is the configuration's, at
/// the key or the section it stems from.
pub(crate) fn engine(e: antenna_core::engine::EngineError) -> PyErr {
    config(e.into_config_error())
}

/// The controller is built from a configuration, as the engine is.
pub(crate) fn control(e: antenna_core::control::ControlError) -> PyErr {
    engine(e.into())
}

/// The control system's design tool and filters refuse their arguments: each of these is a
/// Python argument's fault.
pub(crate) fn lti(e: antenna_core::lti::LtiError) -> PyErr {
    input(e.to_string())
}

pub(crate) fn fractional(e: antenna_core::fractional::FractionalError) -> PyErr {
    input(e.to_string())
}

pub(crate) fn design(e: antenna_core::control::design::DesignError) -> PyErr {
    input(e.to_string())
}

pub(crate) fn inner_design(e: antenna_core::control::inner::InnerDesignError) -> PyErr {
    input(e.to_string())
}

pub(crate) fn trajectory(e: antenna_core::trajectory::TrajectoryError) -> PyErr {
    input(e.to_string())
}

pub(crate) fn profile(e: antenna_core::exploration::profile::ProfileError) -> PyErr {
    input(e.to_string())
}

/// The detectors and the estimator are built from a configuration, or from the arguments
/// given beside it: a configuration's error names its key, the rest is the arguments'.
pub(crate) fn detector(e: antenna_core::estimation::contact::DetectorError) -> PyErr {
    input(e.to_string())
}

pub(crate) fn estimator(e: antenna_core::estimation::position::EstimatorError) -> PyErr {
    input(e.to_string())
}

pub(crate) fn hardware_class(e: &antenna_core::hardware::HardwareError) -> Class {
    use antenna_core::hardware::HardwareError as H;
    match e {
        H::Diverged { .. } => Class::TwinStopped,
        H::NonFiniteCommand { .. } => Class::Input,
        H::EndOfLog { .. } => Class::Log,
        H::Stale { .. }
        | H::Flooded { .. }
        | H::CommandsDropped { .. }
        | H::StopUnconfirmed { .. }
        | H::WatchdogTripped
        | H::SensorStatus { .. }
        | H::Io { .. }
        | H::Driver { .. }
        | H::Injected { .. } => Class::Antenna,
    }
}

pub(crate) fn hardware(e: antenna_core::hardware::HardwareError) -> PyErr {
    new_err(hardware_class(&e), e.to_string())
}

#[cfg(test)]
mod tests {
    use antenna_core::config::ConfigError as CoreConfig;
    use antenna_core::estimation::position::EstimatorError;
    use antenna_core::hardware::{Device, Divergence, HardwareError as H};
    use antenna_hw::session::DriveError;
    use antenna_twin::{FemError, TickInputError};

    use super::*;

    fn io(path: &str) -> CoreLogError {
        CoreLogError::Io {
            path: path.into(),
            source: std::io::Error::from(std::io::ErrorKind::NotFound),
        }
    }

    /// A log error of each kind that reading bytes gives: not MCAP at all, a damaged MCAP.
    fn read(bytes: &[u8]) -> CoreLogError {
        antenna_hw::logging::read_log_from_bytes(bytes).unwrap_err()
    }

    #[test]
    fn every_twin_error_maps_to_its_class() {
        let tick = TickInputError::NonFiniteVoltage {
            index: 1,
            value: f64::NAN,
        };
        let config = CoreConfig {
            key: "beam.length_m".into(),
            message: "must be positive".into(),
        };
        let cases = [
            (TwinError::Config(config), Class::Config),
            (TwinError::Fem(FemError::NoElements), Class::Config),
            (TwinError::Tick(tick), Class::Input),
            (
                TwinError::BatchRow {
                    row: 3,
                    cause: tick,
                },
                Class::Input,
            ),
            (
                TwinError::UnequalLengths {
                    angles: 3,
                    rates: 2,
                    accelerations: 3,
                },
                Class::Input,
            ),
            (TwinError::NonFiniteArcLength(f64::NAN), Class::Input),
            (
                TwinError::ArcLengthOffTheBeam {
                    arc_length_m: 5.0,
                    length_m: 0.98,
                },
                Class::Input,
            ),
            (TwinError::NoSuchPlane(2), Class::Input),
            (
                TwinError::DeflectionSize {
                    expected: 200,
                    q: 3,
                    qd: 3,
                },
                Class::Input,
            ),
            (TwinError::NonFiniteDeflection, Class::Input),
            (TwinError::NonFiniteImpulse(f64::INFINITY), Class::Input),
            (TwinError::NonFiniteForce(f64::NAN), Class::Input),
            (
                TwinError::UnknownSignal {
                    name: "tip".into(),
                    known: "tip_position_m".into(),
                },
                Class::Input,
            ),
            (
                TwinError::Calibration(EstimatorError::NoInformation),
                Class::Input,
            ),
            (
                TwinError::Diverged {
                    tick: 7,
                    cause: Divergence::NonFinite,
                },
                Class::TwinStopped,
            ),
        ];
        for (e, class) in cases {
            assert_eq!(twin_class(&e), class, "{e}");
        }
    }

    #[test]
    fn every_hardware_error_maps_to_its_class() {
        let cases = [
            (
                H::NonFiniteCommand {
                    index: 0,
                    value: f64::NAN,
                },
                Class::Input,
            ),
            (
                H::Stale {
                    device: Device::MotorBoard,
                    age_s: 0.1,
                    limit_s: 0.02,
                },
                Class::Antenna,
            ),
            (
                H::Flooded {
                    device: Device::ForceTorque,
                    per_tick: 32,
                    age_s: 0.02,
                    limit_s: 0.01,
                },
                Class::Antenna,
            ),
            (
                H::CommandsDropped {
                    device: Device::MotorBoard,
                    dropped: 3,
                    window: 64,
                    allowed: 2,
                },
                Class::Antenna,
            ),
            (
                H::StopUnconfirmed {
                    device: Device::MotorBoard,
                    waited_s: 0.05,
                    unsent: 9,
                },
                Class::Antenna,
            ),
            (H::WatchdogTripped, Class::Antenna),
            (H::SensorStatus { status: 4 }, Class::Antenna),
            (
                H::Io {
                    device: Device::ForceTorque,
                    operation: "recv",
                    kind: std::io::ErrorKind::Other,
                    errno: 5,
                },
                Class::Antenna,
            ),
            (
                H::Driver {
                    device: Device::Daq,
                    operation: "data_read",
                    code: 3,
                },
                Class::Antenna,
            ),
            (H::EndOfLog { ticks: 10 }, Class::Log),
            (
                H::Diverged {
                    tick: 1,
                    cause: Divergence::NonFinite,
                },
                Class::TwinStopped,
            ),
            (H::Injected { read: 3 }, Class::Antenna),
        ];
        for (e, class) in cases {
            assert_eq!(hardware_class(&e), class, "{e}");
        }
    }

    #[test]
    fn every_log_session_and_replay_error_maps_to_its_class() {
        let not_mcap = read(b"definitely not an mcap file");
        let mcap = CoreLogError::Mcap {
            path: "/bad.mcap".into(),
            source: mcap::McapError::BadFooter,
        };
        let logs = [
            (io("/nope.mcap"), Class::Storage),
            (
                CoreLogError::StoppedAt {
                    tick: 4,
                    source: Box::new(io("/full.mcap")),
                },
                Class::Storage,
            ),
            (not_mcap, Class::Log),
            (mcap, Class::Log),
        ];
        for (e, class) in &logs {
            assert_eq!(log_class(e), *class, "{e}");
        }
        let ipc = CoreIpcError::AlreadyPublishing("antenna/state".into());
        let sessions = [
            (
                SessionError::Drive(DriveError::EmptyReference),
                Class::Input,
            ),
            (SessionError::RecordWithoutPublishing, Class::Input),
            (SessionError::Ipc(ipc.clone()), Class::Ipc),
            (SessionError::Log(io("/ro/log.mcap")), Class::Storage),
            (
                SessionError::Record(RecordError::NoEngine {
                    prefix: "antenna".into(),
                    waited_s: 1.0,
                }),
                Class::Ipc,
            ),
            (SessionError::ThreadPanicked("tick"), Class::Antenna),
            (SessionError::LiveView("address in use".into()), Class::Ipc),
            (SessionError::NoLiveView, Class::Antenna),
        ];
        for (e, class) in &sessions {
            assert_eq!(session_class(e), *class, "{e}");
        }
        let config = CoreConfig {
            key: "control.mode".into(),
            message: "unknown".into(),
        };
        let replays = [
            (ReplayError::Empty, Class::Log),
            (ReplayError::NotFromTheStart(10), Class::Log),
            (ReplayError::Gaps(3), Class::Log),
            (ReplayError::NoConfig, Class::Log),
            (ReplayError::Config(config), Class::Config),
            (ReplayError::Session(SessionError::Ipc(ipc)), Class::Ipc),
        ];
        for (e, class) in &replays {
            assert_eq!(replay_class(e), *class, "{e}");
        }
        assert!(matches!(
            ReplayError::Engine(antenna_core::engine::EngineError::Estimator(
                EstimatorError::NoInformation
            )),
            ref e if replay_class(e) == Class::Config
        ));
    }
}
