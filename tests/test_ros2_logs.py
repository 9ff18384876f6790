"""The logs in ROS 2's conventions (issue 21): the ``ros2`` profile, every message decoded by
``mcap-ros2-support`` and the standard ones by the ``rosbags`` type store with the values
``read_log`` reads, the frames' rotation against an independent one, the 3D scene against the
states it was drawn from, the shipped message package equal to the schema the logs carry, a
rosbag2 bag read by ``rosbags``, and logs of the version before still read."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

import antenna
from antenna import exploration
from antenna.logs import STATE_TOPIC, _legacy_definition, read_log, state_message_definition

ROOT = Path(__file__).resolve().parents[1]
MSG = ROOT / "ros2" / "antenna_msgs" / "msg" / "AntennaState.msg"
TYPES = {
    STATE_TOPIC: "antenna_msgs/msg/AntennaState",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/antenna/wrench": "geometry_msgs/msg/WrenchStamped",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/antenna/scene": "foxglove_msgs/msg/SceneUpdate",
    "/rosout": "rcl_interfaces/msg/Log",
}
#: Topics with a message a tick: all but the latched frame, the scene and the events.
PER_TICK = [t for t in TYPES if t not in ("/tf_static", "/antenna/scene", "/rosout")]
#: One scene every 20 ms of log time (50 Hz), and one at the last tick.
SCENE_TICKS = 20


def _moving_run(**kwargs: object) -> antenna.Run:
    """Both motors moving, so that every angle and the frames' rotation change, and an
    operator's command (to the mode it is in) at tick 700, so that the log has an event."""
    config = antenna.Config()
    reference = antenna.joint_move([0.0, 0.0], [0.3, 0.2], 1.0, 1500, 0.05, config.tick_s)
    kwargs.setdefault("truth", [])
    twin = antenna.Twin(config)
    return twin.run(reference=reference, mode_switches=[(700, "complete")], **kwargs)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def log_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ros2") / "move.mcap"
    _moving_run(log=path)
    return path


