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

INF = np.inf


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


def lateral_operators(h: np.ndarray):
    """Coefficients of p'(s) at the inner nodes and of p''(s) on the inner intervals, as
    banded rows on Y: a_k = sum_j A[k, j] Y_{k+j} (j = 0..2) is dp/ds at node k+1, and
    j_k = sum_j J[k, j] Y_{k+j} (j = 0..3) is d2p/ds2 between nodes k+1 and k+2."""
    h0, h1 = h[:-1], h[1:]
    hm = 0.5 * (h0 + h1)
    A = np.stack([1.0 / (h0 * hm), -(1.0 / h0 + 1.0 / h1) / hm, 1.0 / (h1 * hm)], 1)
    inv = 1.0 / h[1:-1]
    J = np.stack([-A[:-1, 0], A[1:, 0] - A[:-1, 1], A[1:, 1] - A[:-1, 2], A[1:, 2]], 1) * inv[:, None]
    return A, J


def banded_hessian(w0, h, w1, w2):
    """Upper diagonals (0, +1, +2) of the Hessian of
        sum_k w0_k x_k^2 + sum_k w1_k ((x_{k+1} - x_k)/h_k)^2 + sum_k w2_k (a_k)^2
    with a_k the second-derivative operator of lateral_operators (on x instead of Y)."""
    N = len(w0)
    A, _ = lateral_operators(h)
    d0 = np.asarray(w0, float).copy()
    g = w1 / h ** 2
    d0[:-1] += g
    d0[1:] += g
    d1 = -g.copy()
    d2 = np.zeros(N - 2)
    for i in range(3):
        d0[i:N - 2 + i] += w2 * A[:, i] ** 2
    for i, j in ((0, 1), (1, 2)):
        d1[i:N - 2 + i] += w2 * A[:, i] * A[:, j]
    d2 += w2 * A[:, 0] * A[:, 2]
    return np.concatenate([d0, d1, d2])


