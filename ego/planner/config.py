"""Planner parameters: one typed tree of groups, every setting with its unit, default, bounds and
meaning declared once (ego/settings.py; docs/planner.md "Configuration" lists them, and
tests/docs/test_config_docs.py keeps that table in step with this file).

Physical defaults follow the internship report (§2.3: 40 s horizon, re-optimised every 2 s) and the
lethargy QP of docs/planner.md; the limits and margins are those of a Volvo S60 on 3.5 m lanes.
Code reads ``cfg.limits.ax_min``; a scenario's flat ``planner:`` block maps onto the tree by name
(``PlannerConfig.from_flat``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ego.settings import Group, Tree, setting, settings_of

__all__ = ["Fallback", "Grid", "Limits", "Margins", "Orders", "Output", "PlannerConfig", "Scope",
           "Solve", "Verify", "Weights"]


@dataclass(frozen=True, slots=True)
class Grid(Group):
    """The horizon and the s-grid of the QP (docs/planner.md "Grid")."""

    horizon: float = setting(40.0, "s", "T_h: the s-horizon covers T_h (vref − vL) (report §2.3)",
                             gt=0)
    fine_time: float = setting(3.0, "s", "nominal travel covered by the fine intervals", gt=0)
    fine_intervals: int = setting(30, "", "grid intervals next to the ego", ge=1)
    intervals: int = setting(100, "", "grid intervals in all (one QP size for every plan); at "
                             "least `fine_intervals` + 4", ge=1)

    def check(self) -> list[str]:
        if self.intervals < self.fine_intervals + 4:
            return [f"intervals must be >= fine_intervals + 4 (got {self.intervals} and "
                    f"{self.fine_intervals})"]
        return []


@dataclass(frozen=True, slots=True)
class Scope(Group):
    """When the planner is called and plans, what it sees (docs/planner.md "Stages")."""

    replan_period: float | None = setting(
        2.0, "s", "re-optimisation period (read by the driver); null = once", gt=0)
    min_speed_advantage: float = setting(1.4, "m/s", "plan only if vref − vL ≥ this", ge=0)
    detection_range: float = setting(1000.0, "m", "vehicles farther away are not seen (the sight "
                                     "distance; at most `ego.sensor_range` in a co-simulation)",
                                     gt=0)
    unseen_oncoming: bool = setting(True, "", "on a two-way road, when every oncoming car seen "
                                    "passes first or none is seen, assume one more (unseen, at "
                                    "`detection_range`) after them")
    v0_clip_tol: float = setting(1.0, "m/s", "plan from vL + eps if vx ≥ vL + eps − this", ge=0)


@dataclass(frozen=True, slots=True)
class Limits(Group):
    """Speed and input limits, rows C2–C7 and the occupancy row (docs/planner.md "The QP")."""

    v_max: float | None = setting(None, "m/s", "planned speed limit; null = set speed + 2.78 "
                                  "(10 km/h); always capped at the road's limit − "
                                  "`speed_limit_margin`", gt=0)
    speed_limit_margin: float = setting(0.1, "m/s", "planned speeds stay this far below the "
                                        "road's limit", ge=0)
    eps_speed: float = setting(0.5, "m/s", "vx ≥ vL + eps (C2: time is a function of s)", gt=0)
    ax_min: float = setting(-4.0, "m/s²", "lowest planned acceleration (C3)", lt=0)
    ax_max: float = setting(1.0, "m/s²", "highest planned acceleration (C3)", gt=0)
    vy_max: float = setting(4.0, "m/s", "highest planned lateral speed (C5)", gt=0)
    ay_max: float = setting(2.0, "m/s²", "highest planned lateral acceleration (C6)", gt=0)
    jy_max: float = setting(2.5, "m/s³", "highest planned lateral jerk (C7)", gt=0)
    heading_max_deg: float = setting(10.0, "deg", "largest planned heading, \\|dY/dX\\| ≤ tan "
                                     "α (C4)", gt=0, lt=45)
    max_time_in_left: float = setting(15.0, "s", "longest stay in the left lane; plans keep 0.5 s "
                                      "below it for the tracking lag",
                                      gt=0)

    @property
    def tan_heading(self) -> float:
        """tan α of C4 (-)."""
        return math.tan(math.radians(self.heading_max_deg))


@dataclass(frozen=True, slots=True)
class Margins(Group):
    """Margins and time lags of the corridor (docs/planner.md "Corridor")."""

    m_lat: float = setting(0.3, "m", "side-by-side clearance to vehicles", ge=0)
    m_road: float = setting(0.2, "m", "clearance to the lane and road edges", ge=0)
    m_lon: float = setting(5.0, "m", "bumper-to-bumper margin in every zone", ge=0)
    tau_f: float = setting(1.0, "s", "approach gap: the lateral overlap with the leader ends "
                           "`m_lon` + `tau_f` (vref − vL) behind it", ge=0)
    ttc_min: float = setting(1.5, "s", "time to collision kept with any vehicle ahead in a "
                             "shared lane (QP speed bound on the approach, verified)", gt=0)
    return_time_gap: float = setting(1.0, "s", "time gap to the overtaken vehicle at the return",
                                     ge=0)
    rss_response: float = setting(1.0, "s", "RSS: the follower's response time", ge=0)
    rss_accel: float = setting(1.0, "m/s²", "RSS: its acceleration during the response", ge=0)
    rss_brake_follower: float = setting(4.0, "m/s²", "RSS: braking it applies at least", gt=0)
    rss_brake_ego: float = setting(6.0, "m/s²", "RSS: braking the ego applies at most", gt=0)
    tau_onc: float = setting(2.0, "s", "the footprint leaves the oncoming lane at least this "
                             "long before it would meet an oncoming car", ge=0)
    tau_onc_after: float = setting(0.5, "s", "... and enters it only this long after an "
                                   "oncoming car passed", ge=0)
    adj_time_gap: float = setting(1.0, "s", "time gap to an adjacent car in the left lane", ge=0)
    lane_change_time: float = setting(3.0, "s", "room for one lane change each side of the "
                                      "critical zone, at vref − vL", gt=0)
    ramp_time: float = setting(2.0, "s", "width of a ramp's cone in closing time (own lane → "
                               "left-lane centre)", gt=0)


@dataclass(frozen=True, slots=True)
class Weights(Group):
    """Cost weights, the authors' physical weights (docs/planner.md "Cost")."""

    w_y: float = setting(0.1, "", "W_y: (Y − yref)², the lateral error", ge=0)
    w_y_crit: float = setting(1.0, "", "W_y beside the leader (yref = left-lane centre)", ge=0)
    w_dy: float = setting(20.0, "", "W_dy: p², the lateral slope dY/ds (≈ vy²)", ge=0)
    w_ddy: float = setting(400.0, "", "W_ddy: (p′)², its change (≈ ay²)", ge=0)
    w_v: float = setting(0.01, "", "(v − vref)², mapped to z: W_z = w_v v̄⁴", ge=0)
    w_dv: float = setting(2.0, "", "W_dv: v′² (≈ ax²), as q² z̄⁻⁴", ge=0)
    w_ddv: float = setting(100.0, "", "W_ddv: v″² (≈ longitudinal jerk²), as (q′)² z̄⁻⁴", ge=0)


