"""Every planner call of a run, recorded as it happens: a row of plans.csv (written as the run
goes, cosim/csv_log.py), the few numbers the summary needs, and, only where asked (plots,
benchmarks), the PlanResult itself; with a `detail` log (cosim/plan_detail.py) the accepted
plans' trajectories and corridors go to plans_detail.parquet as they come. A run of any length
keeps about 16 bytes per call."""
from __future__ import annotations

from array import array
from pathlib import Path
from typing import TYPE_CHECKING

from ego.types import PlanResult

from .csv_log import CsvLog

if TYPE_CHECKING:       # pyarrow is imported only by runs that write plans_detail.parquet
    from .plan_detail import PlanDetailLog

PLAN_COLUMNS = ["t", "status", "accepted", "solve_ms", "iterations", "reason", "code",
                "trigger", "order", "solver_calls"]


class PlanRecord:
    def __init__(self, path: Path | None = None, keep: bool = False,
                 detail: PlanDetailLog | None = None):
        self.log = CsvLog(path, PLAN_COLUMNS) if path is not None else None
        self.detail = detail
        self.kept: list[PlanResult] = []
        self.keep = keep
        self.solve_ms = array("d")        # ms per call, in call order
        self.failures = 0                 # calls that gave no plan
        self.event_replans = 0            # calls not on the replan period
        self._codes: dict[str, int] = {}  # reason code of the calls without plan -> count
        self._first: dict[str, int] = {}  # ... and the index of its first call

    def __call__(self, p: PlanResult) -> None:
        n = len(self.solve_ms)
        self.solve_ms.append(p.solve_ms)
        if not p.accepted:
            self.failures += 1
            if p.code:
                self._codes[p.code] = self._codes.get(p.code, 0) + 1
                self._first.setdefault(p.code, n)
        if p.trigger != "periodic":
            self.event_replans += 1
        if self.log is not None:
            self.log.writerow_with_nan((p.t, p.status, p.accepted, p.solve_ms, p.iterations,
                                        p.reason, p.code, p.trigger, p.order, p.solver_calls))
        if self.detail is not None and p.accepted and p.trajectory is not None:
            self.detail.add(p)
        if self.keep:
            self.kept.append(p)

    def __len__(self) -> int:
        return len(self.solve_ms)

    def no_overtake_reason(self) -> str | None:
        """The most frequent reason code of the calls that gave no plan (ties: the earliest),
        None without such calls (docs/planner.md "Reason codes")."""
        if not self._codes:
            return None
        return max(self._codes, key=lambda c: (self._codes[c], -self._first[c]))

    def drop(self) -> None:
        """Remove the temporary files (the run's files cannot be kept)."""
        if self.log is not None:
            self.log.drop()
        if self.detail is not None:
            self.detail.drop()

    def commit(self) -> None:
        if self.log is not None:
            self.log.commit()
        if self.detail is not None:
            self.detail.commit()
