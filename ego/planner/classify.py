"""Classification of the surrounding traffic (report §2.2; planner.md §2.6).

Only x, y (footprint centre, road frame) and heading psi are used for the classes, never
lane ids: a vehicle is in the ego lane if its centre is in y in (-w, 0), in the left lane if
y in [0, w]; it drives with the ego if cos(psi) > 0, against it otherwise.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ego.types import EgoState, RoadGeometry, TrafficSnapshot


@dataclass(frozen=True, slots=True)
class Classified:
    """Indices into the snapshot, each sorted by longitudinal distance dx = x - x_ego (m)."""

    same_lane: np.ndarray   # ego lane, same direction, ahead or not yet cleared (leader candidates)
    oncoming: np.ndarray    # opposite direction (any lane), not yet passed
    adjacent: np.ndarray    # left lane, same direction (one_way roads, or odd traffic on two_way)
    dx: np.ndarray          # m, x - x_ego for every vehicle of the snapshot


def classify(ego: EgoState, traffic: TrafficSnapshot, road: RoadGeometry, ego_length: float,
             detection_range: float, behind_range: float) -> Classified:
    """Split the snapshot into leader candidates, oncoming and adjacent vehicles.

    behind_range (m): how far behind the ego an own-lane vehicle still counts (a vehicle being
    overtaken while the ego is in the left lane); the planner passes 0 when the ego is wholly in
    its own lane.
    """
    w = road.lane_width
    dx = np.asarray(traffic.x, float) - ego.x
    if len(traffic) == 0:
        e = np.zeros(0, dtype=int)
        return Classified(e, e, e, dx)
    y = np.asarray(traffic.y, float)
    fwd = np.cos(np.asarray(traffic.psi, float)) > 0.0
    seen = np.abs(dx) <= detection_range
    half_len = 0.5 * (np.asarray(traffic.length, float) + ego_length)   # m, CG-to-CG contact
    in_ego_lane = (y < 0.0) & (y > -w)
    in_left_lane = (y >= 0.0) & (y <= w)

    same = seen & fwd & in_ego_lane & (dx > -behind_range)
    onc = seen & ~fwd & (dx > -half_len)            # moving away once its front passed our rear
    adj = seen & fwd & in_left_lane

    def _sorted(mask: np.ndarray) -> np.ndarray:
        idx = np.flatnonzero(mask)
        return idx[np.argsort(dx[idx], kind="stable")]

    return Classified(_sorted(same), _sorted(onc), _sorted(adj), dx)
