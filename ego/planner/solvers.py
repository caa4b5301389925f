"""QP back-ends: OSQP directly (one set-up per QP structure, updated in place, warm-started) or
any qpsolvers back-end. Anything but "solved" counts as infeasible (docs/planner.md "Solving").
Every solve is capped by an iteration count, never by wall time, so runs stay reproducible."""
from __future__ import annotations

import functools
import warnings
from collections import OrderedDict

import numpy as np
import osqp
import osqp.interface as osqp_interface
import scipy.sparse as sp

from .qp import LethargyQP, Solution, objective

OSQP_RHO = 0.1           # OSQP's default initial step size rho


class OsqpBackend:
    """One osqp.OSQP object per QP structure (LethargyQP key: the same sparsity), set up once
    (1.8 ms at N = 161) and shared by every candidate order of that structure: their numbers
    are swapped in with update() (the matrices only when they changed: a numeric
    refactorisation, 0.14 ms) and each solve starts from its own warm start.

    After the set-up, the compiled solver object (OSQP's `_solver`) is driven directly: the
    Python wrapper's update(), update_settings() and solve() re-validate their arguments and
    copy the solver's whole info record on every call, which cost as much as the arithmetic
    around them. The calls made, and their order, are the wrapper's (the infinite bounds are
    clipped to OSQP_INFTY as it does), so every solve is the same."""

    name = "osqp"

    def __init__(self, cfg) -> None:
        self.cfg = cfg
        self._cache: OrderedDict = OrderedDict()   # QP key -> _Slot

    def solve(self, qp: LethargyQP, Px, q, Ax, l, u, x0=None,
              max_iter: int | None = None, precise: bool = False) -> Solution:
        """precise: eps_rel = 0 for this solve, so that every row holds to eps_abs in its own
        units (OSQP's relative tolerance scales with the largest row value: on these QPs the
        time rows, tens of seconds, would otherwise loosen every row)."""
        cfg = self.cfg
        cap = int(max_iter if max_iter is not None else cfg.solve.osqp_max_iter)
        key = qp.key
        slot = self._cache.pop(key, None)
        if slot is None:
            slot = _Slot(self._setup(qp, Px, q, Ax, l, u, cap), Px, Ax, cap)
        else:
            slot.update(Px, q, Ax, l, u, cap)
        self._cache[key] = slot
        while len(self._cache) > cfg.solve.max_slots:          # least recently used structure out
            self._cache.popitem(last=False)
        # no start given: from zero, as a fresh set-up (not from the last iterate, which may
        # be another candidate's)
        x_start = np.zeros(qp.n) if x0 is None else qp.internal(x0)
        solver, settings = slot.solver, slot.prob.settings
        solver.warm_start(x_start, np.zeros(qp.m))
        if precise:
            settings.eps_rel = 0.0
            solver.update_settings(settings)
        solver.solve()
        if precise:
            settings.eps_rel = cfg.solve.osqp_eps_rel
            solver.update_settings(settings)
        info = solver.info
        slot.rho_default = info.rho_updates == 0
        # "solved inaccurate" (status 2: the iteration cap came first) is a candidate too: the
        # exact check of every constraint (check.py) decides whether it is usable
        status = "solved" if info.status_val in (1, 2) else str(info.status)
        x = solver.solution.x
        x = np.asarray(x, float) if x is not None else np.full(qp.n, np.nan)
        if status == "solved" and not np.isfinite(x).all():
            raise FloatingPointError("non-finite solver output")
        obj = np.nan if info.status_val == _NON_CVX else float(info.obj_val)
        return _solution(qp, x, obj, int(info.iter), status)

    def _setup(self, qp: LethargyQP, Px, q, Ax, l, u, cap: int) -> osqp.OSQP:
        cfg = self.cfg
        prob = osqp.OSQP(algebra=_algebra())
        P = qp.P.copy()
        P.data = Px
        A = qp.A.copy()
        A.data = Ax
        prob.setup(P, q, A, l, u, verbose=False, max_iter=cap,
                   eps_abs=cfg.solve.osqp_eps_abs, eps_rel=cfg.solve.osqp_eps_rel,
                   polishing=cfg.solve.osqp_polish, warm_starting=True,
                   check_termination=cfg.solve.osqp_check_termination,
                   adaptive_rho_interval=cfg.solve.osqp_adaptive_rho_interval,
                   scaling=cfg.solve.osqp_scaling, rho=OSQP_RHO)
        return prob

    def problem(self, key: tuple) -> osqp.OSQP:
        """The osqp object of a QP structure (benchmarks re-solve it)."""
        return self._cache[key].prob


