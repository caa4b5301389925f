"""Corridor (ymin, ymax, yref), speed bounds and the coupled ramp rows (docs/planner.md "Corridor").

Everything here is in the planner frame: Y = y + w (Y = 0 the right edge of the ego lane, own
lane Y in [0, w], left lane Y in [w, 2w]) and the moving frame s = X_E(t) - X_E(0) - vL t, in
which the leader stands still at s0 = X_L(0) - X_E(0) (CG to CG).

Zones of a leader (its speed vL fixes the frame; dv = vref - vL):
  critical zone  [s0 - half - d_front, s0 + half + d_return]: the ego's footprint may not share
                 the leader's lane (ymin = beside the leader with m_lat of clearance);
                 half = (l_L + l_E)/2 is bumper contact, d_front = m_lon + tau_f dv the gap at
                 which the lateral overlap must have ended on the approach, d_return the gap it
                 needs in front of the leader to return (return_gap: a time gap and an RSS
                 distance to the overtaken driver);
  window         the critical zone extended by one lane change (lane_change_time * dv) on each
                 side: the only place the left lane may be used.
Ramps (one row per node, Y_k + c t_k <= d_k, exact in t_k because t is a decision variable):
  a vehicle j at CG gap g_k = s0_j + (v_j - vL) t_k - s_k (> 0: ahead of the ego) either stays
  ahead of the ego while the ego uses the left lane ("ahead": the ego goes first past an
  oncoming car, or follows an adjacent car), Y_k <= Ya + a (g_k - G), or behind it ("behind":
  an oncoming car passes first, or the ego moves ahead of an adjacent car), Y_k <= Ya + a (-g_k - G).
  Ya is the highest Y with the footprint wholly in the own lane: at |gap| G the ego must be out
  of the left lane, and the cone of slope a opens to the left-lane centre ramp_time later.
  G holds the stated time margin at the highest possible closing speed, so the margin is kept
  whatever speed the plan chooses.
Ramps only act on the nodes [k_go, k_end] of the candidate's window; outside it the box keeps
the ego in its own lane. k_go moves past the nodes where an "behind" vehicle (an oncoming car
still to come) would otherwise cap Y below the own lane while the ego waits behind the leader.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from .grid import node_index


@dataclass(frozen=True, slots=True)
class Vehicle:
    """A vehicle predicted at constant speed (road-frame speed, planner-frame Y)."""

    id: str
    s0: float       # m, X_j(0) - X_E(0), CG to CG
    v: float        # m/s, signed speed along +x (oncoming < 0)
    Y: float        # m, planner-frame lateral position of its centre
    length: float   # m
    width: float    # m
    a: float = 0.0  # m/s^2, measured acceleration along +x (the prediction's, not the QP's)


def rss_distance(v_rear: float, v_front: float, cfg) -> float:
    """Safe bumper gap (m) of a rear vehicle behind a front one, Shalev-Shwartz et al. (RSS,
    2017): the rear driver responds after rss_response s (accelerating at rss_accel meanwhile)
    and then brakes at rss_brake_follower, the front one brakes at up to rss_brake_ego."""
    m = cfg.margins
    rho, a = m.rss_response, m.rss_accel
    v_r = max(v_rear, 0.0)
    d = (v_r * rho + 0.5 * a * rho ** 2 + (v_r + rho * a) ** 2 / (2.0 * m.rss_brake_follower)
         - max(v_front, 0.0) ** 2 / (2.0 * m.rss_brake_ego))
    return max(d, 0.0)


def return_gap(v_follower: float, v_ego: float, cfg) -> float:
    """Bumper gap (m) the ego needs in front of the vehicle it overtook before sharing its lane:
    at least return_time_gap of the follower's speed, the RSS distance and m_lon."""
    m = cfg.margins
    return max(m.return_time_gap * v_follower, rss_distance(v_follower, v_ego, cfg), m.m_lon)


