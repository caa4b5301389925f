"""The dynamic bicycle model (report §1) against analytic results (Rajamani §3.5) and invariants."""
from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from ego import bicycle
from ego.bicycle import (
    V_KINEMATIC,
    beta,
    course_angle,
    inertial_velocity,
    lateral_matrices,
    steady_state_yaw_rate_gain,
    steering_drag,
    step,
    to_vehicle_frame,
    understeer_gradient,
)
from ego.types import EgoState
from ego.vehicle import PRESETS, VehicleParams, vehicle_params

P = vehicle_params("volvo_s60")
DT = 0.05


def run_const(state: EgoState, accel: float, steer: float, t_end: float, p: VehicleParams = P,
              hold_speed: bool = False) -> EgoState:
    """Constant inputs; with hold_speed the Acc cancels the steering drag (constant vx)."""
    for _ in range(int(round(t_end / DT))):
        a = steering_drag(state, steer, p) if hold_speed else accel
        state = step(state, a, steer, DT, p)
    return state


# ------------------------------------------------------------------------- parameters
def test_preset_values_and_wheelbase():
    assert P.length == pytest.approx(4.63)
    assert P.width == pytest.approx(1.87)
    assert P.wheelbase == pytest.approx(2.776)
    assert P.mass == pytest.approx(1700.0)
    assert P.lf < P.lr  # front-heavy car
    assert P.front_offset + P.rear_offset == pytest.approx(P.length)
    assert "volvo_s60" in PRESETS


def test_vehicle_params_overrides_and_unknown_preset():
    q = vehicle_params("volvo_s60", mass=1800)
    assert q.mass == 1800.0 and q.lf == P.lf
    with pytest.raises(KeyError, match="tesla_roadster"):
        vehicle_params("tesla_roadster")
    with pytest.raises(TypeError):
        vehicle_params("volvo_s60", masss=1800)
    with pytest.raises(ValueError):
        vehicle_params("volvo_s60", mass=-1.0)


# ------------------------------------------------------------------------- analytic steady state
def test_understeer_gradient_formula_and_sign():
    L = P.lf + P.lr
    expected = P.mass * P.lr / (2 * P.cf * L) - P.mass * P.lf / (2 * P.cr * L)
    assert understeer_gradient(P) == pytest.approx(expected, rel=1e-12)
    assert understeer_gradient(P) > 0.0  # lr > lf, cf = cr: understeer
    # swap the CoG to the rear: oversteer; cf*lf = cr*lr: neutral steer
    over = dataclasses.replace(P, lf=P.lr, lr=P.lf)
    assert understeer_gradient(over) == pytest.approx(-expected, rel=1e-12)
    neutral = dataclasses.replace(P, cr=P.cf * P.lf / P.lr)
    assert understeer_gradient(neutral) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("vx", [10.0, 20.0, 30.0])
@pytest.mark.parametrize("steer", [0.005, -0.01])
def test_simulated_steady_yaw_rate_matches_analytic_gain(vx, steer):
    s = run_const(EgoState(0, 0, 0, vx, 0, 0), 0.0, steer, 20.0, hold_speed=True)
    assert s.vx == pytest.approx(vx, rel=1e-3)
    gain_sim = s.yaw_rate / steer
    assert gain_sim == pytest.approx(steady_state_yaw_rate_gain(s.vx, P), rel=0.02)
    # and the analytic gain agrees with the steady state of eq. 8 solved directly
    A, B = lateral_matrices(s.vx, P)
    xs = np.linalg.solve(np.array(A), -np.array(B) * steer)
    assert gain_sim == pytest.approx(xs[1] / steer, rel=1e-3)
    assert s.vy == pytest.approx(xs[0], rel=1e-3, abs=1e-6)


def test_simulated_understeer_gradient_matches_rajamani():
    """delta = L/R + K_v a_y (Rajamani §3.5), with R = vx/r and a_y = vx r at steady state."""
    steer = 0.01
    for vx, p in [(25.0, P), (25.0, dataclasses.replace(P, lf=P.lr, lr=P.lf))]:
        s = run_const(EgoState(0, 0, 0, vx, 0, 0), 0.0, steer, 30.0, p=p, hold_speed=True)
        L = p.lf + p.lr
        ay = s.vx * s.yaw_rate
        kv_sim = (steer - L * s.yaw_rate / s.vx) / ay
        assert kv_sim == pytest.approx(understeer_gradient(p), rel=0.02)


