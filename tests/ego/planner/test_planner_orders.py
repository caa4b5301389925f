"""Orders in traffic: who goes first, the margins kept at the meeting, the gaps that are used,
the screens, and the bounded cost of a call. Real QP solves; the trajectories are checked
against the other vehicles' true (constant-speed) motion here, not by the planner's code."""

import numpy as np
import planner_cases as C
import pytest

from ego.planner import PlannerConfig
from ego.planner.orders import Frame, candidate_orders
from ego.planner.qp import LethargyQP
from ego.planner.situation import read_situation
from ego.planner.solvers import QpsolversBackend
from ego.types import EgoState


def _meeting_margin(tr, car) -> float:
    """Smallest time (s) to meeting an oncoming car, over the samples with any part of the ego
    in the left lane: bumper gap / closing speed (inf if the ego never uses the left lane
    ahead of the car)."""
    xc = car["x"] + car["vx"] * (tr.t - tr.t[0])
    gap = xc - tr.x - C.HALF
    m = C.in_left(tr) & (gap > 0)
    return float(np.min(gap[m] / (tr.vx[m] - car["vx"]))) if m.any() else np.inf


def test_oncoming_far_away_goes_first_with_its_time_margin():
    car = C.oncoming(1000.0)
    r = C.planner().plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader(), car]), None)
    assert r.accepted and r.order == "L1/O0/A0", r.reason
    assert C.in_left(r.trajectory).any()
    assert _meeting_margin(r.trajectory, car) >= PlannerConfig().margins.tau_onc


def test_ego_first_uses_the_gap_down_to_its_margin():
    """The ego-first constraints act only while the footprint is in the oncoming lane: at the
    closest oncoming distance that still allows "ego first", the plan leaves the oncoming lane
    close to tau_onc before the meeting (not a whole window earlier), and never later."""
    cfg = PlannerConfig.from_flat(unseen_oncoming=False)
    tau = cfg.margins.tau_onc
    accepted = []
    for xo in np.arange(500.0, 1000.0, 20.0):
        car = C.oncoming(float(xo))
        r = C.planner(cfg).plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader(), car]), None)
        if r.accepted and r.order == "L1/O0/A0":
            accepted.append((xo, _meeting_margin(r.trajectory, car)))
    assert accepted, "ego first never accepted"
    xo_min, margin = accepted[0]
    assert xo_min > 500.0, "already feasible at the closest distance tried: no test"
    assert all(m >= tau for _, m in accepted)
    # 20 m of distance is 0.5 s at ~44 m/s of closing; the cone adds at most ramp_time
    assert margin <= tau + cfg.margins.ramp_time + 0.6, (xo_min, margin)


@pytest.mark.parametrize("x_onc", [97.0, 160.0])
def test_let_the_oncoming_car_pass_then_go_from_the_acc_gap(x_onc):
    """Following at the ACC gap (ego 13.5 m/s, leader 13 m/s 30 m ahead, set speed 24) with an
    oncoming car at 20 m/s 3 m behind or 60 m ahead of the ego: the "oncoming car first" order
    is feasible, and the ego enters the left lane only after the car has passed it."""
    car = C.oncoming(x_onc, v=20.0)
    pl = C.planner(set_speed=24.0)
    r = pl.plan(0.0, C.seed_ego(v=13.5), C.snapshot(0.0, [C.leader(130.0, v=13.0), car]), None)
    assert r.accepted and r.order == "L1/O1/A0", r.reason
    tr = r.trajectory
    left = C.in_left(tr)
    assert left.any()
    xc = car["x"] + car["vx"] * tr.t
    assert np.all(xc[left] < tr.x[left] - C.HALF)       # the car is already behind the ego


def test_adjacent_car_gaps_from_the_acc_gap():
    """One-way road, ego following at the ACC gap: a faster adjacent car level with the ego is
    followed into the left lane ("behind A"); one far behind is passed ahead of ("ahead of A")."""
    for xa, va, ahead in ((100.0, 24.0, True), (-150.0, 26.0, False)):
        car = C.adjacent(xa, va)
        pl = C.planner(layout="one_way", set_speed=24.0)
        r = pl.plan(0.0, C.seed_ego(v=13.5), C.snapshot(0.0, [C.leader(130.0, v=13.0), car]), None)
        assert r.accepted, (xa, r.reason)
        tr = r.trajectory
        left = C.in_left(tr)
        assert left.any()
        xa_t = car["x"] + car["vx"] * tr.t
        rel = (tr.x - xa_t)[left]
        if ahead:
            assert rel.max() < -C.HALF - PlannerConfig().margins.m_lon        # behind A
        else:
            assert rel.min() > C.HALF + PlannerConfig().margins.m_lon         # ahead of A


