"""Typed interface of the compiled engine (crates/antenna-py)."""

from collections.abc import Sequence
from os import PathLike
from typing import Any, final

import numpy as np
import numpy.typing as npt
from typing_extensions import Self

__all__ = [
    "layouts",
    "state_dtype",
    "describe_log",
    "log_contents",
    "recover_log",
    "replay_log",
    "Config",
    "Twin",
    "Engine",
    "Run",
    "coupling_torques",
    "world_to_rotated",
    "Controller",
    "paper_eq2_modes",
    "point_to_point",
    "profile",
    "beam_theory",
    "inner_loop_gains",
    "outer_loop_analysis",
    "open_loop_response",
    "frequency_grid",
    "design_eq7",
    "integer_equivalent",
    "fractional_discretisation",
    "tustin",
    "zoh",
    "joint_move",
    "BeamObserver",
    "BeamPositionEstimator",
    "ContactDetector",
    "calibrate_gravity_coefficient",
    "AntennaError",
    "ConfigError",
    "InputError",
    "TooLargeError",
    "TwinStopped",
    "LogError",
    "StorageError",
    "IpcError",
    "__version__",
]

__version__: str

class AntennaError(Exception):
    """The base of every error the antenna's engine raises."""

class ConfigError(AntennaError, ValueError):
    """A configuration that cannot be read or is not physical; ``key`` is its dotted key."""

    key: str

class InputError(AntennaError, ValueError):
    """An argument the engine refuses (NaN, a wrong shape, out of range, too large)."""

class TooLargeError(InputError, MemoryError):
    """A result that would not fit in memory, refused before any of it is allocated."""

class TwinStopped(AntennaError, RuntimeError):
    """The twin's state left the range its model holds in: ``run`` (an engine's run) or
    ``recording`` (an open-loop run) holds what ran before."""

    run: Run | None
    recording: dict[str, npt.NDArray[Any]] | None

class LogError(AntennaError, ValueError):
    """A log that cannot be read as an antenna log, or cannot be replayed."""

class StorageError(AntennaError, OSError):
    """A file that cannot be read or written."""

class IpcError(AntennaError, RuntimeError):
    """The engine's iceoryx2 services (a prefix another engine holds, say)."""

def paper_eq2_modes() -> list[tuple[float, float, float]]:
    """(natural frequency rad/s, damping ratio, residue N m/rad) of each mode of eq. (2)."""

def beam_theory(config: Config, modes: int = 3) -> list[tuple[float, float, float]]:
    """(natural frequency rad/s, coupling residue N m/rad, modal inertia kg m^2) per mode."""

