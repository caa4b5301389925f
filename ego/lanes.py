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
  positions) if their lateral extents overlap.
"""
from __future__ import annotations

import math


def half_extents(psi: float, length: float, width: float) -> tuple[float, float]:
    """Half sizes along x and y of the axis-aligned box around a footprint rotated by psi."""
    c, s = abs(math.cos(psi)), abs(math.sin(psi))
    return 0.5 * (length * c + width * s), 0.5 * (length * s + width * c)


def in_ego_lane(y: float, lane_width: float) -> bool:
    """Centre of a footprint in the ego lane."""
    return -lane_width < y < 0.0


def uses_left_lane(y: float, half_y: float) -> bool:
    """Some part of a footprint (centre y, lateral half extent half_y) in the left lane."""
    return y + half_y > 0.0


def wholly_in_ego_lane(y: float, half_y: float, lane_width: float) -> bool:
    return y + half_y <= 0.0 and y - half_y >= -lane_width


def share_lane(y1: float, hy1: float, y2: float, hy2: float, margin: float = 0.0) -> bool:
    """The lateral extents [y - hy, y + hy] of two footprints overlap (by more than -margin)."""
    return abs(y1 - y2) < hy1 + hy2 + margin


def same_direction(psi: float) -> bool:
    """The vehicle drives along +x (with the ego)."""
    return math.cos(psi) > 0.0
