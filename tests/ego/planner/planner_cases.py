"""Reference situations for the planner tests: the internship report's seed case (report §5.1:
ego 19.44 m/s, leader 15 m/s 60 m ahead, 3.5 m lanes, set speed 22 m/s) and variants with
oncoming, adjacent and braking vehicles; and an independent check of a trajectory's limits.
Plain numbers only (no SUMO)."""
from __future__ import annotations

import math

import numpy as np

from ego.planner import OvertakePlanner, PlannerConfig
from ego.types import EgoState, RoadGeometry, TrafficSnapshot, Trajectory

EGO_LENGTH = 4.63     # m, Volvo S60
EGO_WIDTH = 1.87      # m
SET_SPEED = 22.0      # m/s
W = 3.5               # m, lane width
HALF = 0.5 * (EGO_LENGTH + 4.6)   # m, CG-to-CG distance to a 4.6 m car at bumper contact
# the report's assumption: the empty oncoming lane stays empty beyond the sensors (no unseen
# oncoming car; scenarios/seed_*.yaml, docs/planner.md "Corridor")
REPORT_ASSUMPTION = {"unseen_oncoming": False}


def road(layout: str = "two_way", speed_limit: float = 25.0) -> RoadGeometry:
    return RoadGeometry(layout, 5000.0, W, speed_limit)


def planner(cfg: PlannerConfig | None = None, layout: str = "two_way", set_speed: float = SET_SPEED,
            speed_limit: float = 25.0) -> OvertakePlanner:
    return OvertakePlanner(cfg or PlannerConfig(), road(layout, speed_limit), EGO_LENGTH,
                           EGO_WIDTH, set_speed)


def seed_ego(x: float = 100.0, v: float = 19.44) -> EgoState:
    return EgoState(x, -0.5 * W, 0.0, v, 0.0, 0.0)


def snapshot(t: float, cars: list[dict]) -> TrafficSnapshot:
    """cars: dicts with id, x, y, vx (signed), optional length, width, ax (along the heading);
    psi from the sign of vx."""
    if not cars:
        return TrafficSnapshot.empty(t)

    def f(k, d):
        return [float(c.get(k, d)) for c in cars]

    vx = f("vx", 0.0)
    return TrafficSnapshot(t, tuple(c["id"] for c in cars), f("x", 0.0), f("y", 0.0), vx,
                           [math.pi if v < 0 else 0.0 for v in vx], f("length", 4.6),
                           f("width", 1.8), f("ax", 0.0))


def leader(x: float = 160.0, v: float = 15.0, id: str = "lead", **kw) -> dict:
    return dict(id=id, x=x, y=-0.5 * W, vx=v, **kw)


def oncoming(x: float, v: float = 20.0, id: str = "onc") -> dict:
    return dict(id=id, x=x, y=0.5 * W, vx=-abs(v))


def adjacent(x: float, v: float, id: str = "adj") -> dict:
    return dict(id=id, x=x, y=0.5 * W, vx=v)


def stream(x0: float, n: int, spacing: float, v: float = 22.0) -> list[dict]:
    return [oncoming(x0 + spacing * i, v=v, id=f"o{i}") for i in range(n)]


def propagate(cars: list[dict], dt: float) -> list[dict]:
    """Constant-speed motion of the surrounding cars."""
    return [dict(c, x=c["x"] + c["vx"] * dt) for c in cars]


def ego_on(traj: Trajectory, t: float) -> EgoState:
    """The ego exactly on a planned trajectory at time t (for replan sequences)."""
    x, y, vx, vy = traj.at(t)
    return EgoState(x, y, math.atan2(vy, vx), math.hypot(vx, vy), 0.0, 0.0)


def in_left(tr: Trajectory) -> np.ndarray:
    """Some part of the ego's footprint in the left lane at each sample."""
    return tr.y + 0.5 * EGO_WIDTH > 0.0


def limit_violations(tr: Trajectory, cfg: PlannerConfig, v_max: float, t_to: float | None = None,
                     ay_max: float | None = None) -> dict:
    """Each kinematic limit's worst excess (0 if kept) on the trajectory's own samples, from
    finite differences of what the controllers receive, computed here independently of the
    planner's own checks: ax and ay (m/s^2), speed and |vy| (m/s), heading (rad)."""
    sel = np.ones(len(tr.t), bool) if t_to is None else tr.t <= t_to + 1e-9
    t, vx, vy = tr.t[sel], tr.vx[sel], tr.vy[sel]
    dt = np.diff(t)
    ax = np.diff(vx) / dt
    ay = np.diff(vy) / dt
    head = np.abs(np.arctan2(vy, vx))
    ay_lim = cfg.limits.ay_max if ay_max is None else ay_max
    return {
        "ax": max(0.0, ax.max() - cfg.limits.ax_max, cfg.limits.ax_min - ax.min()),
        "ay": max(0.0, np.abs(ay).max() - ay_lim),
        "speed": max(0.0, vx.max() - v_max),
        "vy": max(0.0, np.abs(vy).max() - cfg.limits.vy_max),
        "heading": max(0.0, head.max() - math.radians(cfg.limits.heading_max_deg)),
    }
