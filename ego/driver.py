"""The ego's driving stack of one step: planner scheduling, mode logic, controllers and the
safety layer (docs/architecture.md "Driving stack").

Modes (``Command.mode``):
* "overtake": a reference trajectory is active (t < its end) and its remaining part enters
  the left lane. Lateral: track the reference. Longitudinal: the speed loop follows the plan's
  speed |(Xdot_ref, Ydot_ref)| plus a small position feedback k_x (x_ref - x), with the plan's
  ax as feed-forward.
* "follow": no overtake under way and a leader is detected in the ego lane ahead within
  ``ControlConfig.acc.detect_range``: ACC (report §3.1.2), spacing control -> cruise control.
* "cruise": otherwise, cruise control at ``set_speed`` (report §3.1.1).

Lateral reference in follow/cruise: an active reference (e.g. the last part of an overtake,
back in the ego lane) is tracked; otherwise lane keeping at the ego lane centre y = -w/2. The
lateral loop is report §3.2 (course-angle PI, eqs. 16-17) with the look-ahead position
correction of ``controllers.course_reference``.

Every step, whatever the mode, the safety layer (ego/safety.py) may brake (the longitudinal
guard), call the planner beside its period (replan triggers), and caps the acceleration at the
speed limit.
"""
from __future__ import annotations

import bisect
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .control_config import ControlConfig
from .controllers import CruiseControl, LateralController, SpacingControl, course_reference
from .lanes import half_extents, uses_left_lane
from .planner_protocol import Planner
from .safety import ReferenceClearance, SafetyMonitor
from .types import Command, EgoState, PlanResult, RoadGeometry, TrafficSnapshot, Trajectory
from .vehicle import VehicleParams

__all__ = ["EgoDriver", "Leader", "find_leader"]

log = logging.getLogger(__name__)

_T_EPS = 1e-9  # s, tolerance on the replanning clock


@dataclass(slots=True)      # not frozen: built every step, and a frozen __init__ is slow
class Leader:
    index: int       # index in the TrafficSnapshot
    id: str
    gap: float       # m, bumper to bumper along x (leader rear - ego front); < 0 if overlapping
    vx: float        # m/s, leader speed along +x


def find_leader(state: EgoState, traffic: TrafficSnapshot, road: RoadGeometry,
                p: VehicleParams, detect_range: float, lane: str = "ego",
                ego_hx: float | None = None) -> Leader | None:
    """The nearest vehicle ahead in the ego's lane (`lane`: "ego", or "left" for an ego that
    keeps the left lane), or None.

    A vehicle qualifies if its footprint overlaps that lane, y in (-w, 0) or (0, w), laterally
    (ego.lanes); it heads along +x and does not move backwards (stopped cars count: they are
    obstacles to stop behind); its centre is ahead of the ego CoG; and the bumper-to-bumper gap
    is <= detect_range. `ego_hx`: the ego footprint's half extent along x, if the caller has
    it (lanes.half_extents)."""
    if len(traffic.ids) == 0:
        return None
    w = road.lane_width
    if ego_hx is None:
        ego_hx, _ = half_extents(state.psi, p.length, p.width)
    ego_front = state.x + ego_hx
    xs, ys, vxs, psis, lns, wds, _ = traffic.columns()
    best_i, best_gap, best_v = -1, math.inf, 0.0
    x_ego, own_lane, cos = state.x, lane == "ego", math.cos
    for i, x in enumerate(xs):
        vx, psi = vxs[i], psis[i]
        if x <= x_ego or vx < 0.0 or not cos(psi) > 0.0:        # lanes.same_direction
            continue
        y, ln, wd = ys[i], lns[i], wds[i]
        hx, hy = (0.5 * ln, 0.5 * wd) if psi == 0.0 else half_extents(psi, ln, wd)
        # lanes.uses_ego_lane, uses_left_lane
        if not ((y - hy < 0.0 and y + hy > -w) if own_lane else y + hy > 0.0):
            continue
        gap = x - hx - ego_front
        if gap < best_gap:
            best_i, best_gap, best_v = i, gap, vx
    if best_i < 0 or best_gap > detect_range:
        return None
    return Leader(best_i, traffic.ids[best_i], best_gap, best_v)


