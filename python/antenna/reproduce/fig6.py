"""Fig. 6: the Nyquist diagram of the outer loop L(s) = G(s) M(s) R(s) on eq. (2).

Prints every gain crossover with its phase margin, the spillover condition and the smallest
return difference, for eq. (8) and for its integer-order equivalent; the values expected from
the paper's own data are those of PAPER-NOTES (the paper draws Fig. 6 without numbers)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from antenna import plots
from antenna._engine import (
    frequency_grid,
    integer_equivalent,
    open_loop_response,
    outer_loop_analysis,
)

EQ8 = {"gain": 2.16, "zero_time_constant_s": 0.0, "pole_time_constant_s": 0.14, "order": 0.55}

# Re-derived from eq. (2), eq. (5) and eq. (8) (see shared/PAPER-NOTES.md).
EXPECTED: dict[str, Any] = {
    "crossovers_rad_s": [13.35, 20.8, 101.7, 106.4],
    "first_phase_margin_deg": 61.6,
    "mode2_phase_margin_deg": 21.2,
    "min_return_difference": 0.345,
    "max_gain_above_spillover": 0.55,
}


def summary(report: dict[str, Any]) -> dict[str, Any]:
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


def reproduce(out: Path | None = None, **_: Any) -> dict[str, Any]:
    fractional = outer_loop_analysis(EQ8)
    integer = integer_equivalent(EQ8)
    integer_report = outer_loop_analysis(integer)
    ours = summary(fractional)
    result: dict[str, Any] = {
        "paper": EXPECTED,
        "ours": ours,
        "integer_equivalent": {"controller": integer, **summary(integer_report)},
    }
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
    if out is not None:
        w = frequency_grid(0.5, 3000.0, 4000)
        fig, axes = plots.new_figure(size=(7, 6))
        ax = axes[0][0]
        for label, ctrl in (("fractional, eq. (8)", EQ8), ("integer-order equivalent", integer)):
            lw = open_loop_response(w, ctrl)
            ax.plot(lw.real, lw.imag, label=label)
        circle = np.exp(1j * np.linspace(0, 2 * np.pi, 400))
        ax.plot(circle.real, circle.imag, ":", color="0.5", lw=0.8)
        ax.plot([-1], [0], "r+", ms=12, mew=2)
        ax.set_xlim(-2.0, 1.5)
        ax.set_ylim(-2.0, 1.5)
        ax.set_aspect("equal")
        ax.set_xlabel("Re L(j w)")
        ax.set_ylabel("Im L(j w)")
        ax.set_title("Nyquist diagram of the outer loop (Fig. 6), 0 < w < inf")
        ax.grid(True, alpha=0.3)
        ax.legend()
        path = plots.save(fig, Path(out) / "fig6.png")
        result["figure"] = str(path)
        print(f"figure: {path}")
    return result
