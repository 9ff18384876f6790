"""Fig. 6: the Nyquist diagram of the outer loop L(s) = G(s) M(s) R(s) on eq. (2).

Prints every gain crossover with its phase margin, the spillover condition and the smallest
return difference, for eq. (8) and for its integer-order equivalent; the values expected from
the paper's own data are those of PAPER-NOTES (the paper draws Fig. 6 without numbers)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from antenna import plots
from antenna._engine import (
    frequency_grid,
    integer_equivalent,
    open_loop_response,
    outer_loop_analysis,
)
from antenna.reproduce._result import Reproduction, check_arguments, drawn

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

NAME = "fig6"
TITLE = "Fig. 6: Nyquist diagram and margins of the outer loop L = G M R with R of eq. (8)"

EQ8 = {"gain": 2.16, "zero_time_constant_s": 0.0, "pole_time_constant_s": 0.14, "order": 0.55}

# Re-derived from eq. (2), eq. (5) and eq. (8) (see shared/PAPER-NOTES.md).
EXPECTED: dict[str, Any] = {
    "crossovers_rad_s": [13.35, 20.8, 101.7, 106.4],
    "first_phase_margin_deg": 61.6,
    "mode2_phase_margin_deg": 21.2,
    "min_return_difference": 0.345,
    "max_gain_above_spillover": 0.55,
}


def summary(report: Mapping[str, Any]) -> dict[str, Any]:
    """The figures of an outer-loop analysis that the paper's Fig. 6 is about.

    Parameters
    ----------
    report
        ``antenna._engine.outer_loop_analysis``'s report.

    Returns
    -------
    dict[str, Any]
        The gain crossovers (rad/s), the first and mode 2 phase margins (deg), the smallest
        return difference, the largest gain above spillover, stability and closed-loop damping.
    """
    c = report["crossovers"]
    return {
        "crossovers_rad_s": [x["omega_rad_s"] for x in c],
        "first_phase_margin_deg": c[0]["phase_margin_deg"],
        "mode2_phase_margin_deg": c[-1]["phase_margin_deg"],
        "min_return_difference": report["min_return_difference"],
        "max_gain_above_spillover": report["max_gain_above_spillover"],
        "stable": report["stable"],
        "closed_loop_damping": [m["damping_ratio"] for m in report["closed_loop_modes"]],
    }


def reproduce(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 1,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """The outer loop's Nyquist diagram and margins with eq. (8) and its integer-order equivalent.

    Parameters
    ----------
    out
        Folder for the figure; nothing is written when None.
    seed, trials
        Unused (nothing random); checked like every reproduction's.
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Unused: it takes a second.

    Returns
    -------
    Reproduction
        ``paper`` (the values re-derived from the paper's data) and ``ours``: crossovers and
        margins; details: ``integer_equivalent``; the figure ``fig6``.

    Raises
    ------
    ValueError
        When ``trials`` is below 1 or ``seed`` below 0.
    """
    check_arguments(seed=seed, trials=trials)
    fractional = outer_loop_analysis(EQ8)
    integer = integer_equivalent(EQ8)
    integer_report = outer_loop_analysis(integer)
    ours = summary(fractional)
    details: dict[str, Any] = {"integer_equivalent": {"controller": integer, **summary(integer_report)}}
    print("Fig. 6: L = G M R on eq. (2), R = 2.16 / (1 + 0.14 s)^0.55 (eq. 8)")
    print(f"{'':>28}{'expected':>12}{'ours':>12}")
    for i, (w0, w1) in enumerate(zip(EXPECTED["crossovers_rad_s"], ours["crossovers_rad_s"], strict=False)):
        print(f"{'crossover ' + str(i + 1) + ' (rad/s)':>28}{w0:>12.2f}{w1:>12.2f}")
    for key in (
        "first_phase_margin_deg",
        "mode2_phase_margin_deg",
        "min_return_difference",
        "max_gain_above_spillover",
    ):
        print(f"{key:>28}{EXPECTED[key]:>12.3f}{ours[key]:>12.3f}")
    print(f"stable (no encirclement of -1): {ours['stable']}")
    print("(a margin here is the angular distance of L(j wc) from -1, as in PAPER-NOTES; stability is the count")
    print(" of encirclements: the integer-order loop passes -1 on the encircling side at mode 2)")
    print(
        f"integer-order equivalent: {integer['gain']:.4f} / (1 + {integer['pole_time_constant_s']:.4f} s); "
        f"mode 2 margin {summary(integer_report)['mode2_phase_margin_deg']:.1f} deg, "
        f"stable: {integer_report['stable']}"
    )
    loops = {"fractional, eq. (8)": (EQ8, fractional), "integer-order equivalent": (integer, integer_report)}
    result = Reproduction(NAME, TITLE, EXPECTED, ours, details, drawn(lambda: {"fig6": draw(loops)}, NAME))
    if out is not None:
        paths = result.save(out, formats)
        if paths:
            details["figure"] = str(paths[0])
        print(f"figure: {', '.join(map(str, paths)) or 'none'}")
    return result


# Frequencies (rad/s) where an arrow shows the way of increasing frequency along each curve.
ARROWS_RAD_S = (3.0, 8.0, 13.0, 30.0, 70.0, 104.0, 160.0)
STYLES = {"fractional, eq. (8)": ("tab:blue", "-"), "integer-order equivalent": ("tab:orange", "--")}


def gain_margins(w: np.ndarray, response: np.ndarray) -> list[tuple[float, float]]:
    """Where L(j w) crosses the negative real axis: the frequency and the gain margin 1 / |L|.

    Parameters
    ----------
    w
        Increasing frequencies (rad/s).
    response
        L(j w) there.

    Returns
    -------
    list[tuple[float, float]]
        ``(w_rad_s, margin)`` at each crossing (interpolated between grid points).
    """
    out = []
    im = response.imag
    for k in np.flatnonzero(np.sign(im[:-1]) != np.sign(im[1:])):
        a = im[k] / (im[k] - im[k + 1])
        re = response.real[k] + a * (response.real[k + 1] - response.real[k])
        if re < 0:
            out.append((float(w[k] + a * (w[k + 1] - w[k])), float(-1.0 / re)))
    return out


def _arrows(ax: Axes, w: np.ndarray, response: np.ndarray, colour: str) -> None:
    for w0 in ARROWS_RAD_S:
        k = int(np.searchsorted(w, w0))
        a, b = response[k], response[min(k + 3, len(w) - 1)]
        if max(abs(a.real), abs(a.imag)) < 1.9:
            ax.annotate(
                "",
                xy=(b.real, b.imag),
                xytext=(a.real, a.imag),
                arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.2, "mutation_scale": 14},
            )


def draw(loops: Mapping[str, tuple[Mapping[str, Any], Mapping[str, Any]]]) -> Figure:
    """Fig. 6: the Nyquist diagram (arrows toward increasing frequency, the unit circle, -1,
    the phase margins at the crossovers and the gain margins on the real axis) and the Bode
    diagram with the same marks.

    Parameters
    ----------
    loops
        By label: the controller and its outer-loop analysis.

    Returns
    -------
    Figure
        The figure.
    """
    fig, axes = plots.new_figure(2, 2, size=(13, 6.5))
    grid = axes[0][0].get_gridspec()
    for ax in (axes[0][0], axes[1][0]):
        ax.remove()
    nyquist = fig.add_subplot(grid[:, 0])
    magnitude, phase = axes[0][1], axes[1][1]
    w = frequency_grid(0.5, 3000.0, 4000)
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 400))
    nyquist.plot(circle.real, circle.imag, ":", color="0.5", lw=0.8, label="unit circle |L| = 1")
    nyquist.plot([-1], [0], "k+", ms=14, mew=2, label="critical point -1", zorder=5)
    for label, (ctrl, report) in loops.items():
        colour, style = STYLES[label]
        response = open_loop_response(w, ctrl)
        nyquist.plot(response.real, response.imag, style, color=colour, lw=1.3, label=label)
        _arrows(nyquist, w, response, colour)
        crossings = report["crossovers"]
        at = open_loop_response(np.array([c["omega_rad_s"] for c in crossings]), ctrl)
        nyquist.plot(at.real, at.imag, "o", mfc="none", color=colour, ms=7, label=f"{label}: gain crossovers")
        # The margins the paper's analysis is about: the first crossover's and mode 2's (the last),
        # each the arc of the unit circle from -1 to L(j wc).
        for name, c, z in (("first", crossings[0], at[0]), ("mode 2", crossings[-1], at[-1])):
            end = np.angle(z) if np.angle(z) < 0 else np.angle(z) - 2 * np.pi
            arc = np.exp(1j * np.linspace(-np.pi, end, 50)) * (1.0 - 0.05 * (style == "--"))
            nyquist.plot(arc.real, arc.imag, "-", color=colour, lw=4, alpha=0.4)
            nyquist.annotate(
                f"{name} PM {c['phase_margin_deg']:.0f} deg",
                (z.real, z.imag),
                xytext=(8, 8 if style == "-" else -14),
                textcoords="offset points",
                fontsize=8,
                color=colour,
            )
        margins = gain_margins(w, response)
        if margins:
            wm, m = min(margins, key=lambda x: x[1])
            nyquist.plot(
                [-1.0 / m],
                [0.0],
                "s",
                color=colour,
                ms=7,
                mfc="none",
                label=f"{label}: smallest gain margin {20 * np.log10(m):.1f} dB at {wm:.0f} rad/s",
            )
        db = 20 * np.log10(np.abs(response))
        magnitude.semilogx(w, db, style, color=colour, lw=1.2, label=label)
        deg = np.degrees(np.unwrap(np.angle(response)))
        phase.semilogx(w, deg, style, color=colour, lw=1.2, label=label)
        for c in crossings:
            for ax in (magnitude, phase):
                ax.axvline(c["omega_rad_s"], color=colour, ls=":", lw=0.7)
        if margins:
            magnitude.plot([wm, wm], [-20 * np.log10(m), 0.0], color=colour, lw=3, alpha=0.6)
    nyquist.text(-1.0, 0.12, "-1", ha="center")
    nyquist.text(0.05, 1.62, "arrows: increasing frequency", fontsize=8, color="0.3")
    plots.style_loop_axes(
        magnitude,
        phase,
        nyquist,
        r"Fig. 6: Nyquist diagram of the outer loop $L = G M R$, $0 < \omega < \infty$",
        "Bode diagram: crossovers dotted, the smallest gain margin as a bar",
    )
    return fig
