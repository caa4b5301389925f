"""The lethargy QP (planner.md §2.1-2.4) in OSQP form  min 1/2 x'Px + q'x,  l <= Ax <= u.

planner.md's decision vector is [Y, z, t, p, q] with the dynamics Y_{k+1} = Y_k + ds p_k and
z_{k+1} = z_k + ds q_k. Those two equalities are eliminated here (p_k = (Y_{k+1} - Y_k)/ds,
q_k = (z_{k+1} - z_k)/ds), which is the same QP with a 33 % smaller KKT system:

    x = [Y(N), z(N), t(N)]      Y m (planner frame), z = 1/(vx - vL) s/m, t s

p_0, q_0 (measured derivatives) and p_{N-2} = 0 become fixed Y_1, z_1 and Y_{N-2} = Y_{N-1}.
The sparsity depends only on the key (N, R ramps, t bounds present, C6 rows present); it is
built once per key with index arrays mapping per-block values straight into CSC order, so a new
problem only fills numeric arrays (Px, Ax, q, l, u).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

INF = np.inf


@dataclass(slots=True)
class QPData:
    """The numbers of one problem (planner.md frame)."""

    ds: float
    vL: float            # m/s, leader speed = frame speed
    zref: float          # s/m, 1/(vref - vL)
    z_lo: float          # s/m, 1/(vmax - vL)   (C2)
    z_hi: float          # s/m, 1/eps           (C2)
    Y0: float
    z0: float
    p0: float            # dY/ds at s = 0 (measured vy * z0)
    q0: float            # dz/ds at s = 0 (-ax * z0^3)
    Y_end: float         # m, wl/2: back in own lane at the end (§2.2)
    ymin: np.ndarray
    ymax: np.ndarray
    yref: np.ndarray
    t_lo: np.ndarray
    t_hi: np.ndarray
    ramp_c: list
    ramp_d: list
    s_cost: float        # Scost = 10*dv_ref (§2.4)
    wy: np.ndarray | None = None   # per-node weight of (Y - yref)^2 (None: cfg.w_y everywhere)

    def key(self, lat_rows: bool) -> tuple:
        has_tb = bool(np.isfinite(self.t_lo).any() or np.isfinite(self.t_hi).any())
        return (len(self.ymin), len(self.ramp_c), has_tb, bool(lat_rows))


@dataclass(slots=True)
class Solution:
    Y: np.ndarray
    z: np.ndarray
    t: np.ndarray
    p: np.ndarray
    q: np.ndarray
    x: np.ndarray
    y: np.ndarray | None     # duals (warm start)
    obj: float
    iters: int
    status: str


class LethargyQP:
    """Sparsity structure and numeric assembly of the QP for one key."""

    def __init__(self, key: tuple, ds: float) -> None:
        N, R, has_tb, lat_rows = key
        self.ds = ds
        assert N >= 6
        self.key = key
        self.N, self.R, self.has_tb, self.lat_rows = N, R, has_tb, lat_rows
        self.n = 3 * N
        k1 = np.arange(N - 1)
        kN = np.arange(N)

        def Y(k): return k
        def z(k): return N + k
        def t(k): return 2 * N + k

        zz = np.stack([z(k1), z(k1 + 1)], 1)
        YYzz = np.stack([Y(k1), Y(k1 + 1), z(k1), z(k1 + 1)], 1)
        blocks = [
            ("Dt", np.stack([t(k1 + 1), t(k1), z(k1), z(k1 + 1)], 1)),  # trapezoid time (§2.2)
            ("BY", Y(kN)[:, None]),                                  # C1, Y_0, Y_1, Y_end
            ("Bz", z(kN)[:, None]),                                  # C2, z_0, z_1
            ("Bt", t(kN if has_tb else kN[:1])[:, None]),            # t_0 = 0 (+ next leader)
            ("C3a", zz), ("C3b", zz),                                # long. accel (tangent)
            ("C4a", YYzz), ("C4b", YYzz),                            # heading
            ("C5a", YYzz), ("C5b", YYzz),                            # lateral speed
        ]
        if lat_rows:                                                 # C6 (optional)
            k2 = np.arange(N - 2)
            blocks.append(("C6", np.stack([Y(k2), Y(k2 + 1), Y(k2 + 2)], 1)))
        for r in range(R):
            blocks.append((f"R{r}", np.stack([Y(kN), t(kN)], 1)))    # C7 ramps
        self.rows_of: dict[str, slice] = {}
        self.vals_of: dict[str, slice] = {}
        rows, cols = [], []
        r0 = v0 = 0
        for name, c in blocks:
            nr, ne = c.shape
            self.rows_of[name] = slice(r0, r0 + nr)
            self.vals_of[name] = slice(v0, v0 + nr * ne)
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
        self._PY = None          # constant Y block of P, per (ds, weights)

    # ------------------------------------------------------------------ numeric assembly
    def assemble(self, d: QPData, zbar: np.ndarray, cfg):
        """(Px, q, Ax, l, u) for linearisation point zbar (planner.md §2.3-2.5)."""
        N, ds = self.N, d.ds
        V, l, u = self._V, self._l, self._u
        zm = 0.5 * (zbar[:-1] + zbar[1:])            # interval midpoints of zbar
        one = np.ones(N - 1)
        inv = 1.0 / ds

        def put(name, *cols_vals):
            V[self.vals_of[name]] = np.column_stack(cols_vals).ravel()

        def lu(name, lo, hi):
            sl = self.rows_of[name]
            l[sl] = lo
            u[sl] = hi

        # Dt: t_{k+1} - t_k - ds/2 (z_k + z_{k+1}) = 0
        put("Dt", one, -one, -0.5 * ds * one, -0.5 * ds * one)
        lu("Dt", 0.0, 0.0)
        # Rows are scaled to physical units (m/s2, rad, m/s) and then so that OSQP's absolute
        # tolerance eps_abs equals cfg.row_tol of that unit (unscaled, z^3 ~ 1e-3 would make
        # eps_abs = 1e-3 a 30 % slack on C3; in m/s2 it would be needlessly tight).
        ea = cfg.osqp_eps_abs
        k_ax, k_hd, k_vy, k_ay = (ea / tol for tol in cfg.row_tol)
        sz = 1.0 / d.zref
        V[self.vals_of["BY"]] = 1.0
        V[self.vals_of["Bz"]] = sz
        V[self.vals_of["Bt"]] = 1.0
        # C3 with q_k = (z_{k+1} - z_k)/ds, T = 3 zbar^2 zm - 2 zbar^3 (tangent of z^3):
        #   -q - ax_max*T <= 0   and   -q - ax_min*T >= 0      (rows divided by zbar_m^3)
        amax = cfg.ax_max * cfg.accel_tighten
        amin = cfg.ax_min * cfg.accel_tighten
        r3 = k_ax / zm ** 3
        c2 = 1.5 * zm ** 2
        put("C3a", (inv - amax * c2) * r3, (-inv - amax * c2) * r3)
        put("C3b", (inv - amin * c2) * r3, (-inv - amin * c2) * r3)
        lu("C3a", -INF, -2.0 * amax * k_ax)
        lu("C3b", -2.0 * amin * k_ax, INF)
        # C4 |p| <= tan(alpha)(1 + vL zm)  (rows / (1 + vL zbar_m): heading units)
        # C5 |p| <= vy_max zm               (rows / zbar_m: m/s)
        ta = np.tan(np.radians(cfg.heading_max_deg))
        r4 = k_hd / (1.0 + d.vL * zm)
        h = 0.5 * ta * d.vL * r4
        put("C4a", -inv * r4, inv * r4, -h, -h)
        put("C4b", -inv * r4, inv * r4, h, h)
        lu("C4a", -INF, ta * r4)
        lu("C4b", -ta * r4, INF)
        r5 = k_vy / zm
        hv = 0.5 * cfg.vy_max * r5
        put("C5a", -inv * r5, inv * r5, -hv, -hv)
        put("C5b", -inv * r5, inv * r5, hv, hv)
        lu("C5a", -INF, 0.0)
        lu("C5b", 0.0, INF)
        # interval 0 is fixed by the (clipped) measured state: its rows are free
        for name in ("C3a", "C3b", "C4a", "C4b", "C5a", "C5b"):
            i = self.rows_of[name].start
            l[i], u[i] = -INF, INF
        if self.lat_rows:   # C6: |p_{k+1} - p_k| <= ds ay_max zbar^2   (rows / (ds zbar^2))
            r6 = k_ay * inv / (ds * zbar[:-2] ** 2)
            put("C6", r6, -2 * r6, r6)
            lu("C6", -cfg.ay_max * k_ay, cfg.ay_max * k_ay)
        for r in range(self.R):
            # C7 rows Y_k + c t_k <= d_k, scaled to unit norm: eps_abs then means a distance
            # to the row's half-space (about sqrt(1 + c^2) x eps_abs in Y), and OSQP needs
            # 2-3x fewer iterations than with the large t coefficients (bench)
            c = d.ramp_c[r]
            rn = 1.0 / np.sqrt(1.0 + c * c)
            put(f"R{r}", np.full(N, rn), np.full(N, c * rn if c != 0.0 else 1e-12))
            lu(f"R{r}", -INF, d.ramp_d[r] * rn)
        # boxes, with the fixed initial and terminal samples
        ymin, ymax = d.ymin.copy(), d.ymax.copy()
        Y1 = d.Y0 + ds * d.p0
        ymin[0] = ymax[0] = d.Y0
        ymin[1] = ymax[1] = Y1
        ymin[-2:] = ymax[-2:] = d.Y_end
        lu("BY", ymin, ymax)
        zl = np.full(N, d.z_lo)
        zh = np.full(N, d.z_hi)
        z1 = min(max(d.z0 + ds * d.q0, d.z_lo), d.z_hi)
        zl[0] = zh[0] = d.z0
        zl[1] = zh[1] = z1
        lu("Bz", zl * sz, zh * sz)
        if self.has_tb:
            tl, th = d.t_lo.copy(), d.t_hi.copy()
            tl[0] = th[0] = 0.0
            lu("Bt", tl, th)
        else:
            lu("Bt", 0.0, 0.0)

        # cost (planner.md §2.4): factor f = ds/Scost, z weights mapped with vbar = 1/zbar
        f = ds / d.s_cost
        wy = np.full(N, cfg.w_y) if d.wy is None else d.wy
        if (self._PY is None or self._PY[0] != (ds, d.s_cost)
                or not np.array_equal(self._PY[2], wy)):
            pY = _banded(wy, np.full(N - 1, cfg.w_dy / ds ** 2),
                         np.full(N - 2, cfg.w_ddy / ds ** 4))
            self._PY = ((ds, d.s_cost), 2 * f * pY, wy.copy())
        vb4 = zbar ** -4
        vbm4 = zm ** -4
        Wz = cfg.w_v * vb4
        pZ = _banded(Wz, cfg.w_dv * vbm4 / ds ** 2, cfg.w_ddv * vbm4[:-1] / ds ** 4)
        Pv = self._Pv
        nY = len(self._PY[1])
        Pv[:nY] = self._PY[1]
        Pv[nY:] = 2 * f * pZ
        qv = np.concatenate([-2 * f * wy * d.yref, -2 * f * Wz * d.zref, np.zeros(N)])
        return Pv[self.P_perm], qv, V[self.A_perm], l.copy(), u.copy()

    def unpack(self, x: np.ndarray, ds: float):
        N = self.N
        Y, z, t = x[:N], x[N:2 * N], x[2 * N:]
        return Y, z, t, np.diff(Y) / ds, np.diff(z) / ds

    def shift_duals(self, y: np.ndarray, m: int) -> np.ndarray:
        """Shift every per-node row block by m nodes (warm start after the ego moved on)."""
        out = np.zeros_like(y)
        for sl in self.rows_of.values():
            n = sl.stop - sl.start
            if n > 1 and 0 <= m < n:
                out[sl.start:sl.stop - m] = y[sl.start + m:sl.stop]
        return out


def _banded(w0, w1, w2):
    """Upper diagonals (0, +1, +2) of the Hessian of
    sum w0_k x_k^2 + sum w1_k (x_{k+1} - x_k)^2 + sum w2_k (x_{k+2} - 2 x_{k+1} + x_k)^2."""
    N = len(w0)
    d0 = w0.astype(float).copy()
    d0[:-1] += w1
    d0[1:] += w1
    d0[:-2] += w2
    d0[1:-1] += 4 * w2
    d0[2:] += w2
    d1 = -w1.astype(float).copy()
    d1[:-1] -= 2 * w2
    d1[1:] -= 2 * w2
    d2 = w2.astype(float).copy()
    assert len(d1) == N - 1 and len(d2) == N - 2
    return np.concatenate([d0, d1, d2])


def _csc_with_perm(rows: np.ndarray, cols: np.ndarray, shape) -> tuple[sp.csc_matrix, np.ndarray]:
    """CSC matrix of the pattern and the permutation from entry order to CSC data order."""
    M = sp.coo_matrix((np.arange(1, len(rows) + 1, dtype=float), (rows, cols)), shape=shape).tocsc()
    M.sort_indices()
    assert M.nnz == len(rows), "duplicate entries in the QP pattern"
    return M, M.data.astype(np.int64) - 1


def objective(P: sp.csc_matrix, q: np.ndarray, x: np.ndarray) -> float:
    """1/2 x'Px + q'x with P upper triangular."""
    Px = P @ x + P.T @ x - P.diagonal() * x
    return float(0.5 * x @ Px + q @ x)
