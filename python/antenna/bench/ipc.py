"""``bench ipc``: the engine's state from one process to another through iceoryx2 shared memory,
against UDP on loopback, and what recording it costs.

It finds the ``antenna`` binary and the ``ipc_bench`` example (:func:`antenna.bench.binaries.find`;
built with ``cargo build --release -p antenna-cli`` and ``-p antenna-hw --example ipc_bench``) and runs:

- ``ipc_bench iceoryx2-pub`` and ``iceoryx2-sub``, two processes: the publisher sends an
  ``AntennaState`` (480 bytes) at 1 kHz on absolute deadlines through the engine's iceoryx2
  state service (``EngineEndpoint::publish``: loan a sample in shared memory, copy the state in,
  stamp it with CLOCK_MONOTONIC, hand it over with ``send``); the subscriber busy-polls it and
  takes its clock on arrival. The latency runs from the hand-over to the arrival, as for UDP
  (stamped right before ``send``); the whole publishing call (loan, copy and hand-over) is
  reported beside it (``publish_call_us_p50``). 20 s (3 s with ``--quick``) after 1 s of
  warm-up, which is discarded. The publish-to-receive latency at the median, 99th and 99.9th
  percentiles (``latency_us_p50`` ...) and the samples lost (from the sequence numbers).
- As the baseline in the same run, ``udp-pub`` and ``udp-sub``: the same payload's bytes over a
  UDP socket on 127.0.0.1, the receiver busy-polling a non-blocking socket the same way;
  ``ratio`` is the baseline's median latency over iceoryx2's.
- ``antenna run --record`` (the twin at 1 kHz in real time, 60 s; 30 s with ``--quick``; overruns
  counted, not stopping the run, as in ``bench runtime``), whose recorder thread subscribes to
  the state and writes the MCAP log: the log's size per hour (``record_mb_per_hour``) and the
  recorder thread's CPU time as a share of one core (``record_cpu_share``), with the samples it
  lost.
- The live Foxglove view's cost: ``antenna run`` (the twin at 1 kHz in real time, 20 s; 5 s with
  ``--quick``) once alone and once with ``--foxglove`` and a viewer connected for the whole run
  (:mod:`antenna.bench.foxglove`: the Foxglove WebSocket protocol, the joint states and the
  scene subscribed and decoded with their advertised schemas, as Foxglove would). The tick's
  work at p99.9 with the viewer over the run alone (``live_view_work_ratio``), the overruns of
  both, and the viewer's end-to-end latency from the tick's wake-up (CLOCK_MONOTONIC, in each
  message) to the decoded message on the same host, for the joint states (full rate) and the
  scene (50 Hz).

The goals are printed beside the figures: a median latency under 2 us and at least 10x below
the baseline's, and recording under 5 % of one core.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
from pathlib import Path
from typing import Any

from antenna.bench import binaries

GOALS = {"latency_us_p50_below": 2.0, "ratio_at_least": 10.0, "record_cpu_share_below": 0.05}
# How long a process may take beyond its measured seconds (the warm-up, start-up, the end).
SLACK_S = 30.0


def _finish(process: subprocess.Popen[str], name: str, timeout: float) -> str:
    """Wait for ``process``; its stdout, or a RuntimeError with its stderr."""
    try:
        out, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        out, err = process.communicate()
        raise RuntimeError(f"{name} did not finish within {timeout:.0f} s: {err.strip()}") from None
    if process.returncode != 0:
        raise RuntimeError(f"{name} failed (exit {process.returncode}): {err.strip()}")
    return out


def _pair(bench: Path, transport: str, seconds: float, folder: Path) -> dict[str, Any]:
    """One publisher process and one subscriber process; the subscriber's figures."""
    out = folder / f"{transport}.json"
    secs = str(seconds)
    popen: dict[str, Any] = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, "text": True}
    processes: list[subprocess.Popen[str]] = []
    try:
        if transport == "iceoryx2":
            # The subscriber retries until the publisher has created the services.
            prefix = f"antenna_ipc_bench_{os.getpid()}"
            sub = subprocess.Popen([str(bench), "iceoryx2-sub", prefix, secs, str(out)], **popen)
            processes.append(sub)
            pub_args = ["iceoryx2-pub", prefix, secs]
        else:
            # The subscriber binds a free port and says which: the publisher starts after that.
            sub = subprocess.Popen([str(bench), "udp-sub", "0", secs, str(out)], **popen)
            processes.append(sub)
            assert sub.stdout is not None
            line = sub.stdout.readline().split()
            if len(line) != 2 or line[0] != "port":
                _finish(sub, "udp-sub", SLACK_S)
                raise RuntimeError(f"udp-sub did not say its port: {line}")
            pub_args = ["udp-pub", line[1], secs]
        pub = subprocess.Popen([str(bench), *pub_args], **popen)
        processes.append(pub)
        published = _finish(pub, pub_args[0], seconds + SLACK_S)
        _finish(sub, f"{transport}-sub", SLACK_S)
    finally:
        for p in processes:
            if p.poll() is None:
                p.kill()
                p.wait()
    result: dict[str, Any] = json.loads(out.read_text())
    result["publisher"] = json.loads(published.strip().splitlines()[-1])
    return result


