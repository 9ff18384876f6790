"""The fuzz suite, bounded in time: every suite at once, one report, a failing exit on any fault.

- the Rust suites (``cargo run --release -p antenna-hw --example fuzz``): serial streams and
  commands, Net F/T datagrams and sequences over loopback, configurations (TOML text, TOML and
  JSON documents), damaged logs (cuts, bit flips, overwritten runs, copied and dropped chunks,
  every intact chunk's states counted against the written ones);
- the Python suite (``scripts/fuzz_api.py``): configuration dicts and hostile calls of the
  bindings, each in a worker process so that a crash of the interpreter is counted.

The two run side by side, each for ``--seconds``. The example is built by the tests' release
build (``antenna.bench.binaries.RELEASE_BUILD``, with the robot's binary). Writes the
report to ``--out`` (default ``target/fuzz/report.json``), prints a table of it, and exits 1 if
any count of a crash, a hang, an unclear error or a lost or wrong state is above zero (or a
suite did not report), 0 otherwise::

    python scripts/fuzz.py --seconds 120 [--seed N] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from antenna.bench.binaries import RELEASE_BUILD

ROOT = Path(__file__).resolve().parent.parent
#: The counts that must be zero.
FAILURES = ("crashes", "hangs", "unclear_errors", "states_lost", "wrong_states")


def rows(report: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """Every category's counts, named ``suite/category``: the Rust suites' (drivers, configs
    and logs) and the Python suite's (config_dicts, api_calls)."""
    out: list[tuple[str, dict[str, Any]]] = []
    rust = report.get("rust", {})
    for suite in ("drivers", "configs"):
        for category, counts in rust.get(suite, {}).items():
            out.append((f"{suite}/{category}", counts))
    if "logs" in rust:
        out.append(("logs/damaged_logs", rust["logs"]))
    for category in ("config_dicts", "api_calls"):
        if category in report.get("python", {}):
            out.append((f"python/{category}", report["python"][category]))
    return out


def failures(report: dict[str, Any]) -> list[str]:
    """What makes the run fail, in words (nothing: it passed)."""
    out = [f"the {suite} suite did not report" for suite in ("rust", "python") if suite not in report]
    for name, counts in rows(report):
        out += [f"{name}: {key} = {counts[key]}" for key in FAILURES if counts.get(key, 0)]
    return out


def table(report: dict[str, Any]) -> str:
    lines = [
        "| category | inputs | crashes | hangs | unclear errors | states lost (of recoverable) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, c in rows(report):
        lost = f"{c['states_lost']} (of {c['states_recoverable']:,})" if "states_lost" in c else ""
        lines.append(f"| {name} | {c['inputs']:,} | {c['crashes']} | {c['hangs']} | {c['unclear_errors']} | {lost} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=120.0, help="each suite's time (default 120)")
    parser.add_argument("--seed", type=int, default=None, help="repeat a run (default: the time)")
    parser.add_argument("--out", type=Path, default=ROOT / "target" / "fuzz" / "report.json")
    args = parser.parse_args(argv)
    if not 0 < args.seconds <= 1e5:
        parser.error("--seconds must be in (0, 1e5]")
    seed = args.seed if args.seed is not None else time.time_ns() % (1 << 32)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    # The tests' release build, the same command: nothing is built again after them.
    subprocess.run(RELEASE_BUILD, cwd=ROOT, check=True)
    rust_json, python_json = args.out.with_suffix(".rust.json"), args.out.with_suffix(".python.json")
    for stale in (rust_json, python_json):
        stale.unlink(missing_ok=True)
    seconds, seed_arg = str(args.seconds), str(seed)
    rust = subprocess.Popen(
        [
            str(ROOT / "target/release/examples/fuzz"),
            "--seconds",
            seconds,
            "--seed",
            seed_arg,
            "--json",
            str(rust_json),
        ],
        stdout=subprocess.DEVNULL,
    )
    python = subprocess.Popen(
        [sys.executable, str(ROOT / "scripts/fuzz_api.py"), "--seconds", seconds, "--seed", seed_arg]
        + ["--json", str(python_json)],
        stdout=subprocess.DEVNULL,
    )
    statuses = {"rust": rust.wait(), "python": python.wait()}
    report: dict[str, Any] = {"seed": seed, "seconds": args.seconds, "exit_status": statuses}
    for suite, path in (("rust", rust_json), ("python", python_json)):
        if path.exists():
            report[suite] = json.loads(path.read_text())
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(table(report))
    wrong = failures(report) + [f"the {s} suite exited with {c}" for s, c in statuses.items() if c != 0]
    for why in wrong:
        print(f"fuzz: {why}", file=sys.stderr)
    print(f"fuzz: seed {seed}, {args.seconds} s a suite; the report is {args.out}", file=sys.stderr)
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main())
