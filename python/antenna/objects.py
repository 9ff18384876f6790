"""Rigid objects for the twin, as the dicts that ``Config`` and ``Twin.add_object`` take.

All positions are in the world frame (m): X, Y horizontal, Z up, origin at the beam's base.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

Vec3 = Sequence[float]


def _v(x: Vec3) -> list[float]:
    return [float(c) for c in x]


def plane(point_m: Vec3, normal: Vec3) -> dict[str, Any]:
    """A plane: the solid half-space behind it.

    Parameters
    ----------
    point_m : sequence of float
        A point of the plane (m).
    normal : sequence of float
        Its outward normal, away from the solid (any length).

    Returns
    -------
    dict
        The object, for ``Twin.add_object`` or a configuration's ``objects``.
    """
    return {"kind": "plane", "point_m": _v(point_m), "normal": _v(normal)}


def cylinder(base_m: Vec3, axis: Vec3, radius_m: float, length_m: float) -> dict[str, Any]:
    """A finite solid cylinder.

    Parameters
    ----------
    base_m : sequence of float
        The centre of its base (m).
    axis : sequence of float
        The direction of its axis from the base (any length).
    radius_m : float
        Its radius (m).
    length_m : float
        Its length along the axis (m).

    Returns
    -------
    dict
        The object, for ``Twin.add_object`` or a configuration's ``objects``.
    """
    return {
        "kind": "cylinder",
        "base_m": _v(base_m),
        "axis": _v(axis),
        "radius_m": float(radius_m),
        "length_m": float(length_m),
    }


def slotted_cylinder(
    base_m: Vec3,
    axis: Vec3 = (0.0, 0.0, 1.0),
    radius_m: float = 0.03,
    length_m: float = 0.12,
    slot_bottom_m: float = 0.057,
    slot_top_m: float = 0.067,
    slot_depth_m: float = 0.01,
) -> dict[str, Any]:
    """The object of the paper's Fig. 10b: a solid cylinder with a groove around it.

    Parameters
    ----------
    base_m : sequence of float
        The centre of its base (m).
    axis : sequence of float, default (0, 0, 1)
        The direction of its axis from the base (vertical by default).
    radius_m : float, default 0.03
        Its radius outside the groove (m).
    length_m : float, default 0.12
        Its length along the axis (m).
    slot_bottom_m, slot_top_m : float, default 0.057, 0.067
        Where the groove begins and ends, measured from the base along the axis (m).
    slot_depth_m : float, default 0.01
        How deep the groove is cut (m).

    Returns
    -------
    dict
        The object, for ``Twin.add_object`` or a configuration's ``objects``.
    """
    return {
        "kind": "slotted_cylinder",
        "base_m": _v(base_m),
        "axis": _v(axis),
        "radius_m": float(radius_m),
        "length_m": float(length_m),
        "slot_bottom_m": float(slot_bottom_m),
        "slot_top_m": float(slot_top_m),
        "slot_depth_m": float(slot_depth_m),
    }


def sphere(center_m: Vec3, radius_m: float) -> dict[str, Any]:
    """A solid sphere.

    Parameters
    ----------
    center_m : sequence of float
        Its centre (m).
    radius_m : float
        Its radius (m).

    Returns
    -------
    dict
        The object, for ``Twin.add_object`` or a configuration's ``objects``.
    """
    return {"kind": "sphere", "center_m": _v(center_m), "radius_m": float(radius_m)}


def box(center_m: Vec3, half_extents_m: Vec3, yaw_rad: float = 0.0, pitch_rad: float = 0.0) -> dict[str, Any]:
    """A solid box, turned by ``yaw_rad`` about Z, then by ``pitch_rad`` about its own Y.

    Parameters
    ----------
    center_m : sequence of float
        Its centre (m).
    half_extents_m : sequence of float
        Half its size along its own X, Y and Z (m).
    yaw_rad : float, default 0.0
        Its turn about the world's Z (rad).
    pitch_rad : float, default 0.0
        Its turn about its own Y after the yaw (rad).

    Returns
    -------
    dict
        The object, for ``Twin.add_object`` or a configuration's ``objects``.
    """
    return {
        "kind": "box",
        "center_m": _v(center_m),
        "half_extents_m": _v(half_extents_m),
        "yaw_rad": float(yaw_rad),
        "pitch_rad": float(pitch_rad),
    }