def test_oncoming_in_between_passes_first_and_the_ego_waits():
    car = C.oncoming(300.0)
    r = C.planner().plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader(), car]), None)
    assert r.accepted and r.order == "L1/O1/A0", r.reason
    tr = r.trajectory
    xc = car["x"] + car["vx"] * tr.t
    left = C.in_left(tr)
    assert np.all(xc[left] < tr.x[left] - C.HALF)


def _clear_of(tr, cars) -> bool:
    """The footprints of the ego and of every car (constant speed) never overlap over the
    horizon (the tail apart)."""
    horizon = tr.t <= tr.t[-1] - PlannerConfig().output.tail_time
    for c in cars:
        xc = c["x"] + c["vx"] * tr.t
        gx = np.abs(tr.x - xc) - 0.5 * (C.EGO_LENGTH + c.get("length", 4.6))
        gy = np.abs(tr.y - c["y"]) - 0.5 * (C.EGO_WIDTH + 1.8)
        if np.maximum(gx, gy)[horizon].min() <= 0.0:
            return False
    return True


@pytest.mark.parametrize("x2, v2, first", [(200.0, 15.0, "L2"),     # close: both at once
                                            (400.0, 15.0, "L1")])   # far: one by one
def test_second_leader(x2, v2, first):
    cars = [C.leader(160.0), C.leader(x2, v=v2, id="lead2")]
    r = C.planner().plan(0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
    assert r.accepted and r.order.startswith(first), r.reason
    assert _clear_of(r.trajectory, cars)


# three leaders too close together to return between them, the middle one a 16.5 m truck
COLUMN = [C.leader(160.0), C.leader(200.0, id="l2", length=16.5), C.leader(245.0, id="l3")]


def test_behind_a_column_the_reason_is_why_the_column_cannot_be_passed():
    """Found with a batch of platoons: every call behind a column of close leaders reported
    `next_leader` (no room to return between the first two), although passing the whole column
    was refused for its time in the left lane. The reason is the whole column's now; a longer
    allowed stay in the left lane, and a sight distance that covers it, pass the column, clear
    of all three."""
    r = C.planner().plan(0.0, C.seed_ego(), C.snapshot(0.0, COLUMN), None)
    assert not r.accepted
    assert r.code == "occupancy", r.reason
    assert "L1: no room to return before leader 2" in r.reason     # still listed
    longer = PlannerConfig.from_flat(max_time_in_left=35.0, detection_range=2000.0)
    r = C.planner(longer).plan(0.0, C.seed_ego(), C.snapshot(0.0, COLUMN), None)
    assert r.accepted and r.order.startswith("L3/"), r.reason
    assert _clear_of(r.trajectory, COLUMN)


def test_behind_two_close_leaders_a_near_oncoming_car_is_the_reason():
    cars = COLUMN[:2] + [C.oncoming(500.0)]
    r = C.planner().plan(0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
    assert not r.accepted
    assert r.code == "oncoming_ahead", r.reason


def test_the_unseen_car_beyond_the_detection_range_comes_after():
    """Letting every oncoming car seen pass first does not make the road beyond the detection
    range empty: with unseen_oncoming a car just out of range still has to be met."""
    cars = [C.leader()] + C.stream(260.0, 3, 120.0)
    lax = C.planner(PlannerConfig.from_flat(unseen_oncoming=False, detection_range=600.0))
    ok = lax.plan(0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
    assert ok.accepted and ok.order.endswith("O3/A0"), ok.reason
    r = C.planner(PlannerConfig.from_flat(detection_range=600.0)).plan(
        0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
    assert not (r.accepted and r.order.endswith("O3/A0"))


@pytest.mark.parametrize("detection", [300.0, 450.0, 800.0])
def test_with_no_oncoming_car_in_sight_one_may_still_come(detection):
    """Found with a short sensor range: with no oncoming car seen, the planner took the road
    beyond its detection range for empty, and its passes met a car just out of range at a time
    to contact of 0.02 s. The unseen car at the detection range, at the speed limit, is now
    assumed then too: the pass keeps its margin from it (tau_onc) or waits. On a one-way road
    nothing comes the other way."""
    ego = C.seed_ego()
    unseen = C.oncoming(ego.x + detection, v=25.0)          # at the speed limit
    snap = C.snapshot(0.0, [C.leader()])
    blind = C.planner(PlannerConfig.from_flat(detection_range=detection, unseen_oncoming=False))
    cfg = PlannerConfig.from_flat(detection_range=detection)
    r = C.planner(cfg).plan(0.0, ego, snap, None)
    assert r.accepted == (detection == 800.0), r.reason
    if r.accepted:
        assert _meeting_margin(r.trajectory, unseen) >= cfg.margins.tau_onc
    else:
        lax = blind.plan(0.0, ego, snap, None)
        assert lax.accepted and _meeting_margin(lax.trajectory, unseen) < 0.1
    assert C.planner(cfg, layout="one_way").plan(0.0, ego, snap, None).accepted


def test_going_first_at_full_speed_when_the_gap_needs_it():
    """70 vs 54 km/h, gap 40 m, v_max 80 km/h, a 20 m/s oncoming car: at 540 m it leaves just
    enough time to go first at (almost) full speed, still with the margin at the meeting; at
    420 m there is no such plan. (The tangent band of the acceleration limit is narrow far from
    its linearisation point: the plan is linearised on the nominal profile, then at its own
    solution; a full-acceleration profile is the fallback.)"""
    cfg = PlannerConfig.from_flat(v_max=22.22, unseen_oncoming=False)
    near, far = C.oncoming(560.0), C.oncoming(680.0)
    r = C.planner(cfg, set_speed=19.44).plan(
        0.0, C.seed_ego(v=19.44), C.snapshot(0.0, [C.leader(140.0), far]), None)
    assert r.accepted and r.order.endswith("O0/A0"), r.reason
    assert r.trajectory.vx.max() > 0.98 * 22.22             # the gap needs almost v_max
    assert _meeting_margin(r.trajectory, far) >= cfg.margins.tau_onc
    r = C.planner(cfg, set_speed=19.44).plan(
        0.0, C.seed_ego(v=19.44), C.snapshot(0.0, [C.leader(140.0), near]), None)
    assert not (r.accepted and r.order.endswith("O0/A0"))


def _candidates(cars, cfg, ego=None):
    pl = C.planner(cfg)
    ego = ego or C.seed_ego()
    sit = read_situation(0.0, ego, C.snapshot(0.0, cars), None, pl.road, pl.lE, pl.wE, pl.vref,
                         (), cfg)
    fr = Frame(C.W, 25.0, pl.lE, pl.wE, pl.vref, pl.v_max, cfg.limits.max_time_in_left, True)
    return candidate_orders(sit, fr, cfg)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_screens_only_reject_infeasible_orders(seed):
    """The screens are necessary conditions: every order they reject is infeasible for
    Clarabel too (the same QP, solved without any screen)."""
    rng = np.random.default_rng(seed)
    cars = [C.leader()] + [C.oncoming(float(x), id=f"o{i}")
                           for i, x in enumerate(150.0 + np.cumsum(rng.exponential(130.0, 6)))]
    cfg = PlannerConfig.from_flat(max_gaps=99, max_candidates=99, detection_range=1500.0)
    _, rejected = _candidates(cars, cfg)
    screened = {r.order for r in rejected if r.code in ("oncoming_ahead", "oncoming_passing")}
    assert screened, "nothing screened: the test would not test anything"
    every, _ = _candidates(cars, cfg.replace(screen_orders=False))
    solver = QpsolversBackend(cfg, "clarabel")
    tested = 0
    for cand in every:
        if cand.name not in screened:
            continue
        qp = LethargyQP(cand.data.key())
        zbar = np.full(len(cand.data.s), cand.data.zref)
        zbar[0] = cand.data.z0
        for z in (zbar, 1.0 / np.maximum(np.sqrt(1.0 / cand.data.z0 ** 2 + 1.6 * cand.data.s),
                                         1.0 / cand.data.z_lo.min())):
            sol = solver.solve(qp, *qp.assemble(cand.data, np.clip(z, cand.data.z_lo, 2.0), cfg))
            assert sol.status != "solved", cand.name
        tested += 1
    assert tested >= 3


def test_a_call_in_a_dense_stream_is_bounded_and_reproducible():
    """A car every 3 s within the detection range: each call spends at most the iteration
    budget, and the same call gives the same plan (counted iterations, no wall-time caps)."""
    cfg = PlannerConfig()
    cars = [C.leader(180.0)] + C.stream(150.0, 15, 65.0)
    results = []
    for _ in range(2):
        pl = C.planner(cfg)
        ego, prev, out = C.seed_ego(v=22.0), None, []
        for k in range(5):
            t = 2.0 * k
            r = pl.plan(t, ego, C.snapshot(t, C.propagate(cars, t)), prev)
            assert r.iterations <= cfg.solve.iteration_budget
            out.append((r.status, r.order, r.iterations,
                        None if r.trajectory is None else r.trajectory.y.tobytes()))
        results.append(out)
    assert results[0] == results[1]


def test_finding_2_braking_leader_plan_keeps_the_acceleration_limit():
    """Ego 8.5 m/s, leader 8 m/s 30 m ahead, set speed 22, empty road: with OSQP's own default
    tolerances (1e-3), the accepted plan keeps ax <= ax_max within 0.01 m/s^2."""
    cfg = PlannerConfig.from_flat(osqp_eps_abs=1e-3, osqp_eps_rel=1e-3)
    pl = C.planner(cfg)
    ego = EgoState(100.0, -1.75, 0.0, 8.5, 0.0, 0.0)
    r = pl.plan(0.0, ego, C.snapshot(0.0, [C.leader(130.0, v=8.0)]), None)
    assert r.accepted, r.reason
    bad = C.limit_violations(r.trajectory, cfg, pl.v_max)
    assert bad["ax"] <= 0.01 and bad["ay"] <= 0.01, bad
