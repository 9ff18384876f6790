"""Matplotlib helpers. Figures are drawn off-screen (Agg) and saved as PNG."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (8.0, 5.0)) -> tuple[Any, Any]:
    return plt.subplots(rows, cols, figsize=size, squeeze=False)


def save(fig: Any, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
