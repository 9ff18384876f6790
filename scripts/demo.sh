#!/usr/bin/env bash
# Set up and run the main job: the antenna demo (writes its report under out/demo).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
python -m antenna demo --out out/demo "$@"
