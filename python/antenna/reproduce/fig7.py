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

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

import antenna
from antenna import control, plots
from antenna._progress import progress as progress_bar
from antenna.logs import write_runs
from antenna.reproduce._result import Reproduction, check_arguments, drawn

if TYPE_CHECKING:
    from matplotlib.figure import Figure

NAME = "fig7"
TITLE = "Fig. 7: 45 degree moves in 1.2 s, their residual vibration and the closed-loop damping"

# Eq. (2)'s poles give the open-loop (motor only) damping; the paper gives no residual figures,
# only the ratio "ten times lower" between the fractional and the integer-order controller.
PAPER: dict[str, Any] = {
    "damping": {"motor_only": {"zeta1": 0.15 / 16.4, "zeta2": 0.4 / 104.0}},
    "long_hold": {"ratio": 10.0},
}
LONG_HOLD_S = 10.0
LONG_WINDOW_S = 2.0


def _fault(run: antenna.Run) -> str | None:
    fault = run.report["fault"]
    return None if fault is None else str(fault["detail"])


def _pp_by_second(x: npt.NDArray[np.float64], tick_s: float) -> list[float]:
    per = int(round(1.0 / tick_s))
    return [float(1e3 * np.ptp(x[k : k + per])) for k in range(0, len(x) - per + 1, per)]


# Runs of the long hold: a move and a blow for each of two loops.
LONG_HOLD_RUNS = 4


def _done(on_run: Callable[[], None] | None) -> None:
    if on_run is not None:
        on_run()


def long_hold(
    config: antenna.Config, seconds: float = LONG_HOLD_S, on_run: Callable[[], None] | None = None
) -> dict[str, Any]:
    """The integer-order and the fractional loop held still for ``seconds``, twice: after the
    azimuthal move of Fig. 7, and after a blow at the tip (the damping identification's,
    4e-4 N s).

    Each gives the peak to peak of the tip's azimuthal deflection in each second and over the
    last ``LONG_WINDOW_S`` both loops ran (a loop whose beam grows past the deflection limit is
    cut there by the safety, which ends its record), and their ratio. The top-level keys are the
    blow's: after the smooth move the motors stick (below).

    Parameters
    ----------
    config
        The antenna.
    seconds
        How long each loop is held.
    on_run
        Called after each of the :data:`LONG_HOLD_RUNS` runs (a progress bar's ``update``).

    Returns
    -------
    dict[str, Any]
        ``seconds``, ``integer_pp_mm``, ``complete_pp_mm``, ``ratio`` (the blow's), and
        ``after_blow`` and ``after_move`` with the windows, faults and per-second figures.
    """
    after: dict[str, Any] = {}
    moves: dict[str, control.MoveResult] = {}
    blows: dict[str, Any] = {}
    for mode in ("integer", "complete"):
        moves[mode] = control.move("azimuthal", mode, config, hold_s=seconds)
        _done(on_run)
    for mode in ("integer", "complete"):
        blows[mode] = control.blow_and_hold(mode, 0, config, seconds=seconds)
        _done(on_run)
    tick_s = float(config.to_dict()["simulation"]["tick_s"])
    tracks: dict[str, dict[str, tuple[npt.NDArray[np.float64], str | None]]] = {"move": {}, "blow": {}}
    for mode, r in moves.items():
        held = r.run.truth["time_s"] >= r.end_s
        tracks["move"][mode] = (r.run.truth["tip_deflection_m"][held, 0], _fault(r.run))
    for mode, (run, rest, _) in blows.items():
        tracks["blow"][mode] = (run.truth["tip_deflection_m"][:, 0] - rest, _fault(run))
    for name, by_mode in tracks.items():
        ran = min(len(x) for x, _ in by_mode.values())
        window = int(round(LONG_WINDOW_S / tick_s))
        late = {mode: float(1e3 * np.ptp(x[max(0, ran - window) : ran])) for mode, (x, _) in by_mode.items()}
        after[name] = {
            "seconds": seconds,
            "window_s": [max(0, ran - window) * tick_s, ran * tick_s],
            "integer_pp_mm": late["integer"],
            "complete_pp_mm": late["complete"],
            "ratio": late["integer"] / late["complete"],
            "integer_ran_s": len(by_mode["integer"][0]) * tick_s,
            "integer_fault": by_mode["integer"][1],
            "integer_pp_mm_by_second": _pp_by_second(by_mode["integer"][0], tick_s),
            "complete_pp_mm_by_second": _pp_by_second(by_mode["complete"][0], tick_s),
        }
    result: dict[str, Any] = {k: after["blow"][k] for k in ("seconds", "integer_pp_mm", "complete_pp_mm", "ratio")}
    result.update({"after_blow": after["blow"], "after_move": after["move"]})
    return result


