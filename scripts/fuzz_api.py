"""The Python API's fuzz: hostile configurations (dicts) and hostile calls, each judged.

Two categories, seeded and repeatable (input ``i`` of seed ``s`` is the same on every machine):

- ``config_dicts``: the default configuration's dict (with objects of each kind) with values
  replaced by hostile ones (zero, negated, 1e+-300, NaN, integers past 64 bits, strings, numpy
  arrays and scalars, lists too long, short or nested, dicts where numbers go, sections as
  lists, unknown keys, data nested without end), given to ``Config.from_dict``,
  ``Config.updated`` and ``Twin.add_object``. Refused: a ``ConfigError`` naming a key (or an
  ``InputError``/``TooLargeError`` naming the data). Accepted: the twin builds from it and its
  dict reads back as itself.
- ``api_calls``: a valid call of one of the bindings' functions or methods with one or two of
  its arguments replaced by a hostile value (the pool above, plus arrays of the wrong shape,
  dtype or order, empty, NaN-filled, and broadcast views of 10^9 rows that take no memory).
  Refused: an ``AntennaError`` (a stopped twin, or an error naming the argument) or Python's
  ``TypeError``/``ValueError``/``OverflowError`` naming the argument. Returning is fine too.

Every input runs in a worker process; the parent counts a worker's death by a signal (or an
abort) during an input as a crash, an input that does not answer within ``HANG_S`` as a hang
(the worker is killed and a new one goes on with the next input), and any other outcome as an
unclear error, described. Usage::

    python scripts/fuzz_api.py --seconds 60 [--json PATH] [--seed N]
    python scripts/fuzz_api.py --inputs 500 [--json PATH] [--seed N]

It prints (and writes) the counts as JSON and exits 0 when no failure was counted, 1 if one
was, 2 on bad usage.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import re
import resource
import selectors
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

#: An input that has not answered after this long is a hang: every call of the fuzz is small
#: (tens of ticks, tens of points), so this is far beyond slow.
HANG_S = 60.0
#: A worker's address space: more would be a size that should have been refused.
WORKER_MEMORY_BYTES = 16 << 30
CATEGORIES = ("config_dicts", "api_calls")
_PREFIX = "@@fuzz "


# ---------------------------------------------------------------------------------------------
# The inputs (in the worker).


def _hostile_scalars() -> list[Any]:
    nan = float("nan")
    import numpy as np

    return [
        None,
        0,
        -1,
        -0.0,
        nan,
        math.inf,
        -math.inf,
        1e300,
        -1e300,
        1e-300,
        2**63,
        2**64,
        -(2**63) - 1,
        10**12,
        2**62,
        True,
        "1",
        "",
        [],
        [1.0],
        {},
        object(),
        b"\x00",
        1 + 1j,
        np.float32("nan"),
        np.int64(-1),
        np.uint64(2**64 - 1),
        np.float64(1e308) * 10,
    ]


def _hostile_arrays(rng: random.Random, valid: Any) -> list[Any]:
    import numpy as np

    a = np.asarray(valid, dtype=float)
    if a.ndim == 0:
        a = a.reshape(1)
    if a.size > 10**5:
        # A value that is already a hostile size (a broadcast view): its variants below would be
        # made in full, by the fuzz itself, so they start from a few of its values.
        a = np.ascontiguousarray(a.reshape(-1)[:16])
    huge = (10**9,) + a.shape[1:]
    out: list[Any] = [
        a.T,
        a[..., None],
        a.reshape(-1),
        a[:0],
        np.full_like(a, np.nan),
        np.full_like(a, np.inf),
        a.astype(object),
        a.astype(complex),
        a.astype(np.float32),
        a.astype(np.int8),
        a[::2],
        np.zeros(a.shape + (2,)),
        np.zeros(()),
        np.array(["x"] * max(a.size, 1)),
        np.broadcast_to(a.reshape(-1)[:1] if a.size else np.zeros(1), (10**12,)),
    ]
    if a.ndim >= 1 and a.size:
        out.append(np.broadcast_to(a[:1], huge))
        rows = a.tolist()
        if isinstance(rows[0], list) and rows[0]:
            rows[0] = rows[0][:-1]  # ragged
        out.append(rows)
    rng.shuffle(out)
    return out


def hostile(rng: random.Random, valid: Any) -> Any:
    """A hostile value in place of ``valid``."""
    import numpy as np

    if isinstance(valid, np.ndarray | list | tuple) and rng.random() < 0.6:
        try:
            return rng.choice(_hostile_arrays(rng, valid))
        except (ValueError, TypeError):
            pass
    if isinstance(valid, int | float) and not isinstance(valid, bool) and rng.random() < 0.3:
        return valid * 10.0 ** rng.uniform(-300, 300) * rng.choice([1, -1])
    return rng.choice(_hostile_scalars())


def _objects() -> list[dict[str, Any]]:
    return [
        {"kind": "plane", "point_m": [0.0, 0.05, 0.0], "normal": [0.0, -1.0, 0.0]},
        {"kind": "cylinder", "base_m": [0.3, 0.2, -0.5], "axis": [0.0, 0.0, 1.0], "radius_m": 0.02, "length_m": 1.0},
        {
            "kind": "box",
            "center_m": [0.3, -0.2, 0.0],
            "half_extents_m": [0.05, 0.05, 0.05],
            "yaw_rad": 0.1,
            "pitch_rad": 0.0,
        },
    ]


def _paths(value: Any, at: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else []
    for k, v in items:
        out.append(at + (k,))
        out.extend(_paths(v, at + (k,)))
    return out


def _mutated_dict(rng: random.Random, base: dict[str, Any]) -> dict[str, Any]:
    import copy

    doc = copy.deepcopy(base)
    paths = _paths(doc)
    for _ in range(rng.randint(1, 3)):
        path = rng.choice(paths)
        parent: Any = doc
        try:
            for k in path[:-1]:
                parent = parent[k]
            old = parent[path[-1]]
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation replaced its parent
        if not isinstance(parent, dict | list):
            continue  # nor into what a mutation put there (a numpy array, say)
        choice = rng.random()
        if isinstance(old, dict) and choice < 0.25:
            parent[path[-1]] = list(old.values())  # a section given as a list
        elif isinstance(old, dict) and choice < 0.4:
            old["not_a_key"] = 1.0
        elif isinstance(old, dict) and choice < 0.5 and old:
            old.pop(rng.choice(sorted(old)))
        elif choice < 0.55:
            nest: Any = 1.0
            for _ in range(rng.choice([40, 1000, 100_000])):
                nest = {"a": nest} if rng.random() < 0.5 else [nest]
            parent[path[-1]] = nest
        elif choice < 0.58:
            loop: dict[str, Any] = {}
            loop["x"] = loop
            parent[path[-1]] = loop
        elif choice < 0.6:
            parent[path[-1]] = [0.0] * ((1 << 20) + 1)
        else:
            parent[path[-1]] = hostile(rng, old)
    return doc


@dataclass
class Call:
    name: str
    run: Callable[[dict[str, Any]], Any]
    args: Callable[[], dict[str, Any]]


def _calls() -> list[Call]:
    import numpy as np

    import antenna

    c = antenna.Config
    ticks = 12
    volts = lambda: np.full((ticks, 2), 0.3)  # noqa: E731
    ref = lambda: np.zeros((ticks, 2, 3))  # noqa: E731
    enc = lambda: np.zeros((ticks, 2))  # noqa: E731
    vec = lambda: np.full((ticks, 3), 1e-3)  # noqa: E731
    lag = {"gain": 2.16, "zero_time_constant_s": 0.0, "pole_time_constant_s": 0.14, "order": 0.55}
    torque2 = lambda: np.full((ticks, 2), 1e-3)  # noqa: E731
    return [
        Call("Config.from_toml", lambda a: c.from_toml(**a), lambda: {"text": "[beam]\nlength_m = 0.9\n"}),
        Call("beam_theory", lambda a: antenna.beam_theory(**a), lambda: {"config": c(), "modes": 3}),
        Call(
            "point_to_point",
            lambda a: antenna.point_to_point(**a),
            lambda: {"start": 0.0, "end": 0.1, "duration": 1.0, "times": np.linspace(0, 1, 20)},
        ),
        Call("Twin", lambda a: antenna.Twin(**a), lambda: {"config": c()}),
        Call(
            "Twin.run_voltages",
            lambda a: antenna.Twin().run_voltages(**a),
            lambda: {
                "voltages": volts(),
                "points": np.array([0.2, 0.5]),
                "signals": ["theta_rad", "coupling_torque_nm"],
            },
        ),
        Call(
            "Twin.run_prescribed",
            lambda a: antenna.Twin().run_prescribed(**a),
            lambda: {"theta": enc(), "rate": enc(), "accel": enc(), "points": np.array([0.5])},
        ),
        Call("Twin.point_position", lambda a: antenna.Twin().point_position(**a), lambda: {"s": 0.5}),
        Call("Twin.beam_shape", lambda a: antenna.Twin().beam_shape(**a), lambda: {"n": 20}),
        Call(
            "Twin.set_deflection",
            lambda a: antenna.Twin().set_deflection(**a),
            lambda: {"plane": 0, "q": np.full(_dofs(), 1e-3), "qd": np.zeros(_dofs())},
        ),
        Call(
            "Twin.tip_load_deflection",
            lambda a: antenna.Twin().tip_load_deflection(**a),
            lambda: {"plane": 1, "force_n": 0.01},
        ),
        Call(
            "Twin.apply_impulse",
            lambda a: antenna.Twin().apply_impulse(**a),
            lambda: {"plane": 0, "arc_length_m": 0.5, "impulse_n_s": 1e-4},
        ),
        Call(
            "Twin.run",
            lambda a: antenna.Twin().run(**a),
            lambda: {
                "reference": ref(),
                "mode_switches": [(5, "motor_only")],
                "points": np.array([0.5]),
                "truth": ["theta_rad"],
            },
        ),
        Call("Twin.run(seconds)", lambda a: antenna.Twin().run(**a), lambda: {"seconds": 0.01}),
        Call("coupling_torques", lambda a: antenna.coupling_torques(**a), lambda: {"torque_nm": vec()}),
        Call(
            "world_to_rotated",
            lambda a: antenna.world_to_rotated(**a),
            lambda: {"theta_rad": enc(), "world": vec()},
        ),
        Call("Controller", lambda a: antenna.Controller(**a), lambda: {"config": c()}),
        Call(
            "Controller.mode",
            lambda a: setattr(antenna.Controller(), "mode", a["mode"]),
            lambda: {"mode": "motor_only"},
        ),
        Call("Controller.start_at", lambda a: antenna.Controller().start_at(**a), lambda: {"theta": np.zeros(2)}),
        Call(
            "Controller.step",
            lambda a: antenna.Controller().step(**a),
            lambda: {"reference": np.zeros((2, 3)), "encoder_rad": np.zeros(2), "coupling_torque_nm": np.zeros(2)},
        ),
        Call("Controller.inner_gains", lambda a: antenna.Controller().inner_gains(**a), lambda: {"axis": 1}),
        Call("Controller.inner_discrete", lambda a: antenna.Controller().inner_discrete(**a), lambda: {"axis": 0}),
        Call(
            "Controller.time_ticks",
            lambda a: antenna.Controller().time_ticks(**a),
            lambda: {"reference": ref(), "encoder_rad": enc(), "coupling_torque_nm": torque2()},
        ),
        Call("inner_loop_gains", lambda a: antenna.inner_loop_gains(**a), lambda: {"config": c(), "axis": 0}),
        Call(
            "outer_loop_analysis",
            lambda a: antenna.outer_loop_analysis(**a),
            lambda: {"controller": dict(lag), "plant": "paper"},
        ),
        Call(
            "open_loop_response",
            lambda a: antenna.open_loop_response(**a),
            lambda: {"omegas": np.logspace(0, 3, 10), "controller": dict(lag)},
        ),
        Call(
            "frequency_grid", lambda a: antenna.frequency_grid(**a), lambda: {"low": 1.0, "high": 100.0, "points": 20}
        ),
        Call(
            "design_eq7",
            lambda a: antenna.design_eq7(**a),
            lambda: {"order": 0.55, "phase_margin_deg": 120.0, "crossover_rad_s": 20.0},
        ),
        Call("integer_equivalent", lambda a: antenna.integer_equivalent(**a), lambda: {"controller": dict(lag)}),
        Call(
            "fractional_discretisation",
            lambda a: antenna.fractional_discretisation(**a),
            lambda: {
                "method": "oustaloup",
                "controller": dict(lag),
                "sample_time_s": 1e-3,
                "memory": 100,
                "band_low_rad_s": 0.1,
                "band_high_rad_s": 300.0,
                "omegas": np.logspace(-1, 2, 5),
                "time_samples": 0,
            },
        ),
        Call(
            "tustin",
            lambda a: antenna.tustin(**a),
            lambda: {"num": [1.0, 2.0], "den": [1.0, 3.0], "sample_time_s": 1e-3, "prewarp_rad_s": 10.0},
        ),
        Call("zoh", lambda a: antenna.zoh(**a), lambda: {"num": [1.0], "den": [1.0, 3.0], "sample_time_s": 1e-3}),
        Call(
            "joint_move",
            lambda a: antenna.joint_move(**a),
            lambda: {
                "start": np.zeros(2),
                "end": np.full(2, 0.1),
                "duration": 0.01,
                "ticks": 20,
                "start_time_s": 0.0,
                "tick_s": 1e-3,
            },
        ),
        Call(
            "BeamPositionEstimator",
            lambda a: antenna.BeamPositionEstimator(**a),
            lambda: {"config": c(), "model": "first_mode", "gravity_coefficient": 0.5},
        ),
        Call(
            "BeamPositionEstimator.estimate",
            lambda a: _estimator().estimate(**a),
            lambda: {"x": 0.5, "motor_angles_rad": enc(), "coupling_torque_nm": torque2()},
        ),
        Call("BeamPositionEstimator.shape_terms", lambda a: _estimator().shape_terms(**a), lambda: {"x": 0.5}),
        Call(
            "ContactDetector",
            lambda a: antenna.ContactDetector(**a),
            lambda: {"config": c(), "thresholds": [1e-3, 1e-3, 1e-3, 1e-3]},
        ),
        Call(
            "ContactDetector.run",
            lambda a: antenna.ContactDetector().run(**a),
            lambda: {
                "tick": np.arange(ticks),
                "encoder_rad": enc(),
                "torque_nm": vec(),
                "force_n": vec(),
                "start": True,
            },
        ),
        Call(
            "ContactDetector.contact_point",
            lambda a: antenna.ContactDetector().contact_point(**a),
            lambda: {"torque_nm": vec(), "force_n": vec(), "attitude_rad": np.zeros(ticks), "min_force_n": 0.02},
        ),
        Call(
            "ContactDetector.time_ticks",
            lambda a: antenna.ContactDetector().time_ticks(**a),
            lambda: {
                "estimator": _estimator(),
                "tick": np.arange(ticks),
                "encoder_rad": enc(),
                "torque_nm": vec(),
                "force_n": vec(),
            },
        ),
    ]


def _estimator() -> Any:
    import antenna

    return antenna.BeamPositionEstimator(gravity_coefficient=0.5)


def _dofs() -> int:
    import antenna

    return int(antenna.Twin().dofs_per_plane)


_WORD = r"(?<![A-Za-z0-9_]){}(?![A-Za-z0-9_])"


def _names(e: BaseException, name: str) -> bool:
    notes = getattr(e, "__notes__", None) or []
    text = " ".join([str(e), *map(str, notes)])
    return re.search(_WORD.format(re.escape(name)), text) is not None


def _judge_refusal(e: BaseException, arguments: list[str]) -> str | None:
    """The outcome's name when a refusal is clear, else None."""
    import antenna

    if isinstance(e, antenna.TwinStopped):
        return "stopped"
    if isinstance(e, antenna.ConfigError) and (e.key or re.search(r"\bline \d+", str(e))):
        return "refused"  # by key, or where a text stops parsing
    if isinstance(e, antenna.AntennaError | TypeError | ValueError | OverflowError):
        return "refused" if any(_names(e, a) for a in arguments) else None
    return None