# As in ``bench runtime``: a loaded machine's overruns are counted instead of ending the run at
# the safety limit (which would cut the recording short; its cost per state is the same).
BENCH_CONFIG = "[runtime]\nmax_overruns = 1000000000\n"


def _record(antenna: Path, seconds: float, folder: Path) -> dict[str, Any]:
    """``antenna run --record``: its stats' recording section, with the run's ticks, overruns and fault."""
    log, stats, config = folder / "bench.mcap", folder / "stats.json", folder / "bench.toml"
    config.write_text(BENCH_CONFIG)
    prefix = f"antenna_ipc_bench_record_{os.getpid()}"
    args = ["run", "--config", str(config), "--duration", str(seconds), "--record", str(log), "--prefix", prefix]
    args += ["--stats-json", str(stats)]
    done = subprocess.run([str(antenna), *args], capture_output=True, text=True, timeout=seconds + SLACK_S)
    if not stats.exists():
        raise RuntimeError(f"antenna run --record failed (exit {done.returncode}): {done.stderr.strip()}")
    run: dict[str, Any] = json.loads(stats.read_text())
    recording = run.get("recording")
    if not isinstance(recording, dict) or recording.get("recorder_cpu_s") is None:
        raise RuntimeError(f"antenna run --record did not record from its recorder thread: {done.stderr.strip()}")
    recording["exit_status"] = done.returncode
    recording["fault"] = run.get("fault")
    recording["ticks"] = run.get("ticks")
    recording["overruns"] = run.get("overruns")
    return recording


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _percentile(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def _live_view(antenna: Path, seconds: float, folder: Path) -> dict[str, Any]:
    """``antenna run`` alone, then with ``--foxglove`` and a viewer: both runs' statistics and
    the viewer's latencies (us) from the tick's wake-up to the decoded message."""
    from antenna.bench import foxglove

    config = folder / "live.toml"
    config.write_text(BENCH_CONFIG)
    runs: dict[str, dict[str, Any]] = {}
    latency: dict[str, list[float]] = {"joints": [], "scene": []}
    for name in ("alone", "viewed"):
        stats = folder / f"live-{name}.json"
        args = ["run", "--config", str(config), "--duration", str(seconds), "--no-publish"]
        args += ["--stats-json", str(stats)]
        port = _free_port()
        if name == "viewed":
            args += ["--foxglove", f"127.0.0.1:{port}"]
        process = subprocess.Popen([str(antenna), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            if name == "viewed":
                # What a Python viewer decodes in time: one 1 kHz signal and the 50 Hz scene (the
                # whole state as JSON at 1 kHz too is more than it parses on a loaded machine).
                topics = ["/antenna/joint_states", "/antenna/scene"]
                session = foxglove.watch_blocking(f"ws://127.0.0.1:{port}", topics, seconds + 5)
                for m in session.on("/antenna/joint_states"):
                    latency["joints"].append((m.decoded_ns - int(m.message["wake_ns"])) / 1e3)
                for m in session.on("/antenna/scene"):
                    meta = {kv.key: kv.value for kv in m.message.entities[0].metadata}
                    latency["scene"].append((m.decoded_ns - int(meta["wake_ns"])) / 1e3)
            _finish(process, f"antenna run ({name})", seconds + SLACK_S)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        runs[name] = json.loads(stats.read_text())
    alone, viewed = runs["alone"], runs["viewed"]
    return {
        "alone": {k: alone[k] for k in ("ticks", "overruns", "tick_work_p50_us", "tick_work_p999_us", "fault")},
        "viewed": {k: viewed[k] for k in ("ticks", "overruns", "tick_work_p50_us", "tick_work_p999_us", "fault")},
        "live_view": viewed.get("live_view"),
        "work_ratio": viewed["tick_work_p999_us"] / max(alone["tick_work_p999_us"], 1e-3),
        "joints_latency_us": {q: _percentile(latency["joints"], f) for q, f in (("p50", 0.5), ("p99", 0.99))},
        "scene_latency_us": {q: _percentile(latency["scene"], f) for q, f in (("p50", 0.5), ("p99", 0.99))},
        "joints_messages": len(latency["joints"]),
        "scene_messages": len(latency["scene"]),
    }


def _mark(met: bool) -> str:
    return "met" if met else "NOT met"


def bench(quick: bool = False) -> dict[str, Any]:
    """Measure iceoryx2 against UDP and the recorder's cost (the module's docs); print the report.

    Parameters
    ----------
    quick
        3 s per transport, 30 s of recording and 5 s per live-view run instead of 20 s, 60 s
        and 20 s (noisier figures).

    Returns
    -------
    dict
        The figures: ``latency_us_p50`` (and p99, p99.9), ``publish_call_us_p50``, the samples
        lost, ``ratio`` (UDP's median latency over iceoryx2's), ``record_mb_per_hour``,
        ``record_cpu_share``, ``live_view`` (both runs' tick work and overruns, the viewer's
        latencies, the view's queue) and ``live_view_work_ratio`` (the tick's p99.9 work with a
        viewer over without), the ``goals`` and whether each was met (``goals_met``).

    Raises
    ------
    antenna.bench.binaries.BinaryNotFound
        When the ``antenna`` binary or the ``ipc_bench`` example cannot be found.
    """
    seconds = 3.0 if quick else 20.0
    record_seconds = 30.0 if quick else 60.0
    live_seconds = 5.0 if quick else 20.0
    antenna, bench_binary = binaries.find(binaries.ANTENNA), binaries.find(binaries.IPC_BENCH)
    print(
        f"bench ipc: AntennaState (480 B) from one process to another at 1 kHz, {seconds:.0f} s per transport "
        f"after 1 s of warm-up; the recorder over {record_seconds:.0f} s"
    )
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        shm = _pair(bench_binary, "iceoryx2", seconds, folder)
        udp = _pair(bench_binary, "udp", seconds, folder)
        rec = _record(antenna, record_seconds, folder)
        live = _live_view(antenna, live_seconds, folder)
    load_after = os.getloadavg()[0]
    states = max(int(rec["states"]), 1)
    result: dict[str, Any] = {
        "latency_us_p50": shm["p50_us"],
        "latency_us_p99": shm["p99_us"],
        "latency_us_p999": shm["p999_us"],
        "latency_us_max": shm["max_us"],
        "lost_samples": shm["lost"],
        "udp_latency_us_p50": udp["p50_us"],
        "udp_latency_us_p99": udp["p99_us"],
        "udp_latency_us_p999": udp["p999_us"],
        "udp_latency_us_max": udp["max_us"],
        "udp_lost_samples": udp["lost"],
        "ratio": udp["p50_us"] / max(shm["p50_us"], 1e-3),
        "record_mb_per_hour": rec["bytes"] / states * 3.6e6 / 1e6,
        "record_cpu_share": rec["recorder_cpu_s"] / max(rec["recorder_wall_s"], 1e-9),
        "record_lost_samples": rec["lost_samples"],
        "record_run_overruns": rec["overruns"],
        "publish_call_us_p50": shm["publisher"]["send_call_us_p50"],
        "udp_send_call_us_p50": udp["publisher"]["send_call_us_p50"],
        "seconds": seconds,
        "record_seconds": record_seconds,
        "cpus": os.cpu_count(),
        "binaries": [str(antenna), str(bench_binary)],
        # Other work on the machine disturbs the busy-polling subscribers: the 1-minute load.
        "loadavg_before": load_before,
        "loadavg_after": load_after,
        "goals": GOALS,
        "iceoryx2": shm,
        "udp": udp,
        "recording": rec,
        "live_view": live,
        "live_view_work_ratio": live["work_ratio"],
    }
    result["goals_met"] = {
        "latency_us_p50": result["latency_us_p50"] < GOALS["latency_us_p50_below"],
        "ratio": result["ratio"] >= GOALS["ratio_at_least"],
        "record_cpu_share": result["record_cpu_share"] < GOALS["record_cpu_share_below"],
    }
    met = result["goals_met"]
    for name, s in (("iceoryx2 shared memory", shm), ("UDP loopback (baseline)", udp)):
        print(
            f"  {name:>23}: p50 {s['p50_us']:.2f} us, p99 {s['p99_us']:.2f} us, p99.9 {s['p999_us']:.1f} us, "
            f"max {s['max_us']:.0f} us; {s['count']} samples, {s['lost']} lost; the publishing call itself: "
            f"p50 {s['publisher']['send_call_us_p50']:.2f} us"
        )
    print(
        f"  latency p50 {result['latency_us_p50']:.2f} us (goal < {GOALS['latency_us_p50_below']:.0f} us: "
        f"{_mark(met['latency_us_p50'])}); the baseline's p50 is {result['ratio']:.1f}x iceoryx2's "
        f"(goal >= {GOALS['ratio_at_least']:.0f}x: {_mark(met['ratio'])})"
    )
    fault = f"; the run's fault: {rec['fault']}" if rec["fault"] else ""
    print(
        f"  recorder: {result['record_mb_per_hour']:.1f} MB per hour, {100 * result['record_cpu_share']:.2f} % of "
        f"one core (goal < {100 * GOALS['record_cpu_share_below']:.0f} %: {_mark(met['record_cpu_share'])}), "
        f"{rec['states']} states, {rec['lost_samples']} lost; the run's overruns: {rec['overruns']}{fault}"
    )
    a, v = live["alone"], live["viewed"]
    dropped = (live["live_view"] or {}).get("dropped")
    print(
        f"  live view ({live_seconds:.0f} s): tick work p99.9 {v['tick_work_p999_us']:.1f} us with a viewer against "
        f"{a['tick_work_p999_us']:.1f} us alone ({live['work_ratio']:.2f}x); overruns {v['overruns']} against "
        f"{a['overruns']}; the viewer's latency from the tick: joint states (1 kHz) p50 "
        f"{live['joints_latency_us']['p50']:.0f} us, p99 {live['joints_latency_us']['p99']:.0f} us; scene (50 Hz) "
        f"p50 {live['scene_latency_us']['p50']:.0f} us, p99 {live['scene_latency_us']['p99']:.0f} us; "
        f"{dropped} states dropped by the view's queue"
    )
    print(f"  the machine: {os.cpu_count()} CPUs, 1-minute load {load_before:.2f} before, {load_after:.2f} after")
    return result
