"""Exact check of a QP solution against every constraint of its problem (docs/planner.md
"Solving": accepted plans honour every limit, whatever the solver's tolerance semantics).

The QP is solved to a tolerance and linearised (C3, C6, C7 at zbar); this check evaluates the
true quantities on the node values the trajectory is made of (extract.nodes) and on the exact
travel time, against the untightened limits plus the stated physical tolerances
(tol_accel m/s^2, tol_pos m, tol_rel on speeds and heading). The first interval is the measured
state's own continuation (its rows are free in the QP) and is not checked for input limits.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .extract import Nodes
from .kernels import interp
from .operators import grid_terms
from .qp import INF, QPData


@dataclass(frozen=True, slots=True)
class CheckResult:
    ok: bool
    worst: str = ""        # the worst violation, e.g. "ay 2.31 m/s2 > 2.00"
    kind: str = ""         # "accel" | "lateral" | "speed" | "corridor" | "ramp" | "time" |
                           # "occupancy_row" (the Occ row's node times) | "occupancy" (the
                           # true stay, lane-line crossings between nodes)
    ratios: dict | None = None   # value / limit of ax (per interval), ay (per interval of the
                                 # node speeds) and jy (per inner node), for the repair passes
    stay_excess: float = 0.0     # s, the true stay in the left lane beyond its limit


def check_solution(d: QPData, Y: np.ndarray, z: np.ndarray, n: Nodes, cfg, v_max: float,
                   has_tb: bool | None = None) -> CheckResult:
    """has_tb: whether t_lo or t_hi has a finite bound (the QP key's third entry) if known."""
    h = grid_terms(d.s).h
    if has_tb is None:
        has_tb = bool(np.isfinite(d.t_lo).any() or np.isfinite(d.t_hi).any())
    dt = n.t[1:] - n.t[:-1]
    if not (np.isfinite(Y).all() and np.isfinite(z).all() and (z > 0).all() and (dt > 0).all()):
        return CheckResult(False, "non-finite or non-positive lethargy", "speed")
    ta, tr = cfg.verify.tol_accel, cfg.verify.tol_rel
    bad: list[tuple[float, str, str]] = []        # (relative excess, description, kind)

    def over_at(v, limit: float, tol: float, what: str, unit: str, kind: str):
        """One value against its limit: its relative excess noted if beyond the tolerance."""
        if v > limit + tol:
            bad.append(((v - limit) / max(abs(limit), 1e-9), f"{what} {v:.3f} {unit} > {limit:.3f}",
                        kind))

    def over(values: np.ndarray, limit: float, tol: float, what: str, unit: str, kind: str):
        """The largest of `values` against the limit (over_at)."""
        if len(values):
            over_at(values[int(values.argmax())], limit, tol, what, unit, kind)

    lim = cfg.limits
    ax = (n.vx[1:] - n.vx[:-1]) / dt                      # exact mean acceleration of each interval
    ax1 = ax[1:]
    over(ax1, lim.ax_max, ta, "ax", "m/s2", "accel")
    if len(ax1):                          # over(-ax[1:], -ax_min, ...) without negating all
        over_at(-ax1[int(ax1.argmin())], -lim.ax_min, ta, "-ax", "m/s2", "accel")
    over(n.vx, v_max, tr * v_max, "vx", "m/s", "speed")
    # from the second interval on (the first is the measured state's): the same quotients
    p = np.abs((Y[2:] - Y[1:-1]) / h[1:])
    zmin = np.minimum(z[1:-1], z[2:])
    over(p / zmin, lim.vy_max, tr * lim.vy_max, "|vy|", "m/s", "lateral")
    over(p / (1.0 + d.vL * zmin), lim.tan_heading, tr * lim.tan_heading, "|dY/dX|", "",
         "lateral")
    ay = (n.vy[1:] - n.vy[:-1]) / dt
    over(np.abs(ay[1:]), cfg.limits.ay_max, ta, "|ay|", "m/s2", "lateral")
    jy = (ay[1:] - ay[:-1]) / (0.5 * (dt[:-1] + dt[1:]))
    over(np.abs(jy[1:]), cfg.limits.jy_max, cfg.solve.row_tol[4], "|jy|", "m/s3", "lateral")
    # corridor and ramps with the exact travel time (fixed nodes as the QP fixes them)
    ymin, ymax = d.ymin.copy(), d.ymax.copy()
    ymin[:2] = ymax[:2] = Y[:2]
    ymin[-2:] = np.minimum(ymin[-2:], d.Y_end)
    ymax[-2:] = np.maximum(ymax[-2:], d.Y_end)
    tp = cfg.verify.tol_pos
    over(ymin - Y, 0.0, tp, "below ymin by", "m", "corridor")
    over(Y - ymax, 0.0, tp, "above ymax by", "m", "corridor")
    for c, dr in zip(d.ramp_c, d.ramp_d, strict=True):
        fin = np.isfinite(dr)
        if fin.any():
            over((Y + c * n.t - dr)[fin] / np.sqrt(1.0 + c * c), 0.0, tp, "ramp violated by", "m", "ramp")
    if has_tb:                            # else no finite time bound: nothing to compare
        over((d.t_lo - n.t)[np.isfinite(d.t_lo)], 0.0, 0.01, "early by", "s", "time")
        over((n.t - d.t_hi)[np.isfinite(d.t_hi)], 0.0, 0.01, "late by", "s", "time")
    stay_excess = 0.0
    if d.occ is not None:
        ka, kb, T = d.occ
        over_at(float(n.t[kb] - n.t[ka]), T, 0.01, "time in the left lane", "s", "occupancy_row")
        # the true stay: the footprint crosses the lane line between nodes (linear in time,
        # as the trajectory is)
        stay = left_stay(n.t, Y, d.y_left)
        limit = T if d.stay_limit == INF else d.stay_limit
        if stay > limit + 0.01:
            stay_excess = stay - limit
            bad.append((stay_excess / limit, f"{stay:.2f} s in the left lane > {limit:.2f}",
                        "occupancy"))
    if not bad:
        return CheckResult(True)
    _, what, kind = max(bad)
    ax_r = np.maximum(ax / cfg.limits.ax_max, ax / cfg.limits.ax_min)
    ax_r[0] = 0.0
    ay_r = np.abs(ay) / cfg.limits.ay_max
    ay_r[0] = 0.0
    jy_r = np.abs(jy) / cfg.limits.jy_max
    jy_r[:1] = 0.0
    return CheckResult(False, what, kind, {"ax": ax_r, "ay": ay_r, "jy": jy_r}, stay_excess)


def left_stay(t: np.ndarray, Y: np.ndarray, y_left: float) -> float:
    """Longest continuous time (s) with Y above y_left, Y linear in time between the nodes."""
    above = Y > y_left
    if not above.any():
        return 0.0
    edges = (above[1:] != above[:-1]).nonzero()[0] + 1       # where a run starts or ends
    if above[0]:
        edges = np.concatenate(([0], edges))
    if above[-1]:
        edges = np.concatenate((edges, [len(above)]))
    best = 0.0
    for i, j in zip(edges[0::2], edges[1::2] - 1, strict=True):      # runs of nodes i..j above
        start = t[i] if i == 0 else interp(y_left, [Y[i - 1], Y[i]], [t[i - 1], t[i]])
        end = t[j] if j == len(t) - 1 else interp(y_left, [Y[j + 1], Y[j]], [t[j + 1], t[j]])
        best = max(best, float(end - start))
    return best


def tightened(tight: dict | None, ratios: dict, n_nodes: int) -> dict:
    """Row scales for a repair pass: where a limit was exceeded by the ratio r, that row's
    band (and its neighbours', for the lateral rows) shrinks by 0.97 / r."""
    out = {k: np.array(v, float) for k, v in (tight or {}).items()}
    sizes = {"ax": n_nodes - 1, "ay": n_nodes - 2, "jy": n_nodes - 3}
    for k, n in sizes.items():
        cur = out.get(k, np.ones(n))
        if np.ndim(cur) == 0:
            cur = np.full(n, float(cur))
        r = ratios[k]
        f = np.minimum(1.0, 0.97 / np.maximum(r, 1e-9))
        if k == "ax":
            scale = f
        else:        # interval/node i of the check touches rows i - 1 and i of the QP
            scale = np.ones(n)
            scale[:len(f) - 1] = np.minimum(scale[:len(f) - 1], f[1:])
            m = min(n, len(f))
            scale[:m] = np.minimum(scale[:m], f[:m])
        out[k] = cur * scale[:n]
    return out
