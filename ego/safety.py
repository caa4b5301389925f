"""The per-step safety layer of the driving stack (docs/architecture.md "Safety layer").

Every step, on the measured states (not on a prediction made at the last replan):

* Longitudinal guard. For every same-direction vehicle ahead in the ego's path (its lateral
  extent overlaps the ego's, now or where the tracked reference takes the ego within
  `guard_look` s), the braking the ego needs to keep `guard_gap` m to it if that vehicle keeps
  its measured deceleration until it stops (required_decel). Above `guard_engage` m/s^2 the
  guard overrides the acceleration command with that braking (plus a margin, at most
  `guard_brake_max`), until the need falls below `guard_release`. A vehicle the reference takes
  the ego out of the lane of before contact does not count. Whatever the mode (cruise, follow,
  overtake), the ego never closes below guard_gap on a vehicle it can still stop behind.
* Replan triggers. The planner is called beside its period when a vehicle the tracked plan was
  verified against moves away from its predicted state (speed by `replan_dev_speed`, position by
  `replan_dev_pos`, acceleration by `replan_dev_accel`), when a vehicle the plan did not know
  enters the ego lane ahead or comes against a plan that uses the left lane, or when the guard
  engages; event replans at most every `replan_min_interval` s (the periodic ones go on
  regardless).
* Speed governor: the acceleration never takes the ego above the road's speed limit.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from .control_config import SafetyConfig
from .lanes import half_extents, in_ego_lane

NEW_ONCOMING_RANGE = 800.0   # m, an oncoming vehicle the plan did not know within this range
NEW_LEADER_RANGE = 150.0     # m, a vehicle that cut in ahead within this range
GUARD_RANGE = 300.0          # m, the guard looks at vehicles whose centre is this close ahead


def required_decel(gap: float, v: float, v_lead: float, a_lead: float) -> float:
    """Constant deceleration (m/s^2) the ego (speed v) must apply from now on so that the bumper
    gap `gap` (m, already net of the gap to keep) to a vehicle ahead (speed v_lead, acceleration
    a_lead along +x, braking until it stops if a_lead < 0) never falls below 0.

    Speeds match while the leader still moves: b = b_L + (v - v_L)^2 / (2 gap); both stop:
    b = v^2 / (2 (gap + v_L^2 / (2 b_L))). The larger of the cases that apply is returned
    (inf if gap <= 0 and the ego closes in)."""
    closing = v - v_lead
    if gap <= 0.0:
        return math.inf if (closing > 0.0 or v > 0.0) else 0.0
    b_l = -a_lead if a_lead < 0.0 else 0.0
    if b_l <= 1e-9:
        return closing * closing / (2.0 * gap) if closing > 0.0 else 0.0
    v_l = max(v_lead, 0.0)
    b_stop = v * v / (2.0 * (gap + v_l * v_l / (2.0 * b_l)))
    b_match = 0.0
    if closing > 0.0 and 2.0 * gap / closing <= v_l / b_l:
        b_match = b_l + closing * closing / (2.0 * gap)
    return max(b_stop, b_match)


@dataclass(slots=True)      # not frozen: built every step, and a frozen __init__ is slow
class GuardVerdict:
    decel: float          # m/s^2 the most critical vehicle needs (0 if none)
    vid: str              # its id ("" if none)


class SafetyMonitor:
    def __init__(self, cfg: SafetyConfig, ego_length: float, ego_width: float, dt: float) -> None:
        self.cfg = cfg
        self.hx, self.hy = 0.5 * ego_length, 0.5 * ego_width
        self.dt = dt
        self.engaged = False
        self._last_event = -math.inf

    # ------------------------------------------------------------------ guard
    def guard(self, t: float, x: float, y: float, psi: float, v: float, traffic,
              ref_y_ahead: float | None, ref_clear_time,
              ego_box: tuple[float, float] | None = None) -> GuardVerdict:
        """The most critical vehicle in the ego's path and the braking it needs.

        ref_y_ahead: the reference's lateral position guard_look s ahead (None: lane keeping);
        ref_clear_time(y_lo, y_hi): seconds until the tracked reference has taken the ego's
        footprint out of the lateral band [y_lo, y_hi] (inf if it does not); ego_box: the
        ego footprint's half extents at psi (lanes.half_extents), if the caller has them."""
        cfg = self.cfg
        hx, hy = ego_box if ego_box is not None else half_extents(psi, 2 * self.hx, 2 * self.hy)
        m = cfg.guard_lat_margin
        lo, hi = y - hy, y + hy
        if ref_y_ahead is not None:
            lo, hi = min(lo, ref_y_ahead - hy), max(hi, ref_y_ahead + hy)
        front = x + hx
        xs, ys, vxs, psis, ls, ws, ax_all = traffic.columns()
        cos, dt, gap_keep = math.cos, self.dt, cfg.guard_gap
        best, best_id = 0.0, ""
        for i, xj in enumerate(xs):
            if xj <= x or xj - x > GUARD_RANGE:
                continue
            psij = psis[i]
            c = cos(psij)
            if not c > 0.0:                          # lanes.same_direction
                continue
            yj, vxj, lj, wj = ys[i], vxs[i], ls[i], ws[i]
            jhx, jhy = (0.5 * lj, 0.5 * wj) if psij == 0.0 else half_extents(psij, lj, wj)
            j_lo, j_hi = yj - jhy - m, yj + jhy + m
            if not (j_lo < hi and lo < j_hi):               # lanes.bands_overlap
                continue
            gap = xj - jhx - front
            a_j = 0.0 if ax_all is None else ax_all[i] * c
            closing = v - vxj
            usable = gap - gap_keep - (0.0 if 0.0 > closing else closing) * dt   # max(closing, 0)
            b = required_decel(usable, v, vxj, a_j)
            if b <= best:
                continue
            # the reference takes the ego out of this vehicle's lane before it reaches it
            # (whatever the braking: the escape is what avoids a contact braking cannot)
            if ref_clear_time is not None:
                t_clear = ref_clear_time(j_lo, j_hi)
                t_contact = usable / closing if closing > 0.0 else math.inf
                if b_l_of(a_j) > 0.0 and closing > 0.0:
                    t_contact = min(t_contact, _time_to_close(usable, closing, b_l_of(a_j)))
                if t_clear + 0.3 < t_contact:
                    continue
            best, best_id = b, traffic.ids[i]
        return GuardVerdict(best, best_id)

    def limit(self, accel: float, verdict: GuardVerdict) -> float:
        """The acceleration command after the guard (hysteresis engage/release)."""
        cfg = self.cfg
        if not cfg.guard:
            return accel
        if self.engaged:
            if verdict.decel < cfg.guard_release:
                self.engaged = False
        elif verdict.decel > cfg.guard_engage:
            self.engaged = True
        if not self.engaged:
            return accel
        return min(accel, -min(cfg.guard_brake_max, verdict.decel + 0.5))

    # ------------------------------------------------------------------ replan triggers
    def trigger(self, t: float, traffic, prediction, uses_left: bool, ego_x: float,
                lane_width: float) -> str:
        """Why the planner should be called now ("" if it should not)."""
        cfg = self.cfg
        if t - self._last_event < cfg.replan_min_interval - 1e-9:
            return ""
        why = ""
        if self.engaged:
            why = "guard"
        elif prediction is not None and len(traffic):
            why = self._deviation(t, traffic, prediction, uses_left, ego_x, lane_width)
        if why:
            self._last_event = t
        return why

    def _deviation(self, t, traffic, pred, uses_left, ego_x, w) -> str:
        cfg = self.cfg
        xs, ys, vxs, psis, _, _, axs = traffic.columns()
        ids = traffic.ids
        cos = math.cos
        if len(pred):
            px, pv, pa = pred.floats_at(t)
            accel_now = t - pred.t0 < pred.accel_time       # the predicted acceleration acts
            for k, vid in enumerate(pred.ids):
                try:
                    i = ids.index(vid)              # one scan (a vehicle gone is rare)
                except ValueError:
                    continue
                a_meas = 0.0 if axs is None else axs[i] * cos(psis[i])
                a_pred = pa[k] if accel_now else 0.0
                if (abs(vxs[i] - pv[k]) > cfg.replan_dev_speed
                        or abs(xs[i] - px[k]) > cfg.replan_dev_pos
                        or abs(a_meas - a_pred) > cfg.replan_dev_accel):
                    return "prediction"
        known = pred.known()
        for i, xj in enumerate(xs):
            if xj <= ego_x or ids[i] in known:
                continue
            fwd = cos(psis[i]) > 0.0                        # lanes.same_direction
            if fwd and in_ego_lane(ys[i], w) and xj - ego_x < NEW_LEADER_RANGE:
                return "new_vehicle"
            if not fwd and uses_left and xj - ego_x < NEW_ONCOMING_RANGE:
                return "new_vehicle"
        return ""


