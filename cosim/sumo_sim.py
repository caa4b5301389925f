"""The one place that talks to libsumo: start/close, vehicles, the ego push, reading states.

One simulation per process (a second libsumo.start silently replaces the first; docs/cosim.md
"Determinism"). Conventions (docs/cosim.md "Pushing the ego" and "Subscriptions"): the ego is a
SUMO vehicle with speed mode 0 and lane-change mode 0, pushed every step with setSpeed +
moveToXY(keepRoute=2) at its front bumper; surrounding vehicles are read through one context
subscription around the ego.
"""
from __future__ import annotations

import math
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import libsumo
import traci.constants as tc

from ego.types import TrafficSnapshot
from sumo_net import EGO_EDGE, LEFT_EDGE, LEFT_LANE_INDEX

from . import frames
from .scenario import MAX_SPEED  # m/s, every vehicle type's maximum speed
from .sumo_slot import SIMULATION_SLOT

VARS = [tc.VAR_POSITION, tc.VAR_SPEED, tc.VAR_ANGLE, tc.VAR_LANE_ID, tc.VAR_LENGTH, tc.VAR_WIDTH,
        tc.VAR_ACCELERATION]
_POS, _SPEED, _ANGLE, _LANE, _LEN, _WID, _ACC = VARS

EGO_ID = "ego"


def sumo_version() -> str | None:
    """The version of the libsumo in use (batch.json), None if it does not say."""
    try:
        v = getattr(libsumo, "__version__", None)
        return str(v) if v else str(libsumo.getVersion()[1])
    except Exception:   # noqa: BLE001 - a missing version is not worth failing a batch for
        return None


@dataclass(slots=True)        # not frozen: built every step, and frozen __init__ is slow
class SumoEgo:
    """The ego as SUMO holds it after its last step, in the road frame (docs/cosim.md "Frame
    and poses"): the pose we pushed, or where SUMO's own models drove it (the baseline)."""

    x: float          # m, footprint centre
    y: float          # m
    psi: float        # rad, yaw, 0 = +x, counter-clockwise
    speed: float      # m/s, SUMO's speed of the ego


@dataclass(slots=True)
class SumoReading:
    """What one step reads from SUMO (docs/cosim.md "Subscriptions" and "Collisions")."""

    ego: SumoEgo
    traffic: TrafficSnapshot            # the vehicles within the sensor range, the ego excluded
    speeds: list[float]                 # m/s, their speed magnitudes (traffic.csv)
    sumo_lanes: list[str] | None        # their SUMO lane ids (traffic.csv; nothing decides on
                                        # them); None when not read (SumoSim.lane_ids False)
    collisions: list[tuple[str, str]]   # this step's SUMO collisions of the ego (ego_collisions)


