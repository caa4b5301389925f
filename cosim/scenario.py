"""Scenario files (docs/formats.md "Scenario file"): loading, validation, one message per problem.

Everything a run needs is checked here, before SUMO starts: unknown keys, missing keys, wrong
types, non-finite or non-physical numbers, vehicles off the road or overlapping at t = 0, a step
SUMO cannot take exactly, a duration that is not a multiple of the step, a set speed above the
speed limit, ids that clash with a flow's vehicles, unknown vehicle presets and solvers.
"""
from __future__ import annotations

import reprlib
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model, field_validator, model_validator

from ego.control_config import ControlConfig
from ego.planner.config import PlannerConfig
from ego.road import RoadGeometry
from ego.settings import Setting, Tree, settings_of

from . import vtypes
from .errors import InputError
from .planner_class import PlannerClassFields
from .vtypes import CLASSES, MAX_SPEED, VTYPES, sumo_params_problem  # noqa: F401 - MAX_SPEED re-exported
from .yaml_input import MAX_FILE_BYTES, read_yaml  # noqa: F401 - MAX_FILE_BYTES re-exported


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=False)


Pos = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]


class Road(_Strict):
    layout: Literal["two_way", "one_way"] = "two_way"
    length: Annotated[float, Field(gt=0, le=100_000)] = 5000.0      # m
    lane_width: Annotated[float, Field(ge=2.0, le=6.0)] = 3.5       # m
    speed_limit: Annotated[float, Field(gt=0, le=MAX_SPEED)] = 25.0  # m/s

    def geometry(self) -> RoadGeometry:
        """The road as the ego stack and the network builder take it (one way: file -> run)."""
        return RoadGeometry(self.layout, self.length, self.lane_width, self.speed_limit)


class Simulation(_Strict):
    duration: Annotated[float, Field(gt=0, le=86_400)]              # s
    step: Annotated[float, Field(gt=0, le=1.0)] = 0.05              # s
    seed: Annotated[int, Field(ge=0, lt=2**31)] = 1
    stop_after_collision_s: NonNeg = 1.0   # s: keep running this long after a collision, then stop


class Ego(_Strict):
    x: float                                                        # m, CoG
    speed: Annotated[float, Field(ge=0, le=MAX_SPEED)]              # m/s
    set_speed: NonNeg          # m/s, at most road.speed_limit; 0 (a standing ego) without planner
    vehicle: str = "volvo_s60"
    driver: Literal["planner", "sumo"] = "planner"
    lane: Literal["ego", "left"] = "ego"     # left: starts in the left lane (planner.enabled: false)
    sumo_params: dict[str, Any] = {}         # SUMO vType attributes of the baseline ego (cosim/vtypes.py)
    sensor_range: Annotated[float, Field(gt=0, le=5000)] = 1000.0   # m, radius of the context subscription
    # preset overrides
    length: Pos | None = None
    width: Pos | None = None
    mass: Pos | None = None
    yaw_inertia: Pos | None = None
    lf: Pos | None = None
    lr: Pos | None = None
    cf: Pos | None = None
    cr: Pos | None = None

    def overrides(self) -> dict[str, float]:
        keys = ("length", "width", "mass", "yaw_inertia", "lf", "lr", "cf", "cr")
        return {k: getattr(self, k) for k in keys if getattr(self, k) is not None}

    _params = field_validator("sumo_params")(lambda v: _checked_params(v))


def _checked_params(v: dict[str, Any]) -> dict[str, Any]:
    """A `sumo_params` mapping: known SUMO vType attributes with numbers in their bounds."""
    problem = sumo_params_problem(v)
    if problem is not None:
        raise ValueError(problem)
    return v


class _Typed(_Strict):
    """What a surrounding vehicle (`traffic[]`) and a flow share: its SUMO vehicle type, size,
    driver and whether it reacts to the ego (docs/cosim.md "Vehicle types", "Reactions to the
    ego"); a size left out is its class's."""

    vtype: Literal[VTYPES] = "passenger"    # type: ignore[valid-type]
    sumo_params: dict[str, Any] = {}
    # m; left out (None): the class's, filled in by _class_size, so a parsed scenario's are floats
    length: Annotated[float, Field(gt=0, le=30)] = None    # type: ignore[assignment]
    width: Annotated[float, Field(gt=0, le=3.5)] = None    # type: ignore[assignment]
    driver: Literal["constant", "sumo"] = "sumo"
    lane_changes: bool = True       # sumo driver: false keeps it in its lane (car following only)
    reacts_to_ego: bool | None = None   # sumo driver: brakes for the ego in its lane (default true)

    _params = field_validator("sumo_params")(lambda v: _checked_params(v))

    @model_validator(mode="after")
    def _class_size(self):
        cls = CLASSES[self.vtype]
        if self.length is None:
            self.length = cls.length
        if self.width is None:
            self.width = cls.width
        return self

    @property
    def reacts(self) -> bool:
        """Whether SUMO's driver of this vehicle reacts to the ego (true by default for a sumo
        driver; a constant driver never does)."""
        return self.driver == "sumo" and self.reacts_to_ego is not False

    @property
    def max_speed(self) -> float:
        return vtypes.max_speed(self.vtype, self.sumo_params)


