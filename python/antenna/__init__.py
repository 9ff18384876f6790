"""A 2-DOF robotic sensing antenna: the Rust engine, from Python.

Everything numerical runs in the compiled engine (``antenna._engine``); this package adds
experiments, the paper's reproductions, plots and the command line. Importing it needs numpy
only: reading logs (:func:`read_log`) needs the ``analysis`` extra, figures the ``plots`` extra,
and each is imported when first used.

>>> import antenna
>>> twin = antenna.Twin(antenna.Config())
>>> twin.natural_frequencies()[:3]  # doctest: +SKIP
array([ 16.4...,  103.2...,  289.1...])
"""

from typing import TYPE_CHECKING, Any

from antenna import objects
from antenna._engine import (
    AntennaError,
    BeamObserver,
    BeamPositionEstimator,
    Config,
    ConfigError,
    ContactDetector,
    Controller,
    Engine,
    InputError,
    IpcError,
    LogError,
    Run,
    StorageError,
    TooLargeError,
    Twin,
    TwinStopped,
    __version__,
    beam_theory,
    calibrate_gravity_coefficient,
    coupling_torques,
    describe_log,
    design_eq7,
    fractional_discretisation,
    frequency_grid,
    inner_loop_gains,
    integer_equivalent,
    joint_move,
    open_loop_response,
    outer_loop_analysis,
    paper_eq2_modes,
    point_to_point,
    recover_log,
    replay_log,
    tustin,
    world_to_rotated,
    zoh,
)
from antenna.extras import MissingExtra
from antenna.recording import Recording

if TYPE_CHECKING:
    from antenna.bringup.calibrate import calibrate
    from antenna.bringup.design import design
    from antenna.bringup.identify import identify
    from antenna.bringup.verify import verify
    from antenna.logs import Log, read_log

# Imported on first use: the log reader needs mcap and zstandard, the bring-up steps scipy (the
# ``analysis`` extra).
_LAZY = {
    "Log": "antenna.logs",
    "read_log": "antenna.logs",
    "identify": "antenna.bringup",
    "design": "antenna.bringup",
    "calibrate": "antenna.bringup",
    "verify": "antenna.bringup",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'antenna' has no attribute {name!r}")


__all__ = [
    "Log",
    "read_log",
    "identify",
    "design",
    "calibrate",
    "verify",
    "MissingExtra",
    "Recording",
    "describe_log",
    "recover_log",
    "replay_log",
    "AntennaError",
    "BeamObserver",
    "BeamPositionEstimator",
    "Config",
    "ContactDetector",
    "ConfigError",
    "Controller",
    "Engine",
    "InputError",
    "IpcError",
    "LogError",
    "Run",
    "StorageError",
    "TooLargeError",
    "Twin",
    "TwinStopped",
    "__version__",
    "beam_theory",
    "calibrate_gravity_coefficient",
    "coupling_torques",
    "design_eq7",
    "fractional_discretisation",
    "frequency_grid",
    "inner_loop_gains",
    "integer_equivalent",
    "joint_move",
    "objects",
    "open_loop_response",
    "outer_loop_analysis",
    "paper_eq2_modes",
    "point_to_point",
    "tustin",
    "world_to_rotated",
    "zoh",
]
