"""Stage 1 of a planner call: the situation (docs/planner.md "Stages").

The snapshot is split into leader candidates (own lane, ahead or being overtaken), oncoming and
adjacent vehicles (ego.lanes), each converted to the planner frame at the plan time, and the
prediction the plans are verified against is made (ego.prediction).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ego.lanes import half_extents, in_ego_lane, in_left_lane, uses_left_lane
from ego.prediction import Prediction, predict
from ego.types import EgoState, RoadGeometry, TrafficSnapshot, Trajectory

from .corridor import Vehicle
from .kernels import interp


@dataclass(frozen=True, slots=True)
class Situation:
    t: float
    ego: EgoState
    vx: float                 # m/s, inertial dX/dt of the ego
    vy: float                 # m/s, inertial dY/dt
    ax: float                 # m/s^2, the acceleration the ego is following (previous plan)
    ay: float                 # m/s^2, lateral acceleration now (vx * yaw rate)
    in_left: bool             # some part of the ego in the left lane
    Y0: float                 # m, planner-frame lateral position
    leaders: tuple            # Vehicles in the own lane ahead (or being overtaken), nearest first
    oncoming: tuple           # Vehicles driving against the ego, not yet passed, nearest first
    adjacent: tuple           # same-direction Vehicles in the left lane, rearmost first
    prediction: Prediction    # of all of them (verification)
    previous: Trajectory | None


def read_situation(t: float, ego: EgoState, traffic: TrafficSnapshot, previous: Trajectory | None,
                   road: RoadGeometry, ego_len: float, ego_wid: float, vref: float,
                   overtaking: tuple, cfg) -> Situation:
    """`overtaking`: ids of the leaders of the plan being tracked; they stay leader
    candidates until their window is cleared, also once the ego is back in its own lane."""
    w = road.lane_width
    c, s_ = math.cos(ego.psi), math.sin(ego.psi)
    vx = ego.vx * c - ego.vy * s_
    vy = ego.vx * s_ + ego.vy * c
    _, ego_hy = half_extents(ego.psi, ego_len, ego_wid)
    in_left = uses_left_lane(ego.y, ego_hy)
    ax0 = 0.0
    if previous is not None and len(previous.t) and previous.t[0] <= t <= previous.t[-1]:
        ax0 = float(interp(t, previous.t, previous.ax))

    xa, y, vxs, psi, L, W = traffic.arrays()
    x = xa + vxs * (t - traffic.t)
    dx = x - ego.x
    cos_psi = np.cos(psi)
    fwd = cos_psi > 0.0                              # ego.lanes.same_direction(psi)
    seen = np.abs(dx) <= cfg.scope.detection_range
    own = in_ego_lane(y, w)
    left = in_left_lane(y, w)
    half = 0.5 * (L + ego_len)

    # leader candidates: ahead in the own lane, or (ego in the left lane, or a platoon being
    # overtaken) not yet cleared by the overtaking window
    behind_ok = cfg.scope.detection_range if in_left else 0.0
    cand = seen & fwd & own & (dx > -behind_ok)
    if overtaking and not in_left:
        ids = {str(v): i for i, v in enumerate(traffic.ids)}
        for vid in overtaking:
            i = ids.get(vid)
            if i is not None and own[i] and fwd[i]:
                cand[i] = True
    s_lc = cfg.margins.lane_change_time * np.maximum(vref - vxs, 0.0)
    m = cfg.margins
    cleared = dx + half + m.m_lon + m.return_time_gap * np.maximum(vxs, 0.0) + s_lc <= 0
    # the vehicles by dx, ties in snapshot order: each group keeps that order (the same as a
    # stable sort of the group alone)
    order = dx.argsort(kind="stable")
    lead_idx = _sorted(cand & ~((dx <= 0) & cleared), order)
    onc_idx = _sorted(seen & ~fwd & (dx > -half), order)
    adj_idx = _sorted(seen & fwd & left, order)

    idx = lead_idx + onc_idx + adj_idx
    pred = predict(traffic, idx, cfg.verify.accel_prediction_time, t0=t)
    if idx:
        acc = (np.zeros(len(y)) if traffic.ax is None
               else np.asarray(traffic.ax, float) * cos_psi).tolist()
        vid, dxl, vl, yl, Ll, Wl = traffic.ids, dx.tolist(), vxs.tolist(), y.tolist(), L.tolist(), W.tolist()

    def vehicles(group: list) -> tuple:
        return tuple(Vehicle(str(vid[i]), dxl[i], vl[i], yl[i] + w, Ll[i], Wl[i], acc[i])
                     for i in group)

    return Situation(t, ego, vx, vy, ax0, ego.vx * ego.yaw_rate, bool(in_left), ego.y + w,
                     vehicles(lead_idx), vehicles(onc_idx), vehicles(adj_idx), pred, previous)


def _sorted(mask: np.ndarray, order: np.ndarray) -> list:
    """The indices where mask holds, in the given order."""
    return order[mask[order]].tolist()
