"""Recognising an object by touch: the engine's recogniser (``antenna_core::perception``) on the
twin, with the truth kept apart for scoring.

The engine's exploration task, with ``exploration.goal = "recognize"``, searches the workspace
for the object, taps it where its recogniser chooses (``recognition.strategy``: ``"active"``,
the approaches that most reduce the uncertainty, planned along the surface's normal; or
``"uniform"``, horizontal sweeps at regular heights from alternate sides), and stops when the
object's class and dimensions are known to the tolerances of ``[recognition]``. It reads only
the antenna's sensors; the twin's truth here only scores what it found.

The library's random poses (:func:`random_object`): objects standing in front of the antenna
(their axis tilted up to ``MAX_TILT_DEG`` in any direction), 0.5-0.65 m away, to either side of
the beam at rest (straight ahead) and clear of it by 3 cm, taller than the band the recogniser
taps and below its transit over them; the plane is a table below the beam, tilted up to
``MAX_TILT_DEG``. The box is the weak class: from one base a beam meets a box only at the two
edges of its silhouette, which a cylinder also explains unless their depths differ by more than
the arc lengths' noise.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

import antenna
from antenna import objects

FloatArray = npt.NDArray[np.float64]

KINDS = ("plane", "sphere", "cylinder", "box", "slotted_cylinder")
MAX_TILT_DEG = 12.0
#: Half the height of the standing objects (m): they reach well beyond the taps' band.
HALF_HEIGHT_M = 0.2
#: The longest a recognition may take (simulated s).
MAX_SECONDS = 600.0
#: The protocol's keys: the paper's short reading (a first mode's period of averaged wrench,
#: no settling), a settle after each transit, a lighter press, and slow approaches (their
#: acceleration within that of the moves the detectors' thresholds were calibrated on).
PROTOCOL: dict[str, Any] = {
    "exploration": {
        "goal": "recognize",
        "hold_settle_s": 0.0,
        "hold_average_s": 0.38,
        "approach_timeout_s": 0.2,
        "settle_s": 0.3,
        # A lighter press than the profile's: a tip pressed on a surface has no margin to spare.
        "press_torque_nm": 0.015,
    },
}


@dataclass
class Truth:
    """An object's true class and parameters (the same names as the recogniser's).

    Parameters
    ----------
    kind
        The class: one of :data:`KINDS`.
    point_m
        A point of the object (m, world): on a plane, a sphere's centre, on a prism's axis.
    direction
        A unit vector: a plane's normal, a prism's axis (a sphere's is unused).
    radius_m
        A sphere's or a cylinder's radius (m); NaN for the other classes.
    half_widths_m
        A box's half widths across its axis (m); NaN for the other classes.
    slot_center_m
        The centre of a slotted cylinder's slot (m, world); NaN for the other classes.
    slot_width_m
        The slot's width along the axis (m); NaN without a slot.
    slot_depth_m
        The slot's depth (m); NaN without a slot.
    """

    kind: str
    point_m: list[float]
    direction: list[float]
    radius_m: float = float("nan")
    half_widths_m: list[float] = field(default_factory=lambda: [float("nan")] * 2)
    slot_center_m: list[float] = field(default_factory=lambda: [float("nan")] * 3)
    slot_width_m: float = float("nan")
    slot_depth_m: float = float("nan")


def _unit(v: Any) -> FloatArray:
    a = np.asarray(v, dtype=float)
    out: FloatArray = a / np.linalg.norm(a)
    return out


def _l(v: Any) -> list[float]:
    return [float(x) for x in v]


def _tilted(rng: np.random.Generator) -> FloatArray:
    tilt = np.radians(rng.uniform(0.0, MAX_TILT_DEG))
    turn = rng.uniform(0.0, 2.0 * np.pi)
    return np.array([np.sin(tilt) * np.cos(turn), np.sin(tilt) * np.sin(turn), np.cos(tilt)])


def random_object(kind: str, seed: int) -> tuple[dict[str, Any], Truth]:
    """A random pose of a library class (see the module's docs).

    Parameters
    ----------
    kind
        One of :data:`KINDS`.
    seed
        The pose's seed.

    Returns
    -------
    tuple[dict[str, Any], Truth]
        The object's configuration entry and its truth.

    Raises
    ------
    antenna.InputError
        When ``kind`` is not a library class.
    """
    if kind not in KINDS:
        raise antenna.InputError(f"kind must be one of {KINDS}, got {kind!r}")
    rng = np.random.default_rng([seed, KINDS.index(kind), 7919])
    distance = rng.uniform(0.5, 0.65)
    # Clear of the beam at rest (straight ahead), by 3 cm beyond the largest size, either side.
    clear = np.arcsin((0.07 + 0.03) / distance)
    azimuth = rng.choice([-1.0, 1.0]) * rng.uniform(clear, clear + 0.12)
    centre = np.array([distance * np.cos(azimuth), distance * np.sin(azimuth), rng.uniform(-0.03, 0.01)])
    if kind == "plane":
        n = _tilted(rng)
        point = np.array([0.0, 0.0, -rng.uniform(0.18, 0.28)])
        foot = float(point @ n) * n
        return objects.plane(_l(point), _l(n)), Truth(kind, [float(x) for x in foot], [float(x) for x in n])
    if kind == "sphere":
        r = rng.uniform(0.04, 0.07)
        return objects.sphere(_l(centre), r), Truth(kind, [float(x) for x in centre], [np.nan] * 3, radius_m=float(r))
    axis = _tilted(rng)
    base = centre - HALF_HEIGHT_M * axis
    foot = centre - float(centre @ axis) * axis
    if kind == "cylinder":
        r = rng.uniform(0.025, 0.05)
        obj = objects.cylinder(_l(base), _l(axis), r, 2 * HALF_HEIGHT_M)
        return obj, Truth(kind, [float(x) for x in foot], [float(x) for x in axis], radius_m=float(r))
    if kind == "slotted_cylinder":
        r = rng.uniform(0.03, 0.045)
        width = rng.uniform(0.015, 0.025)
        depth = rng.uniform(0.008, 0.015)
        along = HALF_HEIGHT_M + rng.uniform(-0.02, 0.02)
        obj = objects.slotted_cylinder(
            _l(base), _l(axis), r, 2 * HALF_HEIGHT_M, along - width / 2, along + width / 2, depth
        )
        slot = base + along * axis
        return obj, Truth(
            kind,
            [float(x) for x in foot],
            [float(x) for x in axis],
            radius_m=float(r),
            slot_center_m=[float(x) for x in slot],
            slot_width_m=float(width),
            slot_depth_m=float(depth),
        )
    # A box standing on its axis: yaw about Z, then pitch about its own Y (the twin's).
    yaw = rng.uniform(0.0, np.pi / 2)
    pitch = np.radians(rng.uniform(-MAX_TILT_DEG, MAX_TILT_DEG))
    half = rng.uniform(0.02, 0.05, size=2)
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    box_axis = np.array([cy * sp, sy * sp, cp])
    foot = centre - float(centre @ box_axis) * box_axis
    obj = objects.box(_l(centre), [float(half[0]), float(half[1]), HALF_HEIGHT_M], yaw, pitch)
    return obj, Truth(
        kind, [float(x) for x in foot], [float(x) for x in box_axis], half_widths_m=[float(h) for h in half]
    )


@functools.cache
def _lab() -> antenna.Config:
    from antenna import exploration

    return exploration.profile_config("lab")


def recognition_config(strategy: str = "active", base: antenna.Config | None = None, seed: int = 0) -> antenna.Config:
    """The configuration a recognition runs on: the laboratory profile with the paper's
    thresholds calibrated on it (:func:`antenna.exploration.profile_config`), the protocol's
    keys, ``strategy`` and the sensor noise's ``seed``.

    Parameters
    ----------
    strategy
        ``"active"`` or ``"uniform"``.
    base
        The configuration to start from; the calibrated laboratory profile when None.
    seed
        The sensor noise's seed.

    Returns
    -------
    antenna.Config
        The configuration.

    Raises
    ------
    antenna.InputError
        When ``strategy`` is neither.
    """
    if strategy not in ("active", "uniform"):
        raise antenna.InputError(f"strategy must be 'active' or 'uniform', got {strategy!r}")
    cfg = (base or _lab()).updated(PROTOCOL)
    return cfg.updated({"recognition": {"strategy": strategy}, "sensors": {"force_torque": {"seed": seed}}})


def _angle_deg(a: Any, b: Any, axis: bool) -> float:
    c = float(np.clip(abs(np.dot(_unit(a), _unit(b))) if axis else np.dot(_unit(a), _unit(b)), -1.0, 1.0))
    return float(np.degrees(np.arccos(c)))


def _line_gap_m(p0: Any, d0: Any, p1: Any, d1: Any, at: Any) -> float:
    """How far apart two lines are near the point `at` (m): the distance from the first line's
    point nearest `at` to the second line."""
    p0, d0, p1, d1, at = (np.asarray(x, dtype=float) for x in (p0, d0, p1, d1, at))
    d0, d1 = _unit(d0), _unit(d1)
    q = p0 + float((at - p0) @ d0) * d0
    off = q - p1
    return float(np.linalg.norm(off - float(off @ d1) * d1))


def errors(found: dict[str, Any], truth: Truth) -> dict[str, float]:
    """The errors that apply to the truth's class.

    Parameters
    ----------
    found
        The recogniser's shape parameters.
    truth
        The truth.

    Returns
    -------
    dict[str, float]
        Those of radius_mm, axis_deg, normal_deg, position_mm, slot_position_mm,
        slot_width_mm, half_width_mm (a box's worse half width, either order) that apply.
    """
    out: dict[str, float] = {}
    kind = truth.kind
    if kind == "plane":
        out["normal_deg"] = _angle_deg(found["direction"], truth.direction, axis=False)
        out["position_mm"] = 1e3 * abs(
            float(np.dot(found["point_m"], truth.direction)) - float(np.dot(truth.point_m, truth.direction))
        )
        return out
    if kind == "sphere":
        out["radius_mm"] = 1e3 * abs(found["radius_m"] - truth.radius_m)
        out["position_mm"] = 1e3 * float(np.linalg.norm(np.subtract(found["point_m"], truth.point_m)))
        return out
    out["axis_deg"] = _angle_deg(found["direction"], truth.direction, axis=True)
    at = np.asarray(truth.point_m) + float(
        np.dot(np.subtract([0.6, 0, 0], truth.point_m), truth.direction)
    ) * np.asarray(truth.direction)
    out["position_mm"] = 1e3 * _line_gap_m(found["point_m"], found["direction"], truth.point_m, truth.direction, at)
    if kind in ("cylinder", "slotted_cylinder"):
        out["radius_mm"] = 1e3 * abs(found["radius_m"] - truth.radius_m)
    if kind == "box":
        h = sorted(found["half_widths_m"])
        t = sorted(truth.half_widths_m)
        out["half_width_mm"] = 1e3 * max(abs(h[0] - t[0]), abs(h[1] - t[1]))
    if kind == "slotted_cylinder":
        along = float(np.dot(np.subtract(found["slot_center_m"], truth.slot_center_m), truth.direction))
        out["slot_position_mm"] = 1e3 * abs(along)
        out["slot_width_mm"] = 1e3 * abs(found["slot_width_m"] - truth.slot_width_m)
    return out


#: The done-when tolerances of the errors (the configuration's, as the recogniser's stopping rule).
TOLERANCES = {
    "radius_mm": 2.0,
    "axis_deg": 3.0,
    "normal_deg": 2.0,
    "slot_position_mm": 3.0,
    "slot_width_mm": 3.0,
}


@dataclass
class Recognition:
    """One recognition: what was found, the truth, the errors, the taps and the time.

    Its first field, ``cls``, is the class the recogniser chose (numpydoc takes a parameter of
    that name for a class method's own, so it is told here).

    Parameters
    ----------
    truth_class
        The object's true class.
    parameters
        The chosen class's fitted parameters (units in their names).
    truth_parameters
        The true parameters, by the same names.
    errors
        Each parameter's error against the truth (``radius_m``, ``axis_deg``, ...).
    taps
        The taps made.
    approaches
        The approaches made (a tap, or a sweep that met nothing).
    converged
        Whether the class and the dimensions reached the requested tolerance before the cap.
    weights
        Each class's posterior weight (Schwarz's approximation), summing to 1.
    sim_s
        The simulated time of the exploration (s).
    incidence_deg
        Per tap that touched: the angle between the beam's motion and the true surface normal at
        the true contact (deg; 0 meets it head on, the paper's 90 degree orientation).
    eq18_error_m
        Per tap that touched: eq. (18)'s arc length error (m).
    stop_reason
        Why the task stopped early (a fault, the deflection limit), or None.
    tapped_points_m
        The contacted points the recogniser read (m, world).
    """

    cls: str
    truth_class: str
    parameters: dict[str, Any]
    truth_parameters: dict[str, Any]
    errors: dict[str, float]
    taps: int
    approaches: int
    converged: bool
    weights: dict[str, float]
    sim_s: float
    #: Per tap that touched: the angle between the beam's motion and the true surface normal at
    #: the true contact (deg; 0 meets it head on, the paper's 90 degree orientation), and eq.
    #: (18)'s arc length error (m).
    incidence_deg: list[float]
    eq18_error_m: list[float]
    stop_reason: str | None = None
    #: The contacted points the recogniser read (m, world).
    tapped_points_m: list[list[float]] = field(default_factory=list)

    @property
    def correct(self) -> bool:
        """Whether the class found is the true one."""
        return self.cls == self.truth_class

    def within_tolerance(self) -> bool:
        """Whether every error is within :data:`TOLERANCES`.

        Returns
        -------
        bool
            True when none exceeds its tolerance.
        """
        return all(self.errors.get(k, 0.0) <= v for k, v in TOLERANCES.items())

    def to_json(self) -> dict[str, Any]:
        """The command's JSON.

        Returns
        -------
        dict[str, Any]
            class, truth_class, parameters, truth_parameters, errors, taps, sim_s and the rest
            of the fields.
        """
        d = asdict(self)
        d["class"] = d.pop("cls")
        return d


def _true_normal(truth: Truth, point: FloatArray) -> FloatArray | None:
    """The truth's outward normal at a surface point (cylinders, spheres and planes)."""
    if truth.kind == "plane":
        return _unit(truth.direction)
    if truth.kind == "sphere":
        return _unit(point - np.asarray(truth.point_m))
    if truth.kind in ("cylinder", "slotted_cylinder"):
        a = np.asarray(truth.direction)
        d = point - np.asarray(truth.point_m)
        return _unit(d - float(d @ a) * a)
    return None


def recognize(
    obj: dict[str, Any],
    truth: Truth | None = None,
    strategy: str = "active",
    seed: int = 0,
    config: antenna.Config | None = None,
) -> Recognition:
    """Recognise ``obj`` (a configuration's object entry) on the twin; ``truth`` scores it.

    Parameters
    ----------
    obj
        The object's configuration entry.
    truth
        Its truth, to score the result; None leaves the errors empty.
    strategy
        ``"active"`` or ``"uniform"``.
    seed
        The sensor noise's seed.
    config
        The configuration; :func:`recognition_config` when None.

    Returns
    -------
    Recognition
        What was found, beside the truth.

    Raises
    ------
    antenna.InputError
        When the configuration's exploration goal is not ``recognize``.
    """
    cfg = config if config is not None else recognition_config(strategy, seed=seed)
    twin = antenna.Twin(cfg.updated({"objects": []}))
    twin.add_object(obj)
    run = twin.run(MAX_SECONDS, explore=True)
    rec = run.report["recognition"]
    if rec is None:
        raise antenna.InputError("the configuration's exploration.goal is not 'recognize'")
    shape = rec["shape"] or {}
    incidence: list[float] = []
    eq18: list[float] = []
    for tap in run.taps:
        t = tap["truth"]
        if tap["outcome"] != "touched" or t is None:
            continue
        if np.isfinite(tap["arc_length_m"]):
            eq18.append(abs(float(tap["arc_length_m"]) - float(t["arc_length_m"])))
        n = _true_normal(truth, np.asarray(t["point_m"])) if truth else None
        if n is not None:
            motion = np.asarray(tap["motion_direction"], dtype=float)
            incidence.append(float(np.degrees(np.arccos(np.clip(float(motion @ -n), -1.0, 1.0)))))
    return Recognition(
        cls=rec["class"],
        truth_class=truth.kind if truth else "",
        parameters=shape,
        truth_parameters=asdict(truth) if truth else {},
        errors=errors(shape, truth) if truth and shape else {},
        taps=int(rec["taps"]),
        approaches=int(rec["approaches"]),
        converged=bool(rec["converged"]),
        weights=dict(rec["weights"]),
        sim_s=float(run.report["ticks"]) * twin.tick_s,
        incidence_deg=incidence,
        eq18_error_m=eq18,
        stop_reason=run.report["stop_reason"],
        tapped_points_m=[
            [float(o + a["arc_m"] * d) for o, d in zip(a["origin_m"], a["direction"], strict=True)]
            for a in rec["approaches_made"]
            if a["touched"]
        ],
    )


def recognize_random(kind: str, seed: int, strategy: str = "active") -> Recognition:
    """Recognise a random pose of a library class (:func:`random_object`).

    Parameters
    ----------
    kind
        One of :data:`KINDS`.
    seed
        The pose's and the sensor noise's seed.
    strategy
        ``"active"`` or ``"uniform"``.

    Returns
    -------
    Recognition
        What was found, beside the truth.
    """
    obj, truth = random_object(kind, seed)
    return recognize(obj, truth, strategy, seed)


def truth_of(obj: dict[str, Any]) -> Truth:
    """The truth of a configuration's object entry (as :func:`random_object` gives it).

    Parameters
    ----------
    obj
        The object's configuration entry.

    Returns
    -------
    Truth
        Its class and parameters.

    Raises
    ------
    antenna.InputError
        When the object is not of a class the recogniser knows.
    """
    kind = obj.get("kind")
    if kind not in KINDS:
        raise antenna.InputError(f"cannot recognise an object of kind {kind!r}: the classes are {KINDS}")
    if kind == "plane":
        n = _unit(obj["normal"])
        foot = float(np.dot(obj["point_m"], n)) * n
        return Truth(kind, [float(x) for x in foot], [float(x) for x in n])
    if kind == "sphere":
        return Truth(kind, [float(x) for x in obj["center_m"]], [np.nan] * 3, radius_m=float(obj["radius_m"]))
    if kind == "box":
        yaw, pitch = float(obj["yaw_rad"]), float(obj["pitch_rad"])
        axis = np.array([np.cos(yaw) * np.sin(pitch), np.sin(yaw) * np.sin(pitch), np.cos(pitch)])
        c = np.asarray(obj["center_m"], dtype=float)
        foot = c - float(c @ axis) * axis
        half = [float(h) for h in obj["half_extents_m"][:2]]
        return Truth(kind, [float(x) for x in foot], [float(x) for x in axis], half_widths_m=half)
    axis = _unit(obj["axis"])
    base = np.asarray(obj["base_m"], dtype=float)
    foot = base - float(base @ axis) * axis
    if kind == "cylinder":
        return Truth(kind, [float(x) for x in foot], [float(x) for x in axis], radius_m=float(obj["radius_m"]))
    lo, hi = float(obj["slot_bottom_m"]), float(obj["slot_top_m"])
    return Truth(
        kind,
        [float(x) for x in foot],
        [float(x) for x in axis],
        radius_m=float(obj["radius_m"]),
        slot_center_m=[float(x) for x in base + 0.5 * (lo + hi) * axis],
        slot_width_m=hi - lo,
        slot_depth_m=float(obj["slot_depth_m"]),
    )


def _describe(label: str, p: dict[str, Any]) -> str:
    parts = [f"{label}: point {np.round(p['point_m'], 4).tolist()} m"]
    if np.all(np.isfinite(p["direction"])):
        parts.append(f"direction {np.round(p['direction'], 3).tolist()}")
    for key, name, scale, unit in [
        ("radius_m", "radius", 1e3, "mm"),
        ("slot_width_m", "slot width", 1e3, "mm"),
        ("slot_depth_m", "slot depth", 1e3, "mm"),
    ]:
        v = p.get(key)
        if isinstance(v, float) and np.isfinite(v):
            parts.append(f"{name} {scale * v:.1f} {unit}")
    h = p.get("half_widths_m")
    if h is not None and np.all(np.isfinite(h)):
        parts.append(f"half widths {1e3 * h[0]:.1f} x {1e3 * h[1]:.1f} mm")
    return ", ".join(parts)


def draw(result: Recognition, taps: list[list[float]]) -> Any:
    """Top and side views of the taps' contacted points, the found shape and the truth.

    Parameters
    ----------
    result
        The recognition.
    taps
        The contacted points (m), one ``[x, y, z]`` each.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    antenna.MissingExtra
        When matplotlib is not installed.
    """
    from antenna import plots

    fig, axes = plots.new_figure(1, 2, size=(10, 4.2))
    pts = np.asarray(taps, dtype=float).reshape(-1, 3)
    for ax, (i, j, name) in zip(axes[0], [(0, 1, "top view: y (m)"), (0, 2, "side view: z (m)")], strict=True):
        ax.plot(pts[:, i], pts[:, j], "k.", label="tapped points")
        for p, style, label in [(result.truth_parameters, "g-", "truth"), (result.parameters, "r--", "found")]:
            if not p:
                continue
            c = np.asarray(p["point_m"], dtype=float)
            d = np.asarray(p["direction"], dtype=float)
            if np.all(np.isfinite(d)) and result.truth_class != "plane":
                line = np.array([c - 0.25 * d, c + 0.25 * d])
                ax.plot(line[:, i], line[:, j], style, label=f"{label} axis")
            else:
                ax.plot([c[i]], [c[j]], style[0] + "o", label=f"{label} point")
        ax.set_xlabel("x (m)")
        ax.set_ylabel(name)
        ax.axis("equal")
        ax.legend(fontsize=8)
    axes[0, 0].set_title(f"Top view: found {result.cls}, truth {result.truth_class or '?'}")
    axes[0, 1].set_title("Side view")
    return fig


def main(
    kind: str | None,
    config_path: str | None,
    seed: int,
    strategy: str,
    json_path: str | None,
    out: Any,
) -> int:
    """``python -m antenna recognize``: one recognition, printed and drawn beside the truth.

    Parameters
    ----------
    kind
        A library class for a random pose, or None with ``config_path``.
    config_path
        A configuration file with a single object, or None with ``kind``.
    seed
        The pose's and the sensor noise's seed.
    strategy
        ``"active"`` or ``"uniform"``.
    json_path
        Where to write what was found and the truth as JSON, or None.
    out
        The figure's folder.

    Returns
    -------
    int
        The exit status: 0, or 2 after a one-line message for a bad input or an unwritable file.
    """
    from pathlib import Path

    try:
        if config_path is not None:
            file_config = antenna.Config.load(config_path)
            objs = file_config.to_dict().get("objects", [])
            if len(objs) != 1:
                raise antenna.InputError(f"{config_path}: expected exactly one [[objects]] entry, found {len(objs)}")
            obj, truth = objs[0], truth_of(objs[0])
            label = f"{config_path}"
        else:
            assert kind is not None
            obj, truth = random_object(kind, seed)
            label = f"a random {kind} (seed {seed})"
        result = recognize(obj, truth, strategy, seed)
    except (antenna.AntennaError, OSError) as e:
        print(f"recognize: {e}")
        return 2
    print(
        f"recognised {label}: {result.cls} (truth {result.truth_class}), weights "
        + ", ".join(f"{k} {v:.3f}" for k, v in result.weights.items())
    )
    print(
        f"  {result.taps} taps in {result.approaches} approaches, {result.sim_s:.0f} s simulated, "
        f"{'converged' if result.converged else 'not converged'}"
    )
    if result.parameters:
        print("  " + _describe("found", result.parameters))
    print("  " + _describe("truth", result.truth_parameters))
    print("  errors: " + ", ".join(f"{k} {v:.2f}" for k, v in result.errors.items()))
    points = [list(p) for p in result.tapped_points_m]
    try:
        from antenna import plots
        from antenna.reproduce._result import drawn

        figures = drawn(lambda: {f"recognize-{truth.kind}-{seed}": draw(result, points)}, "recognize")
        for stem, figure in figures.items():
            print(f"wrote {', '.join(map(str, plots.save(figure, Path(out) / stem)))}")
        if json_path:
            from antenna.reproduce import write_json

            write_json(result.to_json(), json_path)
            print(f"wrote {json_path}")
    except OSError as e:
        print(f"recognize: cannot write the results: {e}")
        return 2
    return 0
