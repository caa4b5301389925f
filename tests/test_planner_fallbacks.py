"""Fallbacks (planner.md §4): infeasible QP, solver faults, keeping the previous plan, abort."""
import numpy as np
import pytest

from ego.planner import OvertakePlanner, PlannerConfig
from ego.planner import cases as C
from ego.planner import solvers
from ego.types import EgoState


def _planner(cfg=None, layout="two_way"):
    return OvertakePlanner(cfg or PlannerConfig(), C.road(layout), C.EGO_LENGTH, C.EGO_WIDTH,
                           C.SET_SPEED)


def _seed(pl, t=0.0, ego=None, cars=None, previous=None):
    cars = [C.leader()] if cars is None else cars
    return pl.plan(t, ego or C.seed_ego(), C.snapshot(t, cars), previous)


def test_v_max_below_leader_is_rejected():
    r = _seed(_planner(PlannerConfig(v_max=14.0)))
    assert not r.accepted and r.trajectory is None
    assert r.status == "infeasible" and "v_max" in r.reason


@pytest.mark.parametrize("fallback", ["piqp", None])
def test_qp_infeasible_on_purpose(fallback):
    # weak brakes (ax_min = -0.3 m/s2): the ego cannot slow down enough to let the oncoming car
    # 200 m ahead pass before it reaches the overtaking window, so the "O passes first" QP has
    # no solution (ego first is screened out before the QP)
    # the time screen (necessary condition) already rejects it without a solver call ...
    cars = [C.leader(), C.oncoming(300.0)]
    r = _seed(_planner(PlannerConfig(fallback_solver=fallback, ax_min=-0.3)), cars=cars)
    assert not r.accepted and r.trajectory is None and r.status == "infeasible"
    assert "O1/A0: no time window" in r.reason and r.iterations == 0
    # ... and without the screen the QP itself is found infeasible
    pl = _planner(PlannerConfig(fallback_solver=fallback, ax_min=-0.3, screen_orders=False))
    r = _seed(pl, cars=cars)
    assert not r.accepted and r.trajectory is None
    assert r.status == "infeasible"
    assert "O1/A0: QP" in r.reason
    assert r.iterations > 0


def test_solver_raising_gives_error_status(monkeypatch):
    def boom(self, *a, **k):
        raise RuntimeError("solver exploded")
    monkeypatch.setattr(solvers.OsqpBackend, "solve", boom)
    monkeypatch.setattr(solvers.QpsolversBackend, "solve", boom)
    r = _seed(_planner())
    assert not r.accepted and r.status == "error" and "solver exploded" in r.reason
    assert r.trajectory is None


def test_solver_returning_nan_gives_error_status(monkeypatch):
    orig = solvers.OsqpBackend.solve

    def nan(self, qp, *a, **k):
        sol = orig(self, qp, *a, **k)
        sol.x[:] = np.nan
        sol.status = "solved"
        return sol
    monkeypatch.setattr(solvers.OsqpBackend, "solve", nan)
    r = _seed(_planner(PlannerConfig(fallback_solver=None)))
    assert not r.accepted and r.status == "error" and "non-finite" in r.reason


def test_unexpected_exception_never_escapes(monkeypatch):
    import ego.planner.planner as P
    monkeypatch.setattr(P, "classify", lambda *a, **k: 1 / 0)
    r = _seed(_planner())
    assert r.status == "error" and "ZeroDivisionError" in r.reason and not r.accepted


def test_previous_plan_kept_while_it_verifies(monkeypatch):
    pl = _planner()
    r0 = _seed(pl)
    assert r0.accepted
    t = 2.0
    ego = C.ego_on(r0.trajectory, t)

    def boom(self, *a, **k):
        raise RuntimeError("solver down")
    monkeypatch.setattr(solvers.OsqpBackend, "solve", boom)
    monkeypatch.setattr(solvers.QpsolversBackend, "solve", boom)
    r = pl.plan(t, ego, C.snapshot(t, C.propagate([C.leader()], t)), r0.trajectory)
    assert r.accepted and r.status == "kept_previous"
    assert r.trajectory is r0.trajectory and "solver down" in r.reason
    # the same previous plan is not kept once an oncoming car makes it unsafe
    # (met at t ~ 9 s, while the plan is in the left lane)
    cars = C.propagate([C.leader()], t) + [C.oncoming(ego.x + 280.0)]
    r = pl.plan(t, ego, C.snapshot(t, cars), r0.trajectory)
    # "error" if a candidate reaches the (broken) solver, "infeasible" if the time screen
    # rejects every order before any solver call
    assert r.status in ("error", "infeasible") and not r.accepted
    assert r.extra["drop_previous"] and "previous plan rejected" in r.reason


def test_abort_when_a_started_overtake_can_no_longer_be_completed():
    """Ego in the left lane 10 m behind the leader's CG; an oncoming car appears 250 m ahead:
    no QP plan exists, the abort brakes, returns behind the leader and verifies."""
    pl = _planner()
    ego = EgoState(150.0, 1.75, 0.0, 19.44, 0.0, 0.0)
    car = C.oncoming(400.0)
    r = pl.plan(0.0, ego, C.snapshot(0.0, [C.leader(), car]), None)
    assert r.status == "abort" and r.accepted, r.reason
    assert r.extra["abort_verified"] is True
    tr = r.trajectory
    assert tr.y[-1] == pytest.approx(-1.75, abs=1e-6)
    xl = 160.0 + 15.0 * tr.t
    back = tr.y + 0.5 * C.EGO_WIDTH <= 0.0
    first_back = np.flatnonzero(back)[0]
    assert tr.x[first_back] < xl[first_back] - 0.5 * (C.EGO_LENGTH + 4.6)   # behind the leader
    xo = car["x"] + car["vx"] * tr.t
    in_left = ~back
    assert np.all(xo[in_left] - tr.x[in_left] > 0.5 * (C.EGO_LENGTH + 4.6))
    dt = np.diff(tr.t)
    assert (np.diff(tr.vx) / dt).min() >= PlannerConfig().ax_min * 1.05


def test_in_left_lane_without_leader_returns_to_own_lane():
    pl = _planner()
    r = pl.plan(0.0, EgoState(100.0, 1.75, 0.0, 20.0, 0.0, 0.0), C.snapshot(0.0, []), None)
    assert r.accepted and r.status == "abort"
    assert r.trajectory.y[-1] == pytest.approx(-1.75)
