"""The manner of a collision: which faces of the two footprints met (docs/formats.md "Summary
keys", `collision_kind`).

The referee finds a collision as the first step at which the two footprints overlap. Which
way they met is told from the step before, by the gaps between the axis-aligned boxes around
the footprints (`dx` along the road, `dy` across it; negative: the extents overlap along that
axis):

- already overlapping across the road (`dy` < 0, same lane) and closing along it: they met
  front to rear (or front to front);
- already overlapping along the road (`dx` < 0, side by side) and closing across it: they met
  side to side;
- apart along both axes (a corner): each gap closes at some fraction of the step, taken as
  linear, and the later of the two is the face that met;
- no step before (the vehicle was not in range), or overlapping along both axes already (a
  turned footprint whose box overlapped before the footprint did): the axis of least
  penetration, as in collision detection.

The kinds, with the terms of crash typologies (the "manner of collision" of the MMUCC
guideline, US DOT, 5th ed. 2017):

- `rear_end`: the ego's front struck the rear of a vehicle ahead going its way;
- `struck_from_behind`: a vehicle going the ego's way struck the ego's rear;
- `head_on`: front to front with a vehicle going the other way;
- `sideswipe_same`: side to side with a vehicle going the ego's way;
- `sideswipe_opposite`: side to side with a vehicle going the other way.

Two vehicles go opposite ways when their headings differ by more than 90°; which one is
ahead is along the ego's heading.
"""
from __future__ import annotations

import math

KINDS = ("rear_end", "struck_from_behind", "head_on", "sideswipe_same", "sideswipe_opposite")

Gaps = tuple[float, float]      # (dx, dy), m: box gaps along and across the road


def contact_axis(before: Gaps | None, now: Gaps) -> str:
    """'x' if the footprints met along the road (front or rear), 'y' if across it (side);
    `now` is the first overlapping step (both gaps negative), `before` the step before (None
    if the vehicle was not seen then)."""
    if before is not None:
        bdx, bdy = before
        if bdy < 0.0 <= bdx:
            return "x"
        if bdx < 0.0 <= bdy:
            return "y"
        if bdx >= 0.0 and bdy >= 0.0:
            # a corner: the fraction of the step at which each gap closed; the later one met
            fx = bdx / (bdx - now[0])
            fy = bdy / (bdy - now[1])
            return "x" if fx >= fy else "y"
    return "x" if -now[0] <= -now[1] else "y"


def classify(axis: str, ego_psi: float, dx_centres: float, dy_centres: float,
             other_psi: float) -> str:
    """The kind of a collision met along `axis` (contact_axis), with the other vehicle's centre
    `dx_centres`, `dy_centres` (m) from the ego's and headings in rad."""
    opposite = math.cos(other_psi - ego_psi) < 0.0
    if axis == "y":
        return "sideswipe_opposite" if opposite else "sideswipe_same"
    if opposite:
        return "head_on"
    ahead = dx_centres * math.cos(ego_psi) + dy_centres * math.sin(ego_psi) > 0.0
    return "rear_end" if ahead else "struck_from_behind"
