"""The closed loop of one run. Data flows one way each step:

SUMO state -> traffic snapshot -> referee -> ego driving stack (planner every replan period,
controllers) -> inputs (acceleration, steering) -> bicycle model -> ego pose -> SUMO -> step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ego import bicycle
from ego.driver import EgoDriver
from ego.types import EgoState, TrafficSnapshot
from ego.vehicle import VehicleParams

from .referee import Referee
from .sumo_sim import EGO_ID, SumoSim, context_to_arrays
from .traffic import SpeedScript

TRACE_COLUMNS = ["t", "x", "y", "psi", "vx", "vy", "yaw_rate", "accel_cmd", "steer_cmd",
                 "beta", "gamma", "gamma_ref", "y_ref"]


@dataclass
class RunRecord:
    """Everything one run produced, before it is written to files."""

    trace: np.ndarray                 # (rows, len(TRACE_COLUMNS))
    modes: list[str]
    traffic_rows: list[tuple]         # (t, id, x, y, speed, lane, sumo_lane)
    lat_accel_peak: float
    tracking_sq_sum: float
    tracking_n: int
    end_reason: str
    error: str = ""
    extras: dict = field(default_factory=dict)


class ClosedLoop:
    def __init__(self, sim: SumoSim, driver: EgoDriver, params: VehicleParams, referee: Referee,
                 lane_width: float, road_length: float, dt: float, steps: int,
                 scripts: dict[str, tuple[SpeedScript, Callable[[str, float], None]]],
                 stop_after_collision: float,
                 record_traffic: bool = True):
        self.sim = sim
        self.driver = driver
        self.p = params
        self.referee = referee
        self.w = lane_width
        self.road_length = road_length
        self.dt = dt
        self.steps = steps
        self.scripts = scripts
        self.stop_after = stop_after_collision
        self.record_traffic = record_traffic

    def run(self, state: EgoState) -> RunRecord:
        sim, driver, p, ref, dt = self.sim, self.driver, self.p, self.referee, self.dt
        trace = np.full((self.steps + 1, len(TRACE_COLUMNS)), np.nan)
        modes: list[str] = []
        traffic_rows: list[tuple] = []
        lat_peak, trk_sq, trk_n = 0.0, 0.0, 0
        end_reason, error = "duration", ""
        half_len = 0.5 * p.length
        rows = 0
        for k in range(self.steps + 1):
            t = k * dt
            # 1. SUMO state -> traffic snapshot
            res = sim.read_context()
            if EGO_ID not in res:
                end_reason, error = "error", "the ego left the SUMO network"
                break
            ids, xs, ys, vxs, psis, ls, ws, lanes, speeds = context_to_arrays(res)
            snap = TrafficSnapshot(t, ids, xs, ys, vxs, psis, ls, ws)
            if self.record_traffic:
                for i, vid in enumerate(ids):
                    traffic_rows.append((t, vid, float(xs[i]), float(ys[i]), speeds[i],
                                         "left" if ys[i] > 0.0 else "ego", lanes[i]))
            # 2. referee (our own geometry; SUMO's collision list as second opinion)
            ref.update(t, state, snap, sim.ego_collisions())
            # 3. driving stack
            cmd = driver.step(t, state, snap)
            beta = bicycle.beta(cmd.steer, p)
            trace[k] = (t, state.x, state.y, state.psi, state.vx, state.vy, state.yaw_rate,
                        cmd.accel, cmd.steer, beta, state.psi + beta, cmd.gamma_ref, cmd.y_ref)
            modes.append(cmd.mode)
            rows = k + 1
            if cmd.mode == "overtake":
                trk_sq += (state.y - cmd.y_ref) ** 2
                trk_n += 1
            # 4. stop conditions
            if ref.terminal_time is not None and t - ref.terminal_time >= self.stop_after - 1e-9:
                end_reason = "collision" if ref.first_collision_t is not None else "off_road"
                break
            if state.x + half_len >= self.road_length - 1.0:
                end_reason = "road_end"
                break
            if k == self.steps:
                break
            # 5. integrate the bicycle model (report §1)
            new = bicycle.step(state, cmd.accel, cmd.steer, dt, p)
            if not all(map(math.isfinite, (new.x, new.y, new.psi, new.vx, new.vy, new.yaw_rate))):
                end_reason, error = "error", f"non-finite ego state at t = {t + dt:.3f} s"
                break
            # lateral acceleration at the CoG, report eq. 2: a_y = dvy/dt + vx * yaw_rate
            ay = (new.vy - state.vy) / dt + new.vx * new.yaw_rate
            if abs(ay) > lat_peak:
                lat_peak = abs(ay)
            state = new
            # 6. push the ego pose, scripted speeds, step SUMO
            sim.push_ego(state.x, state.y, state.psi, math.hypot(state.vx, state.vy))
            for vid, (script, setter) in self.scripts.items():
                v = script.update(t + dt, dt)
                if v is not None and vid in res:
                    setter(vid, v)
            sim.step()
        return RunRecord(trace[:rows], modes, traffic_rows, lat_peak, trk_sq, trk_n,
                         end_reason, error)
