#!/usr/bin/env bash
# Set up and run every test: the Rust workspace, then the Python suite.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cargo test --workspace --locked
# The slowest tests, named in every log: where the suite's time goes.
python -m pytest --durations=15