@functools.lru_cache(maxsize=1)
def _algebra() -> str:
    """OSQP's default linear-algebra back-end, found once: osqp.OSQP() without one tries to
    import each optional back-end (CUDA, MKL) on every construction, a search of the import
    path that costs as much as the set-up itself when they are not installed. The same
    back-end as before, so the same solves."""
    return osqp_interface.default_algebra()


_NON_CVX = int(osqp.SolverStatus.OSQP_NON_CVX)
_INFTY = float(osqp.constant("OSQP_INFTY"))    # the wrapper clips the bounds to it


class _Slot:
    """The solver of one QP structure and the matrix values and iteration cap it holds."""

    __slots__ = ("prob", "solver", "Px", "Ax", "cap", "rho_default")

    def __init__(self, prob: osqp.OSQP, Px, Ax, cap: int) -> None:
        self.prob = prob
        self.solver = prob._solver
        self.Px, self.Ax, self.cap = Px.copy(), Ax.copy(), cap
        self.rho_default = True         # the step size is OSQP_RHO (set up with it)

    def update(self, Px, q, Ax, l, u, cap: int) -> None:
        """What OSQP.update(q, l, u[, Px][, Ax]), update_settings(max_iter) and
        update_settings(rho) do, in that order."""
        s = self.solver
        s.update_data_vec(q=q, l=np.maximum(l, -_INFTY), u=np.minimum(u, _INFTY))
        new_P = not np.array_equal(Px, self.Px)
        new_A = not np.array_equal(Ax, self.Ax)
        if new_P or new_A:
            s.update_data_mat(P_x=Px if new_P else None, P_i=None,
                              A_x=Ax if new_A else None, A_i=None)
        if cap != self.cap:
            self.prob.settings.max_iter = cap
            s.update_settings(self.prob.settings)
        # every solve starts from OSQP's default step size, whatever the last solve of this
        # structure (another candidate's, maybe one that hit its cap) adapted it to: a
        # call's result depends on its own problem and warm start only. When the last solve
        # did not adapt it, the solver already holds OSQP_RHO and the factorisation of these
        # matrices with it (update_data_vec/update_data_mat refactorise with the step size
        # held): setting it again would only repeat that factorisation
        if not self.rho_default:
            s.update_rho(OSQP_RHO)
        self.Px, self.Ax, self.cap = Px.copy(), Ax.copy(), cap


class QpsolversBackend:
    """Any solver of qpsolvers (Clarabel, PIQP, ...) through qpsolvers.solve_problem."""

    def __init__(self, cfg, name: str) -> None:
        import qpsolvers

        if name not in qpsolvers.available_solvers:
            raise ValueError(f"solver {name!r} not in qpsolvers.available_solvers "
                             f"{qpsolvers.available_solvers}")
        self.cfg = cfg
        self.name = name

    def solve(self, qp: LethargyQP, Px, q, Ax, l, u, x0=None,
              max_iter: int | None = None, precise: bool = False) -> Solution:
        import qpsolvers

        prob, Pu = to_qpsolvers_problem(qp, Px, q, Ax, l, u)
        with warnings.catch_warnings():          # infeasible is a normal outcome here
            warnings.simplefilter("ignore")
            sol = qpsolvers.solve_problem(prob, solver=self.name, initvals=qp.internal(x0))
        ok = bool(sol.found) and sol.x is not None and np.all(np.isfinite(sol.x))
        x = np.asarray(sol.x, float) if sol.x is not None else np.full(qp.n, np.nan)
        obj = objective(Pu, q, x) if ok else np.nan
        return _solution(qp, x, obj, _extra_iters(sol), "solved" if ok else "infeasible")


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
    return 1


def _solution(qp: LethargyQP, x, obj, iters, status) -> Solution:
    Y, z, t, xp = qp.unpack(x)
    return Solution(Y, z, t, xp, obj, iters, status)


def make_backend(cfg, name: str | None = None):
    """"osqp" uses its own API (cached, updated in place); any other name goes through
    qpsolvers."""
    name = cfg.solve.solver if name is None else name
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