def reproduce(
    out: Path | None = None,
    seed: int = 0,
    trials: int = 1,
    formats: Sequence[str] = ("png",),
    progress: bool = True,
) -> Reproduction:
    """The 45 degree moves of Fig. 7 under each controller, their damping, and a long hold.

    Parameters
    ----------
    out
        Folder for the figure and the moves' MCAP log; nothing is written when None.
    seed
        The force/torque sensor's noise seed.
    trials
        Unused (one run per case); checked like every reproduction's.
    formats
        Figure formats to write (png, pdf, svg).
    progress
        Report progress on stderr (some 20 runs, about a minute).

    Returns
    -------
    Reproduction
        ``ours``: residuals and settling times by movement and controller, the damping ratios
        and the long hold; ``paper``: the open-loop damping and the ratio "ten times lower";
        details: ``residual_ratios``, the seed; the figure ``fig7``.

    Raises
    ------
    ValueError
        When ``trials`` is below 1 or ``seed`` below 0.
    """
    check_arguments(seed=seed, trials=trials)
    config = antenna.Config().updated({"sensors": {"force_torque": {"seed": seed}}})
    total = len(control.MOVEMENTS) * len(control.MODES) + len(control.MODES) + LONG_HOLD_RUNS
    moves: dict[str, dict[str, control.MoveResult]] = {mv: {} for mv in control.MOVEMENTS}
    damping: dict[str, dict[str, float]] = {}
    with progress_bar(total, "fig7: moves, free decays, long holds", unit="runs", enabled=progress) as bar:
        for mv in control.MOVEMENTS:
            for mode in control.MODES:
                moves[mv][mode] = control.move(mv, mode, config)
                bar.update()
        for mode in control.MODES:
            decay = control.free_decay_damping(mode, 0, config)
            damping[mode] = {k: v for k, v in decay.items() if k.startswith("zeta")}
            bar.update()
        held = long_hold(config, on_run=bar.update)
    ours: dict[str, Any] = {
        mv: {mode: {"residual_pp_mm": r.residual_pp_mm, "settling_s": r.settling_s} for mode, r in runs.items()}
        for mv, runs in moves.items()
    }
    ours["damping"] = damping
    ratios = {
        mv: {
            "motor_only_over_complete": ours[mv]["motor_only"]["residual_pp_mm"]
            / ours[mv]["complete"]["residual_pp_mm"],
            "integer_over_complete": ours[mv]["integer"]["residual_pp_mm"] / ours[mv]["complete"]["residual_pp_mm"],
        }
        for mv in control.MOVEMENTS
    }
    ours["long_hold"] = held
    details: dict[str, Any] = {"residual_ratios": ratios, "seed": seed}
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
        " equivalent; these smooth moves hardly excite mode 2, so in the 2 s after the move the two"
        " look alike: the difference is zeta2, the integer-order loop leaving mode 2 slowly growing,"
        " which the long hold below shows)"
    )
    p = PAPER["damping"]["motor_only"]
    print(f"{'paper':>12}: motor only (eq. 2's poles) zeta1 {p['zeta1']:.4f}, zeta2 {p['zeta2']:.4f}")
    h = ours["long_hold"]
    for name, label in (("after_move", "after the azimuthal move"), ("after_blow", "after a blow at the tip")):
        e = h[name]
        a, b = e["window_s"]
        fault = e["integer_fault"]
        end = "" if fault is None else f" (the safety cut it at {e['integer_ran_s']:.1f} s: {fault})"
        print(
            f"held {e['seconds']:.0f} s {label}: tip deflection peak to peak over {a:.1f}-{b:.1f} s, integer"
            f" {e['integer_pp_mm']:.3f} mm{end}, fractional {e['complete_pp_mm']:.3f} mm, ratio {e['ratio']:.1f}"
        )
        for mode in ("integer", "complete"):
            print(f"{mode:>12}, each second (mm): " + " ".join(f"{x:.2f}" for x in e[f"{mode}_pp_mm_by_second"]))
    friction_v = config.to_dict()["motors"]["azimuth"]["coulomb_friction_v"]
    print(
        f"(the paper: {PAPER['long_hold']['ratio']:.0f}x, 'ten times lower'. After the smooth move the"
        f" integer loop's mode 2 is too small to move the motor past its Coulomb friction ({friction_v} V): a"
        " stuck motor leaves the outer loop open, and mode 2 decays at the beam's own damping. After a blow"
        " the motors keep moving, the integer loop's mode 2 grows, and the safety cuts it at the deflection limit.)"
    )
    result = Reproduction(
        NAME, TITLE, PAPER, ours, details, drawn(lambda: {"fig7": draw(moves["azimuthal"], held)}, NAME)
    )
    if out is not None:
        runs = {f"{mv}_{mode}": r.run for mv, by_mode in moves.items() for mode, r in by_mode.items()}
        log = write_runs(Path(out) / "fig7.mcap", runs, config, "Fig. 7 / Table 4: the 45 degree moves")
        details["log"] = str(log)
        result.files.append(log)
        paths = result.save(out, formats)
        if paths:
            details["figure"] = str(paths[0])
        print(f"figure: {', '.join(map(str, paths)) or 'none'}")
    return result


