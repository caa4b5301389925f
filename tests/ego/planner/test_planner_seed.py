"""Single-leader seed case (report §5.1): real QP solves, the plan's limits and geometry checked
independently of the planner's own checks."""
import numpy as np
import planner_cases as C
import pytest

from ego.planner import PlannerConfig
from ego.planner.corridor import return_gap

LEAD_V, LEAD_X = 15.0, 160.0


@pytest.fixture(scope="module")
def seed():
    pl = C.planner()
    return pl, pl.plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader()]), None)


def test_seed_plan_accepted_and_starts_where_the_ego_is(seed):
    _, r = seed
    assert r.accepted and r.status == "solved" and r.code == "", r.reason
    assert r.order == "L1/O0/A0" and r.iterations > 0 and r.solver_calls >= 1
    tr = r.trajectory
    assert tr.t[0] == pytest.approx(0.0) and np.allclose(np.diff(tr.t), 0.05)
    assert tr.x[0] == pytest.approx(100.0, abs=1e-6) and tr.y[0] == pytest.approx(-1.75, abs=1e-6)
    assert tr.vx[0] == pytest.approx(19.44, abs=0.01)


def test_seed_passes_beside_the_leader_and_returns_with_the_return_gap(seed):
    _, r = seed
    tr = r.trajectory
    cfg = PlannerConfig()
    xl = LEAD_X + LEAD_V * tr.t
    beside = np.abs(tr.x - xl) < C.HALF
    assert beside.any()
    # side by side: lateral clearance to the leader >= m_lat
    gap = (tr.y[beside] - 0.5 * C.EGO_WIDTH) - (-1.75 + 0.9)
    assert gap.min() >= cfg.margins.m_lat - 0.01
    # the footprint shares the leader's lane again only with the return gap in front of it
    share = (tr.y - 0.5 * C.EGO_WIDTH < -1.75 + 0.9) & (tr.x > xl)
    first = np.flatnonzero(share)[0]
    bumper_gap = tr.x[first] - xl[first] - C.HALF
    assert bumper_gap >= return_gap(LEAD_V, tr.vx[first], cfg) * 0.98
    assert bumper_gap >= cfg.margins.return_time_gap * LEAD_V
    assert tr.y[-1] == pytest.approx(-1.75, abs=1e-3)


def test_seed_plan_honours_every_limit(seed):
    pl, r = seed
    cfg = pl.cfg
    bad = C.limit_violations(r.trajectory, cfg, pl.v_max)
    assert bad["ax"] <= cfg.verify.tol_accel and bad["ay"] <= cfg.verify.tol_accel, bad
    assert bad["speed"] <= 0.01 and bad["vy"] <= 0.01 and bad["heading"] <= 1e-3, bad
    tr = r.trajectory
    assert np.all(np.abs(tr.y) + 0.5 * C.EGO_WIDTH <= C.W + cfg.verify.tol_pos)   # on the road
    # a gentle manoeuvre (report Figs. 20-21)
    assert np.abs(tr.vy).max() < 1.5 and np.abs(tr.ax).max() < 1.0


def test_corridor_is_reported_in_the_road_frame_and_holds(seed):
    _, r = seed
    cor = r.corridor
    x, ymin, ymax, yref = (np.asarray(cor[k]) for k in ("x", "ymin", "ymax", "yref"))
    assert np.all(np.diff(x) > 0) and x[0] == pytest.approx(100.0, abs=1e-6)
    beside = np.abs(x - (LEAD_X + LEAD_V * np.interp(x, r.trajectory.x, r.trajectory.t))) < 2.0
    assert beside.any() and np.all(ymin[beside] > 0.0) and np.all(yref[beside] == pytest.approx(C.W / 2))
    y_plan = np.interp(x, r.trajectory.x, r.trajectory.y)
    assert np.all(y_plan >= ymin - 0.02) and np.all(y_plan <= ymax + 0.02)


def test_timings_per_stage_are_recorded(seed):
    _, r = seed
    assert set(r.timings) == {"situation", "orders", "solve", "verify"}
    assert all(v >= 0.0 for v in r.timings.values())
    assert r.solve_ms >= r.timings["solve"]


def test_replan_sequence_completes_the_overtake():
    """Replanning every 2 s with the ego exactly on the plan: every call gives a usable plan,
    the ego passes the leader and ends in its lane."""
    pl = C.planner()
    cars = [C.leader()]
    ego, prev = C.seed_ego(), None
    for k in range(13):
        t = 2.0 * k
        if prev is not None:
            ego = C.ego_on(prev, t)
        r = pl.plan(t, ego, C.snapshot(t, C.propagate(cars, t)), prev)
        if r.status != "no_leader":
            assert r.accepted, (t, r.status, r.reason)
        if r.accepted:
            prev = r.trajectory
    assert ego.x > LEAD_X + LEAD_V * 24.0 + 10.0
    assert ego.y == pytest.approx(-1.75, abs=0.05)


