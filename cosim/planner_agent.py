"""The ego driven by the project's own stack: the driving stack of ego/driver.py (planner,
controllers, safety layer) gives the inputs, the dynamic bicycle model (report §1) integrates
them, and the new pose is pushed into SUMO (docs/cosim.md "Pushing the ego")."""
from __future__ import annotations

import math

from ego import bicycle
from ego.driver import EgoDriver
from ego.types import Command, EgoState
from ego.vehicle import VehicleParams

from .ego_agent import EgoMove, EgoStep, lateral_acceleration
from .sumo_sim import SumoReading, SumoSim


class PlannerAgent:
    kind = "planner"
    sumo_args: tuple[str, ...] = ()     # SUMO's default, instantaneous lane changes
    sim: SumoSim                        # set by insert

    def __init__(self, driver: EgoDriver, params: VehicleParams, start: EgoState, dt: float,
                 sensor_range: float):
        self.driver = driver
        self.p = params
        self.state = start
        self.dt = dt
        self.sensor_range = sensor_range
        # the command of the last `drive`, which `move` carries out (none before the first)
        self.command = Command(0.0, 0.0, "cruise", math.nan, math.nan)

    def insert(self, sim: SumoSim) -> None:
        s, p = self.state, self.p
        self.sim = sim
        sim.add_ego(s.x, s.y, s.psi, s.vx, p.length, p.width, self.sensor_range)

    def drive(self, t: float, seen: SumoReading) -> EgoStep:
        self.command = self.driver.step(t, self.state, seen.traffic)
        # the driver's beta is bicycle.beta of the commanded steer (§1.3.2), already computed
        return EgoStep(self.state, self.command, self.driver.beta, None)

    def move(self, t: float) -> EgoMove:
        state, cmd, dt = self.state, self.command, self.dt
        new = bicycle.step(state, cmd.accel, cmd.steer, dt, self.p)
        # a sum of finite floats is finite unless it overflows: then look at each
        if (not math.isfinite(new.x + new.y + new.psi + new.vx + new.vy + new.yaw_rate)
                and not all(map(math.isfinite, (new.x, new.y, new.psi, new.vx, new.vy,
                                                new.yaw_rate)))):
            return EgoMove(error=f"non-finite ego state at t = {t + dt:.3f} s")
        self.state = new
        self.sim.push_ego(new.x, new.y, new.psi, math.hypot(new.vx, new.vy))
        return EgoMove(lateral_acceleration(state, new, dt))