class SumoSim:
    """A running libsumo simulation of one scenario's road."""

    def __init__(self, net_path: str, layout: str, road_length: float, step: float, seed: int,
                 speed_limit: float, extra_args: list[str] | None = None, *,
                 vtypes_xml: str | None = None, error_log: str | None = None,
                 lane_ids: bool = True):
        self.layout = layout
        # read the vehicles' SUMO lane ids (only traffic.csv has them: a batch run does not
        # subscribe to them, which SUMO's state does not depend on)
        self.lane_ids = lane_ids
        self.road_length = road_length
        self.speed_limit = speed_limit
        self.args = [
            "sumo", "-n", str(net_path),
            "--step-length", repr(step),
            "--seed", str(seed),
            "--begin", "0",
            "--no-step-log", "true",
            "--no-warnings", "true",
            "--duration-log.disable", "true",
            # physical overlap, keep both vehicles, never teleport (docs/cosim.md "Collisions")
            "--collision.action", "warn",
            "--collision.mingap-factor", "0",
            "--time-to-teleport", "-1",
            "--eager-insert", "true",       # one refused insertion must not block the others
        ] + list(extra_args or [])
        if error_log is not None:
            # SUMO's warnings and errors go to this file only (with --no-warnings, none to the
            # console; docs/cosim.md "SUMO's messages")
            self.args += ["--error-log", str(error_log)]
        self.vtypes_xml = vtypes_xml            # the run's vTypes (cosim/vtypes.py), loaded at start
        self._types: dict[tuple[float, float], str] = {}
        self.ego_length = 0.0                   # m, set when the ego is inserted
        self._started = False
        self._ego_factor: float | None = None   # the baseline ego's speed factor, set once inserted

    # ---- life cycle -------------------------------------------------------------------------
    def start(self) -> None:
        if not SIMULATION_SLOT.take():
            raise RuntimeError("a libsumo simulation is already running in this process")
        xml = self.vtypes_xml
        tmp = tempfile.mkdtemp(prefix="cosim-vtypes-") if xml else None
        try:
            args = list(self.args)
            if tmp is not None and xml is not None:   # SUMO reads it at start, then it can go
                path = Path(tmp) / "vtypes.add.xml"
                path.write_text(xml, encoding="utf-8")
                args += ["--additional-files", str(path)]
            if _KEPT.open:
                _reload(args)
            else:
                libsumo.start(args)
                _KEPT.open = _KEPT.wanted
        except Exception:
            SIMULATION_SLOT.give_back()
            raise
        finally:
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
        self._started = True
        libsumo.route.add("r_ego_lane", [EGO_EDGE[self.layout]])
        libsumo.route.add("r_left_lane", [LEFT_EDGE[self.layout]])

    def close(self) -> None:
        """End the run: SUMO is closed, or kept for the next run's `libsumo.load`
        (`keep_sumo_between_runs`)."""
        if self._started:
            self._started = False
            try:
                if not _KEPT.open:
                    libsumo.close()
            finally:
                SIMULATION_SLOT.give_back()

    def __enter__(self) -> SumoSim:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- vehicles ---------------------------------------------------------------------------
    def _vtype(self, length: float, width: float) -> str:
        """The default passenger type of a vehicle of this size, for a vehicle added without a
        type of the run (benchmarks and tests; a run's types come from cosim/vtypes.py)."""
        key = (round(length, 4), round(width, 4))
        tid = self._types.get(key)
        if tid is None:
            tid = f"car{len(self._types)}"
            libsumo.vehicletype.copy("DEFAULT_VEHTYPE", tid)
            libsumo.vehicletype.setLength(tid, length)
            libsumo.vehicletype.setWidth(tid, width)
            libsumo.vehicletype.setMaxSpeed(tid, MAX_SPEED)
            # DEFAULT_VEHTYPE has speedDev 0.1 and sigma 0.5 (docs/cosim.md "Vehicle types")
            libsumo.vehicletype.setSpeedDeviation(tid, 0.0)
            libsumo.vehicletype.setImperfection(tid, 0.0)
            # SUMO refuses a departSpeed above speedFactor * limit, and a constant driver's
            # commanded speed is capped there: allow up to MAX_SPEED even on a slow road. Each
            # vehicle's own desired speed is then set with setSpeedFactor (sumo driver) or
            # setSpeed (constant driver)
            libsumo.vehicletype.setSpeedFactor(tid, max(3.0, 1.01 * MAX_SPEED / self.speed_limit))
            self._types[key] = tid
        return tid

    def lane_pos(self, lane: str, x_front: float) -> float:
        """Position along the lane of a front bumper at x (the left lane of a two-way road runs -x)."""
        if lane == "left" and self.layout == "two_way":
            return self.road_length - x_front
        return x_front

    def add_vehicle(self, vid: str, lane: str, x_centre: float, speed: float, length: float,
                    width: float, driver: str, depart: float = 0.0,
                    lane_changes: bool = True, vtype: str | None = None) -> None:
        """Insert a surrounding vehicle; `x_centre` is its footprint centre (docs/formats.md
        "Frame and units"); `vtype` one of the run's vTypes (None: the default passenger type
        of its size)."""
        direction = -1.0 if (lane == "left" and self.layout == "two_way") else 1.0
        x_front = x_centre + direction * 0.5 * length
        lane_index = LEFT_LANE_INDEX[self.layout] if lane == "left" else 0
        route = "r_left_lane" if lane == "left" else "r_ego_lane"
        tid = vtype if vtype is not None else self._vtype(length, width)
        libsumo.vehicle.add(vid, route, tid, depart=repr(depart),
                            departLane=str(lane_index),
                            departPos=repr(self.lane_pos(lane, x_front)),
                            departSpeed=repr(speed))
        if driver == "constant":
            # holds its (scripted) speed whatever happens: no safe-speed or accel limits
            libsumo.vehicle.setSpeedMode(vid, 0)
            libsumo.vehicle.setLaneChangeMode(vid, 0)
            libsumo.vehicle.setSpeed(vid, speed)
        else:
            # SUMO's own models; desired speed = speedFactor * lane limit = `speed`
            libsumo.vehicle.setSpeedFactor(vid, max(speed, 0.1) / self.speed_limit)
            if not lane_changes:
                libsumo.vehicle.setLaneChangeMode(vid, 0)

    def set_speed(self, vid: str, speed: float) -> bool:
        """Command a vehicle's speed; False if SUMO no longer has it (arrived or removed)."""
        try:
            libsumo.vehicle.setSpeed(vid, speed)
        except libsumo.TraCIException:
            return False
        return True

    def set_desired_speed(self, vid: str, speed: float) -> bool:
        try:
            libsumo.vehicle.setSpeedFactor(vid, max(speed, 0.1) / self.speed_limit)
        except libsumo.TraCIException:
            return False
        return True

    # ---- reactions to the ego (cosim/reaction.py, docs/cosim.md "Reactions to the ego") ------
    def command_speed(self, vid: str, speed: float) -> bool:
        """Drive a SUMO driver at `speed` for the next step: SUMO's safe speed and acceleration
        limit kept, its deceleration limit lifted (speed mode 27); False if it is gone."""
        try:
            libsumo.vehicle.setSpeedMode(vid, 27)
            libsumo.vehicle.setSpeed(vid, speed)
        except libsumo.TraCIException:
            return False
        return True

    def release_speed(self, vid: str) -> bool:
        """Give a vehicle back to its SUMO driver (setSpeed -1, speed mode 31, SUMO's default)."""
        try:
            libsumo.vehicle.setSpeed(vid, -1)
            libsumo.vehicle.setSpeedMode(vid, 31)
        except libsumo.TraCIException:
            return False
        return True

    def add_ego(self, x: float, y: float, psi: float, speed: float, length: float, width: float,
                sensor_range: float) -> None:
        libsumo.vehicletype.copy("DEFAULT_VEHTYPE", "ego_type")
        libsumo.vehicletype.setLength("ego_type", length)
        libsumo.vehicletype.setWidth("ego_type", width)
        libsumo.vehicletype.setMaxSpeed("ego_type", MAX_SPEED)
        libsumo.vehicletype.setSpeedDeviation("ego_type", 0.0)
        libsumo.vehicletype.setImperfection("ego_type", 0.0)
        if speed > self.speed_limit:    # SUMO refuses a departSpeed above speedFactor * limit
            libsumo.vehicletype.setSpeedFactor("ego_type", 1.01 * speed / self.speed_limit)
        x_front, _ = frames.centre_to_front(x, y, psi, length)
        libsumo.vehicle.add(EGO_ID, "r_ego_lane", "ego_type", depart="0", departLane="0",
                            departPos=repr(x_front), departSpeed=repr(min(speed, MAX_SPEED)))
        libsumo.vehicle.setSpeedMode(EGO_ID, 0)
        libsumo.vehicle.setLaneChangeMode(EGO_ID, 0)
        self.ego_length = length
        self.push_ego(x, y, psi, speed)
        self._subscribe(sensor_range)

    def add_ego_sumo_driven(self, x: float, speed: float, set_speed: float, length: float,
                            width: float, sensor_range: float, vtype: str | None = None) -> None:
        """The baseline: the ego is an ordinary SUMO car (car following, lane changes and
        opposite-direction overtaking by SUMO's own models) with the ego's size and set speed;
        `vtype` its type among the run's (ego.sumo_params), None: the default of its size."""
        tid = vtype
        if tid is None:
            tid = "ego_type"
            libsumo.vehicletype.copy(self._vtype(length, width), tid)
        libsumo.vehicle.add(EGO_ID, "r_ego_lane", tid, depart="0", departLane="0",
                            departPos=repr(x + 0.5 * length), departSpeed=repr(speed))
        if speed > set_speed:
            # SUMO refuses a departSpeed above speedFactor * limit: insert it at its speed, then
            # (first step) give it its set speed, down to which it brakes
            libsumo.vehicle.setSpeedFactor(EGO_ID, 1.01 * speed / self.speed_limit)
            self._ego_factor = set_speed / self.speed_limit
        else:
            libsumo.vehicle.setSpeedFactor(EGO_ID, set_speed / self.speed_limit)
        self.ego_length = length
        self._subscribe(sensor_range)

    def _subscribe(self, sensor_range: float) -> None:
        """The context subscription around the ego (docs/cosim.md "Subscriptions")."""
        wanted = VARS if self.lane_ids else [v for v in VARS if v != _LANE]
        libsumo.vehicle.subscribeContext(EGO_ID, tc.CMD_GET_VEHICLE_VARIABLE, sensor_range, wanted)

    def vehicle_types(self) -> dict[str, dict[str, object]]:
        """The vehicle types this run made (the run's vTypes, `passenger0`, `truck1`, ...,
        those made here, and `ego_type`; docs/cosim.md "Vehicle types") as SUMO holds them, by
        id: the attributes of a SUMO `<vType>` element (the replay files of `cosim run
        --sumo-outputs`, cosim/sumo_outputs.py). SUMO's own DEFAULT_* types are left out."""
        vt = libsumo.vehicletype
        out: dict[str, dict[str, object]] = {}
        for tid in vt.getIDList():
            if not tid.startswith("DEFAULT_"):
                out[tid] = {"vClass": vt.getVehicleClass(tid), "length": vt.getLength(tid),
                            "width": vt.getWidth(tid), "minGap": vt.getMinGap(tid),
                            "maxSpeed": vt.getMaxSpeed(tid), "speedFactor": vt.getSpeedFactor(tid),
                            "speedDev": vt.getSpeedDeviation(tid), "sigma": vt.getImperfection(tid),
                            "accel": vt.getAccel(tid), "decel": vt.getDecel(tid),
                            "emergencyDecel": vt.getEmergencyDecel(tid), "tau": vt.getTau(tid)}
        return out

    def ego_acceleration(self) -> float:
        return libsumo.vehicle.getAcceleration(EGO_ID)

    def ego_has_leader(self, distance: float) -> bool:
        lead = libsumo.vehicle.getLeader(EGO_ID, distance)
        return bool(lead) and bool(lead[0])

    def push_ego(self, x: float, y: float, psi: float, speed: float) -> None:
        """setSpeed (exact reported speed) then moveToXY at the front bumper (docs/cosim.md
        "Pushing the ego")."""
        # frames.centre_to_front and frames.yaw_to_sumo_angle written out (every step)
        half = 0.5 * self.ego_length
        vehicle = libsumo.vehicle
        vehicle.setSpeed(EGO_ID, speed)
        vehicle.moveToXY(EGO_ID, "", -1, x + half * math.cos(psi), y + half * math.sin(psi),
                         (90.0 - math.degrees(psi)) % 360.0, 2)

    # ---- stepping and reading ---------------------------------------------------------------
    def step(self) -> None:
        libsumo.simulationStep()
        if self._ego_factor is not None:
            libsumo.vehicle.setSpeedFactor(EGO_ID, self._ego_factor)
            self._ego_factor = None

    def read_context(self) -> dict:
        """{vehID: {var: value}} of the vehicles within the sensor range, the ego included."""
        return libsumo.vehicle.getContextSubscriptionResults(EGO_ID)

    def read(self, t: float) -> SumoReading | None:
        """The state after the last SUMO step, as the run's step at time `t` sees it; None if
        SUMO no longer has the ego."""
        res = self.read_context()
        rec = res.get(EGO_ID)
        if rec is None:
            return None
        (xf, yf), angle = rec[_POS], rec[_ANGLE]
        # frames.sumo_angle_to_yaw and frames.front_to_centre written out (every step)
        yaw = math.radians(90.0 - angle)
        psi = math.atan2(math.sin(yaw), math.cos(yaw))
        half = 0.5 * self.ego_length
        x, y = xf - half * math.cos(psi), yf - half * math.sin(psi)
        ids, xs, ys, vxs, psis, ls, ws, lanes, speeds, accs = context_columns(res, self.lane_ids)
        snap = TrafficSnapshot(t, ids, xs, ys, vxs, psis, ls, ws, accs,   # columns(): the lists
                               (xs, ys, vxs, psis, ls, ws, accs))
        return SumoReading(SumoEgo(x, y, psi, rec[_SPEED]), snap, speeds, lanes,
                           self.ego_collisions())

    def ego_pose_in_sumo(self) -> tuple[float, float, float, float]:
        """(x_front, y_front, angle_deg, speed) of the ego as SUMO holds it."""
        x, y = libsumo.vehicle.getPosition(EGO_ID)
        return x, y, libsumo.vehicle.getAngle(EGO_ID), libsumo.vehicle.getSpeed(EGO_ID)

    def ego_collisions(self) -> list[tuple[str, str]]:
        """(other vehicle, SUMO collision type) for this step's SUMO collisions involving the ego."""
        out: list[tuple[str, str]] = []
        for c in libsumo.simulation.getCollisions():
            if c.collider == EGO_ID:
                out.append((c.victim, c.type))
            elif c.victim == EGO_ID:
                out.append((c.collider, c.type))
        return out

    def pending(self, vid: str) -> bool:
        """SUMO has the vehicle but has not inserted it (yet)."""
        return vid in libsumo.simulation.getPendingVehicles()

    def drop_not_inserted(self, ids: set[str]) -> list[str]:
        """Remove the vehicles of `ids` SUMO has not managed to insert (they would appear later
        at stale positions); returns their ids."""
        stuck = [v for v in libsumo.simulation.getPendingVehicles() if v in ids]
        for v in stuck:
            libsumo.vehicle.remove(v)
        return stuck