def point_to_point(start: float, end: float, duration: float, times: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Smooth move sampled at ``times``: columns position, velocity, acceleration, jerk, snap."""

@final
class Config:
    """The antenna's configuration; its defaults are the paper's antenna."""

    def __new__(cls) -> Self: ...
    @staticmethod
    def default() -> Config: ...
    @staticmethod
    def paper_lab() -> Config: ...
    @staticmethod
    def from_toml(text: str) -> Config: ...
    @staticmethod
    def load(path: str | PathLike[str]) -> Config: ...
    @staticmethod
    def from_dict(data: dict[str, Any]) -> Config: ...
    @property
    def tick_s(self) -> float: ...
    def to_toml(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...
    def updated(self, overrides: dict[str, Any]) -> Config: ...
    def __eq__(self, other: object, /) -> bool: ...

_Recording = dict[str, npt.NDArray[Any]]

@final
class Twin:
    """The digital twin: a finite-element (or modal) beam on two motors, with sensors."""

    def __new__(cls, config: Config | None = None) -> Self: ...
    @property
    def config(self) -> Config: ...
    @property
    def tick(self) -> int: ...
    @property
    def time_s(self) -> float: ...
    @property
    def tick_s(self) -> float: ...
    @property
    def dofs_per_plane(self) -> int: ...
    def natural_frequencies(self) -> npt.NDArray[np.float64]: ...
    def add_object(self, object: dict[str, Any]) -> None: ...
    def clear_objects(self) -> None: ...
    def reset(self) -> None: ...
    def run_voltages(
        self,
        voltages: npt.ArrayLike,
        points: npt.ArrayLike | None = None,
        signals: Sequence[str] | None = None,
    ) -> _Recording: ...
    def run_prescribed(
        self,
        theta: npt.ArrayLike,
        rate: npt.ArrayLike | None = None,
        accel: npt.ArrayLike | None = None,
        points: npt.ArrayLike | None = None,
        signals: Sequence[str] | None = None,
    ) -> _Recording: ...
    def point_position(self, s: float) -> npt.NDArray[np.float64]: ...
    def beam_shape(self, n: int = 50) -> npt.NDArray[np.float64]: ...
    def set_deflection(self, plane: int, q: npt.NDArray[np.float64], qd: npt.NDArray[np.float64]) -> None: ...
    def tip_load_deflection(self, plane: int, force_n: float) -> npt.NDArray[np.float64]: ...
    def deflection_energy(self) -> float: ...
    def frame(self) -> dict[str, Any]: ...
    def apply_impulse(self, plane: int, arc_length_m: float, impulse_n_s: float) -> None: ...
    def run(
        self,
        seconds: float | None = None,
        *,
        engine: Engine | None = None,
        reference: npt.ArrayLike | None = None,
        mode_switches: Sequence[tuple[int, str]] | None = None,
        explore: bool = False,
        points: npt.ArrayLike | None = None,
        truth: Sequence[str] | None = None,
        log: str | PathLike[str] | None = None,
        prefix: str | None = None,
    ) -> Run:
        """The engine on the twin through the robot's runner (simulated clock): follow
        ``reference`` (shape (ticks, 2, 3..5)) with ``mode_switches``, or run the exploration
        task (``explore``), or hold still for ``seconds``."""

@final
class Engine:
    """Detectors, position estimator, exploration task and controller, stepped together; one
    engine carried through several runs keeps its state."""

    def __new__(cls, config: Config | None = None) -> Self: ...
    @property
    def config(self) -> Config: ...
    @property
    def mode(self) -> str: ...
    @property
    def controller_fault(self) -> str | None: ...
    @property
    def task_phase(self) -> str | None: ...
    @property
    def task_running(self) -> bool: ...

@final
class Run:
    """A run of the engine on the twin: every tick's state, the twin's truth beside it, the
    taps and how it ended."""

    @property
    def states(self) -> npt.NDArray[Any]:
        """Every tick's ``AntennaState``, a structured array (``antenna.logs.state_dtype()``)."""
    @property
    def truth(self) -> dict[str, npt.NDArray[Any]]:
        """The twin's truth at each state's tick, and the world positions of the points."""
    @property
    def taps(self) -> list[dict[str, Any]]: ...
    @property
    def report(self) -> dict[str, Any]:
        """ "ticks", "states", "end", "fault", "fault_tick", "operator_stop", "motors_stopped",
        "task_finished", "missed", "stop_reason", "sweep_direction", "phase_names"."""
    @property
    def log(self) -> dict[str, Any] | None:
        """The written log's summary; ``{"error": why}`` when writing it failed (the run then
        raises a ``StorageError`` whose ``run`` is this one); None without a log."""
    def __len__(self) -> int: ...

def state_dtype() -> np.dtype[Any]:
    """The numpy dtype of one ``AntennaState`` as the engine lays it out."""

def coupling_torques(torque_nm: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Gamma_1, Gamma_2 of sensor torques about X', Y', Z' (shape (n, 3) or (3,))."""

def world_to_rotated(theta_rad: npt.ArrayLike, world: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """World vectors (n, 3) in the rotated frame X', Y', Z' of the motor angles (n, 2)."""

_Lag = dict[str, float]

@final
class Controller:
    """The controllers of section 3.2 for both axes (modes motor_only, complete, integer)."""

    def __new__(cls, config: Config | None = None) -> Self: ...
    @property
    def mode(self) -> str: ...
    @mode.setter
    def mode(self, mode: str) -> None: ...
    @property
    def fault(self) -> str | None: ...
    @property
    def tick_s(self) -> float: ...
    @property
    def friction_estimate_v(self) -> tuple[float, float]: ...
    def start_at(self, theta: npt.ArrayLike) -> None: ...
    def step(
        self, reference: npt.ArrayLike, encoder_rad: npt.ArrayLike, coupling_torque_nm: npt.ArrayLike
    ) -> dict[str, Any]: ...
    def fractional_controller(self) -> _Lag: ...
    def integer_controller(self) -> _Lag: ...
    def inner_gains(self, axis: int) -> dict[str, float]: ...
    def inner_discrete(self, axis: int) -> dict[str, Any]: ...
    def coefficients(self) -> dict[str, Any]: ...
    def time_ticks(
        self, reference: npt.ArrayLike, encoder_rad: npt.ArrayLike, coupling_torque_nm: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

_Plant = str | Config

def inner_loop_gains(config: Config, axis: int) -> dict[str, float]:
    """Eq. (4) by pole placement for motor ``axis``: a0, a1, a2, b0, b1, h (Table 3)."""

def outer_loop_analysis(controller: _Lag | None = None, plant: _Plant | None = None) -> dict[str, Any]:
    """Crossovers and margins, spillover, return difference, stability, closed-loop modes."""

def open_loop_response(
    omegas: npt.ArrayLike, controller: _Lag | None = None, plant: _Plant | None = None
) -> npt.NDArray[np.complex128]: ...
def frequency_grid(low: float, high: float, points: int, plant: _Plant | None = None) -> npt.NDArray[np.float64]: ...
def design_eq7(
    order: float, phase_margin_deg: float, crossover_rad_s: float, plant: _Plant | None = None
) -> dict[str, float]: ...
def integer_equivalent(controller: _Lag | None = None, plant: _Plant | None = None) -> _Lag: ...
def fractional_discretisation(
    method: str,
    controller: _Lag | None = None,
    sample_time_s: float = 1e-3,
    memory: int = 1000,
    band_low_rad_s: float = 0.1,
    band_high_rad_s: float = 300.0,
    omegas: npt.ArrayLike | None = None,
    time_samples: int = 0,
) -> dict[str, Any]: ...
def tustin(
    num: list[float], den: list[float], sample_time_s: float, prewarp_rad_s: float | None = None
) -> tuple[list[float], list[float]]: ...
def zoh(num: list[float], den: list[float], sample_time_s: float) -> tuple[list[float], list[float]]: ...
def profile(points_m: npt.ArrayLike, sweep_direction: float, min_depth_m: float) -> dict[str, Any]:
    """Heights, depths and residuals of the points (sorted by height), the surface line and
    the grooves deeper than ``min_depth_m``."""

def joint_move(
    start: npt.ArrayLike,
    end: npt.ArrayLike,
    duration: float,
    ticks: int,
    start_time_s: float = 0.0,
    tick_s: float | None = None,
) -> npt.NDArray[np.float64]:
    """Shape (ticks, 2, 5): per axis position, velocity, acceleration, jerk, snap."""

def calibrate_gravity_coefficient(config: Config) -> float:
    """mu of eq. (13), fitted against the twin resting under gravity at several attitudes."""

@final
class BeamPositionEstimator:
    """Eq. (14)/(19) ("first_mode") or eq. (20) ("lumped"); mu calibrated on the twin if omitted."""

    def __new__(
        cls, config: Config | None = None, model: str = "first_mode", gravity_coefficient: float | None = None
    ) -> Self: ...
    @property
    def gravity_coefficient(self) -> float: ...
    def coefficient(self, x: float) -> float: ...
    def deflection_terms(self, x: float) -> tuple[float, float]: ...
    def shape_terms(self, x: float) -> tuple[float, float, float]: ...
    def estimate(self, x: float, motor_angles_rad: npt.ArrayLike, coupling_torque_nm: npt.ArrayLike) -> dict[str, Any]:
        """{"deflection_m": (ticks, 2), "position_m": (ticks, 3), "valid": (ticks,)}."""
    def time_ticks(
        self, motor_angles_rad: npt.ArrayLike, coupling_torque_nm: npt.ArrayLike
    ) -> npt.NDArray[np.float64]: ...

@final
class BeamObserver:
    """The dynamic observer: a Kalman filter on three modes of each plane (estimation::observer)."""

    def __new__(cls, config: Config | None = None) -> Self: ...
    def gains(self) -> npt.NDArray[np.float64]: ...
    def run(
        self,
        encoder_rad: npt.ArrayLike,
        voltage_v: npt.ArrayLike,
        coupling_torque_nm: npt.ArrayLike,
        points: list[float],
        contact_arc_m: npt.ArrayLike | None = None,
    ) -> dict[str, npt.NDArray[np.float64]]:
        """From rest over recorded samples: positions, velocities, deflections at ``points``."""

    def time_ticks(
        self, encoder_rad: npt.ArrayLike, voltage_v: npt.ArrayLike, coupling_torque_nm: npt.ArrayLike
    ) -> npt.NDArray[np.float64]: ...

@final
class ContactDetector:
    """The four contact detectors (r, dr, s, ds) of sections 4.2 and 6.3, and eq. (18)."""

    def __new__(cls, config: Config | None = None, thresholds: list[float] | None = None) -> Self: ...
    @property
    def thresholds(self) -> list[float]: ...
    def coefficients(self) -> dict[str, Any]: ...
    def run(
        self,
        tick: npt.ArrayLike,
        encoder_rad: npt.ArrayLike,
        torque_nm: npt.ArrayLike,
        force_n: npt.ArrayLike,
        start: bool = True,
    ) -> dict[str, npt.NDArray[Any]]: ...
    def locate_contact(
        self,
        torque_nm: npt.ArrayLike,
        force_n: npt.ArrayLike,
        attitude_rad: npt.ArrayLike,
        samples: int = 1,
        min_force_n: float = 0.005,
        max_arc_std_m: float = 0.02,
    ) -> dict[str, Any]:
        """The contact from the whole wrench and the beam's deflection (estimation::wrench_contact)."""

    def contact_point(
        self, torque_nm: npt.ArrayLike, force_n: npt.ArrayLike, attitude_rad: npt.ArrayLike, min_force_n: float = 0.02
    ) -> dict[str, npt.NDArray[Any]]: ...
    def time_ticks(
        self,
        estimator: BeamPositionEstimator,
        tick: npt.ArrayLike,
        encoder_rad: npt.ArrayLike,
        torque_nm: npt.ArrayLike,
        force_n: npt.ArrayLike,
    ) -> npt.NDArray[np.float64]: ...

def layouts() -> dict[str, dict[str, Any]]:
    """The Rust layouts of the shared-memory payloads ("AntennaState", "AntennaCommand",
    "CommandReply"): type_name, size, alignment, version and fields (name, type, count, offset)."""

def describe_log(path: str | PathLike[str]) -> str:
    """A log's channels, counts, duration, gaps, truncation and damage, in words (``antenna info``)."""

def log_contents(path: str | PathLike[str]) -> dict[str, Any]:
    """The Rust reader's reading of a log: "states" (their bytes), "events", "whole_chunks",
    "damaged" (dicts: offset, opcode, kind, reason, resumed_at) and "truncated"."""

def recover_log(path: str | PathLike[str], out: str | PathLike[str]) -> dict[str, Any]:
    """Rewrite a cut or damaged log of every chunk that verifies (``antenna recover``); "damaged"
    lists the records skipped."""

def replay_log(path: str | PathLike[str], config: Config | None = None) -> dict[str, Any]:
    """Replay a log through a new engine; "mismatched_ticks", the first differing tick, and
    "stopped_at_gap" (the last tick replayed and the states missing after it, for a damaged log)."""
