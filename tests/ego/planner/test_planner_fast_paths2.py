"""The second round of the planner's fast paths (docs/planner.md "The QP"): each gives bit
for bit what the plain computation it replaced gives, checked here against that computation
written out as it was."""

import math

import numpy as np
import osqp.interface
import planner_cases as C
import pytest

from ego.planner import PlannerConfig, screens, solvers
from ego.planner.corridor import Zones, build_corridor, lateral_clear_time
from ego.planner.grid import _linspace_tail
from ego.planner.kernels import interp
from ego.prediction import Prediction


def test_linspace_tail_is_linspace_bit_for_bit():
    rng = np.random.default_rng(1)
    for _ in range(300):
        start = float(rng.uniform(0.0, 10.0))
        stop = start + float(rng.choice([rng.uniform(1e-6, 1.0), rng.uniform(1.0, 500.0)]))
        num = int(rng.integers(2, 200))
        out = np.empty(num - 1)
        _linspace_tail(start, stop, np.arange(0, num, dtype=float)[1:], out)
        assert np.array_equal(out, np.linspace(start, stop, num)[1:])


def _state_at_plain(p: Prediction, t):
    """Prediction.state_at as it was (np.where under errstate, atleast_1d)."""
    tau = np.maximum(np.asarray(t, float) - p.t0, 0.0)
    tau = np.atleast_1d(tau)[:, None]
    v0, a = p.vx[None, :], p.ax[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_stop = np.where(v0 * a < 0.0, -v0 / a, np.inf)
    ta = np.minimum(np.minimum(tau, p.accel_time), t_stop)
    v_end = v0 + a * ta
    return p.x[None, :] + v0 * ta + 0.5 * a * ta ** 2 + v_end * (tau - ta), v_end


def test_prediction_state_at_is_the_plain_formula_bit_for_bit():
    rng = np.random.default_rng(2)
    n = 40
    vx = rng.normal(0.0, 20.0, n)
    ax = rng.choice([0.0, -0.0, 1.0, -1.0], n) * rng.uniform(0.0, 6.0, n)
    vx[:4] = 0.0                                   # standing, with and without acceleration
    p = Prediction(3.0, tuple(f"v{i}" for i in range(n)), rng.normal(0, 500, n),
                   rng.normal(0, 2, n), vx, ax, np.ones(n), np.ones(n), np.full(n, 4.6), 2.5)
    t = 3.0 + np.sort(rng.uniform(-1.0, 40.0, 700))
    for got, want in zip(p.state_at(t), _state_at_plain(p, t), strict=True):
        assert np.array_equal(got, want)
    for tt in (2.0, 3.0, 4.7, 30.0):               # one time: one row
        for got, want in zip(p.state_at(tt), _state_at_plain(p, tt), strict=True):
            assert np.array_equal(got, want[0])


def _clear_time_plain(dy, vy0, ay0, ay_max, jy_max, vy_max, t_max=6.0):
    dt = 0.01
    t = np.arange(0.0, t_max + dt / 2, dt)
    ay = np.minimum(min(ay0, ay_max) + jy_max * t, ay_max)
    vy = np.minimum(vy0 + np.concatenate([[0.0], np.cumsum(0.5 * dt * (ay[1:] + ay[:-1]))]), vy_max)
    y = np.concatenate([[0.0], np.cumsum(0.5 * dt * (vy[1:] + vy[:-1]))])
    k = int(np.searchsorted(y, dy))
    return float(t[min(k, len(t) - 1)])


def test_lateral_clear_time_is_the_plain_integration():
    rng = np.random.default_rng(3)
    for _ in range(200):
        args = (float(rng.uniform(0.0, 4.0)), float(rng.uniform(-1.0, 1.5)),
                float(rng.uniform(-1.0, 2.0)), float(rng.uniform(0.5, 3.0)),
                float(rng.uniform(0.5, 5.0)), float(rng.uniform(0.3, 3.0)))
        assert lateral_clear_time(*args) == _clear_time_plain(*args)


def test_corridor_critical_zone_as_a_run_is_the_mask():
    cfg = PlannerConfig()
    rng = np.random.default_rng(4)
    s = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 20.0, 100))])
    wl, wr = 3.5, 0.5 * 1.87 + cfg.margins.m_road
    for _ in range(100):
        a, b = np.sort(rng.uniform(-50.0, s[-1] + 50.0, 2))
        if rng.random() < 0.3:                     # the zone's ends on nodes
            a, b = (float(v) for v in np.sort(rng.choice(s, 2, replace=False)))
        if rng.random() < 0.2:
            a, b = b, a                            # an empty zone
        z = Zones(a, b, a - 20.0, b + 20.0, float(rng.uniform(4.0, 6.0)), 10.0, 5.0)
        cor = build_corridor(s, wl, z, 1.75, 1.87, 0.05, np.full(len(s), 0.1), cfg)
        crit = (s >= a) & (s <= b)
        assert np.array_equal(cor.crit, crit)
        assert np.array_equal(cor.yref, np.where(crit, 1.5 * wl, 0.5 * wl))
        assert np.array_equal(cor.wy, np.where(crit, cfg.weights.w_y_crit, cfg.weights.w_y))
        ymin = np.full_like(s, wr)
        ymin[crit] = min(z.ymin_crit, 2.0 * wl - wr)
        if 1.75 < ymin[0]:                         # the start widened into the box
            ymin = np.minimum(ymin, 1.75 + 0.05 * s)
        assert np.array_equal(cor.ymin, ymin)
        assert np.isneginf(cor.t_lo).all() and np.isposinf(cor.t_hi).all()


