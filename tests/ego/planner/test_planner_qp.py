"""The QP itself: grid, difference operators, Hessian, the change of variables, the solvers."""

import numpy as np
import planner_cases as C
import pytest
import scipy.sparse as sp

from ego.planner import PlannerConfig
from ego.planner.grid import nominal_speed, s_grid
from ego.planner.orders import Frame, candidate_orders
from ego.planner.qp import A_NORM, LethargyQP, banded_hessian, lateral_operators, objective
from ego.planner.situation import read_situation
from ego.planner.solvers import OsqpBackend, QpsolversBackend, to_qpsolvers_problem


def test_grid_has_one_size_and_covers_the_horizon():
    cfg = PlannerConfig()
    for S, dv0, dvr in ((280.0, 4.4, 7.0), (80.0, 0.5, 2.0), (700.0, 12.0, 9.0)):
        s = s_grid(S, dv0, dvr, cfg)
        assert len(s) == cfg.grid.intervals + 1
        assert s[0] == 0.0 and s[-1] == pytest.approx(S) and np.all(np.diff(s) > 0)
        # the fine part covers fine_time seconds of nominal travel
        h = np.diff(s)
        t_nom = np.sum(h[:cfg.grid.fine_intervals] / nominal_speed(s[:cfg.grid.fine_intervals], dv0, dvr, cfg))
        assert t_nom == pytest.approx(cfg.grid.fine_time, rel=0.15)


def test_lateral_operators_are_exact_on_polynomials():
    rng = np.random.default_rng(0)
    s = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 2.0, 40))])
    h = np.diff(s)
    A, J = lateral_operators(h)

    def apply(op, Y):
        w = op.shape[1]
        return np.array([op[k] @ Y[k:k + w] for k in range(len(op))])

    assert np.allclose(apply(A, 3.0 * s ** 2 - s + 2.0), 6.0)          # Y'' of a quadratic
    assert np.allclose(apply(J, s ** 2 + s), 0.0, atol=1e-9)           # Y''' of a quadratic
    su = np.arange(40) * 0.7
    Au, Ju = lateral_operators(np.diff(su))
    assert np.allclose(apply(Ju, su ** 3), 6.0)                         # Y''' of a cubic


def test_banded_hessian_equals_the_dense_quadratic_form():
    rng = np.random.default_rng(1)
    N = 12
    s = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 2.0, N - 1))])
    h = np.diff(s)
    w0, w1, w2 = rng.uniform(0.5, 2, N), rng.uniform(0.5, 2, N - 1), rng.uniform(0.5, 2, N - 2)
    vals = banded_hessian(w0, h, w1, w2)
    A, _ = lateral_operators(h)
    D1 = np.zeros((N - 1, N))
    D1[np.arange(N - 1), np.arange(N - 1)] = -1.0 / h
    D1[np.arange(N - 1), np.arange(1, N)] = 1.0 / h
    D2 = np.zeros((N - 2, N))
    for k in range(N - 2):
        D2[k, k:k + 3] = A[k]
    H = np.diag(w0) + D1.T @ np.diag(w1) @ D1 + D2.T @ np.diag(w2) @ D2
    assert np.allclose(vals[:N], np.diag(H))
    assert np.allclose(vals[N:2 * N - 1], np.diag(H, 1))
    assert np.allclose(vals[2 * N - 1:], np.diag(H, 2))


def _qps(cfg=None):
    """The candidate QPs of a few situations (seed, oncoming far, oncoming first, adjacent)."""
    cfg = cfg or PlannerConfig()
    out = []
    for layout, cars in (("two_way", [C.leader()]),
                         ("two_way", [C.leader(), C.oncoming(1000.0)]),
                         ("two_way", [C.leader(), C.oncoming(300.0)]),
                         ("one_way", [C.leader(), C.adjacent(100.0, 23.0)])):
        pl = C.planner(cfg, layout=layout)
        sit = read_situation(0.0, C.seed_ego(), C.snapshot(0.0, cars), None, pl.road, pl.lE,
                             pl.wE, pl.vref, (), cfg)
        cands, _ = candidate_orders(sit, Frame(C.W, 25.0, pl.lE, pl.wE, pl.vref, pl.v_max,
                                               cfg.limits.max_time_in_left,
                                               layout == "two_way"), cfg)
        d = cands[0].data
        zbar = np.full(len(d.s), d.zref)
        zbar[0] = d.z0
        out.append((d, np.clip(zbar, d.z_lo, d.z_hi)))
    return cfg, out