class _Kept:
    """The process's SUMO between runs (`keep_sumo_between_runs`)."""

    wanted = False      # keep it open after a run
    open = False        # a simulation is open: the next start loads into it


_KEPT = _Kept()


def keep_sumo_between_runs(keep: bool = True) -> None:
    """Batch workers: keep this process's SUMO open after a run and give the next run a
    `libsumo.load` of its own options instead of a full start (docs/cosim.md "Batch engine and start-up").
    A load re-reads the network and every option and resets the simulation (clock, vehicles,
    types, routes, subscriptions, random number generators), so the run is the same as after a
    fresh start; tests/cosim/test_sumo_reuse.py and tools/same_results.py check it."""
    _KEPT.wanted = keep
    if not keep and _KEPT.open and SIMULATION_SLOT.take():
        try:
            _KEPT.open = False
            libsumo.close()
        finally:
            SIMULATION_SLOT.give_back()


def _reload(args: list[str]) -> None:
    """A run's options loaded into the kept simulation; a full start if that fails (a
    previous run may have left SUMO closed or broken)."""
    try:
        libsumo.load(args[1:])
    except Exception:   # noqa: BLE001 - start afresh instead
        _KEPT.open = False
        try:
            libsumo.close()
        except Exception:   # noqa: BLE001 - already closed
            pass
        libsumo.start(args)
        _KEPT.open = _KEPT.wanted


