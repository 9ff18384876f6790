"""The Rust binaries the benchmarks run (``antenna``, the ``ipc_bench`` example), found, not built.

A benchmark run from a wheel has no Cargo workspace to build in, so each binary is looked for
in order: its environment variable (``ANTENNA_BIN``, ``ANTENNA_IPC_BENCH_BIN``), then ``PATH``,
then the ``target/release`` of the checkout this package runs from, if it runs from one.
Nothing found is a :class:`BinaryNotFound` that says how to build it.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from antenna._engine import AntennaError

__all__ = ["ANTENNA", "IPC_BENCH", "RELEASE_BUILD", "Binary", "BinaryNotFound", "find"]


class BinaryNotFound(AntennaError, FileNotFoundError):
    """A benchmark's Rust binary is nowhere it is looked for; the message says how to build it."""


@dataclass(frozen=True)
class Binary:
    """A binary a benchmark runs.

    Parameters
    ----------
    name
        Its file name, looked for on ``PATH``.
    env
        The environment variable that names it first.
    release_path
        Where it is under a checkout's ``target/release``.
    build
        The command that builds it, from the checkout.
    """

    name: str
    env: str
    release_path: str
    build: str


ANTENNA = Binary("antenna", "ANTENNA_BIN", "antenna", "cargo build --release -p antenna-cli")
#: The checkout's one release build of the robot's binary and the fuzz suite's example, which the
#: tests and ``scripts/fuzz.py`` both run: built apart, cargo resolves their crates' features
#: apart and builds every crate they share twice (some two minutes on two cores).
RELEASE_BUILD = ("cargo", "build", "--release", "--locked", "--bin", "antenna", "--example", "fuzz")
IPC_BENCH = Binary(
    name="ipc_bench",
    env="ANTENNA_IPC_BENCH_BIN",
    release_path="examples/ipc_bench",
    build="cargo build --release -p antenna-hw --example ipc_bench",
)


def _checkout() -> Path | None:
    """The Cargo workspace this package runs from (``python/antenna/bench`` inside it), if any."""
    root = Path(__file__).resolve().parents[3]
    if (root / "Cargo.toml").is_file() and (root / "crates" / "antenna-cli").is_dir():
        return root
    return None


def _executable(path: Path) -> bool:
    return path.is_file() and os.access(path, os.X_OK)


def find(binary: Binary) -> Path:
    """The path of ``binary``: its environment variable, then ``PATH``, then the checkout's build.

    Parameters
    ----------
    binary
        :data:`ANTENNA` or :data:`IPC_BENCH`.

    Returns
    -------
    Path
        An executable file.

    Raises
    ------
    BinaryNotFound
        When the environment variable names no executable file, or the binary is nowhere.
    """
    named = os.environ.get(binary.env)
    if named:
        path = Path(named)
        if not _executable(path):
            raise BinaryNotFound(f"{binary.env}={named} is not an executable file")
        return path
    on_path = shutil.which(binary.name)
    if on_path is not None:
        return Path(on_path)
    root = _checkout()
    if root is not None and _executable(root / "target" / "release" / binary.release_path):
        return root / "target" / "release" / binary.release_path
    raise BinaryNotFound(
        f"the {binary.name} binary was not found ({binary.env}, PATH, a checkout's target/release): "
        f"build it with `{binary.build}` in the repository and set {binary.env} to it"
    )
