"""trace.csv written as the run goes (cosim/csv_log.py): one row per step, the ego's state at
the CoG, its driver's command and references, and its mode (docs/formats.md "trace.csv")."""
from __future__ import annotations

from pathlib import Path

from ego.types import Command, EgoState

from .csv_log import CsvLog

COLUMNS = ("t", "x", "y", "psi", "vx", "vy", "yaw_rate", "accel_cmd", "steer_cmd", "beta",
           "gamma", "gamma_ref", "y_ref", "mode")


class TraceLog(CsvLog):
    def __init__(self, path: Path):
        super().__init__(path, COLUMNS)

    def add(self, t: float, state: EgoState, cmd: Command, beta: float) -> None:
        """The row of one step; `beta` is the side slip at the CoG, the course angle psi + beta."""
        row = (t, state.x, state.y, state.psi, state.vx, state.vy, state.yaw_rate, cmd.accel,
               cmd.steer, beta, state.psi + beta, cmd.gamma_ref, cmd.y_ref)
        total = sum(row)                # NaN if any field is NaN (or two infinities cancel)
        if total == total:
            self.writerow(row + (cmd.mode,))
        else:
            self.writerow_with_nan(row + (cmd.mode,))