def _messages(path: Path) -> dict[str, list[tuple[int, bytes, object]]]:
    """Every message by topic: its log time, its bytes and its mcap-ros2-support decoding."""
    decoder = DecoderFactory()
    out: dict[str, list[tuple[int, bytes, object]]] = {}
    with path.open("rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding != "cdr":
                continue
            assert schema is not None and schema.encoding == "ros2msg"
            decode = decoder.decoder_for(channel.message_encoding, schema)
            assert decode is not None
            out.setdefault(channel.topic, []).append((message.log_time, message.data, decode(message.data)))
    return out


def _rotation(theta1: float, theta2: float) -> np.ndarray:
    """The sensor frame in the base frame, from frames.rs's words: azimuth theta1 about Z, then
    the beam tilted up by theta2 (a turn about -Y')."""
    c1, s1, c2, s2 = np.cos(theta1), np.sin(theta1), np.cos(theta2), np.sin(theta2)
    about_z = np.array([[c1, -s1, 0], [s1, c1, 0], [0, 0, 1]])
    tilt_up = np.array([[c2, 0, -s2], [0, 1, 0], [s2, 0, c2]])
    return about_z @ tilt_up


def _quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_every_message_of_a_log_decodes_with_mcap_ros2_support_to_the_values_read_log_reads(
    log_path: Path,
) -> None:
    messages = _messages(log_path)
    assert set(messages) == set(TYPES)
    log = read_log(log_path)
    s = log.states
    n = len(s)
    assert n == 1500 and np.ptp(s["encoder_rad"][:, 0]) > 0.25 and np.ptp(s["encoder_rad"][:, 1]) > 0.15
    assert all(len(messages[t]) == n for t in PER_TICK)
    assert len(messages["/rosout"]) == len(log["/antenna/events"]["kind"])
    assert "command" in set(log["/antenna/events"]["kind"])
    times = log[STATE_TOPIC]["log_time_ns"]
    for topic in ("/joint_states", "/antenna/wrench", "/tf"):
        assert np.array_equal(log[topic]["log_time_ns"], times)
    for k, (t, _, m) in enumerate(messages[STATE_TOPIC]):
        assert m.header.frame_id == "base_link" and m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t
        assert m.tick == s["tick"][k] and list(m.encoder_rad) == list(s["encoder_rad"][k])
        assert list(m.detector_latched_tick) == list(s["detector_latched_tick"][k])
    for k, (t, _, m) in enumerate(messages["/joint_states"]):
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t == times[k]
        assert list(m.name) == ["azimuth", "attitude"]
        assert list(m.position) == list(s["encoder_rad"][k])
        assert list(m.effort) == list(s["voltage_v"][k])
        if k == 0:
            assert np.isnan(m.velocity).all()
        else:
            rate = (s["encoder_rad"][k] - s["encoder_rad"][k - 1]) / (s["time_s"][k] - s["time_s"][k - 1])
            assert np.allclose(m.velocity, rate, rtol=1e-12, atol=1e-12)
    for k, (_, _, m) in enumerate(messages["/antenna/wrench"]):
        assert m.header.frame_id == "sensor_link"
        f, q = m.wrench.force, m.wrench.torque
        assert [f.x, f.y, f.z] == list(s["force_n"][k]) and [q.x, q.y, q.z] == list(s["torque_nm"][k])
    for k, (_, _, m) in enumerate(messages["/tf"]):
        (tf,) = m.transforms
        assert (tf.header.frame_id, tf.child_frame_id) == ("base_link", "sensor_link")
        r = tf.transform.rotation
        assert abs(np.linalg.norm([r.x, r.y, r.z, r.w]) - 1) < 1e-12
        expected = _rotation(*s["encoder_rad"][k])
        assert np.allclose(_quaternion_matrix(r.x, r.y, r.z, r.w), expected, atol=1e-12)
        # The sensor's X' is the undeflected beam, pointing at the motor angles.
        beam = _quaternion_matrix(r.x, r.y, r.z, r.w)[:, 0]
        assert np.allclose([np.arctan2(beam[1], beam[0]), np.arcsin(beam[2])], s["encoder_rad"][k], atol=1e-12)
    ((_, _, static),) = messages["/tf_static"]
    (tf,) = static.transforms
    assert (tf.header.frame_id, tf.child_frame_id) == ("world", "base_link")
    r = tf.transform.rotation
    assert [r.x, r.y, r.z, r.w] == [0.0, 0.0, 0.0, 1.0]


def test_the_standard_messages_and_the_state_decode_in_the_rosbags_type_store(log_path: Path) -> None:
    store = get_typestore(Stores.ROS2_HUMBLE)
    # The state's type from the shipped package's file, as a ROS 2 build would have it.
    store.register(get_types_from_msg(MSG.read_text(), "antenna_msgs/msg/AntennaState"))
    messages = _messages(log_path)
    s = read_log(log_path).states
    for k, (_, data, _) in enumerate(messages["/joint_states"]):
        m = store.deserialize_cdr(data, TYPES["/joint_states"])
        assert list(m.name) == ["azimuth", "attitude"]
        assert np.array_equal(m.position, s["encoder_rad"][k]) and np.array_equal(m.effort, s["voltage_v"][k])
    for k, (_, data, _) in enumerate(messages["/antenna/wrench"]):
        m = store.deserialize_cdr(data, TYPES["/antenna/wrench"])
        assert [m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] == list(s["force_n"][k])
        assert [m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z] == list(s["torque_nm"][k])
    for k, (_, data, _) in enumerate(messages["/tf"]):
        (tf,) = store.deserialize_cdr(data, TYPES["/tf"]).transforms
        r = tf.transform.rotation
        assert np.allclose(_quaternion_matrix(r.x, r.y, r.z, r.w), _rotation(*s["encoder_rad"][k]), atol=1e-12)
    for k, (_, data, _) in enumerate(messages[STATE_TOPIC]):
        m = store.deserialize_cdr(data, TYPES[STATE_TOPIC])
        assert m.header.frame_id == "base_link"
        assert m.tick == s["tick"][k] and np.array_equal(m.tip_position_m, s["tip_position_m"][k], equal_nan=True)
        assert m.task_phase == s["task_phase"][k]
    # The codes, as the message's constants.
    state_type = store.types[TYPES[STATE_TOPIC]]
    assert (state_type.PHASE_PRESS, state_type.CONTROL_MODE_COMPLETE, state_type.SAFETY_PANIC) == (5, 1, 8)


def test_the_shipped_message_file_is_the_schema_the_logs_carry(log_path: Path) -> None:
    shipped = MSG.read_text()
    with log_path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    (channel,) = [c for c in summary.channels.values() if c.topic == STATE_TOPIC]
    schema = summary.schemas[channel.schema_id]
    text = schema.data.decode()
    assert schema.name == "antenna_msgs/msg/AntennaState" and text == state_message_definition()
    main, _, dependencies = text.partition("\n" + "=" * 80 + "\nMSG: std_msgs/Header\n")
    assert main == shipped
    assert dependencies.startswith("builtin_interfaces/Time stamp\nstring frame_id\n")
    assert "std_msgs/Header header\nuint32 version\n" in shipped
    assert "uint32 CONTROL_MODE_COMPLETE=1\n" in shipped and "uint32 PHASE_PRESS=5\n" in shipped
    package = (MSG.parent.parent / "CMakeLists.txt").read_text()
    assert "rosidl_generate_interfaces" in package and '"msg/AntennaState.msg"' in package


def test_a_run_written_as_a_bag_is_read_by_rosbags_as_a_rosbag2_bag(tmp_path: Path) -> None:
    bag = tmp_path / "move_bag"
    run = _moving_run(bag=bag)
    n = len(run.states)
    assert (bag / "metadata.yaml").is_file() and (bag / "move_bag_0.mcap").is_file()
    store = get_typestore(Stores.ROS2_HUMBLE)
    with Reader(bag) as reader:
        found = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        scenes = -(-n // SCENE_TICKS) + (1 if (n - 1) % SCENE_TICKS else 0)
        events = found["/rosout"][1]
        counts = {"/tf_static": 1, "/antenna/scene": scenes, "/rosout": events}
        assert found == {t: (ty, counts.get(t, n)) for t, ty in TYPES.items()}
        assert reader.message_count == 4 * n + 1 + scenes + events
        # The bag's events are its /rosout lines: among them the operator's command.
        rosout = [c for c in reader.connections if c.topic == "/rosout"]
        lines = [
            (t, store.deserialize_cdr(d, "rcl_interfaces/msg/Log")) for _, t, d in reader.messages(connections=rosout)
        ]
        assert len(lines) == events >= 1
        (command,) = [m for _, m in lines if m.msg.startswith("command: ")]
        assert command.name == "antenna" and command.level == 20
        assert all(t == m.stamp.sec * 10**9 + m.stamp.nanosec for t, m in lines)
        latched = next(c for c in reader.connections if c.topic == "/tf_static")
        assert latched.ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"  # type: ignore[union-attr]
        joints = [c for c in reader.connections if c.topic == "/joint_states"]
        k = 0
        for connection, _, data in reader.messages(connections=joints):
            m = store.deserialize_cdr(data, connection.msgtype)
            assert np.array_equal(m.position, run.states["encoder_rad"][k])
            k += 1
        assert k == n
        first = run.states["time_s"][0]
        assert reader.duration - 1 == round((run.states["time_s"][-1] - first) * 1e9)
    # The bag's MCAP file is an antenna log too: its states read back, bit for bit.
    log = read_log(bag / "move_bag_0.mcap")
    assert log.states.tobytes() == run.states.tobytes() and "/antenna/events" not in log


def test_a_log_of_the_version_before_without_headers_is_still_read(tmp_path: Path) -> None:
    run = _moving_run()
    path = tmp_path / "version-1.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start(profile="", library="antenna (version 1 logs)")
        schema = w.register_schema("antenna_msgs/msg/AntennaState", "ros2msg", _legacy_definition().encode())
        channel = w.register_channel(STATE_TOPIC, "cdr", schema)
        for k, row in enumerate(run.states):
            w.add_message(channel, log_time=k, data=b"\x00\x01\x00\x00" + row.tobytes(), publish_time=k)
        w.finish()  # type: ignore[no-untyped-call]
    assert read_log(path).states.tobytes() == run.states.tobytes()
    info = antenna._engine.describe_log(path)
    assert f"{len(run.states)} messages" in info


@pytest.fixture(scope="module")
def tapping_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, antenna.Config]:
    """A fast exploration of the slotted cylinder: taps, so contacts, in the log."""
    path = tmp_path_factory.mktemp("scene") / "taps.mcap"
    exploration.explore("20mm", "complete", seed=0, log=path, protocol="fast")
    return path, exploration.config_for("20mm", "complete", seed=0, protocol="fast")


def _scene_store(schema_text: str) -> object:
    """A rosbags type store that knows ``foxglove_msgs`` from the log's own schema (no ROS 2
    here to install the package), for a second, independent CDR decoder."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    main, *dependencies = schema_text.split("\n" + "=" * 80 + "\nMSG: ")
    types = dict(get_types_from_msg(main, "foxglove_msgs/msg/SceneUpdate"))
    for part in dependencies:
        name, _, definition = part.partition("\n")
        package, _, kind = name.partition("/")
        full = f"{package}/msg/{kind}"
        if full not in store.types:
            types.update(get_types_from_msg(definition, full))
    store.register(types)
    return store


def test_the_scene_draws_the_beam_the_contacts_and_the_object_of_the_states_it_is_stamped_with(
    tapping_log: tuple[Path, antenna.Config],
) -> None:
    path, config = tapping_log
    log = read_log(path)
    s = log.states
    by_tick = {int(t): k for k, t in enumerate(s["tick"])}
    times = log[STATE_TOPIC]["log_time_ns"]
    scenes = _messages(path)["/antenna/scene"]
    n = len(s)
    assert len(scenes) == -(-n // SCENE_TICKS) + (1 if (n - 1) % SCENE_TICKS else 0)
    assert np.array_equal(log["/antenna/scene"]["log_time_ns"], [t for t, _, _ in scenes])
    length = config.to_dict()["beam"]["length_m"]
    # The twin's object (explore places it), as the log's configuration records it.
    (slotted,) = log.config.to_dict()["objects"]
    assert slotted["kind"] == "slotted_cylinder" and slotted["radius_m"] == exploration.CYLINDER_RADIUS_M
    contacts = 0
    for t, _, m in scenes:
        entities = {e.id: e for e in m.entities}
        # The twin tells its true beam: the scene draws it after the rest.
        assert list(entities) == ["beam", "observed_tip", "contact", "objects", "true_beam"]
        assert all(e.frame_id == "world" and e.timestamp.sec * 10**9 + e.timestamp.nanosec == t for e in m.entities)
        meta = {kv.key: kv.value for kv in entities["beam"].metadata}
        k = by_tick[int(meta["tick"])]
        assert times[k] == t and int(meta["wake_ns"]) == s["wake_ns"][k]
        (strip,) = entities["beam"].lines
        points = np.array([[p.x, p.y, p.z] for p in strip.points])
        assert strip.type == 0 and points.shape == (21, 3)
        assert np.allclose(points[0], 0.0, atol=1e-12)
        assert np.allclose(points[-1], s["tip_position_m"][k], atol=1e-9)
        # Eq. (19) keeps the beam's arc length: the strip's chords are one beam long.
        assert np.linalg.norm(np.diff(points, axis=0), axis=1).sum() == pytest.approx(length, rel=1e-3)
        (tip,) = entities["observed_tip"].spheres
        assert [tip.pose.position.x, tip.pose.position.y, tip.pose.position.z] == list(s["observed_tip_position_m"][k])
        contact = entities["contact"]
        # A contact is drawn once the engine has located it (its point is NaN until then).
        if s["contact_state"][k] == 0 or not np.isfinite(s["contact_point_m"][k]).all():
            assert not contact.arrows and not contact.spheres
        else:
            contacts += 1
            (arrow,) = contact.arrows
            p, q = arrow.pose.position, arrow.pose.orientation
            assert [p.x, p.y, p.z] == list(s["contact_point_m"][k])
            # The arrow (its X) along the sensor's force turned into the world frame.
            force = _rotation(*s["encoder_rad"][k]) @ s["force_n"][k]
            along = _quaternion_matrix(q.x, q.y, q.z, q.w)[:, 0]
            assert np.allclose(along, force / np.linalg.norm(force), atol=1e-9)
            assert arrow.shaft_length == pytest.approx(min(0.1 * np.linalg.norm(force), 0.3), rel=1e-12)
        # The slotted cylinder: three coaxial cylinders, the slot's one narrower by its depth.
        drawn = entities["objects"].cylinders
        assert [c.size.x for c in drawn] == pytest.approx(
            [2 * slotted["radius_m"], 2 * (slotted["radius_m"] - slotted["slot_depth_m"]), 2 * slotted["radius_m"]]
        )
        assert sum(c.size.z for c in drawn) == pytest.approx(slotted["length_m"])
    assert contacts >= 3, "the taps are drawn"
    # The last scene is the run's last tick.
    last = {kv.key: kv.value for kv in scenes[-1][2].entities[0].metadata}
    assert int(last["tick"]) == s["tick"][-1]


def test_the_scene_decodes_in_the_rosbags_type_store_as_mcap_ros2_support_decodes_it(
    tapping_log: tuple[Path, antenna.Config],
) -> None:
    path, _ = tapping_log
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    (channel,) = [c for c in summary.channels.values() if c.topic == "/antenna/scene"]
    schema = summary.schemas[channel.schema_id]
    assert schema.name == "foxglove_msgs/msg/SceneUpdate"
    store: Any = _scene_store(schema.data.decode())
    scenes = _messages(path)["/antenna/scene"]
    for _, data, expected in scenes[:: max(1, len(scenes) // 40)]:
        m = store.deserialize_cdr(data, "foxglove_msgs/msg/SceneUpdate")
        assert [e.id for e in m.entities] == [e.id for e in expected.entities]
        beam, want = m.entities[0].lines[0], expected.entities[0].lines[0]
        assert [(p.x, p.y, p.z) for p in beam.points] == [(p.x, p.y, p.z) for p in want.points]
        assert len(m.entities[3].cylinders) == 3
        assert [(a.shaft_length, a.pose.position.x) for a in m.entities[2].arrows] == [
            (a.shaft_length, a.pose.position.x) for a in expected.entities[2].arrows
        ]


def test_the_events_are_ros_log_lines_on_rosout_decoded_alike_by_both_decoders(
    tapping_log: tuple[Path, antenna.Config],
) -> None:
    path, _ = tapping_log
    log = read_log(path)
    events = log["/antenna/events"]
    assert {"phase", "contact", "tap"} <= set(events["kind"])
    lines = _messages(path)["/rosout"]
    store = get_typestore(Stores.ROS2_HUMBLE)
    assert len(lines) == len(events["kind"])
    levels = {"phase": 10, "tap": 20, "contact": 20}
    for k, (t, data, m) in enumerate(lines):
        expected = f"{events['kind'][k]}: {events['detail'][k]}"
        assert (m.msg, m.name, t) == (expected, "antenna", events["log_time_ns"][k])
        assert m.stamp.sec * 10**9 + m.stamp.nanosec == t
        assert m.level == levels.get(events["kind"][k], m.level)
        other = store.deserialize_cdr(data, "rcl_interfaces/msg/Log")
        assert (other.msg, other.level, other.name) == (m.msg, m.level, m.name)
    # read_log decodes them too (a bag has no other events).
    rosout = log["/rosout"]
    assert list(rosout["msg"]) == [m.msg for _, _, m in lines]
    assert list(rosout["level"]) == [m.level for _, _, m in lines]


@pytest.fixture(scope="module")
def truth_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, antenna.Run, float]:
    """The moving run with its true tip recorded beside the log."""
    path = tmp_path_factory.mktemp("truth") / "move.mcap"
    length = antenna.Config().to_dict()["beam"]["length_m"]
    run = _moving_run(log=path, points=[length])
    return path, run, length


def test_the_scene_of_a_twin_draws_its_true_beam_at_the_instant_of_each_state(
    truth_log: tuple[Path, antenna.Run, float],
) -> None:
    path, run, length = truth_log
    s = read_log(path).states
    assert s.tobytes() == run.states.tobytes()
    assert run.truth is not None
    true_tip = run.truth["point_positions_m"][:, 0, :]
    by_tick = {int(t): k for k, t in enumerate(s["tick"])}
    gaps = []
    for _, _, m in _messages(path)["/antenna/scene"]:
        entities = {e.id: e for e in m.entities}
        k = by_tick[int({kv.key: kv.value for kv in entities["beam"].metadata}["tick"])]
        (strip,) = entities["true_beam"].lines
        points = np.array([[p.x, p.y, p.z] for p in strip.points])
        assert points.shape == (21, 3)
        # The base is clamped at the origin; the tip is the twin's own at that tick, bit for bit.
        assert np.array_equal(points[0], [0.0, 0.0, 0.0])
        assert np.array_equal(points[-1], true_tip[k])
        (estimated,) = entities["beam"].lines
        gaps.append(
            np.linalg.norm(
                np.array([estimated.points[-1].x, estimated.points[-1].y, estimated.points[-1].z]) - points[-1]
            )
        )
    # Two beams, not one drawn twice: eq. (19) reads the deflection from the sensor's torque, the
    # twin integrates it; in this move they agree to a small part of the tip's travel.
    travel = np.linalg.norm(true_tip[-1] - true_tip[0])
    assert 0.0 < np.median(gaps) and max(gaps) < 0.05 * travel
