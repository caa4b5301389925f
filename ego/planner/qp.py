"""The lethargy QP in OSQP form  min 1/2 x'Px + q'x,  l <= Ax <= u  (docs/planner.md "The QP").

Decision vector x = [Y(N), z(N), t(N)] on the nodes s_0 = 0 < s_1 < ... < s_{N-1} of the grid
(planner frame: Y = y + w m, z = 1/(vx - vL) s/m, t s). The intervals h_k = s_{k+1} - s_k need
not be equal (fine next to the ego, coarse far out: grid.py). The derivatives are eliminated
through the dynamics, p_k = (Y_{k+1} - Y_k)/h_k = dY/ds and q_k = (z_{k+1} - z_k)/h_k = dz/ds,
which is the same QP as with p and q as variables but with a smaller KKT system.

Rows (each scaled to a physical unit, then so that OSQP's eps_abs means cfg.solve.row_tol of it):
  Dt   t_{k+1} - t_k = h_k (z_k + z_{k+1})/2          exact travel time of a piecewise-linear z
  BY   ymin_k <= Y_k <= ymax_k                          C1 corridor, fixed Y_0, Y_1, Y_end
  Bz   z_lo_k <= z_k <= z_hi_k                          C2 speed (exact), fixed z_0, z_1
  Bt   t_0 = 0 (and t_lo_k <= t_k <= t_hi_k)            next leader stays ahead
  C3   ax_min T(zm) <= -q <= ax_max T(zm)               long. accel, T = tangent of z^3 at zbar
  C45  |p| <= min(tan(alpha) (1 + vL zm), vy_max zm)    heading and lateral speed, zm at zbar
  C6   |p' + p ax_bar zbar^2| <= ay_max (2 zbar z - zbar^2)   lateral acceleration, inner
  C7   |p''| <= jy_max (3 zbar^2 zm - 2 zbar^3)         lateral jerk (jy ~ p''/z^3), inner
  R_r  Y_k + c_r t_k <= d_rk                            other vehicles (ramps, corridor.py)
  Occ  sum_k h_k (z_k + z_{k+1})/2 over [ka, kb] <= T   time in the left lane
The sparsity depends only on the key (N, ramps, t bounds present, occupancy row present): it is
built once per key, with index arrays that map per-block values straight into CSC order.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .operators import GridTerms, banded_hessian, grid_terms, lateral_operators
from .sparse import csc_with_perm, matvec

INF = np.inf
__all__ = ["INF", "QPData", "Solution", "LethargyQP", "banded_hessian", "lateral_operators",
           "solver_slack", "objective"]


@dataclass(slots=True)
class QPData:
    """The numbers of one problem (planner frame)."""

    s: np.ndarray        # m, grid nodes (s_0 = 0)
    vL: float            # m/s, leader speed = frame speed
    zref: float          # s/m, 1/(vref - vL)
    z_lo: np.ndarray     # s/m per node, 1/(v_max - vL) or the approach bound (C2)
    z_hi: float          # s/m, 1/eps (C2)
    Y0: float
    z0: float
    p0: float            # dY/ds at s = 0 (measured vy * z0)
    q0: float            # dz/ds at s = 0 (-ax * z0^3)
    ay0: float           # m/s^2, measured lateral acceleration (the plan starts from it)
    Y_end: float         # m, back in the own lane at the end of the horizon
    ymin: np.ndarray
    ymax: np.ndarray
    yref: np.ndarray
    t_lo: np.ndarray
    t_hi: np.ndarray
    ramp_c: list
    ramp_d: list
    s_cost: float        # cost scale, 10 (vref - vL)
    wy: np.ndarray       # per-node weight of (Y - yref)^2
    occ: tuple | None = None   # (ka, kb, T): time between nodes ka and kb at most T s
    tight: dict | None = None  # per-row scale (<= 1) of the C3 ("ax"), C6 ("ay"), C7 ("jy")
                               # limits, set where the exact check found them broken
    y_left: float = INF        # m, Y above which the ego's footprint is in the left lane (the
                               # exact check of the time there)
    stay_limit: float = INF    # s, the longest stay the check allows (occ's T before repairs)

    def key(self) -> tuple:
        has_tb = bool(np.isfinite(self.t_lo).any() or np.isfinite(self.t_hi).any())
        return (len(self.s), len(self.ramp_c), has_tb, self.occ is not None)


@dataclass(slots=True)
class Solution:
    Y: np.ndarray
    z: np.ndarray
    t: np.ndarray
    x: np.ndarray
    obj: float
    iters: int
    status: str


class LethargyQP:
    """Sparsity structure and numeric assembly of the QP for one key.

    The coefficients are written block by block into views of one value array in the blocks'
    entry order (`_blk`: rows x entries per row; `_pair`: the two one-sided blocks of C3, C6
    and C7, which share their coefficients), then gathered into CSC order once."""

    def __init__(self, key: tuple) -> None:
        N, R, has_tb, has_occ = key
        if N < 8:
            raise ValueError(f"the grid needs at least 8 nodes (got {N})")
        self.key = key
        self.N, self.R, self.has_tb, self.has_occ = N, R, has_tb, has_occ
        self.n = 3 * N
        self.rows_of: dict[str, slice] = {}
        self.vals_of: dict[str, slice] = {}
        self.width: dict[str, int] = {}          # entries per row of each block
        rows, cols = [], []
        r0 = v0 = 0
        for name, c in self._blocks():
            nr, ne = c.shape
            self.rows_of[name] = slice(r0, r0 + nr)
            self.vals_of[name] = slice(v0, v0 + nr * ne)
            self.width[name] = ne
            rows.append(np.repeat(np.arange(r0, r0 + nr), ne))
            cols.append(c.ravel())
            r0 += nr
            v0 += nr * ne
        self.m = r0
        self.A, self.A_perm = csc_with_perm(np.concatenate(rows), np.concatenate(cols),
                                             (self.m, self.n))
        self._V = np.empty(v0)
        # P (upper triangle): pentadiagonal Y and z blocks, diagonals 0, +1, +2
        k0, kb, kc = np.arange(N), np.arange(N - 1), np.arange(N - 2)
        prow = np.concatenate([k0, kb, kc, N + k0, N + kb, N + kc])
        pcol = np.concatenate([k0, kb + 1, kc + 2, N + k0, N + kb + 1, N + kc + 2])
        self.P, self.P_perm = csc_with_perm(prow, pcol, (self.n, self.n))
        # the diagonal of P: the last entry of each Y and z column (t has no cost)
        self._P_diag = self.P.indptr[1:2 * N + 1] - 1
        assert np.array_equal(self.P.indices[self._P_diag], np.arange(2 * N))
        self._dg = np.zeros(self.n)
        self._Pv = np.empty(len(prow))
        self._l = np.empty(self.m)
        self._u = np.empty(self.m)
        self._o = np.empty(self.n)
        self.shift = np.zeros(self.n)   # [Y_end, zbar, tbar] of the last assembled problem
        self._views()

    def _blocks(self) -> list[tuple[str, np.ndarray]]:
        """(name, columns of each row's entries) of every row block, in row order."""
        N = self.N
        k1, kN = np.arange(N - 1), np.arange(N)

        def Y(k): return k
        def z(k): return N + k
        def t(k): return 2 * N + k

        zz = np.stack([z(k1), z(k1 + 1)], 1)
        k2, k3 = np.arange(N - 2), np.arange(N - 3)
        blocks = [
            ("Dt", np.stack([t(k1 + 1), t(k1), z(k1), z(k1 + 1)], 1)),
            ("BY", Y(kN)[:, None]),
            ("Bz", z(kN)[:, None]),
            ("Bt", t(kN if self.has_tb else kN[:1])[:, None]),
            ("C3a", zz), ("C3b", zz),
            ("C45", np.stack([Y(k1), Y(k1 + 1)], 1)),
            ("C6a", np.stack([Y(k2), Y(k2 + 1), Y(k2 + 2), z(k2 + 1)], 1)),
            ("C6b", np.stack([Y(k2), Y(k2 + 1), Y(k2 + 2), z(k2 + 1)], 1)),
            ("C7a", np.stack([Y(k3), Y(k3 + 1), Y(k3 + 2), Y(k3 + 3), z(k3 + 1), z(k3 + 2)], 1)),
            ("C7b", np.stack([Y(k3), Y(k3 + 1), Y(k3 + 2), Y(k3 + 3), z(k3 + 1), z(k3 + 2)], 1)),
        ]
        for r in range(self.R):
            blocks.append((f"R{r}", np.stack([Y(kN), t(kN)], 1)))
        if self.has_occ:
            blocks.append(("Occ", z(kN)[None, :]))
        return blocks

    def _views(self) -> None:
        """Views of the value array per block, and what never changes: the +-1 of the travel
        time and time rows, and the infinite side of the one-sided rows (row 0 of C6, which
        _rows_first_interval bounds on both sides, is rewritten at every assembly)."""
        V, l, u = self._V, self._l, self._u
        self._blk = {k: V[sl].reshape(-1, self.width[k]) for k, sl in self.vals_of.items()}
        self._pair = {k: V[self.vals_of[k + "a"].start:self.vals_of[k + "b"].stop]
                      .reshape(2, -1, self.width[k + "a"]) for k in ("C3", "C6", "C7")}
        self._blk["Dt"][:, 0] = 1.0
        self._blk["Dt"][:, 1] = -1.0
        V[self.vals_of["Bt"]] = 1.0
        ro = self.rows_of
        l[ro["Dt"]] = u[ro["Dt"]] = 0.0
        for name in ["C3a", "C6a", "C7a", "Occ"] + [f"R{r}" for r in range(self.R)]:
            if name in ro:
                l[ro[name]] = -INF
        for name in ("C3b", "C6b", "C7b"):
            u[ro[name]] = INF

    # ------------------------------------------------------------------ numeric assembly
    def assemble(self, d: QPData, zbar: np.ndarray, cfg):
        """(Px, q, Ax, l, u) for the linearisation point zbar (node values): the rows, each
        family built by its own method below (the table of docs/planner.md "The QP"), then the
        cost, then the change of variables to deviations from [Y_end, zbar, tbar]."""
        g = grid_terms(d.s)
        zsum = zbar[:-1] + zbar[1:]
        zm = 0.5 * zsum                              # interval midpoints of zbar
        ea = cfg.solve.osqp_eps_abs
        # C5's row is C45's, in heading units: its tolerance is C4's
        k_ax, k_hd, _, k_ay, k_jy = (ea / tol for tol in cfg.solve.row_tol)
        tight = d.tight or {}
        self._blk["Dt"][:, 2:] = -0.5 * g.h[:, None]      # Dt: t_{k+1} - t_k = h_k (z_k + z_{k+1})/2
        self._rows_accel(g, zm, k_ax, cfg.limits, cfg.solve.accel_tighten * tight.get("ax", 1.0))
        self._rows_heading(d, g, zm, k_hd, cfg.limits)
        ay_lim = self._rows_lateral(g, zbar, k_ay, k_jy, cfg, tight)
        self._rows_first_interval(d, g.h, zbar, k_ay, ay_lim, cfg)
        self._rows_ramps(d)
        if self.has_occ:
            self._rows_occupancy(d, g.h)
        self._rows_boxes(d, g.h, zbar)
        Pv, qv = self._cost(d, g, zbar, zm, cfg.weights)
        return self._shifted(Pv, qv, d, g, zbar, zsum, cfg)

    def _ub(self, name: str, hi) -> None:
        self._u[self.rows_of[name]] = hi

    def _lb(self, name: str, lo) -> None:
        self._l[self.rows_of[name]] = lo

    def _rows_accel(self, g: GridTerms, zm: np.ndarray, k_ax: float, lim, ka_) -> None:
        """C3: -q - ax_max T(zm) <= 0 and -q - ax_min T(zm) >= 0, T = 3 zbar^2 zm - 2 zbar^3
        (the tangent of z^3 lies below it: an inner approximation of |ax| limits), rows
        divided by zbar_m^3 (m/s^2); ka_ the tightening of the band."""
        amax = lim.ax_max * ka_
        amin = lim.ax_min * ka_
        r3 = k_ax / zm ** 3
        c2 = 1.5 * zm ** 2
        W = self._pair["C3"]
        a_c2 = amax * c2
        W[0, :, 0] = (g.inv - a_c2) * r3
        W[0, :, 1] = (-g.inv - a_c2) * r3
        a_c2 = amin * c2
        W[1, :, 0] = (g.inv - a_c2) * r3
        W[1, :, 1] = (-g.inv - a_c2) * r3
        self._ub("C3a", -2.0 * amax * k_ax)
        self._lb("C3b", -2.0 * amin * k_ax)

    def _rows_heading(self, d: QPData, g: GridTerms, zm: np.ndarray, k_hd: float,
                      lim) -> None:
        """C4 heading |p| <= tan(alpha)(1 + vL zm) and C5 lateral speed |p| <= vy_max zm, as
        one row per interval with zm frozen at zbar (the tighter of the two; the exact check
        re-evaluates both at the solution), in heading units."""
        one_vz = 1.0 + d.vL * zm
        bound = np.minimum(lim.tan_heading * one_vz, lim.vy_max * zm)
        r4 = k_hd / one_vz
        c = g.inv * r4                               # -x * r == -(x * r): one product
        W = self._blk["C45"]
        W[:, 0] = -c
        W[:, 1] = c
        b = bound * r4
        self._lb("C45", -b)
        self._ub("C45", b)

    def _rows_lateral(self, g: GridTerms, zbar: np.ndarray, k_ay: float, k_jy: float, cfg,
                      tight: dict) -> np.ndarray:
        """C6 lateral acceleration at the inner nodes, ay = d(p/z)/dt = p'/z^2 + p ax, with
        p = dY/ds at the node (the mean of its intervals) and ax = -z'/z^3 frozen at zbar;
        |ay| <= ay_max uses the tangent of z^2 at zbar, 2 zbar z - zbar^2 <= z^2, an inner
        approximation that loosens as the ego slows down (more lateral motion per metre).
        C7 lateral jerk, jy ~ p''/z^3 <= jy_max with the tangent of z^3 (as C3).
        Rows divided by zbar^2 (m/s^2) and zbar_m^3 (m/s^3); checked exactly (check.py).
        Returns the (tightened) lateral-acceleration limit (m/s^2)."""
        A, h = g.Ac, g.h
        zi = zbar[1:-1]
        ax_bar = -(zbar[2:] - zbar[:-2]) / g.hsum / zi ** 3
        pa0, pa1 = -0.5 * ax_bar / h[:-1], 0.5 * ax_bar / h[1:]
        r6 = k_ay / zi ** 2
        ay_lim = cfg.limits.ay_max * cfg.solve.lat_tighten * tight.get("ay", 1.0)
        W = self._pair["C6"]
        W[:, :, 0] = A[0] * r6 + pa0 * k_ay
        W[:, :, 1] = A[1] * r6 - (pa0 + pa1) * k_ay
        W[:, :, 2] = A[2] * r6 + pa1 * k_ay
        cz = 2.0 * ay_lim * zi * r6                  #  ay_row <= ay_lim (2 zbar z - zbar^2)/zbar^2
        W[0, :, 3] = -cz
        W[1, :, 3] = cz
        self._ub("C6a", -ay_lim * k_ay)
        self._lb("C6b", ay_lim * k_ay)
        zj = 0.5 * (zbar[1:-2] + zbar[2:-1])
        r7 = k_jy / zj ** 3
        jy_lim = cfg.limits.jy_max * cfg.solve.lat_tighten * tight.get("jy", 1.0)
        W = self._pair["C7"]
        W[:, :, :4] = g.J * r7[:, None]
        cz7 = 1.5 * jy_lim * zj ** 2 * r7            # tangent 3 zbar^2 zm - 2 zbar^3, zm = (z1+z2)/2
        W[0, :, 4:] = -cz7[:, None]
        W[1, :, 4:] = cz7[:, None]
        self._ub("C7a", -2.0 * jy_lim * k_jy)
        self._lb("C7b", 2.0 * jy_lim * k_jy)
        return ay_lim

    def _rows_first_interval(self, d: QPData, h: np.ndarray, zbar: np.ndarray, k_ay: float,
                             ay_lim, cfg) -> None:
        """The first interval is fixed by the (clipped) measured state: its C3 and C45 rows are
        free; the lateral acceleration at node 1 stays within a jerk step of the measured one,
        so that a new plan does not jump in course angle."""
        V, l, u = self._V, self._l, self._u
        for name in ("C3a", "C3b", "C45"):
            i = self.rows_of[name].start
            l[i], u[i] = -INF, INF
            v0 = self.vals_of[name].start          # no coefficients either: a free row still
            V[v0:v0 + self.width[name]] = 0.0      # counts in OSQP's largest row value
        step = cfg.limits.jy_max * cfg.solve.lat_tighten * h[0] * zbar[0]
        a1 = ay_lim if isinstance(ay_lim, float) else float(np.atleast_1d(ay_lim)[0])
        lo6, hi6 = max(-a1, d.ay0 - step), min(a1, d.ay0 + step)
        lo6, hi6 = min(lo6, hi6), max(lo6, hi6)
        # node 1: the row without the tangent terms is the plain estimate; bound it directly
        for name in ("C6a", "C6b"):
            i = self.rows_of[name].start
            V[self.vals_of[name].start + 3] = 0.0
            l[i], u[i] = lo6 * k_ay, hi6 * k_ay

    def _rows_ramps(self, d: QPData) -> None:
        """R_r: Y_k + c_r t_k <= d_r,k, scaled to unit norm: eps_abs is then a distance to the
        row's half-space (m)."""
        for r in range(self.R):
            c = d.ramp_c[r]
            rn = 1.0 / np.sqrt(1.0 + c * c)
            W = self._blk[f"R{r}"]
            W[:, 0] = rn
            W[:, 1] = c * rn if c != 0.0 else 1e-12
            self._ub(f"R{r}", d.ramp_d[r] * rn)

    def _rows_occupancy(self, d: QPData, h: np.ndarray) -> None:
        """Occ: the travel time over the left-lane window is at most T (s), scaled by T."""
        assert d.occ is not None           # the Occ row exists only with an occupancy bound
        ka, kb, T = d.occ
        w = np.zeros(self.N)
        hk = h[ka:kb]
        w[ka:kb] += 0.5 * hk
        w[ka + 1:kb + 1] += 0.5 * hk
        self._V[self.vals_of["Occ"]] = w / max(T, 1.0)
        self._ub("Occ", T / max(T, 1.0))

    def _rows_boxes(self, d: QPData, h: np.ndarray, zbar: np.ndarray) -> None:
        """BY, Bz, Bt: the corridor, the speed band and the time bounds, with the fixed initial
        and terminal samples; Y in lane widths (Y_end = w/2), z relative to zbar."""
        V, l, u = self._V, self._l, self._u
        sy = 0.5 / d.Y_end
        sz = 1.0 / zbar
        V[self.vals_of["BY"]] = sy
        V[self.vals_of["Bz"]] = sz
        # each bound times its row scale, with the fixed samples in place (elementwise the
        # same products as scaling the fixed bound arrays)
        lo, hi = l[self.rows_of["BY"]], u[self.rows_of["BY"]]
        np.multiply(d.ymin, sy, out=lo)
        np.multiply(d.ymax, sy, out=hi)
        Y1 = d.Y0 + h[0] * d.p0
        lo[0] = hi[0] = d.Y0 * sy
        lo[1] = hi[1] = Y1 * sy
        lo[-2:] = hi[-2:] = d.Y_end * sy
        lo, hi = l[self.rows_of["Bz"]], u[self.rows_of["Bz"]]
        np.multiply(np.asarray(d.z_lo, float), sz, out=lo)
        np.multiply(d.z_hi, sz, out=hi)
        z1 = min(max(d.z0 + h[0] * d.q0, np.asarray(d.z_lo, float)[1]), d.z_hi)
        lo[0] = hi[0] = d.z0 * sz[0]
        lo[1] = hi[1] = z1 * sz[1]
        rt = self.rows_of["Bt"]
        if self.has_tb:
            l[rt] = d.t_lo
            u[rt] = d.t_hi
            l[rt.start] = u[rt.start] = 0.0
        else:
            l[rt] = u[rt] = 0.0

    def _cost(self, d: QPData, g: GridTerms, zbar: np.ndarray, zm: np.ndarray,
              wt) -> tuple[np.ndarray, np.ndarray]:
        """(P values, q): the authors' terms integrated over s (trapezoid node weights), scaled
        by 1/Scost; speed terms mapped to z with vbar = 1/zbar (docs/planner.md "Cost"). The Y
        and z blocks are one banded_hessian over both weight rows."""
        N, h, wn, hm = self.N, g.h, g.wn, g.hm
        f = 1.0 / d.s_cost
        vb4 = zbar ** -4
        Wz = wt.w_v * vb4
        w0 = np.empty((2, N))
        np.multiply(wn, d.wy, out=w0[0])
        np.multiply(wn, Wz, out=w0[1])
        w1 = np.empty((2, N - 1))
        np.multiply(wt.w_dy, h, out=w1[0])
        np.multiply(wt.w_dv * zm ** -4, h, out=w1[1])
        w2 = np.empty((2, N - 2))
        np.multiply(wt.w_ddy, hm, out=w2[0])
        np.multiply(wt.w_ddv * vb4[1:-1], hm, out=w2[1])
        Pv = self._Pv
        np.multiply(2 * f, banded_hessian(w0, h, w1, w2, g), out=Pv.reshape(2, -1))
        fw = -2 * f * wn
        qv = np.zeros(3 * N)
        np.multiply(fw * d.wy, d.yref, out=qv[:N])
        np.multiply(fw * Wz, d.zref, out=qv[N:2 * N])
        return Pv, qv

    def _shifted(self, Pv: np.ndarray, qv: np.ndarray, d: QPData, g: GridTerms,
                 zbar: np.ndarray, zsum: np.ndarray, cfg):
        """(Px, q, Ax, l, u) in the solver's variables, with every inequality tightened."""
        N, l, u = self.N, self._l, self._u
        Px, Ax = Pv[self.P_perm], self._V[self.A_perm]
        # every inequality row is tightened by the solver's tolerance in its own units, so that
        # a solution within tolerance honours the constraint itself (docs/planner.md "Solving");
        # an infinite side stays as it is (inf -+ eps = inf)
        eps = solver_slack(cfg)
        ineq = l < u
        lo = np.where(ineq, l + eps, l)
        hi = np.where(ineq, u - eps, u)
        bad = lo > hi                                # a band narrower than 2 eps: its middle
        if bad.any():
            mid = 0.5 * (l[bad] + u[bad])
            lo[bad], hi[bad] = mid, mid
        # the solver's variables are the deviations x - o from o = [Y_end, zbar, tbar] (the
        # own-lane centre, the linearisation point and its travel time): an exact change of
        # variables that keeps the row values A(x - o) of order one, so that OSQP's relative
        # tolerance (eps_rel times the largest row value) stays within solver_slack
        o = self._o
        o[:N] = d.Y_end
        o[N:2 * N] = zbar
        o[2 * N] = 0.0
        (g.half * zsum).cumsum(out=o[2 * N + 1:])   # zsum: zbar_k + zbar_{k+1}
        self.shift = o
        Ao = matvec(self.A, Ax, o)
        dg = self._dg                                # P.diagonal()
        dg[:2 * N] = Px[self._P_diag]
        Po = matvec(self.P, Px, o) + matvec(self.P, Px, o, transposed=True) - dg * o
        return Px, qv + Po, Ax, lo - Ao, hi - Ao

    def unpack(self, x: np.ndarray):
        """(Y, z, t, [Y, z, t]) of a solution x of the last assembled problem: Y, z and t are
        views of the one vector x + shift (no copies)."""
        N = self.N
        xp = x + self.shift
        return xp[:N], xp[N:2 * N], xp[2 * N:], xp

    def internal(self, x0: np.ndarray | None) -> np.ndarray | None:
        """A start [Y, z, t] in the solver's variables (their deviation from the shift)."""
        if x0 is None:
            return None
        out = np.array(x0, float, copy=True)
        out -= self.shift
        return out


A_NORM = 4.0   # bound on max |A(x - o)| at a solution (row units); tests/ego/planner checks it


def solver_slack(cfg) -> float:
    """How far (row units) OSQP may leave a row at "solved": eps_abs + eps_rel * |Ax|."""
    return cfg.solve.osqp_eps_abs + cfg.solve.osqp_eps_rel * A_NORM


def objective(P: sp.csc_matrix, q: np.ndarray, x: np.ndarray) -> float:
    """1/2 x'Px + q'x with P upper triangular."""
    Px = P @ x + P.T @ x - P.diagonal() * x
    return float(0.5 * x @ Px + q @ x)
