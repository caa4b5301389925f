"""The one definition of where a vehicle is on the road (docs/architecture.md "Frame").

Road frame: x along the road (+x is the ego's direction), y = 0 the line between the two
lanes, the ego lane is y in (-w, 0), the left lane y in (0, w). Classes come from positions and
headings only, never from SUMO's lane ids (SUMO reports a vehicle overtaking through the
opposite lane in that lane's frame).

- A vehicle is *in the ego lane* if the centre of its footprint is in (-w, 0), *in the left
  lane* if it is in [0, w].
- A footprint *uses* a lane if any part of it lies in that lane: the ego is "in the left lane"
  as soon as its left edge crosses y = 0.
- Two footprints *share a lane* (are on a collision course if both keep their lateral
  positions) if their lateral extents overlap: their lateral gap is negative.

Every predicate takes floats or numpy arrays alike (comparisons joined with ``&``), so the
per-step code and the vectorised planner use the same expressions, to the bit. Lateral
positions y (m), half extents half_y (m), lane width w (m), headings psi (rad).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

Y = Any   # a float or a numpy array of them


def half_extents(psi: float, length: float, width: float) -> tuple[float, float]:
    """Half sizes along x and y of the axis-aligned box around a footprint rotated by psi."""
    c, s = abs(math.cos(psi)), abs(math.sin(psi))
    return 0.5 * (length * c + width * s), 0.5 * (length * s + width * c)


def in_ego_lane(y: Y, lane_width: float) -> Y:
    """Centre of a footprint in the ego lane, y in (-w, 0)."""
    return (y > -lane_width) & (y < 0.0)


def in_left_lane(y: Y, lane_width: float) -> Y:
    """Centre of a footprint in the left lane, y in [0, w]."""
    return (y >= 0.0) & (y <= lane_width)


def uses_ego_lane(y: Y, half_y: Y, lane_width: float) -> Y:
    """Some part of a footprint (centre y, lateral half extent half_y) in the ego lane."""
    return (y - half_y < 0.0) & (y + half_y > -lane_width)


def uses_left_lane(y: Y, half_y: Y) -> Y:
    """Some part of a footprint (centre y, lateral half extent half_y) in the left lane."""
    return y + half_y > 0.0


def wholly_in_ego_lane(y: Y, half_y: Y, lane_width: float) -> Y:
    """The whole footprint in the ego lane (edges included)."""
    return (y + half_y <= 0.0) & (y - half_y >= -lane_width)


def lateral_gap(y1: Y, hy1: Y, y2: Y, hy2: Y) -> Y:
    """Lateral gap (m) between two footprints; negative when their lateral extents overlap,
    i.e. when they share a lane."""
    return abs(y1 - y2) - hy1 - hy2


def bands_overlap(lo1: float, hi1: float, lo2: float, hi2: float) -> bool:
    """Two lateral bands [lo, hi] overlap (by more than a point)."""
    return lo1 < hi2 and lo2 < hi1


def same_direction(psi: Y) -> Y:
    """The vehicle drives along +x (with the ego)."""
    return (np.cos(psi) if isinstance(psi, np.ndarray) else math.cos(psi)) > 0.0
