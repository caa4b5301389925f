"""The per-step code's fast paths give the same numbers, to the bit, as the plain forms they
replace (docs/cosim.md "Speed of a step"): the footprint geometry of the referee
(cosim/geometry.py), the replan triggers' prediction at one time (Prediction.floats_at against
the numpy state_at the planner uses) and the guard's reference clearance computed once per plan
(ego/safety.py ReferenceClearance). The plain forms are written out here as the oracle, on
random cases that hit every branch (overlaps, touching boxes, braking vehicles that stop,
times before the prediction and beyond its acceleration time, references that leave a band
and ones that never do)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim import geometry
from ego.prediction import predict
from ego.safety import ReferenceClearance
from ego.types import TrafficSnapshot, Trajectory


# ---- the plain forms (the code as it was before the fast paths) ----------------------------
def _corners(x, y, psi, length, width):
    c, s = math.cos(psi), math.sin(psi)
    hl, hw = 0.5 * length, 0.5 * width
    return [(x + c * dx - s * dy, y + s * dx + c * dy)
            for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))]


def _overlap(a, b):
    ca, cb = _corners(*a), _corners(*b)
    axes = []
    for psi in (a[2], b[2]):
        c, s = math.cos(psi), math.sin(psi)
        axes += [(c, s), (-s, c)]
    for ux, uy in axes:
        pa = [px * ux + py * uy for px, py in ca]
        pb = [px * ux + py * uy for px, py in cb]
        if max(pa) <= min(pb) or max(pb) <= min(pa):
            return False
    return True


def _point_segment(px, py, ax, ay, bx, by):
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    u = 0.0 if L2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L2))
    return math.hypot(px - ax - u * dx, py - ay - u * dy)


def _distance(a, b):
    if _overlap(a, b):
        return 0.0
    ca, cb = _corners(*a), _corners(*b)
    return min(_point_segment(px, py, *Q[i], *Q[(i + 1) % 4])
               for P, Q in ((ca, cb), (cb, ca)) for px, py in P for i in range(4))


def _clear_time(traj, t, length, width, horizon=6.0):
    def clear(y_lo, y_hi):
        i0, i1 = np.searchsorted(traj.t, [t, t + horizon])
        yy = traj.y[i0:i1]
        g = np.abs(np.arctan2(traj.vy[i0:i1], np.maximum(traj.vx[i0:i1], 1e-3)))
        hy = 0.5 * (length * np.sin(g) + width * np.cos(g))
        k = np.flatnonzero((yy - hy >= y_hi) | (yy + hy <= y_lo))
        return float(traj.t[i0 + k[0]] - t) if len(k) else math.inf
    return clear


# ---- the tests ---------------------------------------------------------------------------------
def _rect(rng, near):
    psi = rng.choice([0.0, math.pi, -math.pi, rng.normal(0.0, 0.3), rng.uniform(-math.pi, math.pi)])
    return (float(near[0] + rng.uniform(-8.0, 8.0)), float(near[1] + rng.uniform(-3.0, 3.0)),
            float(psi), float(rng.choice([0.0, 4.5, 12.0])), float(rng.choice([0.0, 1.8, 2.5])))


def test_footprint_geometry_is_the_plain_form_to_the_bit():
    rng = np.random.default_rng(11)
    overlaps = apart = 0
    for _ in range(4000):
        a = _rect(rng, (0.0, 0.0))
        b = _rect(rng, a[:2])
        if rng.random() < 0.1:          # touching axis-aligned boxes: the SAT's edge case
            b = (a[0] + 0.5 * (a[3] + b[3]), a[1], 0.0, b[3], b[4])
            a = (a[0], a[1], 0.0, a[3], a[4])
        assert geometry.overlap(a, b) is _overlap(a, b)
        d = geometry.distance(a, b)
        assert d == _distance(a, b) and type(d) is float
        assert geometry.corners(*a) == _corners(*a)
        overlaps += d == 0.0
        apart += d > 0.0
    assert overlaps > 500 and apart > 500


def test_prediction_at_one_time_is_the_numpy_prediction_to_the_bit():
    rng = np.random.default_rng(12)
    n = 40
    for k in range(200):
        speed = rng.uniform(0.0, 30.0, n)
        psi = np.where(rng.random(n) < 0.5, 0.0, math.pi) + rng.normal(0.0, 0.05, n) * (rng.random(n) < 0.2)
        vx = speed * np.cos(psi)
        ax = rng.normal(0.0, 3.0, n) * (rng.random(n) < 0.8)
        tr = TrafficSnapshot(10.0, tuple(f"v{i}" for i in range(n)), rng.uniform(0, 3000, n),
                             rng.normal(0.0, 2.0, n), vx, psi, np.full(n, 4.5), np.full(n, 1.8), ax)
        pred = predict(tr, range(n) if k % 2 else rng.permutation(n)[:3], accel_time=2.0,
                       t0=None if k % 3 else 10.4)
        for t in (9.0, pred.t0, pred.t0 + 0.05, pred.t0 + 1.3, pred.t0 + 2.0, pred.t0 + 7.7):
            px, pv, pa = pred.floats_at(t)
            nx, nv = pred.state_at(t)
            assert px == nx.tolist() and pv == nv.tolist() and pa == pred.ax.tolist()
            assert all(type(v) is float for v in px + pv)
    assert pred.known() == frozenset(pred.ids)


@pytest.mark.parametrize("span", [256, 8, 1])
def test_reference_clearance_is_the_per_call_computation_to_the_bit(monkeypatch, span):
    monkeypatch.setattr(ReferenceClearance, "SPAN", span)     # small: the table is rebuilt often
    rng = np.random.default_rng(13)
    found = never = 0
    for trial in range(60):
        n = 300 if trial % 4 else int(rng.integers(1, 40))     # short ones: windows at the end
        t = np.cumsum(rng.uniform(0.02, 0.2, n)) + rng.uniform(0.0, 5.0)
        y = -1.75 + 3.5 * np.clip(np.sin(rng.uniform(0.05, 0.5) * t + rng.uniform(0, 6)), 0, None)
        vx = rng.uniform(-0.5, 25.0, n)
        vy = np.gradient(y, t) if n > 1 else np.zeros(n)
        if trial % 5 == 0:                  # NaN samples never clear a band
            y[rng.integers(0, n, 3)] = np.nan
            vy[rng.integers(0, n, 3)] = np.nan
        traj = Trajectory(t, np.cumsum(vx) * 0.05, y, vx, vy, np.zeros(n))
        clear = ReferenceClearance(traj, 4.6, 1.8)
        for t_now in (t[0] - 1.0, t[n // 7], 0.5 * (t[n // 3] + t[-1]), t[-(n > 2) - 1], t[-1] + 1.0):
            fast, plain = clear.at(float(t_now)), _clear_time(traj, float(t_now), 4.6, 1.8)
            g = np.abs(np.arctan2(vy, np.maximum(vx, 1e-3)))
            hy = 0.5 * (4.6 * np.sin(g) + 1.8 * np.cos(g))
            e = np.r_[y - hy, y + hy]
            edges = [float(v) for v in rng.choice(e[np.isfinite(e)], 4)]     # ties
            for lo in [-3.5, -2.6, -1.0, 0.0, 1.0] + edges:
                for hi in [lo + 0.2, lo + 1.9, lo + 4.0] + edges:
                    got = fast(lo, hi)
                    assert got == plain(lo, hi)
                    found += math.isfinite(got)
                    never += not math.isfinite(got)
    assert found > 500 and never > 500


def test_snapshot_columns_are_python_floats():
    tr = TrafficSnapshot(0.0, ("a", "b"), np.array([1.0, 2.0]), np.zeros(2), np.ones(2),
                         np.zeros(2), np.full(2, 4.5), np.full(2, 1.8), None)
    cols = tr.columns()
    assert cols[0] == [1.0, 2.0] and type(cols[0][0]) is float and cols[6] is None
    assert tr.columns() is cols
    assert TrafficSnapshot.empty().columns()[0] == []
