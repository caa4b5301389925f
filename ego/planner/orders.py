"""Stage 2 of a planner call: candidate orders and their screens (docs/planner.md "Orders").

"Before OR after" another vehicle is a union of half-spaces, not convex, so every ordering
decision is made outside the QP: which leaders are overtaken together (a platoon), how many
oncoming cars pass first (gap io), which adjacent gap the ego moves into (gap ia). Each
combination is one candidate QP. Before any solve, a candidate is rejected by cheap necessary
conditions (the present position, the time screen, the time in the left lane), each with a
reason code (reasons.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .corridor import (
    Corridor,
    Ramp,
    Vehicle,
    adjacent_ramp,
    approach_speed_bound,
    build_corridor,
    escape_gap,
    leader_zones,
    oncoming_ramp,
    stay_behind,
)
from .grid import node_index, nominal_speed, s_grid
from .qp import QPData
from .screens import choose_k_go, kinematic_bounds, prune_ramps, screen_times
from .situation import Situation

UNSEEN_LENGTH = 4.6   # m, the unseen oncoming car when none is seen: a passenger car (SUMO's
UNSEEN_WIDTH = 1.8    # m  passenger vType)


@dataclass(slots=True)
class Candidate:
    name: str             # "L<leaders>/O<oncoming first>/A<adjacent gap>", e.g. "L1/O0/A0"
    key: str              # the same order named by the vehicles around its gaps: stable while
                          # cars move from one gap index to the next (solver slots, warm starts)
    data: QPData
    platoon: tuple        # ids of the leaders overtaken
    needs_speed: bool     # some vehicle must be passed first: may need up to v_max
    primary: bool         # the first order (overtake now, ahead of every oncoming car seen)
                          # of the smallest platoon that leaves room to return (docs/planner.md)


@dataclass(frozen=True, slots=True)
class Rejection:
    order: str
    code: str
    detail: str
    primary: bool = False   # the rejected order was the first one (overtake now)

    def __str__(self) -> str:
        return f"{self.order}: {self.detail}"


@dataclass(frozen=True, slots=True)
class Frame:
    """What the orders need besides the situation."""

    lane_width: float
    speed_limit: float
    ego_len: float
    ego_wid: float
    vref: float
    v_max: float
    left_time_left: float     # s the ego may still spend in the left lane
    two_way: bool             # the left lane is the oncoming lane (road.layout two_way)


def initial_state(sit: Situation, vL: float, v_max: float, cfg) -> tuple[float, float, float]:
    """z0, p0, q0 from the measured state, clipped into C2-C5 (a replan starts where the ego is,
    with the derivatives it has, so the reference has no kinks)."""
    vx0 = min(max(sit.vx, vL + cfg.limits.eps_speed), v_max)
    z0 = 1.0 / (vx0 - vL)
    plim = 0.98 * min(cfg.limits.tan_heading * (1.0 + vL * z0), cfg.limits.vy_max * z0)
    p0 = min(max(sit.vy * z0, -plim), plim)
    ax0 = min(max(sit.ax, 0.9 * cfg.limits.ax_min), 0.9 * cfg.limits.ax_max)
    return z0, p0, -ax0 * z0 ** 3


@dataclass(slots=True)
class _Platoon:
    """What the orders of one platoon share: grid, corridor and each vehicle's ramps."""

    index: int                # j: leaders 1..j+1 are overtaken
    ids: tuple
    s: np.ndarray
    base: Corridor            # without ramps
    t_nom: np.ndarray
    k_go_max: int
    onc_r: list               # per oncoming car: (ramp if it stays ahead, if it passes first)
    unseen_r: Ramp | None     # the unseen oncoming car's (scope.unseen_oncoming)
    adj_r: list               # per adjacent car: (ramp if the ego follows it, if it leads it)
    bounds: tuple             # kinematic_bounds of the grid (arrival times, screens.py)


