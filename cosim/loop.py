"""The closed loop of one run. Data flows one way each step:

SUMO state -> traffic snapshot -> referee -> ego driving stack (planner every replan period,
controllers) -> inputs (acceleration, steering) -> bicycle model -> ego pose -> SUMO -> step.

With the SUMO baseline (`ego.driver: sumo`) SUMO's own models drive the ego: its state is read
back from SUMO instead of integrated, and the same referee and records apply.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from ego import bicycle
from ego.driver import EgoDriver
from ego.lanes import uses_left_lane
from ego.types import Command, EgoState, TrafficSnapshot
from ego.vehicle import VehicleParams

from . import frames
from .referee import Referee
from .sumo_sim import EGO_ID, VAR_ANGLE, VAR_POSITION, VAR_SPEED, SumoSim, context_columns
from .traffic import SpeedScript
from .csv_log import CsvLog
from .traffic_log import TrafficLog

TRACE_COLUMNS = ["t", "x", "y", "psi", "vx", "vy", "yaw_rate", "accel_cmd", "steer_cmd",
                 "beta", "gamma", "gamma_ref", "y_ref"]
SUMO_LEADER_RANGE = 150.0   # m: the baseline ego is "following" with a SUMO leader this close


@dataclass
class RunRecord:
    """What one run produced besides the rows it streamed to its files (trace.csv,
    traffic.csv): the peaks and sums the summary needs, so that a run of any length keeps
    nothing per step in memory."""

    t_end: float                      # s, time of the last recorded step (-1 if none)
    steer_peak: float | None          # rad, max |steer command| (None: no steer, SUMO's ego)
    accel_peak: float                 # m/s^2, max |acceleration command|
    lat_accel_peak: float
    tracking_sq_sum: float
    tracking_n: int
    tracking_max: float
    end_reason: str
    error: str = ""
    extras: dict = field(default_factory=dict)


class ClosedLoop:
    def __init__(self, sim: SumoSim, driver: EgoDriver | None, params: VehicleParams,
                 referee: Referee, road_length: float, dt: float, steps: int,
                 scripts: dict[str, tuple[SpeedScript, Callable[[str, float], bool]]],
                 stop_after_collision: float, traffic: TrafficLog | None = None,
                 trace: CsvLog | None = None, on_step: Callable[[int], None] | None = None):
        self.sim = sim
        self.driver = driver          # None: SUMO drives the ego (baseline)
        self.p = params
        self.referee = referee
        self.road_length = road_length
        self.dt = dt
        self.steps = steps
        self.scripts = scripts
        self.stop_after = stop_after_collision
        self.traffic = traffic        # where the traffic rows go as they come (None: nowhere)
        self.trace = trace            # where the ego's rows go (TRACE_COLUMNS + mode; None: nowhere)
        self.on_step = on_step        # called with the step index after each step (benchmarks)

    def _sumo_ego(self, rec: dict, prev: EgoState | None) -> tuple[EgoState, Command]:
        """The baseline ego's state as SUMO holds it, and what SUMO 'commanded'."""
        (xf, yf), angle, speed = rec[0], rec[1], rec[2]
        psi = frames.sumo_angle_to_yaw(angle)
        x, y = frames.front_to_centre(xf, yf, psi, self.p.length)
        r = 0.0 if prev is None else (psi - prev.psi) / self.dt
        state = EgoState(x=x, y=y, psi=psi, vx=speed, vy=0.0, yaw_rate=r)
        if uses_left_lane(y, 0.5 * self.p.width):
            mode = "overtake"
        elif self.sim.ego_has_leader(SUMO_LEADER_RANGE):
            mode = "follow"
        else:
            mode = "cruise"
        return state, Command(self.sim.ego_acceleration(), math.nan, mode, math.nan, math.nan)

    def run(self, state: EgoState) -> RunRecord:
        sim, driver, p, ref, dt = self.sim, self.driver, self.p, self.referee, self.dt
        lat_peak, trk_sq, trk_n, trk_max = 0.0, 0.0, 0, 0.0
        t_end, steer_peak, accel_peak = -1.0, -1.0, 0.0
        end_reason, error = "duration", ""
        half_len = 0.5 * p.length
        trace = self.trace
        prev: EgoState | None = None
        for k in range(self.steps + 1):
            t = k * dt
            # 1. SUMO state -> traffic snapshot
            res = sim.read_context()
            ego_rec = res.get(EGO_ID)
            if ego_rec is None:
                if ref.off_road:    # it drove off the road first: that is the outcome
                    end_reason = "off_road"
                else:
                    end_reason, error = "error", "the ego left the SUMO network"
                break
            ids, xs, ys, vxs, psis, ls, ws, lanes, speeds, accs = context_columns(res)
            snap = TrafficSnapshot(t, ids, xs, ys, vxs, psis, ls, ws, accs)
            if self.traffic is not None:
                self.traffic.add(t, ids, xs, ys, speeds, lanes)
            # 2. driving stack: ours, or (baseline) SUMO's, whose result we read back
            if driver is None:
                prev = state
                state, cmd = self._sumo_ego(
                    (ego_rec[VAR_POSITION], ego_rec[VAR_ANGLE], ego_rec[VAR_SPEED]), None if k == 0 else prev)
                if k > 0:
                    ay = state.vx * state.yaw_rate        # vy = 0 in SUMO's point model
                    lat_peak = max(lat_peak, abs(ay))
                beta = 0.0
            else:
                cmd = driver.step(t, state, snap)
                beta = bicycle.beta(cmd.steer, p)
            # 3. referee (our own geometry; SUMO's collision list as second opinion)
            ref.update(t, state, snap, sim.ego_collisions())
            if trace is not None:
                trace.writerow_with_nan((t, state.x, state.y, state.psi, state.vx, state.vy,
                                         state.yaw_rate, cmd.accel, cmd.steer, beta,
                                         state.psi + beta, cmd.gamma_ref, cmd.y_ref, cmd.mode))
            t_end = t
            if abs(cmd.accel) > accel_peak:
                accel_peak = abs(cmd.accel)
            if abs(cmd.steer) > steer_peak:             # False for NaN (SUMO's ego)
                steer_peak = abs(cmd.steer)
            if driver is not None and cmd.mode == "overtake":
                err = abs(state.y - cmd.y_ref)
                trk_sq += err * err
                trk_n += 1
                if err > trk_max:
                    trk_max = err
            # 4. stop conditions
            if ref.terminal_time is not None and t - ref.terminal_time >= self.stop_after - 1e-9:
                end_reason = "collision" if ref.first_collision_t is not None else "off_road"
                break
            if state.x + half_len >= self.road_length - 1.0:
                end_reason = "road_end"
                break
            if k == self.steps:
                break
            if driver is not None:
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
                # 6. push the ego pose
                sim.push_ego(state.x, state.y, state.psi, math.hypot(state.vx, state.vy))
            # 7. scripted speeds, step SUMO
            for vid, (script, setter) in self.scripts.items():
                v = script.update(t + dt, dt)
                if v is not None and not setter(vid, v):
                    script.stop()               # the vehicle has left the simulation
            sim.step()
            if self.on_step is not None:
                self.on_step(k)
        return RunRecord(t_end, steer_peak if steer_peak >= 0.0 else None, accel_peak, lat_peak,
                         trk_sq, trk_n, trk_max, end_reason, error)
