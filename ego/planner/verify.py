"""A-posteriori check of a trajectory against the predicted traffic (docs/planner.md
"Verification").

On the trajectory's own time grid (output_dt), with the kinematics the controllers will see
(finite differences of vx and vy) and the traffic predicted with measured accelerations
(ego.prediction):
- input and comfort limits: ax, |vy|, heading, |ay|, speed, within the stated tolerances;
- the footprint on the road, and at most the remaining allowed time in the left lane;
- rectangle clearance to every predicted vehicle (footprints inflated by the margins);
- time to collision >= ttc_min with every vehicle it shares a lane with (lateral extents
  overlap) and closes on, ahead or behind (the referee's definition), except in emergency mode;
- while any part of the ego is in the left lane, >= tau_onc until it would meet each
  oncoming vehicle ahead (the return margin);
- in front of a vehicle it overtook, sharing its lane, at least the return gap
  (corridor.return_gap) at the speeds of the moment.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ego.lanes import lateral_gap
from ego.prediction import Prediction
from ego.types import Trajectory

from .corridor import return_gap


@dataclass(frozen=True, slots=True)
class Verdict:
    ok: bool
    reason: str
    code: str              # "" | "limits" | "road" | "occupancy" | "clearance" | "ttc" |
                           # "return_margin" | "cut_in"
    min_clearance: float   # m, min over time and vehicles of the margin-inflated gap
    min_ttc: float = np.inf     # s, the smallest time to collision (once the clearance held)


def _fail(code: str, reason: str, clearance: float = np.nan, ttc: float = np.inf) -> Verdict:
    return Verdict(False, reason, code, clearance, ttc)


def longest_run(mask: np.ndarray, dt: np.ndarray) -> float:
    """Longest continuous duration (s) of True samples (each sample lasts its dt)."""
    if not mask.any():
        return 0.0
    n = len(mask)
    c = np.empty(n + 1)                   # time at the start of each sample, and at the end
    c[0] = 0.0
    np.where(mask, dt, 0.0).cumsum(out=c[1:])
    edges = (mask[1:] != mask[:-1]).nonzero()[0] + 1       # where a run starts or ends
    if mask[0]:
        edges = np.concatenate(([0], edges))
    if mask[-1]:
        edges = np.concatenate((edges, [n]))
    starts, ends = edges[0::2], edges[1::2]
    return float((c[ends] - c[starts]).max())


def verify(tr: Trajectory, pred: Prediction, ego_len: float, ego_wid: float, lane_width: float,
           v_max: float, cfg, t_from: float | None = None, t_to: float | None = None,
           overtaken: tuple = (), left_time_left: float | None = None,
           ay_max: float | None = None, emergency: bool = False) -> Verdict:
    """Check the part of tr in [t_from, t_to]. `overtaken`: ids of the vehicles the plan
    passes (cut-in check); `left_time_left`: seconds the ego may still spend in the left lane
    (None: cfg.limits.max_time_in_left); `ay_max`: lateral acceleration limit (abort manoeuvres
    have their own); `emergency`: the time-to-collision bound is not required (an ego already
    closing on a braking leader from beside it cannot keep it; docs/planner.md "Emergencies"),
    every other check is. The checks come in the order of the module docstring."""
    t, x, y, vx, vy = _part(tr, t_from, t_to)
    if len(t) < 3:
        return _fail("limits", "trajectory too short", -np.inf)
    if not (np.isfinite(x).all() and np.isfinite(y).all() and np.isfinite(vx).all()
            and np.isfinite(vy).all()):
        return _fail("limits", "non-finite trajectory", -np.inf)
    dt = t[1:] - t[:-1]
    if (dt <= 0).any():
        return _fail("limits", "time not strictly increasing", -np.inf)
    g = np.abs(np.arctan2(vy, np.maximum(vx, 1e-3)))    # |course angle|
    bad = _kinematics(dt, vx, vy, g, v_max, ay_max, cfg)
    if bad is not None:
        return bad
    # ego footprint, enlarged for the course angle (small, straight road)
    cg, sg = np.cos(g), np.sin(g)
    hx = 0.5 * (ego_len * cg + ego_wid * sg)
    hy = 0.5 * (ego_len * sg + ego_wid * cg)
    w = lane_width
    top = y + hy                                    # the footprint's left edge
    edge = np.minimum(w - top, (y - hy) + w)
    if edge.min() < -cfg.verify.tol_pos:
        return _fail("road", f"off road by {-edge.min():.2f} m")
    in_left = top > 0.0                             # ego.lanes.uses_left_lane(y, hy)
    allowed = cfg.limits.max_time_in_left if left_time_left is None else left_time_left
    occ = longest_run(in_left[1:], dt)
    if occ > allowed + 0.05:
        return _fail("occupancy", f"{occ:.1f} s in the left lane (at most {allowed:.1f} s)")
    if len(pred) == 0:
        return Verdict(True, "", "", np.inf)
    return _traffic(t, x, y, vx, hx, hy, in_left, pred, overtaken, emergency, cfg)


def _part(tr: Trajectory, t_from: float | None, t_to: float | None):
    """(t, x, y, vx, vy) of the samples in [t_from, t_to]: views when they are one run of
    samples (a time-ordered trajectory), else copies."""
    if t_from is None and t_to is None:
        return tr.t, tr.x, tr.y, tr.vx, tr.vy
    t = tr.t
    if t_from is not None and t_to is not None:
        sel = (t >= t_from - 1e-9) & (t <= t_to + 1e-9)
    elif t_to is not None:
        sel = t <= t_to + 1e-9
    else:
        assert t_from is not None
        sel = t >= t_from - 1e-9
    idx = sel.nonzero()[0]
    if len(idx) and idx[-1] - idx[0] + 1 == len(idx):
        part = slice(int(idx[0]), int(idx[-1]) + 1)
        return t[part], tr.x[part], tr.y[part], tr.vx[part], tr.vy[part]
    return t[sel], tr.x[sel], tr.y[sel], tr.vx[sel], tr.vy[sel]


def _kinematics(dt: np.ndarray, vx: np.ndarray, vy: np.ndarray, g: np.ndarray, v_max: float,
                ay_max: float | None, cfg) -> Verdict | None:
    """ax, |ay|, |vy|, heading (g: |course angle|) and speed within their limits and the
    tolerances."""
    ta, tr_ = cfg.verify.tol_accel, cfg.verify.tol_rel
    lim = cfg.limits
    ax = (vx[1:] - vx[:-1]) / dt
    if ax.max() > lim.ax_max + ta or ax.min() < lim.ax_min - ta:
        return _fail("limits", f"ax out of limits ({ax.min():.2f}..{ax.max():.2f} m/s2)")
    ay = (vy[1:] - vy[:-1]) / dt
    ay_lim = lim.ay_max if ay_max is None else ay_max
    if np.abs(ay).max() > ay_lim + ta:
        return _fail("limits", f"|ay| {np.abs(ay).max():.2f} m/s2 over {ay_lim:.2f}")
    if np.abs(vy).max() > lim.vy_max * (1 + tr_):
        return _fail("limits", f"|vy| {np.abs(vy).max():.2f} m/s over limit")
    amax = np.radians(lim.heading_max_deg) * (1 + tr_)
    if g.max() > amax:
        return _fail("limits", f"heading {np.degrees(g.max()):.1f} deg over limit")
    if vx.max() > v_max * (1 + tr_) or vx.min() < -1e-6:
        return _fail("limits", f"speed {vx.min():.2f}..{vx.max():.2f} m/s out of range")
    return None


def _traffic(t: np.ndarray, x: np.ndarray, y: np.ndarray, vx: np.ndarray, hx: np.ndarray,
             hy: np.ndarray, in_left: np.ndarray, pred: Prediction, overtaken: tuple,
             emergency: bool, cfg) -> Verdict:
    """Clearance, time to collision, return margin and cut-in against the predicted traffic."""
    ox, ovx = pred.state_at(t)                       # (T, n)
    dxc = ox - x[:, None]                            # > 0: vehicle ahead of the ego
    gap_x = np.abs(dxc) - (hx[:, None] + pred.half_x[None, :])
    gap_y = lateral_gap(y[:, None], hy[:, None], pred.y[None, :], pred.half_y[None, :])
    vf = cfg.verify
    clear = np.maximum(gap_x - vf.verify_lon_margin, gap_y - vf.verify_lat_margin)
    i, j = divmod(int(clear.argmin()), clear.shape[1])
    cmin = float(clear[i, j])
    if cmin < 0:
        return _fail("clearance", f"clearance to {pred.ids[j]} {cmin:.2f} m at t={t[i]:.2f} s", cmin)
    shared = gap_y < 0.0
    ahead = dxc > 0
    closing = np.where(ahead, vx[:, None] - ovx, ovx - vx[:, None])
    # the time to collision where the ego shares a lane with a vehicle it closes on (no
    # division elsewhere: inf there)
    ttc = np.divide(gap_x, closing, out=np.full(gap_x.shape, np.inf),
                    where=shared & (closing > 0) & (gap_x > 0))
    i, j = divmod(int(ttc.argmin()), ttc.shape[1])
    tmin = float(ttc[i, j])
    if tmin < cfg.margins.ttc_min - 1e-6 and not emergency:
        return _fail("ttc", f"time to collision {tmin:.2f} s with {pred.ids[j]} at "
                     f"t={t[i]:.2f} s", cmin, tmin)
    onc = (ovx < 0.0) & ahead & in_left[:, None]
    if onc.any():
        with np.errstate(divide="ignore", invalid="ignore"):
            ttm = np.where(onc, gap_x / (vx[:, None] - ovx), np.inf)
        i, j = divmod(int(ttm.argmin()), ttm.shape[1])
        if ttm[i, j] < cfg.margins.tau_onc - 0.05:
            return _fail("return_margin", f"{ttm[i, j]:.2f} s from meeting {pred.ids[j]} in "
                         f"the left lane at t={t[i]:.2f} s", cmin, tmin)
    if overtaken:
        ids = set(overtaken)
        for k in [k for k, vid in enumerate(pred.ids) if vid in ids]:
            behind = shared[:, k] & (dxc[:, k] < 0) & (ovx[:, k] > 0)
            if not behind.any():
                continue
            m = int(behind.argmax())                # the first sample behind it
            need = return_gap(float(ovx[m, k]), float(vx[m]), cfg)
            have = gap_x[m, k]
            if have < need * 0.98 - vf.tol_pos:
                return _fail("cut_in", f"returns {have:.1f} m in front of {pred.ids[k]} "
                             f"(needs {need:.1f} m) at t={t[m]:.2f} s", cmin, tmin)
    return Verdict(True, "", "", cmin, tmin)
