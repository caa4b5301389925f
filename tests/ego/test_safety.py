"""The per-step safety layer: the braking it needs (analytic), the guard in closed loop with the
bicycle model, replans on events, the speed governor. Real planner where a plan is involved."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from ego.bicycle import step
from ego.control_config import ControlConfig
from ego.driver import EgoDriver
from ego.safety import required_decel
from ego.types import EgoState, PlanResult, RoadGeometry, TrafficSnapshot, Trajectory
from ego.vehicle import vehicle_params

sys.path.insert(0, str(Path(__file__).parent / "planner"))
import planner_cases as C  # noqa: E402

P = vehicle_params("volvo_s60")
DT = 0.05
ROAD = RoadGeometry("two_way", 5000.0, 3.5, 25.0)
EGO_Y = -1.75


def _min_gap_at_constant_decel(gap, v, vl, al, b, dt=1e-3):
    """Simulate: ego braking at b from now, leader at al until it stops; smallest gap."""
    g, ve, vv = gap, v, vl
    best = g
    for _ in range(200000):
        ve = max(ve - b * dt, 0.0)
        vv = max(vv + al * dt, 0.0)
        g += (vv - ve) * dt
        best = min(best, g)
        if ve == 0.0 and vv == 0.0 or (ve <= vv and al >= 0):
            break
    return best


@pytest.mark.parametrize("gap, v, vl, al", [(30.0, 25.0, 15.0, 0.0), (20.0, 20.0, 20.0, -6.0),
                                            (40.0, 25.0, 10.0, -3.0), (15.0, 15.0, 12.0, -8.0)])
def test_required_decel_just_keeps_the_gap(gap, v, vl, al):
    b = required_decel(gap, v, vl, al)
    assert 0.0 < b < 20.0
    assert _min_gap_at_constant_decel(gap, v, vl, al, b * 1.01) >= -1e-3
    assert _min_gap_at_constant_decel(gap, v, vl, al, b * 0.9) < 0.0      # and no less will do


def test_required_decel_edge_cases():
    assert required_decel(10.0, 15.0, 20.0, 0.0) == 0.0          # opening, leader not braking
    assert required_decel(-1.0, 15.0, 10.0, 0.0) == math.inf     # already too close
    assert required_decel(10.0, 0.0, 0.0, 0.0) == 0.0            # both stopped


def snap(t, cars):
    """cars: (id, x, y, vx, ax)"""
    if not cars:
        return TrafficSnapshot.empty(t)
    c = list(zip(*cars, strict=True))
    return TrafficSnapshot(t, tuple(c[0]), list(c[1]), list(c[2]), list(c[3]),
                           [0.0 if v >= 0 else math.pi for v in c[3]], [4.6] * len(cars),
                           [1.8] * len(cars), list(c[4]))


def _drive(driver, ego, lead_x, lead_v, lead_a_of_t, t_end, lead_y=EGO_Y):
    """Closed loop with a leader whose acceleration is scripted; returns per-step logs."""
    log = []
    x, v = lead_x, lead_v
    for k in range(int(round(t_end / DT))):
        t = k * DT
        a = lead_a_of_t(t) if v > 0 else 0.0
        cmd = driver.step(t, ego, snap(t, [("lead", x, lead_y, v, a)]))
        gap = x - 2.3 - (ego.x + P.length / 2)
        log.append((t, ego, cmd, gap, driver.guard, x, v))
        ego = step(ego, cmd.accel, cmd.steer, DT, P)
        v = max(v + a * DT, 0.0)
        x += v * DT
    return log


class _LateLaneChange:
    """A planner whose plan holds 20 m/s in the ego lane for 10 s, then moves left: while it is
    tracked the mode is "overtake" and the speed loop follows the plan, not an ACC."""

    def plan(self, t, ego, traffic, previous):
        tt = np.arange(0.0, 30.0, 0.05)
        y = np.where(tt < 10.0, EGO_Y, 1.75)
        tr = Trajectory(tt, ego.x + 20.0 * tt, y, np.full_like(tt, 20.0), np.zeros_like(tt),
                        np.zeros_like(tt))
        return PlanResult(t, "solved", True, 0.0, 0, trajectory=tr)


def test_guard_stops_the_ego_behind_an_emergency_braking_leader_whatever_the_mode():
    """Tracking a plan (mode "overtake", no ACC) 20 m behind a leader at 20 m/s that brakes to
    a stop at 8 m/s^2: the guard brakes and the ego stops behind it; without the guard the
    same run collides."""
    cfg = ControlConfig()
    ego = EgoState(0.0, EGO_Y, 0.0, 20.0, 0.0, 0.0)
    x_lead = 20.0 + 2.3 + P.length / 2

    def brake(t):
        return -8.0 if t >= 0.5 else 0.0

    d = EgoDriver(P, ROAD, cfg, 22.0, DT, _LateLaneChange(), None)
    log = _drive(d, ego, x_lead, 20.0, brake, 8.0)
    assert log[5][2].mode == "overtake"
    gaps = np.array([r[3] for r in log])
    assert gaps.min() > 0.5 * cfg.safety.guard_gap
    assert any(r[4] for r in log)                                      # the guard acted
    assert min(r[1].vx for r in log) < 0.1                             # stopped behind it
    lax = ControlConfig.from_flat(guard=False)
    log2 = _drive(EgoDriver(P, ROAD, lax, 22.0, DT, _LateLaneChange(), None), ego, x_lead, 20.0,
                  brake, 8.0)
    assert min(r[3] for r in log2) < 0.0


def test_guard_reacts_within_one_step_to_a_leader_braking_right_after_a_replan():
    """An overtaking plan is accepted at t = 0 (ego 20 m/s, leader 15 m/s 45 m ahead); at
    t = 0.05 s the leader brakes at 6 m/s^2. At that very step the command brakes and the
    planner is called again (an event, not the 2 s period)."""
    pl = C.planner()
    d = EgoDriver(P, ROAD, ControlConfig(), 22.0, DT, pl, 2.0)
    ego = EgoState(100.0, EGO_Y, 0.0, 20.0, 0.0, 0.0)
    log = _drive(d, ego, 145.0, 15.0, lambda t: -6.0 if t >= 0.05 - 1e-9 else 0.0, 3.0)
    assert d.plans[0].accepted and log[0][2].mode == "overtake"
    t1 = log[1]
    assert t1[0] == pytest.approx(0.05)
    assert t1[2].accel < -1.0                                            # brakes now
    assert len(d.plans) >= 2 and d.plans[1].t == pytest.approx(0.05)
    assert d.plans[1].trigger != "periodic"
    gaps = np.array([r[3] for r in log])
    assert gaps.min() > 0.0


def test_guard_ignores_a_leader_the_plan_leaves_in_time():
    """An overtake that pulls out in time: the guard does not brake for the leader the
    reference takes the ego away from (no spurious braking in a normal pass)."""
    pl = C.planner()
    d = EgoDriver(P, ROAD, ControlConfig(), 22.0, DT, pl, 2.0)
    ego = EgoState(100.0, EGO_Y, 0.0, 19.44, 0.0, 0.0)
    log = _drive(d, ego, 160.0, 15.0, lambda t: 0.0, 12.0)
    assert not any(r[4] for r in log)
    assert max(r[1].y for r in log) > 1.0                                 # it overtook


def test_speed_governor_keeps_the_speed_limit():
    cfg = ControlConfig()
    d = EgoDriver(P, ROAD, cfg, 30.0, DT, None)                        # set speed above 25
    ego = EgoState(0.0, EGO_Y, 0.0, 20.0, 0.0, 0.0)
    top = 0.0
    for k in range(400):
        cmd = d.step(k * DT, ego, TrafficSnapshot.empty(k * DT))
        ego = step(ego, cmd.accel, cmd.steer, DT, P)
        top = max(top, math.hypot(ego.vx, ego.vy))
    assert top <= ROAD.speed_limit
    assert top > ROAD.speed_limit - 0.2


def test_a_car_cutting_in_triggers_a_replan():
    pl = C.planner()
    d = EgoDriver(P, ROAD, ControlConfig(), 22.0, DT, pl, 2.0)
    ego = EgoState(100.0, EGO_Y, 0.0, 19.44, 0.0, 0.0)
    d.step(0.0, ego, snap(0.0, [("lead", 160.0, EGO_Y, 15.0, 0.0)]))
    assert d.plans[0].accepted
    d.step(0.05, ego, snap(0.05, [("lead", 160.75, EGO_Y, 15.0, 0.0)]))
    assert len(d.plans) == 1
    d.step(0.6, ego, snap(0.6, [("lead", 169.0, EGO_Y, 15.0, 0.0), ("cut", 130.0, EGO_Y, 17.0, 0.0)]))
    assert len(d.plans) == 2 and d.plans[1].trigger == "new_vehicle"
