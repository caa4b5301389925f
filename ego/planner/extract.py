"""QP solution -> Trajectory on a uniform absolute-time grid (planner.md §2.7)."""
from __future__ import annotations

import numpy as np

from ego.types import Trajectory


def extract(s: np.ndarray, Y: np.ndarray, z: np.ndarray, p: np.ndarray, q: np.ndarray,
            t_abs: float, x0: float, vL: float, lane_width: float, dt: float,
            tail_time: float) -> Trajectory:
    """Trajectory in the road frame (y = Y - w), absolute time, inertial vx, vy, ax.

    Node values: X_k = X_E(0) + s_k + vL t_k, vx = vL + 1/z, vy = p/z, ax = -q/z^3 (p, q are
    per interval; the node takes the mean of its two intervals). After the horizon end a
    lane-keeping tail holds y = -w/2 and the final speed for tail_time seconds.
    """
    # exact time of the piecewise-linear lethargy (planner.md §2.7), not the solver's t, whose
    # equality rows hold only to the solver tolerance
    ds = s[1] - s[0]
    t = np.concatenate([[0.0], np.cumsum(0.5 * ds * (z[:-1] + z[1:]))])
    X = x0 + s + vL * t
    vx = vL + 1.0 / z
    pn = np.empty_like(z)
    pn[0], pn[-1] = p[0], p[-1]
    pn[1:-1] = 0.5 * (p[:-1] + p[1:])
    qn = np.empty_like(z)
    qn[0], qn[-1] = q[0], q[-1]
    qn[1:-1] = 0.5 * (q[:-1] + q[1:])
    vy = pn / z
    ax = -qn / z ** 3
    T = t[-1]
    n = int(np.floor(T / dt)) + 1
    tg = np.arange(n) * dt
    xg = np.interp(tg, t, X)
    yg = np.interp(tg, t, Y) - lane_width
    vxg = np.interp(tg, t, vx)
    vyg = np.interp(tg, t, vy)
    axg = np.interp(tg, t, ax)
    # lane-keeping tail (after the horizon end): y = -w/2, constant speed
    nt = max(1, int(round(tail_time / dt)))
    tt = tg[-1] + dt * np.arange(1, nt + 1)
    v_end = vxg[-1]
    xt = xg[-1] + v_end * (tt - tg[-1])
    return Trajectory(
        t=t_abs + np.concatenate([tg, tt]),
        x=np.concatenate([xg, xt]),
        y=np.concatenate([yg, np.full(nt, -0.5 * lane_width)]),
        vx=np.concatenate([vxg, np.full(nt, v_end)]),
        vy=np.concatenate([vyg, np.zeros(nt)]),
        ax=np.concatenate([axg, np.zeros(nt)]),
    )