class _Reference:
    """A Trajectory cached as Python lists for cheap scalar interpolation every step, and its
    footprint clearance for the guard (ego/safety.py ReferenceClearance), made once per plan.

    The times are converted at once (the search needs them); the values as far as a step asks
    for them (`_grow`): a plan is tracked for a replan period, a small part of its horizon."""

    __slots__ = ("traj", "t", "x", "y", "vx", "vy", "ax", "t_end", "left_until", "clearance",
                 "_arrays", "_n")

    def __init__(self, traj: Trajectory, ego_length: float, ego_width: float) -> None:
        ego_half_width = 0.5 * ego_width
        self.traj = traj
        self.t = np.asarray(traj.t, float).tolist()     # floats, fast to index one by one
        self._arrays = [np.asarray(a, float) for a in (traj.x, traj.y, traj.vx, traj.vy, traj.ax)]
        n = len(self.t)
        if n == 0 or not all(len(a) == n for a in self._arrays):
            raise ValueError("trajectory arrays must be non-empty and of equal length")
        self._n = 0                             # samples of x, y, vx, vy, ax converted so far
        self.x: list[float] = []
        self.y: list[float] = []
        self.vx: list[float] = []
        self.vy: list[float] = []
        self.ax: list[float] = []
        self._grow(64)
        self.t_end = self.t[-1]
        self.clearance = ReferenceClearance(traj, ego_length, ego_width, times=self.t)
        # the reference "enters the left lane from t on" iff t < left_until: the end of the
        # last sample interval with some part of the footprint in the left lane
        left = np.flatnonzero(uses_left_lane(self._arrays[1], ego_half_width))
        if len(left) == 0:
            self.left_until = -math.inf
        else:
            last = int(left[-1])
            self.left_until = self.t[last + 1] if last + 1 < n else self.t[last]

    def _grow(self, upto: int) -> None:
        """Convert the values up to sample `upto` (at least twice as many as so far)."""
        a, b = self._n, min(len(self.t), max(upto, 2 * self._n))
        for col, arr in zip((self.x, self.y, self.vx, self.vy, self.ax), self._arrays, strict=True):
            col.extend(arr[a:b].tolist())
        self._n = b

    def _locate(self, t: float) -> tuple[int, float]:
        """(i, w): the value at t is a[i] + w*(a[i+1]-a[i]) (held at the ends: w in [0, 1]);
        the values up to i + 1 are converted."""
        ts = self.t
        if t <= ts[0] or len(ts) == 1:
            return 0, 0.0
        if t >= ts[-1]:
            i, w = len(ts) - 2, 1.0
        else:
            i = bisect.bisect_right(ts, t) - 1
            w = (t - ts[i]) / (ts[i + 1] - ts[i])
        if i + 1 >= self._n:
            self._grow(i + 2)
        return i, w

    def at(self, t: float) -> tuple[float, float, float, float, float]:
        """(x, y, vx, vy, ax) at t, linear interpolation as Trajectory.at, held at the ends:
        a[i] + w (a[i+1] - a[i]) (a[i] itself for w = 0)."""
        i, w = self._locate(t)
        x, y, vx, vy, ax = self.x, self.y, self.vx, self.vy, self.ax
        if w == 0.0:
            return x[i], y[i], vx[i], vy[i], ax[i]
        j = i + 1
        return (x[i] + w * (x[j] - x[i]), y[i] + w * (y[j] - y[i]), vx[i] + w * (vx[j] - vx[i]),
                vy[i] + w * (vy[j] - vy[i]), ax[i] + w * (ax[j] - ax[i]))

    def y_at(self, t: float) -> float:
        i, w = self._locate(t)
        y = self.y
        return y[i] if w == 0.0 else y[i] + w * (y[i + 1] - y[i])

    def velocity_at(self, t: float) -> tuple[float, float]:
        i, w = self._locate(t)
        vx, vy = self.vx, self.vy
        if w == 0.0:
            return vx[i], vy[i]
        return vx[i] + w * (vx[i + 1] - vx[i]), vy[i] + w * (vy[i + 1] - vy[i])


