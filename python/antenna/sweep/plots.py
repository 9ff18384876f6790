"""Figures of the sweeps that ship in ``sweeps/``: the detectors' threshold calibration and the
residual vibration over the beam's stiffness and density.

Each takes the sweep's table (:func:`antenna.sweep.run` or :func:`antenna.sweep.read`) and
returns a :class:`matplotlib.figure.Figure` (the ``plots`` extra); failed runs are left out.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

import antenna
from antenna import plots

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["MODE_COLUMNS", "plot_damping", "plot_thresholds"]

#: Where a table keeps its control mode: a design over the configuration's, or the option's.
MODE_COLUMNS = ("control.mode", "options.mode")
STIFFNESS = "beam.young_modulus_pa"
DENSITY = "beam.density_kg_per_m"


def _succeeded(table: Any, needs: Sequence[str], what: str) -> Any:
    missing = [c for c in needs if c not in table.columns]
    if missing:
        raise antenna.InputError(f"{what} needs the columns {', '.join(missing)}")
    return table[table["error"].isna()] if "error" in table.columns else table


def _modes(table: Any) -> tuple[str | None, list[Any]]:
    for column in MODE_COLUMNS:
        if column in table.columns:
            return column, list(dict.fromkeys(table[column]))
    return None, [None]


def _of_mode(table: Any, column: str | None, mode: Any) -> Any:
    return table if column is None else table[table[column] == mode]


def _axis(table: Any, key: str) -> str | None:
    """The column that places a key's runs: its scale factor when scaled, else its value."""
    for column in (key + ":scale", key):
        if column in table.columns:
            return column
    return None


def plot_thresholds(table: Any, margin: float = 0.5) -> Figure:
    """The free moves' detector peaks beside the thresholds the paper's rule makes of them.

    One panel per detector (r, dr, s, ds): each free move's peak, by movement and mode; dashed,
    per mode, the threshold of :func:`antenna.contact.thresholds_from_peaks` (the largest peak
    times ``1 + margin``; ds takes dr's, section 6.3); dotted, the configuration's own.

    Parameters
    ----------
    table : pandas.DataFrame
        A sweep of the ``free_move`` experiment (``sweeps/thresholds.toml``).
    margin : float, default 0.5
        The margin over the largest peak (0.5: plus 50 %).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    antenna.InputError
        When the table has not the experiment's ``peak_*`` columns.
    antenna.MissingExtra
        When matplotlib is not installed (``pip install 'antenna[plots]'``).
    """
    from antenna import contact

    peaks = [f"peak_{name}" for name in contact.DETECTORS]
    ok = _succeeded(table, peaks, "plot_thresholds")
    mode_column, modes = _modes(ok)
    movement = "options.movement" if "options.movement" in ok.columns else None
    movements = list(dict.fromkeys(ok[movement])) if movement else ["azimuthal"]
    figure, axes = plots.new_figure(1, len(peaks), size=(13.0, 4.2))
    width = 0.6 / max(1, len(modes))
    for i, name in enumerate(contact.DETECTORS):
        ax = axes[0, i]
        for j, mode in enumerate(modes):
            rows = _of_mode(ok, mode_column, mode)
            if rows.empty:
                continue
            color = f"C{j}"
            where = [movements.index(m) for m in rows[movement]] if movement else [0] * len(rows)
            offset = (j - (len(modes) - 1) / 2) * width
            ax.scatter(np.asarray(where) + offset, rows[peaks[i]], s=14, color=color, alpha=0.8, label=mode or "runs")
            threshold = contact.thresholds_from_peaks(rows[peaks].to_numpy(dtype=float), margin)[i]
            ax.axhline(threshold, color=color, linestyle="--", linewidth=1.2)
        configured = f"threshold_{name}"
        if configured in ok.columns and ok[configured].notna().any():
            ax.axhline(float(ok[configured].dropna().iloc[0]), color="0.3", linestyle=":", linewidth=1.2)
        ax.set_xticks(range(len(movements)), movements, rotation=20)
        ax.set_title(f"{name}" + (" (threshold: dr's)" if name == "ds" else ""))
        ax.set_ylim(bottom=0.0)
    axes[0, 0].set_ylabel("largest signal in a free move")
    axes[0, 0].legend(title="mode", fontsize="small")
    figure.suptitle(
        f"Detectors' peaks in free moves; dashed: the largest x {1 + margin:g} per mode, dotted: the configuration's"
    )
    return figure