def b_l_of(a: float) -> float:
    return -a if a < 0.0 else 0.0


def _time_to_close(gap: float, closing: float, b_lead: float) -> float:
    """Time (s) until a gap closes at `closing` m/s growing by b_lead m/s^2 (the leader
    brakes, the ego holds its speed): gap = closing t + b_lead t^2 / 2. 0 for a gap already
    closed (the root would be negative, or the square root undefined)."""
    if gap <= 0.0:
        return 0.0
    disc = closing * closing + 2.0 * b_lead * gap
    return (-closing + math.sqrt(disc)) / b_lead if b_lead > 0 else gap / closing


class ReferenceClearance:
    """When a reference trajectory takes the ego's footprint (length x width m, turned by the
    reference's course angle gamma = atan2(Ydot, Xdot), report eq. 17) wholly out of a lateral
    band. The footprint's lateral extent at every sample is computed once per reference (it
    is the same at every step that tracks it); `at(t)` gives the guard's function of a step.

    The first sample k of the window [t, t + horizon) with lo[k] >= y_hi or hi[k] <= y_lo is
    found with range maxima of lo and minima of hi over blocks of 2^j samples (a sparse table):
    a window that holds no such sample is ruled out with two look-ups, otherwise the first one
    is found in log2(window) steps. The comparisons are those of a scan of the samples, so the
    answer is the same. The table covers a stretch of samples from the first window asked for
    (SPAN or twice the window), and is rebuilt from the window that leaves it: a step costs a
    few look-ups, a plan a table over the stretch it is tracked along, not over its whole
    horizon."""

    SPAN = 256      # samples of a table (12.8 s at 0.05 s)
    __slots__ = ("traj", "length", "width", "t", "horizon", "base", "end", "top", "bottom")

    def __init__(self, traj, length: float, width: float, horizon: float = 6.0,
                 times: list[float] | None = None) -> None:
        self.traj, self.length, self.width = traj, length, width
        self.t = times if times is not None else np.asarray(traj.t, float).tolist()
        self.horizon = horizon
        self.base = self.end = 0            # the samples [base, end) of the table
        self.top: list[list[float]] = []    # top[j][i - base] = max(lo[i : i + 2^j])
        self.bottom: list[list[float]] = []  # bottom[j][i - base] = min(hi[i : i + 2^j])

    def _table(self, i0: int, i1: int) -> None:
        """The table over a stretch that holds the samples [i0, i1): the footprint's edges
        there (elementwise, so the same numbers as over the whole reference), then the
        maxima and minima over blocks of 2^j."""
        end = min(len(self.t), i0 + max(self.SPAN, 2 * (i1 - i0)))
        tr = self.traj
        vx = np.asarray(tr.vx, float)[i0:end]
        g = np.abs(np.arctan2(np.asarray(tr.vy, float)[i0:end], np.maximum(vx, 1e-3)))
        hy = 0.5 * (self.length * np.sin(g) + self.width * np.cos(g))
        y = np.asarray(tr.y, float)[i0:end]
        lo, hi = y - hy, y + hy             # m, the footprint's right and left edges
        # a NaN edge compares False, as -inf (lo) and +inf (hi) do against a finite band
        lo, hi = np.where(np.isnan(lo), -np.inf, lo), np.where(np.isnan(hi), np.inf, hi)
        self.top, self.bottom = [lo.tolist()], [hi.tolist()]
        h = 1
        while 2 * h <= i1 - i0:
            lo, hi = np.maximum(lo[:-h], lo[h:]), np.minimum(hi[:-h], hi[h:])
            self.top.append(lo.tolist())
            self.bottom.append(hi.tolist())
            h *= 2
        self.base, self.end = i0, end

    def at(self, t: float):
        """A function (y_lo, y_hi) -> seconds from t until the footprint is wholly outside
        [y_lo, y_hi]; inf if not within `horizon` s."""
        ts = self.t
        i0, i1 = bisect.bisect_left(ts, t), bisect.bisect_left(ts, t + self.horizon)
        n = i1 - i0
        jmax = n.bit_length() - 1
        tb = self

        def clear(y_lo: float, y_hi: float) -> float:
            if n <= 0:
                return math.inf
            if i0 < tb.base or i1 > tb.end or jmax >= len(tb.top):
                tb._table(i0, i1)
            top, bottom, b = tb.top, tb.bottom, tb.base
            # no sample in the window clears the band
            tj, bj, p0, k = top[jmax], bottom[jmax], i0 - b, i1 - b - (1 << jmax)
            if tj[p0] < y_hi and tj[k] < y_hi and bj[p0] > y_lo and bj[k] > y_lo:
                return math.inf
            pos = p0            # the samples before pos do not clear it
            for j in range(jmax, -1, -1):
                if pos + (1 << j) <= i1 - b and top[j][pos] < y_hi and bottom[j][pos] > y_lo:
                    pos += 1 << j
            return ts[pos + b] - t

        return clear