class EgoDriver:
    """One driving-stack step: ``step(t, state, traffic) -> Command``.

    Attributes for logging after each step: ``mode``, ``beta`` (rad, §1.3.2 of the commanded
    steer), ``gamma`` (rad, eq. 16: psi + beta of the commanded steer), ``leader`` (Leader|None),
    ``guard`` (True while the safety guard brakes), ``plans`` (every PlanResult, in call order,
    unless a ``plan_sink`` takes them), ``reference`` (the tracked Trajectory or None).
    """

    def __init__(self, params: VehicleParams, road: RoadGeometry, cfg: ControlConfig | None,
                 set_speed: float, dt: float, planner: Planner | None = None,
                 replan_period: float | None = 2.0, *, catch_planner_errors: bool = True,
                 keep_plan_trajectories: bool = True,
                 plan_sink: Callable[[PlanResult], None] | None = None, lane: str = "ego") -> None:
        if dt <= 0.0:
            raise ValueError("dt must be > 0")
        if replan_period is not None and replan_period <= 0.0:
            raise ValueError("replan_period must be > 0 or None")
        if set_speed < 0.0:
            raise ValueError("set_speed must be >= 0")
        self.params = params
        self.road = road
        self.cfg = cfg if cfg is not None else ControlConfig()
        self.set_speed = float(set_speed)
        self.dt = float(dt)
        self.planner = planner
        self.replan_period = replan_period
        self.catch_planner_errors = catch_planner_errors
        # False: plans[] keeps each call's status and timing but not its trajectory, corridor
        # and prediction (only plots need them; a long run would grow by ~50 kB per replan)
        self.keep_plan_trajectories = keep_plan_trajectories
        # given: every PlanResult goes there instead of into plans[] (a run of any length keeps
        # no per-call record in memory)
        self.plan_sink = plan_sink
        # the lane it keeps without a reference: its own, or the left lane (an ego that starts
        # there with no planner, a wrong-way driver on a two-way road; docs/formats.md "ego")
        self.lane = lane
        self.lane_y = road.ego_lane_y if lane == "ego" else road.left_lane_y

        self.cruise = CruiseControl(self.cfg.cruise)
        self.spacing = SpacingControl(self.cfg.acc)
        self.lateral = LateralController(self.cfg.lateral, params)
        self.safety = SafetyMonitor(self.cfg.safety, params.length, params.width, self.dt)

        self.plans: list[PlanResult] = []
        self._ref: _Reference | None = None
        self._ref_abort = False               # the reference is an abort or emergency plan
        self._prediction = None               # what the tracked plan was verified against
        self._next_plan: float | None = None  # None: plan at the first step
        self.mode = "cruise"
        self.beta = 0.0
        self.gamma = 0.0
        self.guard = False
        self.leader: Leader | None = None

    # ------------------------------------------------------------------ reference handling
    @property
    def reference(self) -> Trajectory | None:
        """The last accepted trajectory (it may have ended; see ``reference_active``)."""
        return None if self._ref is None else self._ref.traj

    def reference_active(self, t: float) -> bool:
        return self._active_reference(t) is not None

    def _active_reference(self, t: float) -> _Reference | None:
        """The reference being driven at time t (s), None once it has run out or without one."""
        ref = self._ref
        return ref if ref is not None and t < ref.t_end else None

    def _maybe_plan(self, t: float, state: EgoState, traffic: TrafficSnapshot) -> None:
        if self.planner is None:
            return
        trigger = "periodic"
        current = self._active_reference(t)
        if self._next_plan is not None and t < self._next_plan - _T_EPS:
            uses_left = current is not None and t < current.left_until
            trigger = self.safety.trigger(t, traffic, self._prediction if current is not None else None,
                                          uses_left, state.x, self.road.lane_width)
            if not trigger:
                return
        previous = current.traj if current is not None else None
        try:
            res = self.planner.plan(t, state, traffic, previous)
        except Exception as exc:  # keep driving on the current reference; record the failure
            if not self.catch_planner_errors:
                raise
            log.exception("planner raised at t=%.3f", t)
            res = PlanResult(t=t, status="error", accepted=False, solve_ms=float("nan"),
                             iterations=0, reason=f"{type(exc).__name__}: {exc}", code="error")
        res.trigger = trigger
        if res.accepted:
            if res.trajectory is None:
                log.warning("planner accepted a plan without trajectory at t=%.3f; ignored", t)
            else:
                self._ref = _Reference(res.trajectory, self.params.length, self.params.width)
                if res.status != "kept_previous":       # a kept abort is still an abort
                    self._ref_abort = res.status in ("abort", "emergency")
                self._prediction = res.prediction
        elif res.drop_previous:
            # the planner re-checked the reference being tracked and found it unsafe now:
            # stop tracking it (back to lane keeping and ACC behind the leader)
            self._ref = None
            self._prediction = None
        if not self.keep_plan_trajectories:
            res.trajectory = None
            res.corridor = None
            res.prediction = None
        if self.plan_sink is not None:
            self.plan_sink(res)
        else:
            self.plans.append(res)
        # the periodic calls stay on the grid t0 + k*period (no drift, robust to events)
        if trigger == "periodic":
            if self.replan_period is None:
                self._next_plan = math.inf
            else:
                nxt = t if self._next_plan is None else self._next_plan
                while nxt <= t + _T_EPS:
                    nxt += self.replan_period
                self._next_plan = nxt

    # ------------------------------------------------------------------ the step
    def step(self, t: float, state: EgoState, traffic: TrafficSnapshot) -> Command:
        cfg = self.cfg
        lat, ovt, safe = cfg.lateral, cfg.overtake, cfg.safety
        dt = self.dt
        self._maybe_plan(t, state, traffic)

        ref = self._active_reference(t)
        overtake = ref is not None and t < ref.left_until
        ego_box = half_extents(state.psi, self.params.length, self.params.width)  # the ego's, once

        # ---- lateral (report §3.2) ----
        if ref is not None:
            x_r, y_ref, vx_r, vy_r, ax_r = ref.at(t)
            if lat.ff_preview > 0.0:
                vxf, vyf = ref.velocity_at(t + lat.ff_preview)
            else:
                vxf, vyf = vx_r, vy_r
            gamma_ff = math.atan2(vyf, vxf) if (vxf != 0.0 or vyf != 0.0) else 0.0  # eq. 17
        else:
            y_ref = self.lane_y
            gamma_ff = 0.0
        gamma_ref = course_reference(gamma_ff, y_ref, state.y, state.vx, lat)
        steer = self.lateral.update(gamma_ref, state.psi, dt, state.vx)

        # ---- longitudinal (report §3.1) ----
        if overtake:
            self.leader = None
            mode = "overtake"
            x_corr = ovt.k_x * (x_r - state.x)
            if x_corr > ovt.x_corr_max:
                x_corr = ovt.x_corr_max
            elif x_corr < -ovt.x_corr_max:
                x_corr = -ovt.x_corr_max
            v_des = math.hypot(vx_r, vy_r) + x_corr
            if v_des < 0.0:
                v_des = 0.0
            accel = self.cruise.update(v_des, state.vx, dt, ax_r, self._ref_abort)
        else:
            leader = find_leader(state, traffic, self.road, self.params, cfg.acc.detect_range,
                                 self.lane, ego_box[0])
            self.leader = leader
            if leader is not None:
                mode = "follow"
                v_des = self.spacing.desired_speed(leader.gap, state.vx, leader.vx, self.set_speed)
            else:
                mode = "cruise"
                v_des = self.set_speed
            accel = self.cruise.update(v_des, state.vx, dt)

        # ---- safety layer: guard and speed governor (ego/safety.py) ----
        y_ahead = ref.y_at(t + safe.guard_look) if ref is not None else None
        clear = ref.clearance.at(t) if ref is not None else None
        verdict = self.safety.guard(t, state.x, state.y, state.psi, state.vx, traffic, y_ahead, clear,
                                    ego_box)
        accel = self.safety.limit(accel, verdict)
        self.guard = self.safety.engaged
        v_lim = self.road.speed_limit - safe.speed_limit_margin
        accel = min(accel, max(safe.speed_limit_gain * (v_lim - state.vx), cfg.cruise.a_min))
        if accel < -safe.guard_brake_max:
            accel = -safe.guard_brake_max
        self.cruise.applied(accel)

        self.mode = mode
        self.beta = self.lateral.beta               # §1.3.2 of the commanded steer
        self.gamma = state.psi + self.beta          # eq. 16
        return Command(accel, steer, mode, y_ref, gamma_ref)
