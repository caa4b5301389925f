"""The per-step fast paths of the third round give the same numbers and bytes, to the bit, as
the plain forms they replace (docs/cosim.md "Speed of a step"): trace.csv's rows formatted in
one `%` against the csv writer, the PID's clamps written out against `_clamp`, the lateral
PI's beta of the applied steer held against recomputing it, the bicycle's kinematic branch with
tan(delta) computed there, and the referee's one cos/sin of the ego's yaw against
lanes.half_extents and report §1.2's inertial speed. The plain forms are written out here as
the oracle, on random cases that reach every branch."""
from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

import cosim.sumo_sim as sumo_sim
import ego.controllers as controllers
from cosim import frames
from cosim.referee import Referee
from cosim.trace_log import COLUMNS, TraceLog
from cosim.traffic_log import COLUMNS as TRAFFIC_COLUMNS
from cosim.traffic_log import TrafficLog
from ego import bicycle
from ego.control_config import ControlConfig
from ego.lanes import half_extents
from ego.types import Command, EgoState, TrafficSnapshot
from ego.vehicle import vehicle_params

_SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan, 1e300, 5e-324, 0.1, 1 / 3, -2.5]


def _plain_trace(rows) -> bytes:
    """trace.csv as the csv writer wrote it: NaN as an empty field, every other field as is."""
    f = io.StringIO()
    w = csv.writer(f, lineterminator="\n")
    w.writerow(COLUMNS)
    for row in rows:
        w.writerow(["" if isinstance(v, float) and math.isnan(v) else v for v in row])
    return f.getvalue().encode("utf-8")


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_trace_rows_are_the_csv_writers_bytes(tmp_path):
    rng = np.random.default_rng(12)
    log = TraceLog(tmp_path / "trace.csv")
    rows = []
    for k in range(3000):
        vals = [float(rng.choice(_SPECIAL)) if rng.random() < 0.1 else float(rng.normal(0, 50))
                for _ in range(13)]
        if k % 7 == 0:
            vals[3] = np.float64(rng.normal())     # a numpy scalar written as the writer does
        mode = str(rng.choice(["cruise", "follow", "overtake", "a,b", 'say "x"', " sp"]))
        t, x, y, psi, vx, vy, r, acc, steer, beta, _, g_ref, y_ref = vals
        state, cmd = EgoState(x, y, psi, vx, vy, r), Command(acc, steer, mode, y_ref, g_ref)
        log.add(t, state, cmd, beta)
        rows.append((t, x, y, psi, vx, vy, r, acc, steer, beta, psi + beta, g_ref, y_ref, mode))
    log.commit()
    assert (tmp_path / "trace.csv").read_bytes() == _plain_trace(rows)


class _PlainPID(controllers.PID):
    def update(self, setpoint, measurement, dt, feedforward=0.0, lo=None, hi=None):
        clamp = controllers._clamp
        lo = self.out_min if lo is None or lo < self.out_min else lo
        hi = self.out_max if hi is None or hi > self.out_max else hi
        if lo > hi:
            lo = hi = (self.out_min if hi < self.out_min else self.out_max)
        e = setpoint - measurement
        if self.kd != 0.0 and self._prev_meas is not None and dt > 0.0:
            d_term = -self.kd * (measurement - self._prev_meas) / dt
        else:
            d_term = 0.0
        self._prev_meas = measurement
        base = feedforward + self.kp * e + d_term
        if -self.i_band < e < self.i_band:
            i_new = clamp(self.integral + self.ki * e * dt, self.out_min, self.out_max)
        else:
            i_new = self.integral
        u = base + i_new
        if (u > hi and e > 0.0) or (u < lo and e < 0.0):
            i_new = self.integral
            u = base + i_new
        self.integral = i_new
        return clamp(u, lo, hi)


def test_pid_with_its_clamps_written_out_is_the_plain_pid():
    rng = np.random.default_rng(3)
    for _ in range(200):
        args = (float(rng.uniform(0, 3)), float(rng.uniform(0, 2)), float(rng.choice([0.0, 0.3])),
                -float(rng.uniform(0.5, 4)), float(rng.uniform(0.5, 4)),
                float(rng.choice([math.inf, 0.5])))
        fast, plain = controllers.PID(*args), _PlainPID(*args)
        for _ in range(100):
            sp, meas, ff = (float(v) for v in rng.normal(0, 3, 3))
            lo = None if rng.random() < 0.3 else float(rng.normal(0, 3))
            hi = None if rng.random() < 0.3 else float(rng.normal(0, 3))
            assert fast.update(sp, meas, 0.1, ff, lo, hi) == plain.update(sp, meas, 0.1, ff, lo, hi)
            assert fast.integral == plain.integral


