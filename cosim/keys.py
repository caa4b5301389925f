"""The names of a run's summary keys, in the order result files list them (docs/formats.md
"Summary keys"): SUMMARY_KEYS first, then SAFETY_KEYS, then RUN_KEYS."""
from __future__ import annotations

SUMMARY_KEYS = (
    "scenario", "outcome", "overtakes", "collisions", "sumo_collisions", "min_gap_m", "min_ttc_s",
    "time_in_left_lane_s", "max_abs_steer_rad", "max_abs_accel_mps2", "max_abs_lat_accel_mps2",
    "rms_tracking_error_m", "plans", "plan_failures", "plan_ms_median", "plan_ms_max",
    "sim_time_s", "wall_time_s", "seed",
)
SAFETY_KEYS = (
    "min_headway_m", "min_time_headway_s", "min_cut_in_time_gap_s", "min_return_margin_s",
    "min_lateral_clearance_m", "max_time_in_left_lane_s", "max_speed_mps", "plan_ms_p99",
    "no_overtake_reason", "collision_t_s", "collision_with", "collision_kind",
    "collision_rel_speed_mps",
)
# the pass, the tracking peak and the event replans, the traffic's reactions to the ego, then
# who drove and how the run ended
RUN_KEYS = (
    "overtake_duration_s", "first_overtake_t_s", "unfinished_overtake", "max_tracking_error_m",
    "event_replans", "ego_reactions", "driver", "end_reason", "vehicles_not_inserted", "error",
)
# the keys of a run that failed before its loop produced anything: every metric null
FAILED_RUN_KEYS = SUMMARY_KEYS + SAFETY_KEYS + ("driver", "end_reason", "error")
