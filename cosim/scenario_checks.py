"""The checks of a scenario across its fields (docs/formats.md "Checks"), after the schema of
cosim/scenario.py has checked every key, type and bound: the step and the duration, the ego,
the planner and control settings as a whole, ids, vehicle types and drivers, speeds against
the vehicle types' maximum speeds, footprints at t = 0. Each problem is (field, message).
"""
from __future__ import annotations

from typing import Any

from . import vtypes
from .scenario import MAX_SPEED, Scenario, Simulation


def _whole_ms(seconds: float) -> int | None:
    """`seconds` as a whole number of milliseconds, None if it is not one."""
    ms = seconds * 1000.0
    return int(round(ms)) if abs(ms - round(ms)) <= 1e-9 * max(1.0, ms) else None


def time_problems(sim: Simulation) -> list[tuple[str, str]]:
    """SUMO keeps simulated time in whole milliseconds: it rounds --step-length to the nearest
    millisecond (0.0125 s steps 0.013 s, 0.0005 s steps 0.001 s) and refuses steps below 1 ms.
    Our clock counts k * step, so the step must be exactly what SUMO steps."""
    if sim.step < 0.001:
        return [("simulation.step", f"must be at least 0.001 s: SUMO's smallest step is one "
                 f"millisecond (got {sim.step:g})")]
    step_ms = _whole_ms(sim.step)
    if step_ms is None:
        return [("simulation.step", f"must be a whole number of milliseconds: SUMO keeps time in "
                 f"milliseconds and would step {int(sim.step * 1000 + 0.5) / 1000:g} s instead of "
                 f"{sim.step:g} s (got {sim.step:g})")]
    dur_ms = _whole_ms(sim.duration)
    if dur_ms is None or dur_ms % step_ms:
        return [("simulation.duration", f"must be a multiple of simulation.step "
                 f"({sim.step:g} s); got {sim.duration:g} s")]
    return []


def semantic_problems(s: Scenario) -> list[tuple[str, str]]:
    """Every check across fields, as (field, message), in the order of the file."""
    params, ego = _ego_problems(s)
    # footprints at t = 0 along x, per lane: (field, id, lane, x_lo, x_hi)
    spans: list[tuple[str, str, str, float, float]] = []
    if params is not None:
        spans.append(("ego.x", "ego", s.ego.lane, s.ego.x - params.length / 2,
                      s.ego.x + params.length / 2))
    out = time_problems(s.simulation) + ego + _settings_problems(s)
    out += _vehicle_problems(s, spans)               # adds the traffic's footprints to spans
    return out + _footprint_problems(spans, s.road.length)


def _ego_problems(s: Scenario) -> tuple[Any, list[tuple[str, str]]]:
    """(the ego's vehicle parameters, None for an unknown preset; the ego's problems)."""
    from ego.vehicle import PRESETS, vehicle_params

    road, out = s.road, []
    if s.ego.set_speed > road.speed_limit:
        out.append(("ego.set_speed", f"must be <= road.speed_limit ({road.speed_limit:g} m/s); "
                    f"got {s.ego.set_speed:g}"))
    if s.ego.vehicle not in PRESETS:
        out.append(("ego.vehicle", f"unknown vehicle preset {s.ego.vehicle!r}; known: "
                    f"{', '.join(sorted(PRESETS))}"))
        return None, out
    params = vehicle_params(s.ego.vehicle, **s.ego.overrides())
    if params.width > road.lane_width:
        out.append(("ego.width", f"the ego ({params.width:g} m) is wider than a lane "
                    f"({road.lane_width:g} m)"))
    return params, out + _ego_lane_problems(s)


def _ego_lane_problems(s: Scenario) -> list[tuple[str, str]]:
    """`ego.lane: left` is a driver that keeps the left lane: our stack without planner (SUMO
    cannot insert its own driver in the oncoming lane, and the planner starts in the ego lane);
    the baseline's sumo_params must allow its speeds."""
    out = []
    if s.ego.set_speed == 0.0 and (s.ego.driver != "planner" or s.planner.enabled):
        out.append(("ego.set_speed", "0 (an ego that stands) needs ego.driver: planner and "
                    "planner.enabled: false (the planner and SUMO's driver need a speed > 0)"))
    if s.ego.lane == "left" and (s.ego.driver != "planner" or s.planner.enabled):
        out.append(("ego.lane", "left needs ego.driver: planner and planner.enabled: false (a "
                    "driver that keeps the left lane, a wrong-way driver on a two_way road)"))
    top = s.ego.sumo_params.get("maxSpeed")
    if top is not None and top < max(s.ego.speed, s.ego.set_speed):
        out.append(("ego.sumo_params.maxSpeed", f"{top:g} m/s is below the ego's speed or set "
                    f"speed ({max(s.ego.speed, s.ego.set_speed):g} m/s)"))
    return out


def _settings_problems(s: Scenario) -> list[tuple[str, str]]:
    """What the configuration dataclasses refuse across fields (each field is checked by the
    generated schema already)."""
    out = []
    if s.planner.settings():
        try:
            s.planner.config()
        except ValueError as e:
            out.append(("planner", f"inconsistent settings: {e}"))
    # the stack sees only what the context subscription reports (docs/cosim.md
    # "Subscriptions"): a range set beyond it is a range the planner trusts but never sees
    for name, settings, key in (("planner", s.planner.settings(), "detection_range"),
                                ("control", s.control.settings(), "detect_range")):
        r = settings.get(key)
        if r is not None and r > s.ego.sensor_range:
            out.append((f"{name}.{key}", f"must be <= ego.sensor_range ({s.ego.sensor_range:g} "
                        f"m): nothing beyond the sensor range is seen; got {r:g}"))
    if s.control.settings():
        try:
            s.control.config()
        except ValueError as e:
            out.append(("control", str(e)))
    return out