def test_yaw_gain_is_not_the_neutral_one():
    # guards against a model where the tyre terms are lost (kinematic gain vx/L at all speeds)
    assert steady_state_yaw_rate_gain(30.0, P) < 0.8 * 30.0 / P.wheelbase


# ------------------------------------------------------------------------- one Euler step by hand
def test_single_step_matches_report_euler_scheme():
    s0 = EgoState(x=10.0, y=-1.75, psi=0.02, vx=20.0, vy=0.1, yaw_rate=0.03)
    a, d = 0.7, 0.015
    m, iz, lf, lr, cf, cr = P.mass, P.yaw_inertia, P.lf, P.lr, P.cf, P.cr
    vx = s0.vx
    vy_dot = (-(2 * cf + 2 * cr) / (m * vx) * s0.vy
              + (-vx - (2 * cf * lf - 2 * cr * lr) / (m * vx)) * s0.yaw_rate + 2 * cf / m * d)
    r_dot = (-(2 * cf * lf - 2 * cr * lr) / (iz * vx) * s0.vy
             - (2 * cf * lf ** 2 + 2 * cr * lr ** 2) / (iz * vx) * s0.yaw_rate + 2 * cf * lf / iz * d)
    vy1 = s0.vy + vy_dot * DT
    r1 = s0.yaw_rate + r_dot * DT
    vx1 = vx + (a - 2 * cf / m * (d - (vy1 + lf * r1) / vx) * d) * DT   # eq. 14
    psi1 = s0.psi + r1 * DT
    X1 = s0.x + (math.cos(psi1) * vx1 - math.sin(psi1) * vy1) * DT
    Y1 = s0.y + (math.sin(psi1) * vx1 + math.cos(psi1) * vy1) * DT
    s1 = step(s0, a, d, DT, P)
    assert (s1.vy, s1.yaw_rate, s1.vx, s1.psi, s1.x, s1.y) == pytest.approx(
        (vy1, r1, vx1, psi1, X1, Y1), rel=1e-12, abs=1e-15)
    assert s0 == EgoState(10.0, -1.75, 0.02, 20.0, 0.1, 0.03)  # input untouched
    assert s1 is not s0


# ------------------------------------------------------------------------- frames, beta, gamma
def test_frame_conversion_round_trip():
    rng = np.random.default_rng(0)
    for psi, vx, vy in rng.uniform([-math.pi, -30, -5], [math.pi, 30, 5], size=(200, 3)):
        Xd, Yd = inertial_velocity(EgoState(0, 0, psi, vx, vy, 0))
        assert math.hypot(Xd, Yd) == pytest.approx(math.hypot(vx, vy))
        assert to_vehicle_frame(psi, Xd, Yd) == pytest.approx((vx, vy), abs=1e-12)
    # explicit values: heading +y (psi = pi/2): forward speed becomes +Ydot, lateral (left) -Xdot
    Xd, Yd = inertial_velocity(EgoState(0, 0, math.pi / 2, 10.0, 1.0, 0))
    assert (Xd, Yd) == pytest.approx((-1.0, 10.0))


def test_beta_and_course_angle():
    assert beta(0.0, P) == 0.0
    d = 0.1
    assert beta(d, P) == pytest.approx(math.atan(P.lr / P.wheelbase * math.tan(d)))
    assert beta(-d, P) == pytest.approx(-beta(d, P))
    assert 0 < beta(d, P) < d
    assert course_angle(0.3, d, P) == pytest.approx(0.3 + beta(d, P))


# ------------------------------------------------------------------------- invariants
def test_straight_driving_stays_straight():
    s = EgoState(0.0, -1.75, 0.0, 20.0, 0.0, 0.0)
    s = run_const(s, 0.0, 0.0, 30.0)
    assert (s.y, s.psi, s.vy, s.yaw_rate) == (-1.75, 0.0, 0.0, 0.0)
    assert s.vx == 20.0
    assert s.x == pytest.approx(600.0)


def test_straight_driving_along_a_heading():
    s = run_const(EgoState(0.0, 0.0, 0.3, 15.0, 0.0, 0.0), 0.0, 0.0, 10.0)
    assert s.psi == 0.3
    assert (s.x, s.y) == pytest.approx((150 * math.cos(0.3), 150 * math.sin(0.3)))


