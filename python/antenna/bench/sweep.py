"""``bench sweep``: how a sweep scales, and what it costs per run.

The same sweep of closed-loop moves on the modal plant (the 45 degree move held 6 s, about
55 ms a run) runs in this process, on 2 local processes and on a local Ray cluster of 2 CPUs;
then a sweep of an experiment that does nothing runs on Ray, to measure the sweep's own cost per
run (scheduling, the configuration, the record, the Parquet file). Each sweep writes its table
to a temporary folder, as a real one does, and each timing includes its local pool's start
(spawned processes importing the engine); Ray's start is left out: a cluster is started once,
and its workers warmed up, before the timings.
"""

from __future__ import annotations

import tempfile
import time
from typing import Any

import antenna
from antenna import sweep

#: The moves' hold after the move (s): a run of about 55 ms on the modal plant.
HOLD_S = 6.0
#: The goals the bench prints beside its figures.
SCALING_GOAL = 1.8
OVERHEAD_GOAL_MS = 5.0


def nothing(config: antenna.Config, seed: int) -> dict[str, Any]:
    """An experiment that does nothing: what a sweep costs per run beside its experiment.

    Parameters
    ----------
    config : antenna.Config
        The run's configuration (unused).
    seed : int
        The run's seed, returned.

    Returns
    -------
    dict
        ``{"echo": seed}``.
    """
    return {"echo": seed}


def _timed(experiment: str, design: Any, base: antenna.Config, **kwargs: Any) -> tuple[float, Any]:
    with tempfile.TemporaryDirectory(prefix="antenna-bench-sweep-") as out:
        start = time.perf_counter()
        table = sweep.run(experiment, design, base=base, out=out, progress=False, **kwargs)
        return time.perf_counter() - start, table


def bench(quick: bool = False) -> dict[str, Any]:
    """``bench sweep``: the runs per second on 1 and 2 local workers and on Ray; print the report.

    Parameters
    ----------
    quick : bool, default False
        40 moves and 400 empty runs instead of 160 and 2000, for a smoke test (the pools'
        start weighs more in them).

    Returns
    -------
    dict of str to Any
        ``runs`` (moves per sweep), ``runs_per_s_1_worker``, ``runs_per_s_2_workers``,
        ``runs_per_s_ray_2``, ``scaling_2_workers`` (2 workers over 1) and
        ``overhead_ms_per_run`` (the empty sweep's wall time per run on Ray's 2 CPUs, ms).

    Raises
    ------
    antenna.MissingExtra
        When pandas, pyarrow or Ray is not installed (``pip install 'antenna[ray]'``).
    """
    from antenna.extras import require

    ray = require("ray", extra="ray", feature="bench sweep")
    base = antenna.Config().updated({"simulation": {"plant": "modal"}})
    runs = 40 if quick else 160
    design = sweep.Grid({"control.mode": ["complete", "motor_only"]}, seeds=runs // 2)
    options = {"hold_s": HOLD_S}
    # The table's libraries are imported, and the experiment's modules, before the timings.
    _timed("move", sweep.Grid({}, seeds=1), base, options=options, workers=1)
    serial_s, serial = _timed("move", design, base, options=options, workers=1)
    local_s, local = _timed("move", design, base, options=options, workers=2)
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False)
    try:
        # Ray's workers start (with the sweep's environment) on the first tasks: not timed.
        _timed("short_move", sweep.Grid({}, seeds=4), base, backend="ray", chunk_size=1)
        ray_s, on_ray = _timed("move", design, base, options=options, backend="ray")
        empty = 400 if quick else 2000
        empty_s, _ = _timed(f"{__name__}:nothing", sweep.Grid({}, seeds=empty), base, backend="ray")
    finally:
        if started:
            ray.shutdown()
    for table in (serial, local, on_ray):
        if table["error"].notna().any():
            raise AssertionError(f"bench sweep: a run failed: {table['error'].dropna().iloc[0]}")
    result: dict[str, Any] = {
        "runs": runs,
        "runs_per_s_1_worker": runs / serial_s,
        "runs_per_s_2_workers": runs / local_s,
        "runs_per_s_ray_2": runs / ray_s,
        "scaling_2_workers": serial_s / local_s,
        "overhead_ms_per_run": 1e3 * empty_s / empty,
    }
    run_ms = 1e3 * float(serial["wall_s"].mean())
    print(f"bench sweep: {runs} closed-loop moves on the modal plant ({run_ms:.0f} ms a run), each sweep writing")
    print("its Parquet table; the timings include the local pools' start")
    print(f"  1 worker (in process):  {result['runs_per_s_1_worker']:6.1f} runs/s")
    print(
        f"  2 local workers:        {result['runs_per_s_2_workers']:6.1f} runs/s, "
        f"{result['scaling_2_workers']:.2f}x (goal: at least {SCALING_GOAL}x)"
    )
    print(f"  Ray, 2 CPUs:            {result['runs_per_s_ray_2']:6.1f} runs/s")
    print(
        f"  Ray's cost per run (an empty experiment, {empty} runs): {result['overhead_ms_per_run']:.2f} ms "
        f"(goal: at most {OVERHEAD_GOAL_MS:g} ms)"
    )
    return result
