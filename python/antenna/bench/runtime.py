"""``bench runtime``: the robot runner's timing with the twin and full control, at 1 kHz.

It finds the ``antenna`` binary (:func:`antenna.bench.binaries.find`: ``ANTENNA_BIN``, ``PATH``,
a checkout's ``target/release``; built with ``cargo build --release -p antenna-cli``) and runs
``antenna run`` (the engine holding the antenna under complete control: detectors, estimator
and both loops every tick) for ``minutes`` each, idle and with both cores loaded by busy
processes, paced by absolute deadlines (``clock_nanosleep`` with ``TIMER_ABSTIME``) and, as the
baseline measured in the same run, by a naive relative sleep. It reports the wake-up jitter at
the median, 99th and 99.9th percentiles and the maximum, the overruns, the tick's work at the
99.9th percentile as a share of the period, and the ratio of the baseline's p99.9 jitter to the
runner's.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from antenna.bench import binaries

GOALS = {"jitter_p999_us": 200.0, "tick_work_share": 0.05, "overruns_idle": 0}


def _spin(stop_at: float) -> None:
    while time.time() < stop_at:
        pass


# The benchmark measures timing: it counts overruns instead of stopping at the safety limit.
BENCH_CONFIG = "[runtime]\nmax_overruns = 1000000000\n"


def _run(binary: Path, seconds: float, clock: str, loaded: bool) -> dict[str, Any]:
    load: list[multiprocessing.Process] = []
    if loaded:
        stop_at = time.time() + seconds + 5
        load = [multiprocessing.Process(target=_spin, args=(stop_at,)) for _ in range(os.cpu_count() or 2)]
        for p in load:
            p.start()
    try:
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "stats.json"
            config = Path(d) / "bench.toml"
            config.write_text(BENCH_CONFIG)
            args = ["run", "--config", str(config), "--duration", str(seconds), "--clock", clock]
            done = subprocess.run([str(binary), *args, "--stats-json", str(path)], capture_output=True, text=True)
            if not path.exists():
                raise RuntimeError(f"antenna run failed: {done.stderr}")
            stats: dict[str, Any] = json.loads(path.read_text())
    finally:
        for p in load:
            p.terminate()
            p.join()
    stats["tick_work_share"] = stats["tick_work_p999_us"] / 1000.0
    return stats


def bench(quick: bool = False, minutes: float = 10.0) -> dict[str, Any]:
    """Time ``antenna run`` idle and loaded, absolute deadlines against a relative sleep.

    Parameters
    ----------
    quick
        10 s per case instead of ``minutes``.
    minutes
        How long each of the four cases runs (min).

    Returns
    -------
    dict
        Per case (``idle_monotonic``, ``idle_relative``, ``loaded_monotonic``,
        ``loaded_relative``): the wake-up jitter's percentiles and maximum (us), the overruns,
        the tick's work at p99.9 as a share of the period, the ticks and any fault; per load,
        the baseline's p99.9 jitter over the runner's (``idle_ratio``, ``loaded_ratio``); the
        ``goals`` and the binary used.

    Raises
    ------
    antenna.bench.binaries.BinaryNotFound
        When the ``antenna`` binary cannot be found.
    """
    seconds = 10.0 if quick else 60.0 * minutes
    binary = binaries.find(binaries.ANTENNA)
    keys = ("jitter_p50_us", "jitter_p99_us", "jitter_p999_us", "jitter_max_us", "overruns", "tick_work_share")
    result: dict[str, Any] = {"seconds": seconds, "goals": GOALS, "binary": str(binary)}
    print(f"bench runtime: {binary} run, twin, complete control, 1 kHz, {seconds:.0f} s per case")
    for load in ("idle", "loaded"):
        for clock in ("monotonic", "relative"):
            s = _run(binary, seconds, clock, load == "loaded")
            name = f"{load}_{clock}"
            result[name] = {k: s[k] for k in keys} | {"ticks": s["ticks"], "fault": s["fault"]}
            print(
                f"  {load:>6}, {'absolute deadlines' if clock == 'monotonic' else 'relative sleep (baseline)':>26}: "
                f"jitter p50 {s['jitter_p50_us']:.0f} us, p99 {s['jitter_p99_us']:.0f} us, "
                f"p99.9 {s['jitter_p999_us']:.0f} us, max {s['jitter_max_us']:.0f} us; overruns {s['overruns']}; "
                f"tick work p99.9 {100 * s['tick_work_share']:.1f} % of the period"
            )
        result[f"{load}_ratio"] = result[f"{load}_relative"]["jitter_p999_us"] / max(
            result[f"{load}_monotonic"]["jitter_p999_us"], 1.0
        )
        print(f"  {load}: the baseline's p99.9 jitter is {result[f'{load}_ratio']:.1f}x the runner's")
    return result
