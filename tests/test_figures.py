"""Reproductions as values (antenna.reproduce): a lazy registry, typed results with their
figures, and figures a reviewer accepts, drawn without touching the user's matplotlib."""

from __future__ import annotations

import inspect
import json
import re
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from antenna import reproduce
from antenna.reproduce import REPRODUCTIONS, Reproduction, load


def _python(code: str) -> str:
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
    return run.stdout


def test_importing_the_reproductions_imports_none_of_them_nor_matplotlib_nor_scipy() -> None:
    out = _python(
        "import sys, antenna.reproduce\n"
        "print(sorted(m for m in sys.modules if m.startswith(('matplotlib', 'scipy', 'pandas', 'antenna.reproduce.'))))"
    )
    assert out.strip() == "['antenna.reproduce._result']"


def test_every_registered_reproduction_loads_with_the_common_signature_and_its_default_trials() -> None:
    for name, entry in REPRODUCTIONS.items():
        function = load(name)
        parameters = inspect.signature(function).parameters
        assert list(parameters) == ["out", "seed", "trials", "formats", "progress"], name
        assert parameters["out"].default is None and parameters["progress"].default is True, name
        if entry.default_trials is not None:
            assert parameters["trials"].default == entry.default_trials == reproduce.DEFAULT_TRIALS[name], name
        assert entry.summary and len(entry.summary) <= 80, name
        assert function.__doc__ and "Returns" in function.__doc__, name


def test_an_unknown_reproduction_is_a_value_error_naming_the_known_ones() -> None:
    with pytest.raises(ValueError, match="no reproduction 'table99': one of false_detections, fig4"):
        load("table99")


@pytest.mark.parametrize("name", sorted(REPRODUCTIONS))
def test_no_trials_or_a_negative_seed_is_a_one_line_value_error_before_any_work(name: str) -> None:
    function = load(name)
    with pytest.raises(ValueError, match=r"^trials must be at least 1, got 0$"):
        function(trials=0, progress=False)
    with pytest.raises(ValueError, match=r"^the seed must be at least 0, got -1$"):
        function(seed=-1, progress=False)


def test_a_reproduction_leaves_the_users_backend_and_rcparams_as_they_were() -> None:
    out = _python(
        "import sys, matplotlib\n"
        "matplotlib.use('pdf')\n"
        "before = dict(matplotlib.rcParams)\n"
        "from antenna.reproduce import load\n"
        "result = load('fig6')(progress=False)\n"
        "after = dict(matplotlib.rcParams)\n"
        "print(matplotlib.get_backend(), before == after, 'matplotlib.pyplot' in sys.modules,"
        " type(result.figure).__name__)"
    )
    assert out.splitlines()[-1].split() == ["pdf", "True", "False", "Figure"]


@pytest.fixture(scope="module")
def fig6(tmp_path_factory: pytest.TempPathFactory) -> tuple[Reproduction, Path]:
    out = tmp_path_factory.mktemp("fig6")
    return load("fig6")(out=out, formats=("png", "pdf", "svg"), progress=False), out


def _png_size(path: Path) -> tuple[int, int]:
    header = path.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", header[16:24])
    return width, height


def test_a_reproduction_saves_png_at_200_dpi_pdf_and_svg_and_lists_them(fig6: tuple[Reproduction, Path]) -> None:
    result, out = fig6
    assert result.files == [out / "fig6.png", out / "fig6.pdf", out / "fig6.svg"]
    assert result.figure is not None
    width_in, height_in = result.figure.get_size_inches()
    assert _png_size(out / "fig6.png") == (round(200 * width_in), round(200 * height_in))
    assert (out / "fig6.pdf").read_bytes()[:5] == b"%PDF-"
    assert b"<svg" in (out / "fig6.svg").read_bytes()[:1000]


