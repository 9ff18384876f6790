"""What runs in a sweep's worker: one chunk of runs (:func:`sweep_chunk`), and the local pool's
initializer (:func:`init_worker`).

Light on purpose: a worker imports this module, the engine and the experiment only. Payloads are
plain data (the base configuration as TOML text, each run's keys as a dict) so that they pickle
the same way to a spawned process and to a Ray worker.
"""

from __future__ import annotations

import functools
import json
import os
import signal
import threading
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

import antenna
from antenna.sweep import design
from antenna.sweep.experiments import Experiment, resolve

#: One thread per BLAS and OpenMP pool in a worker: the workers are the parallelism.
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: The sweep's own columns, which a record may not use.
RESERVED = ("run", "seed", "wall_s", "error")
#: The longest list a record may hold (a record is a row, not a signal).
MAX_LIST = 256
#: How often an orphaned worker looks for its driver (s).
ORPHAN_POLL_S = 0.2

#: (run id, seed, the configuration's keys, the experiment's options) of one run.
RunTask = tuple[int, int, dict[str, Any], dict[str, Any]]
#: (run id, record or None, wall time in s, "Type: message" or None) of one run.
RunResult = tuple[int, dict[str, Any] | None, float, str | None]


def error_text(error: BaseException) -> str:
    """An exception as one line, ``"ExceptionType: message"``.

    Parameters
    ----------
    error : BaseException
        The exception.

    Returns
    -------
    str
        Its type's name and its message on one line (the name alone without a message).
    """
    message = " ".join(str(error).split())
    return f"{type(error).__name__}: {message}" if message else type(error).__name__


def _value(key: str, value: Any) -> Any:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return value
    if isinstance(value, list | tuple):
        if len(value) > MAX_LIST:
            raise TypeError(f"record {key!r}: a list of {len(value)} values (at most {MAX_LIST})")
        out = []
        for v in value:
            v = v.item() if isinstance(v, np.generic) else v
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise TypeError(f"record {key!r}: a list holds numbers only, got {v!r}")
            out.append(float(v))
        return out
    raise TypeError(f"record {key!r}: {type(value).__name__} is not a number, a string, a boolean, None or a list")


def check_record(result: Any) -> dict[str, Any]:
    """An experiment's result as a row's values: a flat dict of plain values.

    Parameters
    ----------
    result : Any
        What the experiment returned.

    Returns
    -------
    dict of str to Any
        The record, numpy scalars and arrays made plain (a list holds floats).

    Raises
    ------
    TypeError
        When it is not a dict of str to float, int, bool, str, None or a short list of
        numbers, or uses one of the sweep's own columns.
    """
    if not isinstance(result, Mapping):
        raise TypeError(f"an experiment returns a dict of values, not {type(result).__name__}")
    record: dict[str, Any] = {}
    for key, value in result.items():
        if not isinstance(key, str) or not key:
            raise TypeError(f"a record's keys are non-empty strings, got {key!r}")
        if key in RESERVED:
            raise TypeError(f"record {key!r}: the sweep's own column")
        record[key] = _value(key, value)
    return record


@functools.lru_cache(maxsize=4)
def _base(base_toml: str) -> tuple[antenna.Config, dict[str, Any]]:
    config = antenna.Config.from_toml(base_toml)
    return config, config.to_dict()


# Building a configuration designs the engine (milliseconds): a chunk's runs that differ only
# by their seed share one.
@functools.lru_cache(maxsize=64)
def _config(base_toml: str, keys_json: str) -> antenna.Config:
    config, data = _base(base_toml)
    keys = json.loads(keys_json)
    return design.apply(data, keys) if keys else config


@functools.lru_cache(maxsize=16)
def _experiment(name: str) -> Experiment:
    return resolve(name)


def run_one(base_toml: str, experiment: str, options: Mapping[str, Any], task: RunTask) -> RunResult:
    """One run: its configuration built, the experiment called, its record checked and timed.

    Parameters
    ----------
    base_toml : str
        The base configuration's TOML.
    experiment : str
        The experiment's name (:func:`antenna.sweep.experiments.resolve`).
    options : mapping of str to Any
        The sweep's options for the experiment.
    task : tuple
        ``(run, seed, keys, run_options)``: the run's id, seed, configuration keys and
        options over ``options``.

    Returns
    -------
    tuple
        ``(run, record, wall_s, error)``: the record is None and the error
        ``"ExceptionType: message"`` when the run raised.
    """
    run, seed, keys, run_options = task
    start = time.perf_counter()
    record: dict[str, Any] | None = None
    error: str | None = None
    try:
        config = _config(base_toml, json.dumps(keys))
        record = check_record(_experiment(experiment)(config, seed, **{**options, **run_options}))
    except Exception as e:  # a run's failure is its row's, not the sweep's
        error = error_text(e)
    return run, record, time.perf_counter() - start, error


def sweep_chunk(base_toml: str, experiment: str, options: Mapping[str, Any], runs: list[RunTask]) -> list[RunResult]:
    """A chunk of runs, one after the other (a worker's task; Ray names its process after it).

    Parameters
    ----------
    base_toml : str
        The base configuration's TOML.
    experiment : str
        The experiment's name.
    options : mapping of str to Any
        The sweep's options for the experiment.
    runs : list of tuple
        Each run's ``(run, seed, keys, run_options)``.

    Returns
    -------
    list of tuple
        Each run's ``(run, record, wall_s, error)``, in order.
    """
    return [run_one(base_toml, experiment, options, task) for task in runs]


def _watch_parent(parent: int) -> None:
    while True:
        if os.getppid() != parent:
            # The driver is gone (killed, say): nobody will read this worker's results.
            os._exit(70)
        time.sleep(ORPHAN_POLL_S)


def init_worker(parent: int) -> None:
    """A local pool worker's start: one BLAS thread, Ctrl-C left to the driver, and an exit of its
    own when the driver dies.

    Parameters
    ----------
    parent : int
        The driver's process id; when the worker's parent is no longer it, the worker exits.
    """
    os.environ.update(THREAD_ENV)
    # Ctrl-C reaches the whole process group: the driver decides, and terminates the workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent,), name="sweep-orphan-watch", daemon=True).start()
