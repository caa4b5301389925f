"""Oncoming (two_way) and adjacent (one_way) traffic: order / gap choice, verified plans."""
import numpy as np
import pytest

from ego.planner import OvertakePlanner, PlannerConfig
from ego.planner import cases as C

HALF = 0.5 * (C.EGO_LENGTH + 4.6)        # m, CG-to-CG distance at bumper contact


def _plan(cars, layout="two_way", cfg=None, ego=None):
    pl = OvertakePlanner(cfg or PlannerConfig(), C.road(layout), C.EGO_LENGTH, C.EGO_WIDTH,
                         C.SET_SPEED)
    return pl.plan(0.0, ego or C.seed_ego(), C.snapshot(0.0, cars), None)


def _in_left(tr):
    return tr.y + 0.5 * C.EGO_WIDTH > 0.0          # some part of the ego in the left lane


def _min_clearance(tr, car):
    """Smallest footprint separation (max of the x and y gaps) to a constant-speed car."""
    xc = car["x"] + car["vx"] * (tr.t - tr.t[0])
    gx = np.abs(tr.x - xc) - HALF
    gy = np.abs(tr.y - car["y"]) - 0.5 * (C.EGO_WIDTH + 1.8)
    return np.maximum(gx, gy).min()


def test_oncoming_too_close_is_rejected_with_reason():
    # ego 30 m behind the leader (inside the overtaking window): "O first" is impossible and
    # an oncoming car 200 m ahead leaves no time to go first
    r = _plan([C.leader(130.0), C.oncoming(300.0)])
    assert not r.accepted and r.trajectory is None
    assert r.status == "infeasible"
    assert "oncoming" in r.reason or "infeasible" in r.reason


def test_oncoming_far_away_goes_first():
    car = C.oncoming(1000.0)
    r = _plan([C.leader(), car], cfg=PlannerConfig(detection_range=1000.0))
    assert r.accepted and r.status == "solved", r.reason
    assert r.extra["order"].endswith("O0/A0")            # ego first
    tr = r.trajectory
    assert _in_left(tr).any()
    # back in the own lane before meeting the car, with the verification margins
    xc = car["x"] + car["vx"] * (tr.t - tr.t[0])
    assert not np.any(_in_left(tr) & (xc - tr.x < HALF))
    assert _min_clearance(tr, car) > 0.0


def test_oncoming_already_passed_is_ignored():
    r = _plan([C.leader(), C.oncoming(90.0)])           # 10 m behind the ego, driving away
    assert r.accepted and r.status == "solved", r.reason
    assert _in_left(r.trajectory).any()


def test_oncoming_in_between_passes_first():
    car = C.oncoming(300.0)
    r = _plan([C.leader(), car])
    assert r.accepted and r.status == "solved", r.reason
    assert r.extra["order"].endswith("O1/A0")            # O passes first
    tr = r.trajectory
    xc = car["x"] + car["vx"] * (tr.t - tr.t[0])
    left = _in_left(tr)
    assert left.any()
    # the ego uses the left lane only once the oncoming car is behind it
    assert np.all(xc[left] < tr.x[left] - HALF)
    assert _min_clearance(tr, car) > 0.0
    assert tr.vx.min() < 17.0                              # it waited (slowed down) for O


@pytest.mark.parametrize("xa, va, order", [(100.0, 22.0, "A0"),    # level, faster: behind it
                                            (60.0, 25.0, "A1")])   # behind, fast: ahead of it
def test_adjacent_car_gap_chosen_and_verified(xa, va, order):
    car = C.adjacent(xa, va)
    r = _plan([C.leader(), car], layout="one_way")
    assert r.accepted and r.status == "solved", r.reason
    assert r.extra["order"].endswith(order)
    tr = r.trajectory
    left = _in_left(tr)
    assert left.any()
    xa_t = car["x"] + car["vx"] * (tr.t - tr.t[0])
    rel = (tr.x - xa_t)[left]
    if order == "A0":
        assert rel.max() < -HALF                            # behind A while in the left lane
    else:
        assert rel.min() > HALF                             # ahead of A
    assert _min_clearance(tr, car) > 0.0
    # the leader is passed: back in the own lane ahead of it
    xl = 160.0 + 15.0 * (tr.t - tr.t[0])
    last = np.flatnonzero(left)[-1]
    assert tr.x[last] - xl[last] > HALF


