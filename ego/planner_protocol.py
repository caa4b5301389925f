"""The interface between the driving stack (``ego.driver.EgoDriver``) and a trajectory planner.

The QP planner of ``ego/planner/`` (or any test double) only has to provide ``plan``.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

from .types import EgoState, PlanResult, TrafficSnapshot, Trajectory

__all__ = ["Planner"]


@runtime_checkable
class Planner(Protocol):
    def plan(self, t: float, ego: EgoState, traffic: TrafficSnapshot,
             previous: Trajectory | None) -> PlanResult:
        """Plan at simulation time t (s).

        ego: the ego state at t; traffic: the surrounding vehicles at t; previous: the reference
        the driver is tracking at t (None if there is none or it has ended).

        Return a PlanResult. If ``accepted`` is True, ``trajectory`` must be set: the driver
        replaces its reference with it (absolute simulation time, t[0] <= t expected); the
        driver tracks it while t < trajectory.t_end. If ``accepted`` is False the driver keeps
        its current reference (if any). The driver records every PlanResult in ``plans``.
        """
        ...
