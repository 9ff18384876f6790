from __future__ import annotations

import threading

import numpy as np
import pytest

import antenna
from antenna import objects

from conftest import smooth_move


def test_signals_come_back_as_numpy_arrays(quiet: antenna.Config) -> None:
    twin = antenna.Twin(quiet)
    rec = twin.run_voltages(np.zeros((50, 2)), points=np.array([0.49, 0.98]))
    assert rec["torque_nm"].shape == (50, 3) and rec["torque_nm"].dtype == np.float64
    assert rec["encoder_rad"].shape == (50, 2)
    assert rec["limit_switches"].shape == (50, 4) and rec["limit_switches"].dtype == np.bool_
    assert rec["tick"].tolist() == list(range(1, 51))
    assert rec["point_positions_m"].shape == (50, 2, 3)
    # The recorded tip equals the point at arc length l.
    np.testing.assert_allclose(rec["point_positions_m"][:, 1, :], rec["tip_position_m"], atol=1e-9)
    assert twin.tick == 50 and twin.time_s == pytest.approx(0.05)


def test_a_run_keeps_the_signals_named_with_the_same_bits(quiet: antenna.Config) -> None:
    twin = antenna.Twin(quiet)
    motion = smooth_move(twin, (0.4, 0.3), 0.4, 0.6)
    full = twin.run_prescribed(*motion, points=np.array([0.49]))
    twin.reset()
    names = ["force_n", "tip_angles_rad", "contact_active", "tick"]
    # Strided (non-contiguous) inputs are copied, contiguous ones borrowed: the same run.
    strided = tuple(np.repeat(m, 2, axis=0)[::2] for m in motion)
    assert not strided[0].flags.c_contiguous
    some = twin.run_prescribed(*strided, points=np.array([0.49]), signals=names)
    assert set(some) == {*names, "point_arc_lengths_m", "point_positions_m"}
    for name in [*names, "point_positions_m"]:
        assert some[name].shape == full[name].shape and some[name].dtype == full[name].dtype
        np.testing.assert_array_equal(some[name], full[name])
    # A sweep can keep nothing and read the final state.
    twin.reset()
    assert twin.run_prescribed(*motion, signals=[]).keys() == {"point_arc_lengths_m", "point_positions_m"}
    assert twin.tick == len(motion[0])
    with pytest.raises(antenna.InputError, match="'tip_angle'.*tip_angles_rad"):
        twin.run_voltages(np.zeros((3, 2)), signals=["tip_angle"])
    with pytest.raises(TypeError):
        twin.run_voltages(np.zeros((3, 2)), signals="force_n")


def test_gravity_sag_matches_beam_theory(quiet: antenna.Config) -> None:
    twin = antenna.Twin(quiet)
    beam = quiet.to_dict()["beam"]
    q = beam["density_kg_per_m"] * 9.81
    ei = beam["young_modulus_pa"] * beam["second_moment_m4"]
    tip = twin.run_voltages(np.zeros((1, 2)))["tip_deflection_m"][0, 1]
    assert tip == pytest.approx(-q * beam["length_m"] ** 4 / (8 * ei), rel=5e-3)


def test_bad_input_is_refused(quiet: antenna.Config) -> None:
    twin = antenna.Twin(quiet)
    with pytest.raises(antenna.InputError, match="shape"):
        twin.run_voltages(np.zeros((10, 3)))
    bad = np.zeros((10, 2))
    bad[4, 1] = np.nan
    with pytest.raises(antenna.InputError, match="row 4 of the batch: voltage 1 is not finite") as failed:
        twin.run_voltages(bad)
    # Nothing run before the bad tick is lost.
    assert failed.value.recording["tick"].tolist() == [1, 2, 3, 4]
    with pytest.raises(antenna.InputError, match="rate"):
        twin.run_prescribed(np.zeros((5, 2)), rate=np.zeros((4, 2)))
    with pytest.raises(antenna.ConfigError, match="normal"):
        twin.add_object(objects.plane([0, 0, 0], [0, 0, 0]))
    with pytest.raises(antenna.ConfigError):
        twin.add_object({"kind": "cylinder", "radius_m": 1.0})
    with pytest.raises(antenna.InputError, match="plane must be 0 .azimuth. or 1 .attitude., got 7"):
        twin.tip_load_deflection(7, 0.01)
    with pytest.raises(antenna.InputError, match="finite"):
        twin.point_position(float("nan"))
    with pytest.raises(antenna.InputError, match="finite"):
        twin.run_voltages(np.zeros((3, 2)), points=np.array([0.5, np.inf]))


def test_a_state_beyond_the_linear_model_stops_the_twin(quiet: antenna.Config) -> None:
    twin = antenna.Twin(quiet.updated({"simulation": {"gravity_m_s2": 0.0}}))
    q = twin.tip_load_deflection(0, 0.7)  # about 1.7 m of tip deflection
    with pytest.raises(antenna.TwinStopped, match="linear beam model"):
        twin.set_deflection(0, q, np.zeros_like(q))
    with pytest.raises(antenna.TwinStopped) as stopped:
        twin.run_voltages(np.zeros((10, 2)))
    assert len(stopped.value.recording["tick"]) == 0
    twin.reset()
    assert len(twin.run_voltages(np.zeros((10, 2)))["tick"]) == 10


