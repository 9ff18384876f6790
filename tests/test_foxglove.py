"""The live view in Foxglove: `antenna run --foxglove` and `Twin.run(foxglove=...)`, read by a
client of the Foxglove WebSocket protocol (`websockets`) that decodes each channel with the
schema it advertised (JSON; protobuf through the advertised FileDescriptorSet)."""

from __future__ import annotations

import json
import math
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import pytest

import antenna
from antenna.bench import foxglove

TOPICS = [
    "/antenna/state",
    "/antenna/joint_states",
    "/antenna/wrench",
    "/antenna/scene",
    "/tf",
    "/antenna/events",
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _config(folder: Path, runtime: str) -> Path:
    """These tests are about the view, not this machine's timing: overruns on a loaded machine
    must not cut the run."""
    path = folder / "view.toml"
    path.write_text(f"[runtime]\nmax_overruns = 1000000000\nstuck_tick_s = 60.0\n{runtime}")
    return path


def _engine(binary: Path, folder: Path, seconds: float, port: int | None, runtime: str = "") -> subprocess.Popen[str]:
    view = ["--foxglove", f"127.0.0.1:{port}"] if port is not None else []
    return subprocess.Popen(
        [str(binary), "run", "--no-publish", "--duration", str(seconds), "--config", str(_config(folder, runtime))]
        + ["--stats-json", str(folder / "stats.json"), *view],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(engine: subprocess.Popen[str], folder: Path) -> dict[str, Any]:
    _, err = engine.communicate(timeout=120)
    assert engine.returncode == 0, err
    return dict(json.loads((folder / "stats.json").read_text()))


def _length(points: list[Any]) -> float:
    return sum(math.dist((a.x, a.y, a.z), (b.x, b.y, b.z)) for a, b in zip(points, points[1:], strict=False))


def test_a_foxglove_client_decodes_the_beam_the_joints_and_the_wrench_of_a_live_run(antenna_binary: Path) -> None:
    folder, port = Path(tempfile.mkdtemp()), _free_port()
    engine = _engine(antenna_binary, folder, 5.0, port)
    session = foxglove.watch_blocking(f"ws://127.0.0.1:{port}", TOPICS, 2.5)
    stats = _finish(engine, folder)

    assert session.subprotocol in foxglove.SUBPROTOCOLS
    assert session.server_info["name"] == "antenna"
    advertised = {c["topic"]: c for c in session.channels.values()}
    assert set(TOPICS) <= set(advertised)
    assert advertised["/antenna/scene"]["schemaName"] == "foxglove.SceneUpdate"
    assert advertised["/antenna/scene"]["encoding"] == "protobuf"
    assert advertised["/tf"]["schemaName"] == "foxglove.FrameTransforms"
    assert advertised["/antenna/joint_states"]["schemaEncoding"] == "jsonschema"

    beam = antenna.Config().to_dict()["beam"]
    states = {m.message["tick"]: m.message for m in session.on("/antenna/state")}
    joints = session.on("/antenna/joint_states")
    wrenches = session.on("/antenna/wrench")
    scenes = session.on("/antenna/scene")
    # 2.5 s of a 1 kHz run with the signals at full rate, the scene at 50 Hz.
    assert len(states) > 1000 and len(joints) > 1000 and len(wrenches) > 1000
    assert 25 < len(scenes) < 250

    told = 0
    for m in scenes:
        entities = {e.id: e for e in m.message.entities}
        strip = entities["beam"].lines[0]
        assert strip.type == 0  # LINE_STRIP
        points = list(strip.points)
        assert math.dist((points[0].x, points[0].y, points[0].z), (0, 0, 0)) < 1e-12
        # Eq. (19)'s beam keeps its arc length: the strip is one beam long (its chords a hair
        # shorter than the arc).
        assert _length(points) == pytest.approx(beam["length_m"], rel=1e-3)
        tick = int(next(kv.value for kv in entities["beam"].metadata if kv.key == "tick"))
        if tick in states:
            tip = states[tick]["tip_position_m"]
            assert math.dist((points[-1].x, points[-1].y, points[-1].z), tip) < 1e-9
        assert "objects" in entities
        # The twin's true beam beside the estimate: at rest, eq. (19) reads the sag the twin has.
        true_points = [(p.x, p.y, p.z) for line in entities["true_beam"].lines for p in line.points]
        if true_points:
            told += 1
            assert len(true_points) == 21 and true_points[0] == (0.0, 0.0, 0.0)
            assert math.dist(true_points[-1], (points[-1].x, points[-1].y, points[-1].z)) < 5e-3
    # A scene misses its true beam only when the view is a second behind the tick.
    assert told >= 0.9 * len(scenes)

    for m in joints:
        j = m.message
        assert j["name"] == ["azimuth", "attitude"]
        # Holding still under control: the motors stay on their references.
        for position, reference in zip(j["position"], j["reference"], strict=True):
            assert abs(position - reference) < 2e-3
        if j["tick"] in states:
            assert j["position"] == states[j["tick"]]["encoder_rad"]
            assert j["voltage"] == states[j["tick"]]["voltage_v"]

    matched = 0
    for m in wrenches:
        w = m.message
        if w["tick"] in states:
            s = states[w["tick"]]
            assert [w["force"][k] for k in "xyz"] == s["force_n"]
            assert [w["torque"][k] for k in "xyz"] == s["torque_nm"]
            matched += 1
    assert matched > 1000
    # At rest the sensor carries the beam's weight.
    weight = beam["density_kg_per_m"] * beam["length_m"] * antenna.Config().to_dict()["simulation"]["gravity_m_s2"]
    mean = [sum(w.message["force"][k] for w in wrenches) / len(wrenches) for k in "xyz"]
    assert math.hypot(*mean) == pytest.approx(weight, rel=0.1)

    frames = session.on("/tf")[-1].message.transforms
    pairs = [(t.parent_frame_id, t.child_frame_id) for t in frames]
    assert pairs == [("world", "base_link"), ("base_link", "sensor_link")]
    assert stats["live_view"]["queued"] + stats["live_view"]["dropped"] == stats["ticks"] == 5000


def test_a_viewer_that_stops_reading_leaves_the_run_and_its_tick_statistics_unchanged(antenna_binary: Path) -> None:
    # On the simulated clock the run's whole report, its timing included, is a function of the
    # configuration: a run that waited for the viewer would differ (or never end).
    simulated, seconds = "paced = false\n", 60.0
    alone = Path(tempfile.mkdtemp())
    baseline = _finish(_engine(antenna_binary, alone, seconds, None, simulated), alone)

    folder, port = Path(tempfile.mkdtemp()), _free_port()
    engine = _engine(antenna_binary, folder, seconds, port, simulated)
    seen: dict[str, Any] = {}

    def stalled_viewer() -> None:
        seen["session"] = foxglove.watch_blocking(f"ws://127.0.0.1:{port}", TOPICS, 120.0, stall_s=120.0)

    viewer = threading.Thread(target=stalled_viewer, daemon=True)
    viewer.start()
    started = time.monotonic()
    while engine.poll() is None and time.monotonic() < started + 60:
        time.sleep(0.05)
    # The run's end does not wait for the viewer to read its close (it stalls 120 s; an end
    # that waited for the close took 50 s): a liveness bound, not a speed.
    assert engine.poll() is not None and time.monotonic() - started < 30
    watched = _finish(engine, folder)

    view = watched.pop("live_view")
    baseline.pop("live_view")
    assert watched == baseline
    assert watched["end"] == "max_ticks" and watched["overruns"] == 0
    # Every tick handed its state over or dropped it: none waited.
    assert view["queued"] + view["dropped"] == watched["ticks"] == 60_000
    assert view["dropped"] > 0


def test_a_simulated_python_run_serves_the_live_view_through_the_session(quiet: antenna.Config) -> None:
    port = _free_port()
    run = antenna.Twin(quiet).run(0.5, foxglove=f"127.0.0.1:{port}", truth=[])
    view = run.report["live_view"]
    assert view["addr"] == f"127.0.0.1:{port}"
    assert view["queued"] + view["dropped"] == len(run.states) == 500
    alone = antenna.Twin(quiet).run(0.5, truth=[])
    assert run.states.tobytes() == alone.states.tobytes()
    assert "live_view" not in alone.report


def test_a_live_view_address_that_is_not_one_is_refused(quiet: antenna.Config) -> None:
    with pytest.raises(antenna.InputError, match="ADDR:PORT"):
        antenna.Twin(quiet).run(0.1, foxglove="localhost:port")


def test_the_dashboard_layout_shows_only_topics_the_view_serves() -> None:
    layout = json.loads((Path(__file__).resolve().parents[1] / "foxglove" / "antenna-live.json").read_text())
    panels = layout["configById"]

    def leaves(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)
    assert {p.split("!")[0] for p in panels} >= {"3D", "Plot", "Log"}
    paths = [p["value"] for c in panels.values() for p in c.get("paths", [])]
    paths += [c[k] for c in panels.values() for k in ("topicToRender", "topicPath") if k in c]
    paths += [t for c in panels.values() for t in c.get("topics", {})]
    fields = {f[0] for f in antenna._engine.layouts()["AntennaState"]["fields"]}
    for path in paths:
        topic, _, field = path.partition(".")
        assert topic in TOPICS, path
        if topic == "/antenna/state" and field:
            assert field.split("[")[0] in fields, path