def _config_input(rng: random.Random, announce: Callable[[str], None]) -> tuple[str, str]:
    import antenna

    base = antenna.Config().to_dict()
    base["objects"] = _objects()
    how = rng.choice(["from_dict", "updated", "add_object"])
    announce(how)
    if how == "add_object":
        target: Any = _mutated_dict(rng, {"o": rng.choice(_objects())})["o"]
        arguments = ["object", "objects", "kind"]
    else:
        target = _mutated_dict(rng, base)
        arguments = ["data", "overrides"]
    try:
        if how == "from_dict":
            config = antenna.Config.from_dict(target)
        elif how == "updated":
            config = antenna.Config().updated(target)
        else:
            antenna.Twin().add_object(target)
            return "accepted", ""
    except BaseException as e:  # noqa: BLE001 - every outcome is judged
        outcome = _judge_refusal(e, arguments)
        return (outcome, "") if outcome else ("unclear", f"{how}: {type(e).__name__}: {e}"[:500])
    try:
        antenna.Twin(config)
    except BaseException as e:  # noqa: BLE001
        return "unclear", f"{how} accepted, yet the twin refuses it: {type(e).__name__}: {e}"[:500]
    if antenna.Config.from_dict(config.to_dict()) != config:
        return "unclear", f"{how}: its dict reads back as another configuration"
    return "accepted", ""


