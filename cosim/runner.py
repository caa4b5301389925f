"""One closed-loop run of a scenario: network, SUMO, traffic, ego stack, loop, summary, files."""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ego.driver import EgoDriver
from ego.types import EgoState
from ego.vehicle import VehicleParams, vehicle_params
from sumo_net import build_network

from . import outputs
from .csv_log import CsvLog
from .keys import SAFETY_KEYS, SUMMARY_KEYS
from .loop import TRACE_COLUMNS, ClosedLoop, RunRecord
from .referee import Referee
from .scenario import Scenario
from .sumo_sim import SumoSim
from .traffic import SpeedScript, initial_spawns
from .plan_record import PlanRecord
from .traffic_log import TrafficLog


def make_planner(s: Scenario, params: VehicleParams):
    from ego.planner.planner import OvertakePlanner

    cfg = s.planner.config()
    return OvertakePlanner(cfg, s.road.geometry(), params.length, params.width, s.ego.set_speed), cfg


def _round(x: float | None, nd: int = 6):
    if x is None or not math.isfinite(x):
        return None
    return round(float(x), nd)


class Run:
    """A prepared run; `execute()` runs it and returns (summary, record, plans): plans is the
    list of PlanResults if the PlanRecord keeps them (the default), else empty."""

    def __init__(self, s: Scenario, driver: str | None = None, traffic: TrafficLog | None = None,
                 on_step=None, keep_plan_trajectories: bool = True, trace: CsvLog | None = None,
                 plans: PlanRecord | None = None):
        self.s = s
        self.keep_plan_trajectories = keep_plan_trajectories
        self.traffic = traffic          # traffic.csv, written as the run goes (None: not kept)
        self.trace = trace              # trace.csv, likewise
        self.plans = plans if plans is not None else PlanRecord(keep=True)   # plans.csv too
        self.on_step = on_step
        self.driver_kind = driver or s.ego.driver
        self.params = vehicle_params(s.ego.vehicle, **s.ego.overrides())

    def execute(self):
        s, p = self.s, self.params
        wall0 = time.perf_counter()
        dt = s.simulation.step
        net = build_network(s.road.geometry())
        control = s.control.config()
        planner, replan = None, None
        if self.driver_kind == "planner" and s.planner.enabled:
            planner, cfg = make_planner(s, p)
            replan = cfg.scope.replan_period
        driver = None
        if self.driver_kind == "planner":
            driver = EgoDriver(p, s.road.geometry(), control, s.ego.set_speed, dt,
                               planner=planner, replan_period=replan,
                               keep_plan_trajectories=self.keep_plan_trajectories,
                               plan_sink=self.plans)
        state = EgoState(x=s.ego.x, y=-0.5 * s.road.lane_width, psi=0.0, vx=s.ego.speed,
                         vy=0.0, yaw_rate=0.0)
        referee = Referee(s.road.lane_width, p.length, p.width, dt)
        # the SUMO-driven ego changes lanes over 3 s instead of in one step, so that the referee
        # sees its lateral motion (costly with many vehicles: only for the baseline)
        extra = ["--lanechange.duration", "3"] if driver is None else []
        sim = SumoSim(str(net), s.road.layout, s.road.length, dt, s.simulation.seed,
                      s.road.speed_limit, extra)
        record: RunRecord
        dropped: list[str] = []
        with sim:
            scripts = {}
            constant = {v.id for v in s.traffic if v.driver == "constant"}
            spawns = initial_spawns(s, p.length)
            for sp in spawns:
                sim.add_vehicle(sp.id, sp.lane, sp.x, sp.speed, sp.length, sp.width, sp.driver,
                                sp.depart, sp.lane_changes)
            for v in s.traffic:
                if v.speed_changes:
                    setter = sim.set_speed if v.id in constant else sim.set_desired_speed
                    scripts[v.id] = (SpeedScript(v.speed, v.speed_changes), setter)
            if driver is None:
                sim.add_ego_sumo_driven(state.x, state.vx, s.ego.set_speed, p.length, p.width,
                                        s.ego.sensor_range)
            else:
                sim.add_ego(state.x, state.y, state.psi, state.vx, p.length, p.width,
                            s.ego.sensor_range)
            sim.step()   # insertion step: SUMO places every t = 0 vehicle; our t = 0 starts here
            dropped = sim.drop_not_inserted({sp.id for sp in spawns if sp.depart == 0.0})
            loop = ClosedLoop(sim, driver, p, referee, s.road.length, dt,
                              s.steps, scripts, s.simulation.stop_after_collision_s,
                              traffic=self.traffic, trace=self.trace, on_step=self.on_step)
            record = loop.run(state)
        record.extras["not_inserted_at_start"] = dropped
        wall = time.perf_counter() - wall0
        return self._summary(record, self.plans, referee, wall), record, self.plans.kept

    def _summary(self, rec: RunRecord, plans: PlanRecord, ref: Referee, wall: float) -> dict:
        s = self.s
        ms = plans.solve_ms
        summary = {"scenario": s.name}
        summary.update(ref.summary())
        summary.update({
            "max_abs_steer_rad": _round(rec.steer_peak) if rec.steer_peak is not None else None,
            "max_abs_accel_mps2": _round(rec.accel_peak),
            "max_abs_lat_accel_mps2": _round(rec.lat_accel_peak),
            "rms_tracking_error_m": _round(math.sqrt(rec.tracking_sq_sum / rec.tracking_n))
            if rec.tracking_n else None,
            "max_tracking_error_m": _round(rec.tracking_max) if rec.tracking_n else None,
            "plans": len(plans),
            "plan_failures": plans.failures,
            "plan_ms_median": _round(float(np.median(ms)), 3) if ms else None,
            "plan_ms_max": _round(float(np.max(ms)), 3) if ms else None,
            "plan_ms_p99": _round(float(np.percentile(ms, 99)), 3) if ms else None,
            "no_overtake_reason": plans.no_overtake_reason() if ref.outcome() == "no_overtake" else None,
            "event_replans": plans.event_replans,
            "sim_time_s": _round(max(rec.t_end, 0.0)),
            "wall_time_s": round(wall, 4),
            "seed": s.simulation.seed,
            "driver": self.driver_kind,
            "end_reason": rec.end_reason,
            # t = 0 vehicles SUMO could not insert where asked (too close to the one ahead)
            "vehicles_not_inserted": len(rec.extras.get("not_inserted_at_start", [])),
            "error": rec.error,
        })
        if rec.error:
            summary["outcome"] = "error"
        # SUMMARY_KEYS, then SAFETY_KEYS, in order, then the extras (docs/formats.md "Summary keys")
        keys = SUMMARY_KEYS + SAFETY_KEYS
        return {**{k: summary[k] for k in keys}, **summary}


