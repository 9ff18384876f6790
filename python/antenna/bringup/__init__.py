"""Bringing up any antenna, one step a command (issue 23), the same on the robot and the twin.

1. Run the identification experiment: ``antenna run --experiment identify --record LOG`` on
   the robot, or :func:`run_identification_experiment` (``python -m antenna experiment
   identify``) on a twin.
2. :func:`identify` the log: the motors of eq. (1), the beam's modes, its rigidity, density and
   tip mass, each with its uncertainty; a configuration written, or refused with the reason.
3. :func:`design` its controllers: the inner loops by pole placement, the outer loop by the
   paper's procedure (section 3.2.2), with margins, poles and plots.
4. Run the free moves (``antenna run --experiment free_moves``, :func:`run_free_moves`) and
   :func:`calibrate` the detectors' thresholds and mu of eq. (13) from their log.
5. :func:`verify` the configuration on its twin against limits the user sets, before anything
   moves the real antenna.

The package needs the ``analysis`` extra (scipy).
"""

from __future__ import annotations

# The functions bind over their modules' names (``antenna.bringup.design`` is the function).
from antenna.bringup.calibrate import Calibration, CalibrationRefused, calibrate, run_free_moves
from antenna.bringup.design import Design, DesignError, design
from antenna.bringup.identify import (
    Identification,
    IdentificationRefused,
    identify,
    run_identification_experiment,
)
from antenna.bringup.verify import Limits, Verification, verify

__all__ = [
    "Calibration",
    "CalibrationRefused",
    "Design",
    "DesignError",
    "Identification",
    "IdentificationRefused",
    "Limits",
    "Verification",
    "calibrate",
    "design",
    "identify",
    "run_free_moves",
    "run_identification_experiment",
    "verify",
]
