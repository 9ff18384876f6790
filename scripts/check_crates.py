#!/usr/bin/env python3
"""Hold the crates to the architecture and to their dependencies (run by .ci/run):

- each crate's declared `rust-version` is the newest one its dependencies declare (a lower one
  would promise a toolchain the build cannot use, a higher one would refuse toolchains for
  nothing);
- the core and the twin depend on neither iceoryx2 nor mcap (the twin is a backend like any
  other; the world's I/O lives in antenna-hw).

Reads `cargo metadata` and `cargo tree`; exits 1 with each problem named."""

from __future__ import annotations

import json
import subprocess
import sys

# Crates that must not reach the world's I/O, and what that I/O is.
ISOLATED = {"antenna-core": ("iceoryx2", "mcap"), "antenna-twin": ("iceoryx2", "mcap")}


def version_key(v: str) -> tuple[int, ...]:
    parts = [int(x) for x in v.split(".")]
    return tuple(parts + [0] * (3 - len(parts)))


def main() -> int:
    meta = json.loads(
        subprocess.run(
            ["cargo", "metadata", "--format-version", "1", "--locked"], capture_output=True, text=True, check=True
        ).stdout
    )
    members = {p["id"] for p in meta["packages"] if p["id"] in set(meta["workspace_members"])}
    versions = {(p["name"], p["version"]): p.get("rust_version") for p in meta["packages"]}
    problems = []
    for package in (p for p in meta["packages"] if p["id"] in members):
        name = package["name"]
        tree = subprocess.run(
            ["cargo", "tree", "-p", name, "-e", "normal,build", "--prefix", "none", "--locked"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        deps = {tuple(line.split()[:2]) for line in tree.splitlines() if line.strip()}
        deps = {(n, v.lstrip("v")) for n, v in deps if n != name}
        needed = max(
            ((versions.get(d) or "0", d) for d in deps if not d[0].startswith("antenna")),
            key=lambda t: version_key(t[0]),
        )
        declared = package.get("rust_version") or "0"
        if version_key(declared) != version_key(needed[0]):
            problems.append(
                f"{name} declares rust-version {declared}; its dependencies need {needed[0]} ({needed[1][0]})"
            )
        for banned in ISOLATED.get(name, ()):
            if any(n == banned for n, _ in deps):
                problems.append(f"{name} depends on {banned}, which belongs to antenna-hw")
    for p in problems:
        print(f"check_crates: {p}", file=sys.stderr)
    if not problems:
        print(
            f"check_crates: {len(members)} crates: rust-version as their dependencies need; core and twin free of I/O"
        )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
