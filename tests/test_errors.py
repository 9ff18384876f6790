"""One exception tree under ``antenna.AntennaError``: a bad input at each public entry raises its
class, each class also the built-in a Python user would catch, and every class is raised by
something (the walk at the end)."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

import antenna
from antenna import ipc, logs

# Each class of the engine's tree and the built-in it also is.
TREE = {
    antenna.ConfigError: ValueError,
    antenna.InputError: ValueError,
    antenna.TooLargeError: MemoryError,
    antenna.TwinStopped: RuntimeError,
    antenna.LogError: ValueError,
    antenna.StorageError: OSError,
    antenna.IpcError: RuntimeError,
}


def test_each_class_is_an_antenna_error_and_its_builtin() -> None:
    for cls, builtin in TREE.items():
        assert issubclass(cls, antenna.AntennaError) and issubclass(cls, builtin), cls
        assert cls.__module__ == "antenna._engine"
        # Raised errors pickle (a sweep's workers send them back).
        again = pickle.loads(pickle.dumps(cls("why")))
        assert type(again) is cls and str(again) == "why"
    assert issubclass(antenna.TooLargeError, antenna.InputError)
    for cls in (ipc.LayoutMismatch, ipc.CommandError, ipc.EngineNotFound):
        assert issubclass(cls, antenna.AntennaError), cls
    assert issubclass(ipc.EngineNotFound, antenna.IpcError) and issubclass(ipc.EngineNotFound, TimeoutError)


def test_configurations_refused_name_their_key() -> None:
    with pytest.raises(antenna.ConfigError, match=r"beam\.length_m") as e:
        antenna.Config.from_dict({"beam": {"length_m": -1.0}})
    assert e.value.key == "beam.length_m"
    with pytest.raises(antenna.ConfigError, match="lenght_m"):
        antenna.Config().updated({"beam": {"lenght_m": 1.0}})
    with pytest.raises(antenna.ConfigError, match="finite"):
        antenna.Config.from_dict({"beam": {"length_m": float("nan")}})
    with pytest.raises(antenna.ConfigError):
        antenna.Config.from_toml("[beam\nlength_m = ")
    with pytest.raises(antenna.ConfigError, match=r"exploration\.max_deflection"):
        antenna.Engine(antenna.Config().updated({"exploration": {"max_deflection": 0.9}}))
    with pytest.raises(antenna.ConfigError, match="normal"):
        antenna.Twin().add_object(antenna.objects.plane([0, 0, 0], [0, 0, 0]))


def test_bad_arguments_are_input_errors() -> None:
    twin = antenna.Twin()
    with pytest.raises(antenna.InputError, match="shape"):
        twin.run(reference=np.zeros((10, 2, 2)))
    with pytest.raises(antenna.InputError, match="seconds"):
        twin.run(float("nan"))
    with pytest.raises(antenna.InputError, match="seconds"):
        twin.run(1e9)
    with pytest.raises(antenna.InputError, match="unknown signal"):
        twin.run(0.01, truth=["tip"])
    with pytest.raises(antenna.InputError, match="finite"):
        twin.run(0.01, points=[0.5, float("inf")])
    with pytest.raises(antenna.InputError, match="GiB"):
        twin.run(80_000.0)
    assert twin.tick == 0, "a refused run runs nothing"
    with pytest.raises(antenna.InputError, match="row 2 of the batch"):
        twin.run_voltages(np.array([[0.0, 0.0], [0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(antenna.InputError, match="plane"):
        twin.apply_impulse(3, 0.5, 1e-3)
    with pytest.raises(antenna.InputError, match="must be positive"):
        antenna.point_to_point(0.0, 1.0, -1.0, [0.0])
    with pytest.raises(antenna.InputError, match="mode"):
        antenna.Controller().mode = "fast"
    with pytest.raises(antenna.InputError, match="order"):
        antenna.design_eq7(3.0, 60.0, 10.0)
    with pytest.raises(antenna.InputError, match="shape"):
        antenna.coupling_torques(np.zeros((4, 2)))
    # Six numbers are two torques only when they come as two rows of three.
    for shape in ((3, 2), (2, 3, 1), (6,)):
        with pytest.raises(antenna.InputError, match=r"shape \(n, 3\) or \(3,\)"):
            antenna.coupling_torques(np.zeros(shape))
    with pytest.raises(antenna.InputError):
        antenna.world_to_rotated(np.zeros((3, 2)), np.zeros((2, 3)))


def test_a_twin_that_leaves_its_model_stops() -> None:
    twin = antenna.Twin(antenna.Config().updated({"simulation": {"gravity_m_s2": 0.0}}))
    q = twin.tip_load_deflection(0, 0.7)
    with pytest.raises(antenna.TwinStopped, match="linear beam model"):
        twin.set_deflection(0, q, np.zeros_like(q))
    with pytest.raises(antenna.TwinStopped) as stopped:
        twin.run_voltages(np.zeros((3, 2)))
    assert stopped.value.recording is not None and stopped.value.run is None


def test_logs_that_cannot_be_read_or_replayed_are_log_errors(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(antenna.LogError):
        logs.read_log(junk)
    with pytest.raises(antenna.LogError):
        antenna.describe_log(junk)
    with pytest.raises(antenna.LogError):
        antenna.replay_log(junk)
    with pytest.raises(antenna.StorageError):
        antenna.recover_log(tmp_path / "absent.mcap", tmp_path / "out.mcap")


def test_files_that_cannot_be_read_or_written_are_storage_errors(tmp_path: Path) -> None:
    with pytest.raises(antenna.StorageError, match="absent.toml"):
        antenna.Config.load(tmp_path / "absent.toml")
    with pytest.raises(antenna.StorageError, match="not a regular file"):
        antenna.Config.load("/dev/zero")
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    with pytest.raises(antenna.StorageError):
        antenna.Twin().run(0.01, log=blocker / "under-a-file.mcap")


def test_services_that_cannot_be_made_are_ipc_errors() -> None:
    with pytest.raises(antenna.IpcError, match="prefix"):
        antenna.Twin().run(0.01, prefix="two words")


def _subclasses(cls: type[BaseException]) -> set[type[BaseException]]:
    out = set()
    for sub in cls.__subclasses__():
        out |= {sub} | _subclasses(sub)
    return out


def test_every_class_of_the_tree_is_raised_by_some_bad_input(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"junk")
    gravity_off = antenna.Config().updated({"simulation": {"gravity_m_s2": 0.0}})

    def stop_the_twin() -> None:
        twin = antenna.Twin(gravity_off)
        q = twin.tip_load_deflection(0, 0.7)
        twin.set_deflection(0, q, np.zeros_like(q))

    triggers = {
        antenna.ConfigError: lambda: antenna.Config.from_dict({"motors": {"azimuth": {"gear_ratio": 0}}}),
        antenna.InputError: lambda: antenna.Twin().run(reference=np.zeros((5, 1, 3))),
        antenna.TooLargeError: lambda: antenna.frequency_grid(1.0, 10.0, 10**12),
        antenna.TwinStopped: stop_the_twin,
        antenna.LogError: lambda: antenna.describe_log(junk),
        antenna.StorageError: lambda: antenna.Config.load(tmp_path / "absent.toml"),
        antenna.IpcError: lambda: antenna.Twin().run(0.01, prefix=""),
    }
    # Every class the engine defines under AntennaError has a trigger here, and raises it.
    assert {c for c in _subclasses(antenna.AntennaError) if c.__module__ == "antenna._engine"} == set(triggers)
    for cls, trigger in triggers.items():
        with pytest.raises(cls) as raised:
            trigger()
        assert type(raised.value) is cls and isinstance(raised.value, antenna.AntennaError)
