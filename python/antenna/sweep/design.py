"""What a sweep varies: dotted keys of the configuration, and the designs that give their values.

A dotted key names a value of the configuration as its TOML does: ``beam.young_modulus_pa``,
``sensors.force_torque.seed``, ``detection.thresholds`` (the whole list),
``detection.thresholds[1]`` (one entry), ``objects[0].radius_m``. A key ``options.NAME`` is not
the configuration's: it is the experiment's keyword argument ``NAME`` (the move's
``movement``, say). Keys are set on ``Config.to_dict()`` and the configuration is rebuilt with
``Config.from_dict``, which checks it whole.

Two designs:

- :class:`Grid`: the cartesian product of each key's values (the last key varies fastest),
  times the seeds (innermost);
- :class:`RandomDesign`: ``samples`` points, each key drawn from its distribution and each point
  its own seed, all from numpy's ``default_rng(design_seed)``: the same design every time.

A value given as :class:`Scale` multiplies the base configuration's value: the table records
the resulting value under the key and the factor under ``KEY:scale``.

>>> grid = Grid({"beam.young_modulus_pa": Scale([0.8, 1.0, 1.2]), "control.mode": ["complete", "motor_only"]},
...             seeds=[0, 1])
>>> len(grid)
12
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import antenna

__all__ = [
    "OPTIONS_PREFIX",
    "SCALE_SUFFIX",
    "Grid",
    "Point",
    "RandomDesign",
    "Scale",
    "apply",
    "get_key",
    "parse_key",
    "set_key",
]

#: Keys under this prefix are the experiment's keyword arguments, not the configuration's.
OPTIONS_PREFIX = "options."
#: The column of a scaled key's factor is the key with this suffix.
SCALE_SUFFIX = ":scale"
# Seeds are stored as int64 in the table.
MAX_SEED = 2**63 - 1
DISTRIBUTIONS = ("uniform", "loguniform", "choice")

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[[0-9]+\])*)")
_INDEX = re.compile(r"\[([0-9]+)\]")


def _config_error(key: str, why: str) -> antenna.ConfigError:
    """The engine's error for a key, worded as the engine words its own (``key`` set)."""
    error = antenna.ConfigError(f"invalid configuration key `{key}`: {why}")
    error.key = key
    return error


def parse_key(key: str) -> tuple[str | int, ...]:
    """The path of a dotted key: its names and list indices, in order.

    Parameters
    ----------
    key : str
        For example ``"objects[0].radius_m"`` or ``"detection.thresholds[1]"``.

    Returns
    -------
    tuple of str or int
        For example ``("objects", 0, "radius_m")``.

    Raises
    ------
    antenna.ConfigError
        When ``key`` is not a dotted key (its ``key`` attribute is the text).
    """
    if not isinstance(key, str) or not key:
        raise _config_error(str(key), "a key is a non-empty dotted name, such as beam.length_m")
    path: list[str | int] = []
    for segment in key.split("."):
        match = _SEGMENT.fullmatch(segment)
        if match is None:
            raise _config_error(key, f"{segment!r} is not a name with optional [index] (such as objects[0])")
        path.append(match.group(1))
        path.extend(int(i) for i in _INDEX.findall(match.group(2)))
    return tuple(path)


def _walk(data: Any, key: str, path: tuple[str | int, ...], create: bool) -> tuple[Any, str | int]:
    """The container holding the last step of ``path``, and that step."""
    node = data
    for depth in range(len(path) - 1):
        node = _step(node, key, path, depth, create)
    return node, path[-1]


def _prefix(path: tuple[str | int, ...], depth: int) -> str:
    text = ""
    for step in path[: depth + 1]:
        text += f"[{step}]" if isinstance(step, int) else (f".{step}" if text else step)
    return text


def _step(node: Any, key: str, path: tuple[str | int, ...], depth: int, create: bool) -> Any:
    step = path[depth]
    where = _prefix(path, depth - 1) if depth else "the configuration"
    if isinstance(step, int):
        if not isinstance(node, list):
            raise _config_error(key, f"{where} is not a list, it has no [{step}]")
        if step >= len(node):
            raise _config_error(key, f"index {step} is out of range: {where} has {len(node)} entries")
        return node[step]
    if not isinstance(node, dict):
        raise _config_error(key, f"{where} is a value, not a section with {step!r}")
    if step not in node:
        if not create:
            raise _config_error(key, f"the configuration has no value at {_prefix(path, depth)}")
        # A section the document leaves out (its keys all optional): Config.from_dict judges it.
        node[step] = {}
    return node[step]