def _call_input(rng: random.Random, calls: list[Call], announce: Callable[[str], None]) -> tuple[str, str]:
    call = rng.choice(calls)
    args = call.args()
    changed = rng.sample(sorted(args), k=min(len(args), rng.choice([1, 1, 1, 2])))
    for name in changed:
        args[name] = hostile(rng, args[name])
    announce(f"{call.name}({', '.join(f'{n}={_short(args[n])}' for n in changed)})")
    try:
        call.run(args)
    except BaseException as e:  # noqa: BLE001 - every outcome is judged
        if isinstance(e, KeyboardInterrupt):
            raise
        outcome = _judge_refusal(e, changed)
        values = ", ".join(f"{n}={_short(args[n])}" for n in changed)
        described = f"{call.name}({values}): {type(e).__name__}: {e}"
        return (outcome, "") if outcome else ("unclear", described[:500])
    return "returned", ""


def _short(value: Any) -> str:
    import numpy as np

    if isinstance(value, np.ndarray):
        return f"array(shape={value.shape}, dtype={value.dtype})"
    text = repr(value)
    return text if len(text) < 60 else text[:57] + "..."


def worker(seed: int, start: int, stop: int, deadline: float) -> None:
    """Run inputs ``start`` to ``stop`` (or until ``deadline``), announcing each."""
    resource.setrlimit(resource.RLIMIT_AS, (WORKER_MEMORY_BYTES, WORKER_MEMORY_BYTES))
    calls = _calls()
    out = sys.stdout
    for i in range(start, stop):
        if time.time() > deadline:
            break
        category = CATEGORIES[i % len(CATEGORIES)]
        rng = random.Random(f"{seed}:{i}")

        def announce(what: str, i: int = i) -> None:
            out.write(f"{_PREFIX}start {i} {what}\n")
            out.flush()

        if category == "config_dicts":
            outcome, detail = _config_input(rng, announce)
        else:
            outcome, detail = _call_input(rng, calls, announce)
        out.write(_PREFIX + json.dumps({"i": i, "outcome": outcome, "detail": detail}) + "\n")
        out.flush()


