"""The shapes of the engine's results: each dict the compiled engine returns, as a ``TypedDict``.

The engine hands its results to Python as plain dicts and lists (they cross the boundary as
data, pickle, and write to JSON as they are); these types name their keys, with units in the
names, so that a type checker and an editor know them. Per-sample results (the estimators',
the detectors', the observer's) are :class:`antenna.Recording` instead: dicts of arrays with one
row per sample, which print their shapes and become pandas tables.

>>> from antenna.results import RunReport
>>> def ended_cleanly(report: RunReport) -> bool:
...     return report["fault"] is None and report["motors_stopped"]
"""

from __future__ import annotations

from typing import Any, TypedDict

import numpy as np
import numpy.typing as npt

__all__ = [
    "ClosedLoopMode",
    "Crossover",
    "DamagedRecordInfo",
    "Design",
    "Discretisation",
    "Fault",
    "Groove",
    "InnerDiscrete",
    "InnerGains",
    "Lag",
    "LocatedContact",
    "LogContents",
    "LogFailure",
    "LogSummary",
    "LoopAnalysis",
    "Profile",
    "RecoverReport",
    "ReplayReport",
    "RunReport",
    "SensorFrame",
    "ControlStep",
    "Tap",
    "TapTruth",
]

FloatArray = npt.NDArray[np.float64]


class SensorFrame(TypedDict):
    """The twin's sensors as of now (``Twin.frame()``)."""

    encoder_rad: FloatArray
    force_n: FloatArray
    torque_nm: FloatArray
    wrench_saturated: bool


class LocatedContact(TypedDict):
    """The contact point from the whole wrench and the beam's deflection (a tap's ``located``)."""

    arc_length_m: float
    arc_std_m: float
    confident: bool
    #: Why the wrench cannot tell the point (for example ``"not_one_point"``), or None.
    cannot_tell: str | None
    normal_force_n: float
    friction_force_n: float
    residual_nm: float
    point_m: list[float]


class TapTruth(TypedDict):
    """The twin's truth of a tap's contact: when it began and where it was."""

    onset_tick: int
    arc_length_m: float
    point_m: list[float]


class Tap(TypedDict):
    """One tap of the exploration task (``Run.taps``)."""

    index: int
    #: ``"touched"``, ``"missed"``, ...
    outcome: str
    detection_tick: int
    motor_angles_rad: list[float]
    #: Eq. (18)'s contact point along the beam.
    arc_length_m: float
    confident: bool
    force_n: float
    deflection_m: float
    force_obliquity_rad: float
    #: The contact point in the world frame.
    position_m: list[float]
    located: LocatedContact | None
    motion_direction: list[float]
    approach_start_rad: list[float]
    approach_end_rad: list[float]
    #: The twin's truth of the contact; None on the robot, or when the beam touched nothing.
    truth: TapTruth | None


class Fault(TypedDict):
    """A safety fault that ended a run."""

    name: str
    code: int
    detail: str


class RunReport(TypedDict):
    """How a run ended (``Run.report``)."""

    ticks: int
    states: int
    #: ``"max_ticks"``, ``"source_done"``, ``"fault"``, ...
    end: str
    fault: Fault | None
    fault_tick: int | None
    operator_stop: bool
    motors_stopped: bool
    task_finished: bool
    #: The approaches (by index) that met nothing.
    missed: list[int]
    stop_reason: str | None
    sweep_direction: float | None
    #: The recogniser's answer when the task was a recognition (see ``antenna.recognition``).
    recognition: dict[str, Any] | None
    #: The task's phases by code - 1 (a state's ``task_phase``).
    phase_names: list[str]


class LogSummary(TypedDict):
    """The MCAP log a run wrote (``Run.log``)."""

    path: Any
    states: int
    events: int
    lost_samples: int
    bytes: int


class LogFailure(TypedDict):
    """``Run.log`` when writing the log failed (the run raised a ``StorageError``)."""

    error: str


class ControlStep(TypedDict):
    """One tick of the controller (``Controller.step``)."""

    voltage_v: FloatArray
    motor_reference_rad: FloatArray
    torque_error_nm: FloatArray
    saturated: list[bool]
    fault: str | None