def test_lateral_pi_holds_the_beta_of_the_applied_steer():
    """The beta it uses is atan(lr/L tan(steer)) of the steer being applied, to the bit."""
    p = vehicle_params("volvo_s60")
    lat = controllers.LateralController(ControlConfig().lateral, p)
    k = p.lr / (p.lf + p.lr)
    rng = np.random.default_rng(5)
    for n in range(3000):
        if n % 500 == 250:          # reset sets the steer (and its beta)
            lat.reset(float(rng.normal(0, 0.1)))
        assert lat.beta == math.atan(k * math.tan(lat.steer))
        psi = float(rng.normal(0, 0.2))
        d = lat.update(float(rng.normal(0, 0.3)), psi, 0.05, float(rng.uniform(0, 30)))
        assert lat.beta == math.atan(k * math.tan(d))


def test_lateral_pi_course_angle_uses_the_previous_steer():
    p = vehicle_params("volvo_s60")
    lat = controllers.LateralController(ControlConfig().lateral, p)
    k = p.lr / (p.lf + p.lr)
    rng = np.random.default_rng(6)
    for _ in range(1000):
        before, psi = lat.steer, float(rng.normal(0, 0.2))
        lat.update(float(rng.normal(0, 0.3)), psi, 0.05, float(rng.uniform(0, 30)))
        assert lat.gamma == psi + math.atan(k * math.tan(before))      # eq. 16


@pytest.mark.parametrize("vx", [0.0, 0.3, 0.99, 1.0 - 1e-12])
def test_kinematic_bicycle_step_is_the_plain_formula(vx):
    """Below V_KINEMATIC: one Euler step of the kinematic bicycle (Rajamani §2.2), §1.3.2's
    beta and §1.2's rotation, as the step computed it with tan(delta) taken up front."""
    p = vehicle_params("volvo_s60")
    rng = np.random.default_rng(int(vx * 1000))
    L = p.lf + p.lr
    for _ in range(500):
        s = EgoState(*(float(v) for v in rng.normal(0, 2, 3)), vx, float(rng.normal(0, 0.2)),
                     float(rng.normal(0, 0.1)))
        a, d, h = float(rng.normal(0, 2)), float(rng.normal(0, 0.2)), 0.05
        tan_d = math.tan(d)
        tan_beta = p.lr / L * tan_d
        v = max(s.vx + a * h, 0.0)
        vy, r = v * tan_beta, v * tan_d / L
        psi = s.psi + r * h
        c, sn = math.cos(psi), math.sin(psi)
        want = EgoState(s.x + (c * v - sn * vy) * h, s.y + (sn * v + c * vy) * h, psi, v, vy, r)
        assert bicycle.step(s, a, d, h, p) == want


def test_referee_ego_box_and_speed_are_the_plain_forms(monkeypatch):
    seen = []
    real = Referee._vehicles

    def spy(self, t, ego, hx, hy, evx, *rest):
        seen.append((ego, hx, hy, evx))
        return real(self, t, ego, hx, hy, evx, *rest)
    monkeypatch.setattr(Referee, "_vehicles", spy)
    ref = Referee(3.5, 4.8, 1.9, 0.05)
    rng = np.random.default_rng(9)
    tr = TrafficSnapshot.empty()
    for k in range(2000):
        psi = float(rng.choice([0.0, -0.0, math.pi, -math.pi / 2, rng.uniform(-math.pi, math.pi)]))
        ref.update(k * 0.05, EgoState(float(k), float(rng.normal(-1.75, 1)), psi,
                                      float(rng.uniform(0, 30)), float(rng.normal(0, 1)), 0.0),
                   tr, [])
    for ego, hx, hy, evx in seen:
        assert (hx, hy) == half_extents(ego.psi, 4.8, 1.9)
        assert evx == ego.vx * math.cos(ego.psi) - ego.vy * math.sin(ego.psi)    # report §1.2


def _bare_sim(ego_length):
    """A SumoSim without SUMO: what read and push_ego use of it (bench_replay's Replayed)."""
    sim = object.__new__(sumo_sim.SumoSim)
    sim.ego_length, sim.lane_ids = ego_length, True
    sim.ego_collisions = lambda: []
    return sim


