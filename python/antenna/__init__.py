"""A 2-DOF robotic sensing antenna: the Rust engine, from Python.

Everything numerical runs in the compiled engine (``antenna._engine``); this package adds
experiments, the paper's reproductions, plots and the command line.

>>> import antenna
>>> twin = antenna.Twin(antenna.Config())
>>> twin.natural_frequencies()[:3]  # doctest: +SKIP
array([ 16.4...,  103.2...,  289.1...])
"""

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
from antenna.logs import Log, read_log

__all__ = [
    "Log",
    "read_log",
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
