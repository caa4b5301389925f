"""Necessary conditions on a candidate order, checked before any QP solve (docs/planner.md
"Screens"): each rejects only orders whose QP is infeasible, so they save solver time without
losing plans.

- time windows: every bound on the arrival time t_k at s_k that the constraints imply with
  Y_k >= ymin_k (the ramps, the next leader) and the kinematics (full acceleration, full braking);
- screen_times: arrival times can only grow as fast as the full-acceleration profile allows.
(A speed-and-time reachability through the same windows was tried: it rejected almost nothing
more at 3 ms a candidate. The candidates that pass and are infeasible fail on the coupling of
the lateral motion with the ramps; the solver's iteration cap bounds their cost.)
Also here: pruning ramp rows that cannot bind, and the first node of the left-lane window.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .corridor import Corridor, Ramp
from .operators import grid_terms


def kinematic_bounds(s: np.ndarray, z0: float, vL: float, v_max: float, cfg):
    """Bounds on the arrival time t_k at s_k from the kinematics alone: no earlier than at full
    acceleration to v_max, no later than at full braking to vL + eps (loosened by screen_slack,
    so that the QP's discretisation never makes them too strict). Returns (lo, hi, z_lo)."""
    sl = 1.0 + cfg.orders.screen_slack
    dv0 = 1.0 / z0
    dv_top = max(v_max - vL, dv0)
    lim = cfg.limits
    dvf = np.minimum(np.sqrt(dv0 ** 2 + 2.0 * lim.ax_max * sl * s), dv_top)
    dvs = np.maximum(np.sqrt(np.maximum(dv0 ** 2 + 2.0 * lim.ax_min * sl * s, 0.0)), lim.eps_speed)
    half = grid_terms(s).half                        # h/2

    def cum(iz):                                     # trapezoid travel times
        out = np.empty(len(iz))
        out[0] = 0.0
        (half * (iz[:-1] + iz[1:])).cumsum(out=out[1:])
        return out

    lo = cum(1.0 / dvf)
    lo /= sl                                         # cum / sl - slack, in place
    lo -= cfg.orders.screen_slack_t
    hi = cum(1.0 / dvs)
    hi *= sl
    hi += cfg.orders.screen_slack_t
    return lo, hi, 1.0 / dv_top / sl


def time_windows(cor: Corridor, bounds, cfg, sources: bool = True):
    """(lo, hi, src_lo, src_hi, K, code): bounds on t_k, what set each (a reason code), the
    full-acceleration arrival times K, and a code if a ramp already forbids a node outright.
    bounds: kinematic_bounds of the corridor's grid (computed once per platoon). sources:
    False leaves src_lo and src_hi None (the same bounds, without their reason codes)."""
    s = cor.s
    sl = 1.0 + cfg.orders.screen_slack
    st = cfg.orders.screen_slack_t
    lo, hi, _ = bounds
    K = lo
    src_lo: Any = None
    src_hi: Any = None
    tl, th = cor.t_lo - st, cor.t_hi + st
    m_lo, m_hi = tl > lo, th < hi
    lo, hi = np.where(m_lo, tl, lo), np.where(m_hi, th, hi)
    if sources:
        src_lo = np.where(m_lo, "next_leader", np.full(len(s), "", dtype=object))
        src_hi = np.where(m_hi, "next_leader", np.full(len(s), "", dtype=object))
    if not cor.ramps:
        return lo, hi, src_lo, src_hi, K, ""
    # all ramps at once: (R, N) rooms c_r t_k <= d_rk - ymin_k
    c = np.array([r.c for r in cor.ramps])
    room = np.array([r.d for r in cor.ramps]) - cor.ymin[None, :]
    fin = np.isfinite(room)
    codes = np.array([_ramp_code(r) for r in cor.ramps], dtype=object)
    flat = np.abs(c) <= 1e-12
    if flat.any():
        bad = np.any(fin[flat] & (room[flat] < -1e-6), axis=1)
        if bad.any():
            return lo, hi, src_lo, src_hi, K, codes[flat][np.argmax(bad)]
    with np.errstate(invalid="ignore", divide="ignore"):
        up = c > 1e-12
        if up.any():
            b = np.where(fin[up], room[up] / c[up, None] * sl + st, np.inf)
            i = np.argmin(b, axis=0)
            bmin = b[i, np.arange(len(s))]
            m = bmin < hi
            hi = np.where(m, bmin, hi)
            if sources:
                src_hi = np.where(m, codes[up][i], src_hi)
        dn = c < -1e-12
        if dn.any():
            b = np.where(fin[dn], room[dn] / c[dn, None] / sl - st, -np.inf)
            i = np.argmax(b, axis=0)
            bmax = b[i, np.arange(len(s))]
            m = bmax > lo
            lo = np.where(m, bmax, lo)
            if sources:
                src_lo = np.where(m, codes[dn][i], src_lo)
    return lo, hi, src_lo, src_hi, K, ""


def screen_times(cor: Corridor, bounds, cfg):
    """Necessary condition for a candidate (its QP is infeasible if this fails): with Y_k >=
    ymin_k each ramp row Y_k + c t_k <= d_k bounds t_k from one side (c > 0 an upper bound,
    c < 0 a lower one), the next-leader rows bound t_k, and so do the kinematics. From s_j on,
    the ego needs at least the time the full-acceleration profile needs (it cannot be faster at
    s_j than that profile), so the earliest feasible arrival is L_k = max_j<=k (lo_j + K_k - K_j)
    with K the full-acceleration arrival times; the order is impossible if L_k > hi_k somewhere.
    Returns (code, (lo, hi)): code "" if it passes, else the reason code of the bound that
    closed the window."""
    lo, hi, _, _, K, code = time_windows(cor, bounds, cfg, sources=False)
    if code:
        return code, (lo, hi)
    base = lo - K
    L = K + np.maximum.accumulate(base)
    late = L > hi
    if not late.any():
        return "", (lo, hi)
    _, _, src_lo, src_hi, _, _ = time_windows(cor, bounds, cfg)    # what closed the window
    k = int(late.argmax())
    return src_hi[k] or src_lo[int(np.argmax(base[:k + 1]))] or "qp_infeasible", (lo, hi)


def _ramp_code(r: Ramp) -> str:
    if r.source == "adjacent":
        return "adjacent_blocked"
    return "oncoming_ahead" if r.kind == "ahead" else "oncoming_passing"


def prune_ramps(cor: Corridor, bounds) -> None:
    """Drop ramp rows that cannot bind: a ramp never below ymax over the kinematically possible
    arrival times [lo_k, hi_k], or everywhere at least as loose as another ramp kept (both
    affine in t_k: compared at lo_k and hi_k). Exact: the feasible set is unchanged, the QP
    smaller."""
    if not cor.ramps:
        return
    lo, hi, _ = bounds
    act = np.isfinite(cor.ramps[0].d)
    if not act.any():
        cor.ramps = []
        return
    lo_w, hi_w = lo[act], hi[act]
    b_lo = np.array([r.d[act] - r.c * lo_w for r in cor.ramps])
    b_hi = np.array([r.d[act] - r.c * hi_w for r in cor.ramps])
    ymax = cor.ymax[act]
    R = len(cor.ramps)
    drop = np.all(np.minimum(b_lo, b_hi) >= ymax[None, :] + 1e-6, axis=1)
    for r in range(R):
        if drop[r]:
            continue
        for i in range(R):
            if i == r or drop[i]:
                continue
            tight = np.all(b_lo[i] <= b_lo[r] + 1e-9) and np.all(b_hi[i] <= b_hi[r] + 1e-9)
            if tight and (i < r or not (np.all(b_lo[r] <= b_lo[i] + 1e-9)
                                        and np.all(b_hi[r] <= b_hi[i] + 1e-9))):
                drop[r] = True
                break
    cor.ramps = [cor.ramps[i] for i in np.flatnonzero(~drop)]


def choose_k_go(cor: Corridor, ramps: list[Ramp], t_nom: np.ndarray, k_max: int) -> int:
    """First window node from which the ego may use the left lane: the first where no ramp,
    evaluated at the nominal arrival time t_nom, caps Y below the own lane (an oncoming car
    still to pass, an adjacent car not yet ahead), at most k_max."""
    k_lo, k_hi = cor.k_lo, cor.k_hi
    if not ramps or k_hi < k_lo:
        return k_lo
    ok = np.ones(k_hi - k_lo + 1, bool)
    for r in ramps:
        rhs = r.d[k_lo:k_hi + 1] - r.c * t_nom[k_lo:k_hi + 1]
        ok &= rhs >= r.ya - 1e-3
    first = np.flatnonzero(ok)
    k = k_lo + int(first[0]) if len(first) else k_max
    return int(min(max(k, k_lo), max(k_max, k_lo)))