def escape_gap(L: Vehicle, Y0: float, vy0: float, ay0: float, dv0: float, ego_len: float,
               ego_wid: float, cfg) -> float | None:
    """d_front for an ego that is partly in the left lane, still overlapping laterally with the
    leader L ahead of it, and closing on it (docs/planner.md "Emergencies"): the constant-speed
    bumper gap left when the ego can at the earliest be beside it (lateral_clear_time within
    the QP's tightened limits), less 0.3 m; at least the extra closing the leader's measured
    braking adds by then (over accel_prediction_time) plus 0.5 m, so that the plan the QP
    finds still clears the accelerating prediction it is verified against. None when the
    ego is not in that situation (the nominal d_front applies)."""
    gap0 = L.s0 - 0.5 * (L.length + ego_len)             # m, bumper gap now
    dy = L.Y + 0.5 * (L.width + ego_wid) + cfg.margins.m_lat - Y0  # m, lateral overlap left
    if gap0 <= 0.0 or dy <= 0.0 or dv0 <= 0.0:
        return None
    vy_lim = 0.9 * min(cfg.limits.vy_max, cfg.limits.tan_heading * (L.v + dv0))
    t_c = lateral_clear_time(dy, vy0, ay0, cfg.solve.lat_tighten * cfg.limits.ay_max,
                             cfg.solve.lat_tighten * cfg.limits.jy_max, vy_lim)
    ta = min(t_c, cfg.verify.accel_prediction_time)
    brake = max(-L.a, 0.0)                                 # m/s^2
    shift = 0.5 * brake * ta ** 2 + brake * ta * (t_c - ta)  # m, the leader's extra closing
    return max(gap0 - dv0 * t_c - 0.3, shift + 0.5)


def lateral_clear_time(dy: float, vy0: float, ay0: float, ay_max: float, jy_max: float,
                       vy_max: float, t_max: float = 6.0) -> float:
    """Shortest time (s) to move dy (m) laterally from lateral speed vy0 (m/s) and acceleration
    ay0 (m/s^2): jerk jy_max (m/s^3) until the acceleration reaches ay_max (m/s^2), then held,
    the lateral speed capped at vy_max (m/s); t_max if not reached by then."""
    dt = 0.01
    t = _clear_times(t_max, dt)
    ay = np.minimum(min(ay0, ay_max) + jy_max * t, ay_max)
    # trapezoid integrals from 0 (a leading zero, then the running sums)
    vy = np.empty(len(t))
    vy[0] = 0.0
    np.cumsum(0.5 * dt * (ay[1:] + ay[:-1]), out=vy[1:])
    vy += vy0
    np.minimum(vy, vy_max, out=vy)
    y = np.empty(len(t))
    y[0] = 0.0
    np.cumsum(0.5 * dt * (vy[1:] + vy[:-1]), out=y[1:])
    k = int(y.searchsorted(dy))
    return float(t[min(k, len(t) - 1)])


@functools.lru_cache(maxsize=4)
def _clear_times(t_max: float, dt: float) -> np.ndarray:
    """lateral_clear_time's time samples (read-only, shared)."""
    t = np.arange(0.0, t_max + dt / 2, dt)
    t.flags.writeable = False
    return t


@dataclass(frozen=True, slots=True)
class Zones:
    """Critical zone and overtaking window of a platoon of leaders, in s (m)."""

    crit_lo: float
    crit_hi: float
    win_lo: float
    win_hi: float
    ymin_crit: float     # m, planner frame
    d_front: float       # m, bumper gap where the lateral overlap ends on the approach
    half_contact: float  # m, CG-to-CG distance to the first leader at bumper contact