def candidate_orders(sit: Situation, fr: Frame, cfg) -> tuple[list[Candidate], list[Rejection]]:
    """Candidate orders (platoons x oncoming gaps x adjacent gaps), each with its QP data, and
    the rejections of those screened out. Oncoming gaps go nearest first (overtake now, then
    after one car, after two, ...); adjacent gaps nearest to the ego's position first; at most
    max_gaps of each that pass the screens, at most max_candidates in all."""
    Ls, onc, adj = list(sit.leaders), list(sit.oncoming), list(sit.adjacent)
    vL = Ls[0].v
    dv_ref = fr.vref - vL
    z0, p0, q0 = initial_state(sit, vL, fr.v_max, cfg)
    dv0 = 1.0 / z0

    def dv_at(x):
        return nominal_speed(x, dv0, dv_ref, cfg)

    out: list[Candidate] = []
    rejected: list[Rejection] = []
    ia_now = sum(1 for a in adj if a.s0 < 0.0)        # adjacent cars behind the ego
    n_pl = _platoon_size(Ls, vL, dv_ref, fr, cfg, dv_at)
    j_first = None            # the smallest platoon built: its first order is the primary one
    for j in range(n_pl):
        pl = _platoon(j, sit, fr, cfg, z0, dv_at)
        if isinstance(pl, Rejection):
            # no room to return before leader j + 2: the larger platoon that takes that leader
            # in holds the primary order, and its rejection says why the ego stays behind
            # (docs/planner.md "Orders")
            rejected.append(Rejection(pl.order, pl.code, pl.detail,
                                      j_first is None and j == n_pl - 1))
            continue
        if j_first is None:
            j_first = j
        n_adj = 0
        for ia in sorted(range(len(adj) + 1), key=lambda i: (abs(i - ia_now), i)):
            if n_adj >= cfg.orders.max_gaps:
                break
            n_onc = 0
            for io in range(len(onc) + 1):
                name = f"L{j + 1}/O{io}/A{ia}"
                primary = j == j_first and io == 0 and ia == ia_now
                if n_onc >= cfg.orders.max_gaps or len(out) >= cfg.orders.max_candidates:
                    rejected.append(Rejection(name, "beyond_max_gaps", "beyond max_gaps", primary))
                    continue
                res = _order(pl, io, ia, name, sit, fr, cfg, z0, p0, q0)
                if isinstance(res, Rejection):
                    rejected.append(Rejection(res.order, res.code, res.detail, primary))
                    continue
                res.primary = primary
                out.append(res)
                n_onc += 1
            n_adj += n_onc > 0
    return out, rejected


def _platoon_size(Ls, vL, dv_ref, fr: Frame, cfg, dv_at) -> int:
    """Leaders overtaken together: the next leader within the horizon joins only while the
    windows overlap; with room between them the ego returns in between (two overtakes,
    report §5.2.1)."""
    n = 1
    for L in Ls[1:3]:
        if L.s0 >= cfg.grid.horizon * dv_ref:
            break
        z_pl = leader_zones(Ls[:n], vL, dv_ref, fr.ego_len, fr.ego_wid, cfg, dv_at)
        z_nx = leader_zones([L], vL, dv_ref, fr.ego_len, fr.ego_wid, cfg, dv_at)
        if z_nx.win_lo - z_pl.win_hi > cfg.orders.platoon_gap:
            break
        n += 1
    return n


def _platoon(j: int, sit: Situation, fr: Frame, cfg, z0: float, dv_at) -> _Platoon | Rejection:
    """Grid, corridor (box, yref, speed bounds, next leader) and ramps for platoon j."""
    w = fr.lane_width
    Ls, onc, adj = sit.leaders, sit.oncoming, sit.adjacent
    L0 = Ls[0]
    vL = L0.v
    dv_ref = fr.vref - vL
    cap = None
    if sit.in_left:
        cap = escape_gap(L0, sit.Y0, sit.vy, sit.ay, 1.0 / z0, fr.ego_len, fr.ego_wid, cfg)
    zones = leader_zones(list(Ls[: j + 1]), vL, dv_ref, fr.ego_len, fr.ego_wid, cfg, dv_at, cap)
    S_hard = zones.win_hi + 30.0                  # room to return before the horizon ends
    S = max(cfg.grid.horizon * dv_ref, S_hard)
    if j + 1 < len(Ls) and Ls[j + 1].v - vL <= 1e-6:
        # the next leader stays ahead and does not drift away in s: the grid, which the ego
        # traverses, must end behind it
        nx = Ls[j + 1]
        S_cap = nx.s0 - (0.5 * (nx.length + fr.ego_len) + cfg.margins.m_lon
                         + cfg.margins.tau_f * dv_ref)
        if S_cap < S_hard:
            return Rejection(f"L{j + 1}", "next_leader", f"no room to return before leader {j + 2}")
        S = min(S, S_cap)
    dv0 = 1.0 / z0
    s = s_grid(S, dv0, dv_ref, cfg)
    z_vmax = 1.0 / (fr.v_max - vL)
    if sit.in_left:
        z_lo = np.full(len(s), z_vmax)
    else:
        z_lo = approach_speed_bound(s, z_vmax, L0.s0 - zones.half_contact, zones.d_front,
                                    cfg.margins.ttc_min, z0, cfg.limits.ax_min,
                                    cfg.limits.eps_speed)
    slope = cfg.orders.widen_slope * cfg.limits.tan_heading * (1.0 + vL * z0)
    base = build_corridor(s, w, zones, sit.Y0, fr.ego_wid, slope, z_lo, cfg)
    if j + 1 < len(Ls):
        stay_behind(base, Ls[j + 1], vL, fr.ego_len, dv_ref, cfg)
    half_lc = 0.5 * cfg.margins.lane_change_time * float(dv_at(max(zones.crit_lo, 0.0)))  # m
    k_go_max = max(base.k_lo, node_index(s, zones.crit_lo - half_lc))
    unseen_r = None
    if fr.two_way and cfg.scope.unseen_oncoming:
        # every oncoming car seen passing first, or none seen, does not make the road beyond
        # the detection range empty: one more car, at the speed limit (or the fastest seen),
        # comes after them, as long as the longest seen (a passenger car if none is seen)
        v_u = max([fr.speed_limit] + [-o.v for o in onc])
        if onc:
            length, width = max(o.length for o in onc), max(o.width for o in onc)
        else:
            length, width = UNSEEN_LENGTH, UNSEEN_WIDTH
        unseen = Vehicle("unseen", cfg.scope.detection_range, -v_u, 1.5 * w, length, width)
        unseen_r = oncoming_ramp(base, unseen, vL, fr.v_max, w, fr.ego_len, True, cfg)
    return _Platoon(
        j, tuple(L.id for L in Ls[: j + 1]), s, base, s / max(dv0, cfg.limits.eps_speed), k_go_max,
        [(oncoming_ramp(base, o, vL, fr.v_max, w, fr.ego_len, True, cfg),
          oncoming_ramp(base, o, vL, fr.v_max, w, fr.ego_len, False, cfg)) for o in onc],
        unseen_r,
        [(adjacent_ramp(base, a, vL, fr.vref, w, fr.ego_len, True, cfg),
          adjacent_ramp(base, a, vL, fr.vref, w, fr.ego_len, False, cfg)) for a in adj],
        kinematic_bounds(s, z0, vL, fr.v_max, cfg))


