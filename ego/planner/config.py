"""Planner parameters, every one with its unit (docs/planner.md lists them all with their meaning).

Physical defaults follow the internship report (§2.3: 40 s horizon, re-optimised every 2 s) and the
lethargy QP of docs/planner.md; the limits and margins are those of a Volvo S60 on 3.5 m lanes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields


@dataclass(frozen=True)
class PlannerConfig:
    # --- horizon and grid (docs/planner.md "Grid") ------------------------------------------
    horizon: float = 40.0                 # s, T_h: the s-horizon covers T_h * (vref - vL)
    replan_period: float | None = 2.0     # s; None = optimise once (read by the driver)
    fine_time: float = 3.0                # s of nominal travel covered by the fine intervals
    fine_intervals: int = 30              # grid intervals next to the ego (grid.py)
    intervals: int = 100                  # grid intervals in all (one QP size for every plan)
    # --- speed and input limits (C2-C6) -------------------------------------------------------
    v_max: float | None = None            # m/s; None = set speed + 2.78 (10 km/h); always capped
                                          # at the road's speed limit - speed_limit_margin
    speed_limit_margin: float = 0.1       # m/s, planned speeds stay this far below the limit
    eps_speed: float = 0.5                # m/s, vx >= vL + eps (C2: time is a function of s)
    ax_min: float = -4.0                  # m/s^2, C3
    ax_max: float = 1.0                   # m/s^2, C3
    vy_max: float = 4.0                   # m/s, C5
    ay_max: float = 2.0                   # m/s^2, lateral acceleration (C6)
    jy_max: float = 2.5                   # m/s^3, lateral jerk (C7)
    heading_max_deg: float = 10.0         # deg, |dY/dX| <= tan(alpha) (C4)
    max_time_in_left: float = 15.0        # s, longest stay in the left lane a plan may use
    # --- margins and time lags (docs/planner.md "Corridor") ----------------------------------
    m_lat: float = 0.3                    # m, side-by-side clearance to vehicles
    m_road: float = 0.2                   # m, clearance to the lane and road edges
    m_lon: float = 5.0                    # m, bumper-to-bumper margin in every zone
    tau_f: float = 1.0                    # s at vref - vL: lateral overlap with the leader ends
                                          # m_lon + tau_f (vref - vL) behind it
    ttc_min: float = 1.5                  # s, time to collision kept with any vehicle ahead in a
                                          # shared lane (QP speed bound on the approach, verified)
    return_time_gap: float = 1.0          # s, time gap to the overtaken vehicle at the return
    rss_response: float = 1.0             # s, its driver's response time (RSS distance, below)
    rss_accel: float = 1.0                # m/s^2, its acceleration during the response
    rss_brake_follower: float = 4.0       # m/s^2, braking it applies at least
    rss_brake_ego: float = 6.0            # m/s^2, braking the ego applies at most
    tau_onc: float = 2.0                  # s, the ego's footprint leaves the oncoming lane at least
                                          # this long before it would meet an oncoming car
    tau_onc_after: float = 0.5            # s, ... and enters it only this long after one passed
    adj_time_gap: float = 1.0             # s, time gap to an adjacent car in the left lane
    lane_change_time: float = 3.0         # s at vref - vL: room for one lane change on each side
                                          # of the critical zone (the overtaking window)
    ramp_time: float = 2.0                # s of closing: width of a ramp's cone (own lane ->
                                          # left-lane centre)
    # --- cost weights (the authors' physical weights, docs/planner.md "Cost") ----------------
    w_y: float = 0.1
    w_y_crit: float = 1.0                 # w_y beside the leader (yref = left-lane centre)
    w_dy: float = 20.0
    w_ddy: float = 400.0
    w_v: float = 0.01
    w_dv: float = 2.0
    w_ddv: float = 100.0
    # --- when to plan, what is seen ------------------------------------------------------------
    min_speed_advantage: float = 1.4      # m/s, plan only if vref - vL >= this
    detection_range: float = 1000.0       # m, vehicles farther than this are not seen
    unseen_oncoming: bool = True          # when every oncoming car seen passes first, one more
                                          # (unseen, at detection_range) comes after the ego
    v0_clip_tol: float = 1.0              # m/s: plan from vL + eps if vx >= vL + eps - this
    # --- orders and screens (docs/planner.md "Orders") --------------------------------------
    max_candidates: int = 8               # candidate orders solved per call
    max_gaps: int = 3                     # oncoming gaps kept per platoon and adjacent gap
    platoon_gap: float = 0.0              # m: overtake the next leader together with the first
                                          # only if its window starts less than this after theirs
    screen_orders: bool = True            # necessary-condition time screen before each QP
    prune_ramps: bool = True              # drop ramp rows that cannot bind (exact)
    screen_slack: float = 0.05            # relative loosening of the time screen's limits
    screen_slack_t: float = 0.2           # s, absolute loosening of the time screen
    widen_slope: float = 0.25             # corridor widening at s = 0 when the ego is outside it:
                                          # the return slope, as a fraction of the heading limit
    # --- solver (docs/planner.md "Solving") ---------------------------------------------------
    solver: str = "osqp"                  # "osqp" (direct, cached) or a qpsolvers.available_solvers name
    fallback_solver: str | None = None    # solver for a candidate OSQP did not solve (e.g. "piqp")
    iteration_budget: int = 350           # solver iterations per planner call, all candidates
    osqp_max_iter: int = 200              # iterations per OSQP solve (non-"solved" = infeasible)
    osqp_eps_abs: float = 2e-3            # in row units (see row_tol)
    osqp_eps_rel: float = 2e-3
    osqp_polish: bool = True              # polish every solve (exact active constraints)
    osqp_check_termination: int = 5       # iterations between convergence checks
    osqp_adaptive_rho_interval: int = 50  # iterations between step-size updates (each one
                                          # refactorises the KKT matrix: bounded cost)
    osqp_scaling: int = 0                 # Ruiz passes (the rows are scaled by hand, qp.py)
    row_tol: tuple = (0.005, 0.001, 0.02, 0.02, 0.05)  # what eps_abs means on the C3 (m/s^2),
                                          # C4 (rad), C5 (m/s), C6 (m/s^2), C7 (m/s^3) rows
    accel_tighten: float = 0.97           # C3 band scale: room for the solver's tolerance
    lat_tighten: float = 0.85             # C6/C7 band scale: room for their linearisation
    relin_passes: int = 1                 # extra passes linearised at the solution (SQP step)
    repair_passes: int = 2                # re-solves with the rows tightened where the exact
                                          # check found a limit broken (check.py)
    relin_tol: float = 0.10               # skip that pass if max |z - zbar|/zbar <= this
    fast_relin: bool = True               # if infeasible, retry linearised at full acceleration
    max_slots: int = 16                   # cached QP structures (solver objects) and remembered
                                          # solutions (warm starts), least recently used out
    # --- verification and output (docs/planner.md "Verification") --------------------------
    tol_accel: float = 0.01               # m/s^2, tolerance on every acceleration limit
    tol_pos: float = 0.01                 # m, tolerance on every position constraint
    tol_rel: float = 0.01                 # relative tolerance on speed and heading limits
    verify_lon_margin: float = 1.0        # m, longitudinal clearance required in verification
    verify_lat_margin: float = 0.15       # m, lateral clearance required in verification
    accel_prediction_time: float = 2.0    # s, a vehicle's measured acceleration is extrapolated
                                          # this long in the verification, then its speed held
    abort_ay_max: float = 3.0             # m/s^2, lateral acceleration of an abort manoeuvre
    abort_jy_max: float = 6.0             # m/s^3, lateral jerk of an abort manoeuvre
    output_dt: float = 0.05               # s, trajectory grid = verification grid
    tail_time: float = 5.0                # s, lane-keeping tail after the horizon end

    def __post_init__(self) -> None:
        problems = config_problems(self)
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def tan_heading(self) -> float:
        return math.tan(math.radians(self.heading_max_deg))


_POSITIVE = ("horizon", "fine_time", "eps_speed", "ax_max", "vy_max", "ay_max", "jy_max",
             "max_time_in_left", "ttc_min", "rss_brake_follower", "rss_brake_ego",
             "lane_change_time", "ramp_time", "detection_range", "osqp_eps_abs", "output_dt",
             "tol_accel", "tol_pos", "abort_ay_max", "abort_jy_max", "accel_tighten",
             "lat_tighten")
_NON_NEGATIVE = ("speed_limit_margin", "m_lat", "m_road", "m_lon", "tau_f", "return_time_gap",
                 "rss_response", "rss_accel", "tau_onc", "tau_onc_after", "adj_time_gap",
                 "w_y", "w_y_crit", "w_dy", "w_ddy", "w_v", "w_dv", "w_ddv",
                 "min_speed_advantage", "v0_clip_tol", "platoon_gap", "screen_slack",
                 "screen_slack_t", "widen_slope", "osqp_eps_rel", "relin_tol", "tol_rel",
                 "verify_lon_margin", "verify_lat_margin", "accel_prediction_time", "tail_time")
_COUNTS = ("fine_intervals", "intervals", "max_candidates", "max_gaps", "iteration_budget",
           "osqp_max_iter", "osqp_check_termination", "osqp_adaptive_rho_interval", "max_slots")
_NON_NEGATIVE_COUNTS = ("relin_passes", "repair_passes")


def config_problems(c: PlannerConfig) -> list[str]:
    """Every inconsistency of a configuration, one message each (empty if it is valid)."""
    out = []
    for f in fields(c):
        v = getattr(c, f.name)
        if isinstance(v, float) and not math.isfinite(v):
            out.append(f"{f.name} must be finite (got {v})")
    for name in _POSITIVE:
        if not getattr(c, name) > 0:
            out.append(f"{name} must be > 0 (got {getattr(c, name)})")
    for name in _NON_NEGATIVE:
        if not getattr(c, name) >= 0:
            out.append(f"{name} must be >= 0 (got {getattr(c, name)})")
    for name in _COUNTS:
        v = getattr(c, name)
        if not (isinstance(v, int) and v >= 1):
            out.append(f"{name} must be an integer >= 1 (got {v!r})")
    for name in _NON_NEGATIVE_COUNTS:
        v = getattr(c, name)
        if not (isinstance(v, int) and v >= 0):
            out.append(f"{name} must be an integer >= 0 (got {v!r})")
    if not c.ax_min < 0:
        out.append(f"ax_min must be < 0 (got {c.ax_min})")
    if not 0 < c.heading_max_deg < 45:
        out.append(f"heading_max_deg must be in (0, 45) (got {c.heading_max_deg})")
    if c.replan_period is not None and not c.replan_period > 0:
        out.append(f"replan_period must be > 0 or null (got {c.replan_period})")
    if c.v_max is not None and not c.v_max > 0:
        out.append(f"v_max must be > 0 (got {c.v_max})")
    if isinstance(c.fine_intervals, int) and isinstance(c.intervals, int):
        if c.intervals < c.fine_intervals + 4:
            out.append(f"intervals must be >= fine_intervals + 4 (got {c.intervals} and "
                       f"{c.fine_intervals})")
    if c.accel_tighten > 1 or c.lat_tighten > 1:
        out.append("accel_tighten and lat_tighten must be <= 1")
    if not (isinstance(c.row_tol, (tuple, list)) and len(c.row_tol) == 5
            and all(isinstance(x, (int, float)) and x > 0 for x in c.row_tol)):
        out.append(f"row_tol must be 5 positive numbers (got {c.row_tol!r})")
    return out
