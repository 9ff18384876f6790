"""The SciPy baseline of ``bench twin`` is the same finite-element model as the engine, so the
speed ratio the benchmark prints compares like with like."""

from __future__ import annotations

import numpy as np

import antenna
from antenna.bench import twin as bench
from antenna.bench.scipy_twin import ScipyBeam


def test_scipy_baseline_integrates_the_same_model(quiet: antenna.Config) -> None:
    c = quiet.updated({"simulation": {"elements": 30, "start_at_rest_under_gravity": False}})
    baseline = ScipyBeam.from_config(c, gravity_m_s2=0.0)
    twin = antenna.Twin(c.updated({"simulation": {"gravity_m_s2": 0.0}}))
    theta, rate, accel = bench._move(twin, 0.6)
    theta[:, 1] = rate[:, 1] = accel[:, 1] = 0.0
    rec = twin.run_prescribed(theta, rate, accel)
    tips = baseline.run(accel * np.array([1.0, 0.0]), theta[:, 1])
    np.testing.assert_allclose(tips[:, 0], rec["tip_deflection_m"][:, 0], atol=1e-7)
    assert np.abs(tips[:, 0]).max() > 1e-3