class Lag(TypedDict):
    """A (fractional) lag ``gain ((1 + zero_time_constant_s s) / (1 + pole_time_constant_s
    s))^order`` (eq. 7; order 1 for the integer-order controller)."""

    gain: float
    zero_time_constant_s: float
    pole_time_constant_s: float
    order: float


class Design(Lag):
    """Eq. (7)'s design: the lag and the two intermediate numbers of its solution."""

    rho: float
    eta: float


class InnerGains(TypedDict):
    """The continuous inner-loop design of eq. (4) (Table 3) and the motor model it is for."""

    a0: float
    a1: float
    a2: float
    b0: float
    b1: float
    h: float
    pole_rad_s: float
    plant_gain: float
    plant_pole: float


class InnerDiscrete(TypedDict):
    """The discrete C1(z), C2(z) an inner loop runs (descending powers of z)."""

    c1_num: list[float]
    c1_den: list[float]
    c2_num: list[float]
    c2_den: list[float]
    sample_time_s: float


class Crossover(TypedDict):
    """A crossover of the outer loop's gain, and the phase margin there."""

    omega_rad_s: float
    phase_margin_deg: float


class ClosedLoopMode(TypedDict):
    """A mode of the closed loop: its frequency, damping ratio and pole."""

    natural_frequency_rad_s: float
    damping_ratio: float
    pole: complex


class LoopAnalysis(TypedDict):
    """Margins, spillover and closed-loop modes of the outer loop (``outer_loop_analysis``)."""

    crossovers: list[Crossover]
    spillover_frequency_rad_s: float
    max_gain_above_spillover: float
    spillover_free: bool
    min_return_difference: float
    min_return_difference_rad_s: float
    encirclements: int
    stable: bool
    closed_loop_modes: list[ClosedLoopMode]


class _DiscretisationOnRequest(TypedDict, total=False):
    #: With ``time_samples``: the time per sample of the filter, measured.
    ns_per_sample: float
    #: With ``omegas``: the discrete and the exact responses there.
    discrete: npt.NDArray[np.complex128]
    exact: npt.NDArray[np.complex128]


class Discretisation(_DiscretisationOnRequest):
    """A discretisation of the fractional operator and its error (``fractional_discretisation``);
    ``ns_per_sample`` with ``time_samples``, ``discrete`` and ``exact`` with ``omegas``."""

    band_low_rad_s: float
    band_high_rad_s: float
    max_magnitude_db: float
    max_phase_deg: float
    multiply_adds_per_sample: int


class Groove(TypedDict):
    """A groove in a profile of contacted points."""

    bottom_m: float
    top_m: float
    below_m: float
    above_m: float
    depth_m: float
    points: int


class Profile(TypedDict):
    """The profile of contacted points (``antenna._engine.profile``)."""

    index: list[int]
    height_m: FloatArray
    depth_m: FloatArray
    residual_m: FloatArray
    in_groove: npt.NDArray[np.bool_]
    surface_offset_m: float
    surface_slope: float
    grooves: list[Groove]


class DamagedRecordInfo(TypedDict):
    """A record of a log skipped as damaged."""

    offset: int
    opcode: int
    kind: str
    reason: str
    resumed_at: int | None


class LogContents(TypedDict):
    """The Rust reader's reading of a log (``log_contents``)."""

    states: bytes
    events: int
    whole_chunks: int
    damaged: list[DamagedRecordInfo]
    truncated: str | None


class RecoverReport(TypedDict):
    """What ``recover_log`` rewrote."""

    messages: int
    states: int
    whole_chunks: int
    damaged: list[DamagedRecordInfo]
    truncated: str | None


class ReplayReport(TypedDict):
    """A replay of a log through a new engine (``replay_log``)."""

    ticks: int
    recorded_ticks: int
    mismatched_ticks: int
    #: The last tick replayed and the states missing after it, for a damaged log.
    stopped_at_gap: tuple[int, int] | None
    first_mismatch_tick: int | None
    first_mismatch_fields: list[str]
