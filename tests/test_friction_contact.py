"""The contact point from the whole wrench and the beam's deflection
(antenna_core::estimation::wrench_contact) beside eq. (18), on the engine's slow taps of Table 6's
cylinders on the laboratory profile (friction 0.3, noise on)."""

from __future__ import annotations

import numpy as np
import pytest

from antenna.reproduce import Reproduction, friction_contact


@pytest.fixture(scope="module")
def taps() -> Reproduction:
    return friction_contact.reproduce(out=None, progress=False)


def test_on_sliding_contacts_the_point_is_within_5_mm_and_half_eq18s_error(taps: Reproduction) -> None:
    # Done when: with friction 0.3, contacts that slid along the rod, 0.4-0.95 of the length,
    # 45-90 degrees: the median error at most 5 mm and at most half of eq. (18)'s, same taps.
    ours = taps.ours
    assert ours["friction"] == 0.3 and ours["taps"] >= 8, ours
    assert ours["robust"]["median_mm"] <= 5.0, ours
    assert ours["robust"]["median_mm"] <= 0.5 * ours["eq18"]["median_mm"], ours


def test_on_the_noise_free_wrench_the_point_is_within_a_millimetre_where_eq18_misses(taps: Reproduction) -> None:
    # The estimator's physics against the twin's: the sag, the bent beam's lever and the
    # weight's moment on it, and friction along the rod; eq. (18) has none of them.
    free = taps.details["noise_free_wrench"]
    assert free["robust"]["median_mm"] <= 1.0 and free["robust"]["p90_mm"] <= 2.0, free
    assert free["eq18"]["p90_mm"] >= 3.0 * free["robust"]["p90_mm"], free


def test_the_located_points_standard_deviation_covers_its_error(taps: Reproduction) -> None:
    # The confidence is the mean wrench's noise carried to x_c: about 95 % of the errors within
    # two standard deviations, and every confident one within four.
    errors = np.array([abs(t["robust_error_mm"]) for t in taps.details["taps"]])
    stds = np.array([t["robust_std_mm"] for t in taps.details["taps"]])
    assert np.mean(errors <= 2 * stds) >= 0.85, list(zip(errors, stds, strict=True))
    assert np.all(errors <= 4 * stds)


def test_the_friction_along_the_rod_is_split_from_the_normal_force(taps: Reproduction) -> None:
    estimated = np.array([t["friction_ratio"] for t in taps.details["taps"]])
    true = np.array([t["true_friction_ratio"] for t in taps.details["taps"]])
    assert np.max(np.abs(estimated - true)) < 0.05, list(zip(estimated, true, strict=True))
    assert np.max(np.abs(true)) <= 0.3 + 0.02  # Coulomb's bound, mu = 0.3
