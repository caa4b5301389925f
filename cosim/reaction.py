"""SUMO drivers that react to the ego where SUMO itself does not (docs/cosim.md "Reactions to
the ego").

SUMO does not see the ego as an opposite-direction overtaker: the pushed ego in the oncoming
lane is, for SUMO, a vehicle of that lane driving the oncoming drivers' own way, and they brake
for it about 0.6 s before contact. SUMO's own drivers do little more for a SUMO overtaker (they
"try to avoid a collision in the next second", MSVehicle::adaptToLeaders, about 1 s before
contact), and a pushed vehicle cannot be put in SUMO's opposite-driving state (docs/cosim.md).
So the co-simulation drives a documented reaction of every vehicle with `reacts_to_ego`, each
step before SUMO steps, from the states SUMO reported (the scenario's `reaction:` block):

- **Oncoming ego.** A vehicle heading against the ego in the left lane, with the ego's footprint
  in its lane ahead of it (lateral extents overlapping, ego.lanes), perceives the ego once the
  time to contact (bumper gap / closing speed) is at most `perception_ttc_s`; `time_s` later it
  brakes, at the deceleration that stops it within its share of the gap (the gap less its
  minGap, split as SUMO splits it between two opposing vehicles, MSVehicle::adaptToOncomingLeader:
  in proportion to their braking distances, the rest evenly; all of it to a standing ego), at
  least `min_decel_mps2` and at most its emergency deceleration.
- **Ego entering its lane.** A vehicle driving the ego's way, with the ego ahead of it partly in
  its lane while SUMO still maps the ego to the other lane (SUMO is lane-based: the lane of the
  ego's front bumper), follows the ego `time_s` after its footprint entered its lane, at most at
  SUMO's Krauss safe speed behind it (its decel and tau, the ego braking as hard as it).

The speed goes to SUMO with setSpeed in speed mode 27 (SUMO's safe speed and acceleration limit
kept, its deceleration limit lifted: the cap is our own); once the ego is no longer in the way
the vehicle is given back to SUMO's own driver (setSpeed -1, speed mode 31).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ego.lanes import half_extents
from ego.types import EgoState, TrafficSnapshot

from .scenario import Reaction
from .sumo_sim import SumoSim
from .vtypes import DriverLimits


@dataclass(frozen=True)
class EgoShape:
    length: float      # m
    width: float       # m
    decel: float       # m/s^2, the braking SUMO assumes of the ego (its vType's decel)


def oncoming_decel(gap: float, v: float, u: float, lim: DriverLimits, ego_decel: float) -> float:
    """Deceleration (m/s^2) that stops a vehicle at speed v within its share of the bumper gap
    to an ego coming at it at u (m/s), before its limits (module docstring)."""
    room = gap - lim.min_gap
    if room <= 0.0:
        return math.inf
    own = v * v / (2.0 * lim.decel)
    other = u * u / (2.0 * ego_decel)
    total = own + other
    split = min(room, total)
    free = room - split
    ratio = own / total if total > 0.0 else 1.0
    share = split * ratio + (0.5 if u > 0.1 else 1.0) * free
    return math.inf if share <= 0.0 else v * v / (2.0 * share)


def krauss_safe_speed(gap: float, v_leader: float, lim: DriverLimits) -> float:
    """SUMO's Krauss safe speed behind a leader at bumper gap `gap` (m), the leader braking as
    hard as the follower: -tau b + sqrt((tau b)^2 + vL^2 + 2 b (gap - minGap))."""
    g = max(0.0, gap - lim.min_gap)
    tb = lim.tau * lim.decel
    return -tb + math.sqrt(tb * tb + v_leader * v_leader + 2.0 * lim.decel * g)


class EgoReactions:
    """The reacting vehicles of a run: `update` once a step, before SUMO steps."""

    def __init__(self, sim: SumoSim, cfg: Reaction, reacting: dict[str, DriverLimits],
                 ego: EgoShape, dt: float):
        self.sim = sim
        self.cfg = cfg
        self.reacting = reacting            # vehicle id -> its type's limits
        self.ego = ego
        self.dt = dt
        self._since: dict[str, float] = {}  # vehicle -> when it perceived the ego (continuous)
        self._braking: set[str] = set()     # vehicles whose speed we command now
        self.reactions = 0                  # braking episodes started (summary `ego_reactions`)

    def update(self, t: float, traffic: TrafficSnapshot, ego: EgoState) -> None:
        """Command (or release) every reacting vehicle for the next step."""
        want = self._wanted(t, traffic, ego) if self.reacting else {}
        if not want and not self._braking:
            return                  # nothing to command or release (most steps)
        for vid in sorted(self._braking - want.keys()):
            self.sim.release_speed(vid)
            self._braking.discard(vid)
        for vid, v in want.items():
            if vid not in self._braking:
                self._braking.add(vid)
                self.reactions += 1
            if not self.sim.command_speed(vid, v):
                self._braking.discard(vid)          # it has left the simulation

    def _wanted(self, t: float, traffic: TrafficSnapshot, ego: EgoState) -> dict[str, float]:
        """{vehicle: commanded speed} of the vehicles that react now."""
        e = self.ego
        ehx, ehy = half_extents(ego.psi, e.length, e.width)
        e_lo, e_hi = ego.y - ehy, ego.y + ehy
        if e_hi <= 0.0 and not self._since:
            return {}               # wholly in its own lane: in no reacting vehicle's way
        ego_vx = ego.vx * math.cos(ego.psi) - ego.vy * math.sin(ego.psi)
        front_y = ego.y + 0.5 * e.length * math.sin(ego.psi)   # SUMO maps the ego by this
        seen: set[str] = set()
        out: dict[str, float] = {}
        for i, vid in enumerate(traffic.ids):
            lim = self.reacting.get(vid)
            if lim is None:
                continue
            x, y, psi = traffic.x[i], traffic.y[i], traffic.psi[i]
            hx, hy = half_extents(psi, traffic.length[i], traffic.width[i])
            if not (e_lo < y + hy and y - hy < e_hi):
                continue                            # the ego is not in its lane
            d = 1.0 if math.cos(psi) > 0.0 else -1.0  # its direction of travel along x
            gap = d * (ego.x - x) - hx - ehx
            if d * (ego.x - x) <= 0.0:
                continue                            # the ego is not ahead of it
            v = abs(traffic.vx[i])
            if d < 0.0:
                if y < 0.0:
                    continue        # a SUMO overtaker in the ego lane: SUMO's own logic
                cmd = self._oncoming(vid, t, gap, v, max(0.0, ego_vx), lim, seen)
            else:
                if (front_y > 0.0) == (y > 0.0):
                    continue        # SUMO maps the ego into its lane: SUMO's own car following
                cmd = self._entering(vid, t, gap, v, ego_vx, lim, seen)
            if cmd is not None:
                out[vid] = cmd
        for vid in [k for k in self._since if k not in seen]:
            del self._since[vid]
        return out

    def _perceived(self, vid: str, t: float, seen: set[str]) -> bool:
        """Mark `vid` as perceiving the ego at t; True once it has for the reaction time."""
        seen.add(vid)
        since = self._since.setdefault(vid, t)
        return t - since >= self.cfg.time_s - 1e-9

    def _oncoming(self, vid: str, t: float, gap: float, v: float, u: float, lim: DriverLimits,
                  seen: set[str]) -> float | None:
        closing = v + u
        if vid not in self._since and (closing <= 0.0 or gap > self.cfg.perception_ttc_s * closing):
            return None
        if not self._perceived(vid, t, seen) or v <= 0.0:
            return 0.0 if vid in self._braking else None     # a stopped reacting car waits
        a = oncoming_decel(gap, v, u, lim, self.ego.decel)
        a = min(max(a, self.cfg.min_decel_mps2), lim.emergency_decel)
        return max(0.0, v - a * self.dt)

    def _entering(self, vid: str, t: float, gap: float, v: float, v_ego: float,
                  lim: DriverLimits, seen: set[str]) -> float | None:
        if not self._perceived(vid, t, seen):
            return None
        safe = krauss_safe_speed(gap, max(0.0, v_ego), lim)
        if safe >= v:
            return None
        return max(safe, v - lim.emergency_decel * self.dt, 0.0)
