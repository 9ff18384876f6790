"""Design an antenna's controllers by the paper's procedure (section 3.2).

- The inner motor loops: the engine's pole placement of eq. (4) from the motors' parameters
  (Table 3), each closing to ``M(s) = 1 / (1 + s/p)^2`` at the configured pole ``p``.
- The outer vibration-damping loop ``L = G M R``: for each fractional order alpha of a sweep
  over (0, 2], eq. (7) gives the controller that meets the phase margin at the crossover of the
  first mode; the feasible region keeps the orders whose loop is stable, free of spillover
  (``|L| < 1`` above the second zero ``|z2|`` of G), damps mode 2 more than the open loop does,
  and settles the first mode within a limit; among them the procedure keeps the order that
  maximises the smaller of the first two modes' closed-loop damping ratios (see
  :func:`design`).

The plant ``G`` is the configured beam's theory (the engine's three Euler-Bernoulli modes),
the paper's identified eq. (2) (``modes="paper"``), or modes identified on the robot.

>>> result = design(antenna.Config())  # doctest: +SKIP
>>> print(result.report())  # doctest: +SKIP
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import antenna
from antenna import _engine, plots
from antenna.control import TransferFunction
from antenna.results import InnerGains, Lag, LoopAnalysis

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "COST",
    "CROSSOVER_RATIO",
    "MIN_INNER_POLE_RATIO",
    "PAPER_INNER_POLE_RATIO",
    "SETTLING_TIMES_FIRST_MODE",
    "Candidate",
    "Design",
    "DesignError",
    "design",
]

#: The default crossover of the first mode as a fraction of its frequency: eq. (8)'s loop crosses
#: at 13.35 rad/s on eq. (2)'s first mode of 16.4 rad/s (13.35 / 16.4 = 0.81).
CROSSOVER_RATIO = 0.8
#: The default settling limit of the first mode times its frequency (rad): eq. (8)'s loop on eq.
#: (2) settles its first mode in 4 / (zeta wn) = 1.317 s, 21.6 / 16.4 rad/s. Scaled with the first
#: mode, as the crossover is, it holds for any beam; a fixed 1 s would exclude eq. (8) itself and,
#: on the paper's antenna, every order (their first modes settle in 1.25 s at the best).
SETTLING_TIMES_FIRST_MODE = 21.6
#: The slowest inner loop, as a multiple of the first mode, that the design keeps (see
#: :func:`design`), and the paper's own ratio it takes otherwise: p = 60 rad/s on 16.4 rad/s.
MIN_INNER_POLE_RATIO = 3.0
PAPER_INNER_POLE_RATIO = 60.0 / 16.4
#: What the design maximises over the feasible orders.
COST = "min(zeta1, zeta2)"
#: The sweep's first grid of orders (0.05 steps), then two refinements, each ten times finer,
#: around the best feasible order.
ORDER_STEP = 0.05
REFINEMENTS = 2
MAX_ORDER = 2.0

Plant = Any  # "paper", a Config or {"modes": [...], "inner_pole_rad_s": p}: the engine's plants


class DesignError(antenna.InputError):
    """No controller meets the specifications: the message says which constraint failed."""


@dataclass(frozen=True)
class Candidate:
    """One order of the sweep: its eq. (7) controller, what its loop does, and why it is out.

    Parameters
    ----------
    order : float
        The fractional order alpha.
    controller : dict or None
        The eq. (7) controller (``gain``, ``zero_time_constant_s``, ``pole_time_constant_s``,
        ``order``, ``rho``, ``eta``); None when no controller of this order reaches the margin.
    damping : tuple of float
        The closed-loop damping ratios of the plant's modes, first mode first (empty without a
        controller).
    settling_s : float
        The first mode's settling time 4 / (zeta wn) from its closed-loop pole (s); infinite
        without a controller or for an undamped mode.
    failures : tuple of str
        The constraints it fails, each with its numbers; empty for a feasible order.
    """

    order: float
    controller: dict[str, float] | None
    damping: tuple[float, ...]
    settling_s: float
    failures: tuple[str, ...]

    @property
    def feasible(self) -> bool:
        """Whether it meets every constraint."""
        return not self.failures

    @property
    def cost(self) -> float:
        """:data:`COST`: the smaller of the first two modes' damping ratios (the first alone for
        a one-mode plant); minus infinity without a controller."""
        if not self.damping:
            return -math.inf
        return min(self.damping[:2])


@dataclass
class Design:
    """A designed antenna: its controllers, the configuration with them written in, and the
    analysis that chose them (:func:`design`).

    Parameters
    ----------
    config : antenna.Config
        The configuration given, with the design written into its ``control`` section:
        ``outer_gain_rad_per_nm``, ``outer_zero_time_constant_s``,
        ``outer_pole_time_constant_s``, ``outer_order`` (the controller's ``gain``,
        ``zero_time_constant_s``, ``pole_time_constant_s`` and ``order``), ``first_mode_rad_s``
        (the plant's first mode, for the feedforward Q(s)), and ``integer_gain_rad_per_nm``,
        ``integer_time_constant_s`` (the integer-order equivalent on the same plant, which the
        integer mode runs; without them the engine would design it on eq. (2)).
    controller : dict of str to float
        The chosen R(s) = gain ((1 + zero s) / (1 + pole s))^order, as
        :meth:`antenna.Controller.fractional_controller` gives it.
    rho, eta : float
        Eq. (7)'s parameters of the chosen controller.
    phase_margin_deg, crossover_rad_s, settling_limit_s : float
        The specifications: the first crossover's phase margin (degrees) and frequency (rad/s),
        and the first mode's settling limit (s).
    plant : str
        Which plant G the outer loop was designed on.
    plant_modes : list of tuple of float
        Its modes: natural frequency (rad/s), open-loop damping ratio and residue (N m/rad).
    inner_gains : list of dict
        Each motor's inner-loop gains of eq. (4) (azimuth, attitude): Table 3.
    inner_closed_loop : antenna.control.TransferFunction
        M(s) = 1 / (1 + s/p)^2, each inner loop's closed loop.
    analysis : dict
        :func:`antenna.outer_loop_analysis` of the chosen loop: every crossover with its phase
        margin, the spillover frequency and the largest |L| above it, min |1 + L|, stability
        and the closed-loop modes.
    integer_controller : dict of str to float
        The integer-order (alpha = 1) equivalent: the same margin and crossover of the first
        mode (:func:`antenna.integer_equivalent`).
    integer_analysis : dict
        Its loop's analysis, beside the chosen one.
    candidates : list of Candidate
        Every order the sweep tried, in increasing order.

    Other Parameters
    ----------------
    _plant : str, antenna.Config or dict
        Private: the plant as the engine takes it, for the figure's responses.
    """

    config: antenna.Config
    controller: Lag
    rho: float
    eta: float
    phase_margin_deg: float
    crossover_rad_s: float
    settling_limit_s: float
    plant: str
    plant_modes: list[tuple[float, float, float]]
    inner_gains: list[InnerGains]
    inner_closed_loop: TransferFunction
    analysis: LoopAnalysis
    integer_controller: Lag
    integer_analysis: LoopAnalysis
    candidates: list[Candidate] = field(default_factory=list)
    _plant: Plant = field(default="paper", repr=False)

    @property
    def order(self) -> float:
        """The chosen fractional order alpha."""
        return float(self.controller["order"])

    @property
    def feasible_orders(self) -> list[float]:
        """The orders of the sweep that meet every constraint, increasing."""
        return [c.order for c in self.candidates if c.feasible]

    @property
    def closed_loop_modes(self) -> list[dict[str, Any]]:
        """The predicted closed-loop poles of the plant's modes: ``pole``,
        ``natural_frequency_rad_s``, ``damping_ratio``, and the open loop's damping ratio."""
        return [
            {**m, "open_loop_damping_ratio": self.plant_modes[k][1]}
            for k, m in enumerate(self.analysis["closed_loop_modes"])
        ]

    def report(self) -> str:
        """The design in words and tables: specifications, inner loops, the sweep, both loops.

        Returns
        -------
        str
            Plain text (Markdown-friendly).
        """
        modes = ", ".join(f"({w:.2f}, {z:.4f}, {r:.3f})" for w, z, r in self.plant_modes)
        pole = self.inner_gains[0]["pole_rad_s"]
        lines = [
            "Controller design (Sensors 2017, section 3.2)",
            f"plant G: {self.plant}",
            f"  modes (wn rad/s, zeta, residue N m/rad): {modes}",
            "",
            f"Inner loops (eq. 4, pole placement): M(s) = 1 / (1 + s/{pole:g})^2",
            f"{'motor':>10}" + "".join(f"{k:>12}" for k in ("a0", "a1", "a2", "b0", "b1", "h")),
        ]
        for name, gains in zip(("theta1", "theta2"), self.inner_gains, strict=True):
            values = (gains["a0"], gains["a1"], gains["a2"], gains["b0"], gains["b1"], gains["h"])
            lines.append(f"{name:>10}" + "".join(f"{v:>12.5g}" for v in values))
        feasible = self.feasible_orders
        region = f"{min(feasible):.4f} to {max(feasible):.4f}" if feasible else "none"
        chosen = _lag_text(self.controller)
        crossover = f"{self.crossover_rad_s:.3f} rad/s"
        lines += [
            "",
            "Outer loop (eq. 7):",
            f"  specifications: phase margin {self.phase_margin_deg:.2f} deg at {crossover},",
            f"  first mode settling below {self.settling_limit_s:.3f} s",
            f"  sweep: {len(self.candidates)} orders in (0, {MAX_ORDER:g}], feasible {region} "
            f"({len(feasible)} of them); cost maximised: {COST}",
            f"  chosen: R(s) = {chosen}  (rho {self.rho:.4f}, eta {self.eta:.4f})",
            f"  integer-order equivalent: R(s) = {_lag_text(self.integer_controller)}",
            "",
            f"{'':<34}{'fractional':<30}integer-order equivalent",
        ]
        for label, fractional, integer in _analysis_rows(self.analysis, self.integer_analysis):
            lines.append(f"{label:<34}{fractional:<30}{integer:<30}".rstrip())
        lines.append("")
        for label, analysis in (("fractional", self.analysis), ("integer", self.integer_analysis)):
            lines.append(f"closed-loop modes ({label}): {_modes_text(analysis, self.plant_modes)}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The design's numbers as plain JSON values (complex poles as [re, im]).

        Returns
        -------
        dict
            Specifications, plant, inner gains, both controllers and their analyses, the
            sweep.
        """
        data: dict[str, Any] = _jsonable(
            {
                "specifications": {
                    "phase_margin_deg": self.phase_margin_deg,
                    "crossover_rad_s": self.crossover_rad_s,
                    "settling_limit_s": self.settling_limit_s,
                    "cost": COST,
                },
                "plant": self.plant,
                "plant_modes": self.plant_modes,
                "inner_gains": self.inner_gains,
                "inner_closed_loop": {
                    "num": self.inner_closed_loop.num,
                    "den": self.inner_closed_loop.den,
                },
                "controller": self.controller,
                "rho": self.rho,
                "eta": self.eta,
                "analysis": self.analysis,
                "integer_controller": self.integer_controller,
                "integer_analysis": self.integer_analysis,
                "feasible_orders": self.feasible_orders,
                "candidates": [
                    {
                        "order": c.order,
                        "controller": c.controller,
                        "damping": c.damping,
                        "settling_s": c.settling_s,
                        "failures": c.failures,
                    }
                    for c in self.candidates
                ],
            }
        )
        return data

    def figure(self) -> Figure:
        """Bode (|L|, phase) and Nyquist diagrams of the chosen loop and its integer equivalent.

        Returns
        -------
        matplotlib.figure.Figure
            Nyquist on the left (the unit circle, -1, the crossovers), |L| and its phase on the
            right with the crossovers and the spillover frequency |z2|.

        Raises
        ------
        antenna.MissingExtra
            When matplotlib is not installed (``pip install 'antenna[plots]'``).
        """
        return _draw(self)

    def write(self, path: str | Path, formats: Sequence[str] = ()) -> list[Path]:
        """Write the design into a folder: ``design.toml`` (the configuration to run),
        ``design.json`` (the numbers) and ``design.md`` (the report), and the figure in each of
        ``formats``.

        Parameters
        ----------
        path : str or pathlib.Path
            The folder; made when missing.
        formats : sequence of str, default ()
            Figure formats (``"png"``, ``"pdf"``, ``"svg"``); none by default, as the figure
            needs matplotlib.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        folder = Path(path)
        folder.mkdir(parents=True, exist_ok=True)
        written = [folder / "design.toml", folder / "design.json", folder / "design.md"]
        written[0].write_text(self.config.to_toml())
        written[1].write_text(json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n")
        written[2].write_text("```\n" + self.report() + "\n```\n")
        if formats:
            written += plots.save(self.figure(), folder / "design", formats)
        return written


def _lag_text(lag: Lag) -> str:
    zero = lag["zero_time_constant_s"]
    numerator = f"(1 + {zero:.4g} s)" if zero > 0.0 else "1"
    pole = lag["pole_time_constant_s"]
    return f"{lag['gain']:.4f} ({numerator} / (1 + {pole:.4f} s))^{lag['order']:.4f}"


def _analysis_rows(a: LoopAnalysis, b: LoopAnalysis) -> list[tuple[str, str, str]]:
    def crossovers(r: LoopAnalysis) -> str:
        return " ".join(f"{c['omega_rad_s']:.1f}" for c in r["crossovers"])

    def margins(r: LoopAnalysis) -> str:
        return " ".join(f"{c['phase_margin_deg']:.1f}" for c in r["crossovers"])

    rows = [
        ("crossovers (rad/s)", crossovers(a), crossovers(b)),
        ("phase margins (deg)", margins(a), margins(b)),
    ]
    for label, key, fmt in (
        ("spillover frequency |z2| (rad/s)", "spillover_frequency_rad_s", "{:.1f}"),
        ("max |L| above |z2|", "max_gain_above_spillover", "{:.3f}"),
        ("min |1 + L|", "min_return_difference", "{:.3f}"),
        ("  at (rad/s)", "min_return_difference_rad_s", "{:.1f}"),
    ):
        # A TypedDict read by a variable key: mypy wants literal keys.
        first, second = a[key], b[key]  # type: ignore[literal-required]
        rows.append((label, fmt.format(first), fmt.format(second)))
    rows.append(("stable (no encirclement of -1)", str(a["stable"]), str(b["stable"])))
    return rows


def _modes_text(analysis: LoopAnalysis, plant_modes: Sequence[tuple[float, float, float]]) -> str:
    parts = []
    for m, (_, open_loop, _) in zip(analysis["closed_loop_modes"], plant_modes, strict=False):
        frequency, damping = m["natural_frequency_rad_s"], m["damping_ratio"]
        parts.append(f"{frequency:.1f} rad/s zeta {damping:.4f} (open {open_loop:.4f})")
    return ", ".join(parts)


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, complex):
        return [value.real, value.imag]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def _plant_of(
    config: antenna.Config, modes: Sequence[tuple[float, float, float]] | str | None
) -> tuple[Plant, str, list[tuple[float, float, float]]]:
    """The engine's plant, its description and its modes (wn, open-loop zeta, residue)."""
    control_section = config.to_dict()["control"]
    inner_pole = float(control_section["inner_pole_rad_s"])
    if modes is None and control_section["plant_modes"]:
        # Identified on this antenna (`identify` wrote them): the engine's plant of `config`.
        listed = sorted((float(w), float(z), float(r)) for w, z, r in control_section["plant_modes"])
        return config, f"the {len(listed)} modes identified on this antenna (control.plant_modes)", listed
    if modes is None:
        beam = config.to_dict()["beam"]
        damping = beam["damping"]
        zetas = damping["mode_damping_ratios"] if damping["enabled"] else [0.0, 0.0, 0.0]
        theory = _engine.beam_theory(config, 3)
        listed = [(w, float(z), r) for (w, r, _), z in zip(theory, zetas, strict=True)]
        carried = " with its tip mass" if float(beam["tip_mass_kg"]) > 0.0 else ""
        return config, f"beam theory of the configured beam{carried} (its first three modes)", listed
    if isinstance(modes, str):
        if modes != "paper":
            raise antenna.InputError(
                f"modes must be 'paper' or a list of (wn, zeta, residue), got {modes!r}",
            )
        if inner_pole != 60.0:
            # The engine's eq. (2) plant closes the inner loops at the paper's p = 60 rad/s.
            raise antenna.InputError(
                f"modes='paper' is eq. (2) with the paper's inner pole, 60 rad/s, not {inner_pole}:"
                " pass antenna.paper_eq2_modes()"
            )
        listed = [(float(w), float(z), float(r)) for w, z, r in _engine.paper_eq2_modes()]
        return "paper", "eq. (2), the paper's identified model (as printed)", listed
    listed = []
    for mode in modes:
        w, z, r = (float(x) for x in mode)
        if not (w > 0.0 and 0.0 <= z < 1.0 and r > 0.0 and math.isfinite(w + r)):
            raise antenna.InputError(
                f"a mode must be (wn > 0, 0 <= zeta < 1, residue > 0), got {mode!r}",
            )
        listed.append((w, z, r))
    if not listed:
        raise antenna.InputError("modes is empty: the outer loop needs at least the first mode")
    listed.sort()
    plant = {"modes": listed, "inner_pole_rad_s": inner_pole}
    return plant, f"{len(listed)} identified modes", listed


def _candidate(
    order: float,
    phase_margin_deg: float,
    crossover_rad_s: float,
    settling_limit_s: float,
    plant: Plant,
    plant_modes: Sequence[tuple[float, float, float]],
) -> Candidate:
    try:
        designed = _engine.design_eq7(order, phase_margin_deg, crossover_rad_s, plant)
    except antenna.InputError as error:
        return Candidate(order, None, (), math.inf, (f"unreachable: {error}",))
    controller = {
        "gain": designed["gain"],
        "zero_time_constant_s": designed["zero_time_constant_s"],
        "pole_time_constant_s": designed["pole_time_constant_s"],
        "order": designed["order"],
        "rho": designed["rho"],
        "eta": designed["eta"],
    }
    report = _engine.outer_loop_analysis(controller, plant)
    modes = report["closed_loop_modes"]
    damping = tuple(float(m["damping_ratio"]) for m in modes)
    sigma1 = -modes[0]["pole"].real if modes else 0.0
    settling = 4.0 / sigma1 if sigma1 > 0.0 else math.inf
    failures = []
    if not report["stable"]:
        failures.append(f"unstable: L encircles -1 {abs(report['encirclements'])} times")
    if not report["spillover_free"]:
        failures.append(
            f"spillover: max |L| = {report['max_gain_above_spillover']:.3f} >= 1 above "
            f"|z2| = {report['spillover_frequency_rad_s']:.1f} rad/s"
        )
    if len(plant_modes) > 1 and len(damping) > 1 and not damping[1] > plant_modes[1][1]:
        open_loop = plant_modes[1][1]
        failures.append(f"mode 2 not damped: zeta2 = {damping[1]:.5f}, open loop {open_loop:.5f}")
    if not settling < settling_limit_s:
        failures.append(f"first mode settles in {settling:.3f} s, limit {settling_limit_s:.3f} s")
    return Candidate(order, controller, damping, settling, tuple(failures))


def _closest(candidates: Sequence[Candidate]) -> Candidate:
    """The order that comes closest: one whose controller exists, with the fewest failed
    constraints, then the best cost (an unreachable order says less than an unstable one)."""
    return min(candidates, key=lambda c: (c.controller is None, len(c.failures), -c.cost, -c.order))


def design(
    config: antenna.Config,
    *,
    phase_margin_deg: float = 60.0,
    crossover_rad_s: float | None = None,
    modes: Sequence[tuple[float, float, float]] | str | None = None,
    settling_limit_s: float | None = None,
    inner_pole_rad_s: float | None = None,
) -> Design:
    """Design the inner loops and the outer loop of ``config`` by the paper's procedure.

    The inner loops are the engine's pole placement at ``control.inner_pole_rad_s``. The
    outer loop's order alpha is swept over (0, 2] (0.05 steps, then twice ten times finer
    around the best); for each, eq. (7) meets ``phase_margin_deg`` at ``crossover_rad_s``, and
    the order is feasible when its loop is stable, spillover-free (``|L| < 1`` above
    ``|z2|``), damps mode 2 above the open loop's damping and settles the first mode (4 /
    (zeta wn) of its closed-loop pole) within ``settling_limit_s``. Among the feasible orders
    it keeps the one that maximises :data:`COST`, min(zeta1, zeta2): the residual vibration
    rings at the least damped mode, and a sum would let mode 1's damping (about 0.2) hide a
    mode 2 left ringing (on eq. (2) zeta1 + zeta2 peaks at alpha 0.7, where zeta2 is half eq.
    (8)'s). Mode 2's damping falls as alpha grows and the first mode settles faster, so the
    choice is the smallest order that settles in time: the trade-off of the paper's objectives
    (b) and (c).

    Parameters
    ----------
    config : antenna.Config
        The antenna: its motors and inner pole, its beam (the plant unless ``modes`` is given).
    phase_margin_deg : float, default 60.0
        The first crossover's phase margin (degrees); eq. (8)'s loop has 61.6.
    crossover_rad_s : float, optional
        The first crossover (rad/s); :data:`CROSSOVER_RATIO` (0.8) times the plant's first
        mode when None: eq. (8)'s ratio, 13.35 / 16.4 rad/s.
    modes : list of (float, float, float) or "paper", optional
        The plant's modes, identified on the robot: natural frequency (rad/s), damping ratio and
        residue (N m/rad) each; ``"paper"`` for eq. (2) as printed; None for the configured
        beam's theory. Identified modes need an engine that takes them (it says so otherwise).
    settling_limit_s : float, optional
        The first mode's settling limit (s); :data:`SETTLING_TIMES_FIRST_MODE` (21.6) over its
        frequency when None: eq. (8)'s 1.317 s on eq. (2), scaled to this beam.
    inner_pole_rad_s : float, optional
        The inner loops' pole p of eq. (5) (rad/s). When None, the configuration's, unless it is
        less than :data:`MIN_INNER_POLE_RATIO` (3) times the first mode: then the paper's ratio,
        :data:`PAPER_INNER_POLE_RATIO` (60 / 16.4) times it. Nested loops need their time
        scales apart: an inner loop near the first mode lags so much there that no phase lag
        meets the margin (a 0.6 m rod's 44 rad/s against p = 60).

    Returns
    -------
    Design
        The controllers, the configuration with them written in, the loop analyses of the
        chosen controller and its integer-order equivalent, and the sweep.

    Raises
    ------
    DesignError
        When no order meets every constraint (the message names the constraints the closest
        order fails), or when the engine cannot take identified modes yet.
    antenna.InputError
        On specifications out of range, or modes that are not physical.
    """
    _, _, plant_modes = _plant_of(config, modes)
    first_mode = plant_modes[0][0]
    pole = float(config.to_dict()["control"]["inner_pole_rad_s"])
    if inner_pole_rad_s is not None:
        pole = float(inner_pole_rad_s)
    elif pole < MIN_INNER_POLE_RATIO * first_mode:
        pole = PAPER_INNER_POLE_RATIO * first_mode
    if not (math.isfinite(pole) and pole > 0.0):
        raise antenna.InputError(f"inner_pole_rad_s must be positive, got {inner_pole_rad_s}")
    if pole != float(config.to_dict()["control"]["inner_pole_rad_s"]):
        config = config.updated({"control": {"inner_pole_rad_s": pole}})
    plant, description, plant_modes = _plant_of(config, modes)
    wc = CROSSOVER_RATIO * first_mode if crossover_rad_s is None else float(crossover_rad_s)
    limit = SETTLING_TIMES_FIRST_MODE / first_mode
    if settling_limit_s is not None:
        limit = float(settling_limit_s)
    if not (math.isfinite(phase_margin_deg) and 0.0 < phase_margin_deg < 180.0):
        raise antenna.InputError(f"phase_margin_deg must be in (0, 180), got {phase_margin_deg}")
    if not (math.isfinite(wc) and wc > 0.0):
        raise antenna.InputError(f"crossover_rad_s must be positive, got {crossover_rad_s}")
    if not (limit > 0.0):
        raise antenna.InputError(f"settling_limit_s must be positive, got {settling_limit_s}")

    def evaluate(order: float) -> Candidate:
        return _candidate(order, phase_margin_deg, wc, limit, plant, plant_modes)

    grid = [round(k * ORDER_STEP, 12) for k in range(1, int(round(MAX_ORDER / ORDER_STEP)) + 1)]
    tried = {order: evaluate(order) for order in grid}
    step = ORDER_STEP
    for _ in range(REFINEMENTS):
        feasible = [c for c in tried.values() if c.feasible]
        if not feasible:
            break
        best = max(feasible, key=lambda c: c.cost)
        step /= 10.0
        for k in range(-9, 10):
            order = round(best.order + k * step, 12)
            if 0.0 < order <= MAX_ORDER and order not in tried:
                tried[order] = evaluate(order)
    candidates = [tried[k] for k in sorted(tried)]
    feasible = [c for c in candidates if c.feasible]
    if not feasible:
        closest = _closest(candidates)
        hint = ""
        if closest.controller is None:
            hint = (
                " (no order's lag reaches the margin there: it would need a lead, or more lag"
                " than order 2 gives; lower the crossover or the margin)"
            )
        specs = f"a {phase_margin_deg:.2f} degree margin at {wc:.3f} rad/s on {description}"
        failures = "; ".join(closest.failures)
        raise DesignError(
            f"no order alpha in (0, {MAX_ORDER:g}] meets every constraint for {specs}; "
            f"the closest, alpha = {closest.order:.4f}, fails: {failures}{hint}"
        )
    chosen = max(feasible, key=lambda c: c.cost)
    assert chosen.controller is not None  # a feasible order has its controller
    controller: Lag = {
        "gain": chosen.controller["gain"],
        "zero_time_constant_s": chosen.controller["zero_time_constant_s"],
        "pole_time_constant_s": chosen.controller["pole_time_constant_s"],
        "order": chosen.controller["order"],
    }
    analysis = _engine.outer_loop_analysis(controller, plant)
    integer = _engine.integer_equivalent(controller, plant)
    integer_analysis = _engine.outer_loop_analysis(integer, plant)
    designed = config.updated(
        {
            "control": {
                "outer_gain_rad_per_nm": controller["gain"],
                "outer_zero_time_constant_s": controller["zero_time_constant_s"],
                "outer_pole_time_constant_s": controller["pole_time_constant_s"],
                "outer_order": controller["order"],
                "first_mode_rad_s": first_mode,
                "integer_gain_rad_per_nm": integer["gain"],
                "integer_time_constant_s": integer["pole_time_constant_s"],
                # Modes given to the design are the plant the configuration carries from now on.
                **({"plant_modes": [list(m) for m in plant_modes]} if isinstance(plant, dict) else {}),
            }
        }
    )
    gains = [_engine.inner_loop_gains(config, axis) for axis in (0, 1)]
    pole = float(gains[0]["pole_rad_s"])
    return Design(
        config=designed,
        controller=controller,
        rho=chosen.controller["rho"],
        eta=chosen.controller["eta"],
        phase_margin_deg=float(phase_margin_deg),
        crossover_rad_s=wc,
        settling_limit_s=limit,
        plant=description,
        plant_modes=plant_modes,
        inner_gains=gains,
        inner_closed_loop=TransferFunction((pole**2,), (1.0, 2.0 * pole, pole**2), None, "M(s)"),
        analysis=analysis,
        integer_controller=integer,
        integer_analysis=integer_analysis,
        candidates=candidates,
        _plant=plant,
    )


# The two loops' styles, as Fig. 6 draws them.
STYLES = {"fractional": ("tab:blue", "-"), "integer-order equivalent": ("tab:orange", "--")}


def _draw(result: Design) -> Figure:
    fig, axes = plots.new_figure(2, 2, size=(13, 6.5))
    grid = axes[0][0].get_gridspec()
    for ax in (axes[0][0], axes[1][0]):
        ax.remove()
    nyquist: Axes = fig.add_subplot(grid[:, 0])
    magnitude: Axes = axes[0][1]
    phase: Axes = axes[1][1]
    band = (0.05 * result.plant_modes[0][0], 20.0 * result.plant_modes[-1][0])
    w = _engine.frequency_grid(band[0], band[1], 4000, result._plant)
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 400))
    nyquist.plot(circle.real, circle.imag, ":", color="0.5", lw=0.8, label="unit circle |L| = 1")
    nyquist.plot([-1], [0], "k+", ms=14, mew=2, label="critical point -1", zorder=5)
    loops = {
        "fractional": (result.controller, result.analysis),
        "integer-order equivalent": (result.integer_controller, result.integer_analysis),
    }
    for label, (lag, report) in loops.items():
        colour, style = STYLES[label]
        title = f"{label}: alpha {lag['order']:.3f}"
        response = _engine.open_loop_response(w, lag, result._plant)
        nyquist.plot(response.real, response.imag, style, color=colour, lw=1.3, label=title)
        crossings = report["crossovers"]
        at = _engine.open_loop_response([c["omega_rad_s"] for c in crossings], lag, result._plant)
        marks = f"{label}: gain crossovers"
        nyquist.plot(at.real, at.imag, "o", mfc="none", color=colour, ms=7, label=marks)
        for c, z in zip(crossings, at, strict=True):
            nyquist.annotate(
                f"PM {c['phase_margin_deg']:.0f} deg",
                (z.real, z.imag),
                xytext=(8, 8 if style == "-" else -14),
                textcoords="offset points",
                fontsize=8,
                color=colour,
            )
        db = 20 * np.log10(np.abs(response))
        degrees = np.degrees(np.unwrap(np.angle(response)))
        magnitude.semilogx(w, db, style, color=colour, lw=1.2, label=title)
        phase.semilogx(w, degrees, style, color=colour, lw=1.2, label=title)
        for c in crossings:
            for ax in (magnitude, phase):
                ax.axvline(c["omega_rad_s"], color=colour, ls=":", lw=0.7)
    spill = result.analysis["spillover_frequency_rad_s"]
    if math.isfinite(spill):
        above = f"|z2| = {spill:.0f} rad/s: |L| < 1 above"
        magnitude.axvline(spill, color="tab:red", lw=1.0, label=above)
    fig.suptitle(f"Outer loop designed on {result.plant}")
    plots.style_loop_axes(
        magnitude,
        phase,
        nyquist,
        r"Nyquist diagram of $L = G M R$, $0 < \omega < \infty$",
        "Bode diagram: crossovers dotted",
    )
    return fig
