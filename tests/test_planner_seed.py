"""Single-leader seed case (report §5.1): real QP solves, every constraint of the plan checked."""

import numpy as np
import pytest

from ego.planner import OvertakePlanner, PlannerConfig
from ego.planner import cases as C
from ego.planner.verify import make_obstacles, verify

W = 3.5
LEAD_V, LEAD_X = 15.0, 160.0


def _plan(cfg=None, ego=None, cars=None, t=0.0, previous=None, planner=None):
    cfg = cfg or PlannerConfig()
    pl = planner or OvertakePlanner(cfg, C.road(), C.EGO_LENGTH, C.EGO_WIDTH, C.SET_SPEED)
    cars = [C.leader()] if cars is None else cars
    r = pl.plan(t, ego or C.seed_ego(), C.snapshot(t, cars), previous)
    return pl, r


@pytest.fixture(scope="module")
def seed():
    return _plan()


def test_seed_plan_accepted(seed):
    pl, r = seed
    assert r.accepted and r.status == "solved", r.reason
    assert r.trajectory is not None
    assert r.iterations > 0 and r.solve_ms > 0
    tr = r.trajectory
    assert tr.t[0] == pytest.approx(0.0)
    assert np.all(np.diff(tr.t) > 0)
    assert np.allclose(np.diff(tr.t), 0.05, atol=1e-9)
    assert tr.x[0] == pytest.approx(100.0, abs=1e-3) and tr.y[0] == pytest.approx(-1.75, abs=1e-3)
    assert tr.vx[0] == pytest.approx(19.44, abs=0.01)     # OSQP eps 1e-3 on z_0 = z(0)


def test_seed_enters_left_lane_and_returns_after_passing(seed):
    _, r = seed
    tr = r.trajectory
    xl = LEAD_X + LEAD_V * (tr.t - tr.t[0])
    beside = np.abs(tr.x - xl) < 0.5 * (C.EGO_LENGTH + 4.6)
    assert beside.any()
    assert np.all(tr.y[beside] > 0.0)                       # CoG in the left lane beside L
    # lateral clearance to the leader while overlapping longitudinally, >= m_lat (0.3 m)
    gap = (tr.y[beside] - 0.5 * C.EGO_WIDTH) - (-1.75 + 0.9)
    assert gap.min() >= 0.3 - 0.01
    in_left = tr.y + 0.5 * C.EGO_WIDTH > 0.0
    last_left = np.flatnonzero(in_left)[-1]
    assert tr.x[last_left] - xl[last_left] > 0.5 * (C.EGO_LENGTH + 4.6) + 5.0   # well ahead
    assert tr.y[-1] == pytest.approx(-1.75, abs=1e-3)
    assert np.all(np.abs(tr.y[-20:] + 1.75) < 1e-2)         # lane-keeping tail


def test_seed_every_constraint_holds(seed):
    pl, r = seed
    cfg, tr = pl.cfg, r.trajectory
    # QP nodes (planner frame): corridor C1, speed C2
    last = pl._last
    d, sol = last.data, last.sol
    tol = 2e-3
    assert np.all(sol.Y >= d.ymin - tol) and np.all(sol.Y <= d.ymax + tol)
    vx = d.vL + 1.0 / sol.z
    assert vx.min() >= d.vL + cfg.eps_speed - 0.01
    assert vx.max() <= C.SET_SPEED + 2.78 + 0.01
    # exact kinematics on the output grid (finite differences of what the controller gets)
    dt = np.diff(tr.t)
    ax = np.diff(tr.vx) / dt
    vy = np.diff(tr.y) / dt
    gam = np.degrees(np.arctan2(vy, tr.vx[:-1]))
    assert ax.max() <= cfg.ax_max * 1.05 and ax.min() >= cfg.ax_min * 1.05
    assert np.abs(vy).max() <= cfg.vy_max * 1.05
    assert np.abs(gam).max() <= cfg.heading_max_deg * 1.05
    # road edges: the footprint stays on the road
    assert np.all(tr.y + 0.5 * C.EGO_WIDTH <= W + 1e-6) and np.all(tr.y - 0.5 * C.EGO_WIDTH >= -W - 1e-6)
    # steering-relevant magnitudes are small (report Fig. 20-21 show a gentle manoeuvre)
    assert np.abs(tr.vy).max() < 1.5
    assert np.abs(tr.ax).max() < 1.0 and np.abs(ax).max() < 1.0
    # the independent a-posteriori check agrees
    snap = C.snapshot(0.0, [C.leader()])
    v = verify(tr, make_obstacles(snap, np.arange(1)), C.EGO_LENGTH, C.EGO_WIDTH, W,
               C.SET_SPEED + 2.78, cfg)
    assert v.ok, v.reason