# ---------------------------------------------------------------------------------------------
# The parent.


@dataclass
class Tally:
    inputs: int = 0
    crashes: int = 0
    hangs: int = 0
    unclear_errors: int = 0
    outcomes: dict[str, int] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)

    def count(self, outcome: str, detail: str, i: int, seed: int) -> None:
        self.inputs += 1
        failure = {"crash": "crashes", "hang": "hangs", "unclear": "unclear_errors"}.get(outcome)
        if failure is None:
            self.outcomes[outcome] = self.outcomes.get(outcome, 0) + 1
            return
        setattr(self, failure, getattr(self, failure) + 1)
        # The first few of each kind: a crash or a hang is not hidden behind unclear errors.
        if sum(f.split(": ", 2)[1] == outcome for f in self.failures) < 10:
            self.failures.append(f"input {i} (seed {seed}): {outcome}: {detail}")


def run(seed: int, inputs: int | None, seconds: float | None) -> dict[str, Tally]:
    tallies = {c: Tally() for c in CATEGORIES}
    deadline = time.time() + seconds if seconds is not None else math.inf
    stop = inputs if inputs is not None else 1 << 62
    i = 0
    while i < stop and time.time() < deadline:
        cmd = [sys.executable, __file__, "--worker", "--seed", str(seed), "--start", str(i), "--stop", str(stop)]
        cmd += ["--deadline", repr(deadline if math.isfinite(deadline) else 1e18)]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert proc.stdout is not None and proc.stderr is not None
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        running: int | None = None
        what = ""
        while True:
            if not sel.select(timeout=HANG_S):
                proc.kill()
                proc.wait()
                if running is not None:
                    tallies[CATEGORIES[running % 2]].count("hang", f"{what}: no answer in {HANG_S} s", running, seed)
                    i = running + 1
                break
            line = proc.stdout.readline()
            if not line:  # the worker ended
                status = proc.wait()
                if running is not None:
                    why = f"{what}: the worker died (status {status}): {proc.stderr.read()[-300:]}"
                    tallies[CATEGORIES[running % 2]].count("crash", why, running, seed)
                    i = running + 1
                elif status != 0:
                    sys.exit(f"fuzz_api: the worker failed before any input: {proc.stderr.read()[-2000:]}")
                else:
                    i = stop  # done: the count or the deadline
                break
            if not line.startswith(_PREFIX):
                continue
            body = line[len(_PREFIX) :].strip()
            if body.startswith("start "):
                _, index, what = body.split(" ", 2)
                running = int(index)
                continue
            done = json.loads(body)
            tallies[CATEGORIES[done["i"] % 2]].count(done["outcome"], done["detail"], done["i"], seed)
            running = None
            i = done["i"] + 1
        sel.close()
        proc.stdout.close()
        proc.stderr.close()
    return tallies


