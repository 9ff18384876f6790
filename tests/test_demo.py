from __future__ import annotations

import json

import antenna
from antenna import demo, exploration
from antenna.logs import read_log


def test_the_demo_explores_in_both_modes_and_writes_its_report(tmp_path) -> None:
    summary = demo.main(tmp_path)
    for name in ("report.md", "report.json", "fig15.png", "taps.csv"):
        assert (tmp_path / name).stat().st_size > 200, name
    saved = json.loads((tmp_path / "report.json").read_text())
    assert saved["complete"]["slot_found"] is True
    assert saved["complete"]["abs_err_mean_mm"] == summary["complete"]["abs_err_mean_mm"]
    report = (tmp_path / "report.md").read_text()
    assert "| z^e, complete |" in report and "slot found" in report
    lines = (tmp_path / "taps.csv").read_text().splitlines()
    assert len(lines) == 1 + sum(len(summary[m]["z_mm"]) for m in exploration.MODES)
    # Each mode's run is kept as an MCAP log that replays exactly.
    for mode in exploration.MODES:
        path = tmp_path / f"exploration-{mode}.mcap"
        log = read_log(path)
        kinds = list(log["/antenna/events"]["kind"])
        assert kinds.count("tap") == len(summary[mode]["z_mm"])
        assert antenna._engine.replay_log(path)["mismatched_ticks"] == 0
    # It finishes well inside the two minutes the issue allows.
    assert summary["wall_s"] < 60
