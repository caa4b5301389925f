"""Dense oncoming traffic (bounded planner calls) and two leaders (smooth plans): the time
screen, ramp pruning, the unseen oncoming car, the platoon and horizon rules."""
import numpy as np
import pytest

from ego.planner import OvertakePlanner, PlannerConfig
from ego.planner import cases as C

HALF = 0.5 * (C.EGO_LENGTH + 4.6)


def _planner(cfg=None, layout="two_way"):
    return OvertakePlanner(cfg or PlannerConfig(), C.road(layout), C.EGO_LENGTH, C.EGO_WIDTH,
                           C.SET_SPEED)


def _stream(x0, n, spacing, v=22.0, jitter=None):
    xs = x0 + spacing * np.arange(n)
    if jitter is not None:
        xs = xs + jitter
    return [C.oncoming(float(x), v=v, id=f"o{i}") for i, x in enumerate(xs)]


def _why(r):
    return "; ".join([r.reason] + list(r.extra.get("rejected", [])))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_time_screen_only_skips_infeasible_qps(seed, monkeypatch):
    """The time screen is a necessary condition: each candidate it skips is also found
    infeasible by the QP (Clarabel, screen off). The older "ego first" screen is switched
    off so that the time screen sees the "ego first" orders too."""
    monkeypatch.setattr(OvertakePlanner, "_screen_ego_first", lambda *a: True)
    rng = np.random.default_rng(seed)
    cars = [C.leader()] + _stream(150.0, 6, 0.0, jitter=np.cumsum(rng.exponential(110.0, 6)))
    base = dict(solver="clarabel", max_gaps=99, max_candidates=99, unseen_oncoming=False,
                detection_range=1500.0)
    r = _planner(PlannerConfig(**base)).plan(0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
    skipped = [w.split(":")[0] for w in _why(r).split("; ") if "no time window" in w]
    assert skipped, "nothing screened: the test would not test anything"
    r2 = _planner(PlannerConfig(**base, screen_orders=False)).plan(
        0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
    why2 = _why(r2)
    for name in skipped[:5]:
        assert f"{name}: QP infeasible" in why2, (name, why2[:400])


def test_ramp_pruning_keeps_the_solution():
    cars = [C.leader()] + _stream(700.0, 5, 120.0)
    res = {}
    for prune in (False, True):
        pl = _planner(PlannerConfig(solver="clarabel", prune_ramps=prune, detection_range=1500.0))
        r = pl.plan(0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
        assert r.accepted, r.reason
        res[prune] = (r.extra["order"], pl._last.sol, len(pl._last.data.ramp_c))
    assert res[True][0] == res[False][0]
    assert res[True][2] < res[False][2]                  # some rows dropped
    a, b = res[True][1], res[False][1]
    assert abs(a.obj - b.obj) / max(abs(b.obj), 1.0) < 1e-5
    assert np.max(np.abs(a.Y - b.Y)) < 1e-3


@pytest.mark.parametrize("spacing", [65.0, 90.0])
def test_dense_stream_calls_are_bounded(spacing):
    """A 1200 veh/h-like stream (a car every 3-4 s) within the detection range: few QPs are
    solved (the screen and max_gaps), so a call costs a bounded number of iterations."""
    cfg = PlannerConfig()
    pl = _planner(cfg)
    cars = [C.leader(180.0)] + _stream(150.0, 15, spacing)
    ego, prev = C.seed_ego(v=22.0), None
    for k in range(6):
        t = 2.0 * k
        r = pl.plan(t, ego, C.snapshot(t, C.propagate(cars, t)), prev)
        assert r.status in ("solved", "infeasible", "kept_previous", "abort"), r.reason
        assert r.iterations <= 3 * cfg.max_gaps * 300, r.iterations
        assert r.solve_ms < 1000.0
        n_solved = len([w for w in _why(r).split("; ") if ": QP " in w or "verification" in w])
        assert n_solved <= cfg.max_gaps * 3


def test_letting_every_seen_car_pass_needs_the_unseen_one():
    """'O first' for every oncoming car seen would rely on an empty road beyond the detection
    range; with unseen_oncoming a car just out of range comes after them."""
    cars = [C.leader()] + _stream(260.0, 3, 120.0)
    ok = _planner(PlannerConfig(unseen_oncoming=False, detection_range=600.0)).plan(
        0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
    assert ok.accepted and ok.extra["order"].endswith("O3/A0"), ok.reason
    r = _planner(PlannerConfig(detection_range=600.0)).plan(
        0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
    assert not (r.accepted and r.extra.get("order", "").endswith("O3/A0"))


def _replan(cars, t_end, cfg=None):
    pl = _planner(cfg)
    ego, prev, out = C.seed_ego(), None, []
    for k in range(int(t_end / 2.0) + 1):
        t = 2.0 * k
        if prev is not None:
            ego = C.ego_on(prev, t)
        r = pl.plan(t, ego, C.snapshot(t, C.propagate(cars, t)), prev)
        assert r.accepted, (t, r.reason)
        out.append((t, r, pl._last.leader_id if pl._last else None))
        prev = r.trajectory
    return out


def test_two_leaders_far_apart_are_overtaken_one_by_one_smoothly():
    """Report §5.2.1 / seed_infinite_time: leaders 260 m apart. The plan returns between them
    (no platoon of both, no stay in lane 2 from the first to the last); the passed leader
    stays the frame leader until its window is cleared, so the return is the planned smooth
    one, not a step forced by the box."""
    cars = [C.leader(160.0, id="lead1"), C.leader(420.0, id="lead2")]
    seq = _replan(cars, 30.0)
    for t, r, _ in seq:
        if r.status == "solved":
            assert r.extra["order"].startswith("L1/"), (t, r.extra["order"])
    # reference: smooth everywhere along the executed pieces
    ys, ts = [], []
    for (t, r, _), nxt in zip(seq, seq[1:] + [(None,) * 3]):
        tr = r.trajectory
        sel = tr.t < (nxt[0] if nxt[0] is not None else tr.t[-1] + 1)
        ts.append(tr.t[sel])
        ys.append(tr.y[sel])
    t_all, y_all = np.concatenate(ts), np.concatenate(ys)
    vy = np.diff(y_all) / np.diff(t_all)
    ay = np.diff(vy) / np.diff(t_all[1:])
    assert np.abs(vy).max() < 1.5
    assert np.abs(ay).max() < 1.5
    # back in the own lane between the two leaders
    between = (t_all > 12.0) & (t_all < 30.0)
    assert np.any(between & (np.abs(y_all + 1.75) < 0.05))
    assert y_all.min() > -1.75 - 0.1                      # no undershoot below the lane centre
    # lead1 remained the frame leader while its window was not cleared: the switch to lead2
    # happens with the ego already back in its lane (inside the own-lane box)
    leaders = [lid for _, _, lid in seq]
    k = leaders.index("lead2")
    assert k > leaders.index("lead1") + 3
    assert seq[k][1].trajectory.y[0] < -1.75 + 0.62


def test_critical_zone_pulls_to_the_lane2_centre():
    r = _planner().plan(0.0, C.seed_ego(), C.snapshot(0.0, [C.leader()]), None)
    tr = r.trajectory
    beside = np.abs(tr.x - (160.0 + 15.0 * tr.t)) < HALF
    assert beside.any()
    assert tr.y[beside].min() > 1.5                      # lane-2 centre is +1.75 m
    assert tr.y.max() < 1.75 + 0.1
    weak = _planner(PlannerConfig(w_y_crit=0.1)).plan(0.0, C.seed_ego(),
                                                      C.snapshot(0.0, [C.leader()]), None)
    assert weak.trajectory.y.max() < tr.y.max()


def test_next_leader_at_the_same_speed_caps_the_horizon():
    """Stay behind the next leader (not overtaken) over a grid that ends behind it: before,
    a same-speed leader inside the s-horizon made the 'L1' QP infeasible."""
    cars = [C.leader(160.0), C.leader(400.0, id="lead2")]
    pl = _planner()
    r = pl.plan(0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
    assert r.accepted and r.extra["order"].startswith("L1/"), r.reason
    lf = HALF + PlannerConfig().m_lon + PlannerConfig().tau_f * (C.SET_SPEED - 15.0)
    assert pl._last.s[-1] <= 300.0 - lf + 1e-9