def test_same_seed_same_run_other_seed_other_noise() -> None:
    def run(seed: int) -> np.ndarray:
        c = antenna.Config().updated({"sensors": {"force_torque": {"seed": seed}}})
        twin = antenna.Twin(c)
        return twin.run_voltages(np.full((300, 2), 0.7))["torque_nm"]

    assert np.array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_prescribed_move_reaches_its_target_and_shakes_the_beam(quiet: antenna.Config) -> None:
    twin = antenna.Twin(quiet)
    theta, rate, accel = smooth_move(twin, (np.pi / 4, 0.0), 1.2, 2.0)
    rec = twin.run_prescribed(theta, rate, accel)
    assert rec["theta_rad"][-1, 0] == pytest.approx(np.pi / 4)
    assert np.abs(rec["tip_deflection_m"][:, 0]).max() > 0.01
    # Without the angles' derivatives the engine takes central differences: the beam's response
    # matches the analytic run to a small fraction of its deflection.
    twin.reset()
    rec2 = twin.run_prescribed(theta)
    error = np.abs(rec2["tip_deflection_m"][:, 0] - rec["tip_deflection_m"][:, 0]).max()
    assert error < 0.01 * np.abs(rec["tip_deflection_m"][:, 0]).max()


def test_slotted_cylinder_is_touched_deeper_at_the_slot(quiet: antenna.Config) -> None:
    """Sweep the beam horizontally into the slotted cylinder of Fig. 10b, once level with its side
    and once level with its slot: at the slot the surface is `depth` further away."""
    beam = quiet.to_dict()["beam"]
    ei = beam["young_modulus_pa"] * beam["second_moment_m4"]
    q, length, s = beam["density_kg_per_m"] * 9.81, beam["length_m"], 0.8
    sag = q * s**2 * (6 * length**2 - 4 * length * s + s**2) / (24 * ei)
    depth, axis_angle = 0.01, 0.3
    first_touch = {}
    # Slot centre 62 mm above the base: level with the beam, or 3 cm above it.
    for name, slot_above_beam in (("slot", 0.0), ("side", 0.03)):
        base_z = -sag + slot_above_beam - 0.062
        twin = antenna.Twin(quiet)
        centre = [s * np.cos(axis_angle), s * np.sin(axis_angle), base_z]
        twin.add_object(objects.slotted_cylinder(centre, slot_depth_m=depth))
        theta, rate, accel = smooth_move(twin, (0.6, 0.0), 2.0, 2.0)
        rec = twin.run_prescribed(theta, rate, accel)
        hit = np.flatnonzero(rec["contact_active"])
        assert hit.size > 0, name
        first_touch[name] = rec["theta_rad"][hit[0], 0]
        assert abs(rec["contact_point_m"][hit[0], 2] + sag) < 5e-3
    # The beam must turn about depth / s further to reach the slot's floor.
    assert first_touch["slot"] - first_touch["side"] > 0.5 * depth / s


def test_long_runs_release_the_gil(quiet: antenna.Config) -> None:
    """While one thread runs the engine, another keeps running Python."""
    import sys
    import time

    def spin(seconds: float) -> int:
        count, end = 0, time.perf_counter() + seconds
        while time.perf_counter() < end:
            count += 1
        return count

    # What the main thread could do in one GIL switch interval, if the run held the GIL.
    per_interval = spin(sys.getswitchinterval())
    twin = antenna.Twin(quiet)
    started, done = threading.Event(), threading.Event()
    counter = 0

    def work() -> None:
        started.set()
        twin.run_voltages(np.zeros((100_000, 2)))
        done.set()

    thread = threading.Thread(target=work)
    thread.start()
    started.wait()
    while not done.is_set():
        counter += 1
        time.perf_counter()
    thread.join()
    assert counter > 20 * per_interval, f"{counter} iterations while the engine ran, {per_interval} per interval"


def test_modal_plant_is_much_lighter_but_agrees_on_slow_moves(quiet: antenna.Config) -> None:
    fem = antenna.Twin(quiet)
    modal = antenna.Twin(quiet.updated({"simulation": {"plant": "modal"}}))
    assert modal.dofs_per_plane == 3 and fem.dofs_per_plane == 200
    motion = smooth_move(fem, (np.pi / 4, np.pi / 8), 1.2, 2.0)
    a = fem.run_prescribed(*motion)["tip_position_m"]
    b = modal.run_prescribed(*motion)["tip_position_m"]
    assert np.abs(a - b).max() < 2e-3


def test_energy_is_conserved_without_damping() -> None:
    c = antenna.Config().updated({"beam": {"damping": {"enabled": False}}, "simulation": {"gravity_m_s2": 0.0}})
    twin = antenna.Twin(c)
    q = twin.tip_load_deflection(0, 0.01)
    twin.set_deflection(0, q, np.zeros_like(q))
    e0 = twin.deflection_energy()
    twin.run_prescribed(np.zeros((5000, 2)), np.zeros((5000, 2)), np.zeros((5000, 2)))
    assert twin.deflection_energy() == pytest.approx(e0, rel=1e-3)
