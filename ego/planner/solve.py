"""Stage 3 of a planner call: the solve strategy (docs/planner.md "Solving").

For one candidate order:
1. linearisation point zbar and warm start: the candidate's own last solution (or the last
   accepted plan) shifted to the ego's new position and the new leader speed, else a
   constant-acceleration profile towards the set speed;
2. solve; check the solution exactly (check.py); if it deviates from zbar by more than
   relin_tol or the check fails, solve again linearised at the solution (one SQP step);
3. if the QP is infeasible and the order needs speed (the ego must pass someone first), retry
   linearised on a full-acceleration profile: the tangent band of C3 is empty far above zbar;
4. optionally hand an unsolved candidate to a second solver.
Every solve spends iterations from the call's budget; a spent budget rejects the candidate
("budget"), so the cost of a call is bounded and runs stay reproducible (no wall-time caps).
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from .check import check_solution, tightened
from .extract import Nodes, nodes, travel_time
from .kernels import interp
from .orders import Candidate
from .qp import LethargyQP, QPData, Solution
from .solvers import make_backend

MIN_ITERATIONS = 25      # a solve with fewer iterations left in the budget is not started
SOLVE_CHARGE = 40        # iterations a solve costs on top of its own: the KKT factorisation
                         # of new matrix values and the polish (measured: bench/bench_planner.py)
MEMORY_TIME = 10.0       # s, a remembered solution warm-starts replans this long
MEMORY_DV = 1.0          # m/s, ... while the leader's speed has changed by less than this


@dataclass(slots=True)
class Budget:
    remaining: int
    calls: int = 0
    used: int = 0

    def spend(self, iters: int) -> None:
        self.remaining -= iters
        self.used += iters
        self.calls += 1


@dataclass(slots=True)
class _Memory:
    """A solved candidate: the linearisation point and warm start of the next replan."""

    t: float
    x0: float
    vL: float
    leader: str
    s: np.ndarray
    Y: np.ndarray
    z: np.ndarray


@dataclass(slots=True)
class Outcome:
    sol: Solution | None
    nodes: Nodes | None
    code: str              # "" if solved and every constraint checked
    detail: str


class SolveStrategy:
    def __init__(self, cfg, v_max: float, lane_width: float) -> None:
        self.cfg = cfg
        self.v_max = v_max
        self.w = lane_width
        self.backend = make_backend(cfg)
        fb = cfg.solve.fallback_solver
        self.fallback = make_backend(cfg, fb) if fb and fb != cfg.solve.solver else None
        self._qps: OrderedDict[tuple, LethargyQP] = OrderedDict()
        self._memory: OrderedDict[str, _Memory] = OrderedDict()
        self._accepted: str | None = None

    # ------------------------------------------------------------------ public
    def solve(self, cand: Candidate, t: float, ego_x: float, leader: str, budget: Budget) -> Outcome:
        cfg, d = self.cfg, cand.data
        qp = self._qp(d.key())
        zbar, x0 = self._warm(cand.key, d, t, ego_x, leader)
        sol = self._call(qp, d, zbar, x0, budget)
        if sol is None:
            return Outcome(None, None, "budget", "solver budget spent")
        if sol.status != "solved" and cand.needs_speed and cfg.solve.fast_relin:
            # the tangent band of C3 is empty for speeds above 1.5x the linearisation point:
            # a plan that must speed up to v_max needs zbar near 1/(v_max - vL)
            zbar = self._fast_profile(d)
            sol = self._call(qp, d, zbar, None, budget)
            if sol is None:
                return Outcome(None, None, "budget", "solver budget spent")
        if sol.status != "solved" and self.fallback is not None:
            sol = self._call(qp, d, zbar, None, budget, self.fallback)
            if sol is None:
                return Outcome(None, None, "budget", "solver budget spent")
        if sol.status != "solved":
            return Outcome(None, None, "qp_infeasible", f"QP {sol.status}")
        nd, chk = self._check(d, sol, qp.has_tb)
        for _ in range(cfg.solve.relin_passes):
            znew = sol.z.clip(d.z_lo, d.z_hi)
            if chk.ok and (np.abs(znew - zbar) / zbar).max() <= cfg.solve.relin_tol:
                break
            sol2 = self._call(qp, d, znew, sol.x, budget)
            if sol2 is None or sol2.status != "solved":
                break
            nd2, chk2 = self._check(d, sol2, qp.has_tb)
            if chk.ok and not chk2.ok:
                break          # the pass only refines: keep the solution that checked
            zbar, sol, nd, chk = znew, sol2, nd2, chk2
        if not chk.ok and chk.kind in ("accel", "lateral", "corridor", "ramp", "time",
                                       "occupancy_row"):
            # solved only to OSQP's relative tolerance: refine to the absolute one first
            sol2 = self._call(qp, d, zbar, sol.x, budget, precise=True)
            if sol2 is not None and sol2.status == "solved":
                sol = sol2
                nd, chk = self._check(d, sol, qp.has_tb)
        for _ in range(cfg.solve.repair_passes):
            if chk.ok or chk.ratios is None:
                break
            if chk.stay_excess > 0.0 and d.occ is not None:
                # the lane-line crossings fall between nodes: shorten the Occ row's bound by
                # the stay's excess over its limit (and 10 % more)
                ka, kb, T = d.occ
                d.occ = (ka, kb, max(T - 1.1 * chk.stay_excess, 0.1))
            d.tight = tightened(d.tight, chk.ratios, len(d.s))
            sol2 = self._call(qp, d, sol.z.clip(d.z_lo, d.z_hi), sol.x, budget)
            if sol2 is None or sol2.status != "solved":
                break
            sol = sol2
            nd, chk = self._check(d, sol, qp.has_tb)
        if not chk.ok:
            code = "occupancy" if chk.kind in ("occupancy", "occupancy_row") else "limits"
            return Outcome(None, None, code, f"plan breaks a limit: {chk.worst}")
        self._remember(cand.key, _Memory(t, ego_x, d.vL, leader, d.s, sol.Y.copy(), sol.z.copy()))
        return Outcome(sol, nd, "", "")

    def accepted(self, key: str) -> None:
        """The plan of candidate `key` was accepted: it warm-starts candidates that have no
        solution of their own."""
        self._accepted = key

    # ------------------------------------------------------------------ steps
    def _qp(self, key: tuple) -> LethargyQP:
        qp = self._qps.pop(key, None) or LethargyQP(key)
        self._qps[key] = qp
        while len(self._qps) > self.cfg.solve.max_slots:
            self._qps.popitem(last=False)
        return qp

    def _call(self, qp: LethargyQP, d: QPData, zbar, x0, budget: Budget, backend=None,
              precise: bool = False):
        if budget.remaining < MIN_ITERATIONS:
            return None
        Px, q, Ax, l, u = qp.assemble(d, zbar, self.cfg)
        b = backend or self.backend
        cap = min(self.cfg.solve.osqp_max_iter, budget.remaining - SOLVE_CHARGE)
        if cap < MIN_ITERATIONS:
            return None
        sol = b.solve(qp, Px, q, Ax, l, u, x0, max_iter=cap, precise=precise)
        budget.spend(max(int(sol.iters), 1) + SOLVE_CHARGE)
        return sol

    def _check(self, d: QPData, sol: Solution, has_tb: bool | None = None):
        N = len(sol.Y)                  # Y and z lead the solution vector: one (2, N) view
        nd = nodes(d.s, sol.Y, sol.z, None, d.vL, self.w, sol.x[:2 * N].reshape(2, N))
        return nd, check_solution(d, sol.Y, sol.z, nd, self.cfg, self.v_max, has_tb)

    def _warm(self, name: str, d: QPData, t: float, ego_x: float, leader: str):
        """Linearisation point and primal warm start (docs/planner.md "Solving" step 1; a dual
        warm start interpolated to the new grid was measured to cost iterations)."""
        cfg, s = self.cfg, d.s
        dv0, dv_ref = 1.0 / d.z0, 1.0 / d.zref
        a = 0.5 * (cfg.limits.ax_max if dv0 < dv_ref else cfg.limits.ax_min)
        dv = np.sqrt(np.maximum(dv0 ** 2 + 2.0 * a * s, cfg.limits.eps_speed ** 2))
        dv = np.minimum(dv, dv_ref) if dv0 < dv_ref else np.maximum(dv, dv_ref)
        zbar = 1.0 / dv
        x0 = None
        mem = self._memory.get(name)
        if mem is None and self._accepted is not None:
            mem = self._memory.get(self._accepted)
        if (mem is not None and mem.leader == leader and t - mem.t < MEMORY_TIME
                and abs(mem.vL - d.vL) < MEMORY_DV):
            so = s + (ego_x - mem.x0) - mem.vL * (t - mem.t)
            inside = so <= mem.s[-1]
            vx_old = interp(so, mem.s, mem.vL + 1.0 / mem.z)
            dv_old = (vx_old - d.vL).clip(cfg.limits.eps_speed, self.v_max - d.vL)
            zbar = np.where(inside, 1.0 / dv_old, zbar)
            N = len(s)
            x0 = np.empty(3 * N)                     # [Y, z, travel_time(s, z)]
            Y, z, tz = x0[:N], x0[N:2 * N], x0[2 * N:]
            Y[:] = interp(so, mem.s, mem.Y)
            np.copyto(z, interp(so, mem.s, mem.z))
            np.copyto(z, d.zref, where=~inside)      # np.where(inside, interp, zref)
            Y[0], z[0] = d.Y0, d.z0
            travel_time(s, z, out=tz)
        zbar[0] = d.z0
        return zbar.clip(d.z_lo, d.z_hi), x0

    def _fast_profile(self, d: QPData) -> np.ndarray:
        """zbar of a constant-acceleration (0.8 ax_max) profile up to 0.98 (v_max - vL)."""
        dv_top = 0.98 * (self.v_max - d.vL)
        dv = np.sqrt((1.0 / d.z0) ** 2 + 2.0 * 0.8 * self.cfg.limits.ax_max * d.s)
        zbar = 1.0 / np.minimum(dv, max(dv_top, 1.0 / d.z0))
        zbar[0] = d.z0
        return zbar.clip(d.z_lo, d.z_hi)

    def _remember(self, name: str, mem: _Memory) -> None:
        self._memory.pop(name, None)
        self._memory[name] = mem
        while len(self._memory) > self.cfg.solve.max_slots:
            self._memory.popitem(last=False)
