"""A 2-DOF robotic sensing antenna: the Rust engine, from Python.

Everything numerical runs in the compiled engine (``antenna._engine``); this package adds
experiments, the paper's reproductions, plots and the command line.

>>> import antenna
>>> twin = antenna.Twin(antenna.Config())
>>> twin.natural_frequencies()[:3]  # doctest: +SKIP
array([ 16.4...,  103.2...,  289.1...])
"""

from antenna import objects
from antenna._engine import (
    Config,
    ConfigError,
    InputError,
    Twin,
    TwinStopped,
    __version__,
    beam_theory,
    paper_eq2_modes,
    point_to_point,
)

__all__ = [
    "Config",
    "ConfigError",
    "InputError",
    "Twin",
    "TwinStopped",
    "__version__",
    "beam_theory",
    "objects",
    "paper_eq2_modes",
    "point_to_point",
]
