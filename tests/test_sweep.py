"""Sweeps (antenna.sweep): dotted keys and designs, the same table on every backend, a table that
survives a killed driver and killed workers, failed runs as rows, and the command's statuses."""

from __future__ import annotations

import glob
import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import antenna
from antenna import sweep
from antenna.__main__ import main, sweep_status
from antenna.sweep import Grid, RandomDesign, Scale

ROOT = Path(__file__).resolve().parents[1]
MODAL = antenna.Config().updated({"simulation": {"plant": "modal"}})
# 200 runs: two modes, two stiffnesses, a short move and one that raises (a negative duration),
# 25 seeds each. Runs of the short move take some 20 ms; the others fail at once.
DESIGN = Grid(
    {
        "control.mode": ["complete", "motor_only"],
        "beam.young_modulus_pa": Scale([0.9, 1.1]),
        "options.seconds": [0.3, -1.0],
    },
    seeds=range(25),
)


def values(table: pd.DataFrame) -> pd.DataFrame:
    """A table without its wall times, the one column that differs between two sweeps."""
    return table.drop(columns="wall_s").reset_index(drop=True)


def run_short(design: Grid, **kwargs) -> pd.DataFrame:
    return sweep.run("short_move", design, base=MODAL, progress=False, **kwargs)


def write_spec(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text))
    return path


# A spec whose runs take some 40 ms each: 60 runs in 30 chunks, long enough to be killed halfway.
SLOW_SPEC = """\
    experiment = "short_move"
    chunk_size = 2
    [options]
    seconds = 4.0
    [base.set]
    "simulation.plant" = "modal"
    [grid]
    "control.mode" = ["complete", "motor_only"]
    seeds = {count = 30}
    """


