"""trace.csv written as the run goes (cosim/csv_log.py): one row per step, the ego's state at
the CoG, its driver's command and references, and its mode (docs/formats.md "trace.csv")."""
from __future__ import annotations

from pathlib import Path

from ego.types import Command, EgoState

from .csv_log import CsvLog, plain_row_format

COLUMNS = ("t", "x", "y", "psi", "vx", "vy", "yaw_rate", "accel_cmd", "steer_cmd", "beta",
           "gamma", "gamma_ref", "y_ref", "mode")

# the modes (Command.mode) that a csv writer writes as they are (no delimiter, quote, space
# or line end in them): their rows take one format (csv_log.plain_row_format)
PLAIN_MODES = frozenset(("cruise", "follow", "overtake"))
_ROW = plain_row_format(len(COLUMNS))


class TraceLog(CsvLog):
    def __init__(self, path: Path):
        super().__init__(path, COLUMNS)

    def add(self, t: float, state: EgoState, cmd: Command, beta: float) -> None:
        """The row of one step; `beta` is the side slip at the CoG, the course angle psi + beta."""
        row = (t, state.x, state.y, state.psi, state.vx, state.vy, state.yaw_rate, cmd.accel,
               cmd.steer, beta, state.psi + beta, cmd.gamma_ref, cmd.y_ref, cmd.mode)
        total = sum(row[:-1])           # NaN if any field is NaN (or two infinities cancel)
        if total != total:
            self.writerow_with_nan(row)
        elif row[-1] in PLAIN_MODES:    # nothing to quote: the writer's bytes in one format
            self.write_line(_ROW % row)
        else:
            self.writerow(row)
