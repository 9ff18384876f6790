#!/usr/bin/env bash
# Set up and run every test: the Rust workspace, then the Python suite.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cargo test --workspace --locked
# The slowest tests, named in every log: where the suite's time goes.
# Most tests are one thread: a worker a core, each test file on one worker (--dist loadfile),
# so a module's fixtures run once.
python -m pytest -n auto --dist loadfile --durations=15
