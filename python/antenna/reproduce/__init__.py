"""Reproductions of the paper's figures and tables on the twin.

Each is ``python -m antenna reproduce NAME [--json PATH] [--out DIR] [--seed S]``: it prints the
paper's values beside ours, draws the figure, and with ``--json`` writes
``{"paper": ..., "ours": ..., ...}`` with the same shape under both keys.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from antenna.reproduce import (
    contact_tables,
    exploration_tables,
    fig4,
    fig6,
    fig7,
    friction_contact,
    observer,
    recognition,
    table3,
    table4,
)

REPRODUCTIONS: dict[str, Callable[..., dict[str, Any]]] = {
    "fig4": fig4.reproduce,
    "fig6": fig6.reproduce,
    "fig7": fig7.reproduce,
    "table3": table3.reproduce,
    "table4": table4.reproduce,
    "table5": contact_tables.table5,
    "table6": contact_tables.table6,
    "table9": contact_tables.table9,
    "false_detections": contact_tables.false_detections,
    "table7": exploration_tables.table7,
    "table8": exploration_tables.table8,
    "observer": observer.reproduce,
    "friction_contact": friction_contact.reproduce,
    "recognition": recognition.reproduce,
}

#: Trials per case where a reproduction's own default differs from the command's (10).
DEFAULT_TRIALS: dict[str, int] = {"recognition": recognition.DEFAULT_POSES}


def write_json(result: dict[str, Any], path: str | Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
