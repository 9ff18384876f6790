"""A sweep written as a TOML file, for ``python -m antenna sweep SPEC.toml``.

::

    experiment = "move"          # a built-in (antenna.sweep.EXPERIMENTS) or "package.module:function"
    chunk_size = 10              # optional: runs per chunk (file) of the table
    plot = "damping"             # optional: the figure of --plot, "thresholds" or "damping"

    [options]                    # the experiment's keyword arguments
    movement = "azimuthal"

    [base]                       # optional: the configuration every run starts from
    profile = "ideal"            # "ideal" or "lab" (antenna.exploration.profile_config), or
    # config = "antenna.toml"    # a configuration file, relative to this file
    [base.set]                   # optional: dotted keys set on it for every run
    "simulation.plant" = "modal"

    [grid]                       # a grid design...
    "beam.young_modulus_pa" = {scale = [0.8, 1.0, 1.2]}
    "control.mode" = ["complete", "motor_only"]
    "options.hold_s" = [2.1, 3.0]
    seeds = [0, 1, 2]            # or {count = 10, first = 100}

    # [random]                   # ...or a random one
    # samples = 200
    # design_seed = 1
    # "beam.density_kg_per_m" = {uniform = [0.004, 0.006]}   # or loguniform, or ["uniform", lo, hi]
    # "beam.young_modulus_pa" = {scale = {uniform = [0.8, 1.2]}}
    # "control.mode" = {choice = ["complete", "motor_only"]}

Every mistake is an :class:`antenna.ConfigError` naming its key (the command's exit status 3),
said before any run.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import antenna
from antenna.sweep.design import OPTIONS_PREFIX, Grid, RandomDesign, Scale, apply
from antenna.sweep.experiments import check_options, resolve

__all__ = ["PLOTS", "Spec", "load_spec", "spec_from_dict"]

KEYS = ("experiment", "options", "base", "grid", "random", "chunk_size", "plot")
BASE_KEYS = ("profile", "config", "set")
#: The figures a spec's ``plot`` names (functions of :mod:`antenna.sweep.plots`).
PLOTS = ("thresholds", "damping")
# The figure of ``--plot`` when the spec names none.
DEFAULT_PLOTS = {"free_move": "thresholds", "move": "damping"}
DISTRIBUTIONS = ("uniform", "loguniform", "choice")


def _error(key: str, why: str) -> antenna.ConfigError:
    error = antenna.ConfigError(f"invalid sweep key `{key}`: {why}" if key else f"invalid sweep: {why}")
    error.key = key
    return error


def _table(data: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise _error(key, f"a table, got {value!r}")
    return value


def _whole(value: Any, key: str, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise _error(key, f"a whole number at least {least}, got {value!r}")
    return value


@dataclass
class Spec:
    """A sweep read from its spec file: what :func:`antenna.sweep.run` takes.

    Parameters
    ----------
    experiment : str
        The experiment's name.
    design : Grid or RandomDesign
        The design.
    base : antenna.Config
        The configuration every run starts from.
    options : dict
        The experiment's options.
    chunk_size : int or None
        Runs per chunk; the default when None.
    plot : str or None
        The figure ``--plot`` draws (:data:`PLOTS`); the experiment's own when None.
    path : pathlib.Path or None
        The spec file.
    """

    experiment: str
    design: Grid | RandomDesign
    base: antenna.Config
    options: dict[str, Any] = field(default_factory=dict)
    chunk_size: int | None = None
    plot: str | None = None
    path: Path | None = None

    @property
    def figure(self) -> str | None:
        """The figure ``--plot`` draws: the spec's ``plot``, else the experiment's (or None)."""
        return self.plot or DEFAULT_PLOTS.get(self.experiment)

    def run(self, **kwargs: Any) -> Any:
        """Run the sweep (:func:`antenna.sweep.run` with the spec's arguments).

        Parameters
        ----------
        **kwargs
            ``out``, ``workers``, ``backend``, ``address``, ``progress``.

        Returns
        -------
        pandas.DataFrame
            The table, one row per run.
        """
        from antenna.sweep import run

        return run(
            self.experiment,
            self.design,
            base=self.base,
            options=self.options,
            chunk_size=self.chunk_size,
            **kwargs,
        )


def _seeds(value: Any) -> list[int] | range:
    if isinstance(value, Mapping):
        unknown = set(value) - {"count", "first"}
        if unknown:
            raise _error(f"grid.seeds.{sorted(unknown)[0]}", "seeds are {count = N, first = S} or a list")
        count = _whole(value.get("count"), "grid.seeds.count", 0)
        first = _whole(value.get("first", 0), "grid.seeds.first", 0)
        return range(first, first + count)
    if isinstance(value, list):
        return value
    raise _error("grid.seeds", f"a list of seeds or {{count = N, first = S}}, got {value!r}")


def _grid(table: Mapping[str, Any]) -> Grid:
    axes: dict[str, Any] = {}
    for key, value in table.items():
        if key == "seeds":
            continue
        where = f'grid."{key}"'
        if isinstance(value, Mapping):
            if set(value) != {"scale"} or not isinstance(value["scale"], list):
                raise _error(where, f"a list of values or {{scale = [factors]}}, got {value!r}")
            axes[key] = Scale(value["scale"])
        elif isinstance(value, list):
            axes[key] = value
        else:
            raise _error(where, f"a list of values or {{scale = [factors]}}, got {value!r}")
    try:
        return Grid(axes, seeds=_seeds(table.get("seeds", [0])))
    except antenna.ConfigError:
        raise
    except antenna.InputError as error:
        raise _error("grid", str(error)) from None


def _distribution(value: Any, where: str) -> tuple[Any, ...]:
    if isinstance(value, list) and value and isinstance(value[0], str):
        return tuple(value)
    if isinstance(value, Mapping) and len(value) == 1:
        ((kind, args),) = value.items()
        if kind in ("uniform", "loguniform") and isinstance(args, list) and len(args) == 2:
            return (kind, *args)
        if kind == "choice" and isinstance(args, list):
            return ("choice", args)
    raise _error(where, f"{{uniform = [low, high]}}, {{loguniform = [low, high]}} or {{choice = [...]}}, got {value!r}")


def _random(table: Mapping[str, Any]) -> RandomDesign:
    if "samples" not in table:
        raise _error("random.samples", "a random design needs its number of samples")
    samples = _whole(table["samples"], "random.samples", 0)
    design_seed = _whole(table.get("design_seed", 0), "random.design_seed", 0)
    distributions: dict[str, Any] = {}
    for key, value in table.items():
        if key in ("samples", "design_seed"):
            continue
        where = f'random."{key}"'
        if isinstance(value, Mapping) and set(value) == {"scale"}:
            distributions[key] = Scale(_distribution(value["scale"], where))
        else:
            distributions[key] = _distribution(value, where)
    try:
        return RandomDesign(samples, distributions, design_seed)
    except antenna.ConfigError:
        raise
    except antenna.InputError as error:
        raise _error("random", str(error)) from None


def _base(table: Mapping[str, Any], folder: Path) -> antenna.Config:
    unknown = [k for k in table if k not in BASE_KEYS]
    if unknown:
        raise _error(f"base.{unknown[0]}", f"unknown key (the keys are {', '.join(BASE_KEYS)})")
    if "profile" in table and "config" in table:
        raise _error("base", "a profile or a config file, not both")
    if "profile" in table:
        from antenna import exploration

        profile = table["profile"]
        if profile not in exploration.PROFILES:
            raise _error("base.profile", f"one of {', '.join(exploration.PROFILES)}, got {profile!r}")
        base = exploration.profile_config(profile)
    elif "config" in table:
        if not isinstance(table["config"], str):
            raise _error("base.config", f"a file's path, got {table['config']!r}")
        base = antenna.Config.load(folder / table["config"])
    else:
        base = antenna.Config()
    overrides = _table(table, "set")
    return apply(base, dict(overrides)) if overrides else base


def spec_from_dict(data: Mapping[str, Any], folder: str | os.PathLike[str] = ".") -> Spec:
    """A spec from its TOML's tables (see the module's docs).

    Parameters
    ----------
    data : mapping
        The parsed document.
    folder : str or os.PathLike, default "."
        Where a ``base.config`` path is relative to (the spec file's folder).

    Returns
    -------
    Spec
        The sweep.

    Raises
    ------
    antenna.ConfigError
        On an unknown key, a bad dotted key, a missing or unknown experiment, an option the
        experiment does not take, or a bad value (``key`` names it).
    """
    unknown = [k for k in data if k not in KEYS]
    if unknown:
        raise _error(unknown[0], f"unknown key (the keys are {', '.join(KEYS)})")
    experiment = data.get("experiment")
    if not isinstance(experiment, str):
        raise _error("experiment", f"the experiment's name is required, got {experiment!r}")
    try:
        function = resolve(experiment)
    except antenna.InputError as error:
        raise _error("experiment", str(error)) from None
    options = dict(_table(data, "options"))
    if ("grid" in data) == ("random" in data):
        raise _error("grid", "a spec has a [grid] or a [random] design (one of them)")
    design = _grid(_table(data, "grid")) if "grid" in data else _random(_table(data, "random"))
    keys = design.axes if isinstance(design, Grid) else design.distributions
    # A design's option takes any of its values: the signature only needs its name.
    every = {**options, **{k[len(OPTIONS_PREFIX) :]: None for k in keys if k.startswith(OPTIONS_PREFIX)}}
    try:
        check_options(function, experiment, every)
    except antenna.InputError as error:
        raise _error("options", str(error)) from None
    chunk_size = data.get("chunk_size")
    if chunk_size is not None:
        _whole(chunk_size, "chunk_size", 1)
    plot = data.get("plot")
    if plot is not None and plot not in PLOTS:
        raise _error("plot", f"one of {', '.join(PLOTS)}, got {plot!r}")
    base = _base(_table(data, "base"), Path(folder))
    return Spec(experiment, design, base, options, chunk_size, plot)


def _toml() -> Any:
    if sys.version_info >= (3, 11):
        import tomllib

        return tomllib
    from antenna.extras import require  # pragma: no cover - Python 3.10

    return require("tomli", extra="sweep", feature="reading a sweep's spec")  # pragma: no cover


def load_spec(path: str | os.PathLike[str]) -> Spec:
    """Read a sweep's spec file (see the module's docs).

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file.

    Returns
    -------
    Spec
        The sweep.

    Raises
    ------
    antenna.StorageError
        When the file cannot be read.
    antenna.ConfigError
        When it is not a valid spec (``key`` names the key).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise antenna.StorageError(f"cannot read {path}: {getattr(error, 'strerror', None) or error}") from None
    toml = _toml()
    try:
        data = toml.loads(text)
    except toml.TOMLDecodeError as error:
        raise _error("", f"{path} is not TOML: {error}") from None
    spec = spec_from_dict(data, path.parent)
    spec.path = path
    return spec
