"""The interface between the driving stack (``ego.driver.EgoDriver``) and a trajectory planner.

The QP planner of ``ego/planner/`` (or any test double) only has to provide ``plan``. A planner
of one's own is named in a scenario file by ``planner: {class: "package.module:Class",
options: {...}}`` and built as ``Class(setup, **options)`` with the ``PlannerSetup`` below
(docs/extending.md "A planner of your own").
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from .types import EgoState, PlanResult, RoadGeometry, TrafficSnapshot, Trajectory
from .vehicle import VehicleParams

__all__ = ["Planner", "PlannerSetup"]


@dataclass(frozen=True)
class PlannerSetup:
    """What a planner class is built with (besides its own options), all in SI units."""

    road: RoadGeometry            # layout, length (m), lane width (m), speed limit (m/s)
    vehicle: VehicleParams        # the ego's length, width (m), mass (kg), lf, lr (m), cf, cr (N/rad)
    set_speed: float              # m/s, the ego's cruise set speed
    step: float                   # s, the simulation step (the driver calls plan at most once a step)
    replan_period: float | None   # s between periodic calls; None: called once at t = 0
    sensor_range: float           # m, radius within which traffic is seen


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