def plot_damping(table: Any) -> Figure:
    """The residual vibration after the 45 degree move, over the beam's stiffness and density, per mode.

    A heatmap per control mode of the mean ``residual_pp_mm`` over the seeds, by the Young
    modulus's and the density's scale factors (or values), on one colour scale; a table that
    varies only one of them gets lines instead.

    Parameters
    ----------
    table : pandas.DataFrame
        A sweep of the ``move`` experiment (``sweeps/damping.toml``).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    antenna.InputError
        When the table has no ``residual_pp_mm``, or varies neither the stiffness nor the
        density.
    antenna.MissingExtra
        When matplotlib is not installed (``pip install 'antenna[plots]'``).
    """
    ok = _succeeded(table, ["residual_pp_mm"], "plot_damping")
    stiffness, density = _axis(ok, STIFFNESS), _axis(ok, DENSITY)
    if stiffness is None and density is None:
        raise antenna.InputError(f"plot_damping needs a design over {STIFFNESS} or {DENSITY}")
    mode_column, modes = _modes(ok)
    if stiffness is None or density is None:
        column = stiffness or density
        assert column is not None
        figure, axes = plots.new_figure(1, 1, size=(7.0, 4.5))
        ax = axes[0, 0]
        for j, mode in enumerate(modes):
            mean = _of_mode(ok, mode_column, mode).groupby(column)["residual_pp_mm"].mean()
            ax.plot(mean.index, mean.to_numpy(), marker="o", color=f"C{j}", label=mode or "runs")
        ax.set_xlabel(column)
        ax.set_ylabel("residual vibration (mm, peak to peak)")
        ax.set_yscale("log")
        ax.legend(title="mode")
        return figure
    means = [
        _of_mode(ok, mode_column, mode).pivot_table(
            index=density, columns=stiffness, values="residual_pp_mm", aggfunc="mean"
        )
        for mode in modes
    ]
    values = np.concatenate([m.to_numpy(dtype=float).ravel() for m in means])
    values = values[np.isfinite(values) & (values > 0)]
    colors = _colors()
    norm = colors.LogNorm(vmin=values.min(), vmax=values.max()) if values.size else None
    figure, axes = plots.new_figure(1, len(modes), size=(5.2 * len(modes), 4.5))
    image = None
    for j, (mode, mean) in enumerate(zip(modes, means, strict=True)):
        ax = axes[0, j]
        grid = mean.to_numpy(dtype=float)
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", norm=norm)
        for (r, c), v in np.ndenumerate(grid):
            if np.isfinite(v):
                ax.text(c, r, f"{v:.2g}", ha="center", va="center", fontsize=7, color="w")
        ax.set_xticks(range(len(mean.columns)), [f"{x:.3g}" for x in mean.columns])
        ax.set_yticks(range(len(mean.index)), [f"{y:.3g}" for y in mean.index])
        ax.set_xlabel(stiffness)
        ax.set_ylabel(density)
        ax.set_title(f"{mode}" if mode is not None else "residual vibration")
    if image is not None:
        figure.colorbar(image, ax=list(axes.ravel()), label="residual vibration (mm, peak to peak, mean over seeds)")
    figure.suptitle("Residual vibration 0.3-2 s after the 45 degree move")
    return figure


def _colors() -> Any:
    from antenna.extras import require

    return require("matplotlib.colors", extra="plots", feature="drawing a sweep's figure")
