"""Stage 5 of a planner call: the fallbacks when no candidate gives a verified plan
(docs/planner.md "Fallbacks").

1. Keep the previous plan while it still verifies against the fresh prediction.
2. With the ego (partly) in the left lane, an abort manoeuvre in the time domain (the s-domain
   QP cannot brake below the leader's speed): a constant-acceleration speed profile and
   quintic lateral moves (on into the left lane first, for the candidates that pass or evade
   there; back into the own lane once the return is clear). A candidate that comes back in
   without the planner's margins to the leader (m_lon behind it, the return gap in front of
   it) also has variants that wait in the left lane and return later. Of the verified
   candidates, those that keep the margins win, then the one back soonest, then the one with
   the largest gap to the vehicle ahead. If none verifies, of a QP plan and an abort that
   verify in emergency mode (no time-to-collision bound) the one that keeps the larger time to
   collision comes next; else the abort with the largest clearance is returned unverified
   (the per-step safety layer watches it).
3. Otherwise no plan: the driver follows the leader in ACC.
"""
from __future__ import annotations

import math

import numpy as np

from ego.lanes import lateral_gap
from ego.prediction import Prediction
from ego.types import Trajectory

from .verify import Verdict, verify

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


def _quintic_coeffs(y0, v0, a0, y1, T) -> np.ndarray:
    """Coefficients c_0..c_5 of the quintic from (y0, v0, a0) at u = 0 to (y1, 0, 0) at u = T
    (position, speed, acceleration boundary values: the minimum-jerk move of Flash and Hogan,
    1985, started from the ego's present lateral speed and acceleration)."""
    c = np.zeros(6)
    c[0], c[1], c[2] = y0, v0, 0.5 * a0
    M = np.array([[T ** 3, T ** 4, T ** 5], [3 * T ** 2, 4 * T ** 3, 5 * T ** 4],
                  [6 * T, 12 * T ** 2, 20 * T ** 3]])
    rhs = np.array([y1 - (y0 + v0 * T + 0.5 * a0 * T ** 2), -(v0 + a0 * T), -a0])
    c[3:] = np.linalg.solve(M, rhs)
    return c


# derivatives 1..3 of tau^k (k = 0..5) on 61 points of the normalised move tau in [0, 1]
_TAU = np.linspace(0.0, 1.0, 61)
_K = np.arange(6)
_D = [np.array([math.perm(k, d) for k in _K], float) * _TAU[:, None] ** np.maximum(_K - d, 0)
      for d in (1, 2, 3)]


def lateral_move(tg, y0, v0, a0, y1, t_start, speed, cfg):
    """The quickest quintic from (y0, v0, a0) at t_start to rest at y1 that keeps the abort
    limits, each at 90 %: lateral speed, heading at the ego's speed along the move (`speed`,
    m/s on the grid tg: a move late in a braking profile is slower), lateral acceleration and
    jerk; found by lengthening T from 2 s in steps of 10 % (checked on 61 points of the move).
    The move may start at the ego's present lateral speed and acceleration, the allowance
    fading over the move. If no T keeps them all, the T that breaks them least (the largest
    ratio to a limit). Returns (y, vy, T) on the grid tg, held before t_start (start values:
    use t_start > 0 only from rest) and after the move."""
    vy_cap = 0.9 * cfg.limits.vy_max                         # m/s
    tan_h = 0.9 * cfg.limits.tan_heading
    ay_lim = max(0.9 * cfg.fallback.abort_ay_max, abs(a0))   # m/s^2
    jy_lim = 0.9 * cfg.fallback.abort_jy_max                 # m/s^3
    allowance = abs(v0) * (1.0 - _TAU)                       # m/s, the present lateral speed
    T = 2.0
    best: tuple = (math.inf, T, None)           # (worst ratio to a limit, T, coefficients)
    for _ in range(40):
        c = _quintic_coeffs(y0, v0, a0, y1, T)
        b = c * T ** _K                          # coefficients in tau = u / T
        vy, ay, jy = (_D[d] @ b / T ** (d + 1) for d in range(3))
        v_move = np.interp(t_start + _TAU * T, tg, speed)
        vy_lim = np.maximum(np.minimum(vy_cap, tan_h * np.maximum(v_move, 1.0)), allowance)
        worst = max(float((np.abs(vy) / vy_lim).max()), float(np.abs(ay).max()) / ay_lim,
                    float(np.abs(jy).max()) / jy_lim)
        if worst < best[0]:
            best = (worst, T, c)
        if worst <= 1.0:
            break
        T *= 1.1
    _, T, c = best
    u = np.clip(tg - t_start, 0.0, T)
    y = np.polyval(c[::-1], u)
    vy = np.polyval((c[1:] * _K[1:])[::-1], u)
    vy = np.where(tg > t_start + T, 0.0, vy)
    return y, vy, T