def children(pid: int) -> list[int]:
    """The live processes whose parent is ``pid``."""
    found = []
    for stat in glob.glob("/proc/[0-9]*/stat"):
        try:
            fields = Path(stat).read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.append(int(Path(stat).parent.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has exited; only its parent's reaping is left


# --- dotted keys and designs ---


def test_dotted_keys_set_nested_values_whole_lists_and_list_entries() -> None:
    config = sweep.apply(
        antenna.Config(),
        {
            "beam.young_modulus_pa": 1.3e11,
            "sensors.force_torque.seed": 7,
            "control.mode": "motor_only",
            "detection.thresholds": [0.01, 0.3, 0.01, 0.3],
            "detection.thresholds[1]": 0.4,
        },
    )
    data = config.to_dict()
    assert data["beam"]["young_modulus_pa"] == 1.3e11
    assert data["sensors"]["force_torque"]["seed"] == 7
    assert data["control"]["mode"] == "motor_only"
    assert data["detection"]["thresholds"] == [0.01, 0.4, 0.01, 0.3]


def test_a_list_index_reaches_into_the_configurations_objects() -> None:
    base = antenna.Config().updated({"objects": [antenna.objects.sphere([0.5, 0.2, 0.0], 0.05)]})
    assert sweep.parse_key("objects[0].radius_m") == ("objects", 0, "radius_m")
    config = sweep.apply(base, {"objects[0].radius_m": 0.08})
    assert config.to_dict()["objects"][0]["radius_m"] == 0.08
    assert sweep.get_key(config.to_dict(), "objects[0].center_m") == [0.5, 0.2, 0.0]


def test_a_scale_multiplies_the_base_value_and_the_table_keeps_value_and_factor() -> None:
    base = antenna.Config().to_dict()
    modulus, thresholds = base["beam"]["young_modulus_pa"], base["detection"]["thresholds"]
    grid = Grid({"beam.young_modulus_pa": Scale([0.8, 1.2]), "detection.thresholds": Scale([2.0])}, seeds=[5])
    points = grid.points(base)
    assert [p.values["beam.young_modulus_pa"] for p in points] == [0.8 * modulus, 1.2 * modulus]
    assert points[0].values["detection.thresholds"] == [2.0 * t for t in thresholds]
    assert points[1].columns()["beam.young_modulus_pa:scale"] == 1.2
    assert [p.seed for p in points] == [5, 5]


def test_a_grid_numbers_its_runs_the_first_key_slowest_and_the_seeds_fastest() -> None:
    grid = Grid({"control.mode": ["complete", "motor_only"], "options.movement": ["azimuthal", "attitude"]}, seeds=2)
    points = grid.points(antenna.Config().to_dict())
    assert len(grid) == len(points) == 8
    assert [p.run for p in points] == list(range(8))
    assert [(p.values["control.mode"], p.values["options.movement"], p.seed) for p in points[:3]] == [
        ("complete", "azimuthal", 0),
        ("complete", "azimuthal", 1),
        ("complete", "attitude", 0),
    ]
    assert points[2].options == {"movement": "attitude"} and points[2].config_values == {"control.mode": "complete"}


def test_a_random_design_is_the_same_for_its_design_seed_and_within_its_distributions() -> None:
    base = antenna.Config().to_dict()
    spec = {
        "beam.density_kg_per_m": ("uniform", 0.004, 0.006),
        "contact.stiffness_n_per_m": ("loguniform", 1e3, 1e5),
        "control.mode": ("choice", ["complete", "motor_only"]),
        "beam.young_modulus_pa": Scale(("uniform", 0.8, 1.2)),
    }
    first = RandomDesign(50, spec, design_seed=1).points(base)
    again = RandomDesign(50, spec, design_seed=1).points(base)
    other = RandomDesign(50, spec, design_seed=2).points(base)
    assert first == again and first != other
    assert len({p.seed for p in first}) == 50
    assert all(0.004 <= p.values["beam.density_kg_per_m"] <= 0.006 for p in first)
    assert all(1e3 <= p.values["contact.stiffness_n_per_m"] <= 1e5 for p in first)
    assert {p.values["control.mode"] for p in first} == {"complete", "motor_only"}
    modulus = base["beam"]["young_modulus_pa"]
    assert all(p.values["beam.young_modulus_pa"] == p.factors["beam.young_modulus_pa"] * modulus for p in first)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("beam.nope", 1.0),
        ("objects[0].radius_m", 0.1),
        ("detection.thresholds[7]", 0.1),
        ("beam..length_m", 1.0),
        ("beam.young_modulus_pa", -1.0),
    ],
)
def test_a_bad_key_or_value_is_refused_naming_the_key_before_any_run(tmp_path: Path, key: str, value: float) -> None:
    out = tmp_path / "out"
    with pytest.raises(antenna.ConfigError, match=re.escape(key)):
        sweep.run("short_move", Grid({key: [value]}, seeds=3), out=out, workers=1, progress=False)
    assert not out.exists()  # the folder is made only once every configuration was built


def test_an_option_the_experiment_does_not_take_is_refused_before_any_run() -> None:
    with pytest.raises(antenna.InputError, match="speed"):
        sweep.run("short_move", Grid({"options.speed": [1.0]}), workers=1, progress=False)
    with pytest.raises(antenna.InputError, match="unknown experiment"):
        sweep.run("nonesuch", Grid({}), workers=1, progress=False)


def test_the_default_chunk_size_is_about_four_chunks_per_worker_at_most_twenty_runs() -> None:
    assert sweep.default_chunk_size(200, 2) == 20
    assert sweep.default_chunk_size(40, 2) == 5
    assert sweep.default_chunk_size(3, 8) == 1
    assert sweep.default_chunk_size(0, 1) == 1


# --- one table, whatever runs it ---


@pytest.fixture(scope="module")
def serial_table() -> pd.DataFrame:
    return run_short(DESIGN, workers=1)


