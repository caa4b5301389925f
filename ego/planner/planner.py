"""OvertakePlanner: the lethargy-QP overtaking planner (report §2; docs/planner.md).

A call runs five typed stages, each in a module of its own:
  situation  (situation.py)  classify the traffic, predict it, the ego in the planner frame
  orders     (orders.py)     candidate orders and their corridors, cheap necessary screens
  solve      (solve.py)      warm-started QP solves within an iteration budget, exact checks
  select     (here)          verify each solution's trajectory (verify.py), keep the cheapest
  fallback   (fallback.py)   keep the previous plan, abort an overtake (or take the emergency
                             plan), or no plan (ACC)
No exception escapes plan(): a failure is a PlanResult with status "error".
"""
from __future__ import annotations

import time

import numpy as np

from ego.lanes import half_extents, uses_left_lane
from ego.types import EgoState, PlanResult, RoadGeometry, TrafficSnapshot, Trajectory

from .config import PlannerConfig
from .extract import moved, trajectory
from .fallback import abort_plan
from .orders import Frame, Rejection, candidate_orders
from .situation import Situation, read_situation
from .solve import Budget, SolveStrategy
from .verify import verify

# s: the ego crosses the lane line a little after its reference on the way out and on the way
# back (the lateral tracking lag): the stay it drives exceeds the planned one by up to 0.4 s
# (measured in scenarios/batch_compare_seed.yaml), so plans keep this much below the limit
TRACKING_ALLOWANCE = 0.5