TRACE_FILE_COLUMNS = [*TRACE_COLUMNS, "mode"]


def write_run_files(out: Path, summary: dict, plans: PlanRecord, trace: CsvLog,
                    traffic: TrafficLog) -> None:
    trace.commit()
    plans.commit()
    traffic.commit()
    outputs.write_json(out / "summary.json", summary)   # last: its presence marks a complete run


def run_scenario(scenario: Scenario, out_dir: Path | None = None, plot: bool = False,
                 driver: str | None = None) -> dict:
    """One closed-loop run; returns the summary (docs/formats.md "Summary keys").

    A failure inside the run (SUMO, solver, numerics) gives outcome "error" with its message,
    never an exception; invalid input raises InputError before SUMO starts.
    """
    traffic = TrafficLog(Path(out_dir) / "traffic.csv") if out_dir is not None else None
    trace = CsvLog(Path(out_dir) / "trace.csv", TRACE_FILE_COLUMNS) if out_dir is not None else None
    plans = PlanRecord(Path(out_dir) / "plans.csv" if out_dir is not None else None, keep=plot)
    run = Run(scenario, driver, traffic, keep_plan_trajectories=plot,   # only plots draw plans
              trace=trace, plans=plans)
    try:
        summary, _, kept = run.execute()
    except Exception as e:   # noqa: BLE001 - a run that fails is a result, not a crash
        summary = {k: None for k in SUMMARY_KEYS + SAFETY_KEYS}
        summary.update({"scenario": scenario.name, "outcome": "error", "seed": scenario.simulation.seed,
                        "driver": run.driver_kind, "end_reason": "error",
                        "error": f"{type(e).__name__}: {e}"})
        if out_dir is not None:
            outputs.write_json(Path(out_dir) / "summary.json", summary)
        return summary
    if out_dir is not None:
        out = Path(out_dir)
        write_run_files(out, summary, plans, trace, traffic)
        if plot:
            from .plots import plot_run

            plot_run(out, scenario, pd.read_csv(out / "trace.csv", dtype={"mode": str}), kept,
                     pd.read_csv(out / "traffic.csv", dtype={"id": str, "sumo_lane": str}))
    return summary
