"""traffic.csv written as the run goes, so that a long run keeps none of it in memory.

One row per step and surrounding vehicle in sensor range: t, id, x, y, speed, lane, sumo_lane
(`lane` is `left` for a footprint centre at y > 0, else `ego`). The bytes are those pandas'
to_csv gave for the same rows: each float as Python's shortest round-trip repr, strings as they
are (minimal quoting), '\n' line ends. The rows go to a temporary file beside traffic.csv that
`commit()` renames into place; a log dropped without commit (the run failed or was
interrupted) removes its temporary file, so no partial traffic.csv is ever left.
"""
from __future__ import annotations

import csv
import os
import weakref
from itertools import repeat
from pathlib import Path
from typing import IO, Sequence

from .outputs import temp_beside

COLUMNS = ("t", "id", "x", "y", "speed", "lane", "sumo_lane")


def _drop(file: IO, tmp: Path) -> None:
    file.close()
    tmp.unlink(missing_ok=True)


class TrafficLog:
    def __init__(self, path: Path):
        self.path = Path(path)
        self._tmp = temp_beside(self.path)
        self._file = open(self._tmp, "w", encoding="utf-8", newline="", buffering=1 << 20)
        self._drop = weakref.finalize(self, _drop, self._file, self._tmp)
        self._rows = csv.writer(self._file, lineterminator="\n")
        self._rows.writerow(COLUMNS)

    def add(self, t: float, ids: Sequence[str], xs: Sequence[float], ys: Sequence[float],
            speeds: Sequence[float], sumo_lanes: Sequence[str]) -> None:
        """The rows of one step."""
        lanes = ["left" if y > 0.0 else "ego" for y in ys]
        self._rows.writerows(zip(repeat(t), ids, xs, ys, speeds, lanes, sumo_lanes))

    def commit(self) -> None:
        """Flush to disk and rename into place."""
        self._drop.detach()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        os.replace(self._tmp, self.path)
