"""A run's start in SUMO (docs/cosim.md "Starting SUMO"): the surrounding traffic and its
vehicle types, known before SUMO starts; inserting it; the insertion step's refusals, with their
reasons; the vehicles that react to the ego.
"""
from __future__ import annotations

from dataclasses import dataclass

from ego.vehicle import VehicleParams

from .insertion import Placement, refusal
from .loop import Scripts
from .reaction import EgoReactions, EgoShape
from .scenario import Scenario
from .sumo_log import SumoLog
from .sumo_sim import EGO_ID, SumoSim
from .traffic import Spawn, SpeedScript, initial_spawns
from .vtypes import TypeTable, driver_limits

EGO_TYPE = "ego_type"


@dataclass
class RunTraffic:
    """The surrounding vehicles of a run (those that depart later too) and the run's vTypes."""

    spawns: list[Spawn]
    type_ids: list[str]          # the vType of each spawn
    types: TypeTable


def plan_traffic(s: Scenario, ego: VehicleParams, baseline: bool) -> RunTraffic:
    """Every surrounding vehicle and its type; with `baseline`, the SUMO-driven ego's type too
    (named EGO_TYPE: a passenger car of the ego's size with `ego.sumo_params`)."""
    spawns = initial_spawns(s, ego.length)
    types = TypeTable(s.road.speed_limit)
    ids = [types.type_id(sp.vtype, sp.length, sp.width, sp.sumo_params) for sp in spawns]
    if baseline:
        types.type_id("passenger", ego.length, ego.width, s.ego.sumo_params, name=EGO_TYPE)
    return RunTraffic(spawns, ids, types)


def add_traffic(sim: SumoSim, s: Scenario, traffic: RunTraffic) -> tuple[Scripts, set[str]]:
    """Insert every surrounding vehicle into SUMO; returns their speed scripts and the ids of
    the vehicles of t = 0."""
    for sp, tid in zip(traffic.spawns, traffic.type_ids, strict=True):
        sim.add_vehicle(sp.id, sp.lane, sp.x, sp.speed, sp.length, sp.width, sp.driver,
                        sp.depart, sp.lane_changes, vtype=tid)
    scripts: Scripts = {}
    for v in s.traffic:
        if v.speed_changes:
            setter = sim.set_speed if v.driver == "constant" else sim.set_desired_speed
            scripts[v.id] = (SpeedScript(v.speed, v.speed_changes), setter)
    return scripts, {sp.id for sp in traffic.spawns if sp.depart == 0.0}


def _placements(s: Scenario, traffic: RunTraffic, ego: VehicleParams) -> list[Placement]:
    """The vehicles of t = 0 as placed, the ego last (it is inserted last)."""
    two_way = s.road.layout == "two_way"
    out = [Placement(sp.id, sp.lane, sp.x, sp.speed, sp.length,
                     -1.0 if (two_way and sp.lane == "left") else 1.0,
                     driver_limits(sp.vtype, sp.sumo_params))
           for sp in traffic.spawns if sp.depart == 0.0]
    out.append(Placement(EGO_ID, s.ego.lane, s.ego.x, s.ego.speed, ego.length, 1.0,
                         driver_limits("passenger", s.ego.sumo_params)))
    return out


def insertion_refusals(sim: SumoSim, s: Scenario, traffic: RunTraffic, ego: VehicleParams,
                       at_start: set[str], log: SumoLog | None) -> tuple[int, str]:
    """After the insertion step: remove the vehicles of t = 0 SUMO did not insert (they would
    appear later at stale positions) and say why in sumo.log; returns their number and, if
    SUMO did not insert the ego either, the error that ends the run ("" if it did)."""
    dropped = sim.drop_not_inserted(at_start)
    ego_pending = sim.pending(EGO_ID)
    if not dropped and not ego_pending:
        return 0, ""
    placed = _placements(s, traffic, ego)
    by_id = {p.id: p for p in placed}
    for vid in dropped:
        if log is not None:
            log.note(f"SUMO did not insert {vid!r} at t = 0: {refusal(by_id[vid], placed)}; "
                     f"removed (summary vehicles_not_inserted)")
    error = ""
    if ego_pending:
        error = f"SUMO did not insert the ego at t = 0: {refusal(by_id[EGO_ID], placed)}"
        if log is not None:
            log.note(error)
    return len(dropped), error


def make_reactions(sim: SumoSim, s: Scenario, traffic: RunTraffic, ego: VehicleParams,
                   baseline: bool) -> EgoReactions | None:
    """The vehicles with `reacts_to_ego` (cosim/reaction.py); None if there are none."""
    reacting = {sp.id: driver_limits(sp.vtype, sp.sumo_params)
                for sp in traffic.spawns if sp.reacts}
    if not reacting:
        return None
    # the braking SUMO assumes of the ego: its vType's decel (the pushed ego's type is SUMO's
    # default car; the baseline's has ego.sumo_params)
    decel = driver_limits("passenger", s.ego.sumo_params if baseline else {}).decel
    shape = EgoShape(ego.length, ego.width, decel)
    return EgoReactions(sim, s.reaction, reacting, shape, s.simulation.step)
