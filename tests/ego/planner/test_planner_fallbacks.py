"""Fallbacks: solver faults, keeping the previous plan (re-checked on the measured states),
aborts. No exception escapes a planner call."""
import numpy as np
import planner_cases as C
import pytest

from ego.planner import PlannerConfig, solvers
from ego.types import EgoState


def test_v_max_below_the_leader_is_rejected():
    r = C.planner(PlannerConfig.from_flat(v_max=14.0)).plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader()]), None)
    assert not r.accepted and r.trajectory is None
    assert r.code == "speed_limit" and "v_max" in r.reason


def test_solver_raising_gives_error_status(monkeypatch):
    def boom(self, *a, **k):
        raise RuntimeError("solver exploded")
    monkeypatch.setattr(solvers.OsqpBackend, "solve", boom)
    r = C.planner().plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader()]), None)
    assert not r.accepted and r.status == "error" and "solver exploded" in r.reason
    assert r.code == "error" and r.trajectory is None


def test_solver_returning_nan_is_an_error(monkeypatch):
    orig = solvers.OsqpBackend.solve

    def nan(self, qp, *a, **k):
        sol = orig(self, qp, *a, **k)
        sol.x[:] = np.nan
        sol.Y[:] = np.nan
        return sol
    monkeypatch.setattr(solvers.OsqpBackend, "solve", nan)
    r = C.planner().plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader()]), None)
    assert not r.accepted and r.trajectory is None


def test_unexpected_exception_never_escapes(monkeypatch):
    import ego.planner.planner as P
    monkeypatch.setattr(P, "read_situation", lambda *a, **k: 1 / 0)
    r = C.planner().plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader()]), None)
    assert r.status == "error" and "ZeroDivisionError" in r.reason and not r.accepted


def test_previous_plan_kept_while_it_verifies_and_dropped_once_unsafe(monkeypatch):
    pl = C.planner()
    r0 = pl.plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader()]), None)
    assert r0.accepted
    t = 2.0
    ego = C.ego_on(r0.trajectory, t)

    def boom(self, *a, **k):
        raise RuntimeError("solver down")
    monkeypatch.setattr(solvers.OsqpBackend, "solve", boom)
    r = pl.plan(t, ego, C.snapshot(t, C.propagate([C.leader()], t)), r0.trajectory)
    assert r.accepted and r.status == "kept_previous"
    assert r.trajectory is r0.trajectory and "solver down" in r.reason
    # an oncoming car met while the plan is in the left lane makes it unsafe
    cars = C.propagate([C.leader()], t) + [C.oncoming(ego.x + 280.0)]
    r = pl.plan(t, ego, C.snapshot(t, cars), r0.trajectory)
    assert not r.accepted and r.drop_previous and "previous plan rejected" in r.reason


def test_previous_plan_is_rechecked_with_the_measured_braking():
    """The same previous plan and the same positions: with the leader at constant speed it is
    kept; with the leader measured braking at 6 m/s^2 it is dropped (the prediction uses the
    measured acceleration, not a constant-speed extrapolation)."""
    pl = C.planner(PlannerConfig.from_flat(fallback_solver=None))
    r0 = pl.plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader()]), None)
    assert r0.accepted
    t = 2.0
    ego = C.ego_on(r0.trajectory, t)
    # block new plans so that only the fallback is exercised
    far = C.planner()
    far.strategy.solve = lambda *a, **k: type("O", (), {"code": "budget", "detail": "x", "sol": None})()
    lead = C.propagate([C.leader()], t)[0]
    kept = far.plan(t, ego, C.snapshot(t, [lead]), r0.trajectory)
    assert kept.status == "kept_previous", kept.reason
    braking = far.plan(t, ego, C.snapshot(t, [dict(lead, ax=-6.0)]), r0.trajectory)
    assert not braking.accepted and braking.drop_previous, braking.reason


def test_abort_when_a_started_overtake_can_no_longer_be_completed():
    """Ego in the left lane 10 m behind the leader's CG; an oncoming car appears 250 m ahead:
    no QP plan exists, the abort brakes, returns behind the leader and verifies."""
    ego = EgoState(150.0, 1.75, 0.0, 19.44, 0.0, 0.0)
    car = C.oncoming(400.0)
    r = C.planner().plan(0.0, ego, C.snapshot(0.0, [C.leader(), car]), None)
    assert r.status == "abort" and r.accepted and "unverified" not in r.reason, r.reason
    tr = r.trajectory
    assert tr.y[-1] == pytest.approx(-1.75, abs=1e-6)
    xl = 160.0 + 15.0 * tr.t
    back = tr.y + 0.5 * C.EGO_WIDTH <= 0.0
    first_back = np.flatnonzero(back)[0]
    assert tr.x[first_back] < xl[first_back] - C.HALF            # behind the leader
    xo = car["x"] + car["vx"] * tr.t
    assert np.all(xo[~back] - tr.x[~back] > C.HALF)
    cfg = PlannerConfig()
    bad = C.limit_violations(tr, cfg, 25.0, ay_max=cfg.fallback.abort_ay_max)
    assert bad["ax"] <= cfg.verify.tol_accel and bad["ay"] <= cfg.verify.tol_accel, bad


