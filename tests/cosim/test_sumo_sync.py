"""The ego's pose in SUMO equals the integrated state after every step (docs/cosim.md
"Pushing the ego")."""
import math

import libsumo

from cosim import frames
from cosim.sumo_sim import EGO_ID, SumoSim
from ego import bicycle
from ego.types import EgoState, RoadGeometry
from ego.vehicle import vehicle_params
from sumo_net import build_network


def ego_pose_in_sumo() -> tuple[float, float, float, float]:
    """(x_front, y_front, angle_deg, speed) of the ego as SUMO holds it."""
    x, y = libsumo.vehicle.getPosition(EGO_ID)
    return x, y, libsumo.vehicle.getAngle(EGO_ID), libsumo.vehicle.getSpeed(EGO_ID)


def test_frames_round_trip():
    for psi in (-3.0, -0.4, 0.0, 0.01, 1.2, 3.1):
        assert math.isclose(frames.sumo_angle_to_yaw(frames.yaw_to_sumo_angle(psi)), psi, abs_tol=1e-12)
        xf, yf = frames.centre_to_front(10.0, -1.0, psi, 4.6)
        x, y = frames.front_to_centre(xf, yf, psi, 4.6)
        assert math.isclose(x, 10.0, abs_tol=1e-12) and math.isclose(y, -1.0, abs_tol=1e-12)
    assert frames.yaw_to_sumo_angle(0.0) == 90.0            # east
    assert frames.yaw_to_sumo_angle(math.pi / 2) == 0.0     # north
    assert frames.centre_to_front(0.0, 0.0, 0.0, 4.0) == (2.0, 0.0)


def test_ego_pose_in_sumo_equals_integrated_state_every_step():
    p = vehicle_params("volvo_s60")
    net = build_network(RoadGeometry("two_way", 2000.0, 3.5, 25.0))
    dt = 0.05
    state = EgoState(x=100.0, y=-1.75, psi=0.0, vx=20.0, vy=0.0, yaw_rate=0.0)
    with SumoSim(str(net), "two_way", 2000.0, dt, 1, 25.0) as sim:
        sim.add_ego(state.x, state.y, state.psi, state.vx, p.length, p.width, 300.0)
        sim.step()
        worst = 0.0
        for k in range(200):
            # a lane change to the left and back: a sine steer, so psi, y and vy all move
            steer = 0.01 * math.sin(2 * math.pi * k * dt / 5.0)
            state = bicycle.step(state, 0.3, steer, dt, p)
            speed = math.hypot(state.vx, state.vy)
            sim.push_ego(state.x, state.y, state.psi, speed)
            sim.step()
            xf, yf, angle, v = ego_pose_in_sumo()
            ex, ey = frames.centre_to_front(state.x, state.y, state.psi, p.length)
            worst = max(worst, abs(xf - ex), abs(yf - ey))
            assert abs(xf - ex) < 1e-6 and abs(yf - ey) < 1e-6, k
            assert abs(((angle - frames.yaw_to_sumo_angle(state.psi)) + 180) % 360 - 180) < 1e-6
            assert abs(v - speed) < 1e-6
        assert state.y > -1.75 + 0.05      # the manoeuvre really moved the ego laterally