def get_key(data: Mapping[str, Any], key: str) -> Any:
    """The value at a dotted key of a configuration's dict.

    Parameters
    ----------
    data : dict
        A configuration as ``Config.to_dict()`` gives it.
    key : str
        The dotted key.

    Returns
    -------
    Any
        The value there (a copy of a list or a section).

    Raises
    ------
    antenna.ConfigError
        When the key is malformed or names nothing in ``data``.
    """
    path = parse_key(key)
    node, _ = _walk(data, key, path, create=False)
    return copy.deepcopy(_step(node, key, path, len(path) - 1, create=False))


def set_key(data: dict[str, Any], key: str, value: Any) -> None:
    """Set the value at a dotted key of a configuration's dict, in place.

    A missing name is added (an optional key the dict leaves out); ``Config.from_dict`` then
    refuses it when the configuration has no such key. A missing index is refused here.

    Parameters
    ----------
    data : dict
        A configuration as ``Config.to_dict()`` gives it.
    key : str
        The dotted key.
    value
        The value (a copy is stored).

    Raises
    ------
    antenna.ConfigError
        When the key is malformed, an index is out of range, or a step is not a section or a
        list.
    """
    path = parse_key(key)
    node, last = _walk(data, key, path, create=True)
    if isinstance(last, int):
        if not isinstance(node, list):
            raise _config_error(key, f"{_prefix(path, len(path) - 2)} is not a list, it has no [{last}]")
        if last >= len(node):
            raise _config_error(
                key, f"index {last} is out of range: {_prefix(path, len(path) - 2)} has {len(node)} entries"
            )
        node[last] = copy.deepcopy(value)
    else:
        if not isinstance(node, dict):
            raise _config_error(key, f"{_prefix(path, len(path) - 2)} is a value, not a section with {last!r}")
        node[last] = copy.deepcopy(value)


def apply(base: antenna.Config | Mapping[str, Any], values: Mapping[str, Any]) -> antenna.Config:
    """A configuration: ``base`` with each dotted key of ``values`` set, checked whole.

    Parameters
    ----------
    base : antenna.Config or dict
        The configuration, or its ``to_dict()`` (not changed).
    values : mapping of str to Any
        Dotted key to value, for example ``{"beam.density_kg_per_m": 0.005}``.

    Returns
    -------
    antenna.Config
        The new configuration.

    Raises
    ------
    antenna.ConfigError
        On a malformed or unknown key, an index out of range, or a value the configuration
        cannot take (the message names the key).
    """
    data = copy.deepcopy(dict(base)) if isinstance(base, Mapping) else base.to_dict()
    for key, value in values.items():
        set_key(data, key, value)
    try:
        return antenna.Config.from_dict(data)
    except antenna.ConfigError as error:
        if any(key in str(error) for key in values) or len(values) != 1:
            raise
        # The engine named a key the value led to (a section, say): name the key that was set.
        (key,) = values
        raise _config_error(key, str(error)) from error


