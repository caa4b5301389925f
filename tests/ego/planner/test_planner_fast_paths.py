"""The planner's fast paths give bit for bit what the plain computations give: the sparse
kernels called directly, the grid terms shared between uses, and the OSQP solver object driven
without its Python wrapper (docs/planner.md "Solving")."""

import numpy as np
import osqp
import planner_cases as C
import scipy.sparse as sp
from test_planner_qp import _qps

from ego.planner import PlannerConfig, operators
from ego.planner.extract import node_slope, nodes, travel_time
from ego.planner.qp import LethargyQP
from ego.planner.solvers import OSQP_RHO, OsqpBackend
from ego.planner.sparse import matvec


def test_matvec_is_scipys_product_bit_for_bit():
    rng = np.random.default_rng(3)
    M = sp.random(40, 30, density=0.2, format="csc", random_state=4)
    M.sort_indices()
    data = rng.normal(size=M.nnz) * 1e3
    x = rng.normal(size=30)
    full = sp.csc_matrix((data, M.indices, M.indptr), shape=M.shape)
    assert np.array_equal(matvec(M, data, x), full @ x)
    y = rng.normal(size=40)
    assert np.array_equal(matvec(M, data, y, transposed=True), full.T @ y)


def test_assembly_is_the_same_with_cached_and_fresh_grid_terms():
    cfg, qps = _qps()
    for d, zbar in qps:
        a = LethargyQP(d.key()).assemble(d, zbar, cfg)
        operators._CACHE.clear()
        b = LethargyQP(d.key()).assemble(d, zbar, cfg)
        c = LethargyQP(d.key()).assemble(d, zbar, cfg)       # the terms from the cache
        for x, y, z in zip(a, b, c, strict=True):
            assert np.array_equal(x, y) and np.array_equal(x, z)


def test_grid_terms_are_the_operators_bit_for_bit():
    rng = np.random.default_rng(6)
    s = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 20.0, 100))])
    h = np.diff(s)
    A, J = operators.lateral_operators(h)
    g = operators.grid_terms(s)
    assert np.array_equal(g.h, h) and np.array_equal(g.J, J)
    for i in range(3):
        assert np.array_equal(g.Ac[i], A[:, i]) and np.array_equal(g.A2c[i], A[:, i] ** 2)
    assert np.array_equal(g.hm, 0.5 * (h[:-1] + h[1:])) and np.array_equal(g.inv, 1.0 / h)


def test_stacked_hessians_and_slopes_equal_one_at_a_time():
    rng = np.random.default_rng(5)
    N = 30
    s = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 2.0, N - 1))])
    h = np.diff(s)
    w0, w1, w2 = rng.uniform(0.5, 2, (2, N)), rng.uniform(0.5, 2, (2, N - 1)), rng.uniform(0.5, 2, (2, N - 2))
    both = operators.banded_hessian(w0, h, w1, w2, operators.grid_terms(s))
    for i in range(2):
        assert np.array_equal(both[i], operators.banded_hessian(w0[i], h, w1[i], w2[i]))
    Y, z = rng.normal(size=N), rng.uniform(0.1, 1.0, N)
    n = nodes(s, Y, z, 7.0, 15.0, 3.5)
    assert np.array_equal(n.t, np.concatenate([[0.0], np.cumsum(0.5 * h * (z[:-1] + z[1:]))]))
    assert np.array_equal(n.t, travel_time(s, z))
    assert np.array_equal(n.vy, node_slope(np.diff(Y) / h, h) / z)
    assert np.array_equal(n.ax, -node_slope(np.diff(z) / h, h) / z ** 3)


def _wrapper_solve(prob, qp, Px, q, Ax, l, u, x0, cap, first, cfg):
    """The same solve through osqp's own Python interface, as the planner did before."""
    if first:
        P, A = qp.P.copy(), qp.A.copy()
        P.data, A.data = Px, Ax
        sv = cfg.solve
        prob.setup(P, q, A, l, u, verbose=False, max_iter=cap, eps_abs=sv.osqp_eps_abs,
                   eps_rel=sv.osqp_eps_rel, polishing=sv.osqp_polish, warm_starting=True,
                   check_termination=sv.osqp_check_termination,
                   adaptive_rho_interval=sv.osqp_adaptive_rho_interval, scaling=sv.osqp_scaling,
                   rho=OSQP_RHO)
    else:
        prob.update(q=q, l=l, u=u, Px=Px, Ax=Ax)
        prob.update_settings(max_iter=cap)
        prob.update_settings(rho=OSQP_RHO)
    prob.warm_start(x=np.zeros(qp.n) if x0 is None else qp.internal(x0), y=np.zeros(qp.m))
    res = prob.solve(raise_error=False)
    return res.x, res.info.iter, res.info.rho_updates


def test_osqp_backend_solves_as_the_wrapper_does_also_after_the_step_size_adapted():
    """A sequence of problems on one structure, with iteration caps short and long enough for
    OSQP to adapt rho (every 50 iterations): the backend skips re-setting rho only when the
    last solve left it alone, and each solution is the wrapper's bit for bit."""
    cfg = PlannerConfig().replace(osqp_eps_abs=1e-5, osqp_eps_rel=1e-5)  # long solves adapt rho
    _, qps = _qps(cfg)
    d, zbar = qps[0]
    be, ref = OsqpBackend(cfg), osqp.OSQP()
    adapted = kept = 0
    for i, (scale, cap) in enumerate([(1.0, 200), (1.02, 40), (0.97, 200), (1.05, 30), (1.0, 120),
                                      (0.99, 45), (1.01, 200)]):
        qp = LethargyQP(d.key())
        Px, q, Ax, l, u = qp.assemble(d, np.clip(zbar * scale, d.z_lo, d.z_hi), cfg)
        sol = be.solve(qp, Px, q, Ax, l, u, None, max_iter=cap)
        x, iters, rho_updates = _wrapper_solve(ref, qp, Px, q, Ax, l, u, None, cap, i == 0, cfg)
        assert sol.iters == iters
        assert np.array_equal(sol.x, np.asarray(x, float) + qp.shift)
        adapted += rho_updates > 0
        kept += rho_updates == 0
    assert adapted and kept          # both paths of the step-size reset were taken


def test_planner_replans_are_reproducible_in_one_process():
    """Two planners in one process (sharing the grid-term cache) plan the same replans."""
    def run():
        pl = C.planner()
        ego, prev, out = C.seed_ego(), None, []
        for k in range(5):
            t = 2.0 * k
            if prev is not None:
                ego = C.ego_on(prev, t)
            r = pl.plan(t, ego, C.snapshot(t, C.propagate([C.leader(), C.oncoming(900.0)], t)), prev)
            out.append(r)
            prev = r.trajectory if r.accepted else prev
        return out
    a, b = run(), run()
    for ra, rb in zip(a, b, strict=True):
        assert (ra.status, ra.iterations, ra.reason) == (rb.status, rb.iterations, rb.reason)
        if ra.trajectory is not None:
            assert np.array_equal(ra.trajectory.x, rb.trajectory.x)
            assert np.array_equal(ra.trajectory.y, rb.trajectory.y)
