"""What a reproduction returns: the paper's values beside ours, its figures and the files it wrote.

Imports neither matplotlib nor pandas: a figure arrives drawn, and pandas is imported by
:meth:`Reproduction.to_pandas` only.
"""

from __future__ import annotations

import html
import json
import math
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from antenna.extras import MissingExtra, require

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["Reproduction", "check_arguments", "drawn", "flatten", "write_json"]

# Headline numbers a repr shows; the rest is in to_dict() and _repr_html_.
REPR_NUMBERS = 3


def flatten(value: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """The leaves of nested dicts and lists, each with its path (``"r.90.mean_ms"``, ``"z_mm[2]"``).

    Parameters
    ----------
    value
        A nested structure of dicts, lists and tuples.
    prefix
        The path of ``value`` itself.

    Returns
    -------
    Iterator[tuple[str, Any]]
        ``(path, leaf)`` pairs, in the structure's order.
    """
    if isinstance(value, dict):
        for key, item in value.items():
            yield from flatten(item, f"{prefix}.{key}" if prefix else str(key))
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            yield from flatten(item, f"{prefix}[{i}]")
    else:
        yield prefix, value


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _short(x: Any) -> str:
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def _jsonable(value: Any) -> Any:
    """Paths as strings: the JSON holds where the files went as text."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return str(value) if isinstance(value, Path) else value


def write_json(result: Reproduction | dict[str, Any], path: str | Path) -> Path:
    """Write a result (a :class:`Reproduction` or a dict) as indented JSON with sorted keys.

    Parameters
    ----------
    result
        What to write; a reproduction is written as its :meth:`Reproduction.to_dict`.
    path
        The file; its folder is made when missing.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    OSError
        When the file cannot be written.
    """
    data = result.to_dict() if isinstance(result, Reproduction) else result
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_jsonable(data), indent=2, sort_keys=True) + "\n")
    return path


def check_arguments(*, seed: int | None = None, trials: int | None = None) -> None:
    """Refuse a reproduction's arguments that cannot run, with a one-line message.

    Parameters
    ----------
    seed
        The first seed, where the reproduction has one (None: not checked).
    trials
        Trials per case, where it has them (None: not checked).

    Raises
    ------
    ValueError
        When ``trials`` is below 1 or ``seed`` below 0.
    """
    if trials is not None and trials < 1:
        raise ValueError(f"trials must be at least 1, got {trials}")
    if seed is not None and seed < 0:
        raise ValueError(f"the seed must be at least 0, got {seed}")


@dataclass
class Reproduction:
    """One reproduction's result: the paper's values and ours in the same shape, with units in
    the key names (``mean_ms``, ``peaks_rad_s``), the figures it drew and the files it wrote.

    Parameters
    ----------
    name
        The reproduction's name, as ``python -m antenna reproduce NAME``.
    title
        What of the paper it reproduces, e.g. ``"Table 5: contact detection times ..."``.
    paper
        The paper's values (or, beyond the paper, the targets), nested dicts; None when there
        are none.
    ours
        Ours, in the same shape as ``paper``.
    details
        The rest of the JSON: seeds, configuration, other columns, what is not reproduced, and
        where the files went (``figure``, ``figures``, ``log``), as before results were values.
    figures
        The figures drawn, by file stem (``{"fig4": Figure}``); empty when none.
    files
        Every file written (figures, logs), in the order written.
    """

    name: str
    title: str
    paper: Any
    ours: Any
    details: dict[str, Any] = field(default_factory=dict)
    figures: dict[str, Figure] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)

    @property
    def figure(self) -> Figure | None:
        """The main figure (the first drawn).

        Returns
        -------
        Figure or None
            None when the reproduction draws none (or matplotlib is not installed).
        """
        return next(iter(self.figures.values()), None)

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``--json``: ``paper``, ``ours`` and the details, as plain data.

        Returns
        -------
        dict[str, Any]
            ``{"paper": ..., "ours": ..., **details}`` (no ``paper`` when there is none).
        """
        data: dict[str, Any] = {} if self.paper is None else {"paper": self.paper}
        data["ours"] = self.ours
        data.update(self.details)
        jsonable: dict[str, Any] = _jsonable(data)
        return jsonable

    def __getitem__(self, key: str) -> Any:
        """``result["ours"]``: the key of :meth:`to_dict`, for code written when results were dicts.

        Parameters
        ----------
        key
            A top-level key of the JSON.

        Returns
        -------
        Any
            Its value.

        Raises
        ------
        KeyError
            When the JSON has no such key.
        """
        return self.to_dict()[key]

    def write_json(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON (what ``--json PATH`` writes).

        Parameters
        ----------
        path
            The file; its folder is made when missing.

        Returns
        -------
        Path
            The file written.

        Raises
        ------
        OSError
            When the file cannot be written.
        """
        return write_json(self, path)

    def save(self, out: str | Path, formats: Sequence[str] = ("png",)) -> list[Path]:
        """Save every figure in ``out`` as ``STEM.FORMAT`` for each format (png, pdf, svg).

        Parameters
        ----------
        out
            The folder; made when missing.
        formats
            File formats matplotlib writes; PNG at 200 dpi.

        Returns
        -------
        list[Path]
            The files written (also appended to :attr:`files`).

        Raises
        ------
        ValueError
            When a format is not one matplotlib writes.
        OSError
            When a file cannot be written.
        """
        from antenna import plots

        written: list[Path] = []
        for stem, figure in self.figures.items():
            written += plots.save(figure, Path(out) / stem, formats)
        self.files += written
        return written

    def rows(self) -> list[tuple[str, Any, Any]]:
        """Every flattened key of ``paper`` and ``ours`` with both values (None where one lacks it).

        Returns
        -------
        list[tuple[str, Any, Any]]
            ``(key, paper, ours)``, the paper's keys first in their order, then ours' others.
        """
        paper = dict(flatten(self.paper)) if self.paper is not None else {}
        ours = dict(flatten(self.ours))
        keys = list(paper) + [k for k in ours if k not in paper]
        return [(k, paper.get(k), ours.get(k)) for k in keys]

    # Any, not pandas.DataFrame: pandas is an extra and the project's mypy has no pandas stubs.
    def to_pandas(self) -> Any:
        """The paper's values and ours as a table: one row per flattened key.

        Returns
        -------
        pandas.DataFrame
            Indexed by the key (``quantity``), columns ``paper`` and ``ours``.

        Raises
        ------
        antenna.MissingExtra
            When pandas is not installed (``pip install 'antenna[analysis]'``).
        """
        pandas = require("pandas", extra="analysis", feature="Reproduction.to_pandas")
        rows = self.rows()
        return pandas.DataFrame(
            {"paper": [p for _, p, _ in rows], "ours": [o for _, _, o in rows]},
            index=pandas.Index([k for k, _, _ in rows], name="quantity"),
        )

    def __repr__(self) -> str:
        both = [(k, p, o) for k, p, o in self.rows() if _number(p) and _number(o)][:REPR_NUMBERS]
        numbers = "; ".join(f"{k} paper {_short(p)} ours {_short(o)}" for k, p, o in both)
        if not both:
            numbers = "; ".join(f"{k} {_short(o)}" for k, o in flatten(self.ours) if _number(o))
            numbers = "; ".join(numbers.split("; ")[:REPR_NUMBERS])
        figures = f", figures {list(self.figures)}" if self.figures else ""
        files = f", {len(self.files)} files" if self.files else ""
        return f"<Reproduction {self.name}: {self.title} | {numbers}{figures}{files}>"

    def _repr_html_(self) -> str:
        cells = "".join(
            f"<tr><td><code>{html.escape(k)}</code></td><td>{html.escape(_short(p)) if p is not None else ''}</td>"
            f"<td>{html.escape(_short(o)) if o is not None else ''}</td></tr>"
            for k, p, o in self.rows()
        )
        return (
            f"<p><b>{html.escape(self.name)}</b>: {html.escape(self.title)}</p>"
            f"<table><thead><tr><th>quantity</th><th>paper</th><th>ours</th></tr></thead>"
            f"<tbody>{cells}</tbody></table>"
        )


def drawn(draw: Callable[[], dict[str, Figure]], name: str) -> dict[str, Figure]:
    """The figures ``draw`` makes, or none when matplotlib is not installed (said on stderr):
    the numbers of a reproduction need numpy only.

    Parameters
    ----------
    draw
        Draws the figures, by file stem.
    name
        The reproduction, for the message.

    Returns
    -------
    dict[str, Figure]
        The figures, or an empty dict without the ``plots`` extra.
    """
    try:
        return draw()
    except MissingExtra as error:
        print(f"{name}: no figure: {error}", file=sys.stderr)
        return {}