def _plain(value: Any, key: str) -> Any:
    """A design value as JSON and Config.from_dict take it (numpy scalars and arrays made plain)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, tuple):
        value = list(value)
    if isinstance(value, list):
        return [_plain(v, key) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v, key) for k, v in value.items()}
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise antenna.InputError(f"{key}: {value} is not a finite number")
        return value
    raise antenna.InputError(f"{key}: {value!r} is not a number, a string, a boolean or a list of them")


def _number(value: Any, key: str) -> float:
    value = _plain(value, key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise antenna.InputError(f"{key}: {value!r} is not a number")
    return float(value)


def _scaled(base_value: Any, factor: float, key: str) -> Any:
    """``base_value`` times ``factor``: a number, or each number of a list; an integer stays one."""
    if isinstance(base_value, bool) or base_value is None or isinstance(base_value, str | dict):
        raise _config_error(key, f"a scale multiplies a number or a list of numbers, the base holds {base_value!r}")
    if isinstance(base_value, list):
        return [_scaled(v, factor, key) for v in base_value]
    if isinstance(base_value, int):
        return int(round(base_value * factor))
    return float(base_value) * factor


class Scale:
    """Values of a key as factors of the base configuration's value.

    In a :class:`Grid`, ``Scale([0.8, 1.0, 1.2])``; in a :class:`RandomDesign`, a distribution
    of the factor, ``Scale(("uniform", 0.8, 1.2))``. A list (``detection.thresholds``) is scaled
    entry by entry; an integer is rounded.

    Parameters
    ----------
    factors : sequence of float or tuple
        The factors (a grid's), or a distribution of them (a random design's): see
        :class:`RandomDesign`.

    Raises
    ------
    antenna.InputError
        When a factor is not a finite number.
    """

    def __init__(self, factors: Sequence[float] | tuple[Any, ...]) -> None:
        if isinstance(factors, tuple) and factors and isinstance(factors[0], str):
            self.factors: list[float] | None = None
            self.distribution: tuple[Any, ...] | None = factors
        else:
            self.factors = [_number(f, "scale") for f in factors]
            self.distribution = None

    def __repr__(self) -> str:
        return f"Scale({self.factors if self.factors is not None else self.distribution!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scale) and (self.factors, self.distribution) == (other.factors, other.distribution)

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True)
class Point:
    """One run of a design: its id, its seed and the values of its keys.

    Parameters
    ----------
    run : int
        The run's id: its index in the design.
    seed : int
        The run's seed, handed to the experiment.
    values : dict of str to Any
        Each key's value (a scaled key's resulting value), ``options.*`` keys included.
    factors : dict of str to float
        Each scaled key's factor.
    """

    run: int
    seed: int
    values: dict[str, Any] = field(default_factory=dict)
    factors: dict[str, float] = field(default_factory=dict)

    @property
    def config_values(self) -> dict[str, Any]:
        """The configuration's keys of :attr:`values` (the ``options.*`` left out)."""
        return {k: v for k, v in self.values.items() if not k.startswith(OPTIONS_PREFIX)}

    @property
    def options(self) -> dict[str, Any]:
        """The experiment's options this point sets (``options.NAME`` as ``NAME``)."""
        n = len(OPTIONS_PREFIX)
        return {k[n:]: v for k, v in self.values.items() if k.startswith(OPTIONS_PREFIX)}

    def columns(self) -> dict[str, Any]:
        """The point's columns of the table: each key's value, and each scaled key's factor.

        Returns
        -------
        dict of str to Any
            Key to value, and ``KEY:scale`` to factor.
        """
        out: dict[str, Any] = {}
        for key, value in self.values.items():
            out[key] = value
            if key in self.factors:
                out[key + SCALE_SUFFIX] = self.factors[key]
        return out


def _check_key(key: Any) -> str:
    if not isinstance(key, str):
        raise antenna.InputError(f"a design's key is a dotted string, got {key!r}")
    if key.startswith(OPTIONS_PREFIX):
        name = key[len(OPTIONS_PREFIX) :]
        if not name.isidentifier():
            raise _config_error(key, f"{name!r} is not an option's name")
    else:
        parse_key(key)
    return key


def _seeds(seeds: int | Iterable[int]) -> list[int]:
    values = list(range(seeds)) if isinstance(seeds, int) else [_plain(s, "seeds") for s in seeds]
    for s in values:
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= MAX_SEED:
            raise antenna.InputError(f"seeds: {s!r} is not a seed (a whole number from 0 to 2^63 - 1)")
    return values


def _resolve(base: Mapping[str, Any], key: str, factor: float) -> Any:
    if key.startswith(OPTIONS_PREFIX):
        raise antenna.InputError(f"{key}: an option has no base value to scale")
    return _scaled(get_key(base, key), factor, key)


