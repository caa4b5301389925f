"""Reference cases for tests and the benchmark: the internship report's seed situation
(report §5.1: ego 19.44 m/s, leader 15 m/s 60 m ahead, 3.5 m lanes, set speed 22 m/s) and
variants with an oncoming or an adjacent car. Plain numbers only."""
from __future__ import annotations

import math

import numpy as np

from ego.types import EgoState, RoadGeometry, TrafficSnapshot, Trajectory

EGO_LENGTH = 4.63     # m, Volvo S60 (planner.md §3)
EGO_WIDTH = 1.87      # m
SET_SPEED = 22.0      # m/s


def road(layout: str = "two_way") -> RoadGeometry:
    return RoadGeometry(layout, 5000.0, 3.5, 25.0)


def seed_ego(x: float = 100.0, v: float = 19.44) -> EgoState:
    return EgoState(x, -1.75, 0.0, v, 0.0, 0.0)


def snapshot(t: float, cars: list[dict]) -> TrafficSnapshot:
    """cars: dicts with id, x, y, vx (signed), optional length, width; psi from the sign of vx."""
    if not cars:
        return TrafficSnapshot.empty(t)
    f = lambda k, d: np.array([float(c.get(k, d)) for c in cars])  # noqa: E731
    vx = f("vx", 0.0)
    return TrafficSnapshot(t, tuple(c["id"] for c in cars), f("x", 0.0), f("y", 0.0), vx,
                           np.where(vx < 0, math.pi, 0.0), f("length", 4.6), f("width", 1.8))


def leader(x: float = 160.0, v: float = 15.0, id: str = "lead") -> dict:
    return dict(id=id, x=x, y=-1.75, vx=v)


def oncoming(x: float, v: float = 20.0, id: str = "onc") -> dict:
    return dict(id=id, x=x, y=1.75, vx=-abs(v))


def adjacent(x: float, v: float, id: str = "adj") -> dict:
    return dict(id=id, x=x, y=1.75, vx=v)


def propagate(cars: list[dict], dt: float) -> list[dict]:
    """Constant-speed motion of the surrounding cars."""
    return [dict(c, x=c["x"] + c["vx"] * dt) for c in cars]


def ego_on(traj: Trajectory, t: float) -> EgoState:
    """The ego exactly on a planned trajectory at time t (for replan sequences)."""
    x, y, vx, vy = traj.at(t)
    return EgoState(x, y, math.atan2(vy, vx), math.hypot(vx, vy), 0.0, 0.0)
