"""The command line the README documents: each command runs and writes what it says."""

from __future__ import annotations

import json
import subprocess
import sys


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "antenna", *args], check=True, capture_output=True, text=True)


def test_bench_twin_writes_its_figures_and_the_baselines(tmp_path) -> None:
    path = tmp_path / "bench.json"
    out = run("bench", "twin", "--quick", "--json", str(path))
    data = json.loads(path.read_text())
    keys = ("rtf_no_contact", "rtf_contact", "rtf_lab_sliding_contact", "scipy_rtf_no_contact", "ratio_vs_scipy")
    for key in (*keys, "rtf_modal"):
        assert data[key] > 0, key
        assert key in out.stdout
    assert data["ratio_vs_scipy"] == data["rtf_no_contact"] / data["scipy_rtf_no_contact"]
    assert data["contact_fraction"] == 1.0


def test_move_command_writes_the_report(tmp_path) -> None:
    out = run("move", "--out", str(tmp_path), "--plant", "modal")
    assert (tmp_path / "move.png").exists() and (tmp_path / "summary.json").exists()
    assert "residual vibration" in out.stdout


def test_reproduce_table7_writes_the_issues_json(tmp_path) -> None:
    path = tmp_path / "t7.json"
    run("reproduce", "table7", "--trials", "2", "--json", str(path), "--out", str(tmp_path))
    data = json.loads(path.read_text())
    for column in ("ours", "ours_careful"):
        for mode in ("complete", "motor_only"):
            entry = data[column]["20mm"][mode]
            for key in ("z_mm", "ze_mm", "step_mean_mm", "step_std_mm", "abs_err_mean_mm", "abs_err_std_mm"):
                assert key in entry, key
            assert entry["trials"] == 2 and 0 <= entry["slot_found_trials"] <= 2
            assert data["paper"]["20mm"][mode]["trials"] == 10
    # The laboratory with the paper's protocol, and the ideal twin with the careful one.
    assert data["columns"]["ours"]["profile"] == "lab" and data["columns"]["ours"]["protocol"] == "paper"
    assert data["columns"]["ours_careful"] == {
        "profile": "ideal",
        "protocol": "careful",
        "exploration": {},
        "thresholds": data["columns"]["ours_careful"]["thresholds"],
    }
    assert data["ours_careful"]["20mm"]["complete"]["slot_found_trials"] == 2
    assert (tmp_path / "fig14.png").stat().st_size > 10_000


def test_bench_exploration_writes_its_figures(tmp_path) -> None:
    path = tmp_path / "b.json"
    run("bench", "exploration", "--quick", "--json", str(path))
    data = json.loads(path.read_text())
    assert 0.05 < data["points_per_sim_s"] < 1.0
    assert data["abs_err_mean_mm"] <= 1.0
    assert data["demo_wall_s"] > 0


def test_unknown_commands_are_refused() -> None:
    bad = subprocess.run([sys.executable, "-m", "antenna", "reproduce", "table99"], capture_output=True, text=True)
    assert bad.returncode != 0 and "invalid choice" in bad.stderr
