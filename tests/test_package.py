"""The package as it is shipped: one version, numpy its only core dependency, the extras, and
the benchmarks' binaries found (not built) or a typed error that says how to build them.

The wheel's own metadata is read when ``ANTENNA_WHEEL`` names a built wheel
(``bash scripts/wheel.sh OUTDIR``); otherwise the metadata comes from ``pyproject.toml``.
"""

from __future__ import annotations

import email.parser
import os
import re
import stat
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import pytest
import tomllib

import antenna
from antenna.bench import binaries, runtime

ROOT = Path(__file__).resolve().parents[1]
EXTRAS = {"plots", "live", "bench", "analysis", "sweep", "ray", "all"}


def _workspace_version() -> str:
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text())
    version: str = cargo["workspace"]["package"]["version"]
    return version


def _name(requirement: str) -> str:
    """The distribution a requirement names (PEP 508: the name comes first), normalised."""
    match = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", requirement)
    assert match, requirement
    return re.sub(r"[-_.]+", "-", match[1]).lower()


def _requirements() -> tuple[list[str], dict[str, list[str]]]:
    """The core requirements and each extra's, from the wheel if one is named, else pyproject."""
    wheel = os.environ.get("ANTENNA_WHEEL")
    if wheel:
        with zipfile.ZipFile(wheel) as archive:
            name = next(n for n in archive.namelist() if n.endswith(".dist-info/METADATA"))
            message = email.parser.Parser().parsestr(archive.read(name).decode())
        core: list[str] = []
        extras: dict[str, list[str]] = {extra: [] for extra in message.get_all("Provides-Extra") or []}
        for line in message.get_all("Requires-Dist") or []:
            extra = re.search(r"""extra\s*==\s*['"]([^'"]+)['"]""", line)
            (extras.setdefault(extra[1], []) if extra else core).append(line)
        return core, extras
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return list(project["dependencies"]), dict(project["optional-dependencies"])


def test_the_package_version_is_the_workspace_version() -> None:
    assert antenna.__version__ == _workspace_version()
    assert metadata.version("antenna") == _workspace_version()


def test_the_version_is_declared_once_and_taken_by_the_package() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "version" not in project and "version" in project["dynamic"]


@pytest.mark.skipif(not os.environ.get("ANTENNA_WHEEL"), reason="ANTENNA_WHEEL names no built wheel")
def test_the_wheel_is_one_abi3_wheel_of_the_workspace_version_with_both_licences() -> None:
    wheel = Path(os.environ["ANTENNA_WHEEL"])
    assert wheel.name.startswith(f"antenna-{_workspace_version()}-cp310-abi3-"), wheel.name
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
    licences = {Path(n).name for n in names if ".dist-info/licenses/" in n}
    assert {"LICENSE-MIT", "LICENSE-APACHE"} <= licences


def test_the_core_package_depends_on_numpy_alone() -> None:
    core, _ = _requirements()
    assert [_name(r) for r in core] == ["numpy"]


def test_each_extra_brings_its_packages_and_all_brings_every_extra() -> None:
    _, extras = _requirements()
    assert set(extras) == EXTRAS
    names = {extra: {_name(r) for r in requirements} for extra, requirements in extras.items()}
    assert names["plots"] == {"matplotlib"}
    assert names["live"] == {"iceoryx2"}
    assert names["bench"] == {"threadpoolctl", "scipy"}
    assert names["analysis"] == {"scipy", "pandas", "mcap", "zstandard", "mcap-ros2-support"}
    assert names["sweep"] == {"pandas", "pyarrow", "tomli"}  # tomli only before Python 3.11
    # Ray's extra brings the sweep's with it.
    assert names["ray"] == {"antenna", "ray"} and any("antenna[sweep]" in r for r in extras["ray"])
    # `all` names the package itself with the other extras.
    (everything,) = extras["all"]
    assert _name(everything) == "antenna"
    listed = re.search(r"\[([^\]]*)\]", everything)
    assert listed and {e.strip() for e in listed[1].split(",")} == EXTRAS - {"all"}


def test_the_live_extra_pins_the_iceoryx2_of_the_engines_crate() -> None:
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text())
    crate = cargo["workspace"]["dependencies"]["iceoryx2"].lstrip("=")
    _, extras = _requirements()
    (live,) = extras["live"]
    assert re.sub(r"\s|;.*", "", live) == f"iceoryx2=={crate}"


def _fake_antenna(folder: Path) -> Path:
    """An executable that answers `antenna run ... --stats-json PATH` with figures, and keeps
    its arguments beside them."""
    script = folder / "fake-antenna"
    script.write_text(
        "#!/usr/bin/env python3\n"
        "import json, sys\n"
        "args = sys.argv[1:]\n"
        "out = args[args.index('--stats-json') + 1]\n"
        "json.dump({'tick_work_p999_us': 40.0, 'args': args}, open(out, 'w'))\n"
    )
    script.chmod(script.stat().st_mode | stat.S_IXUSR)
    return script


def test_bench_runtime_runs_the_binary_that_antenna_bin_names(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = _fake_antenna(tmp_path)
    monkeypatch.setenv("ANTENNA_BIN", str(fake))
    assert binaries.find(binaries.ANTENNA) == fake
    stats = runtime._run(binaries.find(binaries.ANTENNA), 2.0, "relative", loaded=False)
    assert stats["args"][0] == "run" and stats["args"][stats["args"].index("--clock") + 1] == "relative"
    assert stats["tick_work_share"] == pytest.approx(0.04)


def test_a_binary_on_path_is_found_when_no_variable_names_one(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = _fake_antenna(tmp_path)
    fake.rename(tmp_path / "antenna")
    monkeypatch.delenv("ANTENNA_BIN", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert binaries.find(binaries.ANTENNA) == tmp_path / "antenna"


def test_a_checkouts_release_build_is_found_last(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    release = tmp_path / "target" / "release"
    release.mkdir(parents=True)
    _fake_antenna(tmp_path).rename(release / "antenna")
    monkeypatch.delenv("ANTENNA_BIN", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    monkeypatch.setattr(binaries, "_checkout", lambda: tmp_path)
    assert binaries.find(binaries.ANTENNA) == release / "antenna"


@pytest.mark.parametrize("binary", [binaries.ANTENNA, binaries.IPC_BENCH], ids=lambda b: b.name)
def test_a_binary_found_nowhere_is_a_typed_error_that_says_how_to_build_it(
    binary: binaries.Binary, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(binary.env, raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setattr(binaries, "_checkout", lambda: None)
    with pytest.raises(binaries.BinaryNotFound) as raised:
        binaries.find(binary)
    assert isinstance(raised.value, antenna.AntennaError)
    assert binary.build in str(raised.value) and binary.env in str(raised.value)


def test_a_variable_that_names_no_executable_is_refused_with_its_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    not_executable = tmp_path / "antenna"
    not_executable.write_text("")
    for named in (not_executable, tmp_path / "missing"):
        monkeypatch.setenv("ANTENNA_BIN", str(named))
        with pytest.raises(binaries.BinaryNotFound, match=f"ANTENNA_BIN={re.escape(str(named))} is not"):
            binaries.find(binaries.ANTENNA)


def test_bench_runtime_without_its_binary_is_one_line_and_a_failure_status(tmp_path: Path) -> None:
    env = os.environ | {"ANTENNA_BIN": str(tmp_path / "missing")}
    done = subprocess.run(
        [sys.executable, "-m", "antenna", "bench", "runtime", "--quick"], capture_output=True, text=True, env=env
    )
    assert done.returncode != 0
    assert "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert "ANTENNA_BIN" in done.stderr
