#!/usr/bin/env bash
# The timing-sensitive tests (paced runs, signals, the watchdog, live state, devices on loopback
# and pseudo-terminals) with both cores kept busy by other processes: no test may depend on the
# machine's load. Run after scripts/test.sh (it reuses its builds and its virtual environment).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
# shellcheck disable=SC1091
. .venv/bin/activate
busy=()
for _ in 1 2; do
    yes > /dev/null &
    busy+=("$!")
done
trap 'kill "${busy[@]}" 2>/dev/null || true' EXIT
# The workspace's builds of scripts/test.sh, so nothing is built again.
cargo test --workspace --locked --test cli --test robustness --test devices --test logs \
    --test telemetry --test runtime --test robot --test robot_faults --test netft --test serial_board
python -m pytest -q -p no:cacheprovider tests/test_ipc.py tests/test_cli.py tests/test_twin.py