@pytest.mark.parametrize("x2, v2, order", [(200.0, 15.0, "L2"),     # 40 m apart: both at once
                                            (200.0, 19.0, "L1"),     # faster: return between
                                            (400.0, 15.0, "L1")])    # beyond the horizon
def test_second_leader(x2, v2, order):
    cars = [C.leader(160.0), C.leader(x2, v=v2, id="lead2")]
    r = _plan(cars)
    assert r.accepted and r.status == "solved", r.reason
    assert r.extra["order"].startswith(order)
    tr = r.trajectory
    horizon = tr.t <= tr.t[-1] - PlannerConfig().tail_time
    for c in cars:
        sub = type(tr)(tr.t[horizon], tr.x[horizon], tr.y[horizon], tr.vx[horizon],
                       tr.vy[horizon], tr.ax[horizon])
        assert _min_clearance(sub, c) > 0.0
    assert tr.y[-1] == pytest.approx(-1.75, abs=1e-3)
    left = _in_left(tr)
    last = np.flatnonzero(left)[-1]
    passed = cars if order == "L2" else cars[:1]
    for c in passed:      # back in the own lane only ahead of every leader it overtook
        assert tr.x[last] > c["x"] + c["vx"] * tr.t[last] + HALF


def test_ego_first_screen_only_skips_infeasible_qps(monkeypatch):
    """The pre-QP screen of "ego first" is a necessary condition: wherever it skips the order,
    the unscreened QP (solved with Clarabel) is infeasible too."""
    cfg = PlannerConfig(detection_range=2000.0, solver="clarabel")
    skipped = []
    for xo in (500.0, 600.0, 700.0, 800.0, 900.0):
        r = _plan([C.leader(), C.oncoming(xo)], cfg=cfg)
        why = r.reason + " ".join(r.extra.get("rejected", []))
        if "O0/A0: oncoming too close" in why:
            skipped.append(xo)
    assert skipped, "no distance screened: the test would not test anything"
    monkeypatch.setattr(OvertakePlanner, "_screen_ego_first", lambda *a: True)
    monkeypatch.setattr(OvertakePlanner, "_screen_times", lambda *a: True)
    for xo in skipped:
        pl = OvertakePlanner(cfg, C.road(), C.EGO_LENGTH, C.EGO_WIDTH, C.SET_SPEED)
        r = pl.plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader(), C.oncoming(xo)]), None)
        why = r.reason + " ".join(r.extra.get("rejected", []))
        assert "L1/O0/A0: QP infeasible" in why, (xo, why)


@pytest.mark.parametrize("fast", [False, True])
def test_r4_needs_relinearisation_at_full_speed(fast):
    """planner.md §4 case R4 (70 vs 54 km/h, gap 40 m, 20 m/s oncoming car 450 m away, v_max
    80 km/h): infeasible with C3 linearised around vref, feasible at full 80 km/h once
    linearised on a full-acceleration profile."""
    cfg = PlannerConfig(detection_range=1000.0, v_max=22.22, fast_relin=fast)
    pl = OvertakePlanner(cfg, C.road(), C.EGO_LENGTH, C.EGO_WIDTH, 19.44)
    car = C.oncoming(550.0)
    r = pl.plan(0.0, C.seed_ego(v=19.44), C.snapshot(0.0, [C.leader(140.0), car]), None)
    if not fast:
        assert not r.accepted and "O0/A0: QP infeasible" in r.reason
        return
    assert r.accepted and r.extra["order"].endswith("O0/A0"), r.reason
    tr = r.trajectory
    assert tr.vx.max() == pytest.approx(22.22, abs=0.05)
    assert _min_clearance(tr, car) > 0.0
