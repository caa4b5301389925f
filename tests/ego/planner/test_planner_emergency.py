"""Emergencies: a leader braking while the ego is already moving out beside it. The planner may
then accept a plan that gives up the time-to-collision bound but keeps every clearance (docs/
planner.md "Emergencies"); aborts start from the ego's lateral motion. Checked against the
leader's true motion, computed here independently of the planner's prediction."""
import numpy as np
import planner_cases as C
import pytest

import ego.planner.orders as orders
from ego.planner import PlannerConfig
from ego.planner.corridor import lateral_clear_time
from ego.types import EgoState, Trajectory

# Mid-lane-change state from a braking-leader batch run (scenarios/batch_braking_leader.yaml):
# the ego's left edge already 0.5 m into the left lane, moving out at 0.68 m/s, 16.5 m behind
# a leader that brakes at 2.37 m/s^2 from 14.5 m/s (to 9.33 m/s); one oncoming car 1.1 km ahead.
EGO = EgoState(299.04, -0.389, 0.0314, 21.82, -0.006, 0.0088)
LEAD = dict(id="lead", x=320.13, y=-1.75, vx=14.51, ax=-2.37)
ONC = C.oncoming(1390.0)
V_END = 9.33            # m/s, where the leader stops braking


def lead_x(t):
    """The leader's true position (m) t s from now: brakes at 2.37 m/s^2 down to 9.33 m/s."""
    t_b = (LEAD["vx"] - V_END) / 2.37
    tb = np.minimum(t, t_b)
    return LEAD["x"] + LEAD["vx"] * tb - 0.5 * 2.37 * tb ** 2 + V_END * (t - tb)


def overlap_with_leader(tr, t0):
    """Samples where the ego's footprint (turned by its course angle) and the leader's overlap."""
    g = np.abs(np.arctan2(tr.vy, tr.vx))
    hx = 0.5 * (C.EGO_LENGTH * np.cos(g) + C.EGO_WIDTH * np.sin(g))
    hy = 0.5 * (C.EGO_LENGTH * np.sin(g) + C.EGO_WIDTH * np.cos(g))
    dx = np.abs(lead_x(tr.t - t0) - tr.x) - hx - 2.3
    dy = np.abs(tr.y - LEAD["y"]) - hy - 0.9
    return (dx < 0.0) & (dy < 0.0)


def test_lateral_clear_time_matches_the_closed_form():
    # from rest, jerk-limited then acceleration-limited: y = J t^3 / 6 until t1 = A / J
    A, J = 2.0, 4.0
    t1 = A / J
    y1 = J * t1 ** 3 / 6.0
    assert lateral_clear_time(y1, 0.0, 0.0, A, J, 10.0) == pytest.approx(t1, abs=0.011)
    # then y = y1 + v1 (t - t1) + A (t - t1)^2 / 2 with v1 = J t1^2 / 2
    v1 = J * t1 ** 2 / 2.0
    t = 1.5
    y = y1 + v1 * (t - t1) + 0.5 * A * (t - t1) ** 2
    assert lateral_clear_time(y, 0.0, 0.0, A, J, 10.0) == pytest.approx(t, abs=0.011)
    # a lateral speed cap makes it linear: 2 m at 0.5 m/s from 0.5 m/s takes 4 s
    assert lateral_clear_time(2.0, 0.5, 0.0, A, J, 0.5) == pytest.approx(4.0, abs=0.011)


def true_min_ttc(tr, t0):
    """The smallest time to collision (s) with the leader's true motion, where the ego shares
    its lane with it and closes on it, ahead or behind (the referee's definition)."""
    xl = lead_x(tr.t - t0)
    shared = tr.y - 0.5 * C.EGO_WIDTH < LEAD["y"] + 0.9
    gap = np.abs(xl - tr.x) - C.HALF
    vl = np.gradient(xl, tr.t)
    closing = np.where(xl > tr.x, tr.vx - vl, vl - tr.vx)
    ok = shared & (closing > 0) & (gap > 0)
    return float((gap[ok] / closing[ok]).min()) if ok.any() else np.inf


