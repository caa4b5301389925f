"""Abort manoeuvres in the time domain (planner.md §4 case 8).

The s-domain QP cannot brake below the leader's speed, so a started overtake that can no longer
be completed by a QP plan is ended by a simple time-domain manoeuvre: a speed profile at
constant acceleration to a target speed and a quintic lane change back to the ego lane started
once the return is clear. Several candidates (brake at different levels and return behind the
leader, or complete at v_max and return ahead of it) are verified; the first verified one in
order of the time spent in the left lane wins.
"""
from __future__ import annotations

import numpy as np

from ego.types import Trajectory

from .verify import Obstacles, verify

ABORT_HORIZON = 30.0     # s, length of an abort trajectory


def _speed_profile(tg, v0, a, v_target):
    """Constant acceleration a from v0 until v_target, then hold; returns (x_rel, v, ax)."""
    if a == 0.0 or v_target == v0:
        v = np.full_like(tg, v0)
        return v0 * tg, v, np.zeros_like(tg)
    t_sw = max(0.0, (v_target - v0) / a)
    v = np.where(tg < t_sw, v0 + a * tg, v_target)
    xs = np.where(tg < t_sw, v0 * tg + 0.5 * a * tg ** 2,
                  v0 * t_sw + 0.5 * a * t_sw ** 2 + v_target * (tg - t_sw))
    ax = np.where(tg < t_sw, a, 0.0)
    return xs, v, ax


def _lane_change(tg, y0, y1, t_start, T):
    """Quintic from y0 to y1 over [t_start, t_start + T]; returns (y, vy)."""
    sg = np.clip((tg - t_start) / T, 0.0, 1.0)
    y = y0 + (y1 - y0) * (10 * sg ** 3 - 15 * sg ** 4 + 6 * sg ** 5)
    vy = (y1 - y0) / T * (30 * sg ** 2 - 60 * sg ** 3 + 30 * sg ** 4)
    return y, vy


def abort_plan(t_abs: float, x0: float, y0: float, vx0: float,
               leader: tuple[float, float, float] | None, obs: Obstacles, ego_len: float,
               ego_wid: float, lane_width: float, v_max: float, cfg):
    """Best verified abort trajectory, or the best unverified one if none verifies.

    leader: (x, vx, length) of the vehicle being overtaken (absolute, at t_abs), or None.
    Returns (Trajectory, verified: bool, description).
    """
    dt = cfg.output_dt
    y_home = -0.5 * lane_width
    dy = abs(y_home - y0)
    tg = np.arange(0.0, ABORT_HORIZON + dt / 2, dt)
    candidates = []
    for a, kind in ((cfg.ax_min * 0.5, "brake"), (cfg.ax_min * 0.75, "brake"),
                    (cfg.ax_min * 0.95, "brake"), (cfg.ax_max * 0.95, "complete"),
                    (0.0, "now")):
        if kind == "brake":
            v_t = max(0.0, (leader[1] if leader else vx0) - 2.0)
        elif kind == "complete":
            v_t = v_max
        else:
            v_t = vx0
        xs, v, ax = _speed_profile(tg, vx0, a, v_t)
        vmin = max(np.minimum(v, v_t).min(), 1.0)
        # lane-change duration from the vy, heading and ay limits (quintic peaks 1.875, 5.77)
        T = max(2.5, 1.875 * dy / (0.9 * min(cfg.vy_max, np.tan(np.radians(cfg.heading_max_deg)) * vmin)),
                np.sqrt(5.77 * dy / (0.9 * cfg.ay_max)))
        x = x0 + xs
        if leader is None or kind == "now":
            t_start = 0.0
        else:
            xl = leader[0] + leader[1] * tg
            gap = 0.5 * (ego_len + leader[2]) + cfg.m_lon      # m, CG to CG: m_lon bumper gap
            ok = (x <= xl - gap) if kind == "brake" else (x >= xl + gap)
            if not ok.any():
                continue
            t_start = float(tg[np.argmax(ok)])
        y, vy = _lane_change(tg, y0, y_home, t_start, T)
        tr = Trajectory(t_abs + tg, x, y, v, vy, ax)
        ver = verify(tr, obs, ego_len, ego_wid, lane_width, v_max, cfg)
        candidates.append((t_start + T, ver, tr, f"{kind} a={a:.2f}"))
    if not candidates:
        return None, False, "no abort candidate"
    good = [c for c in candidates if c[1].ok]
    if good:
        best = min(good, key=lambda c: c[0])
        return best[2], True, best[3]
    best = max(candidates, key=lambda c: c[1].min_clearance if np.isfinite(c[1].min_clearance) else -1e9)
    return best[2], False, f"{best[3]}: {best[1].reason}"