@dataclass(frozen=True, slots=True)
class Orders(Group):
    """Candidate orders and the screens before each solve (docs/planner.md "Orders",
    "Screens")."""

    max_candidates: int = setting(8, "", "candidate orders solved per call", ge=1)
    max_gaps: int = setting(3, "", "oncoming gaps kept per platoon and adjacent gap", ge=1)
    platoon_gap: float = setting(0.0, "m", "overtake the next leader together with the first "
                                 "only if its window starts less than this after theirs", ge=0)
    screen_orders: bool = setting(True, "", "necessary-condition time screen before each QP")
    prune_ramps: bool = setting(True, "", "drop ramp rows that cannot bind (exact)")
    screen_slack: float = setting(0.05, "", "relative loosening of the time screen's limits",
                                  ge=0)
    screen_slack_t: float = setting(0.2, "s", "absolute loosening of the time screen", ge=0)
    widen_slope: float = setting(0.25, "", "corridor widening at s = 0 when the ego is outside "
                                 "it: the return slope, as a fraction of the heading limit", ge=0)


@dataclass(frozen=True, slots=True)
class Solve(Group):
    """The solver and its passes (docs/planner.md "Solving")."""

    solver: str = setting("osqp", "", "OSQP directly (cached), or any `qpsolvers` back-end "
                          "installed")
    fallback_solver: str | None = setting(None, "", "second solver for a candidate OSQP did not "
                                          "solve (e.g. \"piqp\"); null = none")
    iteration_budget: int = setting(350, "", "solver iterations per planner call, all "
                                    "candidates", ge=1)
    osqp_max_iter: int = setting(200, "", "iterations per OSQP solve (not \"solved\" = "
                                 "infeasible)", ge=1)
    osqp_eps_abs: float = setting(2e-3, "row units", "OSQP absolute tolerance (see `row_tol`)",
                                  gt=0)
    osqp_eps_rel: float = setting(2e-3, "row units", "OSQP relative tolerance", ge=0)
    osqp_polish: bool = setting(True, "", "polish every solve (exact active constraints)")
    osqp_check_termination: int = setting(5, "", "iterations between convergence checks", ge=1)
    osqp_adaptive_rho_interval: int = setting(50, "", "iterations between step-size updates "
                                              "(each refactorises the KKT matrix)", ge=1)
    osqp_scaling: int = setting(0, "", "Ruiz passes (the rows are scaled by hand, qp.py)")
    row_tol: tuple[float, ...] = setting(
        (0.005, 0.001, 0.02, 0.02, 0.05), "m/s², rad, m/s, m/s², m/s³",
        "what `osqp_eps_abs` means on the C3, C4, C5, C6, C7 rows (C4 and C5 are one row, "
        "in heading units: the C5 entry is not used)", gt=0, items=5)
    accel_tighten: float = setting(0.97, "", "C3 band scale: room for the solver's tolerance",
                                   gt=0, le=1)
    lat_tighten: float = setting(0.85, "", "C6/C7 band scale: room for their linearisation",
                                 gt=0, le=1)
    relin_passes: int = setting(1, "", "extra passes linearised at the solution (SQP step)", ge=0)
    repair_passes: int = setting(2, "", "re-solves with the rows tightened where the exact check "
                                 "found a limit broken", ge=0)
    relin_tol: float = setting(0.10, "", "skip the relinearisation if max \\|z − z̄\\|/z̄ ≤ "
                               "this", ge=0)
    fast_relin: bool = setting(True, "", "retry an infeasible speed-needing order linearised on a "
                               "full-acceleration profile")
    max_slots: int = setting(16, "", "cached QP structures (solver objects) and remembered "
                             "solutions, least recently used out", ge=1)


