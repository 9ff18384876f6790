"""``bench twin``: the twin's real-time factor (simulated seconds per wall second, one thread),
beside a straightforward SciPy implementation of the same finite-element model.

One thread means one for everything: BLAS is limited to one thread for the whole bench, since
OpenBLAS's idle helper threads spin on the second core for a while after each call and take
it from the thread being timed (on a 2-core machine that halved the modal plant's figure).
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

import antenna
from antenna import objects
from antenna._progress import progress
from antenna.bench.scipy_twin import ScipyBeam

MOVE_RAD = np.pi / 4
# What a sweep of modal runs keeps: the sensors (a full recording is 0.4 kB a tick, and at
# first touch each byte costs the kernel about as much as a modal step's arithmetic).
SWEEP_SIGNALS = ("encoder_rad", "force_n", "torque_nm")
# A modal run of 100 simulated seconds takes about 10 ms: three a round, so that its median
# rests on more samples for little more time.
MODAL_RUNS_PER_ROUND = 3


def _move(twin: antenna.Twin, seconds: float, duration: float = 1.2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 45 degree move in azimuth and attitude, then hold."""
    t = np.arange(1, int(round(seconds / twin.tick_s)) + 1) * twin.tick_s
    ref = antenna.point_to_point(0.0, MOVE_RAD, duration, t)
    theta = np.column_stack([ref[:, 0], ref[:, 0]])
    rate = np.column_stack([ref[:, 1], ref[:, 1]])
    accel = np.column_stack([ref[:, 2], ref[:, 2]])
    return theta, rate, accel


def _timed(fn: Any) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def rtf_engine(config: antenna.Config, seconds: float, signals: tuple[str, ...] | None = None) -> float:
    """One timed run of the 45 degree move recording `signals` (all when None); the reset
    before it is not timed.

    The motors' motion is imposed (``Twin.run_prescribed``, no engine): both axes turn 45
    degrees in 1.2 s, then hold. A first, untimed run warms up.

    Parameters
    ----------
    config : antenna.Config
        The antenna and its twin's plant (finite-element or modal).
    seconds : float
        How long the timed run is (simulated s).
    signals : tuple of str, optional
        The signals the twin records (every signal when None).

    Returns
    -------
    float
        The real-time factor: simulated seconds per wall second.
    """
    twin = antenna.Twin(config)
    motion = _move(twin, seconds)
    twin.run_prescribed(*motion, signals=signals)  # warm up
    twin.reset()
    return seconds / _timed(lambda: twin.run_prescribed(*motion, signals=signals))


def rtf_contact(config: antenna.Config, seconds: float) -> tuple[float, float]:
    """The tip pressed on a plane and rubbed along it: every tick has an active contact, sliding
    with friction 0.3 (the laboratory profile's own coefficient).

    The press (the azimuth turned until the rigid tip would be 2 cm into the plane, in 1 s, and
    held to 1.5 s) is not timed; the rub (the attitude motor swinging 0.1 rad at 0.5 Hz) is.

    Parameters
    ----------
    config : antenna.Config
        The antenna; its contact's friction coefficient is replaced by 0.3.
    seconds : float
        How long the timed rub is (simulated s).

    Returns
    -------
    rtf : float
        The rub's real-time factor: simulated seconds per wall second.
    contact_fraction : float
        The fraction of the rub's ticks with an active contact (0 to 1).
    """
    config = config.updated({"contact": {"friction_coefficient": 0.3}})
    twin = antenna.Twin(config)
    twin.add_object(objects.plane([0.0, 0.05, 0.0], [0.0, -1.0, 0.0]))
    tick = twin.tick_s
    # Press: turn until the rigid tip would be 2 cm into the plane (not timed).
    press = np.arcsin(0.07 / config.to_dict()["beam"]["length_m"])
    t = np.arange(1, int(1.5 / tick) + 1) * tick
    ref = antenna.point_to_point(0.0, press, 1.0, t)
    zeros = np.zeros(len(t))
    setup = (
        np.column_stack([ref[:, 0], zeros]),
        np.column_stack([ref[:, 1], zeros]),
        np.column_stack([ref[:, 2], zeros]),
    )
    # Timed: rub up and down along the plane with the attitude motor.
    tt = np.arange(1, int(round(seconds / tick)) + 1) * tick
    w = 2 * np.pi * 0.5
    amp = 0.1
    theta = np.column_stack([np.full(len(tt), press), amp * np.sin(w * tt)])
    rate = np.column_stack([np.zeros(len(tt)), amp * w * np.cos(w * tt)])
    accel = np.column_stack([np.zeros(len(tt)), -amp * w * w * np.sin(w * tt)])
    fractions = []

    def run() -> None:
        rec = twin.run_prescribed(theta, rate, accel)
        fractions.append(float(np.mean(rec["contact_active"])))

    twin.run_prescribed(*setup)
    elapsed = _timed(run)
    return seconds / elapsed, fractions[0]


