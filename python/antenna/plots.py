"""Figures drawn with :class:`matplotlib.figure.Figure`, never pyplot.

A bare Figure needs no backend, so drawing one never changes the user's (``matplotlib.use``,
rcParams and pyplot's figure list stay as they were); it saves with ``savefig`` and a notebook
shows it. matplotlib comes with the ``plots`` extra.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from antenna.extras import require

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["DPI", "FORMATS", "new_figure", "save"]

# A reviewer's resolution: a 8 inch figure is 1600 pixels wide.
DPI = 200
FORMATS = ("png", "pdf", "svg")


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (8.0, 5.0)) -> tuple[Figure, Any]:
    """A figure with a grid of axes, laid out so labels and legends do not overlap.

    Parameters
    ----------
    rows, cols
        The grid of axes.
    size
        Width and height in inches.

    Returns
    -------
    tuple[Figure, numpy.ndarray]
        The figure and its axes as a ``rows`` x ``cols`` array.

    Raises
    ------
    antenna.MissingExtra
        When matplotlib is not installed (``pip install 'antenna[plots]'``).
    """
    figure_module = require("matplotlib.figure", extra="plots", feature="drawing a figure")
    figure: Figure = figure_module.Figure(figsize=size, layout="constrained")
    axes = figure.subplots(rows, cols, squeeze=False)
    return figure, axes


def save(figure: Figure, stem: str | Path, formats: Sequence[str] = ("png",)) -> list[Path]:
    """Save ``figure`` as ``stem.png`` (200 dpi), ``stem.pdf``, ``stem.svg``: each format asked.

    Parameters
    ----------
    figure
        The figure.
    stem
        The path without its suffix; its folder is made when missing.
    formats
        Any of ``png``, ``pdf``, ``svg``.

    Returns
    -------
    list[Path]
        The files written, one per format.

    Raises
    ------
    ValueError
        When a format is not one of ``png``, ``pdf``, ``svg``.
    OSError
        When a file cannot be written.
    """
    unknown = [f for f in formats if f not in FORMATS]
    if unknown:
        raise ValueError(f"unknown figure format {unknown[0]!r}: one of {', '.join(FORMATS)}")
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = stem.with_name(f"{stem.name}.{fmt}")
        figure.savefig(path, dpi=DPI, format=fmt)
        paths.append(path)
    return paths