class OvertakePlanner:
    """Implements ego.planner_protocol.Planner: plan(t, ego, traffic, previous) -> PlanResult."""

    def __init__(self, config: PlannerConfig, road: RoadGeometry, ego_length: float,
                 ego_width: float, set_speed: float) -> None:
        if not (ego_length > 0 and ego_width > 0 and set_speed > 0):
            raise ValueError("ego length, width and set speed must be > 0")
        self.cfg = config
        self.road = road
        self.lE = float(ego_length)
        self.wE = float(ego_width)
        self.vref = float(set_speed)
        v_max = config.limits.v_max if config.limits.v_max is not None else set_speed + 2.78
        self.v_max = float(min(v_max, road.speed_limit - config.limits.speed_limit_margin))
        self.strategy = SolveStrategy(config, self.v_max, road.lane_width)
        self._overtaking: tuple = ()        # leader ids of the last accepted plan
        self._left_since: float | None = None   # s, when the ego's stay in the left lane began
        self._issued: tuple = (None, None)  # last trajectory returned and its horizon end
        self._timers: dict = {}

    # ------------------------------------------------------------------ public
    def plan(self, t: float, ego: EgoState, traffic: TrafficSnapshot,
             previous: Trajectory | None) -> PlanResult:
        t0 = time.perf_counter()
        self._timers = {"situation": 0.0, "orders": 0.0, "solve": 0.0, "verify": 0.0}
        budget = Budget(self.cfg.solve.iteration_budget)
        try:
            res = self._plan(float(t), ego, traffic, previous, budget)
        except Exception as exc:                      # noqa: BLE001 - nothing escapes plan()
            res = PlanResult(float(t), "error", False, 0.0, 0, code="error",
                             reason=f"{type(exc).__name__}: {exc}")
        res.solve_ms = (time.perf_counter() - t0) * 1e3
        res.iterations = budget.used
        res.solver_calls = budget.calls
        res.timings = {k: v * 1e3 for k, v in self._timers.items()}
        return res

    # ------------------------------------------------------------------ stages
    def _plan(self, t, ego, traffic, previous, budget: Budget) -> PlanResult:
        cfg = self.cfg
        tc = time.perf_counter()
        sit = read_situation(t, ego, traffic, previous, self.road, self.lE, self.wE, self.vref,
                             self._overtaking, cfg)
        self._timers["situation"] += time.perf_counter() - tc
        if not sit.in_left:
            self._left_since = None
        if not sit.leaders:
            return self._fallback(sit, "no_leader", "no leader ahead in the ego lane")
        vL = sit.leaders[0].v
        dv_ref = self.vref - vL
        if self.v_max - vL <= cfg.limits.eps_speed:
            return self._fallback(sit, "speed_limit", f"v_max {self.v_max:.2f} m/s not above "
                                  f"the leader {vL:.2f} + eps")
        if dv_ref < cfg.scope.min_speed_advantage:
            return self._fallback(sit, "small_advantage", f"set speed only {dv_ref:.2f} m/s "
                                  f"above the leader (< {cfg.scope.min_speed_advantage})", "skipped")
        if sit.vx < vL + cfg.limits.eps_speed - cfg.scope.v0_clip_tol:
            return self._fallback(sit, "slow_ego", f"ego {sit.vx:.2f} m/s not faster than the "
                                  f"leader {vL:.2f} m/s + eps", "skipped")
        tc = time.perf_counter()
        frame = Frame(self.road.lane_width, self.road.speed_limit, self.lE, self.wE, self.vref,
                      self.v_max, self._left_time_left(sit), self.road.layout == "two_way")
        cands, rejected = candidate_orders(sit, frame, cfg)
        self._timers["orders"] += time.perf_counter() - tc
        best = emergency = None
        leader = sit.leaders[0].id
        for cand in cands:
            ts = time.perf_counter()
            try:
                out = self.strategy.solve(cand, t, ego.x, leader, budget)
            except Exception as exc:   # noqa: BLE001 - a failing solver rejects its candidate
                rejected.append(Rejection(cand.name, "error", f"{type(exc).__name__}: {exc}",
                                          cand.primary))
                continue
            finally:
                self._timers["solve"] += time.perf_counter() - ts
            if out.code:
                rejected.append(Rejection(cand.name, out.code, out.detail, cand.primary))
                continue
            assert out.sol is not None          # an outcome without code has its solution
            tv = time.perf_counter()
            assert out.nodes is not None        # the checked nodes (without x): moved to ego.x
            nd = moved(out.nodes, cand.data.s, ego.x, vL)
            tr = trajectory(nd, t, self.road.lane_width, cfg.output.output_dt, cfg.output.tail_time)
            t_hor = t + float(nd.t[-1])
            ver = verify(tr, sit.prediction, self.lE, self.wE, self.road.lane_width, self.v_max,
                         cfg, t_to=t_hor, overtaken=cand.platoon,
                         left_time_left=frame.left_time_left)
            self._timers["verify"] += time.perf_counter() - tv
            if not ver.ok:
                rejected.append(Rejection(cand.name, "unsafe", f"verification failed: {ver.reason}",
                                          cand.primary))
                if ver.code == "ttc" and sit.in_left:
                    # an ego beside a leader it closes on: kept as the emergency plan, the one
                    # that keeps the largest time to collision (then the lowest cost)
                    em = verify(tr, sit.prediction, self.lE, self.wE, self.road.lane_width,
                                self.v_max, cfg, t_to=t_hor, overtaken=cand.platoon,
                                left_time_left=frame.left_time_left, emergency=True)
                    if em.ok and (emergency is None or (-em.min_ttc, out.sol.obj)
                                  < (-emergency[0], emergency[1][1].obj)):
                        emergency = (em.min_ttc, (cand, out.sol, tr, t_hor, nd))
                continue
            if best is None or out.sol.obj < best[1].obj:
                best = (cand, out.sol, tr, t_hor, nd)
        reason = "; ".join(map(str, rejected))[:500]
        if best is None:
            code = _primary_code(rejected)
            return self._fallback(sit, code, reason or "no candidate", emergency=emergency,
                                  candidates=len(cands))
        return self._accept(sit, best, "solved", "", reason, len(cands))

    def _accept(self, sit: Situation, chosen, status: str, code: str, reason: str,
                n_cands: int) -> PlanResult:
        cand, sol, tr, t_hor, nd = chosen
        self.strategy.accepted(cand.key)
        self._overtaking = cand.platoon
        self._issued = (tr, t_hor)
        w = self.road.lane_width
        d = cand.data
        corridor = {"x": nd.x, "ymin": d.ymin - w, "ymax": d.ymax - w, "yref": d.yref - w}
        return PlanResult(sit.t, status, True, 0.0, 0, code=code, trajectory=tr,
                          order=cand.name, prediction=sit.prediction, corridor=corridor,
                          candidates=n_cands, reason=reason)

    def _left_time_left(self, sit: Situation) -> float:
        """Seconds the ego may still spend in the left lane: max_time_in_left less the tracking
        allowance, minus the time it already spent there (since the reference it tracked when
        the stay began entered the left lane; kept across calls until the ego is back)."""
        limit = self.cfg.limits.max_time_in_left - TRACKING_ALLOWANCE
        if not sit.in_left:
            return limit
        if self._left_since is None or self._left_since > sit.t:
            # entered since the last call: when the tracked reference entered the left lane
            since = sit.t
            prev = sit.previous
            if prev is not None and len(prev.t):
                _, hy = half_extents(0.0, self.lE, self.wE)
                left = np.flatnonzero(uses_left_lane(prev.y, hy) & (prev.t <= sit.t + 1e-9))
                if len(left):
                    since = float(prev.t[left[0]])
            self._left_since = since
        return max(0.0, limit - (sit.t - self._left_since))

    def _fallback(self, sit: Situation, code: str, reason: str, status: str | None = None,
                  emergency=None, candidates: int = 0) -> PlanResult:
        """Keep the previous plan while it verifies; abort a started overtake (a verified
        abort, else of the emergency QP plan and an abort verified without the time-to-collision
        bound the one that keeps the larger, else an unverified abort); else no
        plan (the driver follows the leader in ACC). drop_previous: the reference being
        tracked no longer verifies and must not be kept."""
        if status is None:
            status = {"no_leader": "no_leader", "error": "error"}.get(code, "infeasible")
        t, ego, cfg, w = sit.t, sit.ego, self.cfg, self.road.lane_width
        prev = sit.previous
        drop = False
        if prev is not None and len(prev.t) > 1 and prev.t[0] <= t and prev.t[-1] >= t + 1.0:
            xp, yp, _, _ = prev.at(t)
            if abs(xp - ego.x) < 5.0 and abs(yp - ego.y) < 0.5:
                tv = time.perf_counter()
                t_to = self._issued[1] if self._issued[0] is prev else None
                ver = verify(prev, sit.prediction, self.lE, self.wE, w, self.v_max, cfg,
                             t_from=t, t_to=t_to, overtaken=self._overtaking,
                             left_time_left=self._left_time_left(sit) if sit.in_left else None,
                             ay_max=max(cfg.limits.ay_max, cfg.fallback.abort_ay_max))
                self._timers["verify"] += time.perf_counter() - tv
                if ver.ok:
                    return PlanResult(t, "kept_previous", True, 0.0, 0, code=code,
                                      reason=f"{code}: {reason}", trajectory=prev,
                                      prediction=sit.prediction)
                reason = f"{reason}; previous plan rejected: {ver.reason}"
            else:
                reason = f"{reason}; previous plan rejected: ego off it"
            drop = True
        if sit.in_left:
            lead = None
            if sit.leaders:
                L = sit.leaders[0]
                lead = (ego.x + L.s0, L.v, L.length, L.id)
            tr, level, desc, ttc = abort_plan(t, ego.x, ego.y, sit.vx, sit.vy, sit.ay, lead,
                                              sit.prediction, self.lE, self.wE, w, self.v_max, cfg)
            # no abort verifies fully: the emergency QP plan, unless an abort that verifies
            # without the time-to-collision bound keeps a larger one
            if emergency is not None and (tr is None or level == "unverified"
                                          or (level == "emergency" and emergency[0] >= ttc)):
                em = emergency[1]
                return self._accept(sit, em, "emergency", code,
                                    f"{code}: {reason}; emergency plan {em[0].name} "
                                    f"(no time-to-collision bound; predicted {emergency[0]:.2f} s)",
                                    candidates)
            if tr is not None:
                self._issued = (tr, None)
                return PlanResult(t, "abort", True, 0.0, 0, code=code,
                                  reason=f"{code}: {reason}; abort ({desc}"
                                         f"{'' if level == 'nominal' else ', ' + level})",
                                  trajectory=tr, order="abort", prediction=sit.prediction)
        return PlanResult(t, status, False, 0.0, 0, code=code, reason=reason, drop_previous=drop)


def _primary_code(rejected: list[Rejection]) -> str:
    """The code of the first order (overtake now) if it was rejected, else the first
    rejection's."""
    for r in rejected:
        if r.primary:
            return r.code
    return rejected[0].code if rejected else "qp_infeasible"