@dataclass(frozen=True, slots=True)
class Verify(Group):
    """Tolerances of the exact check and the verification against the predicted traffic
    (docs/planner.md "Solving", "Prediction", "Verification")."""

    tol_accel: float = setting(0.01, "m/s²", "tolerance on every acceleration limit", gt=0)
    tol_pos: float = setting(0.01, "m", "tolerance on every position constraint", gt=0)
    tol_rel: float = setting(0.01, "", "relative tolerance on speed and heading limits", ge=0)
    verify_lon_margin: float = setting(1.0, "m", "longitudinal clearance required in "
                                       "verification", ge=0)
    verify_lat_margin: float = setting(0.15, "m", "lateral clearance required in verification",
                                       ge=0)
    accel_prediction_time: float = setting(2.0, "s", "measured accelerations are extrapolated "
                                           "this long, then the speed held", ge=0)


@dataclass(frozen=True, slots=True)
class Fallback(Group):
    """Abort manoeuvres when no plan verifies (docs/planner.md "Fallbacks")."""

    abort_ay_max: float = setting(3.0, "m/s²", "lateral acceleration of an abort", gt=0)
    abort_jy_max: float = setting(6.0, "m/s³", "lateral jerk of an abort", gt=0)


@dataclass(frozen=True, slots=True)
class Output(Group):
    """The trajectory handed to the controllers (docs/planner.md "Output")."""

    output_dt: float = setting(0.05, "s", "trajectory grid = verification grid", gt=0)
    tail_time: float = setting(5.0, "s", "lane-keeping tail after the horizon", ge=0)


@dataclass(frozen=True, slots=True)
class PlannerConfig(Tree):
    """Every setting of the planner, by group (docs/planner.md "Configuration")."""

    grid: Grid = field(default_factory=Grid)
    scope: Scope = field(default_factory=Scope)
    limits: Limits = field(default_factory=Limits)
    margins: Margins = field(default_factory=Margins)
    weights: Weights = field(default_factory=Weights)
    orders: Orders = field(default_factory=Orders)
    solve: Solve = field(default_factory=Solve)
    verify: Verify = field(default_factory=Verify)
    fallback: Fallback = field(default_factory=Fallback)
    output: Output = field(default_factory=Output)


settings_of(PlannerConfig)   # setting names unique across the groups (TypeError otherwise)
