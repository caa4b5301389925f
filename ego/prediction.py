"""Predicted motion of the surrounding vehicles (docs/planner.md "Prediction").

The QP plans against a constant-speed prediction (its constraints must stay linear in time).
Plans are verified, and tracked plans watched every step, against a prediction that also uses
each vehicle's measured acceleration: the acceleration is extrapolated for a limited time
(`accel_time`), the speed then held; a braking vehicle stops and never reverses.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .lanes import half_extents
from .types import TrafficSnapshot


@dataclass(frozen=True, slots=True)
class Prediction:
    """Vehicles at time t0: centre x, y, velocity vx and acceleration ax along +x (m, m/s,
    m/s^2; ax is the measured acceleration projected on x), footprint half extents."""

    t0: float
    ids: tuple
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    ax: np.ndarray
    half_x: np.ndarray
    half_y: np.ndarray
    length: np.ndarray
    accel_time: float
    # (x, vx, ax) as lists of Python floats and the set of ids, made on the first `floats_at`
    _floats: tuple | None = field(default=None, repr=False, compare=False)

    def __len__(self) -> int:
        return len(self.ids)

    def known(self) -> frozenset:
        """The ids of the predicted vehicles."""
        return self._lists()[3]

    def _lists(self) -> tuple:
        if self._floats is None:
            object.__setattr__(self, "_floats", (self.x.tolist(), self.vx.tolist(),
                                                 self.ax.tolist(), frozenset(self.ids)))
        return self._floats  # type: ignore[return-value]

    def floats_at(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """(x, vx, ax) of every vehicle at the one time t, as lists of Python floats: the
        per-step path of `state_at` (the replan triggers watch one or two vehicles every step,
        where numpy's per-call cost is most of the work). The same float operations in the
        same order as `state_at`, so the same numbers to the bit (tests/ego/test_safety.py);
        ax is the measured acceleration the prediction holds (not its value at t)."""
        xs, vs, accs, _ = self._lists()
        tau = t - self.t0
        if tau < 0.0:
            tau = 0.0
        t_acc = tau if tau < self.accel_time else self.accel_time
        px, pv = [], []
        for x0, v0, a in zip(xs, vs, accs, strict=True):
            # the acceleration acts until accel_time, or until the vehicle stops (no reversing)
            ta = t_acc
            if v0 * a < 0.0:
                t_stop = -v0 / a
                if t_stop < ta:
                    ta = t_stop
            v_end = v0 + a * ta
            px.append(x0 + v0 * ta + 0.5 * a * (ta * ta) + v_end * (tau - ta))
            pv.append(v_end)
        return px, pv, accs

    def state_at(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(x, vx) of every vehicle at time(s) t; shape (len(t), n) for an array t."""
        tau = np.asarray(t, float) - self.t0
        scalar = tau.ndim == 0
        tau = np.maximum(tau.reshape(-1, 1), 0.0)
        v0, a = self.vx, self.ax
        # the acceleration acts until accel_time, or until the vehicle stops (no reversing):
        # -v0/a where the two have opposite signs (the same float division per vehicle)
        _, vs, accs, _ = self._lists()
        t_stop = np.array([-v / b if v * b < 0.0 else np.inf for v, b in zip(vs, accs, strict=True)])
        ta = np.minimum(np.minimum(tau, self.accel_time), t_stop)
        v_end = v0 + a * ta
        x = self.x + v0 * ta + 0.5 * a * ta ** 2 + v_end * (tau - ta)
        if scalar:
            return x[0], v_end[0]
        return x, v_end


def predict(traffic: TrafficSnapshot, idx, accel_time: float, t0: float | None = None) -> Prediction:
    """The prediction of the snapshot's vehicles `idx` (indices), starting at the snapshot time
    (or at t0, each vehicle moved there at its current speed)."""
    idx = np.asarray(idx, dtype=int)
    xa, ya, vxa, psia, La, Wa = traffic.arrays()     # the snapshot's columns, made once
    psi, L = psia[idx], La[idx]
    hx, hy = np.empty(len(idx)), np.empty(len(idx))
    for k, (p, ln, wd) in enumerate(zip(psi.tolist(), L.tolist(), Wa[idx].tolist(), strict=True)):
        hx[k], hy[k] = half_extents(p, ln, wd)
    vx = vxa[idx]
    acc = np.zeros(len(idx)) if traffic.ax is None else np.asarray(traffic.ax, float)[idx] * np.cos(psi)
    x = xa[idx]
    t_snap = float(traffic.t)
    if t0 is not None and t0 != t_snap:
        x = x + vx * (t0 - t_snap)
        t_snap = float(t0)
    ids = traffic.ids
    return Prediction(t_snap, tuple(ids[i] for i in idx.tolist()), x, ya[idx], vx, acc, hx, hy,
                      L, float(accel_time))
