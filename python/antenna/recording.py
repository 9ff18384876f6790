"""A twin's recording: named signals, one row per tick, as numpy arrays.

``Twin.run_voltages``, ``Twin.run_prescribed`` and a run's truth (``Run.truth``) return a
:class:`Recording`: a ``dict`` of arrays (so ``rec["tip_position_m"]`` works as before) that
prints its signals' shapes instead of their values and becomes a pandas table indexed by time.

>>> rec = antenna.Twin().run_voltages(np.zeros((100, 2)))  # doctest: +SKIP
>>> rec.to_pandas()["tip_position_m_x"]  # doctest: +SKIP
"""

from __future__ import annotations

import html
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from antenna.extras import require

__all__ = ["Recording", "columns_of", "states_frame"]

_AXES = ("x", "y", "z")


def _column_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """The flat column names of a per-tick signal with trailing ``shape``: a position's three
    components are ``NAME_x, NAME_y, NAME_z``, any other array's ``NAME_0, NAME_1, ...``."""
    if not shape:
        return [name]
    if name.endswith("position_m") or name.endswith("point_m") or name.endswith("positions_m"):
        if shape[-1] == 3:
            inner = [f"{name}_{a}" for a in _AXES]
            if len(shape) == 1:
                return inner
            return [f"{name}_{p}_{a}" for p in range(shape[0]) for a in _AXES]
    return [f"{name}_{k}" for k in range(int(np.prod(shape)))]


def columns_of(signals: Mapping[str, npt.NDArray[Any]], rows: int) -> dict[str, npt.NDArray[Any]]:
    """The signals with ``rows`` rows as flat columns (arrays of shape (rows, ...) flattened).

    Parameters
    ----------
    signals
        Arrays by name; those whose first dimension is not ``rows`` are left out.
    rows
        The number of rows (ticks) of the table.

    Returns
    -------
    dict of str to ndarray
        One 1-D array of length ``rows`` per column.
    """
    columns: dict[str, npt.NDArray[Any]] = {}
    for name, values in signals.items():
        values = np.asarray(values)
        if values.ndim == 0 or values.shape[0] != rows or values.dtype == object:
            continue
        flat = values.reshape(rows, int(np.prod(values.shape[1:])))
        for k, column in enumerate(_column_names(name, values.shape[1:])):
            columns[column] = flat[:, k]
    return columns


class Recording(dict[str, npt.NDArray[Any]]):
    """Signals recorded at every tick, by name (a ``dict`` of numpy arrays).

    Each array's first dimension is the tick; ``time_s`` is the time of each row. A few
    entries describe the recording rather than a tick (``point_arc_lengths_m``, the arc lengths
    of the recorded points); they stay out of :meth:`to_pandas`.
    """

    @property
    def ticks(self) -> int:
        """The number of rows (ticks) recorded."""
        time = self.get("time_s")
        if time is not None:
            return len(time)
        return max((len(v) for v in self.values() if np.ndim(v) > 0), default=0)

    @property
    def signals(self) -> list[str]:
        """The names of the per-tick signals (every entry with one row per tick)."""
        n = self.ticks
        return [k for k, v in self.items() if np.ndim(v) > 0 and len(v) == n]

    def to_pandas(self) -> Any:
        """The recording as a pandas ``DataFrame`` indexed by ``time_s``.

        A signal of several components becomes several columns: ``tip_position_m_x``, ``_y``,
        ``_z`` for a position, ``NAME_0``, ``NAME_1``, ... otherwise; the recorded points'
        positions are ``point_positions_m_P_x`` for point ``P``.

        Returns
        -------
        pandas.DataFrame
            One row per tick.

        Raises
        ------
        antenna.MissingExtra
            When pandas is not installed (``pip install 'antenna[analysis]'``).
        """
        pd = require("pandas", extra="analysis", feature="Recording.to_pandas")
        n = self.ticks
        columns = columns_of(self, n)
        time = columns.pop("time_s", None)
        index = pd.Index(time if time is not None else np.arange(n), name="time_s" if time is not None else "row")
        return pd.DataFrame(columns, index=index)

    def __repr__(self) -> str:
        n = self.ticks
        time = self.get("time_s")
        span = f", {float(time[0]):.3f}-{float(time[-1]):.3f} s" if time is not None and n else ""
        shapes = ", ".join(f"{k} {tuple(np.shape(v))}" for k, v in self.items())
        return f"Recording({n} ticks{span}: {shapes})"

    def _repr_html_(self) -> str:
        rows = "".join(
            f"<tr><td><code>{html.escape(k)}</code></td><td>{html.escape(str(np.shape(v)))}</td>"
            f"<td>{html.escape(str(np.asarray(v).dtype))}</td></tr>"
            for k, v in self.items()
        )
        return (
            f"<p><b>Recording</b>: {self.ticks} ticks</p>"
            f"<table><tr><th>signal</th><th>shape</th><th>dtype</th></tr>{rows}</table>"
        )


def states_frame(states: npt.NDArray[Any]) -> Any:
    """Engine states (a structured array of ``AntennaState``) as a pandas table by ``time_s``.

    Parameters
    ----------
    states
        The states, for example ``Run.states`` or ``Log.states``.

    Returns
    -------
    pandas.DataFrame
        One row per state, indexed by ``time_s``; array fields become columns ``NAME_0``, ...

    Raises
    ------
    antenna.MissingExtra
        When pandas is not installed (``pip install 'antenna[analysis]'``).
    """
    pd = require("pandas", extra="analysis", feature="a table of states")
    names = states.dtype.names or ()
    columns = columns_of({name: states[name] for name in names}, len(states))
    time = columns.pop("time_s")
    return pd.DataFrame(columns, index=pd.Index(time, name="time_s"))