def test_a_sweep_in_process_has_a_row_per_run_and_its_records_depend_on_the_seed(serial_table: pd.DataFrame) -> None:
    table = serial_table
    assert list(table["run"]) == list(range(200))
    assert list(table.columns[:7]) == [
        "run",
        "seed",
        "control.mode",
        "beam.young_modulus_pa",
        "beam.young_modulus_pa:scale",
        "options.seconds",
        "max_deflection_mm",
    ]
    assert list(table.columns[-2:]) == ["wall_s", "error"]
    moved = table[table["options.seconds"] == 0.3]
    assert moved["error"].isna().all() and moved["max_deflection_mm"].gt(0).all()
    one_case = moved[(moved["control.mode"] == "complete") & (moved["beam.young_modulus_pa:scale"] == 0.9)]
    assert one_case["max_deflection_mm"].nunique() > 20  # the sensor's noise, through the controller
    failed = table[table["options.seconds"] == -1.0]
    assert (failed["error"] == "InputError: seconds must be positive, got -1.0").all()
    assert failed["max_deflection_mm"].isna().all()


def test_two_local_workers_give_the_same_table_and_write_it_to_the_folder(
    serial_table: pd.DataFrame, tmp_path: Path
) -> None:
    table = run_short(DESIGN, workers=2, out=tmp_path)
    pd.testing.assert_frame_equal(values(table), values(serial_table))
    pd.testing.assert_frame_equal(values(sweep.read(tmp_path)), values(serial_table))
    assert len(list(tmp_path.glob("chunk-*.parquet"))) == 10  # 200 runs in chunks of 20


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False)
    yield ray
    ray.shutdown()


def test_a_local_ray_cluster_gives_the_same_table_and_is_left_running(ray_cluster, serial_table: pd.DataFrame) -> None:
    table = run_short(DESIGN, backend="ray")
    pd.testing.assert_frame_equal(values(table), values(serial_table))
    assert ray_cluster.is_initialized()  # the caller's instance


def test_a_ray_worker_killed_mid_chunk_is_retried_and_every_row_comes_once(ray_cluster) -> None:
    design = Grid({"control.mode": ["complete", "motor_only"]}, seeds=12)
    result: dict[str, pd.DataFrame] = {}
    thread = threading.Thread(
        target=lambda: result.update(table=run_short(design, backend="ray", chunk_size=2, options={"seconds": 4.0}))
    )
    thread.start()
    killed = None
    deadline = time.monotonic() + 60
    while killed is None and thread.is_alive() and time.monotonic() < deadline:
        for path in glob.glob("/proc/[0-9]*/cmdline"):
            try:
                title = Path(path).read_bytes().split(b"\0")[0]
            except OSError:
                continue
            if title == b"ray::sweep_chunk":
                killed = int(Path(path).parent.name)
                os.kill(killed, signal.SIGKILL)
                break
        time.sleep(0.005)
    thread.join(timeout=120)
    assert killed is not None, "no busy Ray worker was seen"
    table = result["table"]
    assert list(table["run"]) == list(range(24))
    assert table["error"].isna().all()
    pd.testing.assert_frame_equal(values(table), values(run_short(design, workers=1, options={"seconds": 4.0})))


# --- nothing lost ---