def test_ego_pose_conversions_are_the_frames_functions(monkeypatch):
    """read and push_ego convert the ego's pose as cosim/frames.py does, to the bit."""
    pushed = []

    class Vehicle:
        @staticmethod
        def setSpeed(vid, v):
            pushed.append(("speed", vid, v))

        @staticmethod
        def moveToXY(vid, edge, lane, x, y, angle, keep):
            pushed.append((vid, edge, lane, x, y, angle, keep))

    class FakeSumo:
        vehicle = Vehicle

    monkeypatch.setattr(sumo_sim, "libsumo", FakeSumo)
    rng = np.random.default_rng(8)
    for _ in range(2000):
        length = float(rng.choice([4.8, 12.0, 0.3]))
        sim = _bare_sim(length)
        angle = float(rng.choice([0.0, 90.0, 180.0, 270.0, 359.999, rng.uniform(0, 360)]))
        xf, yf, sp = (float(v) for v in rng.normal(0, 100, 3))
        raw = {sumo_sim.EGO_ID: {sumo_sim._POS: (xf, yf), sumo_sim._ANGLE: angle,
                                 sumo_sim._SPEED: sp}}
        sim.read_context = lambda raw=raw: raw
        seen = sim.read(0.0)
        psi = frames.sumo_angle_to_yaw(angle)
        assert (seen.ego.psi, (seen.ego.x, seen.ego.y)) == (psi, frames.front_to_centre(
            xf, yf, psi, length))
        x, y, psi = float(rng.normal(0, 100)), float(rng.normal(0, 3)), float(rng.normal(0, 1))
        pushed.clear()
        sim.push_ego(x, y, psi, sp)
        xfr, yfr = frames.centre_to_front(x, y, psi, length)
        assert pushed == [("speed", sumo_sim.EGO_ID, sp),
                          (sumo_sim.EGO_ID, "", -1, xfr, yfr, frames.yaw_to_sumo_angle(psi), 2)]


def test_box_distance_is_at_least_each_gap():
    """The referee forms the box distance hypot(dx+, dy+) only where dx and dy are both below
    the smallest gap so far: it relies on hypot(a, b) >= max(a, b) for a, b >= 0, in floats."""
    rng = np.random.default_rng(11)
    a = np.concatenate([rng.uniform(0, 100, 200000), rng.exponential(1e-300, 1000),
                        [0.0, 5e-324, 1e290, 1.0]])
    for scale in (1.0, 1e-8, 1e-17, 0.5, 1.0 - 1e-16, 1e8):
        b = a * scale * rng.uniform(0.5, 1.5, len(a)) if scale != 1.0 else a.copy()
        for x, y in zip(a.tolist(), b.tolist(), strict=True):
            h = math.hypot(x, y)
            assert h >= x and h >= y
    assert math.hypot(3.5, 0.0) == 3.5 and math.hypot(0.0, 0.0) == 0.0


def test_traffic_rows_are_the_csv_writers_bytes(tmp_path):
    """traffic.csv with the step's time converted once: the bytes of the writer given the
    float in every row."""
    rng = np.random.default_rng(13)
    log = TrafficLog(tmp_path / "traffic.csv")
    f = io.StringIO()
    w = csv.writer(f, lineterminator="\n")
    w.writerow(TRAFFIC_COLUMNS)
    for k in range(500):
        t = float(rng.choice([k * 0.05, k * 0.1, 1e-7 * k, 1e17 * k, -0.0, math.inf]))
        n = int(rng.integers(0, 6))
        ids = tuple(str(rng.choice(["a", "b,c", 'q"', "f.1", " s"])) + str(i) for i in range(n))
        xs, ys, sp = (rng.normal(0, 100, n) for _ in range(3))
        lanes = [str(rng.choice(["e_0", "x,1", ""])) for _ in range(n)]
        cols = (xs.tolist(), ys, sp.tolist()) if k % 2 else (xs, ys, sp)
        log.add(t, ids, *cols, lanes)
        w.writerows(zip([t] * n, ids, xs.tolist(), ys.tolist(), sp.tolist(),
                        ["left" if y > 0.0 else "ego" for y in ys.tolist()], lanes, strict=True))
    log.commit()
    assert (tmp_path / "traffic.csv").read_bytes() == f.getvalue().encode("utf-8")


def test_course_reference_is_the_plain_form():
    """gamma_ff + clamp(atan((y_ref - y) / (max(vx, v_lat_min) T_la)), +-cap), with _clamp."""
    cfg = ControlConfig().lateral
    rng = np.random.default_rng(14)
    for _ in range(20000):
        g, y_ref, y = (float(v) for v in rng.normal(0, [0.2, 3, 3]))
        vx = float(rng.choice([0.0, cfg.v_lat_min, rng.uniform(0, 30)]))
        v = vx if vx > cfg.v_lat_min else cfg.v_lat_min
        corr = math.atan((y_ref - y) / (v * cfg.lookahead_time))
        plain = g + controllers._clamp(corr, -cfg.heading_corr_max, cfg.heading_corr_max)
        assert controllers.course_reference(g, y_ref, y, vx, cfg) == plain
