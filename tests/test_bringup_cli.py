"""The bring-up commands (issue 23): ``python -m antenna experiment|identify|design|calibrate|
verify``, each a step that writes the configuration the next one reads; a refusal is one line
and the status of its kind, and nothing is written."""

from __future__ import annotations

from pathlib import Path

import pytest

import antenna
from antenna.__main__ import main
from antenna.bringup.design import design


def _paper(tmp_path: Path) -> Path:
    path = tmp_path / "antenna.toml"
    path.write_text(antenna.Config().to_toml())
    return path


def test_design_writes_the_designed_controllers_into_the_configuration(tmp_path: Path, capsys) -> None:
    source = _paper(tmp_path)
    out = tmp_path / "designed.toml"
    assert main(["design", str(source), "--out", str(out), "--figures", str(tmp_path / "design")]) == 0
    written = antenna.Config.load(out)
    expected = design(antenna.Config())
    assert antenna.Controller(written).fractional_controller() == expected.controller
    assert (tmp_path / "design" / "design.md").read_text().count("phase margin") >= 1
    assert "wrote" in capsys.readouterr().out
    # Specifications no order meets: refused in one line, nothing written.
    refused = tmp_path / "refused.toml"
    assert main(["design", str(source), "--phase-margin", "179", "--out", str(refused)]) == 2
    assert not refused.exists()
    assert "error: no order alpha" in capsys.readouterr().err


def test_verify_passes_the_papers_antenna_and_fails_a_limit_it_cannot_meet(tmp_path: Path, capsys) -> None:
    source = _paper(tmp_path)
    report = tmp_path / "verify.json"
    assert main(["verify", str(source), "--json", str(report)]) == 0
    assert capsys.readouterr().out.rstrip().endswith("verify: pass")
    assert '"passed": true' in report.read_text()
    assert main(["verify", str(source), "--limit", "max_residual_mm=0.01", "--limit", "movements=azimuthal"]) == 1
    out = capsys.readouterr().out
    assert out.rstrip().endswith("verify: FAIL") and "azimuthal: residual vibration" in out
    assert main(["verify", str(source), "--limit", "max_residue=1"]) == 2
    assert "unknown limits ['max_residue']" in capsys.readouterr().err
    assert main(["verify", str(source), "--limit", "max_residual_mm"]) == 2


def test_the_free_moves_logged_on_the_twin_calibrate_its_thresholds(tmp_path: Path, capsys) -> None:
    source = _paper(tmp_path)
    log = tmp_path / "free.mcap"
    assert main(["experiment", "free_moves", "--config", str(source), "--log", str(log)]) == 0
    out = tmp_path / "calibrated.toml"
    assert main(["calibrate", str(log), "--out", str(out)]) == 0
    calibrated = antenna.Config.load(out).to_dict()
    thresholds = calibrated["detection"]["thresholds"]
    # The paper's rule on this twin's free moves: ds takes dr's threshold, s is above r's.
    assert thresholds[3] == thresholds[1] and thresholds[2] > thresholds[0] > 0.0
    assert 0.0 < calibrated["estimation"]["gravity_coefficient"] < 0.02
    # A log of something else: refused, nothing written.
    hold = tmp_path / "hold.mcap"
    antenna.Twin(antenna.Config()).run(seconds=1.0, log=hold)
    refused = tmp_path / "refused.toml"
    assert main(["calibrate", str(hold), "--out", str(refused)]) == 2
    assert not refused.exists()
    assert main(["identify", str(hold), "--out", str(refused)]) == 2
    assert not refused.exists()
    err = capsys.readouterr().err
    assert err.count("error:") == 2
    assert main(["identify", str(tmp_path / "missing.mcap"), "--out", str(refused)]) in (4, 5)


@pytest.mark.parametrize("kind", ["chirp", ""])
def test_an_unknown_experiment_is_a_usage_error(kind: str, capsys) -> None:
    with pytest.raises(SystemExit) as done:
        main(["experiment", kind, "--log", "x.mcap"])
    assert done.value.code == 2
