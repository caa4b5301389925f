"""Planners of one's own: `planner: {class: "package.module:Class", options: {...}}` in a scenario
file (docs/extending.md "A planner of your own").

The class is imported when the scenario is validated, so a bad path is an input error naming
`planner.class` (exit 2) before SUMO starts; the options are checked against its constructor's
signature there too. The module is looked up on sys.path and, as `python -m` does, in the
current directory (so `examples.gap_acceptance:GapAcceptancePlanner` works from the repository
root). `class: qp` names the project's QP planner, as leaving `class` out does, so that a batch
can vary `planner.class` over ours and others. Each run builds one instance, `Class(setup, **options)` with an
ego.planner_protocol.PlannerSetup, and the harness times every call itself (`solve_ms` is the
wall time of `plan`, whatever the planner reports), so every planner is timed the same way.
"""
from __future__ import annotations

import dataclasses
import importlib
import inspect
import os
import sys
import time
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel, Field, ValidationInfo, field_validator

if TYPE_CHECKING:   # the step's types (numpy) only when a run builds the planner: checking a
    # scenario file needs none of them (docs/cosim.md "Batch engine and start-up")
    from ego.planner_protocol import Planner, PlannerSetup
    from ego.types import EgoState, PlanResult, TrafficSnapshot, Trajectory

BUILTIN = "qp"      # planner.class: qp names the project's QP planner (as no class does)


def load_class(spec: str) -> type | None:
    """The class named by "package.module:Class" (None for BUILTIN); ValueError saying what is
    wrong."""
    if spec == BUILTIN:
        return None
    module_name, sep, name = spec.partition(":")
    if not sep or not module_name or not name:
        raise ValueError(f"must be 'package.module:Class' (got {spec!r})")
    if os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.append(os.getcwd())
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise ValueError(f"cannot import module {module_name!r} ({type(e).__name__}: {e})") from None
    except Exception as e:   # noqa: BLE001 - the module itself fails on import
        raise ValueError(f"importing {module_name!r} failed ({type(e).__name__}: {e})") from None
    obj: Any = module
    for part in name.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"module {module_name!r} has no {name!r}")
        obj = getattr(obj, part)
    if not inspect.isclass(obj):
        raise ValueError(f"{spec!r} is not a class (a {type(obj).__name__})")
    if not callable(getattr(obj, "plan", None)):
        raise ValueError(f"{spec!r} has no plan(t, ego, traffic, previous) method "
                         f"(ego/planner_protocol.py)")
    return obj


def options_problem(cls: type | None, options: dict) -> str | None:
    """Why `cls(setup, **options)` cannot be called (None if it can)."""
    if cls is None:
        return ("options are for a planner class of one's own; the QP planner takes its "
                "settings directly in planner:") if options else None
    try:
        inspect.signature(cls).bind(None, **options)
    except TypeError as e:
        return str(e)
    except ValueError:          # no signature (a builtin): let the run find out
        return None
    return None


class PlannerClassFields(BaseModel):
    """The `class` and `options` keys of a scenario's `planner:` block (cosim/scenario.py mixes
    them in): checked when the file is, so a bad path is `planner.class: ...`, exit 2."""

    # a planner of one's own instead of the QP planner: "pkg.mod:Class", built as
    # Class(setup, **options); planner.replan_period still says when it is called
    planner_class: str | None = Field(default=None, validation_alias="class")
    options: dict[str, Any] = Field(default_factory=dict)

    @field_validator("planner_class")
    @classmethod
    def _importable(cls, v: str | None) -> str | None:
        if v is not None:
            load_class(v)
        return v

    @field_validator("options")
    @classmethod
    def _accepted_options(cls, v: dict, info: ValidationInfo) -> dict:
        if "planner_class" not in info.data:     # planner.class itself is wrong: said there
            return v
        spec = info.data["planner_class"]
        if v and spec is None:
            raise ValueError("options are for a planner class (planner.class); the QP planner "
                             "takes its settings directly in planner:")
        if spec is not None:
            planner = load_class(spec)
            bad = options_problem(planner, v)
            if bad:
                raise ValueError(bad if planner is None else
                                 f"{spec}({', '.join(map(str, v)) or 'no options'}): {bad}")
        return v


class TimedPlanner:
    """A planner whose every call the harness times: solve_ms = the wall time of plan (ms)."""

    def __init__(self, inner: Planner):
        from ego.types import PlanResult
        self.inner = inner
        self._result_type = PlanResult

    def plan(self, t: float, ego: EgoState, traffic: TrafficSnapshot,
             previous: Trajectory | None) -> PlanResult:
        t0 = time.perf_counter()
        res = self.inner.plan(t, ego, traffic, previous)
        ms = 1000.0 * (time.perf_counter() - t0)
        if not isinstance(res, self._result_type):
            raise TypeError(f"{type(self.inner).__name__}.plan returned a "
                            f"{type(res).__name__}, not an ego.types.PlanResult")
        return dataclasses.replace(res, solve_ms=ms)


def build_planner(spec: str, options: dict, setup: PlannerSetup) -> TimedPlanner:
    """The run's instance of the planner class `spec`, timed by the harness."""
    cls = load_class(spec)
    if cls is None:
        raise ValueError(f"{spec!r} is the built-in QP planner, not a class to build")
    return TimedPlanner(cls(setup, **options))
