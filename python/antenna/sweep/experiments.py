"""The built-in experiments of a sweep: each ``f(config, seed, **options) -> dict``.

Each runs one of the package's experiments on the configuration it is given, with ``seed`` as
the force/torque sensor's noise seed (``sensors.force_torque.seed``), and returns a flat record
(str keys; floats, ints, bools, strings, None, or short lists of floats): one row of the
sweep's table. Options are keyword arguments (``[options]`` of a spec, or ``options.NAME`` keys
of a design); a ``mode`` left None is the configuration's own ``control.mode``, so that a design
over ``control.mode`` sets it.

Any importable module-level callable of the same shape is an experiment too: name it
``"package.module:function"``.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

import antenna
from antenna import contact as _contact
from antenna import control as _control

__all__ = [
    "EXPERIMENTS",
    "Experiment",
    "check_options",
    "contact_point",
    "detection",
    "exploration",
    "free_move",
    "move",
    "reference",
    "resolve",
    "recognition",
    "short_move",
]

Experiment = Callable[..., Mapping[str, Any]]


def _mode(config: antenna.Config, mode: str | None) -> str:
    return mode if mode is not None else str(config.to_dict()["control"]["mode"])


def _seeded(config: antenna.Config, seed: int) -> antenna.Config:
    return config.updated({"sensors": {"force_torque": {"seed": seed}}})


def _movement(movement: str) -> tuple[float, float]:
    if movement not in _control.MOVEMENTS:
        raise antenna.InputError(f"movement must be one of {sorted(_control.MOVEMENTS)}, got {movement!r}")
    return _control.MOVEMENTS[movement]


def _max_deflection_mm(run: antenna.Run) -> float:
    return float(1e3 * np.linalg.norm(run.truth["tip_deflection_m"], axis=1).max())


def move(
    config: antenna.Config, seed: int, *, movement: str = "azimuthal", mode: str | None = None, hold_s: float = 2.1
) -> dict[str, Any]:
    """The closed-loop 45 degree move and its residual vibration (:func:`antenna.control.move`).

    Parameters
    ----------
    config : antenna.Config
        The antenna.
    seed : int
        The force/torque sensor's noise seed.
    movement : str, default "azimuthal"
        ``"azimuthal"``, ``"attitude"`` or ``"combined"``.
    mode : str, optional
        The control mode; the configuration's own when None.
    hold_s : float, default 2.1
        How long the run goes on after the move (s, at least 2: the residual is read from
        0.3 s to 2 s after it).

    Returns
    -------
    dict
        ``residual_pp_mm`` (the true tip's largest peak-to-peak excursion after the move),
        ``settling_s`` (None when it has not settled within 1 mm) and ``max_deflection_mm``
        (the true tip's largest deflection over the run).

    Raises
    ------
    antenna.InputError
        On an unknown movement or mode.
    """
    result = _control.move(movement, _mode(config, mode), _seeded(config, seed), hold_s)
    return {
        "residual_pp_mm": result.residual_pp_mm,
        "settling_s": result.settling_s,
        "max_deflection_mm": _max_deflection_mm(result.run),
    }


def short_move(
    config: antenna.Config, seed: int, *, movement: str = "azimuthal", mode: str | None = None, seconds: float = 0.5
) -> dict[str, Any]:
    """The first ``seconds`` of the closed-loop 45 degree move: a quick run of the engine.

    The same reference as :func:`move` (at rest for 0.2 s, then the move in 1.2 s), cut short:
    a sweep's smoke test and benchmark, whose records depend on the seed through the sensor's
    noise that the controller reads.

    Parameters
    ----------
    config : antenna.Config
        The antenna.
    seed : int
        The force/torque sensor's noise seed.
    movement : str, default "azimuthal"
        ``"azimuthal"``, ``"attitude"`` or ``"combined"``.
    mode : str, optional
        The control mode; the configuration's own when None.
    seconds : float, default 0.5
        How long the run is (s).

    Returns
    -------
    dict
        ``max_deflection_mm`` and ``final_deflection_mm`` (the true tip's, mm),
        ``peak_torque_nm`` (the largest coupling torque measured, N m) and ``ticks``.

    Raises
    ------
    antenna.InputError
        On an unknown movement or a duration that is not positive.
    """
    target = _movement(movement)
    if not seconds > 0:
        raise antenna.InputError(f"seconds must be positive, got {seconds!r}")
    overrides: dict[str, Any] = {"sensors": {"force_torque": {"seed": seed}}}
    if mode is not None:
        overrides["control"] = {"mode": mode}
    twin = antenna.Twin(config.updated(overrides))
    ticks = max(1, int(round(seconds / twin.tick_s)))
    reference = antenna.joint_move(
        [0.0, 0.0], target, _control.MOVE_DURATION_S, ticks, _control.MOVE_START_S, twin.tick_s
    )
    run = twin.run(reference=reference)
    deflection = run.truth["tip_deflection_m"]
    return {
        "max_deflection_mm": _max_deflection_mm(run),
        "final_deflection_mm": float(1e3 * np.linalg.norm(deflection[-1])),
        "peak_torque_nm": float(np.abs(run.states["coupling_torque_nm"]).max()),
        "ticks": int(len(run)),
    }


def free_move(
    config: antenna.Config, seed: int, *, movement: str = "azimuthal", mode: str | None = None
) -> dict[str, Any]:
    """A free move (no object): each detector's largest signal, and whether it crossed its threshold.

    The threshold calibration's runs (:func:`antenna.contact.free_movement_signals`): the
    paper's rule sets each threshold at the largest signal of such moves plus 50 %.

    Parameters
    ----------
    config : antenna.Config
        The antenna.
    seed : int
        The force/torque sensor's noise seed.
    movement : str, default "azimuthal"
        ``"azimuthal"``, ``"attitude"`` or ``"combined"``.
    mode : str, optional
        The control mode; the configuration's own when None.

    Returns
    -------
    dict
        ``peak_r``, ``peak_dr``, ``peak_s``, ``peak_ds``; with the configuration's thresholds,
        ``threshold_r``... and ``fired_r``... (the peak above the threshold).

    Raises
    ------
    antenna.InputError
        On an unknown movement.
    """
    _movement(movement)
    peaks = _contact.free_movement_signals(movement, seed, _mode(config, mode), config).max(axis=0)
    record: dict[str, Any] = {f"peak_{name}": float(p) for name, p in zip(_contact.DETECTORS, peaks, strict=True)}
    thresholds = config.to_dict()["detection"].get("thresholds") or []
    for name, peak, threshold in zip(_contact.DETECTORS, peaks, thresholds, strict=False):
        record[f"threshold_{name}"] = float(threshold)
        record[f"fired_{name}"] = bool(peak > threshold)
    return record


def detection(
    config: antenna.Config,
    seed: int,
    *,
    orientation_deg: float = 90.0,
    arc_m: float = 0.74,
    mode: str | None = None,
) -> dict[str, Any]:
    """A hit of a tilted cylinder in the 45 degree move, timing the detectors (Tables 5 and 9).

    :func:`antenna.contact.hit` with ``estimate_point=False``, on the configuration's thresholds:
    run it on a calibrated profile (a spec's ``[base] profile = "ideal"``,
    :func:`antenna.exploration.profile_config`), as the paper's tables are; the default
    configuration's thresholds (the paper's bench's) let ``s`` fire in the free part of the move
    on the ideal twin, which stops it before the contact.

    Parameters
    ----------
    config : antenna.Config
        The antenna (its detectors' thresholds among it).
    seed : int
        The force/torque sensor's noise seed.
    orientation_deg : float, default 90.0
        The cylinder's tilt from the horizontal (degrees).
    arc_m : float, default 0.74
        Where along the beam it stands (m).
    mode : str, optional
        The control mode; the configuration's own when None.

    Returns
    -------
    dict
        ``contact`` (whether the beam touched), ``approach_rate_rad_s``, and per detector
        ``delay_r_ms``... (its first firing after the contact's onset, None when it did not
        fire) and ``false_r``... (its firings before the onset).
    """
    hit = _contact.hit(orientation_deg, arc_m, _mode(config, mode), seed, config, estimate_point=False)
    record: dict[str, Any] = {"contact": hit.onset_tick is not None, "approach_rate_rad_s": hit.approach_rate_rad_s}
    for name in _contact.DETECTORS:
        record[f"delay_{name}_ms"] = hit.delays_ms[name]
    for name in _contact.DETECTORS:
        record[f"false_{name}"] = hit.false_detections[name]
    return record


def contact_point(
    config: antenna.Config,
    seed: int,
    *,
    orientation_deg: float = 90.0,
    arc_m: float = 0.74,
    mode: str | None = None,
) -> dict[str, Any]:
    """A hit, pressed and held, and eq. (18)'s estimate of where along the beam it touched.

    :func:`antenna.contact.hit` with ``estimate_point=True`` (Table 6).

    Parameters
    ----------
    config : antenna.Config
        The antenna.
    seed : int
        The force/torque sensor's noise seed.
    orientation_deg : float, default 90.0
        The cylinder's tilt from the horizontal (degrees).
    arc_m : float, default 0.74
        Where along the beam it stands (m).
    mode : str, optional
        The control mode; the configuration's own when None.

    Returns
    -------
    dict
        ``contact_point_m`` (eq. 18's arc length, None without one), ``true_contact_point_m``
        (the twin's, over the hold), ``error_mm`` (the estimate less the truth, mm) and
        ``confident``.
    """
    hit = _contact.hit(orientation_deg, arc_m, _mode(config, mode), seed, config, estimate_point=True)
    estimate, truth = hit.contact_point_m, hit.true_contact_point_m
    return {
        "contact_point_m": estimate,
        "true_contact_point_m": truth,
        "error_mm": None if estimate is None or truth is None else 1e3 * (estimate - truth),
        "confident": hit.contact_point_confident,
    }


def exploration(
    config: antenna.Config, seed: int, *, step: str = "10mm", mode: str | None = None, protocol: str = "careful"
) -> dict[str, Any]:
    """One exploration of the slotted cylinder (:func:`antenna.exploration.explore`), summarised.

    Parameters
    ----------
    config : antenna.Config
        The antenna.
    seed : int
        The trial's seed: the sensor's noise and the object's shift.
    step : str, default "10mm"
        The height step, ``"20mm"`` or ``"10mm"``.
    mode : str, optional
        The control mode; the configuration's own when None.
    protocol : str, default "careful"
        How the taps are made (:data:`antenna.exploration.PROTOCOLS`).

    Returns
    -------
    dict
        ``slot_found``, ``taps``, ``missed``, ``finished``, ``stop_reason``, ``simulated_s``,
        ``step_mean_mm``, ``step_std_mm``, ``abs_err_mean_mm``, ``abs_err_std_mm`` (the fields
        of :func:`antenna.exploration.summarise` of this one trial) and the heights ``z_mm``
        and ``ze_mm`` (lists, one per tap).
    """
    from antenna import exploration as explorations

    trial = explorations.explore(step, _mode(config, mode), seed, config=config, protocol=protocol)
    summary = explorations.summarise([trial])
    return {
        "slot_found": bool(trial.slot_found),
        "taps": len(trial.z_mm),
        "missed": len(trial.missed),
        "finished": bool(trial.finished),
        "stop_reason": trial.stop_reason,
        "simulated_s": float(trial.simulated_s),
        **{k: summary[k] for k in ("step_mean_mm", "step_std_mm", "abs_err_mean_mm", "abs_err_std_mm")},
        "z_mm": summary["z_mm"],
        "ze_mm": summary["ze_mm"],
    }


def recognition(
    config: antenna.Config, seed: int, *, kind: str | None = "cylinder", strategy: str = "active"
) -> dict[str, Any]:
    """Recognise an object by touch (:func:`antenna.recognition.recognize`), scored against its truth.

    Parameters
    ----------
    config : antenna.Config
        The antenna; the recognition's protocol, ``strategy`` and ``seed`` are set on it
        (:func:`antenna.recognition.recognition_config`).
    seed : int
        The sensor's noise seed, and the random pose's.
    kind : str or None, default "cylinder"
        A random pose of this class (:data:`antenna.recognition.KINDS`); None recognises the
        configuration's single object.
    strategy : str, default "active"
        ``"active"`` or ``"uniform"``.

    Returns
    -------
    dict
        ``class``, ``truth_class``, ``correct``, ``within_tolerance``, ``taps``,
        ``approaches``, ``converged``, ``sim_s``, ``stop_reason`` and ``error_NAME`` for each
        error that applies to the class (``error_radius_mm``, ``error_axis_deg``...).

    Raises
    ------
    antenna.InputError
        When ``kind`` is None and the configuration has not exactly one object.
    """
    from antenna import recognition as recognitions

    if kind is None:
        objects = config.to_dict()["objects"]
        if len(objects) != 1:
            raise antenna.InputError(f"kind=None recognises the configuration's one object, it has {len(objects)}")
        obj, truth = objects[0], recognitions.truth_of(objects[0])
    else:
        obj, truth = recognitions.random_object(kind, seed)
    cfg = recognitions.recognition_config(strategy, base=config, seed=seed)
    found = recognitions.recognize(obj, truth, strategy, seed, config=cfg)
    record: dict[str, Any] = {
        "class": found.cls,
        "truth_class": found.truth_class,
        "correct": found.correct,
        "within_tolerance": found.within_tolerance(),
        "taps": found.taps,
        "approaches": found.approaches,
        "converged": found.converged,
        "sim_s": found.sim_s,
        "stop_reason": found.stop_reason,
    }
    record.update({f"error_{name}": float(value) for name, value in found.errors.items()})
    return record


#: The built-in experiments by name.
EXPERIMENTS: dict[str, Experiment] = {
    "move": move,
    "short_move": short_move,
    "free_move": free_move,
    "detection": detection,
    "contact_point": contact_point,
    "exploration": exploration,
    "recognition": recognition,
}


def reference(experiment: str | Experiment) -> str:
    """The name a worker finds an experiment by: a built-in's, or ``"module:function"``.

    Parameters
    ----------
    experiment : str or callable
        A built-in's name, ``"package.module:function"``, or a module-level callable.

    Returns
    -------
    str
        The name (what the manifest records).

    Raises
    ------
    antenna.InputError
        When the experiment is not a built-in and cannot be imported by that name (a lambda,
        a nested function), or the name finds nothing.
    """
    if isinstance(experiment, str):
        resolve(experiment)
        return experiment
    for name, builtin in EXPERIMENTS.items():
        if builtin is experiment:
            return name
    module = getattr(experiment, "__module__", None)
    qualname = getattr(experiment, "__qualname__", "")
    name = f"{module}:{qualname}"
    if module is None or not callable(experiment) or "<" in qualname:
        raise antenna.InputError(f"an experiment is a module-level function that workers can import, not {name}")
    if _import(name) is not experiment:
        raise antenna.InputError(f"{name} does not import as the experiment given")
    return name


def _import(name: str) -> Any:
    module_name, _, attribute = name.partition(":")
    try:
        value: Any = importlib.import_module(module_name)
        for part in attribute.split("."):
            value = getattr(value, part)
    except (ImportError, AttributeError) as error:
        raise antenna.InputError(f"experiment {name!r} cannot be imported: {error}") from None
    return value


def resolve(name: str) -> Experiment:
    """The experiment a name gives: a built-in of :data:`EXPERIMENTS`, or ``"module:function"``.

    Parameters
    ----------
    name : str
        The name.

    Returns
    -------
    callable
        The experiment.

    Raises
    ------
    antenna.InputError
        When the name is neither a built-in nor an importable callable.
    """
    if name in EXPERIMENTS:
        return EXPERIMENTS[name]
    if ":" not in name:
        raise antenna.InputError(
            f"unknown experiment {name!r}: one of {', '.join(EXPERIMENTS)}, or 'package.module:function'"
        )
    value = _import(name)
    if not callable(value):
        raise antenna.InputError(f"experiment {name!r} is not callable")
    function: Experiment = value
    return function


def check_options(experiment: Experiment, name: str, options: Mapping[str, Any]) -> None:
    """Refuse options the experiment does not take, before any run.

    Parameters
    ----------
    experiment : callable
        The experiment.
    name : str
        Its name, for the message.
    options : mapping of str to Any
        Every option a run may pass (the sweep's and the design's ``options.*`` keys).

    Raises
    ------
    antenna.InputError
        When the experiment's signature does not take ``(config, seed, **options)``.
    """
    try:
        signature = inspect.signature(experiment)
    except (TypeError, ValueError):
        return  # a builtin without a signature: its runs say what it refuses
    try:
        signature.bind(None, 0, **options)
    except TypeError as error:
        raise antenna.InputError(f"experiment {name}: {error} (its options: {list(options)})") from None