def _setting_type(st: Setting) -> Any:
    """The pydantic type of one setting: its type and bounds, as the dataclass declares them."""
    bounds = {k: getattr(st.spec, k) for k in ("gt", "ge", "lt", "le")
              if getattr(st.spec, k) is not None}
    t: Any = Annotated[st.kind, Field(**bounds)] if bounds else st.kind
    if st.spec.items is not None:
        t = Annotated[tuple[t, ...], Field(min_length=st.spec.items, max_length=st.spec.items)]
    return t | None if st.nullable else t


def _block_model(name: str, tree: type, base: type[BaseModel]) -> type[BaseModel]:
    """A scenario block (`planner:`, `control:`): a flat mapping of the settings of a
    configuration tree (ego/settings.py), every one optional, typed and bounded from the
    dataclasses; the dataclass checks what spans several fields."""
    fields: dict[str, Any] = {n: (_setting_type(st), st.default)
                              for n, st in settings_of(tree).items()}
    return create_model(name, __base__=base, **fields)


def _known_solver(v: str | None) -> str | None:
    if v is None:
        return v
    import qpsolvers

    known = sorted(set(qpsolvers.available_solvers) | {"osqp"})
    if v not in known:
        raise ValueError(f"unknown solver {v!r}; installed: {', '.join(known)}")
    return v


class _Block(_Strict):
    """A block of settings of a configuration tree; a setting left out takes its default."""

    tree: ClassVar[type[Tree]]
    not_settings: ClassVar[frozenset[str]] = frozenset()

    def settings(self) -> dict[str, Any]:
        """The settings the user set (an explicit null, e.g. replan_period, included)."""
        return {k: getattr(self, k) for k in self.model_fields_set if k not in self.not_settings}

    def config(self) -> Any:
        """The configuration these settings make: the one way from a file to the ego stack
        (ValueError for what the dataclasses refuse across fields)."""
        return self.tree.from_flat(**self.settings())


class _PlannerBase(_Block, PlannerClassFields):
    """The `planner:` block: `enabled`, `class` and `options` (a planner of one's own,
    cosim/planner_class.py), then every setting of ego.planner.config.PlannerConfig (generated
    below)."""

    tree = PlannerConfig
    not_settings = frozenset({"enabled", "planner_class", "options"})
    enabled: bool = True                 # false: never plan (cruise / ACC only, lane keeping)

    _solvers = field_validator("solver", "fallback_solver", check_fields=False)(_known_solver)


class _ControlBase(_Block):
    """The `control:` block: every setting of ego.control_config.ControlConfig (generated)."""

    tree = ControlConfig


if TYPE_CHECKING:     # what a type checker needs of the generated models: their bases' methods
    Planner = _PlannerBase
    Control = _ControlBase
else:
    Planner = _block_model("Planner", PlannerConfig, _PlannerBase)
    Control = _block_model("Control", ControlConfig, _ControlBase)


class SpeedChange(_Strict):
    at: NonNeg          # s
    speed: Annotated[float, Field(ge=0, le=MAX_SPEED)]    # m/s
    accel: Pos = 3.0    # m/s^2, magnitude limit of the change


class Vehicle(_Typed):
    id: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]
    lane: Literal["ego", "left"]
    x: float                              # m, footprint centre
    speed: Annotated[float, Field(ge=0, le=MAX_SPEED)]    # m/s
    driver: Literal["constant", "sumo"] = "constant"
    speed_changes: list[SpeedChange] = []

    @field_validator("id")
    @classmethod
    def _not_ego(cls, v: str) -> str:
        if v == "ego" or v.startswith("flow."):
            raise ValueError(f"{v!r} is reserved")
        return v


class SpeedDist(_Strict):
    mean: Annotated[float, Field(ge=0, le=MAX_SPEED)]     # m/s
    std: NonNeg = 0.0


class Flow(_Typed):
    id: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]
    lane: Literal["ego", "left"]
    rate: Annotated[float, Field(ge=0, le=3600)]   # vehicles per hour
    speed: SpeedDist | Annotated[float, Field(ge=0, le=MAX_SPEED)]   # m/s
    begin: NonNeg = 0.0
    end: NonNeg | None = None       # s; default: the run's duration
    prefill: bool = True            # at t = 0 the stream already fills the road at its density

    @property
    def speed_mean(self) -> float:
        return self.speed.mean if isinstance(self.speed, SpeedDist) else float(self.speed)

    @property
    def speed_std(self) -> float:
        return self.speed.std if isinstance(self.speed, SpeedDist) else 0.0