def _min_headway(tr: Trajectory, states, pred: Prediction, ego_len: float, ego_wid: float) -> float:
    """The smallest predicted bumper gap (m) along x between the ego on `tr` (footprint taken
    straight) and any vehicle ahead of it driving +x whose lateral extent overlaps the ego's
    (the referee's headway, docs/formats.md `min_headway_m`); inf if there is none. `states`:
    pred.state_at(tr.t), (x, vx) of every vehicle on the trajectory's grid."""
    if len(pred) == 0:
        return math.inf
    ox, ovx = states                                    # (T, n)
    dxc = ox - tr.x[:, None]
    gap_x = dxc - (0.5 * ego_len + pred.half_x[None, :])
    shared = lateral_gap(tr.y[:, None], 0.5 * ego_wid, pred.y[None, :], pred.half_y[None, :]) < 0.0
    ahead = shared & (dxc > 0.0) & (ovx > 0.0)
    return float(gap_x[ahead].min()) if ahead.any() else math.inf


def abort_plan(t_abs: float, x0: float, y0: float, vx0: float, vy0: float, ay0: float,
               leader: tuple[float, float, float, str] | None, pred: Prediction, ego_len: float,
               ego_wid: float, lane_width: float, v_max: float, cfg):
    """Best abort trajectory: (Trajectory | None, level, description, predicted min time to
    collision in s), level "nominal" (it verifies), "emergency" (it verifies without the
    time-to-collision bound: the one that keeps the largest) or "unverified" (none does: the
    one with the largest clearance).

    vy0, ay0: the ego's lateral speed (m/s) and acceleration (m/s^2) now, where every lateral
    move starts. leader: (x, vx, length, id) of the vehicle being overtaken (absolute, at
    t_abs), or None.
    Candidates: brake at three levels (below the leader's present speed and, if it brakes, below
    its lowest predicted speed) and return once behind the leader; move on into the
    left lane and complete the pass at full acceleration; move into the left lane while
    braking and return behind the leader (the escape from a leader braking beside the ego);
    return now at constant speed. A candidate that returns without the margin to the leader
    (m_lon behind it, the return gap in front of it) also has variants that wait in the left
    lane and return later; the margin decides first (docs/planner.md "Fallbacks")."""
    dt = cfg.output.output_dt
    own, left = -0.5 * lane_width, 0.5 * lane_width
    tg = np.arange(0.0, ABORT_HORIZON + dt / 2, dt)
    # every candidate is on the grid t_abs + tg: the traffic predicted on it once
    states = pred.state_at(t_abs + tg) if len(pred) else None
    overtaken = (leader[3],) if leader is not None else ()
    xl = None
    v_back = max(0.0, (leader[1] if leader else vx0) - 2.0)   # m/s, 2 m/s below the leader now
    backs = [v_back]
    if leader is not None:
        if states is not None and leader[3] in pred.ids:
            # the leader as the verification predicts it, with its measured acceleration
            j = pred.ids.index(leader[3])
            xl = states[0][:, j]
            # a leader that brakes as the ego aborts: braking back behind it needs a speed
            # below its predicted one, so the brakes also go down to 2 m/s below its lowest
            # (the present speed stays a target: ahead of a leader that brakes harder than the
            # ego, the way back in is in front of it)
            v_low = max(0.0, float(states[1][:, j].min()) - 2.0)
            if v_low < v_back:
                backs.append(v_low)
        else:
            xl = leader[0] + leader[1] * tg
    ax_min, ax_max = cfg.limits.ax_min, cfg.limits.ax_max
    options = [(ax_min * f, "brake", vb) for vb in backs for f in (0.5, 0.75, 0.95)]
    options.append((ax_max * 0.95, "complete", v_max))
    options += [(ax_min * 0.75, "evade", vb) for vb in backs]
    options.append((0.0, "now", vx0))
    common = dict(left_time_left=np.inf, ay_max=cfg.fallback.abort_ay_max)
    m_lon = cfg.margins.m_lon

    def verified(tr):
        """(level, verdict, in front of the leader only with the return gap of a pass): one
        verification with the cut-in check, the last of verify's checks, so a trajectory that
        fails only that one has passed every other and keeps its level."""
        for level, emergency in (("nominal", False), ("emergency", True)):
            ver = verify(tr, pred, ego_len, ego_wid, lane_width, v_max, cfg, overtaken=overtaken,
                         emergency=emergency, **common)
            if ver.ok:
                return level, ver, True
            if ver.code == "cut_in":
                return level, Verdict(True, "", "", ver.min_clearance, ver.min_ttc), False
        return "unverified", ver, True

    def returning(x, v, ax, lateral, t_left, t_start):
        """The trajectory that returns into the own lane from t_start (later if the lateral
        motion must come to rest first): (back at, trajectory, the return's start)."""
        y, vy = lateral
        y_from, v_from, a_from = (left, 0.0, 0.0) if t_left > 0.0 else (y0, vy0, ay0)
        if t_start > 0.0 and t_left == 0.0:
            # wait for the return: bring the present lateral motion to rest (a quintic to rest
            # over T covers about v0 T / 2 m, T >= 2 s) and hold there
            y_hold = float(np.clip(y0 + vy0, own, left))
            y, vy, T_h = lateral_move(tg, y0, vy0, ay0, y_hold, 0.0, v, cfg)
            y_from, v_from, a_from = y_hold, 0.0, 0.0
            t_start = max(t_start, T_h)
        y_r, vy_r, T = lateral_move(tg, y_from, v_from, a_from, own, t_start, v, cfg)
        back = tg >= t_start
        y, vy = np.where(back, y_r, y), np.where(back, vy_r, vy)
        return t_start + T, Trajectory(t_abs + tg, x, y, v, vy, ax), t_start

    candidates = []     # (back at, level, verdict, trajectory, description, margin)
    for a, kind, v_t in options:
        xs, v, ax = _speed_profile(tg, vx0, a, v_t)
        x = x0 + xs
        lateral = np.full_like(tg, y0), np.full_like(tg, vy0)
        t_left = 0.0                    # s, when the move into the left lane (if any) ends
        if kind in ("complete", "evade") and y0 < left - 0.05:
            y, vy, t_left = lateral_move(tg, y0, vy0, ay0, left, 0.0, v, cfg)
            lateral = y, vy
        if leader is None or kind == "now":
            t_start = 0.0
        else:
            gap = 0.5 * (ego_len + leader[2]) + m_lon     # m, CG to CG: m_lon bumper gap
            ok = (x <= xl - gap) if kind in ("brake", "evade") else (x >= xl + gap)
            ok &= tg >= t_left
            if not ok.any():
                continue
            t_start = float(tg[np.argmax(ok)])
        name = f"{kind} a={a:.2f}"
        if len(backs) > 1 and kind in ("brake", "evade"):
            name += f" to {v_t:.1f} m/s"
        back_at, tr, _ = returning(x, v, ax, lateral, t_left, t_start)
        level, ver, cut_in_kept = verified(tr)
        headway = _min_headway(tr, states, pred, ego_len, ego_wid)
        # the margins: m_lon to the vehicle ahead once back in the lane and, come back in front
        # of the leader (a completed pass, or a leader braking harder than the ego), the return
        # gap of a pass to it (verify's cut-in check, corridor.return_gap)
        kept = (headway >= m_lon and cut_in_kept, headway)
        candidates.append((back_at, level, ver, tr, name, kept))
        if kind != "now" and leader is not None and not kept[0]:
            # back in without the margin to the leader (it speeds up as the ego draws level,
            # or the ego still brakes as it returns): the same speed profile, waiting in the
            # left lane (not astride the lane line, beside the leader) and returning in steps
            # of 0.5 s later, up to 6 s; the first that keeps the margin is a candidate too
            if t_left == 0.0 and y0 < left - 0.05:
                y, vy, t_left = lateral_move(tg, y0, vy0, ay0, left, 0.0, v, cfg)
                lateral = y, vy
            last = back_at
            for k in range(1, 13):
                back_at, tr, start = returning(x, v, ax, lateral, t_left,
                                               max(t_start + 0.5 * k, t_left))
                if back_at == last:
                    continue            # put off less than the lateral hold takes: the same
                last = back_at
                headway = _min_headway(tr, states, pred, ego_len, ego_wid)
                if headway < m_lon:
                    continue
                level, ver, cut_in_kept = verified(tr)
                if cut_in_kept:
                    candidates.append((back_at, level, ver, tr,
                                       f"{name}, return at +{start:.1f} s", (True, headway)))
                    break
    if not candidates:
        return None, "unverified", "no abort candidate", -math.inf
    nominal = [c for c in candidates if c[1] == "nominal"]
    if nominal:
        # those that keep the margin to the leader first; then back soonest; of those back at
        # the same time (the brake levels, when the return can start at once), the one that
        # keeps the largest gap to the vehicle ahead
        best = min(nominal, key=lambda c: (not c[5][0], c[0], -c[5][1]))
        return best[3], "nominal", best[4], best[2].min_ttc
    emergency = [c for c in candidates if c[1] == "emergency"]
    if emergency:
        # no abort keeps the time-to-collision bound: the one that keeps the largest time to
        # collision (of those that keep the margin to the leader), then back soonest
        best = min(emergency, key=lambda c: (not c[5][0], -c[2].min_ttc, c[0], -c[5][1]))
        return best[3], "emergency", best[4], best[2].min_ttc
    best = max(candidates, key=lambda c: c[2].min_clearance if np.isfinite(c[2].min_clearance) else -1e9)
    return best[3], "unverified", f"{best[4]}: {best[2].reason}", -math.inf