def leader_zones(leaders: list[Vehicle], vL: float, dv_ref: float, ego_len: float,
                 ego_wid: float, cfg, dv_at=None, d_front_cap: float | None = None) -> Zones:
    """Zones of leaders overtaken together. The first leader fixes the frame speed vL; a member
    slightly faster or slower drifts in s, and its zone is stretched by the drift over the time
    the ego needs to clear it at dv_ref.

    dv_at(s): the nominal relative speed at s (grid.nominal_speed; default dv_ref everywhere):
    the approach gap d_front = m_lon + tau_f dv and the room for a lane change,
    lane_change_time * dv, are taken at the speed the ego will have there. d_front never
    exceeds the present bumper gap less 2 m (a following ego can always start its lane change:
    the approach speed bound of the QP keeps the time to collision).

    d_front_cap (m): a smaller d_front for an ego already moving out beside a leader it closes
    on (escape_gap): the gap at which it can be clear at the earliest, below m_lon if need be."""
    dv_at = dv_at or (lambda s: dv_ref)
    L0 = leaders[0]
    half0 = 0.5 * (L0.length + ego_len)
    d_front = cfg.margins.m_lon + cfg.margins.tau_f * float(dv_at(max(L0.s0 - half0, 0.0)))
    d_front = max(cfg.margins.m_lon, min(d_front, L0.s0 - half0 - 2.0))
    if d_front_cap is not None:
        d_front = min(d_front, d_front_cap)
    crit_lo, crit_hi, ymin_crit = np.inf, -np.inf, -np.inf
    for L in leaders:
        half = 0.5 * (L.length + ego_len)
        d_ret = return_gap(L.v, vL + dv_ref, cfg)
        s_lc = cfg.margins.lane_change_time * float(dv_at(max(L.s0, 0.0)))
        t_pass = max(0.0, L.s0 + half + d_ret + s_lc) / max(dv_ref, cfg.limits.eps_speed)
        drift = (L.v - vL) * t_pass
        crit_lo = min(crit_lo, L.s0 + min(0.0, drift) - half - d_front)
        crit_hi = max(crit_hi, L.s0 + max(0.0, drift) + half + d_ret)
        ymin_crit = max(ymin_crit, L.Y + 0.5 * L.width + 0.5 * ego_wid + cfg.margins.m_lat)
    s_in = cfg.margins.lane_change_time * float(dv_at(max(crit_lo, 0.0)))
    s_out = cfg.margins.lane_change_time * float(dv_at(max(crit_hi, 0.0)))
    return Zones(crit_lo, crit_hi, crit_lo - s_in, crit_hi + s_out, ymin_crit, d_front, half0)


@dataclass(slots=True)
class Ramp:
    vid: str
    kind: str              # "ahead" | "behind" (where the vehicle stays while the ego is left)
    c: float               # coefficient of t_k
    d: np.ndarray          # (N,) right-hand side on every node (before masking to the window)
    ya: float              # m, the own-lane apex of this ramp
    source: str = ""       # "oncoming" | "adjacent" (for reason codes)


@dataclass(slots=True)
class Corridor:
    s: np.ndarray          # m, grid nodes
    ymin: np.ndarray       # m, planner frame (C1)
    ymax: np.ndarray
    yref: np.ndarray
    wy: np.ndarray         # weight of (Y - yref)^2 per node
    crit: np.ndarray       # bool, critical zone
    k_lo: int              # first node of the window
    k_hi: int              # last node of the window
    ymax_own: float        # m, highest Y with the footprint wholly in the own lane
    z_lo: np.ndarray       # s/m per node, speed bound (v_max, approach TTC)
    t_lo: np.ndarray       # s, bounds on t_k (next leader stays ahead)
    t_hi: np.ndarray
    t_lo_src: list = field(default_factory=list)   # what set t bounds (reason codes)
    ramps: list = field(default_factory=list)       # active Ramps of the candidate
    k_go: int = 0          # ramps act on [k_go, k_hi]; the own lane before k_go

    def with_ramps(self, ramps: list[Ramp], k_go: int) -> Corridor:
        """The candidate's corridor: own lane before k_go, ramps masked to [k_go, k_hi]."""
        ymax = self.ymax
        if k_go > self.k_lo:
            ymax = ymax.copy()
            ymax[self.k_lo:k_go] = np.minimum(ymax[self.k_lo:k_go], self.ymax_own)
        act = np.zeros(len(self.s), bool)
        act[k_go:self.k_hi + 1] = True
        masked = [Ramp(r.vid, r.kind, r.c, np.where(act, r.d, np.inf), r.ya, r.source)
                  for r in ramps]
        return Corridor(self.s, self.ymin, ymax, self.yref, self.wy, self.crit, self.k_lo,
                        self.k_hi, self.ymax_own, self.z_lo, self.t_lo, self.t_hi,
                        self.t_lo_src, masked, k_go)


