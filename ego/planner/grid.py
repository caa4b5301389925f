"""The s-grid of the QP (docs/planner.md "Grid").

In the s-domain the time step of an interval is h_k z_k = h_k / (vx - vL): a grid uniform in s
is fine where the ego is fast relative to the leader and coarse in time where it is slow. The
nodes are therefore placed at equal steps of the *nominal* travel time: the ego's relative
speed going from its present value towards vref - vL at half the acceleration limit. The first
`fine_intervals` intervals cover `fine_time` seconds (the part the ego drives before the next
replan, where the reference must be smooth), the others the rest of the horizon up to S. The
number of nodes is the same for every plan (one QP size, one solver set-up).
"""
from __future__ import annotations

import functools
import math

import numpy as np

MIN_STEP = 0.05          # m, smallest interval


def _nominal_s(tau: np.ndarray, dv0: float, dv1: float, a: float) -> np.ndarray:
    """Distance covered after time tau at a relative speed going from dv0 to dv1 at |a|."""
    if abs(dv1 - dv0) < 1e-9 or a <= 0:
        return dv0 * tau
    sgn = 1.0 if dv1 > dv0 else -1.0
    ta = abs(dv1 - dv0) / a
    tr = np.minimum(tau, ta)
    ramp = dv0 * tr + 0.5 * sgn * a * tr ** 2
    return ramp + dv1 * np.maximum(tau - ta, 0.0)


def _nominal_time(S: float, dv0: float, dv1: float, a: float) -> float:
    """Inverse of _nominal_s: the time at which the distance S is reached."""
    if abs(dv1 - dv0) < 1e-9 or a <= 0:
        return S / dv0
    sgn = 1.0 if dv1 > dv0 else -1.0
    ta = abs(dv1 - dv0) / a
    sa = dv0 * ta + 0.5 * sgn * a * ta * ta
    if S >= sa:
        return ta + (S - sa) / dv1
    disc = dv0 * dv0 + 2.0 * sgn * a * S
    return (-dv0 + math.sqrt(max(disc, 0.0))) / (sgn * a)


def nominal_speed(s: float | np.ndarray, dv0: float, dv_ref: float, cfg):
    """The nominal relative speed (m/s) at s (m): from dv0 towards dv_ref at half the
    acceleration (or braking) limit."""
    lim = cfg.limits
    dv0 = max(dv0, lim.eps_speed)
    dv1 = max(dv_ref, lim.eps_speed)
    if isinstance(s, float) and s >= 0.0:
        # one distance (the orders ask for many): the same operations on floats
        if dv1 >= dv0:
            return min(math.sqrt(dv0 ** 2 + lim.ax_max * s), dv1)
        return max(math.sqrt(max(dv0 ** 2 + lim.ax_min * s, 0.0)), dv1)
    if dv1 >= dv0:
        return np.minimum(np.sqrt(dv0 ** 2 + lim.ax_max * np.asarray(s, float)), dv1)
    return np.maximum(np.sqrt(np.maximum(dv0 ** 2 + lim.ax_min * np.asarray(s, float), 0.0)), dv1)


def s_grid(S: float, dv0: float, dv_ref: float, cfg) -> np.ndarray:
    """Nodes 0 = s_0 < ... < s_{N-1} = S (m), N = cfg.grid.intervals + 1. dv0: the ego's present
    relative speed (m/s), dv_ref = vref - vL."""
    dv0 = max(dv0, cfg.limits.eps_speed)
    dv1 = max(dv_ref, cfg.limits.eps_speed)
    a = 0.5 * (cfg.limits.ax_max if dv1 > dv0 else -cfg.limits.ax_min)
    n_f, n = cfg.grid.fine_intervals, cfg.grid.intervals
    T = max(_nominal_time(S, dv0, dv1, a), cfg.grid.fine_time * (n + 1) / n_f)
    fine, floor, steps = _fixed_parts(cfg.grid.fine_time, n_f, n)
    tau = np.empty(n + 1)
    tau[:n_f + 1] = fine
    _linspace_tail(cfg.grid.fine_time, T, steps, tau[n_f + 1:])
    s = _nominal_s(tau, dv0, dv1, a)
    s = np.maximum.accumulate(np.maximum(s, floor))
    h = np.maximum(s[1:] - s[:-1], MIN_STEP)
    s = np.empty(n + 1)
    s[0] = 0.0
    h.cumsum(out=s[1:])
    if s[-1] > S:
        return s * (S / s[-1])
    s[-1] = max(S, s[-2] + MIN_STEP)
    return s


@functools.lru_cache(maxsize=8)
def _fixed_parts(fine_time: float, n_f: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What s_grid's nodes take from the settings alone: the times of the fine part, the
    smallest node positions and the step numbers 1 .. n - n_f of the coarse part (read-only,
    shared)."""
    fine = np.linspace(0.0, fine_time, n_f + 1)
    floor = MIN_STEP * np.arange(n + 1)
    steps = np.arange(0, n - n_f + 1, dtype=float)[1:]
    fine.flags.writeable = floor.flags.writeable = steps.flags.writeable = False
    return fine, floor, steps


def _linspace_tail(start: float, stop: float, steps: np.ndarray, out: np.ndarray) -> None:
    """np.linspace(start, stop, len(steps) + 1)[1:] into `out`, with linspace's own operations
    (the step numbers times (stop - start) / intervals, plus start, the end point set to stop)
    without its argument handling."""
    step = (stop - start) / len(steps)
    if step == 0:                         # linspace's special case for a zero step
        out[:] = np.linspace(start, stop, len(steps) + 1)[1:]
        return
    np.multiply(steps, step, out=out)
    out += start
    out[-1] = stop


def node_index(s: np.ndarray, x: float) -> int:
    """Index of the first node at or after x (clipped to the grid)."""
    return min(max(int(s.searchsorted(x - 1e-9)), 0), len(s) - 1)
