"""The fuzz suite's Python side: the API fuzz at a fixed count and seed finds nothing (each
input in a worker process, so a crash of the interpreter is counted, not suffered), and the
runner that CI calls (`scripts/fuzz.py`) fails on any count of a fault."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


def _script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_hostile_configurations_and_calls_end_in_a_refusal_naming_what_was_wrong(tmp_path: Path) -> None:
    out = tmp_path / "api.json"
    done = subprocess.run(
        [sys.executable, str(SCRIPTS / "fuzz_api.py"), "--inputs", "240", "--seed", "16", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    report = json.loads(out.read_text())
    for category in ("config_dicts", "api_calls"):
        counts = report[category]
        assert counts["inputs"] == 120, counts
        assert counts["crashes"] == counts["hangs"] == counts["unclear_errors"] == 0, counts["failures"]
    # The fuzz reaches both sides of its oracle: not every input is refused.
    assert report["config_dicts"]["outcomes"].get("accepted", 0) > 0, report["config_dicts"]
    assert report["api_calls"]["outcomes"].get("returned", 0) > 0, report["api_calls"]
    assert done.returncode == 0, done.stderr[-2000:]


def _clean_report() -> dict[str, Any]:
    zero = {"inputs": 5, "crashes": 0, "hangs": 0, "unclear_errors": 0}
    return {
        "rust": {
            "drivers": {"serial_stream": dict(zero)},
            "configs": {"toml_text": dict(zero)},
            "logs": {**zero, "states_recoverable": 100, "states_lost": 0, "wrong_states": 0},
        },
        "python": {"config_dicts": dict(zero), "api_calls": dict(zero)},
    }


def test_the_runner_fails_on_any_fault_count_or_a_silent_suite() -> None:
    fuzz = _script("fuzz")
    assert fuzz.failures(_clean_report()) == []
    assert "states lost (of recoverable)" in fuzz.table(_clean_report())
    for path, key in [
        (("rust", "drivers", "serial_stream"), "crashes"),
        (("rust", "configs", "toml_text"), "unclear_errors"),
        (("rust", "logs"), "states_lost"),
        (("rust", "logs"), "wrong_states"),
        (("python", "api_calls"), "hangs"),
    ]:
        report = _clean_report()
        counts: Any = report
        for step in path:
            counts = counts[step]
        counts[key] = 1
        assert [f"{key} = 1" in why for why in fuzz.failures(report)] == [True], (path, key)
    silent = _clean_report()
    del silent["python"]
    assert fuzz.failures(silent) == ["the python suite did not report"]


def test_the_fuzz_mutates_a_value_of_a_hostile_size_without_making_it_in_full() -> None:
    import random

    import numpy as np

    fuzz_api = _script("fuzz_api")
    huge = np.broadcast_to(np.zeros(1), (10**12,))
    # Its variants are views or small arrays: making any of them in full would take 8 TB.
    variants = fuzz_api._hostile_arrays(random.Random(0), huge)
    made = [v for v in variants if isinstance(v, np.ndarray) and v.base is None]
    assert variants and all(v.nbytes < 10**7 for v in made)
