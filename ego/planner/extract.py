"""QP solution -> node values -> Trajectory on a uniform absolute-time grid (docs/planner.md
"Output").

Node values from the decision variables (planner frame, s-grid):
  t_k   exact travel time of the piecewise-linear z, t_{k+1} = t_k + h_k (z_k + z_{k+1})/2
        (not the solver's t, whose equality rows hold only to its tolerance)
  X_k = X_E(0) + s_k + vL t_k,  vx_k = vL + 1/z_k,  y_k = Y_k - w
  vy_k = p/z_k with p the slope dY/ds at the node (node_slope)
  ax_k = -q/z_k^3 with q the slope dz/ds at the node
The trajectory interpolates them linearly in time; after the horizon a lane-keeping tail holds
y = -w/2 and the final speed.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ego.types import Trajectory

from .kernels import interp
from .operators import grid_terms


@dataclass(frozen=True, slots=True)
class Nodes:
    t: np.ndarray     # s, relative to the plan time
    x: np.ndarray | None   # m, road frame (None: not made, see nodes)
    y: np.ndarray
    vx: np.ndarray    # m/s
    vy: np.ndarray
    ax: np.ndarray    # m/s^2


def travel_time(s: np.ndarray, z: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """t_k = sum over the intervals before node k of h/2 (z_j + z_{j+1}) (s), the trapezoid
    integral of the lethargy z = 1/(vx - vL) along s (docs/planner.md "The QP"); into `out`
    (length N) if given."""
    if out is None:
        out = np.empty(len(z))
    out[0] = 0.0
    (grid_terms(s).half * (z[:-1] + z[1:])).cumsum(out=out[1:])
    return out


def node_slope(per_interval: np.ndarray, h: np.ndarray, hsum: np.ndarray | None = None) -> np.ndarray:
    """Slope at the nodes from the slopes of the intervals around them: the derivative of the
    quadratic through three nodes, (h_k m_{k-1} + h_{k-1} m_k) / (h_{k-1} + h_k), which is the
    plain mean on a uniform grid and stays smooth where the grid coarsens. Several rows of
    slopes at once along the last axis; hsum: h_{k-1} + h_k if at hand."""
    m = per_interval
    out = np.empty(m.shape[:-1] + (m.shape[-1] + 1,))
    out[..., 0], out[..., -1] = m[..., 0], m[..., -1]
    h0, h1 = h[:-1], h[1:]
    out[..., 1:-1] = (h1 * m[..., :-1] + h0 * m[..., 1:]) / (h0 + h1 if hsum is None else hsum)
    return out


def nodes(s: np.ndarray, Y: np.ndarray, z: np.ndarray, x0: float | None, vL: float,
          lane_width: float, Yz: np.ndarray | None = None) -> Nodes:
    """Yz: [Y, z] as one (2, N) array if at hand (a solution's leading part). x0 None: no x
    (the nodes are checked, then moved to the ego's position: `moved`)."""
    g = grid_terms(s)
    t = travel_time(s, z)
    if Yz is None:
        Yz = np.stack([Y, z])                     # both slopes at once
    p, q = node_slope((Yz[:, 1:] - Yz[:, :-1]) / g.h, g.h, g.hsum)
    x = None if x0 is None else x0 + s + vL * t
    return Nodes(t, x, Y - lane_width, vL + 1.0 / z, p / z, -q / z ** 3)


def moved(n: Nodes, s: np.ndarray, x0: float, vL: float) -> Nodes:
    """The nodes `n` of a plan starting at X_E(0) = x0 (only x depends on it): what
    nodes(s, Y, z, x0, vL, w) gives for the Y and z `n` was made of."""
    return Nodes(n.t, x0 + s + vL * n.t, n.y, n.vx, n.vy, n.ax)


def trajectory(n: Nodes, t_abs: float, lane_width: float, dt: float, tail_time: float) -> Trajectory:
    T = float(n.t[-1])
    m = int(math.floor(T / dt + 1e-9)) + 1
    nt = max(1, int(round(tail_time / dt)))
    out = np.empty((6, m + nt))          # t, x, y, vx, vy, ax: the grid, then the tail
    tg, tt, tg_tt = _sample_times(m, nt, dt)
    np.add(t_abs, tg, out=out[0, :m])
    np.add(t_abs, tt, out=out[0, m:])
    for row, values in enumerate((n.x, n.y, n.vx, n.vy, n.ax), 1):
        out[row, :m] = interp(tg, n.t, values)
    v_end = out[3, m - 1]
    np.add(out[1, m - 1], v_end * tg_tt, out=out[1, m:])
    out[2, m:] = -0.5 * lane_width
    out[3, m:] = v_end
    out[4:, m:] = 0.0
    return Trajectory(*out)


@functools.lru_cache(maxsize=64)
def _sample_times(m: int, nt: int, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The relative sample times of a trajectory of m grid and nt tail samples, and the tail's
    times from the last grid sample (read-only, shared: a plan's length repeats)."""
    tg = np.arange(m) * dt
    tt = tg[-1] + dt * np.arange(1, nt + 1)
    tg_tt = tt - tg[-1]
    for a in (tg, tt, tg_tt):
        a.flags.writeable = False
    return tg, tt, tg_tt