def test_steering_drag_reduces_speed_at_constant_acc():
    for a in (0.0, 1.0):
        straight = run_const(EgoState(0, 0, 0, 20.0, 0, 0), a, 0.0, 5.0)
        turning = run_const(EgoState(0, 0, 0, 20.0, 0, 0), a, 0.02, 5.0)
        assert straight.vx == pytest.approx(20.0 + a * 5.0)
        assert turning.vx < straight.vx - 0.01
    s = EgoState(0, 0, 0, 20.0, 0, 0)
    assert steering_drag(s, 0.02, P) == pytest.approx(2 * P.cf / P.mass * 0.02 ** 2)
    # drag is even in delta: steering right slows down just the same
    left = run_const(EgoState(0, 0, 0, 20.0, 0, 0), 0.0, 0.02, 3.0)
    right = run_const(EgoState(0, 0, 0, 20.0, 0, 0), 0.0, -0.02, 3.0)
    assert left.vx == pytest.approx(right.vx, rel=1e-12)
    assert left.y == pytest.approx(-right.y, rel=1e-9)


@pytest.mark.parametrize("steer", [0.0, 0.05])
def test_braking_to_standstill_stops_at_zero(steer):
    s = EgoState(0, 0, 0, 10.0, 0, 0)
    xs, vxs = [], []
    for _ in range(200):
        s = step(s, -6.0, steer, DT, P)
        xs.append(s.x)
        vxs.append(s.vx)
        assert s.vx >= 0.0
        assert math.isfinite(s.vy) and math.isfinite(s.yaw_rate)
    assert vxs[-1] == 0.0 and s.vy == 0.0 and s.yaw_rate == 0.0
    if steer == 0.0:
        assert all(b >= a for a, b in itertools.pairwise(xs))  # never rolls back
    x_stop = s.x
    s2 = run_const(s, -6.0, steer, 5.0)   # keeps standing, no reversing
    assert (s2.x, s2.y, s2.vx) == (x_stop, s.y, 0.0)
    # from 10 m/s at 6 m/s^2: about 10^2 / (2*6) = 8.3 m (Euler: within half a step of travel)
    assert (x_stop if steer == 0.0 else math.hypot(s.x, s.y)) == pytest.approx(100 / 12, abs=0.3)


def test_negative_speed_input_is_clamped():
    s = step(EgoState(0, 0, 0, -1.0, 0, 0), -2.0, 0.0, DT, P)
    assert s.vx == 0.0 and s.x == 0.0


@pytest.mark.parametrize("vx", [1.2, 2.0, 3.0, 5.0, 7.0])
def test_low_speed_is_stable_and_matches_steady_state(vx):
    """Plain explicit Euler at dt = 0.05 s diverges below ~5.5 m/s; sub-stepping must not."""
    steer = 0.05
    s = run_const(EgoState(0, 0, 0, vx, 0, 0), 0.0, steer, 10.0, hold_speed=True)
    assert s.vx == pytest.approx(vx, rel=1e-2)
    assert s.yaw_rate / steer == pytest.approx(steady_state_yaw_rate_gain(s.vx, P), rel=0.02)


def test_kinematic_fallback_below_threshold():
    vx, steer = 0.5 * V_KINEMATIC, 0.2
    s = step(EgoState(0, 0, 0, vx, 0, 0), 0.0, steer, DT, P)
    assert s.yaw_rate == pytest.approx(vx * math.tan(steer) / P.wheelbase)
    assert s.vy == pytest.approx(vx * math.tan(beta(steer, P)))
    # starting from rest with steer: moves off along the kinematic path, no blow-up
    s = EgoState(0, 0, 0, 0.0, 0, 0)
    for _ in range(100):
        s = step(s, 1.0, 0.1, DT, P)
        assert all(math.isfinite(v) for v in (s.x, s.y, s.psi, s.vx, s.vy, s.yaw_rate))
    assert s.vx == pytest.approx(5.0, rel=0.02) and s.y > 0 and s.psi > 0


def test_hot_path_uses_no_numpy():
    import inspect
    src = inspect.getsource(bicycle.step) + inspect.getsource(bicycle._substeps)
    assert "np." not in src and "numpy" not in src


def test_steps_of_vehicles_taken_in_turn_use_each_ones_parameters():
    """The model keeps the parameter terms of the last vehicle it stepped: alternating two
    vehicles gives each the step it gets alone."""
    car = vehicle_params("volvo_s60")
    heavy = dataclasses.replace(car, mass=3 * car.mass, cf=0.5 * car.cf)
    s = bicycle.EgoState(0.0, -1.75, 0.01, 20.0, 0.1, 0.02)
    alone = [bicycle.step(s, 0.5, 0.02, 0.05, p) for p in (car, heavy)]
    for _ in range(3):
        assert [bicycle.step(s, 0.5, 0.02, 0.05, p) for p in (car, heavy)] == alone
    assert alone[0] != alone[1]
