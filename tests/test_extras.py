"""The core needs numpy only: without an extra's packages the engine still runs, and whatever
needs them says which extra to install (one line from the command line, exit status 6)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

# Every package an extra brings, hidden from the child interpreter as if never installed.
HIDE = """
import importlib.abc, sys
HIDDEN = {"matplotlib", "scipy", "pandas", "mcap", "zstandard", "threadpoolctl", "iceoryx2", "control"}
class Hide(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in HIDDEN:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None
sys.meta_path.insert(0, Hide())
"""


def bare(code: str, tmp_path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", HIDE + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )


def test_the_engine_runs_on_numpy_alone(tmp_path) -> None:
    out = bare(
        """
        import numpy as np, antenna
        twin = antenna.Twin(antenna.Config().updated({"simulation": {"elements": 20}}))
        run = twin.run(0.2, log="hold.mcap")
        print(len(run), run.log["states"], antenna.describe_log("hold.mcap").splitlines()[0])
        print(sorted(m for m in sys.modules if m.split(".")[0] in HIDDEN))
        """,
        tmp_path,
    )
    assert out.returncode == 0, out.stderr
    first, modules = out.stdout.strip().splitlines()
    assert first.startswith("200 200 ")
    assert modules == "[]"


def test_reading_a_log_without_the_analysis_extra_names_it(tmp_path) -> None:
    out = bare(
        """
        import antenna
        try:
            antenna.read_log("any.mcap")
        except antenna.MissingExtra as e:
            print(e.extra, "|", e)
        """,
        tmp_path,
    )
    assert out.returncode == 0, out.stderr
    extra, message = out.stdout.strip().split(" | ")
    assert extra == "analysis" and message.startswith("reading and writing logs in Python needs ")
    assert message.endswith(": pip install 'antenna[analysis]'")


def command(argv: list[str], tmp_path) -> subprocess.CompletedProcess[str]:
    return bare(f"from antenna.__main__ import main\nsys.exit(main({argv!r}))", tmp_path)


def test_a_command_without_its_extra_is_one_line_naming_the_extra(tmp_path) -> None:
    out = command(["bench", "twin", "--quick"], tmp_path)
    assert out.returncode == 6, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'antenna[bench]'" in lines[0], out.stderr


def test_a_reproduction_without_the_plots_extra_gives_its_numbers_and_says_what_is_missing(tmp_path) -> None:
    out = command(["reproduce", "fig6", "--out", ".", "--json", "fig6.json"], tmp_path)
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr
    assert "pip install 'antenna[plots]'" in out.stderr
    assert (tmp_path / "fig6.json").stat().st_size > 100
    assert not list(tmp_path.glob("*.png"))
