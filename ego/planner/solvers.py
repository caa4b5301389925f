"""QP back-ends: OSQP directly (cached per problem size, updated in place, warm-started) or
any qpsolvers back-end (planner.md §3: cap OSQP iterations, anything but "solved" counts as
infeasible)."""
from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp

from .qp import LethargyQP, Solution, objective


class OsqpBackend:
    """One osqp.OSQP object per slot (QP key, candidate order), set up once; the numbers
    are replaced with update() and the matrices only when they changed."""

    def __init__(self, cfg) -> None:
        self.cfg = cfg
        self._cache: dict[tuple, tuple] = {}   # QP key -> (OSQP, Px, Ax) loaded
        self._polishing: dict[tuple, bool] = {}

    def solve(self, qp: LethargyQP, Px, q, Ax, l, u, x0=None, y0=None, slot=None) -> Solution:
        import osqp

        key = qp.key if slot is None else slot
        prob, Px_old, Ax_old = self._cache.get(key, (None, None, None))
        if prob is None:
            prob = osqp.OSQP()
            P = qp.P.copy()
            P.data = Px
            A = qp.A.copy()
            A.data = Ax
            cap = self.cfg.osqp_max_iter
            if self.cfg.fallback_solver:
                cap = min(cap, self.cfg.fallback_after_iter)
            prob.setup(P, q, A, l, u, verbose=False, max_iter=cap,
                       eps_abs=self.cfg.osqp_eps_abs, eps_rel=self.cfg.osqp_eps_rel,
                       polishing=True, warm_starting=True,
                       check_termination=self.cfg.osqp_check_termination,
                       scaling=self.cfg.osqp_scaling)
            fresh = True
        else:
            fresh = False
            # matrices only when their numbers changed: a matrix update refactorises the KKT
            kw = {}
            if not np.array_equal(Px, Px_old):
                kw["Px"] = Px
            if not np.array_equal(Ax, Ax_old):
                kw["Ax"] = Ax
            prob.update(q=q, l=l, u=u, **kw)
        self._cache[key] = (prob, Px.copy(), Ax.copy())
        if x0 is not None:
            prob.warm_start(x=x0, y=y0 if y0 is not None else np.zeros(qp.m))
        # polish the cold first solve of a new size (accurate start of the warm-start chain)
        polish = fresh or self.cfg.osqp_polish
        if polish != self._polishing.get(key):
            prob.update_settings(polishing=polish)
            self._polishing[key] = polish
        res = prob.solve(raise_error=False)
        status = "solved" if res.info.status_val == 1 else str(res.info.status)
        x = np.asarray(res.x, float) if res.x is not None else np.full(qp.n, np.nan)
        y = np.asarray(res.y, float) if res.y is not None else None
        return _solution(qp, x, y, float(res.info.obj_val), int(res.info.iter), status)

    def forget(self, slot) -> None:
        self._cache.pop(slot, None)
        self._polishing.pop(slot, None)


class QpsolversBackend:
    """Any solver of qpsolvers (Clarabel, PIQP, ...) through qpsolvers.solve_problem."""

    def __init__(self, cfg, name: str) -> None:
        import qpsolvers

        if name not in qpsolvers.available_solvers:
            raise ValueError(f"solver {name!r} not in qpsolvers.available_solvers "
                             f"{qpsolvers.available_solvers}")
        self.cfg = cfg
        self.name = name

    def solve(self, qp: LethargyQP, Px, q, Ax, l, u, x0=None, y0=None, slot=None) -> Solution:
        import qpsolvers

        prob, Pu = to_qpsolvers_problem(qp, Px, q, Ax, l, u)
        with warnings.catch_warnings():          # infeasible is a normal outcome here
            warnings.simplefilter("ignore")
            sol = qpsolvers.solve_problem(prob, solver=self.name, initvals=x0)
        ok = bool(sol.found) and sol.x is not None and np.all(np.isfinite(sol.x))
        x = np.asarray(sol.x, float) if sol.x is not None else np.full(qp.n, np.nan)
        iters = _extra_iters(sol)
        obj = objective(Pu, q, x) if ok else np.nan
        return _solution(qp, x, None, obj, iters, "solved" if ok else "infeasible")


    def forget(self, slot) -> None:      # nothing cached
        pass


def _extra_iters(sol) -> int:
    ext = getattr(sol, "extras", {}) or {}
    for k in ("iterations", "iter", "iters"):
        if k in ext:
            try:
                return int(ext[k])
            except (TypeError, ValueError):
                pass
    info = ext.get("info")
    for k in ("iterations", "iter", "iters"):
        v = getattr(info, k, None)
        if v is not None:
            return int(v)
    return 0


def _solution(qp: LethargyQP, x, y, obj, iters, status) -> Solution:
    Y, z, t, p, q = qp.unpack(x, qp.ds)
    return Solution(Y, z, t, p, q, x, y, obj, iters, status)


def make_backend(cfg, name: str | None = None):
    """"osqp" uses its own API (cached, updated in place); any other name goes through
    qpsolvers (a native PIQP back-end with update() was tried: slower than qpsolvers, which
    drops the rows without finite bounds)."""
    name = cfg.solver if name is None else name
    return OsqpBackend(cfg) if name == "osqp" else QpsolversBackend(cfg, name)


def to_qpsolvers_problem(qp: LethargyQP, Px, q, Ax, l, u):
    """The OSQP form l <= A x <= u (P upper triangle) as a qpsolvers Problem: full symmetric P,
    equalities A x = b where l == u, inequalities G x <= h from the finite one-sided bounds.
    Returns (problem, upper-triangular P with the given values)."""
    import qpsolvers

    Pu = qp.P.copy()
    Pu.data = Px
    P = (Pu + sp.triu(Pu, 1).T).tocsc()
    A = qp.A.copy()
    A.data = Ax
    A = A.tocsr()
    eq = np.isfinite(l) & np.isfinite(u) & (l == u)
    up = np.isfinite(u) & ~eq
    lo = np.isfinite(l) & ~eq
    G = sp.vstack([A[up], -A[lo]]).tocsc()
    h = np.concatenate([u[up], -l[lo]])
    return qpsolvers.Problem(P, q, G, h, A[eq].tocsc(), l[eq]), Pu
