"""A rule-based gap-acceptance overtaking planner: an example of a planner of one's own.

Used in a scenario file as
    planner: {class: "examples.gap_acceptance:GapAcceptancePlanner", replan_period: 1.0,
              options: {pass_speed_gain: 4.0, safety_time: 4.0}}
(run from the repository root, or with the repository on PYTHONPATH).

The rule, at each call while no manoeuvre is under way:
1. a leader: the nearest vehicle ahead whose centre is in the ego lane (y < 0), heading +x,
   within `detect_range`, slower than the set speed by `min_speed_gain`; else no plan;
2. the manoeuvre: a fixed shape. The ego accelerates at `accel` (m/s²) to the pass speed
   v_p = min(speed limit, max(set speed, leader speed + pass_speed_gain)), moves to the left
   lane centre in `lane_change_time` s (a cosine step, Rajamani 2012 §2.3's lane change as a
   smooth y profile), stays there until its rear is `return_gap` m ahead of the leader's front
   (the leader assumed at constant speed), and comes back in `lane_change_time` s;
3. gap acceptance: on a two-way road every oncoming vehicle (heading -x, centre y > 0) ahead
   must, at constant speed, still be `safety_time` s of closing away from the ego when the ego
   is back in its lane (the accepted gap); on a one-way road no vehicle in the left lane may be
   within `side_gap` m of the ego's path while it is there. If the gap is accepted the
   trajectory is returned, else no plan (reason code `oncoming_ahead` or `adjacent_blocked`).
While a returned trajectory is being tracked it is kept (no new decision mid-manoeuvre).

Units: SI throughout (m, s, m/s, m/s²), the road frame of docs/architecture.md "Frame".
"""
from __future__ import annotations

import math

import numpy as np

from ego.planner_protocol import PlannerSetup
from ego.types import EgoState, PlanResult, TrafficSnapshot, Trajectory


