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
    for key in ("rtf_no_contact", "rtf_contact", "scipy_rtf_no_contact", "ratio_vs_scipy", "rtf_modal"):
        assert data[key] > 0, key
        assert key in out.stdout
    assert data["ratio_vs_scipy"] == data["rtf_no_contact"] / data["scipy_rtf_no_contact"]
    assert data["contact_fraction"] == 1.0


def test_demo_command_writes_the_report(tmp_path) -> None:
    out = run("demo", "--out", str(tmp_path), "--plant", "modal")
    assert (tmp_path / "demo.png").exists() and (tmp_path / "summary.json").exists()
    assert "residual vibration" in out.stdout


def test_unknown_commands_are_refused() -> None:
    bad = subprocess.run([sys.executable, "-m", "antenna", "reproduce", "table99"], capture_output=True, text=True)
    assert bad.returncode != 0 and "invalid choice" in bad.stderr