def test_seed_corridor_is_reported_in_the_road_frame_and_holds(seed):
    _, r = seed
    cor = r.extra["corridor"]
    x, ymin, ymax, yref = (np.asarray(cor[k]) for k in ("x", "ymin", "ymax", "yref"))
    assert np.all(np.diff(x) > 0) and x[0] == pytest.approx(100.0, abs=1e-3)
    # beside the leader the corridor lies in the left lane, elsewhere in the ego lane (Fig. 10)
    beside = np.abs(x - (LEAD_X + LEAD_V * np.interp(x, r.trajectory.x, r.trajectory.t))) < 2.0
    assert beside.any() and np.all(ymin[beside] > 0.0) and np.all(yref[beside] == pytest.approx(W / 2))
    assert ymax.max() <= W and ymin.min() >= -W
    y_plan = np.interp(x, r.trajectory.x, r.trajectory.y)
    assert np.all(y_plan >= ymin - 1e-2) and np.all(y_plan <= ymax + 1e-2)


def test_seed_timings_recorded(seed):
    _, r = seed
    for k in ("constraints_ms", "qp_ms", "extract_ms", "verify_ms"):
        assert r.extra[k] >= 0.0
    assert r.solve_ms >= r.extra["qp_ms"]


def test_replan_sequence_completes_the_overtake():
    """Replanning every 2 s with the ego exactly on the plan: every call gives a usable plan,
    the ego passes the leader and ends in its lane."""
    cfg = PlannerConfig()
    pl = OvertakePlanner(cfg, C.road(), C.EGO_LENGTH, C.EGO_WIDTH, C.SET_SPEED)
    cars = [C.leader()]
    ego, prev = C.seed_ego(), None
    statuses = []
    for k in range(12):
        t = 2.0 * k
        if prev is not None:
            ego = C.ego_on(prev, t)
        r = pl.plan(t, ego, C.snapshot(t, C.propagate(cars, t)), prev)
        statuses.append(r.status)
        assert r.accepted, (t, r.status, r.reason)
        if r.trajectory is not None:
            prev = r.trajectory
    assert "solved" in statuses
    assert ego.x > LEAD_X + LEAD_V * 22.0 + 10.0
    assert ego.y == pytest.approx(-1.75, abs=0.05)


def test_no_leader_and_small_speed_advantage_are_not_accepted():
    _, r = _plan(cars=[])
    assert not r.accepted and r.status == "no_leader" and r.trajectory is None
    _, r = _plan(cars=[C.leader(v=21.0)])                 # vref - vL = 1 < 1.4
    assert not r.accepted and r.status == "skipped" and "set speed" in r.reason
    _, r = _plan(ego=C.seed_ego(v=12.0))                  # ego much slower than the leader
    assert not r.accepted and r.status == "skipped" and "not faster" in r.reason


def test_ego_following_at_leader_speed_is_planned_from_vl_plus_eps():
    """ACC following at vL: the plan starts at vL + eps (planner.md §2.2 clipping)."""
    _, r = _plan(ego=C.seed_ego(v=15.0))
    assert r.accepted, r.reason
    assert r.trajectory.vx[0] == pytest.approx(15.5, abs=0.01)


def test_optional_lateral_acceleration_rows():
    """C6 (planner.md §2.3, optional and approximate: z frozen at zbar)."""
    cfg = PlannerConfig(lat_accel_rows=True, ay_max=0.5)
    pl, r = _plan(cfg=cfg)
    assert r.accepted, r.reason
    tr = r.trajectory
    ay = np.diff(tr.vy) / np.diff(tr.t)
    assert np.abs(ay).max() <= 0.5 * 1.2
    _, r0 = _plan()
    ay0 = np.diff(r0.trajectory.vy) / np.diff(r0.trajectory.t)
    assert np.abs(ay).max() < np.abs(ay0).max() or np.abs(ay0).max() <= 0.5


def test_leader_speed_jitter_reuses_one_qp_size():
    """S is rounded up to s_quantum: a leader speed that jitters by a few cm/s (SUMO) keeps
    one QP size, so replans stay warm and the caches stay small."""
    pl = OvertakePlanner(PlannerConfig(), C.road(), C.EGO_LENGTH, C.EGO_WIDTH, C.SET_SPEED)
    ego, prev = C.seed_ego(), None
    for k, dv in enumerate([0.0, 0.03, -0.02, 0.05, 0.01]):
        t = 2.0 * k
        if prev is not None:
            ego = C.ego_on(prev, t)
        cars = [dict(C.leader(), x=LEAD_X + LEAD_V * t, vx=LEAD_V + dv)]
        r = pl.plan(t, ego, C.snapshot(t, cars), prev)
        assert r.accepted, r.reason
        prev = r.trajectory
    assert len(pl._qps) == 1 and len(pl.backend._cache) == 1