class Reaction(_Strict):
    """How SUMO's drivers that react to the ego do it (cosim/reaction.py; docs/cosim.md
    "Reactions to the ego")."""

    time_s: NonNeg = 1.0            # s, from perceiving the ego in its lane to braking
    perception_ttc_s: Pos = 5.0     # s, an oncoming driver perceives the ego at this time to contact
    min_decel_mps2: NonNeg = 1.0    # m/s^2, the least deceleration of a reaction to an oncoming ego


class Scenario(_Strict):
    name: Annotated[str, Field(min_length=1, max_length=200)]
    description: str = ""
    road: Road = Road()
    simulation: Simulation
    ego: Ego
    planner: Planner = Planner()
    control: Control = Control()
    traffic: list[Vehicle] = []
    flows: list[Flow] = []
    reaction: Reaction = Reaction()

    @property
    def steps(self) -> int:
        return int(round(self.simulation.duration / self.simulation.step))


# --------------------------------------------------------------------------------------------
# Loading

def _loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif (part in ("function-after", "function-before") or "[" in str(part)
              or str(part).startswith("constrained-")):    # a union branch's label
            continue
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


_SHORT = reprlib.Repr()
_SHORT.maxstring = _SHORT.maxother = 60
_SHORT.maxlong = 40


def _describe(err: Mapping[str, Any]) -> str:
    kind, ctx, got = err["type"], err.get("ctx") or {}, err.get("input")
    shown = _SHORT.repr(got)        # cut to a readable length: never repeat a huge value
    if kind == "missing":
        return "required field is missing"
    if kind == "extra_forbidden":
        return "unknown key"
    if kind in ("greater_than_equal", "greater_than", "less_than", "less_than_equal"):
        op = {"greater_than_equal": ">=", "greater_than": ">", "less_than": "<",
              "less_than_equal": "<="}[kind]
        bound = next(iter(ctx.values()))
        if isinstance(bound, (int, float)):
            bound = f"{bound:g}"
        return f"must be {op} {bound} (got {shown})"
    if kind in ("too_short", "too_long"):
        n = ctx.get("min_length") if kind == "too_short" else ctx.get("max_length")
        return f"must be a list of {n} values (got {shown})"
    if kind == "finite_number":
        return f"must be a finite number (got {shown})"
    if kind in ("float_type", "float_parsing", "int_type", "int_parsing", "int_from_float"):
        want = "an integer" if kind.startswith("int") else "a number"
        return f"must be {want} (got {shown})"
    if kind == "literal_error":
        return f"must be one of {ctx.get('expected')} (got {shown})"
    if kind in ("string_type",):
        return f"must be a string (got {shown})"
    if kind in ("list_type",):
        return f"must be a list (got {type(got).__name__})"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return f"must be a mapping (got {type(got).__name__})"
    if kind == "string_pattern_mismatch":
        return f"may contain only letters, digits, '_', '.', '-' (got {shown})"
    if kind == "bool_type" or kind == "bool_parsing":
        return f"must be true or false (got {shown})"
    if kind == "value_error":
        return str(ctx.get("error", err["msg"]))
    return err["msg"].lower() + (f" (got {shown})" if got is not None and not isinstance(got, dict) else "")


def _pydantic_problems(source: str, exc: ValidationError,
                       model: type[BaseModel] | None = None) -> list[str]:
    """One line per problem, `SOURCE: FIELD: what is wrong`; with the `model` that raised, an
    unknown key names the allowed key closest to it (cosim/key_hints.py)."""
    from .key_hints import did_you_mean

    seen, out = set(), []
    for err in exc.errors():
        loc = err["loc"]
        # a union (e.g. flow speed: number or {mean, std}) reports each branch; keep the first
        key = tuple(p for p in loc if not (isinstance(p, str) and ("[" in p or p in ("float", "SpeedDist"))))
        if key in seen:
            continue
        seen.add(key)
        hint = did_you_mean(model, loc) if err["type"] == "extra_forbidden" else ""
        out.append(f"{source}: {_loc(key)}: {_describe(err)}{hint}")
    return out


def load_scenario_dict(path: str | Path) -> dict:
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise InputError(f"{path}: (top level): must be a mapping of scenario fields "
                         f"(got {type(data).__name__})")
    return data


def load_scenario(path: str | Path) -> Scenario:
    return parse_scenario(load_scenario_dict(path), str(path))


def parse_scenario(data: dict, source: str) -> Scenario:
    """Validate a scenario dict; raise InputError listing every problem."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: (top level): must be a mapping (got {type(data).__name__})")
    try:
        scn = Scenario.model_validate(data)
    except ValidationError as e:
        raise InputError(_pydantic_problems(source, e, Scenario)) from None
    from .scenario_checks import semantic_problems

    problems = [f"{source}: {field}: {msg}" for field, msg in semantic_problems(scn)]
    if problems:
        raise InputError(problems)
    return scn