def test_without_a_folder_nothing_is_written_but_the_figure_is_returned(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = load("fig6")(progress=False)
    assert result.figure is not None and result.files == []
    assert list(tmp_path.iterdir()) == []
    assert "figure" not in result.to_dict()


def test_to_dict_is_the_json_of_the_command_with_the_same_shape_under_paper_and_ours(
    fig6: tuple[Reproduction, Path], tmp_path
) -> None:
    result, out = fig6
    data = result.to_dict()
    assert data["paper"] == result.paper and data["ours"] == result.ours
    assert data["figure"] == str(out / "fig6.png")
    assert set(result.paper) <= set(result.ours)
    path = result.write_json(tmp_path / "fig6.json")
    assert json.loads(path.read_text()) == data
    # Code written when results were dicts still reads them.
    assert result["ours"] == result.ours


def test_to_pandas_has_one_row_per_flattened_key_with_the_paper_beside_ours(fig6: tuple[Reproduction, Path]) -> None:
    pd = pytest.importorskip("pandas")
    result, _ = fig6
    frame = result.to_pandas()
    assert list(frame.columns) == ["paper", "ours"] and frame.index.name == "quantity"
    assert frame.loc["crossovers_rad_s[1]", "paper"] == 20.8
    assert frame.loc["crossovers_rad_s[1]", "ours"] == pytest.approx(20.78, abs=0.01)
    # Ours' keys the paper lacks are rows too, with no paper value.
    assert frame.loc["stable", "ours"] and pd.isna(frame.loc["stable", "paper"])
    assert len(frame) == len(set(frame.index))


def test_the_repr_is_one_short_line_and_the_notebook_view_a_table(fig6: tuple[Reproduction, Path]) -> None:
    result, _ = fig6
    text = repr(result)
    assert "\n" not in text and len(text) < 400
    assert text.startswith("<Reproduction fig6: Fig. 6: Nyquist diagram")
    assert "crossovers_rad_s[0] paper 13.35 ours 13.35" in text
    html = result._repr_html_()
    assert html.count("<tr>") == 1 + len(result.rows())
    assert "<td><code>first_phase_margin_deg</code></td><td>61.6</td>" in html


def _labels(fig: Any) -> list[tuple[str, str, str]]:
    """Each axes' title and x/y labels (and z for 3D axes, joined to y)."""
    out = []
    for ax in fig.get_axes():
        y = ax.get_ylabel() + (" | " + ax.get_zlabel() if hasattr(ax, "get_zlabel") else "")
        out.append((ax.get_title(), ax.get_xlabel(), y))
    return out


UNIT = re.compile(r"\((N m|N m/s|N m/rad|rad/s|mm|s|ms|deg|mrad|dB|dimensionless)\)")


def _assert_reviewable(fig: Any, reproduces: str) -> None:
    labels = _labels(fig)
    assert any(reproduces in title for title, _, _ in labels), labels
    for title, x, y in labels:
        assert UNIT.search(x), (title, x)
        for part in y.split(" | "):
            assert UNIT.search(part), (title, part)


def test_fig6_marks_the_frequency_direction_the_critical_point_and_the_margins(
    fig6: tuple[Reproduction, Path],
) -> None:
    result, _ = fig6
    assert result.figure is not None
    _assert_reviewable(result.figure, "Fig. 6")
    nyquist = result.figure.get_axes()[-1]
    arrows = [t for t in nyquist.texts if getattr(t, "arrow_patch", None) is not None and not t.get_text()]
    assert len(arrows) >= 6
    legend = [t.get_text() for t in nyquist.get_legend().get_texts()]
    assert "critical point -1" in legend and "unit circle |L| = 1" in legend
    assert any("smallest gain margin" in t for t in legend)
    margins = [t.get_text() for t in nyquist.texts if "PM" in t.get_text()]
    assert "first PM 62 deg" in margins and "mode 2 PM 21 deg" in margins


def test_table3_and_figs_8_and_9_have_titles_and_labels_with_units() -> None:
    table3 = load("table3")(progress=False)
    assert table3.figure is not None
    _assert_reviewable(table3.figure, "Table 3")
    table4 = load("table4")(progress=False)
    assert list(table4.figures) == ["fig8", "fig9"]
    _assert_reviewable(table4.figures["fig8"], "Fig. 8")
    _assert_reviewable(table4.figures["fig9"], "Fig. 9a")


def test_fig16_marks_each_detectors_firing_at_its_delay_in_table_9() -> None:
    result = load("table9")(progress=False)
    assert result.figure is not None
    _assert_reviewable(result.figure, "Fig. 16")
    top_left = result.figure.get_axes()[0]
    assert "residual" in top_left.get_ylabel() and "eq. (16)" in top_left.get_ylabel()
    legend = [t.get_text() for t in top_left.get_legend().get_texts()]
    for detector, cell in result.ours.items():
        assert f"{detector} fires, {cell['delay_ms']:.0f} ms" in legend, legend