class LethargyQP:
    """Sparsity structure and numeric assembly of the QP for one key."""

    def __init__(self, key: tuple) -> None:
        N, R, has_tb, has_occ = key
        if N < 8:
            raise ValueError(f"the grid needs at least 8 nodes (got {N})")
        self.key = key
        self.N, self.R, self.has_tb, self.has_occ = N, R, has_tb, has_occ
        self.n = 3 * N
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
            ("Bt", t(kN if has_tb else kN[:1])[:, None]),
            ("C3a", zz), ("C3b", zz),
            ("C45", np.stack([Y(k1), Y(k1 + 1)], 1)),
            ("C6a", np.stack([Y(k2), Y(k2 + 1), Y(k2 + 2), z(k2 + 1)], 1)),
            ("C6b", np.stack([Y(k2), Y(k2 + 1), Y(k2 + 2), z(k2 + 1)], 1)),
            ("C7a", np.stack([Y(k3), Y(k3 + 1), Y(k3 + 2), Y(k3 + 3), z(k3 + 1), z(k3 + 2)], 1)),
            ("C7b", np.stack([Y(k3), Y(k3 + 1), Y(k3 + 2), Y(k3 + 3), z(k3 + 1), z(k3 + 2)], 1)),
        ]
        for r in range(R):
            blocks.append((f"R{r}", np.stack([Y(kN), t(kN)], 1)))
        if has_occ:
            blocks.append(("Occ", z(kN)[None, :]))
        self.rows_of: dict[str, slice] = {}
        self.vals_of: dict[str, slice] = {}
        self.width: dict[str, int] = {}          # entries per row of each block
        rows, cols = [], []
        r0 = v0 = 0
        for name, c in blocks:
            nr, ne = c.shape
            self.rows_of[name] = slice(r0, r0 + nr)
            self.vals_of[name] = slice(v0, v0 + nr * ne)
            self.width[name] = ne
            rows.append(np.repeat(np.arange(r0, r0 + nr), ne))
            cols.append(c.ravel())
            r0 += nr
            v0 += nr * ne
        self.m = r0
        self.A, self.A_perm = _csc_with_perm(np.concatenate(rows), np.concatenate(cols),
                                             (self.m, self.n))
        self._V = np.empty(v0)
        # P (upper triangle): pentadiagonal Y and z blocks, diagonals 0, +1, +2
        k0, kb, kc = np.arange(N), np.arange(N - 1), np.arange(N - 2)
        prow = np.concatenate([k0, kb, kc, N + k0, N + kb, N + kc])
        pcol = np.concatenate([k0, kb + 1, kc + 2, N + k0, N + kb + 1, N + kc + 2])
        self.P, self.P_perm = _csc_with_perm(prow, pcol, (self.n, self.n))
        self._Pv = np.empty(len(prow))
        self._l = np.empty(self.m)
        self._u = np.empty(self.m)
        # Y block of P and what it was built from (grid, weights, values, s_cost)
        self._PY: tuple[np.ndarray, np.ndarray, np.ndarray, float] | None = None
        self.shift = np.zeros(self.n)   # [Y_end, zbar, tbar] of the last assembled problem

    # ------------------------------------------------------------------ numeric assembly
    def assemble(self, d: QPData, zbar: np.ndarray, cfg):
        """(Px, q, Ax, l, u) for the linearisation point zbar (node values): the rows, each
        family built by its own method below (the table of docs/planner.md "The QP"), then the
        cost, then the change of variables to deviations from [Y_end, zbar, tbar]."""
        h = np.diff(d.s)
        zm = 0.5 * (zbar[:-1] + zbar[1:])            # interval midpoints of zbar
        ea = cfg.solve.osqp_eps_abs
        # C5's row is C45's, in heading units: its tolerance is C4's
        k_ax, k_hd, _, k_ay, k_jy = (ea / tol for tol in cfg.solve.row_tol)
        tight = d.tight or {}
        self._rows_travel_time(h)
        self._rows_accel(h, zm, k_ax, cfg.limits, cfg.solve.accel_tighten * tight.get("ax", 1.0))
        self._rows_heading(d, h, zm, k_hd, cfg.limits)
        ay_lim = self._rows_lateral(h, zbar, k_ay, k_jy, cfg, tight)
        self._rows_first_interval(d, h, zbar, k_ay, ay_lim, cfg)
        self._rows_ramps(d)
        if self.has_occ:
            self._rows_occupancy(d, h)
        self._rows_boxes(d, h, zbar)
        Pv, qv = self._cost(d, h, zbar, zm, cfg.weights)
        return self._shifted(Pv, qv, d, h, zbar, cfg)

    def _put(self, name: str, *cols_vals) -> None:
        """The coefficients of the rows `name`, one column per nonzero of each row."""
        self._V[self.vals_of[name]] = np.column_stack(cols_vals).ravel()

    def _lu(self, name: str, lo, hi) -> None:
        """The bounds of the rows `name`."""
        sl = self.rows_of[name]
        self._l[sl] = lo
        self._u[sl] = hi

    def _rows_travel_time(self, h: np.ndarray) -> None:
        """Dt: t_{k+1} - t_k = h_k (z_k + z_{k+1})/2 (s)."""
        one = np.ones(self.N - 1)
        self._put("Dt", one, -one, -0.5 * h, -0.5 * h)
        self._lu("Dt", 0.0, 0.0)

    def _rows_accel(self, h: np.ndarray, zm: np.ndarray, k_ax: float, lim, ka_: float) -> None:
        """C3: -q - ax_max T(zm) <= 0 and -q - ax_min T(zm) >= 0, T = 3 zbar^2 zm - 2 zbar^3
        (the tangent of z^3 lies below it: an inner approximation of |ax| limits), rows
        divided by zbar_m^3 (m/s^2); ka_ the tightening of the band."""
        inv = 1.0 / h
        amax = lim.ax_max * ka_
        amin = lim.ax_min * ka_
        r3 = k_ax / zm ** 3
        c2 = 1.5 * zm ** 2
        self._put("C3a", (inv - amax * c2) * r3, (-inv - amax * c2) * r3)
        self._put("C3b", (inv - amin * c2) * r3, (-inv - amin * c2) * r3)
        self._lu("C3a", -INF, -2.0 * amax * k_ax)
        self._lu("C3b", -2.0 * amin * k_ax, INF)

    def _rows_heading(self, d: QPData, h: np.ndarray, zm: np.ndarray, k_hd: float,
                      lim) -> None:
        """C4 heading |p| <= tan(alpha)(1 + vL zm) and C5 lateral speed |p| <= vy_max zm, as
        one row per interval with zm frozen at zbar (the tighter of the two; the exact check
        re-evaluates both at the solution), in heading units."""
        inv = 1.0 / h
        bound = np.minimum(lim.tan_heading * (1.0 + d.vL * zm), lim.vy_max * zm)
        r4 = k_hd / (1.0 + d.vL * zm)
        self._put("C45", -inv * r4, inv * r4)
        self._lu("C45", -bound * r4, bound * r4)

    def _rows_lateral(self, h: np.ndarray, zbar: np.ndarray, k_ay: float, k_jy: float, cfg,
                      tight: dict) -> np.ndarray:
        """C6 lateral acceleration at the inner nodes, ay = d(p/z)/dt = p'/z^2 + p ax, with
        p = dY/ds at the node (the mean of its intervals) and ax = -z'/z^3 frozen at zbar;
        |ay| <= ay_max uses the tangent of z^2 at zbar, 2 zbar z - zbar^2 <= z^2, an inner
        approximation that loosens as the ego slows down (more lateral motion per metre).
        C7 lateral jerk, jy ~ p''/z^3 <= jy_max with the tangent of z^3 (as C3).
        Rows divided by zbar^2 (m/s^2) and zbar_m^3 (m/s^3); checked exactly (check.py).
        Returns the (tightened) lateral-acceleration limit (m/s^2)."""
        A, J = lateral_operators(h)
        zi = zbar[1:-1]
        ax_bar = -(zbar[2:] - zbar[:-2]) / (h[:-1] + h[1:]) / zi ** 3
        pa0, pa1 = -0.5 * ax_bar / h[:-1], 0.5 * ax_bar / h[1:]
        r6 = k_ay / zi ** 2
        ay_lim = cfg.limits.ay_max * cfg.solve.lat_tighten * tight.get("ay", 1.0)
        cY = (A[:, 0] * r6 + pa0 * k_ay, A[:, 1] * r6 - (pa0 + pa1) * k_ay,
              A[:, 2] * r6 + pa1 * k_ay)
        cz = 2.0 * ay_lim * zi * r6                  #  ay_row <= ay_lim (2 zbar z - zbar^2)/zbar^2
        self._put("C6a", *cY, -cz)
        self._put("C6b", *cY, cz)
        self._lu("C6a", -INF, -ay_lim * k_ay)
        self._lu("C6b", ay_lim * k_ay, INF)
        zj = 0.5 * (zbar[1:-2] + zbar[2:-1])
        r7 = k_jy / zj ** 3
        jy_lim = cfg.limits.jy_max * cfg.solve.lat_tighten * tight.get("jy", 1.0)
        cJ = tuple(J[:, i] * r7 for i in range(4))
        cz7 = 1.5 * jy_lim * zj ** 2 * r7            # tangent 3 zbar^2 zm - 2 zbar^3, zm = (z1+z2)/2
        self._put("C7a", *cJ, -cz7, -cz7)
        self._put("C7b", *cJ, cz7, cz7)
        self._lu("C7a", -INF, -2.0 * jy_lim * k_jy)
        self._lu("C7b", 2.0 * jy_lim * k_jy, INF)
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
        a1 = float(np.atleast_1d(ay_lim)[0])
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
        N = self.N
        for r in range(self.R):
            c = d.ramp_c[r]
            rn = 1.0 / np.sqrt(1.0 + c * c)
            self._put(f"R{r}", np.full(N, rn), np.full(N, c * rn if c != 0.0 else 1e-12))
            self._lu(f"R{r}", -INF, d.ramp_d[r] * rn)

    def _rows_occupancy(self, d: QPData, h: np.ndarray) -> None:
        """Occ: the travel time over the left-lane window is at most T (s), scaled by T."""
        assert d.occ is not None           # the Occ row exists only with an occupancy bound
        ka, kb, T = d.occ
        w = np.zeros(self.N)
        hk = h[ka:kb]
        w[ka:kb] += 0.5 * hk
        w[ka + 1:kb + 1] += 0.5 * hk
        self._V[self.vals_of["Occ"]] = w / max(T, 1.0)
        self._lu("Occ", -INF, T / max(T, 1.0))

    def _rows_boxes(self, d: QPData, h: np.ndarray, zbar: np.ndarray) -> None:
        """BY, Bz, Bt: the corridor, the speed band and the time bounds, with the fixed initial
        and terminal samples; Y in lane widths (Y_end = w/2), z relative to zbar."""
        N, V = self.N, self._V
        sy = 0.5 / d.Y_end
        sz = 1.0 / zbar
        V[self.vals_of["BY"]] = sy
        V[self.vals_of["Bz"]] = sz
        V[self.vals_of["Bt"]] = 1.0
        ymin, ymax = d.ymin.copy(), d.ymax.copy()
        Y1 = d.Y0 + h[0] * d.p0
        ymin[0] = ymax[0] = d.Y0
        ymin[1] = ymax[1] = Y1
        ymin[-2:] = ymax[-2:] = d.Y_end
        self._lu("BY", ymin * sy, ymax * sy)
        zl = np.array(d.z_lo, float, copy=True)
        zh = np.full(N, d.z_hi)
        z1 = min(max(d.z0 + h[0] * d.q0, zl[1]), d.z_hi)
        zl[0] = zh[0] = d.z0
        zl[1] = zh[1] = z1
        self._lu("Bz", zl * sz, zh * sz)
        if self.has_tb:
            tl, th = d.t_lo.copy(), d.t_hi.copy()
            tl[0] = th[0] = 0.0
            self._lu("Bt", tl, th)
        else:
            self._lu("Bt", 0.0, 0.0)

    def _cost(self, d: QPData, h: np.ndarray, zbar: np.ndarray, zm: np.ndarray,
              wt) -> tuple[np.ndarray, np.ndarray]:
        """(P values, q): the authors' terms integrated over s (trapezoid node weights), scaled
        by 1/Scost; speed terms mapped to z with vbar = 1/zbar (docs/planner.md "Cost")."""
        N = self.N
        f = 1.0 / d.s_cost
        wn = np.zeros(N)
        wn[:-1] += 0.5 * h
        wn[1:] += 0.5 * h
        hm = 0.5 * (h[:-1] + h[1:])
        pY = self._PY
        if pY is None or not (np.array_equal(pY[0], d.s) and np.array_equal(pY[1], d.wy)
                              and pY[3] == d.s_cost):
            vals = 2 * f * banded_hessian(wn * d.wy, h, wt.w_dy * h, wt.w_ddy * hm)
            self._PY = pY = (d.s.copy(), d.wy.copy(), vals, d.s_cost)
        vb4 = zbar ** -4
        Wz = wt.w_v * vb4
        pZ = banded_hessian(wn * Wz, h, wt.w_dv * zm ** -4 * h, wt.w_ddv * vb4[1:-1] * hm)
        Pv = self._Pv
        nY = len(pY[2])
        Pv[:nY] = pY[2]
        Pv[nY:] = 2 * f * pZ
        qv = np.concatenate([-2 * f * wn * d.wy * d.yref, -2 * f * wn * Wz * d.zref, np.zeros(N)])
        return Pv, qv

    def _shifted(self, Pv: np.ndarray, qv: np.ndarray, d: QPData, h: np.ndarray,
                 zbar: np.ndarray, cfg):
        """(Px, q, Ax, l, u) in the solver's variables, with every inequality tightened."""
        N, l, u = self.N, self._l, self._u
        Px, Ax = Pv[self.P_perm], self._V[self.A_perm]
        lo, hi = l.copy(), u.copy()
        # every inequality row is tightened by the solver's tolerance in its own units, so that
        # a solution within tolerance honours the constraint itself (docs/planner.md "Solving")
        eps = solver_slack(cfg)
        ineq = lo < hi
        lo = np.where(ineq & np.isfinite(lo), lo + eps, lo)
        hi = np.where(ineq & np.isfinite(hi), hi - eps, hi)
        bad = lo > hi                                # a band narrower than 2 eps: its middle
        if bad.any():
            mid = 0.5 * (l[bad] + u[bad])
            lo[bad], hi[bad] = mid, mid
        # the solver's variables are the deviations x - o from o = [Y_end, zbar, tbar] (the
        # own-lane centre, the linearisation point and its travel time): an exact change of
        # variables that keeps the row values A(x - o) of order one, so that OSQP's relative
        # tolerance (eps_rel times the largest row value) stays within solver_slack
        tbar = np.concatenate([[0.0], np.cumsum(0.5 * h * (zbar[:-1] + zbar[1:]))])
        o = np.concatenate([np.full(N, d.Y_end), zbar, tbar])
        self.shift = o
        A = sp.csc_matrix((Ax, self.A.indices, self.A.indptr), shape=self.A.shape)
        Pu = sp.csc_matrix((Px, self.P.indices, self.P.indptr), shape=self.P.shape)
        Ao = A @ o
        Po = Pu @ o + Pu.T @ o - Pu.diagonal() * o
        return Px, qv + Po, Ax, lo - Ao, hi - Ao

    def unpack(self, x: np.ndarray):
        """(Y, z, t) of a solution of the last assembled problem."""
        N = self.N
        xp = x + self.shift
        return xp[:N], xp[N:2 * N], xp[2 * N:]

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


def _csc_with_perm(rows: np.ndarray, cols: np.ndarray, shape) -> tuple[sp.csc_matrix, np.ndarray]:
    """CSC matrix of the pattern and the permutation from entry order to CSC data order."""
    M = sp.coo_matrix((np.arange(1, len(rows) + 1, dtype=float), (rows, cols)), shape=shape).tocsc()
    M.sort_indices()
    if M.nnz != len(rows):
        raise ValueError("duplicate entries in the QP pattern")
    return M, M.data.astype(np.int64) - 1


def objective(P: sp.csc_matrix, q: np.ndarray, x: np.ndarray) -> float:
    """1/2 x'Px + q'x with P upper triangular."""
    Px = P @ x + P.T @ x - P.diagonal() * x
    return float(0.5 * x @ Px + q @ x)
