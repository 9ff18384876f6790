"""Issue acceptance: the chirp identification of Gamma_1/theta_1 on the twin (Fig. 4, eq. 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import antenna
from antenna import identification
from antenna.reproduce import fig4


@pytest.fixture(scope="module")
def result(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("fig4")
    path = out / "fig4.json"
    subprocess.run(
        [sys.executable, "-m", "antenna", "reproduce", "fig4", "--json", str(path), "--out", str(out)],
        check=True,
        capture_output=True,
    )
    data = json.loads(path.read_text())
    assert (out / "fig4.png").stat().st_size > 10_000
    return data


def test_json_has_the_same_shape_for_paper_and_ours(result: dict) -> None:
    for side in ("paper", "ours"):
        assert set(result[side]) == {"peaks_rad_s", "residues", "inertia_kg_m2"}
        assert len(result[side]["peaks_rad_s"]) == 3 and len(result[side]["residues"]) == 3


def test_peaks_residues_and_inertia(result: dict) -> None:
    paper, ours = result["paper"], result["ours"]
    for target, got in zip([16.4, 104.0, 289.0], ours["peaks_rad_s"], strict=True):
        assert got == pytest.approx(target, rel=0.02)
    for k in (0, 1):
        assert ours["residues"][k] == pytest.approx(paper["residues"][k], rel=0.10)
    beam = antenna.Config().to_dict()["beam"]
    rigid = beam["density_kg_per_m"] * beam["length_m"] ** 3 / 3
    assert ours["inertia_kg_m2"] == pytest.approx(rigid, rel=0.05)
    # And against Euler-Bernoulli theory for the same beam, which the twin must follow.
    theory = result["theory"]
    for k in range(3):
        assert ours["peaks_rad_s"][k] == pytest.approx(theory["peaks_rad_s"][k], rel=0.01)
    for k in (0, 1):
        assert ours["residues"][k] == pytest.approx(theory["residues"][k], rel=0.05)


def test_the_sweep_keeps_the_beam_in_its_linear_range(result: dict) -> None:
    length = antenna.Config().to_dict()["beam"]["length_m"]
    assert result["ours_detail"]["max_tip_deflection_m"] < 0.1 * length


def test_the_figure_is_in_rad_s_like_the_table_with_units_on_both_axes(tmp_path) -> None:
    omega = np.geomspace(2.0, 400.0, 200)
    fit = identification.fit_modes(omega, identification.modal_response(omega, *_eq2()))
    fig = fig4.draw(omega, identification.modal_response(omega, *_eq2()), fit)
    (ax,) = fig.get_axes()
    assert ax.get_xlabel() == r"frequency $\omega$ (rad/s)" and "(N m/rad)" in ax.get_ylabel()
    assert ax.get_title().startswith("Fig. 4")
    # Each fitted peak is marked, in rad/s as eq. (2) gives them.
    marks = sorted(float(t.get_text().split()[0]) for t in ax.texts if t.get_text().endswith("rad/s"))
    np.testing.assert_allclose(marks, [16.4, 104.0, 289.0], rtol=0.01)


def _eq2() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    modes = antenna.paper_eq2_modes()
    peaks, damping, residues = (np.array([m[k] for m in modes]) for k in range(3))
    return peaks, damping, residues


def test_identification_recovers_a_changed_beam() -> None:
    """The method measures the twin, not the paper: a shorter beam moves every peak as 1/l^2."""
    config = antenna.Config().updated({"beam": {"length_m": 0.9}})
    fit, _, _ = fig4.identify(config)
    expected = antenna.Twin(config).natural_frequencies()[:3]
    np.testing.assert_allclose(fit.natural_frequencies_rad_s, expected, rtol=0.02)