def test_a_sweep_killed_halfway_resumes_with_every_run_once_and_its_orphaned_workers_exit(tmp_path: Path) -> None:
    spec = write_spec(tmp_path / "slow.toml", SLOW_SPEC)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "antenna", "sweep", str(spec), "--out", str(out), "--workers", "2"]
    driver = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while len(list(out.glob("chunk-*.parquet"))) < 3 and time.monotonic() < deadline:
        time.sleep(0.005)
    workers = children(driver.pid)
    driver.kill()
    driver.wait()
    written = {p.name: p.stat().st_mtime_ns for p in out.glob("chunk-*.parquet")}
    assert 3 <= len(written) < 30, "the sweep was not killed halfway"
    assert len(workers) >= 2  # the pool's processes (and multiprocessing's resource tracker)
    deadline = time.monotonic() + 10
    while any(alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [pid for pid in workers if alive(pid)], "workers outlived their driver"

    (out / ".chunk-000029.parquet.12345.tmp").write_bytes(b"half a file")  # as a kill mid-write leaves
    again = subprocess.run(command + ["--no-progress"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert not list(out.glob("*.tmp"))
    # The chunks written before the kill were kept, not run again.
    assert {name: (out / name).stat().st_mtime_ns for name in written} == written
    table = sweep.read(out)
    assert list(table["run"]) == list(range(60))
    uninterrupted = sweep.load_spec(spec).run(workers=1, progress=False)
    pd.testing.assert_frame_equal(values(table), values(uninterrupted))


def die_on_seed_3(config: antenna.Config, seed: int) -> dict[str, int]:
    """An experiment whose run of seed 3 kills its worker process (run only on local workers)."""
    if seed == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    return {"echo": seed}


def test_a_chunk_that_kills_its_worker_twice_is_recorded_as_failed_and_the_others_complete() -> None:
    table = sweep.run(die_on_seed_3, Grid({}, seeds=8), workers=2, chunk_size=2, progress=False)
    assert list(table["run"]) == list(range(8))
    dead = table[table["run"].isin([2, 3])]
    assert dead["error"].str.startswith("WorkerDied: a worker process died 2 times running chunk 1").all()
    others = table[~table["run"].isin([2, 3])]
    assert others["error"].isna().all() and list(others["echo"]) == [0, 1, 4, 5, 6, 7]


def test_a_folder_of_another_sweep_is_refused_and_a_finished_one_is_read_back(tmp_path: Path) -> None:
    first = run_short(Grid({"options.seconds": [0.05]}, seeds=3), workers=1, out=tmp_path)
    again = run_short(Grid({"options.seconds": [0.05]}, seeds=3), workers=1, out=tmp_path)
    pd.testing.assert_frame_equal(first, again)  # nothing ran: the same wall times
    with pytest.raises(sweep.DifferentSweep, match="design differ"):
        run_short(Grid({"options.seconds": [0.05]}, seeds=4), workers=1, out=tmp_path)
    with pytest.raises(sweep.DifferentSweep, match="options differ"):
        run_short(Grid({"options.seconds": [0.05]}, seeds=3), workers=1, out=tmp_path, options={"movement": "attitude"})
    with pytest.raises(sweep.DifferentSweep, match="chunks of 1 runs, not 2"):
        run_short(Grid({"options.seconds": [0.05]}, seeds=3), workers=1, out=tmp_path, chunk_size=2)


def test_a_folder_another_sweep_is_writing_to_is_refused(tmp_path: Path) -> None:
    with sweep.store.Folder(tmp_path):
        with pytest.raises(antenna.StorageError, match="another sweep is writing"):
            run_short(Grid({}, seeds=1), workers=1, out=tmp_path)
    assert len(run_short(Grid({}, seeds=1), workers=1, out=tmp_path, options={"seconds": 0.05})) == 1


# --- the command ---


def test_the_commands_exit_status_is_the_number_of_failed_runs(tmp_path: Path, capsys) -> None:
    spec = write_spec(
        tmp_path / "fails.toml",
        """\
        experiment = "short_move"
        [options]
        seconds = 0.05
        [base.set]
        "simulation.plant" = "modal"
        [grid]
        "options.movement" = ["azimuthal", "sideways"]
        seeds = [0, 1, 2]
        """,
    )
    status = main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "1", "--no-progress"])
    assert status == 3
    assert "sweep short_move: 6 runs, 3 failed" in capsys.readouterr().out
    table = sweep.read(tmp_path / "out")
    assert table["error"].notna().tolist() == [False] * 3 + [True] * 3
    assert table["error"].iloc[3].startswith("InputError: movement must be one of")
    assert [sweep_status(n) for n in (0, 1, 100, 101, 5000)] == [0, 1, 100, 101, 101]


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ('experiment = "move"\ncolour = "red"\n[grid]\nseeds = [0]\n', "colour"),
        ("[grid]\nseeds = [0]\n", "experiment"),
        ('experiment = "nonesuch"\n[grid]\nseeds = [0]\n', "experiment"),
        ('experiment = "move"\n[grid]\n"beam..length_m" = [1.0]\n', "beam..length_m"),
        ('experiment = "move"\n[grid]\n"beam.nope" = [1.0]\n', "beam.nope"),
        ('experiment = "move"\n[grid]\n"options.speed" = [1.0]\n', "speed"),
        ('experiment = "move"\n[grid]\n"beam.length_m" = 1.0\n', "beam.length_m"),
        ('experiment = "move"\n[random]\n"beam.length_m" = {normal = [1, 2]}\n', "random.samples"),
    ],
)
def test_a_malformed_spec_is_exit_status_3_naming_its_key(tmp_path: Path, capsys, text: str, named: str) -> None:
    spec = write_spec(tmp_path / "bad.toml", text)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "1"]) == 3
    error = capsys.readouterr().err
    assert named in error and len(error.strip().splitlines()) == 1, error
    assert not list((tmp_path / "out").glob("*.parquet"))