def test_in_left_lane_without_leader_returns_to_own_lane():
    r = C.planner().plan(0.0, EgoState(100.0, 1.75, 0.0, 20.0, 0.0, 0.0), C.snapshot(0.0, []), None)
    assert r.accepted and r.status == "abort"
    assert r.trajectory.y[-1] == pytest.approx(-1.75)


def predicted_gap_back_in_lane(tr, lead, t0):
    """Bumper gap (m) from the ego on `tr` to the leader, predicted as the planner does (its
    measured acceleration for 2 s, then constant speed), where the ego shares its lane."""
    tt = tr.t - t0
    ta = np.minimum(tt, 2.0)
    xl = lead["x"] + lead["vx"] * tt + 0.5 * lead["ax"] * ta ** 2 + lead["ax"] * ta * (tt - ta)
    shared = tr.y - 0.5 * C.EGO_WIDTH < lead["y"] + 0.9
    return (xl - tr.x - C.HALF)[shared]


@pytest.mark.parametrize(("oncoming_x", "put_off"), [(700.0, True), (450.0, False)])
def test_an_abort_behind_an_accelerating_leader_comes_back_in_with_a_margin(oncoming_x, put_off):
    """The leader speeds up while the ego, in the left lane 9.6 m behind its rear at 23.7 m/s,
    is about to pass it. Every brake level could return at once, and the mildest is back no
    later than the others; it comes back in 2.5 m behind the leader. The abort keeps m_lon
    (5 m) to it: it puts the return off while the oncoming car leaves time for that (700 m
    away), and otherwise (450 m) returns at once with the hardest brake level."""
    t0 = 6.9
    ego = EgoState(248.8, 1.36, 0.0, 23.7, 0.0, 0.0)
    lead = C.leader(x=248.8 + 9.6 + C.HALF, v=16.0, ax=2.0)
    r = C.planner(set_speed=24.0).plan(t0, ego, C.snapshot(t0, [lead, C.oncoming(oncoming_x)]), None)
    assert r.status == "abort" and r.accepted and "unverified" not in r.reason, r.reason
    gap = predicted_gap_back_in_lane(r.trajectory, lead, t0)
    m_lon = PlannerConfig().margins.m_lon
    if put_off:
        assert "return at +" in r.reason
        assert gap.min() >= m_lon - 1e-6
    else:
        assert "brake a=-3.80)" in r.reason
        assert 4.0 < gap.min() < m_lon                 # the best the oncoming car allows
    tr = r.trajectory
    back = tr.y + 0.5 * C.EGO_WIDTH <= 0.0
    xo = oncoming_x - 20.0 * (tr.t - t0)
    assert np.all(xo[~back] - tr.x[~back] > C.HALF)    # out of the left lane before the car


def test_an_abort_move_keeps_the_heading_limit_at_the_speed_it_is_made_at():
    """A lateral move while braking hard (24 -> 4 m/s at 4 m/s^2), started moving left at
    0.87 m/s and going back right: the heading limit holds at the ego's speed along the move
    (finite differences of the path against the profile's own speed), and the move is a few
    seconds long. The limit used to be taken at the profile's lowest speed with the starting
    lateral speed allowed throughout: no move length kept it, and the last one tried (90 s,
    at 2.5 m/s lateral speed) was returned."""
    from ego.planner.fallback import lateral_move
    cfg = PlannerConfig()
    tg = np.arange(0.0, 30.0 + 0.025, 0.05)
    speed = np.maximum(24.0 - 4.0 * tg, 4.0)                  # m/s
    y, vy, T = lateral_move(tg, -0.57, 0.87, 0.35, -1.75, 0.0, speed, cfg)
    assert T < 10.0
    assert y[0] == pytest.approx(-0.57) and y[-1] == pytest.approx(-1.75)
    heading = np.abs(np.gradient(y, tg)) / speed
    during = (tg > 0.5) & (tg < T)                            # past the starting allowance
    assert heading[during].max() <= cfg.limits.tan_heading
    assert np.abs(vy).max() <= max(0.87, cfg.limits.vy_max)
