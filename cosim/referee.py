"""The project's own safety referee, every step, on oriented rectangles (docs/formats.md
"Summary keys" defines every metric it measures; cosim/recorder.py reports them).

It counts collisions (overlap episodes per vehicle) and tells which way each happened
(cosim/collision_kind.py: rear end, struck from behind, head on, sideswipe), the minimum
footprint gap, the minimum time to collision with vehicles the ego closes on in a shared lane
(oncoming included), time with any part of the ego in the left lane, off-road, overtakes, and
the safety metrics a reader of a study needs: headway to the vehicle ahead, the time gap left
to an overtaken vehicle at the return, the return margin to oncoming traffic, side-by-side
clearance, the longest stay in the left lane and the highest speed. SUMO's own collision
reports are tallied beside it as a second opinion (sumo_collisions).

Definitions (ego.lanes has the lane ones):
- shared lane: the lateral extents of the two footprints overlap, i.e. they would collide if
  both kept their lateral positions; TTC = bumper gap along x / closing speed along x.
- overtake: a vehicle that was ahead of the ego in the ego lane and is later wholly behind the
  ego's rear bumper while the ego is wholly back in its own lane.
- return: the step at which the ego's footprint leaves the left lane again.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ego.lanes import half_extents, wholly_in_ego_lane
from ego.types import EgoState, TrafficSnapshot

from . import geometry
from .collision_kind import Gaps, classify, contact_axis

CUT_IN_WINDOW = 3.0   # s after a return during which the time gap to an overtaken car is watched


@dataclass(frozen=True)
class Collision:
    """One collision the referee found (docs/formats.md "Summary keys", `collision_*`)."""

    t: float            # s, first step of the overlap
    vehicle: str        # the other vehicle's id
    kind: str           # collision_kind.KINDS
    rel_speed: float    # m/s, |ego's speed along x - the other's| at that step


def _box_gaps(ex: float, ey: float, hx: float, hy: float, traffic: TrafficSnapshot,
              i: int) -> Gaps:
    """Gaps (m) along and across the road between the ego's box (centre ex, ey, half extents
    hx, hy) and vehicle i's; negative: the extents overlap along that axis."""
    xs, ys, _, psis, ls, ws, _ = traffic.columns()
    jhx, jhy = half_extents(psis[i], ls[i], ws[i])
    return abs(xs[i] - ex) - hx - jhx, abs(ey - ys[i]) - hy - jhy


