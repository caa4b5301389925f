"""SUMO vehicle types of a run: the vehicle classes a scenario names (`vtype`), the SUMO vType
attributes it may set (`sumo_params`), and the vType elements SUMO loads at start-up
(docs/cosim.md "Vehicle types", docs/formats.md "traffic[]").

Each class is SUMO's own vehicle class: SUMO fills in its defaults (length, width,
acceleration, deceleration, emergency deceleration, maximum speed, Krauss car following) from
the `vClass` attribute; CLASSES holds the same numbers for what must be known before SUMO
starts (footprints at t = 0, speed bounds, the flows' insertion gaps), and
tests/cosim/test_vtypes.py checks them against SUMO. Every type then gets the project's settings on
top: `speedDev` 0 and `sigma` 0 (deterministic desired speeds, no dawdling), a speed factor that
lets any vehicle depart at its scenario speed, and the scenario's `sumo_params` last.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

MAX_SPEED = 70.0    # m/s, the fastest any vehicle may drive: the maximum speed of the vehicle types
                    # of a run, and no speed of a scenario file may exceed it (cosim/scenario.py)


@dataclass(frozen=True)
class VClass:
    """SUMO's defaults of one vehicle class (SUMO 1.28, `vClass` of a vType)."""

    length: float           # m
    width: float            # m
    accel: float            # m/s^2
    decel: float            # m/s^2, the car-following model's comfortable braking
    emergency_decel: float  # m/s^2
    max_speed: float        # m/s


# SUMO's class defaults (docs/cosim.md "Vehicle types"). `passenger` keeps the project's own
# footprint (4.6 x 1.8 m; SUMO's class default is 5.0 m long) and a maximum speed of MAX_SPEED
# (SUMO's 55.6 m/s would forbid speeds the schema allows): the traffic of every scenario written
# before vehicle types existed drives exactly as before.
CLASSES: dict[str, VClass] = {
    "passenger": VClass(4.6, 1.8, 2.6, 4.5, 9.0, MAX_SPEED),
    "truck": VClass(7.1, 2.4, 1.3, 4.0, 7.0, 130.0 / 3.6),
    "bus": VClass(12.0, 2.5, 1.2, 4.0, 7.0, 100.0 / 3.6),
    "motorcycle": VClass(2.2, 0.9, 6.0, 10.0, 10.0, 200.0 / 3.6),
}
VTYPES = tuple(CLASSES)

# The SUMO vType attributes a scenario may set (`sumo_params`): name -> (lower bound, lower
# bound inclusive, upper bound or None, meaning). Car following (Krauss) and the LC2013
# lane-change model (SUMO's "Vehicle Type Parameter Defaults" and "Lane-Changing Models").
# length and width are the vehicle's own keys; speedFactor and speedDev are set by the
# project (docs/cosim.md "Vehicle types").
SUMO_PARAMS: dict[str, tuple[float, bool, float | None, str]] = {
    "accel": (0.0, False, None, "maximum acceleration (m/s^2)"),
    "decel": (0.0, False, None, "comfortable deceleration of the car following (m/s^2)"),
    "emergencyDecel": (0.0, False, None, "largest deceleration in an emergency (m/s^2)"),
    "apparentDecel": (0.0, False, None, "deceleration others assume of it (m/s^2)"),
    "sigma": (0.0, True, 1.0, "driver imperfection (dawdling), 0 to 1"),
    "tau": (0.0, False, None, "desired time headway (s)"),
    "minGap": (0.0, True, None, "standstill gap to the leader (m)"),
    "maxSpeed": (0.0, False, MAX_SPEED, "maximum speed (m/s)"),
    "lcStrategic": (0.0, True, None, "eagerness for strategic lane changes"),
    "lcCooperative": (0.0, True, 1.0, "willingness to change lanes to let others in"),
    "lcSpeedGain": (0.0, True, None, "eagerness for lane changes that gain speed"),
    "lcKeepRight": (0.0, True, None, "eagerness to keep right"),
    "lcOvertakeRight": (0.0, True, 1.0, "probability of overtaking on the right"),
    "lcOpposite": (0.0, True, None, "eagerness to overtake through the opposite lane"),
    "lcLookaheadLeft": (0.0, False, None, "look-ahead to the left relative to the right"),
    "lcSpeedGainRight": (0.0, False, None, "speed-gain threshold to the right relative to the left"),
    "lcAssertive": (0.0, False, None, "willingness to accept smaller gaps"),
    "lcImpatience": (-1.0, True, 1.0, "growth of assertiveness while waiting, -1 to 1"),
}
_OWN_KEYS = {"length": "length", "width": "width"}
_SET_BY_PROJECT = ("speedFactor", "speedDev")


