#!/usr/bin/env bash
# Build the release wheel as CI does: one abi3 wheel (CPython 3.10 and later) linked by zig
# against glibc 2.28, then checked by auditwheel (manylinux_2_28 or older, abi3) or this fails.
#
#   bash scripts/wheel.sh OUTDIR [--target TRIPLE]
#
# Installs its pinned tools (requirements-wheel.txt) into .venv, created as setup.sh does.
# --target cross-builds (aarch64-unknown-linux-gnu, say) on a machine whose rustup has that
# target's standard library (`rustup target add TRIPLE`). The CI machine has only
# x86_64-unknown-linux-gnu: rustup cannot fetch other targets' libraries there (and there is
# no rust-src to build them), so aarch64, macOS and Windows wheels are not built or checked
# there. A macOS or Windows wheel has no manylinux tag: only its abi3 tag is checked.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage() { echo "usage: bash scripts/wheel.sh OUTDIR [--target TRIPLE]" >&2; exit 2; }
OUT=""
TARGET=""
while [ $# -gt 0 ]; do
    case "$1" in
        --target) [ $# -ge 2 ] || usage; TARGET="$2"; shift 2 ;;
        --target=*) TARGET="${1#--target=}"; shift ;;
        -h|--help) usage ;;
        -*) echo "wheel.sh: unknown option $1" >&2; usage ;;
        *) [ -z "$OUT" ] || usage; OUT="$1"; shift ;;
    esac
done
[ -n "$OUT" ] || usage
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
cd "$ROOT"

if [ -n "$TARGET" ] && command -v rustup >/dev/null \
    && ! rustup target list --installed | grep -qx "$TARGET"; then
    echo "wheel.sh: rustup has no standard library for $TARGET: rustup target add $TARGET" >&2
    exit 1
fi

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
# shellcheck disable=SC1091
. .venv/bin/activate
python -m pip install --quiet --disable-pip-version-check -r requirements-wheel.txt

# A wheel left by an earlier build would be checked in place of this one.
rm -f "$OUT"/antenna-*.whl
# Linux: zig links against glibc 2.28's symbols. macOS and Windows wheels are built on their
# own systems, with no manylinux tag.
case "${TARGET:-$(uname -s | tr '[:upper:]' '[:lower:]')}" in
    *linux*) LINK=(--zig --compatibility manylinux_2_28) ;;
    *) LINK=() ;;
esac
# --strip: the line tables of the release profile are for the developers' backtraces; they
# would make the wheel several times larger (a 46 MB library, 6 MB stripped).
maturin build --release --strip ${LINK[@]+"${LINK[@]}"} --out "$OUT" ${TARGET:+--target "$TARGET"}

shopt -s nullglob
wheels=("$OUT"/antenna-*.whl)
[ ${#wheels[@]} = 1 ] || { echo "wheel.sh: expected one wheel in $OUT, found ${#wheels[@]}" >&2; exit 1; }
wheel="${wheels[0]}"
name="$(basename "$wheel")"
case "$name" in
    *-cp310-abi3-*) ;;
    *) echo "wheel.sh: $name is not an abi3 wheel for CPython 3.10+" >&2; exit 1 ;;
esac
case "$name" in
    *-manylinux_*|*-musllinux_*|*-linux_*)
        report="$(auditwheel show "$wheel")"
        echo "$report"
        # The most widely compatible tag auditwheel grants the wheel (its symbols' glibc).
        tag="$(grep -o '"manylinux_[0-9]*_[0-9]*_[a-z0-9_]*"' <<<"$report" | head -1 | tr -d '"')"
        python - "$name" "$tag" <<'PY'
import re
import sys

name, granted = sys.argv[1], sys.argv[2]


def glibc(tag: str) -> tuple[int, int] | None:
    match = re.search(r"manylinux_(\d+)_(\d+)_", tag)
    return (int(match[1]), int(match[2])) if match else None


for what, tag in (("auditwheel's tag", granted), ("the file's tag", name)):
    version = glibc(tag)
    if version is None or version > (2, 28):
        sys.exit(f"wheel.sh: {what} ({tag or 'none'}) is not manylinux_2_28 or older")
print(f"wheel.sh: {name}: abi3, and auditwheel grants {granted} (2_28 or older)")
PY
        ;;
    *) echo "wheel.sh: $name: abi3 (no auditwheel off Linux)" ;;
esac
