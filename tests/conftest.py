from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import antenna
from antenna.bench.binaries import RELEASE_BUILD


@pytest.fixture
def quiet() -> antenna.Config:
    """The paper's antenna with a noise-free sensor."""
    return antenna.Config().updated({"sensors": {"force_torque": {"noise_enabled": False}}})


def smooth_move(twin: antenna.Twin, target: tuple[float, float], duration: float, seconds: float):
    t = np.arange(1, int(round(seconds / twin.tick_s)) + 1) * twin.tick_s
    cols = [antenna.point_to_point(0.0, x, duration, t) for x in target]
    return tuple(np.column_stack([c[:, k] for c in cols]) for k in range(3))


@pytest.fixture(scope="session")
def antenna_binary() -> Path:
    """The robot's binary, built once (release: the tests run it at 1 kHz in real time)."""
    root = Path(__file__).resolve().parents[1]
    subprocess.run([*RELEASE_BUILD, "--quiet"], cwd=root, check=True)
    return root / "target" / "release" / "antenna"


@pytest.fixture
def prefix(request: pytest.FixtureRequest) -> str:
    """An iceoryx2 prefix of this test alone."""
    return f"pytest-{os.getpid()}-{request.node.name}"[:60].replace("[", "-").replace("]", "")
