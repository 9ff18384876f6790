from __future__ import annotations

import json

import numpy as np

from antenna import move


def test_the_move_writes_its_report_and_complete_control_damps_the_vibration(tmp_path) -> None:
    summary = move.main(tmp_path)
    assert (tmp_path / "move.png").stat().st_size > 10_000
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["complete"] == summary["complete"]
    for mode in ("motor_only", "complete"):
        assert abs(summary[mode]["final_tip_azimuth_deg"] - 45.0) < 1.0
        assert summary[mode]["max_voltage_v"] <= 1.2
    # Motor control only leaves the first mode ringing; complete control damps it.
    assert summary["motor_only"]["residual_vibration_mm"] > 2.0
    assert summary["complete"]["residual_vibration_mm"] < 0.2 * summary["motor_only"]["residual_vibration_mm"]
    assert np.isclose(summary["natural_frequencies_rad_s"][0], 16.4, rtol=0.02)
