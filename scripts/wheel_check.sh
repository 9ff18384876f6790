#!/usr/bin/env bash
# Install the wheel that scripts/wheel.sh built into a fresh virtual environment outside the
# repository and run, from there, what a new user would: the demo, a reproduction, read_log.
#
#   bash scripts/wheel_check.sh OUTDIR [--python PYTHON] [--no-constraints]
#
# The wheel comes with the extras those commands need (plots, analysis) at the versions of
# requirements-dev.txt; --no-constraints lets pip choose, for a Python those pins do not
# cover (3.10: numpy 2.4 needs 3.11). PYTHON makes the environment (python3 by default).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage() { echo "usage: bash scripts/wheel_check.sh OUTDIR [--python PYTHON] [--no-constraints]" >&2; exit 2; }
OUT=""
PYTHON=python3
CONSTRAINTS=(-c "$ROOT/requirements-dev.txt")
while [ $# -gt 0 ]; do
    case "$1" in
        --python) [ $# -ge 2 ] || usage; PYTHON="$2"; shift 2 ;;
        --no-constraints) CONSTRAINTS=(); shift ;;
        -h|--help) usage ;;
        -*) echo "wheel_check.sh: unknown option $1" >&2; usage ;;
        *) [ -z "$OUT" ] || usage; OUT="$1"; shift ;;
    esac
done
[ -n "$OUT" ] || usage
shopt -s nullglob
wheels=("$OUT"/antenna-*.whl)
[ ${#wheels[@]} = 1 ] || { echo "wheel_check.sh: expected one wheel in $OUT, found ${#wheels[@]}" >&2; exit 1; }
wheel="$(cd "$(dirname "${wheels[0]}")" && pwd)/$(basename "${wheels[0]}")"

TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
case "$TMP/" in
    "$ROOT"/*) echo "wheel_check.sh: the temporary directory $TMP is inside the repository" >&2; exit 1 ;;
esac
# Nothing of the repository's or the caller's environment may reach the fresh one.
unset PYTHONPATH VIRTUAL_ENV PYTHONHOME
export PYTHONNOUSERSITE=1
step() { echo "== wheel_check: $*"; }
timed() { local start=$SECONDS; "$@"; echo "   ($((SECONDS - start)) s)"; }

step "a fresh environment in $TMP with $(basename "$wheel")[plots,analysis]"
timed "$PYTHON" -m venv "$TMP/venv"
PY="$TMP/venv/bin/python"
timed "$PY" -m pip install --quiet --disable-pip-version-check "${CONSTRAINTS[@]}" "$wheel[plots,analysis]"

cd "$TMP"
step "antenna is imported from the environment, not the repository"
"$PY" - "$TMP/venv" "$ROOT" <<'PY'
import sys
from pathlib import Path

import antenna

venv, root = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
where = Path(antenna.__file__).resolve()
print(f"   antenna {antenna.__version__} from {where}")
if not where.is_relative_to(venv) or where.is_relative_to(root):
    sys.exit(f"wheel_check.sh: antenna was imported from {where}, not from {venv}")
PY

step "python -m antenna demo --out demo"
timed "$PY" -m antenna demo --out "$TMP/demo"
step "python -m antenna reproduce table3"
timed "$PY" -m antenna reproduce table3
step "antenna.read_log of the demo's log"
"$PY" - "$TMP/demo" <<'PY'
import sys
from pathlib import Path

import antenna

logs = sorted(Path(sys.argv[1]).glob("*.mcap"))
if not logs:
    sys.exit(f"wheel_check.sh: the demo wrote no MCAP log in {sys.argv[1]}")
log = antenna.read_log(logs[0])
if len(log.states) == 0:
    sys.exit(f"wheel_check.sh: {logs[0].name} has no states")
print(f"   {logs[0].name}: {len(log.states)} states")
PY
step "passed"
