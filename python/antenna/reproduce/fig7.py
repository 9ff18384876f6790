"""Fig. 7: controlled 45 degree moves in 1.2 s, and the closed-loop damping of modes 1 and 2.

For each movement (azimuthal, attitude, combined) and each control mode (complete: inner and
outer loops with the fractional-order R(s); motor_only: the paper's "standard" baseline;
integer: the outer loop with R's integer-order equivalent), the twin runs the move with its
default sensor noise, and the tip's residual vibration is measured from 0.3 s to 2 s after the
move (peak to peak, like the paper's optotrack), with the settling time into 1 mm (None when
the tip is still outside 1 mm at the end of the 2.1 s record). The damping
ratios come from the free decay after a blow at the tip with the controller holding still.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

import antenna
from antenna import control, plots
from antenna.logs import write_runs

# Eq. (2)'s poles give the open-loop (motor only) damping; the paper gives no residual figures,
# only the ratio "ten times lower" between the fractional and the integer-order controller.
PAPER = {
    "damping": {"motor_only": {"zeta1": 0.15 / 16.4, "zeta2": 0.4 / 104.0}},
}


def reproduce(out: Path | None = None, seed: int = 0, **_: Any) -> dict[str, Any]:
    config = antenna.Config().updated({"sensors": {"force_torque": {"seed": seed}}})
    moves: dict[str, dict[str, control.MoveResult]] = {
        mv: {mode: control.move(mv, mode, config) for mode in control.MODES} for mv in control.MOVEMENTS
    }
    ours: dict[str, Any] = {
        mv: {mode: {"residual_pp_mm": r.residual_pp_mm, "settling_s": r.settling_s} for mode, r in runs.items()}
        for mv, runs in moves.items()
    }
    ours["damping"] = {
        mode: {k: v for k, v in control.free_decay_damping(mode, 0, config).items() if k.startswith("zeta")}
        for mode in control.MODES
    }
    ratios = {
        mv: {
            "motor_only_over_complete": ours[mv]["motor_only"]["residual_pp_mm"]
            / ours[mv]["complete"]["residual_pp_mm"],
            "integer_over_complete": ours[mv]["integer"]["residual_pp_mm"] / ours[mv]["complete"]["residual_pp_mm"],
        }
        for mv in control.MOVEMENTS
    }
    result: dict[str, Any] = {"paper": PAPER, "ours": ours, "residual_ratios": ratios, "seed": seed}
    print("Fig. 7: 45 degree moves in 1.2 s; residual tip vibration 0.3-2 s after the move (peak to peak)")
    print(f"{'':>12}" + "".join(f"{m:>22}" for m in control.MODES))
    for mv in control.MOVEMENTS:
        cells = "".join(
            f"{ours[mv][m]['residual_pp_mm']:>10.2f} mm {_seconds(ours[mv][m]['settling_s'])}" for m in control.MODES
        )
        r = ratios[mv]
        print(
            f"{mv:>12}{cells}   motor only / complete = {r['motor_only_over_complete']:.1f},"
            f" integer / complete = {r['integer_over_complete']:.1f}"
        )
    print("closed-loop damping ratios (free decay after a blow at the tip, azimuthal plane):")
    for m in control.MODES:
        d = ours["damping"][m]
        print(f"{m:>12}: zeta1 {d['zeta1']:.4f}, zeta2 {d['zeta2']:.4f}")
    print(
        "(the paper: residual ten times lower with the fractional controller than with its integer"
        " equivalent; these smooth moves hardly excite mode 2, so on the twin the difference shows"
        " in zeta2 -- the integer-order loop leaves mode 2 slowly growing -- not in the 2 s residual)"
    )
    p = PAPER["damping"]["motor_only"]
    print(f"{'paper':>12}: motor only (eq. 2's poles) zeta1 {p['zeta1']:.4f}, zeta2 {p['zeta2']:.4f}")
    if out is not None:
        runs = {f"{mv}_{mode}": r.run for mv, by_mode in moves.items() for mode, r in by_mode.items()}
        result["log"] = str(write_runs(Path(out) / "fig7.mcap", runs, config, "Fig. 7 / Table 4: the 45 degree moves"))
        path = draw(moves["azimuthal"], Path(out) / "fig7.png")
        result["figure"] = str(path)
        print(f"figure: {path}")
    return result


def _seconds(s: float | None) -> str:
    return f"{s:>6.2f} s" if s is not None else "  never"


def draw(runs: dict[str, control.MoveResult], path: Path) -> Path:
    fig, axes = plots.new_figure(2, 1, size=(9, 7))
    for mode, r in runs.items():
        t = r.run.truth["time_s"]
        tip = r.run.truth["tip_position_m"]
        azimuth = np.degrees(np.arctan2(tip[:, 1], tip[:, 0]))
        axes[0][0].plot(t, azimuth, label=mode.replace("_", " "))
        after = t >= r.end_s
        final = tip[-200:, 1].mean()
        axes[1][0].plot(t[after] - r.end_s, 1e3 * (tip[after, 1] - final), lw=0.8, label=mode.replace("_", " "))
    axes[0][0].set_ylabel("tip azimuth (deg)")
    axes[0][0].set_title("A 45 degree azimuthal move in 1.2 s (Fig. 7)")
    axes[1][0].set_xlabel("time after the move (s)")
    axes[1][0].set_ylabel("tip Y - final (mm)")
    for ax in (axes[0][0], axes[1][0]):
        ax.grid(True, alpha=0.3)
        ax.legend()
    return plots.save(fig, path)
