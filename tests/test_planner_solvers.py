"""The same QP through OSQP (direct, cached) and Clarabel / PIQP (qpsolvers); warm start."""
import numpy as np
import pytest

from ego.planner import OvertakePlanner, PlannerConfig
from ego.planner import cases as C
from ego.planner.qp import LethargyQP, objective
from ego.planner.solvers import OsqpBackend, QpsolversBackend


def _seed_qp(cars=None, cfg=None):
    cfg = cfg or PlannerConfig()
    pl = OvertakePlanner(cfg, C.road(), C.EGO_LENGTH, C.EGO_WIDTH, C.SET_SPEED)
    r = pl.plan(0.0, C.seed_ego(), C.snapshot(0.0, cars or [C.leader()]), None)
    assert r.accepted, r.reason
    last = pl._last
    qp = LethargyQP(last.key[0], cfg.ds)                  # slot = (QP key, order)
    zbar = pl._zbar_loaded.get(last.key, last.sol.z)
    return cfg, qp, qp.assemble(last.data, np.asarray(zbar), cfg)


@pytest.mark.parametrize("other", ["clarabel", "piqp"])
@pytest.mark.parametrize("cars", [None, [C.leader(), C.oncoming(1000.0)]], ids=["seed", "oncoming"])
def test_osqp_agrees_with_interior_point(other, cars):
    cfg, qp, (Px, q, Ax, l, u) = _seed_qp(cars, PlannerConfig(detection_range=1000.0))
    tight = PlannerConfig(osqp_eps_abs=1e-6, osqp_eps_rel=1e-6, osqp_max_iter=50000,
                          fallback_solver=None, osqp_polish=True)
    a = OsqpBackend(tight).solve(qp, Px, q, Ax, l, u)
    b = QpsolversBackend(cfg, other).solve(qp, Px, q, Ax, l, u)
    assert a.status == "solved" and b.status == "solved"
    P = qp.P.copy()
    P.data = Px
    oa, ob = objective(P, q, a.x), b.obj
    # objective relative to its scale (the constant part of the cost is left out of 1/2x'Px+q'x)
    scale = max(abs(ob), 1.0)
    assert abs(oa - ob) / scale < 1e-3
    assert np.max(np.abs(a.Y - b.Y)) < 0.02          # m
    assert np.max(np.abs(a.t - b.t)) < 0.05          # s


def test_o_first_osqp_stalls_and_the_fallback_matches_clarabel():
    """planner.md §3: OSQP stalls on the low-speed "O passes first" QP; the planner then
    re-solves the candidate with PIQP, which agrees with Clarabel."""
    cars = [C.leader(), C.oncoming(300.0)]
    res = {}
    for name in ("osqp", "clarabel"):
        pl = OvertakePlanner(PlannerConfig(solver=name), C.road(), C.EGO_LENGTH, C.EGO_WIDTH,
                             C.SET_SPEED)
        r = pl.plan(0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
        assert r.accepted and r.extra["order"].endswith("O1/A0"), (name, r.reason)
        res[name] = pl._last.sol
    a, b = res["osqp"], res["clarabel"]
    assert abs(a.obj - b.obj) / max(abs(b.obj), 1.0) < 1e-3
    assert np.max(np.abs(a.Y - b.Y)) < 0.02


def test_default_osqp_close_to_clarabel_on_seed():
    cfg, qp, (Px, q, Ax, l, u) = _seed_qp()
    a = OsqpBackend(cfg).solve(qp, Px, q, Ax, l, u)          # default eps 1e-3, as planned
    b = QpsolversBackend(cfg, "clarabel").solve(qp, Px, q, Ax, l, u)
    assert a.status == b.status == "solved"
    assert abs(a.obj - b.obj) / max(abs(b.obj), 1.0) < 1e-2
    assert np.max(np.abs(a.Y - b.Y)) < 0.05


def test_planner_with_qpsolvers_backend():
    for name in ("clarabel", "piqp"):
        pl = OvertakePlanner(PlannerConfig(solver=name), C.road(), C.EGO_LENGTH, C.EGO_WIDTH,
                             C.SET_SPEED)
        r = pl.plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader()]), None)
        assert r.accepted and r.status == "solved", (name, r.reason)


def test_unknown_solver_is_refused_at_construction():
    with pytest.raises(ValueError):
        OvertakePlanner(PlannerConfig(solver="no_such_solver"), C.road(), C.EGO_LENGTH,
                        C.EGO_WIDTH, C.SET_SPEED)


def test_warm_started_replan_matches_cold_and_is_cheaper():
    cfg = PlannerConfig()
    cars = [C.leader()]
    warm = OvertakePlanner(cfg, C.road(), C.EGO_LENGTH, C.EGO_WIDTH, C.SET_SPEED)
    r0 = warm.plan(0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
    t = 2.0
    ego = C.ego_on(r0.trajectory, t)
    snap = C.snapshot(t, C.propagate(cars, t))
    rw = warm.plan(t, ego, snap, r0.trajectory)
    cold = OvertakePlanner(cfg, C.road(), C.EGO_LENGTH, C.EGO_WIDTH, C.SET_SPEED)
    rc = cold.plan(t, ego, snap, r0.trajectory)
    assert rw.status == rc.status == "solved"
    tw, tc = rw.trajectory, rc.trajectory
    n = min(len(tw.t), len(tc.t))
    assert np.max(np.abs(tw.y[:n] - tc.y[:n])) < 0.05
    assert np.max(np.abs(tw.vx[:n] - tc.vx[:n])) < 0.1
    assert rw.iterations < rc.iterations


def test_warm_start_same_qp_same_solution_fewer_iterations():
    cfg, qp, (Px, q, Ax, l, u) = _seed_qp()
    cold = OsqpBackend(cfg).solve(qp, Px, q, Ax, l, u)
    be = OsqpBackend(cfg)
    be.solve(qp, Px, q, Ax, l, u)                    # sets up the cached solver
    warm = be.solve(qp, Px, q, Ax, l, u, cold.x, cold.y)
    assert warm.status == cold.status == "solved"
    assert np.max(np.abs(warm.Y - cold.Y)) < 0.01
    assert warm.iters < cold.iters
