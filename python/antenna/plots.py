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


def style_loop_axes(magnitude: Any, phase: Any, nyquist: Any, nyquist_title: str, bode_title: str) -> None:
    """Label and scale the axes of an outer loop's Nyquist and Bode diagrams (Fig. 6's).

    Parameters
    ----------
    magnitude, phase, nyquist : matplotlib.axes.Axes
        |L| in dB and its phase against frequency, and L in the complex plane.
    nyquist_title, bode_title : str
        Their titles.
    """
    nyquist.set_xlim(-2.0, 1.5)
    nyquist.set_ylim(-2.0, 1.75)
    nyquist.set_aspect("equal")
    nyquist.set_xlabel(r"Re $L(j\omega)$ (dimensionless)")
    nyquist.set_ylabel(r"Im $L(j\omega)$ (dimensionless)")
    nyquist.set_title(nyquist_title)
    nyquist.grid(True, alpha=0.3)
    nyquist.legend(fontsize=7, loc="lower left")
    magnitude.axhline(0.0, color="k", lw=0.8)
    magnitude.set_ylabel(r"$|L(j\omega)|$ (dB)")
    magnitude.set_title(bode_title)
    magnitude.set_ylim(-60, 40)
    phase.axhline(-180.0, color="k", lw=0.8)
    phase.set_ylabel(r"phase of $L(j\omega)$ (deg)")
    for ax in (magnitude, phase):
        ax.set_xlabel(r"frequency $\omega$ (rad/s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
