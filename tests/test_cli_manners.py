"""The command line answers a user's mistake with one line and the exit status of its kind,
and its help is quick: it imports neither matplotlib nor scipy."""

from __future__ import annotations

import subprocess
import sys

import pytest


def antenna(*args: str, cwd: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "antenna", *args], capture_output=True, text=True, timeout=300, cwd=cwd
    )


@pytest.mark.parametrize(
    ("args", "status", "words"),
    [
        (("info", "/nope.mcap"), 5, "No such file"),
        (("info", "/etc/hostname"), 4, "not an antenna log"),
        (("reproduce", "table5", "--trials", "0"), 2, "--trials: 0 is not at least 1"),
        (("reproduce", "table8", "--trials", "many"), 2, "not a whole number"),
        (("reproduce", "fig4", "--format", "gif"), 2, "formats are"),
        (("demo", "--out", "/proc/forbidden"), 5, "cannot write to /proc/forbidden"),
        (("reproduce", "table3", "--json", "/proc/forbidden/t3.json"), 5, "cannot write to /proc/forbidden"),
        (("recognize", "--object", "cone"), 2, "invalid choice"),
        (("reproduce", "table10"), 2, "invalid choice: 'table10'"),
        (("bench", "ipc", "--minutes", "-1"), 2, "not a positive"),
    ],
)
def test_a_users_mistake_is_one_line_and_an_exit_status_not_a_traceback(args, status, words) -> None:
    out = antenna(*args)
    assert out.returncode == status, out.stderr
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], out.stderr
    assert lines[0].startswith("python -m antenna")


def test_help_imports_neither_matplotlib_nor_scipy_nor_any_reproduction() -> None:
    probe = (
        "import sys\n"
        "from antenna.__main__ import main\n"
        "for argv in (['--help'], ['reproduce', '--help'], ['reproduce', 'fig7', '--help']):\n"
        "    try:\n"
        "        main(argv)\n"
        "    except SystemExit as e:\n"
        "        assert e.code == 0, e.code\n"
        "heavy = [m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'scipy', 'pandas', 'mcap')]\n"
        "heavy += [m for m in sys.modules if m.startswith('antenna.reproduce.') and m != 'antenna.reproduce._result']\n"
        "print(heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_every_reproductions_help_says_what_of_the_paper_it_reproduces() -> None:
    from antenna.reproduce import REPRODUCTIONS

    for name, entry in REPRODUCTIONS.items():
        out = antenna("reproduce", name, "--help")
        assert out.returncode == 0
        assert entry.summary in " ".join(out.stdout.split()), name
        assert ("--trials TRIALS" in out.stdout) == (entry.default_trials is not None), name


def test_version_is_the_engines() -> None:
    import antenna as package

    out = antenna("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"antenna {package.__version__}"
