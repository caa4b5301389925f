"""EgoDriver: planner scheduling, mode switching, leader detection and trajectory tracking.

The planner here is a fake (it hands out prepared trajectories): the subject is the driver.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from ego.bicycle import beta, step
from ego.control_config import ControlConfig
from ego.driver import EgoDriver, find_leader
from ego.planner_protocol import Planner
from ego.types import EgoState, PlanResult, RoadGeometry, TrafficSnapshot, Trajectory
from ego.vehicle import vehicle_params

P = vehicle_params("volvo_s60")
DT = 0.05
ROAD = RoadGeometry("two_way", 3000.0, 3.5, 25.0)
EGO_Y = ROAD.ego_lane_y
LEFT_Y = ROAD.left_lane_y


class FakePlanner:
    """Returns the prepared trajectory (or a rejection) and records its calls."""

    def __init__(self, traj: Trajectory | None = None, accept: bool = True, fail: bool = False):
        self.traj = traj
        self.accept = accept
        self.fail = fail
        self.calls: list[tuple[float, Trajectory | None]] = []

    def plan(self, t, ego, traffic, previous):
        self.calls.append((t, previous))
        if self.fail:
            raise RuntimeError("solver exploded")
        if self.accept and self.traj is not None:
            return PlanResult(t, "solved", True, 1.0, 5, trajectory=self.traj)
        return PlanResult(t, "infeasible", False, 1.0, 5, reason="test")


def traffic(t: float, *cars: tuple) -> TrafficSnapshot:
    """cars: (id, x, y, vx[, psi]) with a 4.6 x 1.8 m footprint."""
    if not cars:
        return TrafficSnapshot.empty(t)
    ids = tuple(c[0] for c in cars)
    def col(k, default=0.0):
        return np.array([c[k] if len(c) > k else default for c in cars], float)
    n = len(cars)
    return TrafficSnapshot(t, ids, col(1), col(2), col(3), col(4), np.full(n, 4.6), np.full(n, 1.8))


def lane_change(t0: float, duration: float, v: float, y0: float, y1: float, t_end: float,
                x0: float = 0.0, t_start: float = 0.0) -> Trajectory:
    """Constant speed v along x, cosine lane change y0 -> y1 over [t0, t0 + duration]."""
    t = np.arange(t_start, t_end + 1e-9, 0.1)
    s = np.clip((t - t0) / duration, 0.0, 1.0)
    y = y0 + (y1 - y0) * 0.5 * (1.0 - np.cos(np.pi * s))
    vy = (y1 - y0) * 0.5 * np.pi / duration * np.sin(np.pi * s)
    return Trajectory(t, x0 + v * (t - t_start), y, np.full_like(t, v), vy, np.zeros_like(t))


def there_and_back(v: float, t_end: float) -> Trajectory:
    """Out to the left lane on [0, 5], back on [15, 20] (y crosses 0 at t = 17.5)."""
    out = lane_change(0.0, 5.0, v, EGO_Y, LEFT_Y, t_end)
    back = lane_change(15.0, 5.0, v, LEFT_Y, EGO_Y, t_end)
    y = np.where(out.t < 10.0, out.y, back.y)
    vy = np.where(out.t < 10.0, out.vy, back.vy)
    return Trajectory(out.t, out.x, y, out.vx, vy, out.ax)


def drive(driver: EgoDriver, s: EgoState, t_end: float, cars=(), t0: float = 0.0):
    """Closed loop; cars: list of (id, x0, y, vx) moving at constant speed. Returns a log."""
    log = []
    for k in range(int(round((t_end - t0) / DT))):
        t = t0 + k * DT
        snap = traffic(t, *[(c[0], c[1] + c[3] * t, c[2], c[3]) + tuple(c[4:]) for c in cars])
        cmd = driver.step(t, s, snap)
        log.append((t, s, cmd))
        s = step(s, cmd.accel, cmd.steer, DT, P)
    return log, s


def make_driver(planner=None, replan_period=2.0, set_speed=20.0, cfg=None, road=ROAD) -> EgoDriver:
    return EgoDriver(P, road, cfg or ControlConfig(), set_speed, DT, planner, replan_period)


# ------------------------------------------------------------------------- planner scheduling
def test_fake_planner_satisfies_protocol():
    assert isinstance(FakePlanner(), Planner)


def test_planner_called_at_t0_and_every_replan_period():
    fp = FakePlanner(accept=False)
    d = make_driver(fp, replan_period=2.0)
    drive(d, EgoState(0, EGO_Y, 0, 20, 0, 0), 10.0)
    times = [c[0] for c in fp.calls]
    assert times == pytest.approx([0.0, 2.0, 4.0, 6.0, 8.0], abs=1e-9)
    assert len(d.plans) == 5 and all(not p.accepted for p in d.plans)
    assert [p.t for p in d.plans] == pytest.approx(times)


def test_planner_called_once_without_replan_period():
    fp = FakePlanner(accept=False)
    d = make_driver(fp, replan_period=None)
    drive(d, EgoState(0, EGO_Y, 0, 20, 0, 0), 10.0)
    assert [c[0] for c in fp.calls] == [0.0]


def test_replanning_on_a_grid_with_non_integer_period():
    fp = FakePlanner(accept=False)
    d = make_driver(fp, replan_period=0.7)
    drive(d, EgoState(0, EGO_Y, 0, 20, 0, 0), 3.0)
    # the grid 0, 0.7, 1.4, 2.1, 2.8 hit at the first step at or after each time
    assert [c[0] for c in fp.calls] == pytest.approx([0.0, 0.7, 1.4, 2.1, 2.8], abs=DT / 2 + 1e-9)


def test_no_planner_no_plans():
    d = make_driver(None)
    log, _ = drive(d, EgoState(0, EGO_Y, 0, 20, 0, 0), 3.0)
    assert d.plans == [] and {c.mode for _, _, c in log} == {"cruise"}


def test_rejected_plan_keeps_the_reference_and_previous_is_passed():
    traj = lane_change(1.0, 5.0, 20.0, EGO_Y, LEFT_Y, 30.0)
    fp = FakePlanner(traj)
    d = make_driver(fp, replan_period=2.0)
    s = EgoState(0, EGO_Y, 0, 20, 0, 0)
    d.step(0.0, s, traffic(0.0))
    assert d.reference is traj and fp.calls[0][1] is None
    fp.accept = False
    d.step(2.0, s, traffic(2.0))
    assert d.reference is traj and fp.calls[1][1] is traj   # previous = tracked reference
    assert d.plans[1].accepted is False


def test_reference_the_planner_judges_unsafe_is_dropped():
    traj = lane_change(1.0, 5.0, 20.0, EGO_Y, LEFT_Y, 30.0)
    fp = FakePlanner(traj)
    d = make_driver(fp, replan_period=2.0)
    s = EgoState(0, EGO_Y, 0, 20, 0, 0)
    d.step(0.0, s, traffic(0.0))
    assert d.reference is traj
    fp.accept = False
    fp.plan = lambda t, ego, tr, prev: PlanResult(t, "infeasible", False, 1.0, 5, reason="unsafe now",
                                                   drop_previous=True)
    cmd = d.step(2.0, s, traffic(2.0))
    assert d.reference is None
    assert cmd.y_ref == EGO_Y and cmd.mode == "cruise"        # lane keeping again


def test_planner_exception_is_recorded_and_driving_goes_on():
    d = make_driver(FakePlanner(fail=True))
    cmd = d.step(0.0, EgoState(0, EGO_Y, 0, 20, 0, 0), traffic(0.0))
    assert d.plans[0].status == "error" and not d.plans[0].accepted
    assert "solver exploded" in d.plans[0].reason
    assert cmd.mode == "cruise"
    d2 = EgoDriver(P, ROAD, ControlConfig(), 20.0, DT, FakePlanner(fail=True), 2.0,
                   catch_planner_errors=False)
    with pytest.raises(RuntimeError):
        d2.step(0.0, EgoState(0, EGO_Y, 0, 20, 0, 0), traffic(0.0))


# ------------------------------------------------------------------------- leader detection
def test_find_leader_geometry():
    s = EgoState(0.0, EGO_Y, 0.0, 20.0, 0.0, 0.0)
    cfg = ControlConfig()
    r = cfg.acc.detect_range

    def lead(*cars):
        return find_leader(s, traffic(0.0, *cars), ROAD, P, r)

    ld = lead(("a", 40.0, EGO_Y, 15.0))
    assert ld.id == "a" and ld.gap == pytest.approx(40.0 - 2.3 - P.front_offset) and ld.vx == 15.0
    assert lead(("b", 40.0, LEFT_Y, 15.0)) is None                        # adjacent lane
    assert lead(("c", 40.0, EGO_Y, -20.0, math.pi)) is None               # oncoming in our lane
    assert lead(("d", -30.0, EGO_Y, 25.0)) is None                        # behind
    assert lead(("e", r + 10.0, EGO_Y, 15.0)) is None                     # out of range
    assert lead(("f", 40.0, EGO_Y, 0.0)).id == "f"                        # stopped car ahead
    # nearest of several; a car half across the centre line overlaps the ego lane
    assert lead(("g", 80.0, EGO_Y, 15.0), ("h", 50.0, -0.5, 15.0)).id == "h"
    assert lead(("i", 50.0, 0.95, 15.0)) is None                          # 1.8/2 = 0.9 < 0.95
    # heading matters: a car in the left lane turning towards us pokes into the ego lane
    assert lead(("j", 50.0, 1.2, 15.0, 0.0)) is None
    assert lead(("k", 50.0, 1.2, 15.0, -0.6)).id == "k"
    assert lead() is None


# ------------------------------------------------------------------------- modes
def test_cruise_on_free_road():
    d = make_driver(None, set_speed=24.0)
    log, s = drive(d, EgoState(0, EGO_Y, 0, 20, 0, 0), 20.0, cars=[("onc", 400.0, LEFT_Y, -20.0, math.pi)])
    assert {c.mode for _, _, c in log} == {"cruise"}
    assert s.vx == pytest.approx(24.0, abs=0.05)
    assert all(c.y_ref == EGO_Y for _, _, c in log)
    assert abs(s.y - EGO_Y) < 1e-6


def test_follow_behind_slow_leader():
    d = make_driver(None, set_speed=25.0)
    cars = [("lead", 80.0, EGO_Y, 15.0)]
    log, s = drive(d, EgoState(0, EGO_Y, 0, 25, 0, 0), 60.0, cars=cars)
    assert {c.mode for _, _, c in log} == {"follow"}
    gap = (80.0 + 15.0 * 60.0 - 2.3) - (s.x + P.front_offset)
    des = d.cfg.acc.standstill_gap + d.cfg.acc.time_gap * s.vx
    assert s.vx == pytest.approx(15.0, abs=0.05)
    assert gap == pytest.approx(des, rel=0.05)
    assert d.leader is not None and d.leader.id == "lead"


def test_cruise_to_follow_switch_when_leader_enters_range():
    d = make_driver(None, set_speed=25.0)
    cars = [("lead", 300.0, EGO_Y, 15.0)]   # gap 297 m closing at 10 m/s: enters 150 m at ~15 s
    log, _ = drive(d, EgoState(0, EGO_Y, 0, 25, 0, 0), 25.0, cars=cars)
    modes = [c.mode for _, _, c in log]
    first_follow = modes.index("follow") * DT
    assert 13.0 < first_follow < 16.5
    assert set(modes[: modes.index("follow")]) == {"cruise"}


def test_overtake_modes_and_no_collision():
    """Slow leader ahead; a (fake) plan out to the left lane, past it, and back."""
    v_ego, v_lead, x_lead0 = 20.0, 15.0, 60.0
    traj = there_and_back(v_ego, 30.0)
    d = make_driver(FakePlanner(traj), replan_period=None, set_speed=v_ego)
    cars = [("lead", x_lead0, EGO_Y, v_lead)]
    log, s = drive(d, EgoState(0, EGO_Y, 0, v_ego, 0, 0), 40.0, cars=cars)
    t = np.array([r[0] for r in log])
    modes = np.array([r[2].mode for r in log])
    # the reference's footprint is wholly back in the ego lane from t_back on (ego.lanes)
    t_back = traj.t[np.flatnonzero((traj.t > 15.0) & (traj.y + 0.5 * P.width <= 0.0))[0]]
    assert 17.5 < t_back < 20.0
    assert set(modes[t < t_back - 0.1]) == {"overtake"}
    # from then on (leader now behind): cruise
    assert set(modes[(t > t_back + 0.1) & (t < 30.0)]) == {"cruise"}
    # after the reference has ended: lane keeping on the ego lane
    assert all(r[2].y_ref == EGO_Y for r in log if r[0] >= 30.0)
    assert abs(s.y - EGO_Y) < 0.05
    # footprints never overlap (bounding boxes with the ego's actual CoG position)
    for tt, st, _ in log:
        xl = x_lead0 + v_lead * tt
        dx = abs(xl - st.x)
        dy = abs(EGO_Y - st.y)
        assert dx > 0.5 * (4.6 + P.length) or dy > 0.5 * (1.8 + P.width)


def test_overtake_position_feedback_catches_up_with_the_plan():
    # the plan expects the car 5 m further ahead than it is: the x feedback must close that
    traj = lane_change(2.0, 5.0, 20.0, EGO_Y, LEFT_Y, 40.0, x0=5.0)
    d = make_driver(FakePlanner(traj), replan_period=None)
    log, s = drive(d, EgoState(0, EGO_Y, 0, 20, 0, 0), 30.0)
    assert abs(traj.at(30.0)[0] - s.x) < 0.3
    assert {r[2].mode for r in log} == {"overtake"}


# ------------------------------------------------------------------------- tracking quality
@pytest.mark.parametrize("v", [20.0, 10.0, 30.0])
def test_tracks_cosine_lane_change(v):
    traj = lane_change(2.0, 5.0, v, EGO_Y, LEFT_Y, 20.0)
    road = RoadGeometry("two_way", 3000.0, 3.5, max(25.0, v + 5.0))   # room above v
    d = make_driver(FakePlanner(traj), replan_period=None, set_speed=v, road=road)
    log, _ = drive(d, EgoState(0, EGO_Y, 0, v, 0, 0), 20.0)
    err = np.array([st.y - traj.at(tt)[1] for tt, st, _ in log])
    assert np.sqrt(np.mean(err ** 2)) <= 0.10
    assert np.abs(err).max() <= 0.30
    assert all(r[2].mode == "overtake" for r in log)
    # y_ref reported is the reference at that time
    assert all(c.y_ref == pytest.approx(traj.at(tt)[1]) for tt, _, c in log)
    # x follows the plan too
    assert abs(log[-1][1].x - traj.at(log[-1][0])[0]) < 0.5


def test_beta_and_gamma_exposed_for_logging():
    traj = lane_change(0.5, 4.0, 20.0, EGO_Y, LEFT_Y, 20.0)
    d = make_driver(FakePlanner(traj), replan_period=None)
    s = EgoState(0, EGO_Y, 0, 20, 0, 0)
    for k in range(40):
        cmd = d.step(k * DT, s, traffic(k * DT))
        assert d.beta == pytest.approx(beta(cmd.steer, P))
        assert d.gamma == pytest.approx(s.psi + beta(cmd.steer, P))
        s = step(s, cmd.accel, cmd.steer, DT, P)
    assert abs(cmd.steer) > 0.0 and cmd.gamma_ref > 0.0


def _braking_in_the_left_lane(t0: float, x0: float, t_end: float = 10.0) -> Trajectory:
    """From t0 at x0 in the left lane at 20 m/s, braking at 4 m/s^2 down to 10 m/s."""
    t = np.arange(t0, t_end + 1e-9, 0.05)
    u = t - t0
    v = np.maximum(20.0 - 4.0 * u, 10.0)
    x = x0 + np.where(u < 2.5, 20.0 * u - 2.0 * u ** 2, 12.5 + 10.0 * u)
    return Trajectory(t, x, np.full_like(t, LEFT_Y), v, np.zeros_like(t), np.where(u < 2.5, -4.0, 0.0))


@pytest.mark.parametrize("status, jerk", [("solved", 5.0), ("abort", 10.0), ("emergency", 10.0)])
def test_an_abort_builds_up_its_braking_at_the_abort_jerk_limit(status, jerk):
    """A plan that brakes at once, handed over at t = 1 s while the ego cruises in the left
    lane: the cruise control's command changes at most at `jerk_max` (comfort), at
    `abort_jerk_max` while the plan is an abort or an emergency plan, also once the planner
    keeps it (`kept_previous` from t = 2 s; the braking ends at 3.5 s)."""
    traj = _braking_in_the_left_lane(1.0, 20.0)
    results = iter([PlanResult(0.0, "infeasible", False, 1.0, 5, reason="none yet"),
                    PlanResult(1.0, status, True, 1.0, 5, trajectory=traj)]
                   + [PlanResult(k, "kept_previous", True, 1.0, 0, trajectory=traj)
                      for k in (2.0, 3.0, 4.0)])
    fp = FakePlanner()
    fp.plan = lambda t, ego, tr, prev: next(results)
    d = make_driver(fp, replan_period=1.0, road=RoadGeometry("one_way", 3000.0, 3.5, 25.0))
    log, _ = drive(d, EgoState(0, LEFT_Y, 0, 20, 0, 0), 4.5)
    a = np.array([r[2].accel for r in log])
    t = np.array([r[0] for r in log])
    after = t >= 1.0 - 1e-9
    assert {r[2].mode for r, k in zip(log, after, strict=True) if k} == {"overtake"}
    assert abs(a[~after]).max() < 0.1                          # cruising before
    rate = np.abs(np.diff(a)) / DT
    assert rate.max() == pytest.approx(jerk, rel=1e-6)         # the limit binds
    # the time the deceleration takes to build up to the plan's 4 m/s^2
    t_built = t[int(np.argmax(a <= -3.9))] - 1.0
    assert t_built == pytest.approx(3.9 / jerk, abs=2 * DT)
    # kept since t = 2 s, the plan stops braking at 3.5 s: the release is as fast
    assert rate[t[1:] > 3.5].max() == pytest.approx(jerk, rel=1e-6)
