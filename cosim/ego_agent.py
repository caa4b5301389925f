"""Who drives the ego in a run, as the step loop sees it (docs/architecture.md "One step").

Two agents: `planner_agent.PlannerAgent`, the project's driving stack on our bicycle model, its
pose pushed into SUMO every step; and `sumo_agent.SumoAgent`, the baseline, SUMO's own models,
its state read back from SUMO (docs/cosim.md "The SUMO-driven ego"). The loop asks either the
same two things each step: `drive` (the ego now, and its inputs) and `move` (on to the next
step).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from ego.types import Command, EgoState

from .sumo_sim import SumoReading, SumoSim


@dataclass(slots=True)
class EgoStep:
    """The ego at one step: its state, its driver's command, and what the trace logs beside.

    The lateral acceleration at the CoG is known when the ego reaches a state: for an ego that
    SUMO moves, when the state is read (`lat_accel` here); for an ego we integrate, when it is
    integrated (EgoMove.lat_accel). None where it is not known (the first state of a run)."""

    state: EgoState
    command: Command
    beta: float                 # rad, side slip at the CoG from the steering command
    lat_accel: float | None     # m/s^2, of `state` (see above)


@dataclass(slots=True)
class EgoMove:
    """The ego moved on to the next step."""

    lat_accel: float | None = None   # m/s^2, lateral acceleration at the CoG of the new state
    error: str = ""                  # not "": the ego cannot go on, the run ends with this error


class EgoAgent(Protocol):
    kind: str                       # the summary's `driver`: "planner" or "sumo"
    sumo_args: tuple[str, ...]      # SUMO options this agent needs (docs/cosim.md "Starting SUMO")

    def insert(self, sim: SumoSim) -> None:
        """Add the ego to SUMO (before the insertion step); the agent drives it there from now on."""
        ...

    def drive(self, t: float, seen: SumoReading) -> EgoStep:
        """The ego at time t and what its driver commands, from what SUMO holds now."""
        ...

    def move(self, t: float) -> EgoMove:
        """Move the ego on to t + step: integrate and push it, or leave it to SUMO's step."""
        ...


def lateral_acceleration(before: EgoState, after: EgoState, dt: float) -> float:
    """Lateral acceleration at the CoG reaching `after`, report eq. 2: a_y = dvy/dt + vx r."""
    return (after.vy - before.vy) / dt + after.vx * after.yaw_rate
