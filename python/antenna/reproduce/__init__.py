"""Reproductions of the paper's figures and tables on the twin.

Each is ``python -m antenna reproduce NAME [--json PATH] [--out DIR] [--seed S] [--trials N]``,
or from Python ``load(NAME)(out=None, seed=0, trials=N)``: it prints the paper's values beside
ours, draws the figure and returns a :class:`Reproduction`, whose ``to_dict()`` is
``{"paper": ..., "ours": ..., ...}`` with the same shape under both keys.

Importing this package imports no reproduction (nor matplotlib, nor scipy): :data:`REPRODUCTIONS`
says what each is, and :func:`load` imports one when it is asked for.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from antenna.reproduce._result import Reproduction, check_arguments, write_json

__all__ = ["DEFAULT_TRIALS", "REPRODUCTIONS", "Entry", "Reproduction", "check_arguments", "load", "write_json"]


@dataclass(frozen=True)
class Entry:
    """One reproduction in the registry, known without importing it.

    Parameters
    ----------
    module
        The module that holds it (``"antenna.reproduce.fig4"``).
    function
        Its function's name in that module.
    summary
        What of the paper it reproduces, in one line (``--help``).
    default_trials
        Trials per case by default, or None when it has no trials.
    """

    module: str
    function: str
    summary: str
    default_trials: int | None = None

    def load(self) -> Callable[..., Reproduction]:
        """Import the module and return the function.

        Returns
        -------
        Callable[..., Reproduction]
            ``f(out=None, seed=0, trials=..., formats=("png",), progress=True)``.
        """
        function: Callable[..., Reproduction] = getattr(importlib.import_module(self.module), self.function)
        return function

    def __call__(self, **kwargs: Any) -> Reproduction:
        """Load and run it (``REPRODUCTIONS[name](out=..., seed=...)``, as when it was a function).

        Parameters
        ----------
        **kwargs
            The reproduction's arguments.

        Returns
        -------
        Reproduction
            Its result.
        """
        return self.load()(**kwargs)


def _entry(module: str, function: str, summary: str, default_trials: int | None = None) -> Entry:
    return Entry(f"antenna.reproduce.{module}", function, summary, default_trials)


REPRODUCTIONS: dict[str, Entry] = {
    "fig4": _entry("fig4", "reproduce", "Fig. 4, eq. (2): the beam's modes identified from a chirp"),
    "fig6": _entry("fig6", "reproduce", "Fig. 6: Nyquist diagram and margins of the outer loop"),
    "fig7": _entry("fig7", "reproduce", "Fig. 7: 45 degree moves, residual vibration, damping (80 s)"),
    "table3": _entry("table3", "reproduce", "Table 3: the inner loops' controllers of eq. (4)"),
    "table4": _entry("table4", "reproduce", "Table 4, Figs. 8-9: errors of the position estimator (19)"),
    "table5": _entry("contact_tables", "table5", "Table 5, Figs. 12-13: contact detection delays", 10),
    "table6": _entry("contact_tables", "table6", "Table 6: the contact point by eq. (18)"),
    "table9": _entry("contact_tables", "table9", "Table 9, Fig. 16: the four detectors' delays in one hit"),
    "false_detections": _entry(
        "contact_tables", "false_detections", "Figs. 12b-13b: false detections in free movements", 10
    ),
    "table7": _entry("exploration_tables", "table7", "Table 7, Fig. 14: mapping the slotted cylinder, 20 mm", 10),
    "table8": _entry("exploration_tables", "table8", "Table 8, Fig. 15: mapping the slotted cylinder, 10 mm", 10),
    "observer": _entry("observer", "reproduce", "beyond the paper: a dynamic observer beside eq. (19)"),
    "friction_contact": _entry(
        "friction_contact", "reproduce", "beyond the paper: the contact point from the wrench, with friction"
    ),
    "recognition": _entry("recognition", "reproduce", "beyond the paper: recognising objects by touch", 20),
}

#: Trials per case of each reproduction that has trials (the command's ``--trials`` default).
DEFAULT_TRIALS: dict[str, int] = {
    name: entry.default_trials for name, entry in REPRODUCTIONS.items() if entry.default_trials is not None
}


def load(name: str) -> Callable[..., Reproduction]:
    """The reproduction called ``name``, imported now.

    Parameters
    ----------
    name
        A key of :data:`REPRODUCTIONS`.

    Returns
    -------
    Callable[..., Reproduction]
        ``f(out=None, seed=0, trials=..., formats=("png",), progress=True) -> Reproduction``.

    Raises
    ------
    ValueError
        When there is no reproduction of that name.
    """
    if name not in REPRODUCTIONS:
        raise ValueError(f"no reproduction {name!r}: one of {', '.join(sorted(REPRODUCTIONS))}")
    return REPRODUCTIONS[name].load()
