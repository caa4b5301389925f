"""The per-step traffic code looks only at the vehicles that can matter (cosim/referee.py
`_candidates`, ego/driver.py `ahead_candidates`, ego/safety.py `_window`): with many vehicles in
range its results must be exactly those of looking at every vehicle. Random traffic around an
ego that overtakes (tilted and oncoming vehicles, some overlapping), stepped many times."""
from __future__ import annotations

import math

import numpy as np

import cosim.referee
import ego.driver
import ego.safety
from cosim.referee import Referee
from ego.control_config import SafetyConfig
from ego.driver import find_leader
from ego.safety import SafetyMonitor
from ego.types import EgoState, RoadGeometry, TrafficSnapshot
from ego.vehicle import vehicle_params

ROAD = RoadGeometry("two_way", 3000.0, 3.5, 25.0)
N = 60


def _snapshot(rng, t: float, ego_x: float, step: int) -> TrafficSnapshot:
    """N vehicles within 400 m of the ego: same direction in the ego lane (some close ahead or
    beside), oncoming in the left lane, a few tilted (changing lanes)."""
    fwd = rng.random(N) < 0.6
    near = [400.0, 60.0, 320.0][step % 3]         # some steps: all far, or all 250-320 m away
    x = ego_x + rng.uniform(-near, near, N)
    if step % 3 == 2:
        x = np.where(x > ego_x, x, x + 640.0) - 70.0 * (rng.random(N) < 0.5)
    if step % 5 == 4:
        x = ego_x + rng.uniform(250.0, 320.0, N)              # at the guard's reach
    if step % 7 == 0:
        x[:4] = ego_x + np.array([6.0, -6.0, 1.0, 30.0])     # close ones, overlaps
    y = np.where(fwd, -1.75, 1.75) + rng.normal(0.0, 0.3, N)
    psi = np.where(fwd, 0.0, math.pi)
    tilted = rng.random(N) < 0.15
    psi[tilted] += rng.normal(0.0, 0.1, tilted.sum())
    psi[psi > math.pi] -= 2 * math.pi
    speed = rng.uniform(0.0, 30.0, N)
    vx = speed * np.cos(psi)
    length = rng.choice([4.5, 12.0], N)
    width = np.full(N, 1.8)
    ax = rng.normal(0.0, 1.0, N)
    ids = tuple(f"v{i}" for i in range(N))
    return TrafficSnapshot(t, ids, x, y, vx, psi, length, width, ax)


def _ego(k: int) -> EgoState:
    """An ego that pulls out into the left lane and comes back (k: step)."""
    y = -1.75 + 3.5 * max(0.0, math.sin(k / 40.0))
    return EgoState(x=1000.0 + 1.2 * k, y=y, psi=0.02 * math.cos(k / 40.0), vx=24.0, vy=0.1,
                    yaw_rate=0.0)


def _referee_states(monkeypatch, small: int) -> list:
    monkeypatch.setattr(cosim.referee, "SMALL_TRAFFIC", small)
    rng = np.random.default_rng(3)
    ref = Referee(3.5, 4.8, 1.9, 0.05)
    out = []
    for k in range(300):
        ego = _ego(k)
        if k % 2:      # thresholds the vehicles of this step may or may not beat
            ref.min_gap, ref.min_ttc, ref.min_headway = rng.uniform(0.0, 60.0, 3)
            ref.min_time_headway, ref.min_cut_in_gap = rng.uniform(0.0, 4.0, 2)
            ref.min_lateral_clearance = rng.uniform(0.0, 3.0)
        ref.update(0.05 * k, ego, _snapshot(rng, 0.05 * k, ego.x, k), [])
        out.append({a: getattr(ref, a) for a in ("collisions", "min_gap", "min_ttc", "overtakes",
                                                 "min_headway", "min_time_headway",
                                                 "min_cut_in_gap", "min_return_margin",
                                                 "min_lateral_clearance", "first_overtake_t")}
                   | {"ahead": sorted(ref._ahead), "overtaken": sorted(ref._overtaken),
                      "with": list(ref.collided_with)})
    return out


def test_referee_with_a_filter_equals_every_vehicle(monkeypatch):
    filtered = _referee_states(monkeypatch, 8)
    every = _referee_states(monkeypatch, 10**9)
    assert filtered == every
    last = every[-1]
    # the case exercises what the filter could get wrong
    assert last["collisions"] > 0 and last["overtakes"] > 0 and math.isfinite(last["min_ttc"])
    assert math.isfinite(last["min_cut_in_gap"]) and math.isfinite(last["min_headway"])


def _driver_results(monkeypatch, small: int) -> list:
    monkeypatch.setattr(ego.driver, "SMALL_TRAFFIC", small)
    monkeypatch.setattr(ego.safety, "SMALL_TRAFFIC", small)
    rng = np.random.default_rng(5)
    p = vehicle_params("volvo_s60")
    mon = SafetyMonitor(SafetyConfig(), p.length, p.width, 0.05)
    out = []
    for k in range(300):
        e = _ego(k)
        tr = _snapshot(rng, 0.05 * k, e.x, k)
        leader = find_leader(e, tr, ROAD, p, rng.uniform(0.0, 80.0))
        v = mon.guard(0.05 * k, e.x, e.y, e.psi, e.vx, tr, None if k % 2 else 1.75,
                      (lambda lo, hi: 0.5 * (hi - lo)) if k % 3 else None)
        out.append((leader, v))
    return out


def test_find_leader_and_guard_with_a_filter_equal_every_vehicle(monkeypatch):
    filtered = _driver_results(monkeypatch, 8)
    every = _driver_results(monkeypatch, 10**9)
    assert filtered == every
    assert sum(lead is not None for lead, _ in every) > 100
    assert sum(v.decel > 0.0 for _, v in every) > 50


def test_snapshot_columns_are_python_floats():
    tr = TrafficSnapshot(0.0, ("a", "b"), np.array([1.0, 2.0]), np.zeros(2), np.ones(2),
                         np.zeros(2), np.full(2, 4.5), np.full(2, 1.8), None)
    cols = tr.columns()
    assert cols[0] == [1.0, 2.0] and type(cols[0][0]) is float and cols[6] is None
    assert tr.columns() is cols
    assert TrafficSnapshot.empty().columns()[0] == []