class GapAcceptancePlanner:
    """Overtake the leader when the oncoming gap is long enough, by a fixed manoeuvre."""

    def __init__(self, setup: PlannerSetup, *, detect_range: float = 150.0,
                 min_speed_gain: float = 1.0, pass_speed_gain: float = 4.0, accel: float = 1.5,
                 lane_change_time: float = 3.0, return_gap: float = 12.0,
                 safety_time: float = 4.0, side_gap: float = 20.0, dt: float = 0.1):
        self.s = setup
        self.detect_range = detect_range        # m, bumper to bumper
        self.min_speed_gain = min_speed_gain    # m/s the set speed must exceed the leader's
        self.pass_speed_gain = pass_speed_gain  # m/s above the leader while passing
        self.accel = accel                      # m/s², to the pass speed
        self.lane_change_time = lane_change_time  # s, each lane change
        self.return_gap = return_gap            # m, ego rear ahead of the leader front
        self.safety_time = safety_time          # s, the accepted oncoming gap at the return
        self.side_gap = side_gap                # m, one-way: free length around the ego's path
        self.dt = dt                            # s, sampling of the returned trajectory

    def plan(self, t: float, ego: EgoState, traffic: TrafficSnapshot,
             previous: Trajectory | None) -> PlanResult:
        def no(status: str, code: str, reason: str) -> PlanResult:
            return PlanResult(t=t, status=status, accepted=False, solve_ms=0.0, iterations=0,
                              reason=reason, code=code)

        if previous is not None:
            return no("skipped", "", "manoeuvre under way")
        lead = self._leader(ego, traffic)
        if lead is None:
            return no("no_leader", "no_leader", "no slower leader ahead in the ego lane")
        i = lead
        v_lead = float(traffic.vx[i])
        if self.s.set_speed < v_lead + self.min_speed_gain:
            return no("infeasible", "small_advantage", f"leader at {v_lead:.1f} m/s")
        traj, t_back = self._manoeuvre(t, ego, float(traffic.x[i]), float(traffic.length[i]), v_lead)
        code = self._gap_problem(ego, traffic, traj, t, t_back)
        if code:
            return no("infeasible", code, f"gap not accepted ({code})")
        return PlanResult(t=t, status="solved", accepted=True, solve_ms=0.0, iterations=1,
                          trajectory=traj, order="gap_acceptance")

    def _leader(self, ego: EgoState, traffic: TrafficSnapshot) -> int | None:
        half = 0.5 * self.s.vehicle.length
        best, best_gap = None, math.inf
        for i, (x, y, vx, ln) in enumerate(zip(traffic.x, traffic.y, traffic.vx, traffic.length, strict=True)):
            if x <= ego.x or y >= 0.0 or vx < 0.0:
                continue
            gap = (x - 0.5 * ln) - (ego.x + half)
            if gap < best_gap:
                best, best_gap = i, gap
        return best if best is not None and best_gap <= self.detect_range else None

    def _manoeuvre(self, t: float, ego: EgoState, x_lead: float, len_lead: float,
                   v_lead: float) -> tuple[Trajectory, float]:
        """The trajectory from t and the time the ego is back in its lane."""
        w, lc = self.s.road.lane_width, self.lane_change_time
        v_pass = min(self.s.road.speed_limit, max(self.s.set_speed, v_lead + self.pass_speed_gain))
        v0 = max(ego.vx, 0.0)
        need = self.return_gap + 0.5 * (self.s.vehicle.length + len_lead)   # centre ahead of centre
        ts, xs, vs, x, v, k = [t], [ego.x], [v0], ego.x, v0, 0
        while True:                       # integrate the speed profile until far enough ahead
            k += 1
            a = self.accel if v < v_pass else 0.0
            v = min(v + a * self.dt, v_pass)
            x += v * self.dt
            ts.append(t + k * self.dt)
            xs.append(x)
            vs.append(v)
            lead_now = x_lead + v_lead * k * self.dt
            if x - lead_now >= need and k * self.dt >= lc or k > 10_000:
                break
        t_rel = np.array(ts) - t
        t_in = t_rel[-1]                  # begins the return
        back = int(math.ceil(lc / self.dt))
        for _j in range(1, back + 1):      # the return at the pass speed
            ts.append(ts[-1] + self.dt)
            xs.append(xs[-1] + v * self.dt)
            vs.append(v)
        tt = np.array(ts)
        rel = tt - t
        y_lo, y_hi = ego.y, 0.5 * w
        y_end = -0.5 * w
        y = np.where(rel < lc, y_lo + (y_hi - y_lo) * 0.5 * (1 - np.cos(np.pi * rel / lc)), y_hi)
        ret = rel - t_in
        y = np.where(ret > 0, y_hi + (y_end - y_hi) * 0.5 * (1 - np.cos(np.pi * np.clip(ret / lc, 0, 1))), y)
        vx = np.array(vs)
        vy = np.gradient(y, tt)
        ax = np.gradient(vx, tt)
        return Trajectory(tt, np.array(xs), y, vx, vy, ax), t + t_in + lc

    def _gap_problem(self, ego: EgoState, traffic: TrafficSnapshot, traj: Trajectory, t: float,
                     t_back: float) -> str:
        x_back = float(np.interp(t_back, traj.t, traj.x))
        for x, y, vx, ln in zip(traffic.x, traffic.y, traffic.vx, traffic.length, strict=True):
            if y <= 0.0:
                continue                  # not in the left lane
            if self.s.road.layout == "two_way" and vx < 0.0 and x > ego.x:
                # where it is when the ego is back, minus what `safety_time` of closing covers
                x_then = x + vx * (t_back - t)
                closing = -vx + float(traj.vx[-1])
                if x_then - 0.5 * ln - (x_back + 0.5 * self.s.vehicle.length) < closing * self.safety_time:
                    return "oncoming_ahead"
            elif vx >= 0.0:
                lo, hi = ego.x - self.side_gap, x_back + self.side_gap
                x_then = x + vx * (t_back - t)
                if lo <= x <= hi or lo <= x_then <= hi:
                    return "adjacent_blocked"
        return ""
