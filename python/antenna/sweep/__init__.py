"""Sweeps: many simulated experiments in parallel, their results a table written as they come.

:func:`run` runs an experiment (a built-in of :data:`EXPERIMENTS`, or any importable
``f(config, seed) -> dict``) at every point of a design (:class:`Grid`, :class:`RandomDesign`)
on local processes or on Ray. With ``out=DIR`` each chunk of runs is written to DIR as one
Parquet file the moment it completes, beside a manifest (``sweep.json``); started again on the
same DIR, a sweep runs only the chunks that are missing, so a killed sweep loses at most the
chunks that were running. The table has one row per run: ``run`` (the design's index),
``seed``, one column per design key, the experiment's record, ``wall_s`` and ``error`` (None, or
``"ExceptionType: message"``: a run that raises is a row, not the end of the sweep).

>>> from antenna import sweep
>>> design = sweep.Grid({"beam.young_modulus_pa": sweep.Scale([0.8, 1.0, 1.2]),
...                      "control.mode": ["complete", "motor_only"]}, seeds=range(3))
>>> table = sweep.run("move", design, out="sweeps/damping", workers=2)  # doctest: +SKIP
>>> table.groupby("control.mode").residual_pp_mm.mean()  # doctest: +SKIP

The command line runs a spec file (:mod:`antenna.sweep.spec`):
``python -m antenna sweep sweeps/damping.toml --workers 4 --plot``. The extras: ``sweep``
(pandas and pyarrow, for the table) and ``ray``; importing this module needs neither.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import antenna
from antenna._progress import progress as _progress
from antenna.extras import require
from antenna.sweep import experiments
from antenna.sweep._backends import backend as _backend
from antenna.sweep._worker import RunResult, RunTask
from antenna.sweep.design import (
    OPTIONS_PREFIX,
    SCALE_SUFFIX,
    Grid,
    Point,
    RandomDesign,
    Scale,
    apply,
    get_key,
    parse_key,
    set_key,
)
from antenna.sweep.experiments import EXPERIMENTS
from antenna.sweep.plots import plot_damping, plot_thresholds
from antenna.sweep.spec import Spec, load_spec
from antenna.sweep.store import DifferentSweep, Folder, design_columns, frame, read, rows_table

__all__ = [
    "EXPERIMENTS",
    "OPTIONS_PREFIX",
    "SCALE_SUFFIX",
    "DifferentSweep",
    "Grid",
    "Point",
    "RandomDesign",
    "Scale",
    "Spec",
    "apply",
    "default_chunk_size",
    "get_key",
    "load_spec",
    "parse_key",
    "plot_damping",
    "plot_thresholds",
    "read",
    "run",
    "set_key",
    "sweep",
]

#: The most runs in a chunk by default: a chunk is a file, and what a killed sweep loses.
MAX_CHUNK = 20
#: Chunks per worker by default: enough that the last ones finish close together.
CHUNKS_PER_WORKER = 4


def default_chunk_size(runs: int, workers: int) -> int:
    """Runs per chunk: about 4 chunks per worker, at most 20 runs and at least 1.

    Parameters
    ----------
    runs : int
        The design's runs.
    workers : int
        The workers (processes or Ray CPUs).

    Returns
    -------
    int
        The chunk size.
    """
    return max(1, min(MAX_CHUNK, math.ceil(runs / (CHUNKS_PER_WORKER * max(1, workers)))))


def _plain_options(options: Mapping[str, Any] | None) -> dict[str, Any]:
    options = dict(options or {})
    for name in options:
        if not isinstance(name, str) or not name.isidentifier():
            raise antenna.InputError(f"an option's name is an identifier, got {name!r}")
    try:
        # Sorted: the manifest's hash must not depend on the order options were given in.
        plain: dict[str, Any] = json.loads(json.dumps(options, sort_keys=True, allow_nan=False))
    except (TypeError, ValueError) as error:
        raise antenna.InputError(f"options must be plain values (numbers, strings, lists): {error}") from None
    return plain


# More distinct configurations than this (some 7 ms each to build) get a progress line.
VALIDATION_PROGRESS = 500


def _validate(points: Sequence[Point], base: Mapping[str, Any], name: str, show: bool) -> None:
    """Build every distinct configuration of the design once, before any run: a bad key or
    value is refused now, not as a failed row hours later."""
    distinct: dict[str, Point] = {}
    for point in points:
        distinct.setdefault(json.dumps(point.config_values), point)
    enabled = show and len(distinct) > VALIDATION_PROGRESS
    with _progress(len(distinct), f"sweep {name}: checking", unit="configurations", enabled=enabled) as bar:
        for point in distinct.values():
            values = point.config_values
            try:
                apply(base, values)
            except antenna.ConfigError as error:
                if any(key in str(error) for key in values):
                    raise
                where = ", ".join(f"{k}={v!r}" for k, v in values.items())
                named = antenna.ConfigError(f"design point {point.run} ({where}): {error}")
                named.key = getattr(error, "key", "")
                raise named from error
            bar.update()


def _rows(points: Sequence[Point], results: Sequence[RunResult]) -> list[dict[str, Any]]:
    rows = []
    for point, (run, record, wall_s, error) in zip(points, results, strict=True):
        if run != point.run:
            raise AssertionError(f"chunk results out of order: {run} for {point.run}")
        row: dict[str, Any] = {"run": point.run, "seed": point.seed, **point.columns()}
        if record is not None:
            clash = sorted(set(record) & set(row))
            if clash:
                record, error = None, f"TypeError: record {clash[0]!r} is also a design's column"
        row.update(record or {})
        row["wall_s"] = wall_s
        row["error"] = error
        rows.append(row)
    return rows


def _tasks(points: Sequence[Point]) -> list[RunTask]:
    return [(p.run, p.seed, p.config_values, p.options) for p in points]


def run(
    experiment: str | experiments.Experiment,
    design: Grid | RandomDesign,
    *,
    base: antenna.Config | None = None,
    options: Mapping[str, Any] | None = None,
    out: str | os.PathLike[str] | None = None,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    chunk_size: int | None = None,
    progress: bool = True,
) -> Any:
    """Run ``experiment`` at every point of ``design``, in parallel; the table of the results.

    Before any run, every distinct configuration of the design is built (a bad key or value is
    refused, naming it) and the options are checked against the experiment's signature. Then
    the runs go in chunks (chunk k: runs ``[k * chunk_size, (k + 1) * chunk_size)``) to the
    backend, and each chunk is written to ``out`` as it completes (see :mod:`antenna.sweep.store`).
    The table is the same, but for ``wall_s``, whatever the backend and the number of workers.

    Parameters
    ----------
    experiment : str or callable
        A built-in's name (:data:`EXPERIMENTS`), ``"package.module:function"``, or such a
        module-level callable ``f(config, seed, **options) -> dict``.
    design : Grid or RandomDesign
        The runs.
    base : antenna.Config, optional
        The configuration the design's keys are set on (``antenna.Config()`` when None).
    options : mapping, optional
        Keyword arguments of every run of the experiment (plain values); a design's
        ``options.NAME`` keys override them.
    out : str or os.PathLike, optional
        The folder of the table and its manifest; None keeps the table in memory only. A folder
        that holds this sweep is resumed; one that holds another is refused.
    workers : int, optional
        Local processes (the machine's CPUs when None; 1 runs in this process), or the CPUs of
        the local Ray cluster started when Ray is not initialised.
    backend : {"local", "ray"}, default "local"
        Local processes (``spawn``), or Ray tasks.
    address : str, optional
        The address of a Ray cluster to connect to (``backend="ray"``).
    chunk_size : int, optional
        Runs per chunk (:func:`default_chunk_size` when None, or the size a resumed folder
        was written with).
    progress : bool, default True
        Report the runs done, failed, their rate and the time left on stderr.

    Returns
    -------
    pandas.DataFrame
        One row per run, sorted by ``run``: ``run``, ``seed``, the design's keys (and a scaled
        key's factor, ``KEY:scale``), the experiment's record, ``wall_s``, ``error``. With
        ``out``, read back from the folder's files.

    Raises
    ------
    antenna.ConfigError
        On a design key or value the configuration refuses (the message names the key).
    antenna.InputError
        On an unknown experiment or backend, an option the experiment does not take, or a
        bad number of workers.
    DifferentSweep
        When ``out`` holds another sweep.
    antenna.StorageError
        When ``out`` cannot be written, or another sweep is writing to it.
    antenna.MissingExtra
        When pandas or pyarrow (the ``sweep`` extra) or Ray (the ``ray`` extra) is missing.
    """
    require("pandas", extra="sweep", feature="a sweep")
    require("pyarrow.parquet", extra="sweep", feature="a sweep")
    if not isinstance(design, Grid | RandomDesign):
        raise antenna.InputError(f"a design is a Grid or a RandomDesign, got {type(design).__name__}")
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1):
        raise antenna.InputError(f"chunk_size must be a whole number at least 1, got {chunk_size!r}")
    base = base if base is not None else antenna.Config()
    name = experiments.reference(experiment)
    function = experiments.resolve(name)
    options = _plain_options(options)
    keys = design.axes if isinstance(design, Grid) else design.distributions
    option_keys = {k[len(OPTIONS_PREFIX) :]: None for k in keys if k.startswith(OPTIONS_PREFIX)}
    experiments.check_options(function, name, {**options, **option_keys})
    base_toml, base_dict = base.to_toml(), base.to_dict()
    points = design.points(base_dict)
    _validate(points, base_dict, name, progress)
    spec = design.to_dict()
    fields = {"experiment": name, "options": options, "design": spec, "base": base_toml}
    columns = design_columns(spec)
    chosen = _backend(backend, workers, address)
    folder: Folder | None = None
    try:
        folder = Folder(out) if out is not None else None
        # A folder of another sweep is refused before a worker (or Ray) starts.
        stored = folder.stored_chunk_size(fields) if folder is not None else None
        size = chunk_size or stored or default_chunk_size(len(points), chosen.workers)
        chunks = {k: points[start : start + size] for k, start in enumerate(range(0, len(points), size))}
        tables: dict[int, Any] = {}
        done: set[int] = set()
        if folder is not None:
            folder.start(fields, size, len(points))
            done = folder.done({k: [p.run for p in chunk] for k, chunk in chunks.items()})
        todo = [k for k in chunks if k not in done]
        remaining = sum(len(chunks[k]) for k in todo)
        if done and progress:
            print(
                f"sweep {name}: {len(points) - remaining} of {len(points)} runs already in {out}, "
                f"running the other {remaining}",
                file=sys.stderr,
            )
        with _progress(remaining, f"sweep {name}", unit="runs", enabled=progress, failed=True) as bar:

            def on_done(k: int, results: list[RunResult]) -> None:
                rows = _rows(chunks[k], results)
                table = rows_table(rows)
                if folder is not None:
                    folder.write(k, table)
                else:
                    tables[k] = table
                bar.update(len(rows), failed=sum(row["error"] is not None for row in rows))

            if todo:
                chosen.run(base_toml, name, options, [(k, _tasks(chunks[k])) for k in todo], on_done)
        if folder is not None:
            return frame(folder.tables(sorted(chunks)), columns)
        return frame([tables[k] for k in sorted(tables)], columns)
    finally:
        chosen.close()
        if folder is not None:
            folder.close()


#: The same as :func:`run`: ``antenna.sweep.sweep(...)``.
sweep = run