def test_calls_without_a_plan_say_why():
    pl = C.planner()
    r = pl.plan(0.0, C.seed_ego(), C.snapshot(0.0, []), None)
    assert not r.accepted and r.status == "no_leader" and r.code == "no_leader"
    r = C.planner().plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader(v=21.0)]), None)
    assert not r.accepted and r.code == "small_advantage" and "set speed" in r.reason
    r = C.planner().plan(0.0, C.seed_ego(v=12.0), C.snapshot(0.0, [C.leader()]), None)
    assert not r.accepted and r.code == "slow_ego" and "not faster" in r.reason


def test_following_at_the_leader_speed_is_planned_from_vl_plus_eps():
    """ACC following at vL: the plan starts at vL + eps (time must grow along s)."""
    r = C.planner().plan(0.0, C.seed_ego(v=15.0), C.snapshot(0.0, [C.leader()]), None)
    assert r.accepted, r.reason
    assert r.trajectory.vx[0] == pytest.approx(15.5, abs=0.01)


def test_the_road_speed_limit_caps_the_plan():
    """v_max defaults to set speed + 10 km/h but never above the road's limit."""
    pl = C.planner(set_speed=24.5, speed_limit=25.0)
    assert pl.v_max == pytest.approx(25.0 - PlannerConfig().limits.speed_limit_margin)
    r = pl.plan(0.0, C.seed_ego(v=24.0), C.snapshot(0.0, [C.leader(v=18.0),
                                                            C.oncoming(900.0)]), None)
    assert r.accepted, r.reason
    assert r.trajectory.vx.max() <= 25.0
    # a leader at the limit: no speed advantage left
    r = C.planner(set_speed=25.0, speed_limit=25.0).plan(
        0.0, C.seed_ego(v=24.5), C.snapshot(0.0, [C.leader(v=24.5)]), None)
    assert not r.accepted and r.code == "speed_limit"


def test_a_pass_longer_than_the_left_lane_limit_is_not_started():
    """At 1.9 m/s of speed advantage (leader 23 m/s, v_max 24.9 m/s) the critical zone alone
    takes far longer than max_time_in_left: no plan, code "occupancy", decided before any
    solver iteration. With a lax limit the same pass is tried if nothing can come the other way
    (the report's assumption); with the unseen oncoming car at the detection range it is
    refused for that car, again before any iteration."""
    pl = C.planner(set_speed=25.0, speed_limit=25.0)
    r = pl.plan(0.0, C.seed_ego(v=23.5), C.snapshot(0.0, [C.leader(v=23.0)]), None)
    assert not r.accepted and r.code == "occupancy", r.reason
    assert r.iterations == 0
    lax = PlannerConfig.from_flat(max_time_in_left=60.0, **C.REPORT_ASSUMPTION)
    r = C.planner(lax, set_speed=25.0, speed_limit=25.0).plan(
        0.0, C.seed_ego(v=23.5), C.snapshot(0.0, [C.leader(v=23.0)]), None)
    assert r.code != "occupancy" and r.iterations > 0
    r = C.planner(lax.replace(unseen_oncoming=True), set_speed=25.0, speed_limit=25.0).plan(
        0.0, C.seed_ego(v=23.5), C.snapshot(0.0, [C.leader(v=23.0)]), None)
    assert not r.accepted and r.code == "oncoming_ahead" and r.iterations == 0, r.reason


def test_accepted_plans_stay_within_the_left_lane_time_limit():
    cfg = PlannerConfig.from_flat(max_time_in_left=10.0)
    r = C.planner(cfg).plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader(v=17.0)]), None)
    if r.accepted:
        assert (C.in_left(r.trajectory).sum() - 1) * 0.05 <= 10.0 + 0.05
    else:
        assert r.code == "occupancy"


def test_lateral_limits_are_kept_where_they_bind():
    """Closing fast on a near leader (22 vs 15 m/s, 35 m): the lane change is urgent and the
    default plan uses more lateral acceleration than 1 m/s^2; with ay_max = 1 and jy_max = 1.5
    the plan keeps them (checked on the samples the controller receives), and the lane change
    takes longer."""
    cars = [C.leader(x=135.0)]
    ego = C.seed_ego(v=22.0)
    pl0 = C.planner()
    base = pl0.plan(0.0, ego, C.snapshot(0.0, cars), None)
    cfg = PlannerConfig.from_flat(ay_max=1.0, jy_max=1.5)
    pl = C.planner(cfg)
    soft = pl.plan(0.0, ego, C.snapshot(0.0, cars), None)
    assert base.accepted and soft.accepted, (base.reason, soft.reason)
    ay0 = np.abs(np.diff(base.trajectory.vy) / 0.05).max()
    assert ay0 > 1.0 + 0.1, "the default plan does not use the lateral range: no test"
    assert C.limit_violations(base.trajectory, PlannerConfig(), pl0.v_max)["ay"] <= 0.01
    assert C.limit_violations(soft.trajectory, cfg, pl.v_max)["ay"] <= cfg.verify.tol_accel

    def move_time(tr):   # from leaving the own-lane centre to the left-lane centre
        k0 = np.flatnonzero(tr.y > -1.75 + 0.1)[0]
        k1 = np.flatnonzero(tr.y > 1.75 - 0.1)[0]
        return tr.t[k1] - tr.t[k0]

    assert move_time(soft.trajectory) > move_time(base.trajectory)