def rtf_scipy(config: antenna.Config, seconds: float) -> float:
    """One timed run of the SciPy beam (:class:`ScipyBeam`) through the 45 degree move.

    The beam is built from the configuration before the clock starts; the run integrates both
    planes for the move's base accelerations.

    Parameters
    ----------
    config : antenna.Config
        The antenna whose beam is modelled.
    seconds : float
        How long the run is (simulated s).

    Returns
    -------
    float
        The real-time factor: simulated seconds per wall second.
    """
    scipy_beam = ScipyBeam.from_config(config)
    twin = antenna.Twin(config)
    theta, _, accel = _move(twin, seconds)
    start = time.perf_counter()
    scipy_beam.run(accel * np.array([np.cos(np.pi / 8), 1.0]), theta[:, 1])
    return seconds / (time.perf_counter() - start)


def bench(quick: bool = False, rounds: int = 5) -> dict[str, Any]:
    """Each figure is the median of its samples over `rounds` rounds; a round runs every
    measurement once (the short modal runs three times), so the engine and its baseline see the
    same machine load (this matters on a shared machine).

    BLAS is limited to one thread throughout. Prints the report.

    Parameters
    ----------
    quick : bool, default False
        One round of shorter runs (2 s instead of 10 s of the move, 0.5 s instead of 1 s of the
        SciPy beam), for a smoke test; ``rounds`` is then ignored.
    rounds : int, default 5
        How many rounds.

    Returns
    -------
    dict of str to Any
        The real-time factors (simulated s per wall s): ``rtf_no_contact`` (the
        finite-element twin), ``rtf_contact`` and ``rtf_lab_sliding_contact`` (the rub of
        :func:`rtf_contact`, the default and the laboratory profile), ``scipy_rtf_no_contact``,
        ``rtf_modal`` (the modal plant recording ``modal_signals``) and
        ``rtf_modal_all_signals``; ``ratio_vs_scipy``; ``contact_fraction`` (the least over
        the contact runs); ``blas_threads``, ``rounds``, ``samples`` (each figure's samples),
        ``elements`` and ``goals`` (the least real-time factor each figure should reach).
    """
    with threadpool_limits(limits=1):
        return _bench(quick, rounds)


def _bench(quick: bool, rounds: int) -> dict[str, Any]:
    config = antenna.Config()
    modal_config = config.updated({"simulation": {"plant": "modal"}})
    seconds = 2.0 if quick else 10.0
    lab = antenna.Config.paper_lab()
    keys = ("fem", "contact", "lab_contact", "scipy", "modal", "modal_all", "fraction", "lab_fraction")
    samples: dict[str, list[float]] = {k: [] for k in keys}
    bar = progress(1 if quick else rounds, "bench twin", unit="rounds").start()
    for _ in range(1 if quick else rounds):
        samples["fem"].append(rtf_engine(config, seconds))
        contact, fraction = rtf_contact(config, seconds / 2)
        samples["contact"].append(contact)
        samples["fraction"].append(fraction)
        lab_contact, lab_fraction = rtf_contact(lab, seconds / 2)
        samples["lab_contact"].append(lab_contact)
        samples["lab_fraction"].append(lab_fraction)
        samples["scipy"].append(rtf_scipy(config, 0.5 if quick else 1.0))
        for _ in range(MODAL_RUNS_PER_ROUND):
            samples["modal"].append(rtf_engine(modal_config, 10 * seconds, SWEEP_SIGNALS))
            samples["modal_all"].append(rtf_engine(modal_config, 10 * seconds))
        bar.update()
    bar.close()
    rtf, contact, lab_contact, scipy_rtf, modal, modal_all = (
        statistics.median(samples[k]) for k in ("fem", "contact", "lab_contact", "scipy", "modal", "modal_all")
    )
    fraction = min(samples["fraction"] + samples["lab_fraction"])
    result = {
        "rtf_no_contact": rtf,
        "rtf_contact": contact,
        "rtf_lab_sliding_contact": lab_contact,
        "contact_fraction": fraction,
        "scipy_rtf_no_contact": scipy_rtf,
        "ratio_vs_scipy": rtf / scipy_rtf,
        "rtf_modal": modal,
        "rtf_modal_all_signals": modal_all,
        "modal_signals": list(SWEEP_SIGNALS),
        "blas_threads": 1,
        "rounds": len(samples["fem"]),
        "samples": {k: v for k, v in samples.items() if not k.endswith("fraction")},
        "elements": config.to_dict()["simulation"]["elements"],
        "goals": {
            "rtf_no_contact": 200,
            "rtf_contact": 50,
            "rtf_lab_sliding_contact": 100,
            "ratio_vs_scipy": 20,
            "rtf_modal": 10_000,
        },
    }
    print("Twin real-time factor (simulated s per wall s, one thread, 100 elements, both planes,")
    print(f"every signal recorded; median of {result['rounds']} interleaved rounds; the modal plant")
    print(f"records what a sweep keeps, {', '.join(SWEEP_SIGNALS)})")
    for key, goal in result["goals"].items():
        value = result[key]
        print(f"  {key:<22}{value:>12.1f}   goal >= {goal}   {'ok' if value >= goal else 'BELOW GOAL'}")
    print(f"  {'scipy_rtf_no_contact':<22}{scipy_rtf:>12.2f}   (baseline, same model, measured in this run)")
    print(f"  {'rtf_modal_all_signals':<22}{modal_all:>12.1f}   (the modal plant recording every signal)")
    print(f"  contact active in {100 * fraction:.0f} % of the contact runs' ticks (rtf_lab_sliding_contact: the")
    print("  laboratory profile's physics, config/paper-lab.toml, the tip sliding on the plane with friction)")
    return result