def context_columns(res: dict, lanes: bool = True):
    """Split a context-subscription result into columns (plain lists) of the surrounding vehicles.

    Returns (ids, x_centre, y_centre, vx, psi, length, width, sumo_lane, speed, accel); accel is
    SUMO's acceleration along the heading (m/s^2); sumo_lane is None when `lanes` is False (not
    subscribed). Positions are converted from SUMO's front bumper to the footprint centre
    (frames.front_to_centre, inlined: this runs every step for every vehicle in range). Plain
    lists, not numpy: up to a few hundred vehicles numpy's per-call overhead costs more than
    this loop (bench/RESULTS.md); the planner converts once per replan.
    """
    ids, xs, ys, vxs, psis, ls, ws, speeds, accs = [], [], [], [], [], [], [], [], []
    lane_ids: list[str] | None = [] if lanes else None
    cos, sin, rad = math.cos, math.sin, math.radians
    for vid, v in res.items():
        if vid == EGO_ID:
            continue
        (xf, yf), length, sp = v[_POS], v[_LEN], v[_SPEED]
        psi = rad(90.0 - v[_ANGLE])          # frames.sumo_angle_to_yaw; SUMO angles are [0, 360)
        if psi <= -math.pi:
            psi += 2.0 * math.pi
        c = cos(psi)
        half = 0.5 * length
        ids.append(vid)
        xs.append(xf - half * c)
        ys.append(yf - half * sin(psi))
        vxs.append(sp * c)
        psis.append(psi)
        ls.append(length)
        ws.append(v[_WID])
        if lane_ids is not None:
            lane_ids.append(v[_LANE])
        speeds.append(sp)
        accs.append(v[_ACC])
    return tuple(ids), xs, ys, vxs, psis, ls, ws, lane_ids, speeds, accs
