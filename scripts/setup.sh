#!/usr/bin/env bash
# Create .venv (once), install the pinned tools, and build the engine into it.
# Sourced by the other scripts; safe to run again (only rebuilds what changed).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
# shellcheck disable=SC1091
. .venv/bin/activate
python -m pip install --quiet --disable-pip-version-check -r requirements-dev.txt
# The engine is one abi3 library (_engine.abi3.so); a version-tagged one left by an older
# build would be imported before it.
rm -f python/antenna/_engine.cpython-*.so
maturin develop --release --quiet
