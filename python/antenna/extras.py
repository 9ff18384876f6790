"""Optional dependencies: the core wheel needs numpy only; the rest come with extras.

>>> plt = require("matplotlib.pyplot", extra="plots", feature="drawing a figure")  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["MissingExtra", "require"]


class MissingExtra(ImportError):
    """A feature needs a package that comes with one of antenna's extras, and it is not installed.

    Parameters
    ----------
    extra
        The extra that brings the package (``plots``, ``live``, ``bench``, ``analysis``).
    module
        The module that could not be imported.
    feature
        What the caller was doing, for the message.
    """

    def __init__(self, extra: str, module: str, feature: str) -> None:
        self.extra = extra
        self.module = module
        self.feature = feature
        super().__init__(f"{feature} needs {module.split('.')[0]}: pip install 'antenna[{extra}]'")


def require(module: str, *, extra: str, feature: str) -> ModuleType:
    """Import ``module``, or raise :class:`MissingExtra` naming the extra that brings it.

    Parameters
    ----------
    module
        The dotted module name, for example ``"matplotlib.figure"``.
    extra
        The extra of antenna that installs it.
    feature
        What needs it, said in the error (for example ``"drawing Fig. 7"``).

    Returns
    -------
    ModuleType
        The imported module.

    Raises
    ------
    MissingExtra
        When the module (or a package it needs) is not installed.
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as error:
        raise MissingExtra(extra, error.name or module, feature) from error