class Grid:
    """A grid design: every combination of the keys' values, each with every seed.

    Runs are numbered in order: the first key varies slowest, the seeds fastest.

    Parameters
    ----------
    axes : mapping of str to sequence or Scale
        Dotted key to its values, or to :class:`Scale` factors of the base value.
    seeds : int or iterable of int, default (0,)
        The seeds of every combination; an int ``n`` means ``range(n)``.

    Raises
    ------
    antenna.ConfigError
        On a malformed key.
    antenna.InputError
        On values that are not a list of plain values, or a bad seed.
    """

    def __init__(self, axes: Mapping[str, Sequence[Any] | Scale], seeds: int | Iterable[int] = (0,)) -> None:
        self.axes: dict[str, list[Any] | Scale] = {}
        for key, values in axes.items():
            _check_key(key)
            if isinstance(values, Scale):
                if values.factors is None:
                    raise antenna.InputError(f"{key}: a grid scales by a list of factors, not a distribution")
                self.axes[key] = values
            elif isinstance(values, str | bytes) or not isinstance(values, Sequence | np.ndarray):
                raise antenna.InputError(f"{key}: a grid's values are a list, got {values!r}")
            else:
                self.axes[key] = [_plain(v, key) for v in values]
        self.seeds = _seeds(seeds)

    def __len__(self) -> int:
        return math.prod(len(self._values(v)) for v in self.axes.values()) * len(self.seeds)

    @staticmethod
    def _values(axis: list[Any] | Scale) -> list[Any]:
        return list(axis.factors or []) if isinstance(axis, Scale) else axis

    def points(self, base: Mapping[str, Any]) -> list[Point]:
        """Every run of the grid.

        Parameters
        ----------
        base : dict
            The base configuration's ``to_dict()``, which scaled keys multiply.

        Returns
        -------
        list of Point
            In the order of their ids.

        Raises
        ------
        antenna.ConfigError
            When a scaled key has no number in ``base``.
        """
        keys = list(self.axes)
        # Resolve each scaled value once, not once per combination.
        choices: list[list[tuple[Any, float | None]]] = []
        for key in keys:
            axis = self.axes[key]
            if isinstance(axis, Scale):
                choices.append([(_resolve(base, key, f), f) for f in axis.factors or []])
            else:
                choices.append([(v, None) for v in axis])
        points: list[Point] = []
        for combination in itertools.product(*choices):
            values = {k: v for k, (v, _) in zip(keys, combination, strict=True)}
            factors = {k: f for k, (_, f) in zip(keys, combination, strict=True) if f is not None}
            for seed in self.seeds:
                points.append(Point(len(points), seed, values, factors))
        return points

    def to_dict(self) -> dict[str, Any]:
        """The design as JSON (the sweep's manifest), its keys in order.

        Returns
        -------
        dict
            ``kind``, ``axes`` (a list of ``{"key", "values"}`` or ``{"key", "scale"}``) and
            ``seeds``.
        """
        axes = [
            {"key": k, "scale": list(v.factors or [])} if isinstance(v, Scale) else {"key": k, "values": v}
            for k, v in self.axes.items()
        ]
        return {"kind": "grid", "axes": axes, "seeds": self.seeds}

    def __repr__(self) -> str:
        return f"Grid({len(self.axes)} keys, {len(self.seeds)} seeds: {len(self)} runs)"


def _distribution(spec: Any, key: str) -> tuple[Any, ...]:
    """A distribution ``("uniform", lo, hi)``, ``("loguniform", lo, hi)`` or ``("choice", [..])``, checked."""
    if isinstance(spec, Sequence) and not isinstance(spec, str) and spec and isinstance(spec[0], str):
        kind = spec[0]
        if kind == "choice" and len(spec) == 2 and isinstance(spec[1], Sequence) and not isinstance(spec[1], str):
            values = [_plain(v, key) for v in spec[1]]
            if not values:
                raise antenna.InputError(f"{key}: a choice needs at least one value")
            return ("choice", values)
        if kind in ("uniform", "loguniform") and len(spec) == 3:
            lo, hi = _number(spec[1], key), _number(spec[2], key)
            if not lo <= hi:
                raise antenna.InputError(f"{key}: {kind} needs low <= high, got {lo} and {hi}")
            if kind == "loguniform" and lo <= 0:
                raise antenna.InputError(f"{key}: loguniform needs positive bounds, got {lo}")
            return (kind, lo, hi)
    raise antenna.InputError(
        f"{key}: a distribution is ('uniform', low, high), ('loguniform', low, high) or ('choice', [values]), "
        f"got {spec!r}"
    )