def sumo_params_problem(params: Mapping[str, Any]) -> str | None:
    """What is wrong with a `sumo_params` mapping (None if nothing): an unknown or reserved
    attribute, a value that is not a finite number, a bound."""
    for key, value in params.items():
        if key in _OWN_KEYS:
            return f"{key!r} is a key of the vehicle itself (use its `{_OWN_KEYS[key]}`)"
        if key in _SET_BY_PROJECT:
            return (f"{key!r} is set by the project (each vehicle's desired speed is its scenario "
                    f"speed; docs/cosim.md \"Vehicle types\")")
        if key not in SUMO_PARAMS:
            return f"unknown SUMO vType attribute {key!r}; known: {', '.join(SUMO_PARAMS)}"
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value \
                or value in (float("inf"), float("-inf")):
            return f"{key}: must be a finite number (got {value!r})"
        lo, inclusive, hi, _ = SUMO_PARAMS[key]
        if value < lo or (value == lo and not inclusive):
            return f"{key}: must be {'>=' if inclusive else '>'} {lo:g} (got {value:g})"
        if hi is not None and value > hi:
            return f"{key}: must be <= {hi:g} (got {value:g})"
    return None


def max_speed(vtype: str, params: Mapping[str, float]) -> float:
    """The type's maximum speed (m/s): `sumo_params.maxSpeed`, else its class's."""
    return float(params.get("maxSpeed", CLASSES[vtype].max_speed))


def decel(vtype: str, params: Mapping[str, float]) -> float:
    """The type's comfortable deceleration (m/s^2): `sumo_params.decel`, else its class's."""
    return float(params.get("decel", CLASSES[vtype].decel))


@dataclass(frozen=True)
class DriverLimits:
    """What the co-simulation needs of a SUMO driver's type (cosim/reaction.py,
    cosim/insertion.py): its Krauss parameters as SUMO will use them."""

    decel: float             # m/s^2, comfortable
    emergency_decel: float   # m/s^2
    tau: float               # s, desired time headway
    min_gap: float           # m, standstill gap


def driver_limits(vtype: str, params: Mapping[str, float]) -> DriverLimits:
    """The Krauss parameters of a type: `sumo_params`, else its class's (tau 1 s, minGap 2.5 m:
    the same for every class in SUMO)."""
    cls = CLASSES[vtype]
    return DriverLimits(float(params.get("decel", cls.decel)),
                        float(params.get("emergencyDecel", cls.emergency_decel)),
                        float(params.get("tau", 1.0)), float(params.get("minGap", 2.5)))


@dataclass(frozen=True)
class TypeSpec:
    """One SUMO vType of a run."""

    id: str
    vclass: str
    length: float
    width: float
    params: tuple[tuple[str, float], ...]     # the scenario's sumo_params, sorted


class TypeTable:
    """The vTypes of one run: one per distinct (class, length, width, sumo_params), rounded to
    0.1 mm, in the order they are first asked for; `xml` is what SUMO loads at start-up."""

    def __init__(self, speed_limit: float):
        self.speed_limit = speed_limit
        self._specs: dict[tuple, TypeSpec] = {}

    def type_id(self, vclass: str, length: float, width: float,
                params: Mapping[str, float] | None = None, name: str | None = None) -> str:
        """The id of the vType of such a vehicle (made on first use); `name` gives it an id of
        its own (the baseline ego's `ego_type`)."""
        items = tuple(sorted((params or {}).items()))
        key = (name, vclass, round(length, 4), round(width, 4), items)
        spec = self._specs.get(key)
        if spec is None:
            tid = name or f"{vclass}{len(self._specs)}"
            spec = TypeSpec(tid, vclass, length, width, items)
            self._specs[key] = spec
        return spec.id

    @property
    def specs(self) -> Iterable[TypeSpec]:
        return self._specs.values()

    def xml(self) -> str:
        """The additional file of the run's vTypes (docs/cosim.md "Vehicle types")."""
        from xml.sax.saxutils import quoteattr  # here: it imports urllib (~15 ms of validate)

        lines = ["<additional>"]
        for s in self.specs:
            lines.append("    <vType " + " ".join(f"{k}={quoteattr(v)}"
                                                  for k, v in self._attributes(s)) + "/>")
        lines.append("</additional>")
        return "\n".join(lines) + "\n"

    def _attributes(self, s: TypeSpec) -> list[tuple[str, str]]:
        cls = CLASSES[s.vclass]
        # SUMO refuses a departSpeed above speedFactor * lane limit, and a constant driver's
        # commanded speed is capped there: allow up to MAX_SPEED even on a slow road; each
        # vehicle's own desired speed is then set with setSpeedFactor or setSpeed
        factor = max(3.0, 1.01 * MAX_SPEED / self.speed_limit)
        attrs = {"id": s.id, "vClass": s.vclass, "length": repr(s.length), "width": repr(s.width),
                 "maxSpeed": repr(cls.max_speed), "speedDev": "0", "sigma": "0",
                 "speedFactor": repr(factor)}
        attrs.update({k: repr(float(v)) for k, v in s.params})
        return list(attrs.items())
