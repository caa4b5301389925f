"""Plain data exchanged along the one-way data flow of a step.

SUMO state -> TrafficSnapshot -> (planner) PlanResult/Trajectory -> controllers -> Command
-> bicycle model -> EgoState -> SUMO.

Frame: the road's (SUMO's network) frame. x along the road (+x is the ego's direction),
y = 0 the line between the two lanes, ego lane centre y = -w/2, left lane centre y = +w/2.
Units: m, s, m/s, rad. Nothing here knows about SUMO.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .road import RoadGeometry  # noqa: F401 - re-exported: the road is part of the data of a step


@dataclass(slots=True)
class EgoState:
    """Ego state at the CoG. x, y, psi are inertial (road frame); vx, vy are in the vehicle frame."""

    x: float          # m, CoG
    y: float          # m, CoG
    psi: float        # rad, yaw, 0 = +x, counter-clockwise positive
    vx: float         # m/s, longitudinal speed (vehicle frame)
    vy: float         # m/s, lateral speed (vehicle frame)
    yaw_rate: float   # rad/s


@dataclass(slots=True)        # not frozen: built every step, and frozen __init__ is slow
class TrafficSnapshot:
    """The surrounding vehicles at one instant (the ego excluded), as parallel columns.

    x, y: centre of the footprint (not SUMO's front bumper); vx: velocity along +x (negative for
    oncoming traffic); psi: heading (rad, 0 = +x); length, width: footprint (m); ax: measured
    acceleration along the heading (m/s^2, negative when braking; None: not measured).
    The columns are float sequences: lists from the co-simulation, which builds one every step
    (cosim.sumo_sim.context_columns), lists or numpy arrays elsewhere. Per-vehicle loops take
    `columns()`, lists of Python floats (the lists themselves when they are lists: a float from
    a list is cheaper to work with than a numpy scalar, and numpy scalars must not reach the run
    files); vectorised code takes `arrays()`; each is made once per snapshot.
    """

    t: float
    ids: tuple[str, ...]
    x: Sequence[float]
    y: Sequence[float]
    vx: Sequence[float]
    psi: Sequence[float]
    length: Sequence[float]
    width: Sequence[float]
    ax: Sequence[float] | None = None
    _lists: tuple | None = field(default=None, repr=False, compare=False)
    _arrays: tuple | None = field(default=None, repr=False, compare=False)

    @staticmethod
    def empty(t: float = 0.0) -> TrafficSnapshot:
        return TrafficSnapshot(t, (), [], [], [], [], [], [], [])

    def __len__(self) -> int:
        return len(self.ids)

    def columns(self) -> tuple[list[float], ...]:
        """(x, y, vx, psi, length, width, ax) as lists of Python floats (ax None if not
        measured), made on the first call."""
        if self._lists is None:
            self._lists = tuple(None if c is None else c if type(c) is list
                                else c.tolist() if isinstance(c, np.ndarray)
                                else [float(v) for v in c]
                                for c in (self.x, self.y, self.vx, self.psi, self.length,
                                          self.width, self.ax))
        return self._lists

    def arrays(self) -> tuple[np.ndarray, ...]:
        """(x, y, vx, psi, length, width) as float64 arrays, made on the first call."""
        if self._arrays is None:
            self._arrays = tuple(np.asarray(c, dtype=float) for c in
                                 (self.x, self.y, self.vx, self.psi, self.length, self.width))
        return self._arrays


@dataclass(slots=True)
class Trajectory:
    """A reference trajectory on absolute simulation time (strictly increasing t)."""

    t: np.ndarray      # s
    x: np.ndarray      # m
    y: np.ndarray      # m
    vx: np.ndarray     # m/s, inertial dX/dt
    vy: np.ndarray     # m/s, inertial dY/dt
    ax: np.ndarray     # m/s^2

    def at(self, t: float) -> tuple[float, float, float, float]:
        """(x, y, vx, vy) interpolated at time t (held at the ends)."""
        return (
            float(np.interp(t, self.t, self.x)),
            float(np.interp(t, self.t, self.y)),
            float(np.interp(t, self.t, self.vx)),
            float(np.interp(t, self.t, self.vy)),
        )

    @property
    def t_end(self) -> float:
        return float(self.t[-1])


@dataclass(slots=True)
class PlanResult:
    """One planner call: a row of plans.csv, and the trajectory if one was accepted.

    status: "solved", "kept_previous", "abort", "emergency" (accepted) or "infeasible", "skipped",
    "no_leader", "error" (not accepted). code: the reason code of a call that gave no new
    overtaking plan (docs/planner.md "Reason codes"), "" for a solved call.
    """

    t: float
    status: str
    accepted: bool
    solve_ms: float
    iterations: int
    reason: str = ""                    # human-readable detail
    code: str = ""
    trajectory: Trajectory | None = None
    order: str = ""                     # order of the accepted plan, e.g. "L1/O0/A0"
    trigger: str = "periodic"           # why the planner was called (periodic or an event)
    drop_previous: bool = False         # the tracked reference no longer verifies: drop it
    prediction: Any = None              # ego.prediction.Prediction the plan was verified against
    corridor: dict | None = None        # corridor of the accepted order (plots)
    solver_calls: int = 0
    candidates: int = 0
    timings: dict = field(default_factory=dict)   # ms per planner stage (diagnostics)


@dataclass(slots=True)
class Command:
    """What the driving stack asks of the vehicle at one step, plus what it logs."""

    accel: float         # m/s^2, longitudinal acceleration command (Acc of report eq. 13)
    steer: float         # rad, front wheel steering angle delta
    mode: str            # "cruise" | "follow" | "overtake"
    y_ref: float         # m, lateral reference at this step
    gamma_ref: float     # rad, course-angle reference
