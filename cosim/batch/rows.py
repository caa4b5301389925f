"""The rows of a batch as its runs finish: each one journalled at once (journal.py), counted,
shown on the progress bar, and the runs table rewritten every TABLE_EVERY_S seconds
(docs/formats.md "Batch results")."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from .batch_file import Batch
from .engine import Task
from .journal import Journal, journal_line, read_journal
from .plan import RunPlan
from .tables import error_row, result_row, runs_table, write_runs

TABLE_EVERY_S = 10.0


def _is_terminal(f: Any) -> bool:
    try:
        return bool(f.isatty())
    except (AttributeError, ValueError):
        return False


class Rows:
    """{run: row} of a batch directory: those a resumed batch finds in its journal, then every
    row recorded here."""

    def __init__(self, out: Path, batch: Batch, plans: list[RunPlan], resume: bool):
        self.out = out
        self.batch = batch
        self.varied = list(batch.vary)
        self.by_run = {p.run: p for p in plans}
        self.scenario_name = str(batch.base.get("name", "")) if isinstance(batch.base, dict) else ""
        self.rows: dict[int, dict] = read_journal(out, batch.runs) if resume else {}
        self.journal = Journal(out, resume)
        self.ran = 0                # rows recorded in this session
        self.errors = sum(1 for r in self.rows.values() if r.get("outcome") == "error")
        self.bar: Any = None
        self._last_table = time.monotonic()

    def todo(self, stop_after: int | None) -> list[Task]:
        """The tasks of the runs not yet in the table; a run whose scenario is invalid is
        recorded as an error row at once. `stop_after` keeps only that many (tests)."""
        todo = []
        for p in self.by_run.values():
            if p.run in self.rows:
                continue
            if p.error:
                self.record(error_row(p.run, p.seed, p.values, p.error, self.scenario_name))
            else:
                todo.append((p.run, p.data, p.source))
        if stop_after is not None:
            todo = todo[:max(0, stop_after)]
        return todo

    def show_progress(self, progress: bool | None) -> None:
        """The progress bar on stderr (None: tqdm's bar on a terminal, else a line every 10 s
        or 5 % of the runs, progress.py; False: nothing)."""
        if progress is None and not _is_terminal(sys.stderr):
            from .progress import LineProgress
            self.bar = LineProgress(self.batch.runs, len(self.rows), self.batch.name)
            return
        from tqdm import tqdm
        self.bar = tqdm(total=self.batch.runs, initial=len(self.rows), unit="run",
                        desc=self.batch.name, file=sys.stderr,
                        disable=(None if progress is None else not progress), dynamic_ncols=True,
                        smoothing=0.1)

    def record(self, row: dict) -> None:
        line = journal_line(row)
        self.rows[row["run"]] = json.loads(line)    # as a resumed batch reads it back: same table
        self.journal.append(line)
        self.ran += 1
        if row.get("outcome") == "error":
            self.errors += 1
        if time.monotonic() - self._last_table > TABLE_EVERY_S:
            write_runs(self.table(), self.out)
            self._last_table = time.monotonic()

    def on_result(self, index: int, status: str, payload: Any) -> None:
        """An engine's report of one run (engine.OnResult)."""
        p = self.by_run[index]
        if status == "ok":
            row = result_row(index, p.seed, p.values, payload)
        else:
            row = error_row(index, p.seed, p.values, str(payload), self.scenario_name)
        self.record(row)
        self.bar.update(1)
        if self.errors:
            self.bar.set_postfix(errors=self.errors, refresh=False)

    def table(self) -> Any:
        """The runs table of every row so far (pandas DataFrame)."""
        return runs_table(self.rows.values(), self.varied)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        self.journal.close()
