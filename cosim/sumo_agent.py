"""The baseline ego: SUMO's own car-following and lane-change models drive it (with
opposite-direction overtaking on a two-way road), and each step its state is read back from
SUMO (docs/cosim.md "The SUMO-driven ego")."""
from __future__ import annotations

import math

from ego.types import Command, EgoState
from ego.vehicle import VehicleParams

from .ego_agent import EgoMove, EgoStep
from .sumo_sim import SumoReading, SumoSim

LEADER_RANGE = 150.0   # m: the baseline ego is "following" with a SUMO leader this close


class SumoAgent:
    kind = "sumo"
    # every lane change takes 3 s instead of one step, so that the referee sees the lateral
    # motion (costly with many vehicles: only for the baseline)
    sumo_args: tuple[str, ...] = ("--lanechange.duration", "3")
    sim: SumoSim                        # set by insert

    def __init__(self, params: VehicleParams, start: EgoState, set_speed: float, dt: float,
                 sensor_range: float, vtype: str | None = None):
        self.p = params
        self.start = start
        self.set_speed = set_speed
        self.dt = dt
        self.sensor_range = sensor_range
        self.vtype = vtype                    # its vType among the run's (None: the default car)
        self.last: EgoState | None = None     # the state read at the previous step

    def insert(self, sim: SumoSim) -> None:
        p = self.p
        self.sim = sim
        sim.add_ego_sumo_driven(self.start.x, self.start.vx, self.set_speed, p.length, p.width,
                                self.sensor_range, vtype=self.vtype)

    def drive(self, t: float, seen: SumoReading) -> EgoStep:
        """SUMO's ego as it is now, and what SUMO 'commanded': its acceleration, no steering and
        no reference; its mode from where it is and whether SUMO sees a leader."""
        ego, last = seen.ego, self.last
        r = 0.0 if last is None else (ego.psi - last.psi) / self.dt
        state = EgoState(x=ego.x, y=ego.y, psi=ego.psi, vx=ego.speed, vy=0.0, yaw_rate=r)
        if ego.y + 0.5 * self.p.width > 0.0:
            mode = "overtake"
        elif self.sim.ego_has_leader(LEADER_RANGE):
            mode = "follow"
        else:
            mode = "cruise"
        cmd = Command(self.sim.ego_acceleration(), math.nan, mode, math.nan, math.nan)
        # vy = 0 in SUMO's point model: a_y = vx r; none at the first step (no yaw rate yet)
        lat_accel = None if last is None else state.vx * state.yaw_rate
        self.last = state
        return EgoStep(state, cmd, 0.0, lat_accel)

    def move(self, t: float) -> EgoMove:
        return EgoMove()        # SUMO moves it in its own step
