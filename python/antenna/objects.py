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
    """The half-space behind the plane through ``point_m`` with outward ``normal``."""
    return {"kind": "plane", "point_m": _v(point_m), "normal": _v(normal)}


def cylinder(base_m: Vec3, axis: Vec3, radius_m: float, length_m: float) -> dict[str, Any]:
    """A finite solid cylinder from ``base_m`` along ``axis``."""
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
    """The object of the paper's Fig. 10b: a cylinder with a groove 57-67 mm above its base."""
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
    """A solid sphere."""
    return {"kind": "sphere", "center_m": _v(center_m), "radius_m": float(radius_m)}


def box(center_m: Vec3, half_extents_m: Vec3, yaw_rad: float = 0.0, pitch_rad: float = 0.0) -> dict[str, Any]:
    """A box, turned by ``yaw_rad`` about Z then ``pitch_rad`` about its own Y."""
    return {
        "kind": "box",
        "center_m": _v(center_m),
        "half_extents_m": _v(half_extents_m),
        "yaw_rad": float(yaw_rad),
        "pitch_rad": float(pitch_rad),
    }