class Referee:
    def __init__(self, lane_width: float, ego_length: float, ego_width: float, dt: float):
        self.w = lane_width
        self.L = ego_length
        self.W = ego_width
        self.dt = dt
        self.collisions = 0
        self.sumo_collisions = 0
        self.min_gap = math.inf
        self.min_ttc = math.inf
        self.time_in_left = 0.0
        self.off_road = False
        self.overtakes = 0
        self.first_collision_t: float | None = None
        self.first_off_road_t: float | None = None
        self.first_left_t: float | None = None      # first step with the ego in the left lane
        self.first_overtake_t: float | None = None  # when the first overtake was completed
        self.in_left_now = False                    # at the last step
        self.collision_log: list[Collision] = []    # every collision the referee found, in order
        # safety metrics (docs/formats.md "Summary keys")
        self.min_headway = math.inf                 # m, bumper gap to the vehicle ahead, shared lane
        self.min_time_headway = math.inf            # s, that gap / ego speed
        self.min_cut_in_gap = math.inf              # s, gap / speed of an overtaken car behind
        self.min_return_margin = math.inf           # s, to the nearest oncoming car at a return
        self.min_lateral_clearance = math.inf       # m, side by side (footprints overlap in x)
        self.max_time_in_left = 0.0                 # s, longest continuous stay
        self.max_speed = 0.0                        # m/s
        self._left_run = 0.0
        self._returned_t: float | None = None       # last return (cut-in window)
        self._touching: set[str] = set()        # vehicles overlapping the ego at the last step
        self._sumo_touching: set[str] = set()
        self._ahead: set[str] = set()           # were ahead of the ego in the ego lane
        self._overtaken: set[str] = set()
        self._last_ego: EgoState | None = None
        self._last_traffic = TrafficSnapshot.empty()

    def update(self, t: float, ego: EgoState, traffic: TrafficSnapshot,
               sumo_hits: list[tuple[str, str]]) -> None:
        """Check one step: the ego's state, the traffic around it, SUMO's collisions of the ego."""
        # one cos and sin of the ego's yaw for its footprint's half extents (lanes.half_extents,
        # written out: the same expressions) and its inertial speed along x (report §1.2)
        c, s = math.cos(ego.psi), math.sin(ego.psi)
        ac, as_, L, W = abs(c), abs(s), self.L, self.W
        hx, hy = 0.5 * (L * ac + W * as_), 0.5 * (L * as_ + W * ac)
        evx = ego.vx * c - ego.vy * s
        returning, watch_cut_in = self._ego_lanes(t, ego, hx, hy)
        touching = self._vehicles(t, ego, hx, hy, evx, traffic, returning, watch_cut_in)
        for vid in self._collisions(t, touching, sumo_hits):
            self._describe(t, vid, ego, hx, hy, evx, traffic)
        # the step before, for the next collision (each step brings new objects: nothing copied)
        self._last_ego, self._last_traffic = ego, traffic

    def _ego_lanes(self, t: float, ego: EgoState, hx: float, hy: float) -> tuple[bool, bool]:
        """The ego's own measures (speed, left lane, off road); returns (returning: it leaves
        the left lane this step, watch_cut_in: the cut-in time gap is watched)."""
        w = self.w
        speed = math.hypot(ego.vx, ego.vy)
        if speed > self.max_speed:
            self.max_speed = speed
        e_lo, e_hi = ego.y - hy, ego.y + hy                # lateral extent of the ego
        in_left = ego.y + hy > 0.0                         # lanes.uses_left_lane
        returning = self.in_left_now and not in_left       # this step it leaves the left lane
        self.in_left_now = in_left
        if in_left:
            self.time_in_left += self.dt
            self._left_run += self.dt
            self.max_time_in_left = max(self.max_time_in_left, self._left_run)
            if self.first_left_t is None:
                self.first_left_t = t
        else:
            self._left_run = 0.0
        if returning:
            self._returned_t = t
        watch_cut_in = in_left or (self._returned_t is not None
                                   and t - self._returned_t <= CUT_IN_WINDOW + 1e-9)
        if (e_lo < -w or e_hi > w) and not self.off_road:
            self.off_road = True
            self.first_off_road_t = t
        return returning, watch_cut_in

    def _vehicles(self, t: float, ego: EgoState, hx: float, hy: float, evx: float,
                  traffic: TrafficSnapshot, returning: bool, watch_cut_in: bool) -> set[str]:
        """Every vehicle against the ego: gaps, TTC, headways, cut-in and return margins,
        overtakes; returns the vehicles that overlap the ego. The exact footprint distance
        (geometry.distance) is only computed where the box distance, a lower bound of it, is
        below the smallest gap so far."""
        w, L, W = self.w, self.L, self.W
        ex, ey, epsi = ego.x, ego.y, ego.psi
        touching: set[str] = set()
        if not len(traffic):
            return touching
        wholly_in_lane = wholly_in_ego_lane(ego.y, hy, w)
        e_rear = ex - hx
        ego_rect = (ex, ey, epsi, L, W)
        ego_aligned = epsi == 0.0
        xs, ys, vxs, psis, ls, ws, _ = traffic.columns()
        hypot, pi = math.hypot, math.pi
        return_margin = math.inf
        # the smallest gap and the overtake sets held in locals for the loop
        min_gap, ahead, overtaken = self.min_gap, self._ahead, self._overtaken
        for vid, x, y, vx, psi, Lj, Wj in zip(traffic.ids, xs, ys, vxs, psis, ls, ws, strict=True):
            aligned = psi == 0.0 or psi == pi or psi == -pi
            if aligned:
                jhx, jhy = 0.5 * Lj, 0.5 * Wj
            else:
                jhx, jhy = half_extents(psi, Lj, Wj)
            dx = abs(x - ex) - hx - jhx
            dy = abs(ey - y) - hy - jhy         # lanes.lateral_gap: < 0, the footprints share a lane
            # the box distance is a lower bound of the true one: skip exact work when it cannot
            # matter; it is at least max(dx, dy) (hypot is faithfully rounded, max(dx, dy) a
            # float), so it is only formed where both are below the smallest gap so far
            if dx >= min_gap or dy >= min_gap:
                box = math.inf      # as good as the box distance here: not below min_gap
            else:
                box = hypot(dx if dx > 0.0 else 0.0, dy if dy > 0.0 else 0.0)
            if box < min_gap or (dx < 0 and dy < 0):
                if ego_aligned and aligned:
                    # both axis-aligned: the boxes are the footprints, the box distance is exact
                    if dx < 0 and dy < 0:
                        touching.add(vid)
                        min_gap = 0.0
                    else:
                        min_gap = box
                else:
                    rect = (x, y, psi, Lj, Wj)
                    if dx < 0 and dy < 0 and geometry.overlap(ego_rect, rect):
                        touching.add(vid)
                        min_gap = 0.0
                    elif box < min_gap:
                        min_gap = min(min_gap, geometry.distance(ego_rect, rect))
            if dx < 0.0 and dy < self.min_lateral_clearance:
                self.min_lateral_clearance = max(dy, 0.0)
            if dy < 0.0 and dx > 0.0:                      # shared lane
                self._shared_lane(t, vid, x > ex, dx, vx, evx, watch_cut_in)
            if returning and vx < 0.0 and x > ex and dx > 0.0:
                closing = evx - vx
                if closing > 0.0:
                    return_margin = min(return_margin, dx / closing)
            if vx > 0.0:                                   # overtakes
                if vid not in overtaken and -w < y < 0.0 and x > ex:    # lanes.in_ego_lane
                    ahead.add(vid)
                elif vid in ahead and wholly_in_lane and x + jhx < e_rear:
                    ahead.discard(vid)
                    overtaken.add(vid)
                    self.overtakes += 1
                    if self.first_overtake_t is None:
                        self.first_overtake_t = t
        self.min_gap = min_gap
        if return_margin < self.min_return_margin:
            self.min_return_margin = return_margin
        return touching

    def _shared_lane(self, t: float, vid: str, ahead: bool, dx: float, vx: float, evx: float,
                     watch_cut_in: bool) -> None:
        """A vehicle in the ego's lane (the footprints overlap laterally) `dx` m away along x:
        TTC, headway and cut-in time gap."""
        closing = (evx - vx) if ahead else (vx - evx)
        if closing > 0.0:
            ttc = dx / closing
            if ttc < self.min_ttc:
                self.min_ttc = ttc
        if ahead and vx > 0.0:
            if dx < self.min_headway:
                self.min_headway = dx
            if evx > 0.1 and dx / evx < self.min_time_headway:
                self.min_time_headway = dx / evx
        elif (not ahead and watch_cut_in and vx > 0.5
              and (vid in self._overtaken or vid in self._ahead)):
            if dx / vx < self.min_cut_in_gap:
                self.min_cut_in_gap = dx / vx

    def _collisions(self, t: float, touching: set[str],
                    sumo_hits: list[tuple[str, str]]) -> list[str]:
        """New overlap episodes, ours and SUMO's (a second opinion); returns the vehicles of
        the referee's new episodes, sorted."""
        if not (touching or self._touching or sumo_hits or self._sumo_touching):
            return []                   # nothing overlaps the ego, now or at the last step
        new = touching - self._touching
        if new:
            self.collisions += len(new)
            if self.first_collision_t is None:
                self.first_collision_t = t
        self._touching = touching

        sumo_now = {other for other, _kind in sumo_hits}
        fresh = sumo_now - self._sumo_touching
        if fresh:
            self.sumo_collisions += len(fresh)
            if self.first_collision_t is None:
                self.first_collision_t = t
        self._sumo_touching = sumo_now
        return sorted(new)

    def _describe(self, t: float, vid: str, ego: EgoState, hx: float, hy: float, evx: float,
                  traffic: TrafficSnapshot) -> None:
        """A collision with `vid` found this step: its kind, from the box gaps of this step and
        of the step before (cosim/collision_kind.py), and the speed at which the two met."""
        i = traffic.ids.index(vid)
        now = _box_gaps(ego.x, ego.y, hx, hy, traffic, i)
        before: Gaps | None = None
        prev, pe = self._last_traffic, self._last_ego
        if pe is not None and vid in prev.ids:
            phx, phy = half_extents(pe.psi, self.L, self.W)     # as update() had them
            before = _box_gaps(pe.x, pe.y, phx, phy, prev, prev.ids.index(vid))
        xs, ys, vxs, psis, _, _, _ = traffic.columns()
        kind = classify(contact_axis(before, now), ego.psi, xs[i] - ego.x, ys[i] - ego.y, psis[i])
        self.collision_log.append(Collision(t, vid, kind, abs(evx - vxs[i])))

    @property
    def terminal_time(self) -> float | None:
        """When the run became decided (first collision or off-road), else None."""
        a, b = self.first_collision_t, self.first_off_road_t
        if a is None or b is None:
            return b if a is None else a
        return min(a, b)

    def outcome(self) -> str:
        if self.collisions or self.sumo_collisions:
            return "collision"
        if self.off_road:
            return "off_road"
        if self.overtakes > 0:
            return "overtake"
        if self.time_in_left > 0 and not self.in_left_now:
            return "aborted"          # entered the left lane and came back behind
        return "no_overtake"          # stayed behind, or the run ended mid-pass (see summary)

    @property
    def overtake_duration(self) -> float | None:
        """s, from first entering the left lane to being wholly back ahead of the first
        overtaken vehicle; None without an overtake."""
        if self.first_overtake_t is None or self.first_left_t is None:
            return None
        return self.first_overtake_t - self.first_left_t

    @property
    def unfinished_overtake(self) -> bool:
        """The run ended with the ego in the left lane and no overtake completed."""
        return self.in_left_now and self.overtakes == 0
