"""Pose conversions between our road frame and SUMO's vehicle conventions (docs/cosim.md
"Frame and poses").

Ours: (x, y) is the footprint centre (the CoG for the ego), yaw psi in rad, 0 = +x,
counter-clockwise. SUMO: (x, y) is the centre of the front bumper and the angle is navigational,
in degrees, 0 = north, clockwise; east = 90.
"""
from __future__ import annotations

import math


def yaw_to_sumo_angle(psi: float) -> float:
    """Navigational degrees of a mathematical yaw: angle = 90 - deg(psi), mod 360."""
    return (90.0 - math.degrees(psi)) % 360.0


def sumo_angle_to_yaw(angle_deg: float) -> float:
    """Mathematical yaw (rad, in (-pi, pi]) of a navigational SUMO angle."""
    yaw = math.radians(90.0 - angle_deg)
    return math.atan2(math.sin(yaw), math.cos(yaw))


def centre_to_front(x: float, y: float, psi: float, length: float) -> tuple[float, float]:
    """Front-bumper centre of a footprint whose centre is (x, y) and heading psi."""
    half = 0.5 * length
    return x + half * math.cos(psi), y + half * math.sin(psi)


def front_to_centre(x_front: float, y_front: float, psi: float, length: float) -> tuple[float, float]:
    half = 0.5 * length
    return x_front - half * math.cos(psi), y_front - half * math.sin(psi)
