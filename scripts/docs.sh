#!/usr/bin/env bash
# Build the documentation site into OUT (default target/site) with warnings as errors.
# Installs its pinned tools (docs/requirements.txt) into .venv, as scripts/setup.sh does. The
# engine need not be built: the reference is read from the sources, the compiled engine's from
# its stubs (python/antenna/_engine.pyi).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-$ROOT/target/site}"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
cd "$ROOT"
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
# shellcheck disable=SC1091
. .venv/bin/activate
python -m pip install --quiet --disable-pip-version-check -r docs/requirements.txt
# Material's banner about its successor is not a warning about these docs.
NO_MKDOCS_2_WARNING=1 python -m mkdocs build --strict --clean --config-file mkdocs.yml -d "$OUT"
# griffe reads the stubs only when they sit beside the package's sources: check it did.
if ! grep -q "through the robot" "$OUT/api/engine/index.html"; then
    echo "docs: the compiled engine's page lacks its stubs' docstrings" >&2
    exit 1
fi
echo "docs: built in $OUT"