class RandomDesign:
    """A random design: ``samples`` points, each key drawn from its distribution.

    Drawn with ``numpy.random.default_rng(design_seed)``: first every point's seed, then each
    key's values in the order given, so the same arguments give the same design.

    Parameters
    ----------
    samples : int
        How many runs.
    distributions : mapping of str to tuple or Scale
        Dotted key to ``("uniform", low, high)``, ``("loguniform", low, high)`` or
        ``("choice", [values])``; or to a :class:`Scale` of such a distribution, whose draws
        multiply the base value.
    design_seed : int, default 0
        The seed of the draws.

    Raises
    ------
    antenna.ConfigError
        On a malformed key.
    antenna.InputError
        On a malformed distribution or a negative number of samples.
    """

    def __init__(
        self, samples: int, distributions: Mapping[str, tuple[Any, ...] | Scale], design_seed: int = 0
    ) -> None:
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 0:
            raise antenna.InputError(f"samples must be a whole number of runs, got {samples!r}")
        self.samples = samples
        self.design_seed = _seeds([design_seed])[0]
        self.distributions: dict[str, tuple[Any, ...] | Scale] = {}
        for key, spec in distributions.items():
            _check_key(key)
            if isinstance(spec, Scale):
                if spec.distribution is None:
                    raise antenna.InputError(f"{key}: a random design scales by a distribution, not a list")
                self.distributions[key] = Scale(_distribution(spec.distribution, key))
            else:
                self.distributions[key] = _distribution(spec, key)

    def __len__(self) -> int:
        return self.samples

    @staticmethod
    def _draw(rng: np.random.Generator, spec: tuple[Any, ...], n: int) -> list[Any]:
        kind = spec[0]
        if kind == "uniform":
            return [float(x) for x in rng.uniform(spec[1], spec[2], n)]
        if kind == "loguniform":
            return [float(x) for x in np.exp(rng.uniform(np.log(spec[1]), np.log(spec[2]), n))]
        return [spec[1][int(i)] for i in rng.integers(0, len(spec[1]), n)]

    def points(self, base: Mapping[str, Any]) -> list[Point]:
        """Every run of the design.

        Parameters
        ----------
        base : dict
            The base configuration's ``to_dict()``, which scaled keys multiply.

        Returns
        -------
        list of Point
            In the order of their ids.

        Raises
        ------
        antenna.ConfigError
            When a scaled key has no number in ``base``.
        """
        rng = np.random.default_rng(self.design_seed)
        seeds = [int(s) for s in rng.integers(0, 2**31, self.samples)]
        columns: dict[str, list[Any]] = {}
        factors: dict[str, list[float]] = {}
        for key, spec in self.distributions.items():
            if isinstance(spec, Scale):
                assert spec.distribution is not None
                drawn = self._draw(rng, spec.distribution, self.samples)
                factors[key] = [float(f) for f in drawn]
                columns[key] = [_resolve(base, key, float(f)) for f in drawn]
            else:
                columns[key] = self._draw(rng, spec, self.samples)
        return [
            Point(
                i,
                seeds[i],
                {k: v[i] for k, v in columns.items()},
                {k: f[i] for k, f in factors.items()},
            )
            for i in range(self.samples)
        ]

    def to_dict(self) -> dict[str, Any]:
        """The design as JSON (the sweep's manifest), its keys in order.

        Returns
        -------
        dict
            ``kind``, ``samples``, ``design_seed`` and ``distributions`` (a list of
            ``{"key", "distribution"}`` or ``{"key", "scale"}``).
        """
        out = []
        for key, spec in self.distributions.items():
            if isinstance(spec, Scale):
                out.append({"key": key, "scale": list(spec.distribution or ())})
            else:
                out.append({"key": key, "distribution": list(spec)})
        return {"kind": "random", "samples": self.samples, "design_seed": self.design_seed, "distributions": out}

    def __repr__(self) -> str:
        return f"RandomDesign({self.samples} samples of {len(self.distributions)} keys, design_seed={self.design_seed})"