def test_beside_a_braking_leader_an_abort_that_keeps_every_margin_comes_first():
    # going on past the leader at speed gives up the time-to-collision bound (1.4 s with its
    # true motion). The abort that waits in the left lane while braking, then comes back in
    # (here in front of the leader, which brakes harder than the ego) keeps every margin of
    # the planner: it is taken before the emergency plan
    t0 = 9.5
    r = C.planner().plan(t0, EGO, C.snapshot(t0, [LEAD, ONC]), None)
    assert r.accepted and r.status == "abort", r.reason
    desc = r.reason.rsplit("abort (", 1)[1]
    assert "return at +" in desc and "emergency" not in desc and "unverified" not in desc
    tr = r.trajectory
    assert (tr.y - 0.5 * C.EGO_WIDTH).max() > 0.0             # wholly in the left lane
    assert not overlap_with_leader(tr, t0).any()
    assert true_min_ttc(tr, t0) >= PlannerConfig().margins.ttc_min
    assert tr.y[-1] == pytest.approx(-1.75, abs=1e-6)
    bad = C.limit_violations(tr, PlannerConfig(), 25.0, ay_max=PlannerConfig().fallback.abort_ay_max)
    assert all(v <= PlannerConfig().verify.tol_accel for v in bad.values()), bad


def test_escape_beside_a_braking_leader_goes_on_into_the_free_left_lane(monkeypatch):
    # with no abort that verifies (here: none at all), the emergency plan goes on past the
    # leader into the free left lane, giving up only the time-to-collision bound
    import ego.planner.planner as P
    monkeypatch.setattr(P, "abort_plan", lambda *a, **k: (None, "unverified", "no abort candidate", -np.inf))
    t0 = 9.5
    r = C.planner().plan(t0, EGO, C.snapshot(t0, [LEAD, ONC]), None)
    assert r.accepted and r.status == "emergency", r.reason
    assert true_min_ttc(r.trajectory, t0) < PlannerConfig().margins.ttc_min
    tr = r.trajectory
    ahead = tr.t <= t0 + 4.0
    # it goes on to the left: beside the leader, its footprint wholly in the left lane
    assert (tr.y[ahead] - 0.5 * C.EGO_WIDTH).max() > 0.0, r.status
    assert not overlap_with_leader(tr, t0).any(), r.reason
    bad = C.limit_violations(tr, PlannerConfig(), 25.0, ay_max=PlannerConfig().fallback.abort_ay_max)
    assert all(v <= PlannerConfig().verify.tol_accel for v in bad.values()), bad


def test_without_the_escape_gap_the_qp_has_no_plan(monkeypatch):
    """The nominal approach gap (m_lon + tau_f dv, 12 m) is already behind the ego: no QP plan
    exists, and only the abort is left. The escape gap is what lets the QP find the escape.
    (Here braking back behind the leader verifies too, and would come first: the aborts are
    left out to see the QP alone.)"""
    import ego.planner.planner as P
    monkeypatch.setattr(P, "abort_plan", lambda *a, **k: (None, "unverified", "no abort candidate", -np.inf))
    cfg = PlannerConfig.from_flat(accel_prediction_time=1.0)
    t0 = 9.5
    r = C.planner(cfg).plan(t0, EGO, C.snapshot(t0, [LEAD, ONC]), None)
    assert r.accepted and r.status == "emergency" and r.order == "L1/O0/A0", r.reason
    monkeypatch.setattr(orders, "escape_gap", lambda *a, **k: None)
    r = C.planner(cfg).plan(t0, EGO, C.snapshot(t0, [LEAD, ONC]), None)
    assert r.order != "L1/O0/A0", r.reason


def test_abort_starts_from_the_lateral_motion_of_the_ego():
    """Ego half in the left lane moving left at 1 m/s; an oncoming car 270 m ahead closes the
    lane. The abort returns without a kink: it starts at the ego's lateral speed, keeps the
    abort limits and ends in the own lane."""
    cfg = PlannerConfig()
    ego = EgoState(150.0, -0.3, 1.0 / 20.0, 20.0, 0.0, 0.0)
    t0 = 0.0
    r = C.planner().plan(t0, ego, C.snapshot(t0, [C.leader(x=175.0), C.oncoming(420.0)]), None)
    assert r.status == "abort" and "unverified" not in r.reason, r.reason
    tr = r.trajectory
    assert tr.vy[0] == pytest.approx(20.0 * np.sin(1.0 / 20.0), abs=0.02)
    bad = C.limit_violations(tr, cfg, 25.0, ay_max=cfg.fallback.abort_ay_max)
    assert bad["ay"] <= cfg.verify.tol_accel and bad["ax"] <= cfg.verify.tol_accel, bad
    assert tr.y[-1] == pytest.approx(-1.75, abs=1e-6)


