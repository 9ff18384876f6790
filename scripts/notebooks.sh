#!/usr/bin/env bash
# Run the notebooks (notebooks/*.ipynb) as tests with nbmake: each must run without an error,
# its asserts included, within the timeout. Sets up .venv and the engine first.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
python -m pytest --nbmake notebooks --nbmake-timeout=300 "$@"
