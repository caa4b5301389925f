"""Controllers of report §3 in closed loop with the bicycle model (volvo_s60, dt = 0.05 s)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ego.bicycle import beta, step
from ego.control_config import ControlConfig
from ego.controllers import (
    PID,
    CruiseControl,
    LateralController,
    SpacingControl,
    course_reference,
)
from ego.types import EgoState
from ego.vehicle import vehicle_params

P = vehicle_params("volvo_s60")
DT = 0.05
CFG = ControlConfig()
LANE_Y = -1.75
LEAD_LEN = 4.6


# ------------------------------------------------------------------------- PID
def test_pid_proportional_and_limits():
    pid = PID(2.0, 0.0, 0.0, -1.0, 3.0)
    assert pid.update(1.0, 0.0, DT) == pytest.approx(2.0)
    assert pid.update(10.0, 0.0, DT) == 3.0
    assert pid.update(-10.0, 0.0, DT) == -1.0
    assert pid.update(1.0, 0.0, DT, lo=-0.5, hi=0.5) == 0.5


def test_pid_integral_and_reset():
    pid = PID(0.0, 1.0)
    for _ in range(20):
        u = pid.update(1.0, 0.0, 0.1)
    assert u == pytest.approx(2.0)
    pid.reset()
    assert pid.integral == 0.0 and pid.update(0.0, 0.0, 0.1) == 0.0


def test_pid_anti_windup_by_clamping():
    """After a long saturation the output must leave the limit as soon as the error reverses."""
    pid = PID(1.0, 1.0, 0.0, -1.0, 1.0)
    for _ in range(1000):               # 100 s of error +5 -> saturated at +1
        pid.update(5.0, 0.0, 0.1)
    assert pid.integral <= 1.0
    u = pid.update(-0.5, 0.0, 0.1)      # small reversed error
    assert u < 1.0                      # a wound-up integrator (~500) would keep it at +1
    u = [pid.update(-0.5, 0.0, 0.1) for _ in range(30)][-1]
    assert u < 0.0


def test_pid_derivative_on_measurement_no_setpoint_kick():
    pid = PID(0.0, 0.0, 1.0)
    assert pid.update(0.0, 0.0, 0.1) == 0.0
    assert pid.update(100.0, 0.0, 0.1) == 0.0        # setpoint step: no kick
    assert pid.update(100.0, 1.0, 0.1) == pytest.approx(-10.0)  # measurement rises 10/s


# ------------------------------------------------------------------------- cruise control
def run_cc(v0: float, v_set: float, t_end: float = 40.0):
    cc = CruiseControl(CFG.cruise)
    s = EgoState(0, LANE_Y, 0, v0, 0, 0)
    v, a = [], []
    for _ in range(int(t_end / DT)):
        acc = cc.update(v_set, s.vx, DT)
        s = step(s, acc, 0.0, DT, P)
        v.append(s.vx)
        a.append(acc)
    return np.array(v), np.array(a)


def test_cruise_control_15_to_22():
    v, a = run_cc(15.0, 22.0)
    assert v.max() - 22.0 < 0.5                     # overshoot
    assert abs(v[-1] - 22.0) < 0.02
    t_reach = np.argmax(v > 21.9) * DT
    assert 0 < t_reach < 10.0                       # ~3.5 s at a_max = 2 m/s^2 plus the ramp
    assert a.max() <= CFG.cruise.a_max + 1e-12 and a.min() >= CFG.cruise.a_min - 1e-12
    assert np.all(np.abs(np.diff(a)) <= CFG.cruise.jerk_max * DT + 1e-9)   # jerk limit


def test_cruise_control_slowing_down():
    v, _ = run_cc(22.0, 15.0)
    assert v.min() > 15.0 - 0.5 and abs(v[-1] - 15.0) < 0.02


# ------------------------------------------------------------------------- lane keeping
def run_lane_keeping(vx: float, y0_offset: float, t_end: float = 15.0):
    lat = LateralController(CFG.lateral, P)
    cc = CruiseControl(CFG.cruise)
    s = EgoState(0, LANE_Y + y0_offset, 0, vx, 0, 0)
    err, steer = [], []
    for _ in range(int(t_end / DT)):
        g = course_reference(0.0, LANE_Y, s.y, s.vx, CFG.lateral)
        d = lat.update(g, s.psi, DT)
        s = step(s, cc.update(vx, s.vx, DT), d, DT, P)
        err.append(s.y - LANE_Y)
        steer.append(d)
    return np.array(err), np.array(steer)


@pytest.mark.parametrize("vx", [10.0, 20.0, 30.0])
@pytest.mark.parametrize("offset", [0.5, -0.5])
def test_lane_keeping_from_offset(vx, offset):
    err, steer = run_lane_keeping(vx, offset)
    outside = np.nonzero(np.abs(err) >= 0.05)[0]
    t_settle = (outside[-1] + 1) * DT if outside.size else 0.0
    assert t_settle < 10.0
    # no oscillation: no overshoot past the lane centre, and the steering only turns in once
    # and counter-steers once (a single sign change)
    assert np.min(err * np.sign(offset)) > -0.01
    nz = steer[np.abs(steer) > 1e-6]
    assert np.count_nonzero(np.diff(np.sign(nz))) <= 1
    assert abs(err[-1]) < 0.005
    assert np.abs(steer).max() <= CFG.lateral.steer_max


def test_lateral_controller_respects_steer_and_rate_limits():
    lat = LateralController(CFG.lateral, P)
    d = [lat.update(1.0, 0.0, DT) for _ in range(100)]   # huge course error
    assert max(np.abs(np.diff([0.0] + d))) <= CFG.lateral.steer_rate_max * DT + 1e-12
    assert max(d) == pytest.approx(CFG.lateral.steer_max)
    assert lat.beta == pytest.approx(beta(CFG.lateral.steer_max, P))
    # anti-windup: reversing the error brings the steer off the limit at once
    d_next = lat.update(-0.01, 0.0, DT)
    assert d_next < CFG.lateral.steer_max


@pytest.mark.parametrize("vx", [10.0, 25.0])
def test_steer_rate_keeps_the_lateral_jerk_at_speed(vx):
    """The steer rate is capped by lat_jerk_max over the sum of the steady-state gain vx^2 / L
    (Rajamani §3.5, neutral steer) and the immediate front-tyre gain 2 Cf / m; closed loop on
    the bicycle model, the lateral jerk of a step in the course reference stays near
    lat_jerk_max."""
    lat = LateralController(CFG.lateral, P)
    L = P.lf + P.lr
    d = [lat.update(0.05, 0.0, DT, vx) for _ in range(40)]
    rate = min(CFG.lateral.steer_rate_max, CFG.lateral.lat_jerk_max / (vx ** 2 / L + 2 * P.cf / P.mass))
    assert max(np.abs(np.diff([0.0] + d))) == pytest.approx(rate * DT, rel=1e-9)
    # closed loop: a 0.05 rad step of the course reference
    assert _peak_lateral_jerk(LateralController(CFG.lateral, P), vx, 100) < 1.5 * CFG.lateral.lat_jerk_max
    # without the cap (lat_jerk_max huge) the same step is far harsher at 25 m/s
    if vx == 25.0:
        fast = LateralController(ControlConfig.from_flat(lat_jerk_max=1e6).lateral, P)
        assert _peak_lateral_jerk(fast, vx, 20) > 3 * CFG.lateral.lat_jerk_max


def _peak_lateral_jerk(lat: LateralController, vx: float, steps: int) -> float:
    """Largest |d a_y / dt| (m/s^3) on the bicycle model at vx after a 0.05 rad step of the
    course reference, a_y = dvy/dt + vx r at the CoG (report eq. 2)."""
    s = EgoState(0.0, 0.0, 0.0, vx, 0.0, 0.0)
    ay = []
    for _ in range(steps):
        n = step(s, 0.0, lat.update(0.05, s.psi, DT, s.vx), DT, P)
        ay.append((n.vy - s.vy) / DT + n.vx * n.yaw_rate)
        s = n
    return float((np.abs(np.diff(ay)) / DT).max())


def test_course_reference_correction():
    assert course_reference(0.1, LANE_Y, LANE_Y, 20.0, CFG.lateral) == pytest.approx(0.1)
    g = course_reference(0.0, LANE_Y, LANE_Y - 0.3, 20.0, CFG.lateral)   # car right of the line
    assert g == pytest.approx(math.atan(0.3 / (20.0 * CFG.lateral.lookahead_time)))
    assert course_reference(0.0, 10.0, 0.0, 20.0, CFG.lateral) == pytest.approx(CFG.lateral.heading_corr_max)
    assert course_reference(0.0, -10.0, 0.0, 0.0, CFG.lateral) == pytest.approx(-CFG.lateral.heading_corr_max)


# ------------------------------------------------------------------------- ACC
def test_spacing_desired_speed():
    sc = SpacingControl(CFG.acc)
    assert sc.desired_gap(20.0) == pytest.approx(CFG.acc.standstill_gap + CFG.acc.time_gap * 20.0)
    assert sc.desired_speed(sc.desired_gap(15.0), 15.0, 15.0, 30.0) == pytest.approx(15.0)
    assert sc.desired_speed(500.0, 15.0, 15.0, 25.0) == 25.0
    assert sc.desired_speed(1.0, 15.0, 0.0, 25.0) == 0.0
    # the leader's speed enters directly: a braking leader lowers v_des before the gap shrinks
    assert sc.desired_speed(35.0, 20.0, 15.0, 30.0) < sc.desired_speed(35.0, 20.0, 20.0, 30.0)


def run_acc(v0: float, gap0: float, lead_speed, t_end: float, set_speed: float = 30.0):
    """Ego at v0, leader gap0 ahead (bumper to bumper); lead_speed(t, v) -> leader speed."""
    sc = SpacingControl(CFG.acc)
    cc = CruiseControl(CFG.cruise)
    s = EgoState(0, LANE_Y, 0, v0, 0, 0)
    x_lead_rear = P.front_offset + gap0
    v_lead = lead_speed(0.0, None)
    rows = []
    for k in range(int(t_end / DT)):
        t = k * DT
        gap = x_lead_rear - (s.x + P.front_offset)
        a = cc.update(sc.desired_speed(gap, s.vx, v_lead, set_speed), s.vx, DT)
        rows.append((t, gap, s.vx, v_lead, a))
        s = step(s, a, 0.0, DT, P)
        v_lead = lead_speed(t + DT, v_lead)
        x_lead_rear += v_lead * DT
    return np.array(rows)


def test_acc_settles_to_time_gap_behind_constant_leader():
    r = run_acc(22.0, 60.0, lambda t, v: 15.0, 60.0)
    t, gap, v = r[:, 0], r[:, 1], r[:, 2]
    time_gap = (gap - CFG.acc.standstill_gap) / v          # the h of gap = s0 + h v
    bad = np.nonzero(np.abs(time_gap - CFG.acc.time_gap) > 0.05 * CFG.acc.time_gap)[0]
    assert bad.size > 0                                 # it did start far off (2.5 s)
    t_settle = t[bad[-1] + 1]
    assert t_settle < 20.0
    des = CFG.acc.standstill_gap + CFG.acc.time_gap * v
    late = t >= t_settle
    assert np.all(np.abs(gap[late] - des[late]) < 0.05 * des[late])
    assert abs(v[-1] - 15.0) < 0.02 and abs(gap[-1] - (CFG.acc.standstill_gap + CFG.acc.time_gap * 15.0)) < 0.1
    assert np.all(gap > 0.97 * des)                    # approaches without cutting in closer


def test_acc_braking_leader_keeps_distance():
    # steady following at 20 m/s, then the leader brakes at 4 m/s^2 down to 5 m/s
    d0 = CFG.acc.standstill_gap + CFG.acc.time_gap * 20.0
    r = run_acc(20.0, d0, lambda t, v: 20.0 if v is None or t < 5.0 else max(5.0, v - 4.0 * DT),
                40.0)
    gap, v, a = r[:, 1], r[:, 2], r[:, 4]
    assert gap.min() > 2.0
    assert a.min() >= CFG.cruise.a_min - 1e-12
    assert abs(v[-1] - 5.0) < 0.1
    assert abs(gap[-1] - (CFG.acc.standstill_gap + CFG.acc.time_gap * 5.0)) < 0.5


def test_acc_stops_behind_a_leader_braking_to_standstill():
    d0 = CFG.acc.standstill_gap + CFG.acc.time_gap * 20.0
    r = run_acc(20.0, d0, lambda t, v: 20.0 if v is None or t < 2.0 else max(0.0, v - 6.0 * DT),
                60.0)
    gap, v = r[:, 1], r[:, 2]
    assert gap.min() > 2.0 and v.min() >= 0.0
    assert v[-1] < 0.1 and abs(gap[-1] - CFG.acc.standstill_gap) < 1.0


def test_acc_without_leader_effect_cruises_at_set_speed():
    r = run_acc(15.0, 1000.0, lambda t, v: 30.0, 30.0, set_speed=22.0)
    assert abs(r[-1, 2] - 22.0) < 0.05


def test_control_config_validation():
    with pytest.raises(ValueError):
        ControlConfig.from_flat(a_min=1.0)
    with pytest.raises(ValueError):
        ControlConfig.from_flat(time_gap=0.0)
    with pytest.raises(ValueError):
        ControlConfig.from_flat(lat_kp=-1.0)