def _vehicle_problems(s: Scenario, spans: list) -> list[tuple[str, str]]:
    """Ids, widths, speed changes and flows; the footprints of the traffic go to `spans`."""
    sim, road = s.simulation, s.road
    out: list[tuple[str, str]] = []
    ids: dict[str, str] = {}
    for i, v in enumerate(s.traffic):
        if v.id in ids:
            out.append((f"traffic[{i}].id", f"duplicate id {v.id!r} (also {ids[v.id]})"))
        ids.setdefault(v.id, f"traffic[{i}]")
        if v.width > road.lane_width:
            out.append((f"traffic[{i}].width", f"wider than a lane ({v.width:g} m > {road.lane_width:g} m)"))
        spans.append((f"traffic[{i}].x", v.id, v.lane, v.x - v.length / 2, v.x + v.length / 2))
        out += _type_problems(f"traffic[{i}]", v, [v.speed] + [ch.speed for ch in v.speed_changes])
        last = -1.0
        for j, ch in enumerate(v.speed_changes):
            if ch.at < last:
                out.append((f"traffic[{i}].speed_changes[{j}].at", "must not be earlier than the change before it"))
            last = ch.at
    for i, f in enumerate(s.flows):
        if f.id in ids:
            out.append((f"flows[{i}].id", f"duplicate id {f.id!r} (also {ids[f.id]})"))
        ids.setdefault(f.id, f"flows[{i}]")
        end = sim.duration if f.end is None else f.end
        if end < f.begin:
            out.append((f"flows[{i}].end", f"must be >= begin ({f.begin:g}); got {end:g}"))
        if f.width > road.lane_width:
            out.append((f"flows[{i}].width", f"wider than a lane ({f.width:g} m > {road.lane_width:g} m)"))
        fastest = f.speed_mean + 3.0 * f.speed_std      # draws are cut at mean + 3 std
        if fastest > MAX_SPEED:
            out.append((f"flows[{i}].speed", f"its fastest draw, mean + 3 std = {fastest:g} m/s, is "
                        f"above {MAX_SPEED:g} m/s, the fastest a vehicle may drive"))
        else:
            out += _type_problems(f"flows[{i}]", f, [fastest])
    # a flow names its vehicles FLOW.0, FLOW.1, ... (cosim.traffic): no scripted vehicle may
    # take one of those ids
    for i, v in enumerate(s.traffic):
        for j, f in enumerate(s.flows):
            head, _, n = v.id.rpartition(".")
            if head == f.id and n.isdigit():
                out.append((f"traffic[{i}].id", f"{v.id!r} is the id of a vehicle of flows[{j}] "
                            f"(flow {f.id!r} names its vehicles {f.id}.0, {f.id}.1, ...)"))
    return out


def _type_problems(where: str, v: Any, speeds: list[float]) -> list[tuple[str, str]]:
    """A vehicle's (or flow's) type and driver: speeds within its type's maximum speed (SUMO
    refuses a faster departure and caps commands there), SUMO's emergency deceleration not
    below its comfortable one, a reaction only for a SUMO driver."""
    out = []
    top = v.max_speed
    fastest = max(speeds)
    if fastest > top:
        what = "its fastest draw" if where.startswith("flows") else "a speed"
        out.append((f"{where}.speed", f"{what}, {fastest:g} m/s, is above the maximum speed of "
                    f"its vehicle type {v.vtype!r} ({top:g} m/s; sumo_params.maxSpeed raises it)"))
    cls = vtypes.CLASSES[v.vtype]
    decel = v.sumo_params.get("decel", cls.decel)
    emergency = v.sumo_params.get("emergencyDecel", cls.emergency_decel)
    if emergency < decel:
        out.append((f"{where}.sumo_params", f"emergencyDecel ({emergency:g}) must be >= decel "
                    f"({decel:g} m/s^2)"))
    if v.reacts_to_ego and v.driver != "sumo":
        out.append((f"{where}.reacts_to_ego", "needs driver: sumo (a constant driver holds its "
                    "speed whatever happens)"))
    return out


def _footprint_problems(spans: list, road_length: float) -> list[tuple[str, str]]:
    """Footprints off the road or overlapping another one in the same lane at t = 0."""
    out = []
    for field, vid, _lane, lo, hi in spans:
        if lo < 0 or hi > road_length:
            out.append((field, f"{vid} is off the road: its footprint [{lo:g}, {hi:g}] m is not "
                        f"within [0, {road_length:g}] m"))
    for a in range(len(spans)):
        for b in range(a + 1, len(spans)):
            _, ia, la, loa, hia = spans[a]
            fb, ib, lb, lob, hib = spans[b]
            if la == lb and loa < hib and lob < hia:
                out.append((fb, f"{ib} overlaps {ia} at t = 0 (footprints [{lob:g}, {hib:g}] and "
                            f"[{loa:g}, {hia:g}] m in lane {la})"))
    return out