def _seconds(s: float | None) -> str:
    return f"{s:>6.2f} s" if s is not None else "  never"


# One colour and line style per controller in every panel, so that no curve hides another.
STYLE = {
    "complete": {"color": "tab:blue", "ls": "-", "lw": 1.6, "zorder": 3},
    "motor_only": {"color": "tab:red", "ls": "--", "lw": 1.2, "zorder": 2},
    "integer": {"color": "tab:green", "ls": (0, (1, 1.5)), "lw": 2.0, "zorder": 4},
}
LABEL = {"complete": "complete (fractional R)", "motor_only": "motor control only", "integer": "integer-order R"}


def draw(runs: dict[str, control.MoveResult], long_hold: dict[str, Any]) -> Figure:
    """Fig. 7: the azimuthal move's tip azimuth and residual vibration for each controller, and
    the long hold's peak to peak second by second.

    Parameters
    ----------
    runs
        The azimuthal move by controller.
    long_hold
        :func:`long_hold`'s result.

    Returns
    -------
    Figure
        The figure.
    """
    fig, axes = plots.new_figure(3, 1, size=(10, 10.5))
    for mode, r in runs.items():
        t = r.run.truth["time_s"]
        tip = r.run.truth["tip_position_m"]
        azimuth = np.degrees(np.arctan2(tip[:, 1], tip[:, 0]))
        axes[0][0].plot(t, azimuth, label=LABEL[mode], **STYLE[mode])
        after = t >= r.end_s
        final = tip[-200:, 1].mean()
        axes[1][0].plot(t[after] - r.end_s, 1e3 * (tip[after, 1] - final), label=LABEL[mode], **STYLE[mode])
    axes[0][0].set_xlabel("time (s)")
    axes[0][0].set_ylabel("tip azimuth (deg)")
    axes[0][0].set_title("Fig. 7: a 45 degree azimuthal move in 1.2 s under each controller")
    axes[1][0].set_xlabel("time after the move (s)")
    axes[1][0].set_ylabel("tip Y minus its final value (mm)")
    axes[1][0].set_title("Residual vibration of the tip after the move")
    for name, marker, fill in (("after_blow", "o", "full"), ("after_move", "s", "none")):
        for mode in ("integer", "complete"):
            pp = long_hold[name][f"{mode}_pp_mm_by_second"]
            style = {k: v for k, v in STYLE[mode].items() if k != "ls"}
            ls = "-" if name == "after_blow" else ":"
            label = f"{LABEL[mode]}, {name.replace('_', ' ')}"
            axes[2][0].semilogy(
                np.arange(len(pp)) + 0.5, pp, ls=ls, marker=marker, fillstyle=fill, label=label, **style
            )
    axes[2][0].set_xlabel("time into the hold (s; each point one second)")
    axes[2][0].set_ylabel("tip deflection peak to peak (mm)")
    axes[2][0].set_title("Held still: the integer-order loop's mode 2 grows once the motors move")
    for ax in (axes[0][0], axes[1][0], axes[2][0]):
        ax.grid(True, which="both", alpha=0.3)
        # Beside the axes: in the residual panel motor control only fills the whole height.
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    return fig
