"""The state and the commands over iceoryx2 between the Rust engine and Python."""

from __future__ import annotations

import ctypes
import json
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

import antenna
from antenna import ipc, live


def test_the_ctypes_structures_match_the_rust_layouts() -> None:
    ipc.check_layouts()
    rust = antenna._engine.layouts()["AntennaState"]
    assert rust["size"] == ctypes.sizeof(ipc.AntennaState) == 568
    assert rust["type_name"] == "antenna::AntennaState"


def test_a_structure_with_a_moved_field_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    fields = list(ipc.AntennaState._fields_)
    fields[2], fields[3] = fields[3], fields[2]  # tick and sequence swapped: same size

    class Swapped(ctypes.Structure):
        _fields_ = fields

        @staticmethod
        def type_name() -> str:
            return "antenna::AntennaState"

    Swapped.__name__ = "AntennaState"
    monkeypatch.setattr(ipc, "AntennaState", Swapped)
    with pytest.raises(ipc.LayoutMismatch, match="field"):
        ipc.check_layouts()


def _engine(binary: Path, prefix: str, seconds: float, *extra: str) -> subprocess.Popen[bytes]:
    """The engine on the twin in real time. These tests are about the state and the commands,
    not this machine's timing: overruns on a loaded machine must not cut the run (the cut
    itself is tested on a simulated clock)."""
    config = Path(tempfile.mkdtemp()) / "loose.toml"
    config.write_text("[runtime]\nmax_overruns = 1000000000\nstuck_tick_s = 60.0\n")
    return subprocess.Popen(
        [str(binary), "run", "--duration", str(seconds), "--prefix", prefix, "--config", str(config), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def test_rust_publishes_and_python_receives_every_tick_for_ten_seconds(antenna_binary: Path, prefix: str) -> None:
    engine = _engine(antenna_binary, prefix, 10.5)
    states = []
    with ipc.StateSubscriber.open(prefix, buffer=4096, wait_s=20) as sub:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            got = sub.drain()  # raises on a torn sample or another version
            states += got
            if not got:
                if states and not sub.publisher_connected():
                    break
                time.sleep(0.002)
        meta = sub.meta()
        lost = sub.lost
    engine.wait(timeout=30)
    assert engine.returncode == 0, engine.stderr.read() if engine.stderr else ""
    sequences = [s.sequence for s in states]
    # 10 s at 1 kHz, from whenever the subscription began (within the first half second).
    assert len(states) >= 10_000
    assert sequences == list(range(sequences[0], sequences[0] + len(states)))
    assert lost == 0
    assert states[-1].sequence == 10_499
    assert all(s.tick == s.sequence and s.version == ipc.STATE_VERSION for s in states)
    times = [s.time_s for s in states]
    assert all(b > a for a, b in zip(times, times[1:], strict=False))
    assert meta is not None and meta["backend"] == "twin" and "[beam]" in meta["config_toml"]
    # The readout shows what the engine does.
    line = live.readout(states[-1])
    assert f"tick {states[-1].tick:>8}" in line and "complete" in line


def test_a_subscriber_of_another_layout_is_refused(antenna_binary: Path, prefix: str) -> None:
    import iceoryx2 as iox2  # type: ignore[import-untyped]

    engine = _engine(antenna_binary, prefix, 3)
    try:
        with ipc.StateSubscriber.open(prefix, wait_s=20):
            pass

        class Shorter(ctypes.Structure):
            _fields_ = [("version", ctypes.c_uint32), ("tick", ctypes.c_uint64)]

            @staticmethod
            def type_name() -> str:
                return "antenna::AntennaState"

        node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
        with pytest.raises(iox2.PublishSubscribeOpenError, match="Incompatible"):
            node.service_builder(iox2.ServiceName.new(f"{prefix}/state")).publish_subscribe(Shorter).open()
    finally:
        engine.wait(timeout=30)


def test_sixteen_subscribers_attach_and_the_next_is_told_the_service_and_its_limit(
    antenna_binary: Path, prefix: str
) -> None:
    engine = _engine(antenna_binary, prefix, 10)
    try:
        subscribers = [ipc.StateSubscriber.open(prefix, wait_s=20) for _ in range(ipc.MAX_SUBSCRIBERS)]
        with pytest.raises(antenna.IpcError, match=f"{prefix}/state.*16 subscribers"):
            ipc.StateSubscriber.open(prefix)
        subscribers.pop().close()
        ipc.StateSubscriber.open(prefix).close()
        for s in subscribers:
            s.close()
    finally:
        engine.terminate()
        engine.wait(timeout=30)


def test_commands_are_validated_in_the_tick_answered_and_replayed(
    antenna_binary: Path, prefix: str, tmp_path: Path
) -> None:
    log, stats = tmp_path / "commands.mcap", tmp_path / "stats.json"
    engine = _engine(antenna_binary, prefix, 20, "--record", str(log), "--stats-json", str(stats))
    with (
        ipc.StateSubscriber.open(prefix, buffer=4096, wait_s=20) as sub,
        ipc.CommandClient.open(prefix, wait_s=20) as c,
    ):
        with pytest.raises(ipc.CommandError) as refused:
            c.set_target(2.0, 0.0, 1.0, timeout_s=10)
        assert refused.value.code == 13 and "travel limits" in refused.value.reason
        with pytest.raises(ipc.CommandError, match="too fast"):
            c.set_target(0.5, 0.0, 0.1, timeout_s=10)
        unknown = c.send(ipc.AntennaCommand(kind=99), timeout_s=10)
        assert not unknown.accepted and unknown.code == 2 and unknown.reason_text() == "unknown command kind"
        accepted = c.set_target(0.2, 0.05, 0.8, timeout_s=10)
        assert accepted.accepted and accepted.tick > 0
        time.sleep(1.5)
        last = sub.drain()[-1]
        assert abs(last.reference_rad[0] - 0.2) < 1e-12 and abs(last.encoder_rad[0] - 0.2) < 0.01
        assert last.commands == 4
        c.set_mode("motor_only", timeout_s=10)
        time.sleep(0.2)
        assert sub.drain()[-1].control_mode == 0
        c.stop_motors(timeout_s=10)
    engine.wait(timeout=30)
    report = json.loads(stats.read_text())
    assert report["operator_stop"] is True and report["motors_stopped"] is True
    assert report["recording"]["lost_samples"] == 0
    # The recording replays exactly: each state carries the command it followed.
    replayed = antenna._engine.replay_log(log)
    assert replayed["mismatched_ticks"] == 0, replayed
    assert replayed["ticks"] == replayed["recorded_ticks"] == report["ticks"]


def test_the_live_plot_draws_the_history() -> None:
    import matplotlib

    matplotlib.use("Agg")
    history = live.LiveHistory(seconds=1.0)
    for k in range(1500):
        s = ipc.AntennaState(tick=k, time_s=k * 1e-3)
        s.tip_angles_rad[0] = 0.001 * k
        history.add(s)
    arrays = history.arrays()
    assert len(arrays["time_s"]) == 1000 and arrays["time_s"][0] == pytest.approx(0.5)
    plot = live.LivePlot()
    plot.update(history)
    x, y = plot.tip_lines[0].get_data()
    assert len(x) == 1000 and y[-1] == pytest.approx(57.2958 * 1.499, rel=1e-4)