def build_corridor(s: np.ndarray, wl: float, zones: Zones, Y0: float, ego_wid: float,
                   slope: float, z_lo: np.ndarray, cfg) -> Corridor:
    """Box C1 (own lane, left lane in the window, beside the leader in the critical zone),
    yref (own-lane centre, left-lane centre beside the leader) and its weights.

    If Y0 is outside the box at s = 0 (the window moved since the last plan), the first nodes
    are widened so that the box contains a return into it at `slope` (dY/ds)."""
    w_r = 0.5 * ego_wid + cfg.margins.m_road                 # m, ego half width + road margin
    ymax_own = wl - w_r
    k_lo = node_index(s, zones.win_lo)
    k_hi = max(int(s.searchsorted(zones.win_hi + 1e-9)) - 1, k_lo)
    win = np.zeros(len(s), bool)
    win[k_lo:k_hi + 1] = (s[k_lo:k_hi + 1] >= zones.win_lo - 1e-9) & (s[k_lo:k_hi + 1] <= zones.win_hi + 1e-9)
    if not win.any():
        k_hi = k_lo - 1
    # the critical zone: the nodes in [crit_lo, crit_hi], one run of the increasing grid
    c0 = int(s.searchsorted(zones.crit_lo))
    c1 = int(s.searchsorted(zones.crit_hi, "right"))
    crit = np.zeros(len(s), bool)
    crit[c0:c1] = True
    ymin = np.full_like(s, w_r)
    ymax = np.where(win, 2.0 * wl - w_r, ymax_own)
    ymin[c0:c1] = min(zones.ymin_crit, 2.0 * wl - w_r)
    yref = np.full_like(s, 0.5 * wl)
    yref[c0:c1] = 1.5 * wl
    wy = np.full_like(s, cfg.weights.w_y)
    wy[c0:c1] = cfg.weights.w_y_crit
    if Y0 < ymin[0]:
        ymin = np.minimum(ymin, Y0 + slope * s)
    if Y0 > ymax[0]:
        ymax = np.maximum(ymax, Y0 - slope * s)
    t_lo, t_hi = _no_time_bounds(len(s))
    return Corridor(s, ymin, ymax, yref, wy, crit, k_lo, k_hi, ymax_own, z_lo, t_lo, t_hi)


@functools.lru_cache(maxsize=4)
def _no_time_bounds(n: int) -> tuple[np.ndarray, np.ndarray]:
    """t_lo = -inf, t_hi = +inf on n nodes (read-only, shared: stay_behind makes new arrays)."""
    lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
    lo.flags.writeable = hi.flags.writeable = False
    return lo, hi


def ramp(cor: Corridor, veh: Vehicle, vL: float, wl: float, ego_len: float, kind: str,
         G: float, width: float, source: str) -> Ramp:
    """The ramp of one vehicle (module docstring): |gap| G at the own-lane apex Ya, the
    left-lane centre at |gap| G + width. A vehicle reaching over the centre line into the own
    lane lowers the apex by as much."""
    offset = min(0.0, veh.Y - 0.5 * veh.width - wl)
    ya = cor.ymax_own + offset
    a = max(1.5 * wl - ya, 0.1) / max(width, 1.0)    # 1/1: lateral metres per metre of gap
    dv = veh.v - vL
    s = cor.s
    if kind == "ahead":        # Y <= ya + a (g - G),  g = s0 + dv t - s
        c = -a * dv
        d = ya + a * (veh.s0 - s - G)
    else:                      # Y <= ya + a (-g - G)
        c = a * dv
        d = ya + a * (s - veh.s0 - G)
    return Ramp(veh.id, kind, float(c), d, ya, source)


