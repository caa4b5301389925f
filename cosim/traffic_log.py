"""traffic.csv written as the run goes (cosim/csv_log.py).

One row per step and surrounding vehicle in sensor range: t, id, x, y, speed, lane, sumo_lane
(`lane` is `left` for a footprint centre at y > 0, else `ego`; docs/formats.md "Run files").
"""
from __future__ import annotations

from collections.abc import Sequence
from itertools import repeat
from pathlib import Path

import numpy as np

from .csv_log import CsvLog

COLUMNS = ("t", "id", "x", "y", "speed", "lane", "sumo_lane")


class TrafficLog(CsvLog):
    def __init__(self, path: Path):
        super().__init__(path, COLUMNS)

    def add(self, t: float, ids: Sequence[str], xs: Sequence[float], ys: Sequence[float],
            speeds: Sequence[float], sumo_lanes: Sequence[str]) -> None:
        """The rows of one step (numpy columns are written as the Python floats they hold)."""
        xs, ys, speeds = _floats(xs), _floats(ys), _floats(speeds)
        lanes = ["left" if y > 0.0 else "ego" for y in ys]
        # the time as the writer would convert it (str), once for the step's rows
        self.writerows(zip(repeat(str(t)), ids, xs, ys, speeds, lanes, sumo_lanes))


def _floats(col: Sequence[float]) -> Sequence[float]:
    return col if type(col) is list else col.tolist() if isinstance(col, np.ndarray) else col