def test_time_windows_give_the_same_bounds_without_their_sources(monkeypatch):
    """On the candidates of real plans (oncoming streams, a second leader): the bounds of the
    screen's fast call are those of the call that also names what set them."""
    orig = screens.time_windows
    seen = []

    def both(cor, bounds, cfg, sources=True):
        fast = orig(cor, bounds, cfg, sources=False)
        full = orig(cor, bounds, cfg)
        for i in (0, 1, 4):
            assert np.array_equal(fast[i], full[i])
        assert fast[5] == full[5] and fast[2] is None and fast[3] is None
        seen.append(len(cor.ramps))
        return orig(cor, bounds, cfg, sources)

    monkeypatch.setattr(screens, "time_windows", both)
    for cars in ([C.leader()] + C.stream(300.0, 4, 120.0),
                 [C.leader(), C.leader(x=200.0, id="l2"), C.oncoming(700.0)]):
        pl, ego, prev = C.planner(), C.seed_ego(), None
        for k in range(4):
            r = pl.plan(2.0 * k, ego, C.snapshot(2.0 * k, C.propagate(cars, 2.0 * k)), prev)
            if r.accepted:
                prev = r.trajectory
                ego = C.ego_on(prev, 2.0 * (k + 1))
    assert seen and max(seen) > 0                  # candidates with ramps were screened


def test_interp_kernel_is_np_interp():
    rng = np.random.default_rng(5)
    xp = np.sort(rng.uniform(0.0, 100.0, 101))
    fp = rng.normal(size=101)
    x = rng.uniform(-10.0, 110.0, 900)
    assert np.array_equal(interp(x, xp, fp), np.interp(x, xp, fp))
    for xs in (-5.0, 0.0, float(xp[7]), 55.5, 200.0):
        assert interp(xs, xp, fp) == np.interp(xs, xp, fp)
    assert interp(0.3, [0.1, 0.7], [2.0, 5.0]) == np.interp(0.3, [0.1, 0.7], [2.0, 5.0])
    assert not math.isnan(interp(0.3, [0.1, 0.7], [2.0, 5.0]))


def test_osqp_algebra_is_the_default_one():
    assert solvers._algebra() == osqp.interface.default_algebra()


@pytest.mark.parametrize("layout,cars", [("two_way", [C.leader()]),
                                         ("one_way", [C.leader(), C.adjacent(100.0, 22.0)])])
def test_nodes_without_x_move_to_the_nodes_with_x(layout, cars):
    """The checked nodes carry no x; moved() gives what nodes() with the ego's x gives."""
    from ego.planner import solve as solve_stage
    from ego.planner.extract import moved, nodes

    got = []
    orig = solve_stage.SolveStrategy._check

    def check(self, d, sol, has_tb=None):
        nd, chk = orig(self, d, sol, has_tb)
        full = nodes(d.s, sol.Y, sol.z, 123.4, d.vL, self.w)
        mv = moved(nd, d.s, 123.4, d.vL)
        assert nd.x is None
        for f in ("t", "x", "y", "vx", "vy", "ax"):
            assert np.array_equal(getattr(mv, f), getattr(full, f))
        got.append(1)
        return nd, chk

    solve_stage.SolveStrategy._check = check
    try:
        C.planner(layout=layout).plan(0.0, C.seed_ego(), C.snapshot(0.0, cars), None)
    finally:
        solve_stage.SolveStrategy._check = orig
    assert got