def oncoming_ramp(cor: Corridor, veh: Vehicle, vL: float, v_max: float, wl: float,
                  ego_len: float, first: bool, cfg) -> Ramp:
    """Oncoming car: the ego goes first (it stays ahead of the ego in x) with tau_onc of margin
    at the meeting, or it passes first and the ego enters tau_onc_after behind it. The margins
    are taken at the highest closing speed, v_max + |v|."""
    g0 = 0.5 * (veh.length + ego_len)
    clos = v_max - veh.v
    tau = cfg.margins.tau_onc if first else cfg.margins.tau_onc_after
    return ramp(cor, veh, vL, wl, ego_len, "ahead" if first else "behind",
                g0 + cfg.margins.m_lon + tau * clos, cfg.margins.ramp_time * clos, "oncoming")


def adjacent_ramp(cor: Corridor, veh: Vehicle, vL: float, vref: float, wl: float,
                  ego_len: float, ego_behind: bool, cfg) -> Ramp:
    """Adjacent same-direction car in the left lane: the ego follows it there (ego_behind) or
    moves in ahead of it, at adj_time_gap of the follower's speed, plus tau_f of the closing
    speed."""
    m = cfg.margins
    g0 = 0.5 * (veh.length + ego_len)
    if ego_behind:
        G = g0 + max(m.m_lon, m.adj_time_gap * vref) + m.tau_f * max(0.0, vref - veh.v)
    else:
        G = g0 + max(m.m_lon, m.adj_time_gap * veh.v) + m.tau_f * max(0.0, veh.v - vref)
    width = max(m.m_lon, m.ramp_time * abs(veh.v - vref))
    return ramp(cor, veh, vL, wl, ego_len, "ahead" if ego_behind else "behind", G, width,
                "adjacent")


def stay_behind(cor: Corridor, veh: Vehicle, vL: float, ego_len: float, dv_ref: float,
                cfg) -> None:
    """A next leader not overtaken by this candidate: the ego stays at least the approach gap
    behind it over the whole horizon, s_k <= s0 + (v - vL) t_k - lf, a bound on t_k."""
    lf = 0.5 * (veh.length + ego_len) + cfg.margins.m_lon + cfg.margins.tau_f * dv_ref
    rhs = cor.s + lf - veh.s0                        # (v - vL) t_k >= rhs
    dv = veh.v - vL
    if abs(dv) < 1e-6:
        cor.t_hi = np.where(rhs > 0, -1.0, cor.t_hi)   # infeasible where it binds
    elif dv > 0:
        cor.t_lo = np.maximum(cor.t_lo, rhs / dv)
    else:
        cor.t_hi = np.minimum(cor.t_hi, rhs / dv)
    cor.t_lo_src.append(veh.id)


def approach_speed_bound(s: np.ndarray, z_lo: float, gap0: float, g_end: float, ttc: float,
                         z0: float, ax_min: float, eps: float) -> np.ndarray:
    """z lower bounds (s/m) on the approach to the leader: at bumper gap g_k = gap0 - s_k the
    closing speed 1/z_k is at most g_k / ttc (the time to collision stays >= ttc), down to the
    gap g_end where the critical zone begins, wherever braking at ax_min from the current
    closing speed can reach it. gap0: bumper gap at s = 0."""
    out = np.full(len(s), z_lo)
    g = gap0 - s
    pos = g > g_end
    if not pos.any():
        return out
    dv0 = 1.0 / z0
    dv_brake = np.sqrt(np.maximum(dv0 ** 2 + 2.0 * ax_min * s, 0.0))
    z_reach = 1.0 / np.maximum(dv_brake, eps)
    bound = np.where(pos, ttc / np.where(pos, g, 1.0), 0.0)
    return np.maximum(out, np.minimum(bound, 0.95 * z_reach))
