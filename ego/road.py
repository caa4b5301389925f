"""The road's geometry, the one description of it every layer shares.

Kept apart from ego/types.py, with no numpy: reading and checking a scenario file (`cosim
validate`) needs the road but none of the arrays of a step (docs/cosim.md "Batch engine and
start-up").
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class RoadGeometry:
    """The road, the one type of it: a scenario's `road:` block becomes one
    (cosim.scenario.Road.geometry), the ego stack and the network builder (sumo_net) take it."""

    layout: str            # "two_way" | "one_way"
    length: float          # m
    lane_width: float      # m
    speed_limit: float     # m/s

    @property
    def ego_lane_y(self) -> float:
        return -0.5 * self.lane_width

    @property
    def left_lane_y(self) -> float:
        return 0.5 * self.lane_width
