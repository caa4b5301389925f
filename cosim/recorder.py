"""What a run records, and its summary (docs/formats.md "Run files" and "Summary keys").

`RunRecorder` owns every metric of a run: the referee's (collisions, gaps, TTC, overtakes, the
safety metrics), the peaks and sums of the ego's inputs and tracking error, and the planner
calls (PlanRecord); it streams the rows of trace.csv and traffic.csv as they come, so that a
run of any length keeps nothing per step in memory; and it builds the summary, in the order of
cosim/keys.py, in one place.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .ego_agent import EgoMove, EgoStep
from .keys import FAILED_RUN_KEYS, RUN_KEYS, SAFETY_KEYS, SUMMARY_KEYS
from .plan_record import PlanRecord
from .referee import Referee
from .sumo_sim import SumoReading
from .trace_log import TraceLog
from .traffic_log import TrafficLog


@dataclass(frozen=True)
class RunEnd:
    """How a run ended: `end_reason` of the summary, and the error of a failed run."""

    reason: str         # duration, collision, off_road, road_end, error
    error: str = ""


def rounded(x: float | None, nd: int = 6) -> float | None:
    """x to `nd` decimals; None for a value never measured (None, infinite, NaN)."""
    if x is None or not math.isfinite(x):
        return None
    return round(float(x), nd)


class RunRecorder:
    def __init__(self, referee: Referee, plans: PlanRecord, trace: TraceLog | None = None,
                 traffic: TrafficLog | None = None):
        self.referee = referee
        self.plans = plans              # plans.csv, written as the planner is called
        self.trace = trace              # trace.csv (None: not kept)
        self.traffic = traffic          # traffic.csv (None: not kept)
        self.t_end = -1.0               # s, time of the last recorded step (-1: none)
        self.steer_peak = -1.0          # rad, max |steer command| (stays -1 for SUMO's ego)
        self.accel_peak = 0.0           # m/s^2, max |acceleration command|
        self.lat_accel_peak = 0.0       # m/s^2, max |lateral acceleration at the CoG|
        self.tracking_sq_sum = 0.0      # m^2, sum of (y - y_ref)^2 in overtake mode
        self.tracking_n = 0
        self.tracking_max = 0.0         # m

    def step(self, t: float, seen: SumoReading, ego: EgoStep) -> None:
        """One step: the referee's check, the rows of the run files, the peaks."""
        state, cmd = ego.state, ego.command
        # our own geometry; SUMO's collision list as second opinion
        self.referee.update(t, state, seen.traffic, seen.collisions)
        if self.traffic is not None:
            tr = seen.traffic
            # lane ids are subscribed whenever traffic.csv is written (Run: lane_ids)
            lanes = seen.sumo_lanes if seen.sumo_lanes is not None else [""] * len(tr.ids)
            self.traffic.add(t, tr.ids, tr.x, tr.y, seen.speeds, lanes)
        if self.trace is not None:
            self.trace.add(t, state, cmd, ego.beta)
        self.t_end = t
        a, d = abs(cmd.accel), abs(cmd.steer)
        if a > self.accel_peak:
            self.accel_peak = a
        if d > self.steer_peak:                         # False for NaN (SUMO's ego)
            self.steer_peak = d
        if cmd.mode == "overtake" and not math.isnan(cmd.y_ref):    # NaN: SUMO's ego, no plan
            err = abs(state.y - cmd.y_ref)
            self.tracking_sq_sum += err * err
            self.tracking_n += 1
            if err > self.tracking_max:
                self.tracking_max = err
        if ego.lat_accel is not None:
            self._lateral(ego.lat_accel)

    def moved(self, move: EgoMove) -> None:
        if move.lat_accel is not None:
            self._lateral(move.lat_accel)

    def _lateral(self, ay: float) -> None:
        if abs(ay) > self.lat_accel_peak:
            self.lat_accel_peak = abs(ay)

    def summary(self, scenario: str, seed: int, driver: str, end: RunEnd, not_inserted: int,
                wall: float, ego_reactions: int = 0) -> dict:
        """The summary of the run (docs/formats.md "Summary keys"), keys in their order."""
        ref, plans = self.referee, self.plans
        ms = plans.solve_ms
        tracked = self.tracking_n > 0
        outcome = ref.outcome()
        hit = ref.collision_log[0] if ref.collision_log else None    # the first collision
        values = {
            "scenario": scenario,
            "outcome": "error" if end.error else outcome,
            "overtakes": ref.overtakes,
            "collisions": ref.collisions,
            "sumo_collisions": ref.sumo_collisions,
            "min_gap_m": rounded(ref.min_gap),
            "min_ttc_s": rounded(ref.min_ttc),
            "time_in_left_lane_s": rounded(ref.time_in_left),
            "max_abs_steer_rad": rounded(self.steer_peak) if self.steer_peak >= 0.0 else None,
            "max_abs_accel_mps2": rounded(self.accel_peak),
            "max_abs_lat_accel_mps2": rounded(self.lat_accel_peak),
            "rms_tracking_error_m": rounded(math.sqrt(self.tracking_sq_sum / self.tracking_n))
            if tracked else None,
            "plans": len(plans),
            "plan_failures": plans.failures,
            "plan_ms_median": rounded(float(np.median(ms)), 3) if ms else None,
            "plan_ms_max": rounded(float(np.max(ms)), 3) if ms else None,
            "sim_time_s": rounded(max(self.t_end, 0.0)),
            "wall_time_s": round(wall, 4),
            "seed": seed,
            "min_headway_m": rounded(ref.min_headway),
            "min_time_headway_s": rounded(ref.min_time_headway),
            "min_cut_in_time_gap_s": rounded(ref.min_cut_in_gap),
            "min_return_margin_s": rounded(ref.min_return_margin),
            "min_lateral_clearance_m": rounded(ref.min_lateral_clearance),
            "max_time_in_left_lane_s": rounded(ref.max_time_in_left),
            "max_speed_mps": rounded(ref.max_speed),
            "plan_ms_p99": rounded(float(np.percentile(ms, 99)), 3) if ms else None,
            "no_overtake_reason": plans.no_overtake_reason() if outcome == "no_overtake" else None,
            "collision_t_s": rounded(hit.t) if hit else None,
            "collision_with": hit.vehicle if hit else None,
            "collision_kind": hit.kind if hit else None,
            "collision_rel_speed_mps": rounded(hit.rel_speed) if hit else None,
            "overtake_duration_s": rounded(ref.overtake_duration),
            "first_overtake_t_s": rounded(ref.first_overtake_t),
            "unfinished_overtake": ref.unfinished_overtake,
            "max_tracking_error_m": rounded(self.tracking_max) if tracked else None,
            "event_replans": plans.event_replans,
            # braking reactions of SUMO drivers to the ego (cosim/reaction.py)
            "ego_reactions": ego_reactions,
            "driver": driver,
            "end_reason": end.reason,
            # t = 0 vehicles SUMO could not insert where asked (too close to the one ahead)
            "vehicles_not_inserted": not_inserted,
            "error": end.error,
        }
        return {k: values[k] for k in SUMMARY_KEYS + SAFETY_KEYS + RUN_KEYS}

    def commit(self) -> None:
        """Rename the streamed run files into place (docs/formats.md "Run files")."""
        if self.trace is not None:
            self.trace.commit()
        self.plans.commit()
        if self.traffic is not None:
            self.traffic.commit()


def failed_summary(scenario: str, seed: int, driver: str, error: str) -> dict:
    """The summary of a run that failed before its loop produced anything: every metric null."""
    values = {"scenario": scenario, "outcome": "error", "seed": seed, "driver": driver,
              "end_reason": "error", "error": error}
    return {k: values.get(k) for k in FAILED_RUN_KEYS}
