"""Planner parameters (defaults: planner.md §3; weights: planner.md §2.4)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PlannerConfig:
    # horizon and re-planning (planner.md §2.1, §2.5)
    horizon: float = 40.0                 # s, T_h: S = max(T_h*dv_ref, sL + lLr,ln + 30 m)
    replan_period: float | None = 2.0     # s; None = optimise once (used by the driver, stored here)
    solver: str = "osqp"                  # "osqp" (direct, cached) or a qpsolvers.available_solvers name
    ds: float = 0.5                       # m, s-grid step
    # speed and input limits (planner.md §2.3)
    v_max: float | None = None            # m/s; None = set_speed + 2.78 (10 km/h)
    eps_speed: float = 0.5                # m/s, epsilon in vx >= vL + eps (C2)
    ax_min: float = -4.0                  # m/s^2
    ax_max: float = 1.0                   # m/s^2
    vy_max: float = 4.0                   # m/s
    ay_max: float = 2.0                   # m/s^2 (C6, approximate)
    heading_max_deg: float = 10.0         # deg, |dY/dX| <= tan(alpha) (C4)
    # margins and time lags (planner.md §2.6, §3)
    m_lat: float = 0.3                    # m, lateral clearance to vehicles
    m_road: float = 0.2                   # m, clearance to lane / road edges
    m_lon: float = 5.0                    # m, longitudinal margin in the zones
    tau_f: float = 1.0                    # s
    tau_r: float = 0.5                    # s
    tau_fl: float = 5.5                   # s
    tau_rl: float = 5.0                   # s
    # cost weights (planner.md §2.4, the authors' physical weights)
    w_y: float = 0.1
    w_y_crit: float = 1.0                 # w_y inside the critical zone (yref = lane-2 centre):
                                          # the ego CG reaches ~1.65-1.72 m (centre 1.75 m)
    w_dy: float = 20.0
    w_ddy: float = 400.0
    w_v: float = 0.01
    w_dv: float = 2.0
    w_ddv: float = 100.0
    # when to plan at all (report §2.5 step 1, planner.md §4.4)
    min_speed_advantage: float = 1.4      # m/s, need vref - vL >= this
    detection_range: float = 1000.0       # m, vehicles farther than this are not seen (an oncoming
                                          # car closes at ~40 m/s: 1000 m is ~25 s of warning)
    # --- implementation settings (not in planner.md) ---
    v0_clip_tol: float = 1.0              # m/s: plan from vL+eps if vx >= vL+eps-tol, else skip
    accel_tighten: float = 0.97           # C3 band scale: covers the discretisation (planner.md §2.3)
    relin_passes: int = 1                 # extra C3 re-linearisation passes (planner.md §2.5 step 4)
    relin_fallback_warm: bool = False     # also re-linearise fallback-solver (PIQP) solves
                                          # linearised at the shifted previous solution
    relin_tol: float = 0.20               # skip the extra pass if max |z - zbar|/zbar <= this
    stale_tol: float = 0.15               # reuse the factorised zbar if within this of the new one
    fast_relin: bool = True               # if infeasible, retry linearised at full acceleration
    lat_accel_rows: bool = False          # C6 rows (planner.md §2.3, optional; cost Wddy ~ ay^2)
    max_candidates: int = 12              # order/gap candidates solved per plan (§2.6)
    platoon_gap: float = 0.0             # m: overtake the next leader together with the first
                                          # only if its window starts less than this after theirs
    widen_slope: float = 0.25             # box widening at k = 0 (planner.md §4 case 8): the
                                          # return slope, as a fraction of the heading limit
    max_gaps: int = 3                     # oncoming gaps kept per platoon (and adjacent gap),
                                          # nearest first, among those passing the time screen
    unseen_oncoming: bool = True          # when every oncoming car seen passes first, one more
                                          # (unseen, at detection_range) comes after the ego
    screen_orders: bool = True            # necessary-condition time screen before each QP
    prune_ramps: bool = True              # drop ramp rows that cannot bind (exact)
    screen_slack: float = 0.05            # relative loosening of the time screen's limits
    screen_slack_t: float = 0.2           # s, absolute loosening of the time screen
    max_slots: int = 16                   # cached solver objects (one per QP size and order)
    s_quantum: float = 10.0               # m, the s-horizon S is rounded up to a multiple
    osqp_max_iter: int = 4000             # planner.md §3 note: cap, non-"solved" = infeasible
    fallback_solver: str | None = "piqp"  # re-solve a candidate OSQP did not solve (planner.md §3:
                                          # OSQP stalls on low-speed "O first" QPs, PIQP does not)
    o_first_fallback: bool = True         # "O first" candidates go straight to the fallback
                                          # solver (OSQP needs > 300 iterations on most)
    fallback_after_iter: int = 300        # OSQP cap when a fallback solver is set (OSQP stalls
                                          # on "O first" QPs: hand over to PIQP early)
    osqp_eps_abs: float = 3e-3            # in the row units: m (Y, ramps), s (t), see row_tol
    osqp_eps_rel: float = 3e-3
    osqp_polish: bool = False             # polish every solve (the cold first solve always is)
    osqp_check_termination: int = 5       # iterations between convergence checks
    row_tol: tuple = (0.01, 0.002, 0.02, 0.02)  # solver accuracy of the C3 (m/s2), C4 (rad),
                                          # C5 (m/s), C6 (m/s2) rows: the rows are scaled so
                                          # that eps_abs means these (qp.py)
    osqp_scaling: int = 0                 # Ruiz passes; 0 was 2-5x fewer iterations here (bench)
    verify_tol: float = 0.05              # relative tolerance on ax, vy, heading
    verify_lon_margin: float = 1.0        # m, longitudinal clearance required in verification
    verify_lat_margin: float = 0.15       # m, lateral clearance required in verification
    output_dt: float = 0.05               # s, Trajectory grid = verification grid (§2.7, §2.5)
    tail_time: float = 5.0                # s, lane-keeping tail after the horizon end

    def __post_init__(self) -> None:
        assert self.horizon > 0 and self.ds > 0
        assert self.ax_min < 0 < self.ax_max
        assert self.eps_speed > 0 and self.vy_max > 0 and self.ay_max > 0
        assert 0 < self.heading_max_deg < 45
