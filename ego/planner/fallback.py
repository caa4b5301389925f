"""Stage 5 of a planner call: the fallbacks when no candidate gives a verified plan
(docs/planner.md "Fallbacks").

1. Keep the previous plan while it still verifies against the fresh prediction.
2. With the ego (partly) in the left lane, an abort manoeuvre in the time domain (the s-domain
   QP cannot brake below the leader's speed): a constant-acceleration speed profile and a
   quintic lane change back into the own lane, started once the return is clear. Candidates
   (brake at three levels and return behind the leader, complete at v_max ahead of it, return
   now) are verified; the verified one that is back soonest wins, else the one with the
   largest clearance is returned unverified (the per-step safety layer watches it).
3. Otherwise no plan: the driver follows the leader in ACC.
"""
from __future__ import annotations

import numpy as np

from ego.prediction import Prediction
from ego.types import Trajectory

from .verify import verify

ABORT_HORIZON = 30.0     # s, length of an abort trajectory


def _speed_profile(tg, v0, a, v_target):
    """Constant acceleration a from v0 until v_target, then hold; returns (x_rel, v, ax)."""
    if a == 0.0 or v_target == v0:
        return v0 * tg, np.full_like(tg, v0), np.zeros_like(tg)
    t_sw = max(0.0, (v_target - v0) / a)
    v = np.where(tg < t_sw, v0 + a * tg, v_target)
    xs = np.where(tg < t_sw, v0 * tg + 0.5 * a * tg ** 2,
                  v0 * t_sw + 0.5 * a * t_sw ** 2 + v_target * (tg - t_sw))
    return xs, v, np.where(tg < t_sw, a, 0.0)


def _lane_change(tg, y0, y1, t_start, T):
    """Quintic from y0 to y1 over [t_start, t_start + T]; returns (y, vy). Its peaks: lateral
    speed 1.875 dy/T, acceleration 5.77 dy/T^2, jerk 60 dy/T^3."""
    sg = np.clip((tg - t_start) / T, 0.0, 1.0)
    y = y0 + (y1 - y0) * (10 * sg ** 3 - 15 * sg ** 4 + 6 * sg ** 5)
    vy = (y1 - y0) / T * (30 * sg ** 2 - 60 * sg ** 3 + 30 * sg ** 4)
    return y, vy


def lane_change_time(dy: float, v_min: float, cfg) -> float:
    """Duration (s) of a quintic lateral move of dy metres within the abort limits (lateral
    speed, heading at the lowest speed v_min, lateral acceleration and jerk)."""
    vy_lim = 0.9 * min(cfg.vy_max, cfg.tan_heading * max(v_min, 1.0))
    return max(2.0, 1.875 * dy / vy_lim, np.sqrt(5.77 * dy / (0.9 * cfg.abort_ay_max)),
               (60.0 * dy / (0.9 * cfg.abort_jy_max)) ** (1.0 / 3.0))


def abort_plan(t_abs: float, x0: float, y0: float, vx0: float,
               leader: tuple[float, float, float] | None, pred: Prediction, ego_len: float,
               ego_wid: float, lane_width: float, v_max: float, cfg):
    """Best abort trajectory: (Trajectory | None, verified, description).

    leader: (x, vx, length) of the vehicle being overtaken (absolute, at t_abs), or None."""
    dt = cfg.output_dt
    dy = abs(-0.5 * lane_width - y0)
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
        T = lane_change_time(dy, max(min(v.min(), v_t), 1.0), cfg)
        x = x0 + xs
        if leader is None or kind == "now":
            t_start = 0.0
        else:
            xl = leader[0] + leader[1] * tg
            gap = 0.5 * (ego_len + leader[2]) + cfg.m_lon     # m, CG to CG: m_lon bumper gap
            ok = (x <= xl - gap) if kind == "brake" else (x >= xl + gap)
            if not ok.any():
                continue
            t_start = float(tg[np.argmax(ok)])
        y, vy = _lane_change(tg, y0, -0.5 * lane_width, t_start, T)
        tr = Trajectory(t_abs + tg, x, y, v, vy, ax)
        ver = verify(tr, pred, ego_len, ego_wid, lane_width, v_max, cfg,
                     left_time_left=np.inf, ay_max=cfg.abort_ay_max)
        candidates.append((t_start + T, ver, tr, f"{kind} a={a:.2f}"))
    if not candidates:
        return None, False, "no abort candidate"
    good = [c for c in candidates if c[1].ok]
    if good:
        best = min(good, key=lambda c: c[0])
        return best[2], True, best[3]
    best = max(candidates, key=lambda c: c[1].min_clearance if np.isfinite(c[1].min_clearance) else -1e9)
    return best[2], False, f"{best[3]}: {best[1].reason}"
