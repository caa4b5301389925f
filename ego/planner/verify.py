"""A-posteriori check of a trajectory (planner.md §2.5 step 6).

On the trajectory's own fine time grid, with the kinematics the controller will see (finite
differences of x, y, vx): rectangle clearance >= 0 to every predicted vehicle (constant speed,
footprints inflated by the margins and enlarged for heading), |vy|, ax, heading within the
limits +-tol, speed <= v_max, footprint on the road.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ego.types import Trajectory


@dataclass(frozen=True, slots=True)
class Obstacles:
    """Predicted vehicles at constant speed: centre x0 + vx*(t - t0), y fixed."""

    t0: float
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    half_x: np.ndarray    # m, half extents of the footprint (heading included)
    half_y: np.ndarray
    ids: tuple


@dataclass(frozen=True, slots=True)
class Verdict:
    ok: bool
    reason: str
    min_clearance: float   # m, min over time and vehicles of the margin-inflated gap


def make_obstacles(traffic, idx: np.ndarray) -> Obstacles:
    idx = np.asarray(idx, dtype=int)
    psi = np.asarray(traffic.psi, float)[idx]
    L = np.asarray(traffic.length, float)[idx]
    W = np.asarray(traffic.width, float)[idx]
    c, s = np.abs(np.cos(psi)), np.abs(np.sin(psi))
    return Obstacles(float(traffic.t), np.asarray(traffic.x, float)[idx],
                     np.asarray(traffic.y, float)[idx], np.asarray(traffic.vx, float)[idx],
                     0.5 * (L * c + W * s), 0.5 * (L * s + W * c),
                     tuple(traffic.ids[i] for i in idx))


def verify(tr: Trajectory, obs: Obstacles, ego_len: float, ego_wid: float, lane_width: float,
           v_max: float, cfg, t_from: float | None = None, t_to: float | None = None) -> Verdict:
    """Check the part of tr in [t_from, t_to] (the lane-keeping tail after the horizon is left
    to the driver's ACC, like a leader beyond the horizon: report §5.2.1)."""
    t = tr.t
    sel = np.ones(len(t), bool)
    if t_from is not None:
        sel &= t >= t_from - 1e-9
    if t_to is not None:
        sel &= t <= t_to + 1e-9
    t, x, y, vx = t[sel], tr.x[sel], tr.y[sel], tr.vx[sel]
    if len(t) < 2:
        return Verdict(False, "trajectory too short", -np.inf)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(np.isfinite(vx))):
        return Verdict(False, "non-finite trajectory", -np.inf)
    dt = np.diff(t)
    if np.any(dt <= 0):
        return Verdict(False, "time not strictly increasing", -np.inf)
    tol = 1.0 + cfg.verify_tol
    ax = np.diff(vx) / dt
    vy = np.diff(y) / dt
    vxm = 0.5 * (vx[1:] + vx[:-1])
    gam = np.arctan2(vy, np.maximum(vxm, 1e-3))
    if ax.max(initial=0) > cfg.ax_max * tol or ax.min(initial=0) < cfg.ax_min * tol:
        return Verdict(False, f"ax out of limits ({ax.min():.2f}..{ax.max():.2f} m/s2)", np.nan)
    if np.abs(vy).max(initial=0) > cfg.vy_max * tol:
        return Verdict(False, f"|vy| {np.abs(vy).max():.2f} m/s over limit", np.nan)
    amax = np.radians(cfg.heading_max_deg) * tol
    if np.abs(gam).max(initial=0) > amax:
        return Verdict(False, f"heading {np.degrees(np.abs(gam).max()):.1f} deg over limit", np.nan)
    if vx.max() > v_max * tol or vx.min() < 0:
        return Verdict(False, f"speed {vx.min():.2f}..{vx.max():.2f} m/s out of range", np.nan)
    # ego footprint, enlarged for the course angle (small, straight road)
    g = np.concatenate([gam[:1], np.maximum(np.abs(gam[:-1]), np.abs(gam[1:])), gam[-1:]])
    g = np.abs(g)
    hx = 0.5 * (ego_len * np.cos(g) + ego_wid * np.sin(g))
    hy = 0.5 * (ego_len * np.sin(g) + ego_wid * np.cos(g))
    w = lane_width
    edge = np.minimum(w - (y + hy), (y - hy) + w)
    if edge.min() < -1e-3:
        return Verdict(False, f"off road by {-edge.min():.2f} m", np.nan)
    if len(obs.x) == 0:
        return Verdict(True, "", np.inf)
    ox = obs.x[None, :] + obs.vx[None, :] * (t[:, None] - obs.t0)
    gx = np.abs(x[:, None] - ox) - (hx[:, None] + obs.half_x[None, :] + cfg.verify_lon_margin)
    gy = np.abs(y[:, None] - obs.y[None, :]) - (hy[:, None] + obs.half_y[None, :] + cfg.verify_lat_margin)
    clear = np.maximum(gx, gy)          # > 0: separated along x or along y
    i, j = np.unravel_index(np.argmin(clear), clear.shape)
    cmin = float(clear[i, j])
    if cmin < 0:
        return Verdict(False, f"clearance to {obs.ids[j]} {cmin:.2f} m at t={t[i]:.2f} s", cmin)
    return Verdict(True, "", cmin)