def test_an_abort_brakes_behind_a_leader_that_keeps_braking():
    """Found by `cosim search scenarios/search_braking_leader.yaml` (seed 1, its worst run): the
    leader brakes (2.61 m/s^2, 16.1 -> 6.1 m/s) just as the ego's left edge crosses the lane
    line, 27 m behind it. Braking back into the lane is the way out; the aborts used to brake
    only to 2 m/s below the leader's present speed, so each of them met the still braking
    leader, and the emergency plan went on past it at a time to collision of 0.5 s. The abort
    brakes below the leader's predicted speed and stays behind it, keeping `ttc_min` against
    the leader's true motion over the next two replan periods (the plan holds a speed the
    prediction's 2 s of braking gives; later calls see the leader slower)."""
    ego = EgoState(268.55, -0.943, 0.0131, 20.58, -0.026, -0.048)
    a, v0, v1 = 2.609, 16.087, 6.084
    lead = dict(id="lead", x=295.82, y=-1.75, vx=v0, ax=-a)
    t0 = 8.0
    r = C.planner().plan(t0, ego, C.snapshot(t0, [lead, C.oncoming(1389.0)]), None)
    assert r.accepted and r.status == "abort" and "brake" in r.reason, r.reason
    tr = r.trajectory
    tr = Trajectory(*(getattr(tr, k)[tr.t <= t0 + 4.0] for k in ("t", "x", "y", "vx", "vy", "ax")))
    tau = tr.t - t0
    tb = np.minimum(tau, (v0 - v1) / a)
    xl = lead["x"] + v0 * tb - 0.5 * a * tb ** 2 + v1 * (tau - tb)     # the leader's true motion
    assert (xl - tr.x).min() > C.HALF + PlannerConfig().margins.m_lon   # behind it, with m_lon
    gap = xl - tr.x - C.HALF
    vl = np.gradient(xl, tr.t)
    closing = tr.vx - vl
    assert (gap / np.where(closing > 0, closing, np.nan))[closing > 0].min() >= \
        PlannerConfig().margins.ttc_min
    assert r.trajectory.y[-1] == pytest.approx(-1.75, abs=1e-6)


def test_with_no_plan_that_keeps_ttc_min_the_larger_time_to_collision_is_taken(monkeypatch):
    """Found by the search's seed 5 (bench/search_vs_random.py): a leader braking at 5.6 m/s^2,
    harder than the ego may (4 m/s^2), as the ego pulls out 20 m behind it, and an oncoming car
    430 m ahead. Neither the QP nor an abort keeps `ttc_min`; an abort that brakes and waits in
    the left lane keeps a larger time to collision than the emergency QP plan, which goes on
    past the leader, and is taken. Both are checked against the leader's true motion."""
    import ego.planner.planner as P
    ego = EgoState(242.71, -0.700, 0.0355, 24.725, -0.017, 0.016)
    a, v0, v1 = 5.634, 16.718, 7.194
    lead = dict(id="lead", x=267.94, y=-1.75, vx=v0, ax=-a)
    t0 = 6.35
    cars = [lead, C.oncoming(675.77)]

    def true_ttc(tr):
        tau = tr.t - t0
        tb = np.minimum(tau, (v0 - v1) / a)
        xl = lead["x"] + v0 * tb - 0.5 * a * tb ** 2 + v1 * (tau - tb)
        vl = v0 - a * tb
        shared = tr.y - 0.5 * C.EGO_WIDTH < lead["y"] + 0.9
        gap = np.abs(xl - tr.x) - C.HALF
        closing = np.where(xl > tr.x, tr.vx - vl, vl - tr.vx)
        ok = shared & (closing > 0) & (gap > 0) & (tau <= 4.0)
        return float((gap[ok] / closing[ok]).min()) if ok.any() else np.inf

    r = C.planner().plan(t0, ego, C.snapshot(t0, cars), None)
    assert r.accepted and r.status == "abort" and r.reason.endswith("emergency)"), r.reason
    chosen = true_ttc(r.trajectory)
    monkeypatch.setattr(P, "abort_plan", lambda *a, **k: (None, "unverified", "no abort candidate", -np.inf))
    q = C.planner().plan(t0, ego, C.snapshot(t0, cars), None)
    assert q.accepted and q.status == "emergency", q.reason
    assert chosen > true_ttc(q.trajectory) + 0.2
