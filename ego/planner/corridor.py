"""Corridor ymin/ymax/yref on the s-grid and the coupled ramp rows (planner.md §2.6).

Everything here is in planner.md's frame: Y = y + w (Y = 0 the right edge of the ego lane,
own lane Y in [0, w], lane 2 Y in [w, 2w]) and the moving frame s = X_E(t) - X_E(0) - vL*t.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, slots=True)
class Vehicle:
    """A predicted vehicle at constant speed (road frame speeds, planner frame Y)."""

    s0: float       # m, X_j(0) - X_E(0), CG to CG
    v: float        # m/s, signed absolute speed along +x (oncoming < 0)
    Y: float        # m, planner frame lateral position of its centre
    length: float   # m
    width: float    # m


@dataclass(frozen=True, slots=True)
class Zones:
    """Leader zones (planner.md §2.6): critical zone and overtaking window, in s (m)."""

    crit_lo: float
    crit_hi: float
    win_lo: float
    win_hi: float
    ymin_crit: float   # m, planner frame


def leader_zones(leaders: list[Vehicle], vL: float, dv_ref: float, ego_len: float,
                 ego_wid: float, cfg) -> Zones:
    """Zones of a platoon of leaders overtaken together (planner.md §2.6, 'Leader L').

    The first leader fixes the frame speed vL. Members slightly faster or slower than vL drift in
    s; their zone is stretched by the drift over the time the ego needs to clear them (at dv_ref).
    """
    crit_lo = win_lo = np.inf
    crit_hi = win_hi = -np.inf
    ymin_crit = -np.inf
    for L in leaders:
        half = 0.5 * (L.length + ego_len) + cfg.m_lon
        t_pass = max(0.0, L.s0 + half + cfg.tau_rl * dv_ref) / max(dv_ref, cfg.eps_speed)
        drift = (L.v - vL) * t_pass
        lo_d, hi_d = min(0.0, drift), max(0.0, drift)
        crit_lo = min(crit_lo, L.s0 + lo_d - (half + cfg.tau_f * dv_ref))
        crit_hi = max(crit_hi, L.s0 + hi_d + (half + cfg.tau_r * dv_ref))
        win_lo = min(win_lo, L.s0 + lo_d - (half + cfg.tau_fl * dv_ref))
        win_hi = max(win_hi, L.s0 + hi_d + (half + cfg.tau_rl * dv_ref))
        # less conservative critical-zone bound: beside the leader with m_lat clearance
        ymin_crit = max(ymin_crit, L.Y + 0.5 * L.width + 0.5 * ego_wid + cfg.m_lat)
    return Zones(crit_lo, crit_hi, win_lo, win_hi, ymin_crit)


@dataclass(slots=True)
class Corridor:
    s: np.ndarray          # m, grid
    ymin: np.ndarray       # m, planner frame (C1)
    ymax: np.ndarray
    yref: np.ndarray
    win: np.ndarray        # bool, overtaking window K_win
    crit: np.ndarray       # bool, critical zone K_crit
    t_lo: np.ndarray       # s, bounds on t_k (next leader stays ahead)
    t_hi: np.ndarray
    ramp_c: list = field(default_factory=list)   # per ramp: coefficient of t_k
    ramp_d: list = field(default_factory=list)   # per ramp: (N,) right-hand side, inf = inactive

    def with_ramps(self) -> "Corridor":
        """Same box and time bounds, own (empty) ramp lists: one per candidate order."""
        return Corridor(self.s, self.ymin, self.ymax, self.yref, self.win, self.crit,
                        self.t_lo, self.t_hi)


def build_corridor(s: np.ndarray, wl: float, zones: Zones, Y0: float, ego_wid: float,
                   slope: float, cfg) -> Corridor:
    """Box C1 and yref (planner.md §2.6).

    If Y0 is outside the box at k = 0 (planner.md §4 case 8: e.g. the window moved), the first
    samples are widened so that the box contains a return into it at `slope` (dY/ds; the
    planner passes half the heading limit at the initial speed).
    """
    w_r = 0.5 * ego_wid + cfg.m_road                 # m, ego half width + road margin
    crit = (s >= zones.crit_lo) & (s <= zones.crit_hi)
    win = (s >= zones.win_lo) & (s <= zones.win_hi)
    ymin = np.full_like(s, w_r)
    ymax = np.where(win, 2.0 * wl - w_r, wl - w_r)
    ymin[crit] = min(zones.ymin_crit, 2.0 * wl - w_r)
    yref = np.where(crit, 1.5 * wl, 0.5 * wl)
    if Y0 < ymin[0]:
        ymin = np.minimum(ymin, Y0 + slope * s)
    if Y0 > ymax[0]:
        ymax = np.maximum(ymax, Y0 - slope * s)
    n = len(s)
    return Corridor(s, ymin, ymax, yref, win, crit,
                    np.full(n, -np.inf), np.full(n, np.inf))


def add_ramp(cor: Corridor, veh: Vehicle, vL: float, wl: float, ego_len: float, L: float,
             ego_behind: bool) -> None:
    """One coupled row per window sample: Y_k + c*t_k <= d_k (planner.md §2.6).

    g_k = s0 + (v - vL)*t_k - s_k is the CG gap (> 0: vehicle ahead of the ego in s). The cone
    goes through (contact gap g0 = (l + lE)/2, own-lane centre) and (gap L, lane-2 centre); this
    is the authors' ramp with its apex moved from g = 0 to bumper contact, so that the ramp alone
    keeps the rectangles apart (checked in verify.py).
    ego_behind=True: the ego stays behind the vehicle while it uses lane 2 ("ego first" for an
    oncoming car, "ego behind A" for an adjacent one); False: the vehicle is behind the ego
    ("O passes first", "ego ahead of A").
    """
    g0 = 0.5 * (veh.length + ego_len)
    a = wl / max(L - g0, 1e-3)                       # 1/m slope of the cone
    offset = min(0.0, veh.Y - 1.5 * wl)              # vehicle right of lane-2 centre: tighter
    dv = veh.v - vL
    s = cor.s
    if ego_behind:     # Y <= wl/2 + a*(g - g0)
        c = -a * dv
        d = 0.5 * wl + offset + a * (veh.s0 - s - g0)
    else:              # Y <= wl/2 + a*(-g - g0)
        c = a * dv
        d = 0.5 * wl + offset + a * (s - veh.s0 - g0)
    d = np.where(cor.win, d, np.inf)
    cor.ramp_c.append(c)
    cor.ramp_d.append(d)


def add_stay_behind(cor: Corridor, veh: Vehicle, vL: float, ego_len: float, dv_ref: float,
                    cfg) -> None:
    """Next leader not overtaken in this candidate: the ego stays at least lLf behind it on the
    whole horizon, s_k <= s0 + (v - vL)*t_k - lLf, i.e. a bound on t_k."""
    lf = 0.5 * (veh.length + ego_len) + cfg.m_lon + cfg.tau_f * dv_ref
    rhs = cor.s + lf - veh.s0                        # (v - vL)*t_k >= rhs
    dv = veh.v - vL
    if abs(dv) < 1e-6:
        bad = rhs > 0
        cor.t_hi = np.where(bad, -1.0, cor.t_hi)     # infeasible where it binds
        return
    if dv > 0:
        cor.t_lo = np.maximum(cor.t_lo, rhs / dv)
    else:
        cor.t_hi = np.minimum(cor.t_hi, rhs / dv)
