from __future__ import annotations

import json

import numpy as np

from antenna import demo


def test_demo_writes_its_report_and_shows_the_undamped_vibration(tmp_path) -> None:
    summary = demo.main(tmp_path)
    assert (tmp_path / "demo.png").stat().st_size > 10_000
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["final_tip_azimuth_deg"] == summary["final_tip_azimuth_deg"]
    # The motors stop at 45 degrees; the tip keeps swinging around it without vibration control.
    assert abs(summary["final_tip_azimuth_deg"] - 45.0) < 2.0
    assert summary["residual_vibration_mm"] > 1.0
    assert np.isclose(summary["natural_frequencies_rad_s"][0], 16.4, rtol=0.02)