def report(seed: int, tallies: dict[str, Tally]) -> dict[str, Any]:
    return {
        "seed": seed,
        **{
            name: {
                "inputs": t.inputs,
                "crashes": t.crashes,
                "hangs": t.hangs,
                "unclear_errors": t.unclear_errors,
                "outcomes": t.outcomes,
                "failures": t.failures,
            }
            for name, t in tallies.items()
        },
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    budget = parser.add_mutually_exclusive_group()
    budget.add_argument("--seconds", type=float, help="run for this long")
    budget.add_argument("--inputs", type=int, help="run this many inputs")
    parser.add_argument("--seed", type=int, default=None, help="repeat a run (default: the time)")
    parser.add_argument("--json", help="also write the counts here")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--start", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--stop", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--deadline", type=float, default=0.0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    seed = args.seed if args.seed is not None else time.time_ns() % (1 << 32)
    if args.worker:
        worker(seed, args.start, args.stop, args.deadline)
        return 0
    if args.seconds is None and args.inputs is None:
        parser.error("give --seconds or --inputs")
    if (args.seconds is not None and not 0 < args.seconds <= 1e6) or (args.inputs is not None and args.inputs < 1):
        parser.error("--seconds must be in (0, 1e6] and --inputs at least 1")
    print(f"fuzz_api: seed {seed}", file=sys.stderr)
    counts = report(seed, run(seed, args.inputs, args.seconds))
    text = json.dumps(counts, indent=2)
    print(text)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    failed = any(counts[c][k] for c in CATEGORIES for k in ("crashes", "hangs", "unclear_errors"))
    return 1 if failed else 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONFAULTHANDLER", "1")
    sys.exit(main())