def test_the_shipped_specs_read_and_name_their_figures() -> None:
    thresholds = sweep.load_spec(ROOT / "sweeps" / "thresholds.toml")
    damping = sweep.load_spec(ROOT / "sweeps" / "damping.toml")
    assert (thresholds.experiment, len(thresholds.design), thresholds.figure) == ("free_move", 60, "thresholds")
    assert (damping.experiment, len(damping.design), damping.figure) == ("move", 120, "damping")


def test_the_threshold_sweep_calibrates_as_antenna_contact_does() -> None:
    seeds = (1000, 1001)
    design = Grid({"options.movement": ["azimuthal", "attitude", "combined"]}, seeds=seeds)
    table = sweep.run("free_move", design, workers=1, progress=False)
    peaks = table[[f"peak_{d}" for d in ("r", "dr", "s", "ds")]].to_numpy()
    ours = antenna.contact.thresholds_from_peaks(peaks, 0.5)
    assert ours == pytest.approx(antenna.contact.calibrate_thresholds(seeds=seeds), rel=1e-12)


def test_the_figures_draw_a_threshold_and_a_damping_table() -> None:
    pytest.importorskip("matplotlib")
    rng = np.random.default_rng(0)
    rows = [
        {"control.mode": m, "options.movement": mv, **{f"peak_{d}": rng.uniform(0.1, 1.0) for d in "r dr s ds".split()}}
        for m in ("complete", "motor_only")
        for mv in ("azimuthal", "attitude")
    ]
    figure = sweep.plot_thresholds(pd.DataFrame(rows).assign(error=None))
    assert len(figure.axes) == 4
    damping = pd.DataFrame(
        [
            {
                "control.mode": m,
                "beam.young_modulus_pa:scale": e,
                "beam.density_kg_per_m:scale": d,
                "residual_pp_mm": e * d,
                "error": None,
            }
            for m in ("complete", "motor_only")
            for e in (0.8, 1.0)
            for d in (0.9, 1.1, 1.3)
        ]
    )
    figure = sweep.plot_damping(damping)
    assert len(figure.axes) == 3  # two heatmaps and their colour bar


HIDE = """
import importlib.abc, sys
class Hide(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {"pyarrow", "ray"}:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None
sys.meta_path.insert(0, Hide())
"""


def test_importing_sweeps_needs_no_extra_and_a_missing_one_is_named() -> None:
    code = HIDE + textwrap.dedent(
        """
        import antenna, antenna.sweep
        from antenna.sweep import _backends
        print(sorted(m for m in ("ray", "pandas", "pyarrow") if m in sys.modules))
        for call in (
            lambda: antenna.sweep.run("short_move", antenna.sweep.Grid({}), workers=1),
            lambda: _backends.backend("ray", 2, None),
        ):
            try:
                call()
            except antenna.MissingExtra as e:
                print(e.extra)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["[]", "sweep", "ray"]
