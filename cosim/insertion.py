"""Why SUMO did not insert a vehicle of t = 0 (docs/cosim.md "Starting SUMO" and "SUMO's
messages").

SUMO gives no message when it refuses an insertion: it keeps the vehicle pending and tries
again the next step. Its check (MSLane::isInsertionSuccess) is that the vehicle, at its
departure speed, keeps a safe gap to the vehicle ahead in its lane, and that the vehicle behind
can keep one to it: with Krauss, about minGap + v tau + (v^2 - vL^2) / 2b bumper to bumper (b
the follower's deceleration). `refusal` finds which of the vehicles placed at t = 0 makes the
check fail, from the run's own list of placements, and says so in one sentence (the run's
summary `error` for the ego, and a line of sumo.log for any vehicle).
"""
from __future__ import annotations

from dataclasses import dataclass

from .vtypes import DriverLimits


@dataclass(frozen=True)
class Placement:
    """A vehicle as the run placed it at t = 0."""

    id: str
    lane: str            # "ego" | "left"
    x: float             # m, footprint centre
    speed: float         # m/s
    length: float        # m
    direction: float     # +1 drives +x, -1 drives -x
    limits: DriverLimits


def needed_gap(v_follower: float, v_leader: float, follower: DriverLimits) -> float:
    """Bumper gap (m) SUMO's insertion check wants between a follower at v_follower and its
    leader at v_leader (module docstring)."""
    dv2 = max(0.0, v_follower ** 2 - v_leader ** 2)
    return follower.min_gap + v_follower * follower.tau + dv2 / (2.0 * follower.decel)


def refusal(target: Placement, placed: list[Placement]) -> str:
    """The reason SUMO's insertion check refused `target`, given the other vehicles of t = 0."""
    d = target.direction
    ahead, behind = None, None
    for p in placed:
        if p.id == target.id or p.lane != target.lane or p.direction != d:
            continue
        sep = d * (p.x - target.x)                 # > 0: ahead of it
        gap = abs(sep) - 0.5 * (p.length + target.length)
        if sep > 0.0:
            if ahead is None or gap < ahead[1]:
                ahead = (p, gap)
        elif behind is None or gap < behind[1]:
            behind = (p, gap)
    where = f"at x = {target.x:g} m, {target.speed:g} m/s"
    if ahead is not None:
        lead, gap = ahead
        need = needed_gap(target.speed, lead.speed, target.limits)
        if gap < need:
            return (f"SUMO's insertion check refused it ({where}): {gap:.1f} m behind "
                    f"{lead.id!r} ({lead.speed:g} m/s ahead), it needs about {need:.1f} m; start "
                    f"it further back or slower")
    if behind is not None:
        follow, gap = behind
        need = needed_gap(follow.speed, target.speed, follow.limits)
        if gap < need:
            return (f"SUMO's insertion check refused it ({where}): {follow.id!r} "
                    f"({follow.speed:g} m/s) is {gap:.1f} m behind it and needs about "
                    f"{need:.1f} m; start it further ahead or faster")
    return f"SUMO refused to insert it ({where}) without saying why (see sumo.log)"