def test_the_change_of_variables_is_exact():
    """The solver works on x - o; solving the same QP with o = 0 (the rows and cost written
    in x itself) gives the same plan."""
    cfg, qps = _qps()
    clar = QpsolversBackend(cfg, "clarabel")
    for d, zbar in qps:
        qp = LethargyQP(d.key())
        Px, q, Ax, l, u = qp.assemble(d, zbar, cfg)
        a = clar.solve(qp, Px, q, Ax, l, u)
        o = qp.shift.copy()
        A = sp.csc_matrix((Ax, qp.A.indices, qp.A.indptr), shape=qp.A.shape)
        Pu = sp.csc_matrix((Px, qp.P.indices, qp.P.indptr), shape=qp.P.shape)
        Po = Pu @ o + Pu.T @ o - Pu.diagonal() * o
        qp.shift = np.zeros(qp.n)                     # the same problem in x itself
        b = clar.solve(qp, Px, q - Po, Ax, l + A @ o, u + A @ o)
        assert a.status == b.status == "solved"
        assert np.max(np.abs(a.Y - b.Y)) < 1e-3 and np.max(np.abs(a.t - b.t)) < 1e-3   # Clarabel tolerance


def test_row_values_stay_within_the_assumed_norm():
    """solver_slack assumes |A(x - o)| <= A_NORM at a solution (row units): OSQP's relative
    tolerance then stays within the rows' tightening."""
    cfg, qps = _qps()
    for d, zbar in qps:
        qp = LethargyQP(d.key())
        Px, q, Ax, l, u = qp.assemble(d, zbar, cfg)
        sol = OsqpBackend(cfg).solve(qp, Px, q, Ax, l, u)
        assert sol.status == "solved"
        A = sp.csc_matrix((Ax, qp.A.indices, qp.A.indptr), shape=qp.A.shape)
        assert np.abs(A @ (sol.x - qp.shift)).max() <= A_NORM


@pytest.mark.parametrize("other", ["clarabel", "piqp"])
def test_osqp_agrees_with_interior_point_solvers(other):
    cfg, qps = _qps()
    tight = cfg.replace(osqp_eps_abs=1e-6, osqp_eps_rel=1e-6, osqp_max_iter=50000)
    for d, zbar in qps:
        qp = LethargyQP(d.key())
        Px, q, Ax, l, u = qp.assemble(d, zbar, cfg)
        a = OsqpBackend(tight).solve(qp, Px, q, Ax, l, u)
        b = QpsolversBackend(cfg, other).solve(qp, Px, q, Ax, l, u)
        assert a.status == "solved" and b.status == "solved"
        P = qp.P.copy()
        P.data = Px
        scale = max(abs(b.obj), 1.0)
        assert abs(objective(P, q, a.x - qp.shift) - b.obj) / scale < 1e-3
        assert np.max(np.abs(a.Y - b.Y)) < 0.02 and np.max(np.abs(a.t - b.t)) < 0.05


def test_qpsolvers_form_keeps_every_row():
    cfg, qps = _qps()
    d, zbar = qps[1]
    qp = LethargyQP(d.key())
    Px, q, Ax, l, u = qp.assemble(d, zbar, cfg)
    prob, _ = to_qpsolvers_problem(qp, Px, q, Ax, l, u)
    n_eq = int(np.sum(np.isfinite(l) & np.isfinite(u) & (l == u)))
    n_in = int(np.sum(np.isfinite(u) & ~(l == u)) + np.sum(np.isfinite(l) & ~(l == u)))
    assert prob.A.shape[0] == n_eq and prob.G.shape[0] == n_in