def _order(pl: _Platoon, io: int, ia: int, name: str, sit: Situation, fr: Frame, cfg,
           z0: float, p0: float, q0: float) -> Candidate | Rejection:
    """One order: oncoming cars 1..io pass first, the others (and, when every car seen passes
    first or none is seen, the unseen one) after the ego; adjacent cars 1..ia end behind the
    ego."""
    vL = sit.leaders[0].v
    ramps = [r[0] if k >= io else r[1] for k, r in enumerate(pl.onc_r)]
    if io == len(pl.onc_r) and pl.unseen_r is not None:
        ramps.append(pl.unseen_r)
    ramps += [r[0] if k >= ia else r[1] for k, r in enumerate(pl.adj_r)]
    k_go = choose_k_go(pl.base, ramps, pl.t_nom, pl.k_go_max)
    cor = pl.base.with_ramps(ramps, k_go)
    s = pl.s
    if k_go == 0 and any(r.d[0] < sit.Y0 - 1e-6 for r in cor.ramps):
        return Rejection(name, "current_position", "the present position already violates the order")
    # the Occ row bounds the time between the window's nodes; the footprint crosses the lane
    # line between nodes, and the exact check (check.py) measures the true stay
    ka = 0 if sit.in_left else k_go
    occ = (ka, max(cor.k_hi, ka), fr.left_time_left) if cor.k_hi >= ka else None
    if occ is not None:
        # the shortest stay: full acceleration from the ego's speed now
        lo_t = pl.bounds[0]
        t_min = float(lo_t[occ[1]] - lo_t[ka])
        if t_min > fr.left_time_left:
            return Rejection(name, "occupancy", f"at least {t_min:.1f} s in the left lane "
                             f"(at most {fr.left_time_left:.1f} s)")
    if cfg.orders.screen_orders:
        code, _ = screen_times(cor, pl.bounds, cfg)
        if code:
            return Rejection(name, code, "no time window for the order")
    if cfg.orders.prune_ramps:
        prune_ramps(cor, pl.bounds)
    dv_ref = fr.vref - vL
    data = QPData(s, vL, 1.0 / dv_ref, cor.z_lo, 1.0 / cfg.limits.eps_speed, sit.Y0, z0, p0, q0,
                  sit.ay, 0.5 * fr.lane_width, cor.ymin, cor.ymax, cor.yref, cor.t_lo, cor.t_hi,
                  [r.c for r in cor.ramps], [r.d for r in cor.ramps], 10.0 * dv_ref, cor.wy, occ,
                  # the footprint turned by a 3 deg course angle reaches 0.15 m further out
                  y_left=fr.lane_width - 0.5 * fr.ego_wid - 0.15,
                  stay_limit=fr.left_time_left)
    needs_speed = io < len(pl.onc_r) or ia > 0 or not (pl.onc_r or pl.adj_r)
    onc_ids = [o.id for o in sit.oncoming]
    adj_ids = [a.id for a in sit.adjacent]
    key = (f"L{pl.index + 1}/O:{onc_ids[io - 1] if io else '-'}"
           f"/A:{adj_ids[ia - 1] if ia else '-'}|{adj_ids[ia] if ia < len(adj_ids) else '-'}")
    return Candidate(name, key, data, pl.ids, needs_speed, False)
