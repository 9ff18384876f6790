#!/usr/bin/env python3
"""Compare two reproductions' JSON (``python -m antenna reproduce NAME --json PATH``) leaf by
leaf: every number that differs by more than ``--rtol`` (relative, 1e-9 by default), every other
value that differs, and every key one side lacks. Exits 1 when anything differs.

    python scripts/compare_json.py before/table5.json after/table5.json
    python scripts/compare_json.py before/ after/        # every NAME.json of both folders
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

# Paths the comparison does not read: where the run put its files, not what it computed.
SKIPPED = ("log", "figure", "figures")


def differences(a: Any, b: Any, rtol: float, path: str = "") -> Iterator[str]:
    if path.rsplit(".", 1)[-1] in SKIPPED:
        return
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            where = f"{path}.{key}" if path else str(key)
            if key not in b:
                yield f"{where}: only before"
            elif key not in a:
                yield f"{where}: only after"
            else:
                yield from differences(a[key], b[key], rtol, where)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield f"{path}: {len(a)} items before, {len(b)} after"
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            yield from differences(x, y, rtol, f"{path}[{i}]")
    elif isinstance(a, int | float) and isinstance(b, int | float) and not isinstance(a, bool):
        if math.isnan(a) and math.isnan(b):
            return
        scale = max(abs(a), abs(b))
        if abs(a - b) > rtol * scale:
            relative = abs(a - b) / scale if scale else math.inf
            yield f"{path}: {a!r} -> {b!r} ({relative:.2e} relative)"
    elif a != b:
        yield f"{path}: {a!r} -> {b!r}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--rtol", type=float, default=1e-9)
    args = parser.parse_args(argv)
    before, after = Path(args.before), Path(args.after)
    pairs = (
        [(before / p.name, p) for p in sorted(after.glob("*.json")) if (before / p.name).exists()]
        if before.is_dir()
        else [(before, after)]
    )
    found = 0
    for a, b in pairs:
        diffs = list(differences(json.loads(a.read_text()), json.loads(b.read_text()), args.rtol))
        found += len(diffs)
        print(f"{b.stem}: {'the same' if not diffs else f'{len(diffs)} differences'} (rtol {args.rtol:g})")
        for d in diffs:
            print(f"  {d}")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
