"""plans_detail.parquet: the trajectory and the corridor of every accepted planner call, what the
plan and corridor figures need (docs/formats.md "plans_detail.parquet"). Written only when
asked (`cosim run --plot`, `--animate` or `--plans-detail`), so batch runs stay lean; streamed
as the run goes, a row group every few calls, into a temporary file renamed into place at the
end like every run file, so a run keeps no plan in memory. `read_plans_detail` gives the rows
back to `cosim plot`.
"""
from __future__ import annotations

import contextlib
import os
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ego.types import PlanResult

from .outputs import temp_beside
from .run_options import PLANS_DETAIL  # noqa: F401 - the file's name, re-exported

_LISTS = ("traj_t", "traj_x", "traj_y", "traj_vx", "traj_vy", "traj_ax",
          "corridor_x", "corridor_ymin", "corridor_ymax", "corridor_yref")
SCHEMA = pa.schema([("t", pa.float64()), ("status", pa.string()), ("trigger", pa.string()),
                    ("order", pa.string())] + [(c, pa.list_(pa.float64())) for c in _LISTS])
ROW_GROUP = 32          # calls buffered before a row group is written


@dataclass(frozen=True)
class PlannedPath:
    """One accepted plan as the figures draw it: its trajectory on absolute time and, for a
    solved plan, the corridor of its order in the road frame (ego lane centre y = -w/2)."""

    t: float                    # s, time of the call
    status: str
    order: str
    traj: dict[str, np.ndarray]          # t, x, y, vx, vy, ax
    corridor: dict[str, np.ndarray]      # x, ymin, ymax, yref (empty arrays: none)


def _close(writer_box: list, tmp: Path) -> None:
    if writer_box and writer_box[0] is not None:
        with contextlib.suppress(OSError):     # a full disk fails the last write: dropped anyway
            writer_box[0].close()
    tmp.unlink(missing_ok=True)


class PlanDetailLog:
    def __init__(self, path: Path):
        self.path = Path(path)
        self._tmp = temp_beside(self.path)
        self._box = [pq.ParquetWriter(self._tmp, SCHEMA)]
        self._drop = weakref.finalize(self, _close, self._box, self._tmp)
        self._rows: dict[str, list] = {name: [] for name in SCHEMA.names}

    def add(self, p: PlanResult) -> None:
        """An accepted call with its trajectory (calls without one are not drawn)."""
        tr, cor = p.trajectory, p.corridor or {}
        if tr is None:
            return
        row = {"t": float(p.t), "status": p.status, "trigger": p.trigger, "order": p.order}
        for name, arr in (("t", tr.t), ("x", tr.x), ("y", tr.y), ("vx", tr.vx), ("vy", tr.vy),
                          ("ax", tr.ax)):
            row[f"traj_{name}"] = np.asarray(arr, dtype=float)
        for name in ("x", "ymin", "ymax", "yref"):
            row[f"corridor_{name}"] = np.asarray(cor.get(name, ()), dtype=float)
        for k, v in row.items():
            self._rows[k].append(v)
        if len(self._rows["t"]) >= ROW_GROUP:
            self._flush()

    def _flush(self) -> None:
        if self._rows["t"]:
            self._box[0].write_table(pa.table(self._rows, schema=SCHEMA))
            self._rows = {name: [] for name in SCHEMA.names}

    def drop(self) -> None:
        """Close and remove the temporary file (the run's files cannot be kept)."""
        self._drop()

    def commit(self) -> None:
        self._flush()
        self._box[0].close()
        with open(self._tmp, "rb+") as f:
            os.fsync(f.fileno())
        self._tmp.replace(self.path)
        self._drop.detach()


def read_plans_detail(path: Path) -> list[PlannedPath]:
    """The rows of a plans_detail.parquet, in call order."""
    table = pq.read_table(path, schema=SCHEMA).to_pydict()
    out = []
    for i, t in enumerate(table["t"]):
        arr = {c: np.asarray(table[c][i], dtype=float) for c in _LISTS}
        traj = {k[5:]: v for k, v in arr.items() if k.startswith("traj_")}
        cor = {k[9:]: v for k, v in arr.items() if k.startswith("corridor_")}
        out.append(PlannedPath(t, table["status"][i], table["order"][i], traj, cor))
    return out
