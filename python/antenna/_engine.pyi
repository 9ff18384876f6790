"""The compiled engine (crates/antenna-py): the twin, the engine, controllers and estimators.

Everything numerical runs here, in Rust; arrays cross without per-element Python calls, and the
long calls (runs, sweeps) release the GIL. Errors are one tree under :class:`AntennaError`, each
class also the built-in a Python user would catch. SI units everywhere.
"""

from collections.abc import Mapping, Sequence
from os import PathLike
from typing import Any, final

import numpy as np
import numpy.typing as npt
from typing_extensions import Self

from antenna.recording import Recording
from antenna.results import (
    ControlStep,
    Design,
    Discretisation,
    InnerDiscrete,
    InnerGains,
    Lag,
    LogContents,
    LogFailure,
    LogSummary,
    LoopAnalysis,
    Profile,
    RecoverReport,
    ReplayReport,
    RunReport,
    SensorFrame,
    Tap,
)

__all__ = [
    "_restore",
    "layouts",
    "state_dtype",
    "describe_log",
    "log_contents",
    "recover_log",
    "replay_log",
    "scene_messages",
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
    "experiment",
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
    recording: Recording | None

class LogError(AntennaError, ValueError):
    """A log that cannot be read as an antenna log, or cannot be replayed."""

class StorageError(AntennaError, OSError):
    """A file that cannot be read or written."""

class IpcError(AntennaError, RuntimeError):
    """The engine's iceoryx2 services (a prefix another engine holds, say)."""

def paper_eq2_modes() -> list[tuple[float, float, float]]:
    """The modes of the paper's identified model of the coupling torque, eq. (2).

    Returns
    -------
    list of tuple of float
        Per mode: natural frequency (rad/s), damping ratio and residue (N m/rad).
    """

def beam_theory(config: Config, modes: int = 3) -> list[tuple[float, float, float]]:
    """Euler-Bernoulli theory of the configured beam, clamped at the base (eq. 9).

    Parameters
    ----------
    config : Config
        The antenna whose beam (length, radius, density, Young modulus, tip mass) is analysed:
        with a tip mass, the modes of the clamped beam that carries it at its free end.
    modes : int, default 3
        How many modes, from the first.

    Returns
    -------
    list of tuple of float
        Per mode: natural frequency (rad/s), coupling residue (N m/rad) and rotational modal
        inertia (kg m^2); empty for 0 modes.
    """

def _restore(kind: str, state: bytes) -> Any:
    """The engine value of ``kind`` pickled as ``state`` (what the values' ``__reduce__`` names).

    Parameters
    ----------
    kind : str
        ``"Twin"``, ``"Controller"``, ``"ContactDetector"``, ``"BeamObserver"`` or
        ``"BeamPositionEstimator"``.
    state : bytes
        The state: a header (the kind, the engine's version, a CRC-32) and the value's fields.

    Returns
    -------
    Twin or Controller or ContactDetector or BeamObserver or BeamPositionEstimator
        The value, as it was when pickled.

    Raises
    ------
    InputError
        When the state is damaged, cut, another kind's, another engine version's, or not an
        engine state at all.
    """

def point_to_point(start: float, end: float, duration: float, times: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """A smooth point-to-point move of one axis, with analytic derivatives up to the fourth.

    Parameters
    ----------
    start, end : float
        Where the move starts and ends (rad).
    duration : float
        How long it takes (s); before 0 it rests at ``start``, after ``duration`` at ``end``.
    times : array_like
        The times (s) at which it is sampled, shape (n,).

    Returns
    -------
    numpy.ndarray
        Shape (n, 5): position, velocity, acceleration, jerk and snap.

    Raises
    ------
    InputError
        On a non-finite value or a duration that is not positive.
    """

@final
class Config:
    """The antenna's configuration; its defaults are the paper's antenna (Tables 1-2, eq. 2).

    One type for the robot (TOML) and Python (dicts). Unknown keys and non-physical values are
    refused with a :class:`ConfigError` that names the dotted key. ``config/paper-antenna.toml``
    writes the defaults out, with every key explained.
    """

    def __new__(cls) -> Self: ...
    @staticmethod
    def default() -> Config:
        """The paper's antenna on the ideal twin (the same as ``Config()``).

        Returns
        -------
        Config
            The default configuration.
        """
    @staticmethod
    def paper_lab() -> Config:
        """The laboratory profile (``config/paper-lab.toml``).

        The paper's antenna with the bench's physics that the ideal twin leaves out: friction,
        the structure's band noise, a sample of latency of the force/torque reading.

        Returns
        -------
        Config
            The laboratory configuration.
        """
    @staticmethod
    def from_toml(text: str) -> Config:
        """Read a configuration from TOML text; missing keys take their defaults.

        Parameters
        ----------
        text : str
            The TOML document.

        Returns
        -------
        Config
            The configuration it describes.

        Raises
        ------
        ConfigError
            On a syntax error, an unknown key or a value out of its physical range (``key``
            names it).
        """
    @staticmethod
    def load(path: str | PathLike[str]) -> Config:
        """Read a configuration file (TOML, at most 1 MiB, a regular file).

        Parameters
        ----------
        path : str or os.PathLike
            The file.

        Returns
        -------
        Config
            The configuration it describes.

        Raises
        ------
        StorageError
            When the file cannot be read (or is not a regular file).
        ConfigError
            When its content is not a valid configuration.
        """
    @staticmethod
    def from_dict(data: dict[str, Any]) -> Config:
        """A configuration from nested dicts shaped as the TOML sections.

        Parameters
        ----------
        data : dict
            For example ``{"control": {"mode": "motor_only"}}``; missing keys take their
            defaults.

        Returns
        -------
        Config
            The configuration it describes.

        Raises
        ------
        ConfigError
            On an unknown key or a value of the wrong type or out of range.
        """
    @property
    def tick_s(self) -> float:
        """The control period (s): the tick of every run."""
    def to_toml(self) -> str:
        """The whole configuration as TOML text (``Config.from_toml`` reads it back equal).

        Returns
        -------
        str
            The TOML document.
        """
    def to_dict(self) -> dict[str, Any]:
        """The whole configuration as nested dicts (``Config.from_dict`` reads it back equal).

        Returns
        -------
        dict
            One dict per section.
        """
    def updated(self, overrides: dict[str, Any]) -> Config:
        """A copy with ``overrides`` merged in, checked as a whole.

        Parameters
        ----------
        overrides : dict
            Nested dicts of the keys to change, e.g. ``{"beam": {"length_m": 0.5}}``.

        Returns
        -------
        Config
            The new configuration; this one is unchanged.

        Raises
        ------
        ConfigError
            On an unknown key or a value the new configuration cannot take.
        """
    def __eq__(self, other: object, /) -> bool: ...

_Recording = Recording

@final
class Twin:
    """The digital twin: a finite-element (or modal) beam on two motors, with sensors and objects.

    A ``Hardware`` backend like the robot's drivers: the engine reads its encoders, its
    force/torque sensor and its limit switches, and writes its motor voltages, one 1 ms tick at
    a time; its ground truth (the beam's shape, the contacts) is recorded beside. The same seed
    gives bit-identical runs.

    Parameters
    ----------
    config : Config, optional
        The antenna, its sensors and the objects to touch (the paper's antenna by default).

    Raises
    ------
    ConfigError
        When the configuration cannot build a twin.
    """

    def __new__(cls, config: Config | None = None) -> Self: ...
    @property
    def config(self) -> Config:
        """The configuration the twin was built from."""
    @property
    def tick(self) -> int:
        """Ticks run since it was built or reset."""
    @property
    def time_s(self) -> float:
        """Simulated time since it was built or reset (s)."""
    @property
    def tick_s(self) -> float:
        """The tick (s): 1 ms for the paper's antenna."""
    @property
    def dofs_per_plane(self) -> int:
        """The beam model's coordinates in each bending plane."""
    def natural_frequencies(self) -> npt.NDArray[np.float64]:
        """The model's clamped-beam natural frequencies (the first mode's is 16.4 rad/s).

        Returns
        -------
        numpy.ndarray
            Natural frequencies (rad/s), lowest first.
        """
    def add_object(self, object: dict[str, Any]) -> None:
        """Place a rigid object to touch.

        Parameters
        ----------
        object : dict
            The object in the configuration's ``objects`` format, as :mod:`antenna.objects`
            makes them.

        Raises
        ------
        ConfigError
            When the object is not one the twin knows, or not physical.
        """
    def clear_objects(self) -> None:
        """Remove every object."""
    def reset(self) -> None:
        """Back to the initial state: at rest, tick 0, noise reseeded; the objects stay."""
    def run_voltages(
        self,
        voltages: npt.ArrayLike,
        points: npt.ArrayLike | None = None,
        signals: Sequence[str] | None = None,
    ) -> _Recording:
        """Run open loop: one tick per row of motor voltages. Releases the GIL.

        Parameters
        ----------
        voltages : array_like
            Shape (ticks, 2): the azimuth and attitude motors' voltages (V).
        points : array_like, optional
            Arc lengths (m) whose world positions are recorded (``point_positions_m``).
        signals : sequence of str, optional
            The signals to keep (every signal when omitted); an unknown name is refused with
            the list of known ones.

        Returns
        -------
        dict of str to numpy.ndarray
            One array per signal, shape (ticks,) or (ticks, components): ``encoder_rad``,
            ``torque_nm``, ``force_n``, ``tip_position_m``, ``contact_active``, ...

        Raises
        ------
        InputError
            On a wrong shape, a non-finite value or an unknown signal.
        TwinStopped
            When the beam's state leaves its model's range; its ``recording`` holds the ticks
            before.
        """
    def run_prescribed(
        self,
        theta: npt.ArrayLike,
        rate: npt.ArrayLike | None = None,
        accel: npt.ArrayLike | None = None,
        points: npt.ArrayLike | None = None,
        signals: Sequence[str] | None = None,
    ) -> _Recording:
        """Run with the motors' motion imposed (identification experiments). Releases the GIL.

        Parameters
        ----------
        theta : array_like
            Shape (ticks, 2): the motor angles (rad).
        rate : array_like, optional
            Their rates (rad/s); central differences of ``theta`` when omitted.
        accel : array_like, optional
            Their accelerations (rad/s^2); central differences of the rates when omitted.
        points : array_like, optional
            Arc lengths (m) whose world positions are recorded.
        signals : sequence of str, optional
            The signals to keep (every signal when omitted).

        Returns
        -------
        dict of str to numpy.ndarray
            One array per signal, as :meth:`run_voltages` returns them.

        Raises
        ------
        InputError
            On a wrong shape, a non-finite value or an unknown signal.
        TwinStopped
            When the beam's state leaves its model's range.
        """
    def point_position(self, s: float) -> npt.NDArray[np.float64]:
        """Where a point of the beam is now, in the world.

        Parameters
        ----------
        s : float
            Its arc length from the base (m), clamped to the beam.

        Returns
        -------
        numpy.ndarray
            Its world position (m), shape (3,).
        """
    def beam_shape(self, n: int = 50) -> npt.NDArray[np.float64]:
        """The beam's shape now: points evenly spread from the base to the tip.

        Parameters
        ----------
        n : int, default 50
            How many points (at least 2).

        Returns
        -------
        numpy.ndarray
            World positions (m), shape (n, 3).

        Raises
        ------
        InputError
            When ``n`` is below 2.
        """
    def set_deflection(self, plane: int, q: npt.NDArray[np.float64], qd: npt.NDArray[np.float64]) -> None:
        """Impose a deflection and its rate in one bending plane, in the model's coordinates.

        Parameters
        ----------
        plane : int
            0 for the azimuthal plane, 1 for the attitude plane.
        q, qd : numpy.ndarray
            The coordinates and their rates, each of length :attr:`dofs_per_plane`.

        Raises
        ------
        InputError
            On a wrong plane, length or a non-finite value.
        """
    def tip_load_deflection(self, plane: int, force_n: float) -> npt.NDArray[np.float64]:
        """The static deflection under a transverse force at the tip.

        Parameters
        ----------
        plane : int
            0 for the azimuthal plane, 1 for the attitude plane.
        force_n : float
            The tip force (N).

        Returns
        -------
        numpy.ndarray
            The model's coordinates of that deflection (for :meth:`set_deflection`).
        """
    def deflection_energy(self) -> float:
        """The deflection's kinetic plus elastic energy now.

        Returns
        -------
        float
            Energy (J).
        """
    def frame(self) -> SensorFrame:
        """The sensors' reading as of now.

        Returns
        -------
        dict
            ``encoder_rad`` (2,), ``force_n`` (3,), ``torque_nm`` (3,) and
            ``wrench_saturated``.
        """
    def apply_impulse(self, plane: int, arc_length_m: float, impulse_n_s: float) -> None:
        """Strike the beam: a transverse impulse taken with the base held; the motors stay still.

        Parameters
        ----------
        plane : int
            0 for the azimuthal plane, 1 for the attitude plane.
        arc_length_m : float
            Where along the beam (m).
        impulse_n_s : float
            The impulse (N s); 4e-4 at the tip is the damping identification's blow.

        Raises
        ------
        InputError
            On a wrong plane or a non-finite value.
        """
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
        bag: str | PathLike[str] | None = None,
        foxglove: str | None = None,
    ) -> Run:
        """Run the engine on the twin through the robot's runner, on a simulated clock.

        What drives the engine: a ``reference`` to follow, or the exploration task
        (``explore``), or neither (it holds still for ``seconds``). Deterministic: the same
        configuration and seed give the same states bit for bit. Releases the GIL.

        Parameters
        ----------
        seconds : float, optional
            How long to run; it also bounds the other drives (default: the reference's length,
            600 s for a task).
        engine : Engine, optional
            The engine to run, carried from one run to the next (default: a new one of the
            twin's configuration).
        reference : array_like, optional
            Shape (ticks, 2, 3..5): per axis the tip angle phi* (rad) and its derivatives, as
            :func:`joint_move` makes it.
        mode_switches : sequence of (int, str), optional
            ``(tick, mode)`` pairs: the control mode switched before that tick (a reference
            is needed).
        explore : bool, default False
            Run the configuration's exploration task to its end.
        points : array_like, optional
            Arc lengths (m) whose world positions the truth records.
        truth : sequence of str, optional
            The twin's signals recorded beside the states (default: every signal no sensor
            sees; ``[]`` for none).
        log : str or os.PathLike, optional
            Write the run to this MCAP file, as the robot's recorder would; its 3D scenes
            draw the twin's true beam beside the estimated one.
        prefix : str, optional
            Publish the run on iceoryx2 under this prefix.
        bag : str or os.PathLike, optional
            Write the run as a rosbag2 directory instead of ``log`` (made if missing):
            ``metadata.yaml`` and the MCAP file ``NAME_0.mcap``, the log without its JSON
            events (its events are its ``/rosout`` lines).
        foxglove : str, optional
            Serve the live view in Foxglove (its WebSocket protocol) on ``"ADDR:PORT"`` or a
            port alone on 127.0.0.1, for the run's length, as ``antenna run --foxglove`` does.
            A simulated run goes faster than real time: the view drops the states it cannot
            keep up with (``run.report["live_view"]`` counts them).

        Returns
        -------
        Run
            Every tick's state, the twin's truth beside it, the taps and how it ended.

        Raises
        ------
        InputError
            On a wrong shape, a switch without a reference or an unknown mode or signal, or
            both ``log`` and ``bag``.
        TwinStopped
            When the beam's state leaves its model's range; its ``run`` holds the ticks before.
        StorageError
            When the log cannot be written; its ``run`` holds the run.
        IpcError
            When the prefix's services cannot be created, or the live view cannot listen on
            ``foxglove``'s address.
        """

@final
class Engine:
    """Detectors, position estimator, observer, exploration task and controller, stepped together.

    One engine carried through several runs keeps its state (its filters, its mode, its task),
    as on the robot.

    Parameters
    ----------
    config : Config, optional
        The antenna and the engine's settings (the paper's antenna by default).

    Raises
    ------
    ConfigError
        When the configuration cannot build an engine.
    """

    def __new__(cls, config: Config | None = None) -> Self: ...
    @property
    def config(self) -> Config:
        """The configuration the engine was built from."""
    @property
    def mode(self) -> str:
        """The control mode it holds under: ``"motor_only"``, ``"complete"`` or ``"integer"``."""
    @property
    def controller_fault(self) -> str | None:
        """The controller's latched fault, or None."""
    @property
    def task_phase(self) -> str | None:
        """The exploration task's phase, or None without a task."""
    @property
    def task_running(self) -> bool:
        """Whether a task runs (has not finished)."""

@final
class Run:
    """A run of the engine on the twin: every tick's state, the twin's truth beside it, the
    taps and how it ended."""

    @property
    def states(self) -> npt.NDArray[Any]:
        """Every tick's ``AntennaState``, a structured array (``antenna.logs.state_dtype()``)."""
    @property
    def truth(self) -> Recording:
        """The twin's truth at each state's tick, and the world positions of the points."""
    @property
    def taps(self) -> list[Tap]:
        """The exploration task's taps: ``outcome``, ``position_m``, ``arc_length_m``,
        ``confident``, ``detection_tick``, ``located`` (the whole-wrench contact) and ``truth``
        (the twin's contact), among others."""
    @property
    def report(self) -> RunReport:
        """How the run ended: ``ticks``, ``end``, ``fault``, ``fault_tick``, ``operator_stop``,
        ``motors_stopped``, ``task_finished``, ``missed``, ``stop_reason``,
        ``sweep_direction``, ``phase_names``."""
    @property
    def log(self) -> LogSummary | LogFailure | None:
        """The written log's summary; ``{"error": why}`` when writing it failed (the run then
        raises a ``StorageError`` whose ``run`` is this one); None without a log."""
    def to_pandas(self) -> Any:
        """The states as a pandas ``DataFrame`` indexed by ``time_s`` (array fields become
        columns ``NAME_0``, ...; needs the ``analysis`` extra).

        Returns
        -------
        pandas.DataFrame
            One row per tick.
        """
    def __len__(self) -> int: ...

def state_dtype() -> np.dtype[Any]:
    """The numpy dtype of one ``AntennaState`` as the engine lays it out.

    Returns
    -------
    numpy.dtype
        A structured dtype, field for field the Rust ``#[repr(C)]`` payload.
    """

def coupling_torques(torque_nm: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """The coupling torques Gamma_1, Gamma_2 of sensor torques, as the engine reads them.

    Parameters
    ----------
    torque_nm : array_like
        Torques about X', Y', Z' (N m), shape (n, 3) or (3,).

    Returns
    -------
    numpy.ndarray
        Gamma_1, Gamma_2 (N m, signed as ``antenna_core::frames``), shape (n, 2) or (2,).

    Raises
    ------
    InputError
        On a wrong shape.
    """

def world_to_rotated(theta_rad: npt.ArrayLike, world: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """World vectors in the rotated sensor frame X', Y', Z' of the motor angles.

    Parameters
    ----------
    theta_rad : array_like
        Motor angles (azimuth, attitude; rad), shape (n, 2).
    world : array_like
        Vectors in the world frame X, Y, Z, shape (n, 3).

    Returns
    -------
    numpy.ndarray
        The same vectors in X', Y', Z', shape (n, 3).

    Raises
    ------
    InputError
        On wrong or mismatched shapes.
    """

# A controller handed in: a Lag's keys (a plain dict of them will do).
_LagIn = Lag | Mapping[str, float]

@final
class Controller:
    """The controllers of section 3.2 for both axes, stepped one tick at a time.

    Inner motor loops (eqs. 3-5, pole placement) and the outer vibration-damping loop of
    Fig. 5b, in one of three modes switchable without a bump: ``motor_only`` (the paper's
    baseline), ``complete`` (with the fractional controller of eq. 8) and ``integer`` (its
    integer-order equivalent). A non-finite input, or a motor saturated for 0.25 s, latches a
    fault and zero volts.

    Parameters
    ----------
    config : Config, optional
        The antenna and its ``[control]`` section (the paper's antenna by default).

    Raises
    ------
    ConfigError
        When the configuration cannot build a controller.
    """

    def __new__(cls, config: Config | None = None) -> Self: ...
    @property
    def mode(self) -> str:
        """The control mode; setting an unknown one raises :class:`InputError`."""
    @mode.setter
    def mode(self, mode: str) -> None: ...
    @property
    def fault(self) -> str | None:
        """The latched fault, or None."""
    @property
    def tick_s(self) -> float:
        """The control period (s)."""
    @property
    def friction_estimate_v(self) -> tuple[float, float]:
        """The friction compensation's learnt amplitudes (V), per motor."""
    def start_at(self, theta: npt.ArrayLike) -> None:
        """Rest at the given motor angles, faults cleared.

        Parameters
        ----------
        theta : array_like
            Motor angles (azimuth, attitude; rad), shape (2,).
        """
    def step(
        self, reference: npt.ArrayLike, encoder_rad: npt.ArrayLike, coupling_torque_nm: npt.ArrayLike
    ) -> ControlStep:
        """One control tick.

        Parameters
        ----------
        reference : array_like
            Shape (2, k >= 3): per axis the tip reference's position, velocity, acceleration
            (and optionally jerk and snap).
        encoder_rad : array_like
            The motor angles read this tick (rad), shape (2,).
        coupling_torque_nm : array_like
            The coupling torques Gamma_1, Gamma_2 read this tick (N m), shape (2,).

        Returns
        -------
        dict
            ``voltage_v`` (the command), ``motor_reference_rad``, ``torque_error_nm``,
            ``saturated`` and ``fault``.

        Raises
        ------
        InputError
            On a wrong shape.
        """
    def fractional_controller(self) -> Lag:
        """R(s) of the complete mode, (K (1 + T s) / (1 + T f s))^alpha (eq. 8).

        Returns
        -------
        dict of str to float
            ``gain``, ``zero_time_constant_s``, ``pole_time_constant_s`` and ``order``.
        """
    def integer_controller(self) -> Lag:
        """The integer-order (alpha = 1) equivalent the integer mode runs.

        Returns
        -------
        dict of str to float
            ``gain``, ``zero_time_constant_s``, ``pole_time_constant_s`` and ``order`` (1).
        """
    def inner_gains(self, axis: int) -> InnerGains:
        """The continuous inner-loop design of eq. (4) for one motor (Table 3).

        Parameters
        ----------
        axis : int
            0 for the azimuth motor, 1 for the attitude motor.

        Returns
        -------
        dict of str to float
            ``a0``, ``a1``, ``a2``, ``b0``, ``b1``, ``h``, the pole and the plant's gain and pole.

        Raises
        ------
        InputError
            When ``axis`` is not 0 or 1.
        """
    def inner_discrete(self, axis: int) -> InnerDiscrete:
        """The discrete C1(z), C2(z) the inner loop of one motor runs.

        Parameters
        ----------
        axis : int
            0 for the azimuth motor, 1 for the attitude motor.

        Returns
        -------
        dict
            ``c1_num``, ``c1_den``, ``c2_num``, ``c2_den`` (highest power first) and
            ``sample_time_s``.

        Raises
        ------
        InputError
            When ``axis`` is not 0 or 1.
        """
    def coefficients(self) -> dict[str, Any]:
        """Every coefficient and state the controller steps with.

        Returns
        -------
        dict
            Nested dicts and lists: ``axes``, ``mode``, ``gravity_torque_nm``, ...
        """
    def time_ticks(
        self, reference: npt.ArrayLike, encoder_rad: npt.ArrayLike, coupling_torque_nm: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Step through recorded inputs, timing each tick in Rust. Releases the GIL.

        Parameters
        ----------
        reference : array_like
            Shape (ticks, 2, 3..5), as :func:`joint_move` makes it.
        encoder_rad : array_like
            Motor angles (rad), shape (ticks, 2).
        coupling_torque_nm : array_like
            Coupling torques (N m), shape (ticks, 2).

        Returns
        -------
        tuple of numpy.ndarray
            The nanoseconds of each tick (ticks,) and the voltages commanded (ticks, 2).
        """

_Plant = str | Config | Mapping[str, Any]

def inner_loop_gains(config: Config, axis: int) -> InnerGains:
    """The inner-loop design of eq. (4) by pole placement, for one motor (Table 3).

    Parameters
    ----------
    config : Config
        The antenna: its motor (Table 2) and the configured pole.
    axis : int
        0 for the azimuth motor, 1 for the attitude motor.

    Returns
    -------
    dict of str to float
        ``a0``, ``a1``, ``a2``, ``b0``, ``b1``, ``h``, ``pole_rad_s``, ``plant_gain`` and
        ``plant_pole``.

    Raises
    ------
    InputError
        When ``axis`` is not 0 or 1.
    """

def outer_loop_analysis(controller: _LagIn | None = None, plant: _Plant | None = None) -> LoopAnalysis:
    """Analyse the outer loop L = G M R: margins, spillover, return difference, stability.

    Parameters
    ----------
    controller : dict of str to float, optional
        R(s) as :meth:`Controller.fractional_controller` gives it (default eq. 8).
    plant : {"paper"}, Config or dict, optional
        ``"paper"`` for eq. (2) (the default), a configuration (its beam's first three
        modes), or identified modes ``{"modes": [(omega_n_rad_s, damping_ratio, residue),
        ...], "inner_pole_rad_s": p}``.

    Returns
    -------
    dict
        ``crossovers`` (each with its phase margin), ``spillover_free``,
        ``spillover_frequency_rad_s``, ``max_gain_above_spillover``, ``min_return_difference``
        and its frequency, ``encirclements``, ``stable`` and ``closed_loop_modes``.

    Raises
    ------
    InputError
        On a controller or plant that cannot be analysed.
    """

def open_loop_response(
    omegas: npt.ArrayLike, controller: _LagIn | None = None, plant: _Plant | None = None
) -> npt.NDArray[np.complex128]:
    """L(j omega) of the outer loop: Nyquist and Bode data.

    Parameters
    ----------
    omegas : array_like
        Frequencies (rad/s).
    controller : dict of str to float, optional
        R(s) (default eq. 8).
    plant : {"paper"} or Config, optional
        The plant (default eq. 2).

    Returns
    -------
    numpy.ndarray
        Complex L at each frequency.
    """

def frequency_grid(low: float, high: float, points: int, plant: _Plant | None = None) -> npt.NDArray[np.float64]:
    """A logarithmic frequency grid refined around the plant's resonances.

    Parameters
    ----------
    low, high : float
        The band (rad/s).
    points : int
        How many points the logarithmic part has.
    plant : {"paper"} or Config, optional
        The plant whose resonances are resolved (default eq. 2).

    Returns
    -------
    numpy.ndarray
        Increasing frequencies (rad/s).
    """

def design_eq7(order: float, phase_margin_deg: float, crossover_rad_s: float, plant: _Plant | None = None) -> Design:
    """Design the fractional controller of eq. (7) for the first mode.

    Parameters
    ----------
    order : float
        The fractional order alpha.
    phase_margin_deg : float
        The phase margin wanted (degrees).
    crossover_rad_s : float
        The crossover frequency wanted (rad/s).
    plant : {"paper"} or Config, optional
        The plant (default eq. 2).

    Returns
    -------
    dict of str to float
        The controller (``gain``, ``zero_time_constant_s``, ``pole_time_constant_s``,
        ``order``) and the design's ``rho`` and ``eta``.

    Raises
    ------
    InputError
        When no controller of that order meets the margin at that crossover.
    """

def integer_equivalent(controller: _LagIn | None = None, plant: _Plant | None = None) -> Lag:
    """The alpha = 1 controller with the same phase margin and crossover of the first mode.

    Parameters
    ----------
    controller : dict of str to float, optional
        The fractional controller (default eq. 8).
    plant : {"paper"} or Config, optional
        The plant (default eq. 2).

    Returns
    -------
    dict of str to float
        The integer-order controller, in the same keys.
    """

def fractional_discretisation(
    method: str,
    controller: _LagIn | None = None,
    sample_time_s: float = 1e-3,
    memory: int = 1000,
    band_low_rad_s: float = 0.1,
    band_high_rad_s: float = 300.0,
    omegas: npt.ArrayLike | None = None,
    time_samples: int = 0,
) -> Discretisation:
    """A discretisation of the fractional operator and its error against the exact one.

    Parameters
    ----------
    method : {"oustaloup", "grunwald_letnikov", "grunwald_letnikov_backward"}
        Oustaloup's pole-zero pairs, or the short-memory Gruenwald-Letnikov series with the
        Tustin or the backward-difference generating function.
    controller : dict of str to float, optional
        The operator (default eq. 8).
    sample_time_s : float, default 1e-3
        The sampling period (s).
    memory : int, default 1000
        The Gruenwald-Letnikov series' samples.
    band_low_rad_s, band_high_rad_s : float
        The band (rad/s) over which the error is measured (and Oustaloup's is fitted).
    omegas : array_like, optional
        Frequencies (rad/s) at which to return both responses.
    time_samples : int, default 0
        When positive, time this many samples in Rust.

    Returns
    -------
    dict
        ``max_magnitude_db``, ``max_phase_deg``, ``multiply_adds_per_sample``, the band, and
        with ``omegas`` the discrete and exact responses, with ``time_samples`` the median
        nanoseconds a sample.

    Raises
    ------
    InputError
        On an unknown method or a value out of range.
    """

def tustin(
    num: list[float], den: list[float], sample_time_s: float, prewarp_rad_s: float | None = None
) -> tuple[list[float], list[float]]:
    """Tustin (bilinear) discretisation of a transfer function.

    Parameters
    ----------
    num, den : list of float
        Numerator and denominator in s, highest power first.
    sample_time_s : float
        The sampling period (s).
    prewarp_rad_s : float, optional
        A frequency (rad/s) at which the discrete response matches exactly.

    Returns
    -------
    tuple of list of float
        Numerator and denominator in z, highest power first.

    Raises
    ------
    InputError
        On an improper transfer function or a non-positive period.
    """

def zoh(num: list[float], den: list[float], sample_time_s: float) -> tuple[list[float], list[float]]:
    """Zero-order-hold discretisation of a transfer function.

    Parameters
    ----------
    num, den : list of float
        Numerator and denominator in s, highest power first.
    sample_time_s : float
        The sampling period (s).

    Returns
    -------
    tuple of list of float
        Numerator and denominator in z, highest power first.

    Raises
    ------
    InputError
        On an improper transfer function or a non-positive period.
    """

def profile(points_m: npt.ArrayLike, sweep_direction: float, min_depth_m: float) -> Profile:
    """The profile of points found by horizontal sweeps, and the grooves in it.

    Parameters
    ----------
    points_m : array_like
        World points (m), shape (n, 3).
    sweep_direction : float
        +1 when the sweeps turn toward larger azimuths, -1 otherwise.
    min_depth_m : float
        The depth (m) beyond the surface line that makes a groove.

    Returns
    -------
    dict
        Per point (sorted by height): ``index``, ``height_m``, ``depth_m``, ``residual_m``,
        ``in_groove``; the surface line (``surface_offset_m``, ``surface_slope``) and
        ``grooves`` (dicts with ``bottom_m`` and ``top_m``).
    """

def joint_move(
    start: npt.ArrayLike,
    end: npt.ArrayLike,
    duration: float,
    ticks: int,
    start_time_s: float = 0.0,
    tick_s: float | None = None,
) -> npt.NDArray[np.float64]:
    """A smooth tip move of both axes, the reference that :meth:`Twin.run` follows.

    Parameters
    ----------
    start, end : array_like
        Tip angles (azimuth, attitude; rad) where the move starts and ends, shape (2,).
    duration : float
        How long the move takes (s).
    ticks : int
        How many ticks to sample, at t = k tick_s for k < ticks.
    start_time_s : float, default 0.0
        When the move starts (s); before it the reference rests at ``start``.
    tick_s : float, optional
        The tick (s); the paper's antenna's 1 ms when omitted.

    Returns
    -------
    numpy.ndarray
        Shape (ticks, 2, 5): per axis position, velocity, acceleration, jerk and snap.

    Raises
    ------
    InputError
        On a non-finite value, a duration that is not positive or too many ticks.
    """

def experiment(config: Config, kind: str) -> dict[str, Any]:
    """A bring-up experiment of ``config``'s ``[identification]``, as ``antenna run
    --experiment KIND`` follows it on the robot.

    Parameters
    ----------
    config : Config
        The antenna and its ``[identification]`` section.
    kind : {"identify", "free_moves"}
        ``"identify"``: each motor's chirp and point-to-point moves under motor control only;
        ``"free_moves"``: the 45 degree moves out and back and the rests at several attitudes
        under complete control.

    Returns
    -------
    dict
        ``kind``; ``reference``, shape (ticks, 2, 5): per axis the tip angle and its four
        derivatives (tick 0 first, for :meth:`Twin.run`); ``mode``, the control mode from tick
        0; ``config``, the configuration the experiment runs under (``identify``: the friction
        compensation's learning off); ``segments``: dicts of ``name`` (``settle``, ``chirp``, ``moves``, ``free_move``,
        ``rest``), ``axis`` (int or None), ``start_tick`` and ``end_tick``.

    Raises
    ------
    ConfigError
        On an ``[identification]`` key that is not physical (named).
    InputError
        On an unknown kind, or an experiment longer than three hours.
    """

def calibrate_gravity_coefficient(config: Config) -> float:
    """Fit mu of eq. (13) against the twin resting under gravity at several attitudes.

    Parameters
    ----------
    config : Config
        The antenna whose twin is fitted (the paper fitted its finite-element model).

    Returns
    -------
    float
        The gravity coefficient mu.
    """

@final
class BeamPositionEstimator:
    """Where every point of the beam is, from the motor angles and the coupling torques.

    Eqs. (14)/(19) with the first mode (``"first_mode"``), or the lumped-mass model of eq.
    (20) (``"lumped"``).

    Parameters
    ----------
    config : Config, optional
        The antenna (the paper's by default).
    model : {"first_mode", "lumped"}, default "first_mode"
        Which estimator.
    gravity_coefficient : float, optional
        mu of eq. (13); calibrated on the twin (:func:`calibrate_gravity_coefficient`) when
        omitted.

    Raises
    ------
    InputError
        On an unknown model.
    """

    def __new__(
        cls, config: Config | None = None, model: str = "first_mode", gravity_coefficient: float | None = None
    ) -> Self: ...
    @property
    def gravity_coefficient(self) -> float:
        """mu of eq. (13) the estimator uses."""
    def coefficient(self, x: float) -> float:
        """c(x) of eq. (19): the deflection per N m of coupling torque.

        Parameters
        ----------
        x : float
            Arc length from the base (m).

        Returns
        -------
        float
            c(x) (m / (N m)).
        """
    def deflection_terms(self, x: float) -> tuple[float, float]:
        """The terms of the deflection at ``x``: w1 = -c Gamma_1, w2 = -c Gamma_2 + g cos(theta2).

        Parameters
        ----------
        x : float
            Arc length from the base (m).

        Returns
        -------
        tuple of float
            c(x) (m / (N m)) and the gravity correction g at theta2 = 0 (m).
        """
    def shape_terms(self, x: float) -> tuple[float, float, float]:
        """The terms of the foreshortening at ``x``.

        Parameters
        ----------
        x : float
            Arc length from the base (m).

        Returns
        -------
        tuple of float
            phi(x) = c(x) / c(l), the integral of phi'^2 from 0 to x, and c(l).
        """
    def estimate(self, x: float, motor_angles_rad: npt.ArrayLike, coupling_torque_nm: npt.ArrayLike) -> Recording:
        """Estimate the point at arc length ``x`` for every sample.

        Parameters
        ----------
        x : float
            Arc length from the base (m).
        motor_angles_rad : array_like
            Motor angles (rad), shape (ticks, 2).
        coupling_torque_nm : array_like
            Coupling torques Gamma_1, Gamma_2 (N m), shape (ticks, 2).

        Returns
        -------
        dict
            ``deflection_m`` (ticks, 2), ``position_m`` (ticks, 3) and ``valid`` (ticks,); a
            row with a non-finite input is NaN and not valid.

        Raises
        ------
        InputError
            On wrong or mismatched shapes.
        """
    def time_ticks(self, motor_angles_rad: npt.ArrayLike, coupling_torque_nm: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Time the estimate of the tip over recorded samples, in Rust.

        Parameters
        ----------
        motor_angles_rad : array_like
            Motor angles (rad), shape (ticks, 2).
        coupling_torque_nm : array_like
            Coupling torques (N m), shape (ticks, 2).

        Returns
        -------
        numpy.ndarray
            The nanoseconds of each estimate, shape (ticks,).
        """

@final
class BeamObserver:
    """The dynamic observer: a Kalman filter on three modes of each bending plane.

    Each modal torque is driven by the frame's rate and corrected by the coupling torques at
    the sensor's latency; beyond the paper (its section 7 asks for one).

    Parameters
    ----------
    config : Config, optional
        The antenna and its sensors' noise (the paper's by default).
    """

    def __new__(cls, config: Config | None = None) -> Self: ...
    def gains(self) -> npt.NDArray[np.float64]:
        """The steady-state Kalman gains.

        Returns
        -------
        numpy.ndarray
            Shape (2 planes, 6 states), per N m of innovation.
        """
    def run(
        self,
        encoder_rad: npt.ArrayLike,
        voltage_v: npt.ArrayLike,
        coupling_torque_nm: npt.ArrayLike,
        points: list[float],
        contact_arc_m: npt.ArrayLike | None = None,
    ) -> Recording:
        """Run the observer from rest over recorded samples, as the engine does.

        Parameters
        ----------
        encoder_rad : array_like
            Motor angles (rad), shape (ticks, 2).
        voltage_v : array_like
            Each tick's motor command (V), applied until the next, shape (ticks, 2).
        coupling_torque_nm : array_like
            Coupling torques (N m), shape (ticks, 2).
        points : list of float
            Arc lengths (m) at which to estimate the beam.
        contact_arc_m : array_like, optional
            Shape (ticks,): where a contact pins the beam (m), NaN where it is free.

        Returns
        -------
        dict of str to numpy.ndarray
            ``position_m`` and ``velocity_m_s`` (ticks, points, 3), ``deflection_m`` and
            ``deflection_rate_m_s`` (ticks, points, 2), ``modal_torque_nm`` (ticks, 2, 3); NaN
            where a sample was not finite.

        Raises
        ------
        InputError
            On wrong or mismatched shapes.
        """

    def time_ticks(
        self, encoder_rad: npt.ArrayLike, voltage_v: npt.ArrayLike, coupling_torque_nm: npt.ArrayLike
    ) -> npt.NDArray[np.float64]:
        """Time each observer tick (the filter, the tip and its velocity) in Rust.

        Parameters
        ----------
        encoder_rad : array_like
            Motor angles (rad), shape (ticks, 2).
        voltage_v : array_like
            Motor commands (V), shape (ticks, 2).
        coupling_torque_nm : array_like
            Coupling torques (N m), shape (ticks, 2).

        Returns
        -------
        numpy.ndarray
            The nanoseconds of each tick, shape (ticks,).
        """

@final
class ContactDetector:
    """The four contact detectors of sections 4.2 and 6.3, and the contact point of eq. (18).

    ``r`` is the residual of the first-mode observer (eq. 16) filtered by F(s), ``dr`` its
    rate, ``s`` and ``ds`` the same on the whole torque; each latches at its threshold and
    re-arms.

    Parameters
    ----------
    config : Config, optional
        The antenna and its ``[detection]`` section (the paper's by default).
    thresholds : list of float, optional
        The thresholds of r (N m), dr (N m/s), s (N m) and ds (N m/s); the configuration's when
        omitted.

    Raises
    ------
    ValueError
        When ``thresholds`` is not four values.
    InputError
        When one of them is not positive.
    """

    def __new__(cls, config: Config | None = None, thresholds: list[float] | None = None) -> Self: ...
    @property
    def thresholds(self) -> list[float]:
        """The thresholds of r, dr, s and ds."""
    def coefficients(self) -> dict[str, Any]:
        """The filters the detectors run.

        Returns
        -------
        dict
            ``observer`` and ``filter`` (gain, second-order sections [b0, b1, b2, a1, a2]),
            ``gravity_torque_nm`` and ``sample_time_s``.
        """
    def run(
        self,
        tick: npt.ArrayLike,
        encoder_rad: npt.ArrayLike,
        torque_nm: npt.ArrayLike,
        force_n: npt.ArrayLike,
        start: bool = True,
    ) -> Recording:
        """Run the detectors over a stream of samples.

        Parameters
        ----------
        tick : array_like
            Each sample's tick, shape (n,).
        encoder_rad : array_like
            Motor angles (rad), shape (n, 2).
        torque_nm : array_like
            Sensor torques about X', Y', Z' (N m), shape (n, 3).
        force_n : array_like
            Sensor forces along X', Y', Z' (N), shape (n, 3).
        start : bool, default True
            Start at rest on the first sample; False goes on from the previous call.

        Returns
        -------
        dict of str to numpy.ndarray
            ``signals`` (n, 4), ``fired`` (n, 4), ``latched_tick`` (n, 4; -1 when not
            latched) and ``fault`` (n,).

        Raises
        ------
        InputError
            On wrong or mismatched shapes.
        """
    def locate_contact(
        self,
        torque_nm: npt.ArrayLike,
        force_n: npt.ArrayLike,
        attitude_rad: npt.ArrayLike,
        samples: int = 1,
        min_force_n: float = 0.005,
        max_arc_std_m: float = 0.02,
    ) -> Recording:
        """The contact from the whole wrench and the beam's deflection, robust to friction.

        The point where one force on the sagging, bent beam explains the torque, with the
        normal force and the friction along the rod (``estimation::wrench_contact``).

        Parameters
        ----------
        torque_nm : array_like
            Sensor torques about X', Y', Z' (N m), shape (n, 3).
        force_n : array_like
            Sensor forces (N), shape (n, 3).
        attitude_rad : array_like
            The attitude motor's angle (rad), shape (n,).
        samples : int, default 1
            How many sensor readings each row is the mean of (it sets the noise).
        min_force_n : float, default 0.005
            Below this force (N) it cannot tell.
        max_arc_std_m : float, default 0.02
            Above this standard deviation of the arc length (m) it is not confident.

        Returns
        -------
        dict
            ``arc_length_m``, ``arc_std_m``, ``normal_force_n``, ``friction_force_n``,
            ``residual_nm``, ``confident`` (n,), ``point_m`` (n, 3) and ``cannot_tell`` (a
            list of None or the reason's name).

        Raises
        ------
        InputError
            On wrong or mismatched shapes.
        """

    def contact_point(
        self, torque_nm: npt.ArrayLike, force_n: npt.ArrayLike, attitude_rad: npt.ArrayLike, min_force_n: float = 0.02
    ) -> Recording:
        """Eq. (18) on each sample: where along the beam the contact is.

        Parameters
        ----------
        torque_nm : array_like
            Sensor torques about X', Y', Z' (N m), shape (n, 3).
        force_n : array_like
            Sensor forces (N), shape (n, 3).
        attitude_rad : array_like
            The attitude motor's angle (rad), shape (n,).
        min_force_n : float, default 0.02
            Below this contact force (N) the point is NaN and not confident.

        Returns
        -------
        dict of str to numpy.ndarray
            ``arc_length_m``, ``confident``, ``deflection_m``, ``force_obliquity_rad`` and
            ``force_n``.

        Raises
        ------
        InputError
            On wrong or mismatched shapes.
        """
    def time_ticks(
        self,
        estimator: BeamPositionEstimator,
        tick: npt.ArrayLike,
        encoder_rad: npt.ArrayLike,
        torque_nm: npt.ArrayLike,
        force_n: npt.ArrayLike,
    ) -> npt.NDArray[np.float64]:
        """Time each estimation tick (the estimator at the tip and at l/2, the four detectors).

        Parameters
        ----------
        estimator : BeamPositionEstimator
            The position estimator to run beside the detectors.
        tick : array_like
            Each sample's tick, shape (n,).
        encoder_rad : array_like
            Motor angles (rad), shape (n, 2).
        torque_nm : array_like
            Sensor torques (N m), shape (n, 3).
        force_n : array_like
            Sensor forces (N), shape (n, 3).

        Returns
        -------
        numpy.ndarray
            The nanoseconds of each tick, measured in Rust, shape (n,).
        """

def layouts() -> dict[str, dict[str, Any]]:
    """The Rust layouts of the shared-memory payloads, to check Python's mirrors against.

    Returns
    -------
    dict
        For ``AntennaState``, ``AntennaCommand`` and ``CommandReply``: ``type_name``,
        ``size``, ``alignment``, ``version`` and ``fields`` as (name, type, count, byte offset),
        types ``"f64"``, ``"u64"``, ``"u32"`` or ``"u8"``. ``AntennaState`` also has how a log
        carries it: ``log_version``, ``ros2_schema`` (its schema, dependencies included),
        ``ros2_legacy_schema`` (that of version 1 logs), ``ros2_header_bytes`` (the header's
        length before the state's bytes) and ``ros2_frame_id``.
    """

def describe_log(path: str | PathLike[str]) -> str:
    """Describe a log in words, as ``antenna info`` does.

    Parameters
    ----------
    path : str or os.PathLike
        The MCAP log.

    Returns
    -------
    str
        Its channels, counts, duration, gaps, truncation and damage.

    Raises
    ------
    StorageError
        When the file cannot be read.
    LogError
        When it is not an antenna log.
    """

def log_contents(path: str | PathLike[str]) -> LogContents:
    """The Rust reader's reading of a log (what :func:`antenna.read_log` must agree with).

    Parameters
    ----------
    path : str or os.PathLike
        The MCAP log.

    Returns
    -------
    dict
        ``states`` (their bytes, one ``AntennaState`` after another), ``events``,
        ``whole_chunks``, ``damaged`` (dicts: offset, opcode, kind, reason, resumed_at) and
        ``truncated``.

    Raises
    ------
    StorageError
        When the file cannot be read.
    LogError
        When it is not an antenna log.
    """

def recover_log(path: str | PathLike[str], out: str | PathLike[str]) -> RecoverReport:
    """Rewrite a cut or damaged log of every chunk that verifies, as ``antenna recover`` does.

    Parameters
    ----------
    path : str or os.PathLike
        The damaged log.
    out : str or os.PathLike
        Where to write the whole one.

    Returns
    -------
    dict
        What was recovered; ``damaged`` lists the records skipped.

    Raises
    ------
    StorageError
        When a file cannot be read or written.
    LogError
        When it is not an antenna log.
    """

def scene_messages(config: Config, states: bytes) -> tuple[str, list[tuple[int, bytes]]]:
    """The 3D scene of a run's states as a log carries it (``write_runs`` exports it).

    Parameters
    ----------
    config : Config
        The run's configuration: its beam (eq. 19) and its objects.
    states : bytes
        The bytes of an ``AntennaState`` array (``Run.states.tobytes()``).

    Returns
    -------
    tuple of str and list of tuple of int and bytes
        The schema text of ``foxglove_msgs/msg/SceneUpdate``, and each scene's log time (ns,
        from the states' ``time_s``) and CDR bytes, at 50 Hz of that time and at the last state.

    Raises
    ------
    InputError
        When ``states`` is not whole states, or the configuration's beam cannot be estimated.
    """

def replay_log(path: str | PathLike[str], config: Config | None = None) -> ReplayReport:
    """Replay a log's sensor readings through a new engine and compare it with the recording.

    Parameters
    ----------
    path : str or os.PathLike
        The MCAP log.
    config : Config, optional
        The new engine's configuration (the log's own when omitted).

    Returns
    -------
    dict
        ``mismatched_ticks``, the first differing tick and its fields, and for a damaged log
        ``stopped_at_gap`` (the last tick replayed and the states missing after it).

    Raises
    ------
    StorageError
        When the file cannot be read.
    LogError
        When it is not an antenna log or cannot be replayed.
    """
