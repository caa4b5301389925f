"""The scenario's surrounding traffic: vehicles at t = 0, flows, and scripted speed changes.

Flows are Poisson streams (rate in vehicles per hour) drawn with the run's seed, so a scenario
and seed give the same traffic bit for bit. At t = 0 a flow already fills the road at its
density (prefill): the gaps in space of a Poisson stream at constant speed v are exponential with
mean v / lambda (lambda = rate / 3600 in 1/s). Later vehicles enter at the road's end where the
lane begins (x = 0 for +x lanes, x = road.length for the oncoming lane).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from . import vtypes
from .scenario import Flow, Scenario, SpeedChange

# A flow never places a vehicle closer than MIN_GAP + MIN_TIME_GAP * v (bumper to bumper) behind
# the one before: SUMO's insertion check needs about v * tau + minGap (Krauss, tau = 1 s,
# minGap = 2.5 m) for a SUMO driver inserted at speed v behind a car at the same speed.
MIN_TIME_GAP = 1.5    # s
MIN_GAP = 3.0         # m
# a faster follower also needs (v^2 - vL^2) / 2b more, b its type's decel (4.5 m/s^2 for a car)


@dataclass
class Spawn:
    id: str
    lane: str          # "ego" | "left"
    x: float           # m, footprint centre at insertion
    speed: float       # m/s
    length: float
    width: float
    driver: str        # "constant" | "sumo"
    depart: float      # s
    lane_changes: bool = True
    vtype: str = "passenger"            # cosim/vtypes.py
    sumo_params: dict = field(default_factory=dict)
    reacts: bool = False                # SUMO's driver reacts to the ego (cosim/reaction.py)


def _flow_rng(seed: int, index: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(1000 + index,)))


def _draw_speed(rng: np.random.Generator, f: Flow) -> float:
    mean, std = f.speed_mean, f.speed_std
    if std <= 0:
        return mean
    lo, hi = max(0.5, mean - 3 * std), mean + 3 * std
    return float(np.clip(rng.normal(mean, std), lo, hi))


def flow_spawns(s: Scenario, index: int, occupied: Sequence[tuple[str, float, float]]) -> list[Spawn]:
    """Vehicles of flow number `index`: the prefill at t = 0 and the later arrivals.

    `occupied` holds (lane, x_lo, x_hi) footprints already placed at t = 0; a prefill vehicle
    that would come closer to one of them than its safe gap is left out.
    """
    f = s.flows[index]
    rng = _flow_rng(s.simulation.seed, index)
    lam = f.rate / 3600.0                                       # 1/s
    end = s.simulation.duration if f.end is None else min(f.end, s.simulation.duration)
    toward_minus_x = f.lane == "left" and s.road.layout == "two_way"
    entry = s.road.length - f.length / 2 if toward_minus_x else f.length / 2
    sign = -1.0 if toward_minus_x else 1.0                      # direction of travel along x
    brake = vtypes.decel(f.vtype, f.sumo_params)
    out: list[Spawn] = []
    if lam <= 0:
        return out
    n = 0
    if f.prefill and f.begin <= 0.0:
        # vehicles that entered earlier are further downstream: walk from the entry along the
        # direction of travel with exponential spatial gaps, mean v / lambda. They are inserted
        # downstream first (each then has its leader in place when SUMO checks its insertion).
        prefill: list[Spawn] = []
        pos = entry + sign * _draw_speed(rng, f) / lam * rng.random()
        v_behind = 0.0                                          # the vehicle placed before
        while True:
            v = _draw_speed(rng, f)
            gap = v / lam * rng.exponential()
            safe = MIN_GAP + MIN_TIME_GAP * v_behind + max(0.0, v_behind ** 2 - v ** 2) / (2 * brake)
            pos = pos + sign * max(gap, f.length + safe)
            v_behind = v
            x = pos
            if not (f.length / 2 <= x <= s.road.length - f.length / 2):
                break
            lo, hi = x - f.length / 2, x + f.length / 2
            clear = MIN_GAP + 2.0 * v                           # m, keep 2 s from what is there
            if all(not (lane == f.lane and lo - clear < ohi and olo < hi + clear)
                   for lane, olo, ohi in occupied):
                prefill.append(_spawn(f, "", x, v, 0.0))
        for sp in reversed(prefill):
            sp.id = f"{f.id}.{n}"
            out.append(sp)
            n += 1
    t = max(f.begin, 0.0)
    last_depart = -1e9
    while True:
        t += rng.exponential(1.0 / lam)
        if t >= end:
            break
        v = _draw_speed(rng, f)
        # never insert on top of the previous vehicle of the stream
        min_headway = (f.length + MIN_GAP) / max(v, 0.5) + MIN_TIME_GAP
        if t - last_depart < min_headway:
            t = last_depart + min_headway
            if t >= end:
                break
        out.append(_spawn(f, f"{f.id}.{n}", entry, v, t))
        n += 1
        last_depart = t
    return out


def _spawn(v, vid: str, x: float, speed: float, depart: float) -> Spawn:
    """A Spawn of a `traffic[]` vehicle or of a flow's vehicle `v`."""
    return Spawn(vid, v.lane, x, speed, v.length, v.width, v.driver, depart, v.lane_changes,
                 v.vtype, dict(v.sumo_params), v.reacts)


def initial_spawns(s: Scenario, ego_length: float) -> list[Spawn]:
    """Every surrounding vehicle of the run, scripted traffic first, in insertion order."""
    spawns = [_spawn(v, v.id, v.x, v.speed, 0.0) for v in s.traffic]
    occupied: list[tuple[str, float, float]] = [(s.ego.lane, s.ego.x - ego_length / 2,
                                                 s.ego.x + ego_length / 2)]
    occupied += [(v.lane, v.x - v.length / 2, v.x + v.length / 2) for v in s.traffic]
    for i in range(len(s.flows)):
        new = flow_spawns(s, i, occupied)
        occupied += [(sp.lane, sp.x - sp.length / 2, sp.x + sp.length / 2) for sp in new if sp.depart == 0.0]
        spawns += new
    return spawns


class SpeedScript:
    """A vehicle's scripted speed changes: from `at`, move to `speed` with |accel| <= `accel`."""

    __slots__ = ("changes", "speed", "i")

    def __init__(self, speed0: float, changes: list[SpeedChange]):
        self.changes = list(changes)
        self.speed = speed0
        self.i = -1          # index of the change in force

    def stop(self) -> None:
        """No more changes (the vehicle has left the simulation)."""
        self.changes, self.i = [], -1

    def update(self, t: float, dt: float) -> float | None:
        """The commanded speed at time t + dt, or None if it does not change."""
        while self.i + 1 < len(self.changes) and t >= self.changes[self.i + 1].at - 1e-9:
            self.i += 1
        if self.i < 0:
            return None
        ch = self.changes[self.i]
        if self.speed == ch.speed:
            return None
        dv = ch.speed - self.speed
        step = ch.accel * dt
        self.speed = ch.speed if abs(dv) <= step else self.speed + (step if dv > 0 else -step)
        return self.speed
