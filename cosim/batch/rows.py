"""The rows of a batch, a search or a failure estimate as their runs finish: each journalled at
once (journal.py, under the book's own name), counted, shown on the progress bar, and the table
rewritten every TABLE_EVERY_S seconds (docs/formats.md "Batch results", "Search results").
`RowBook` takes the runs as they are planned (a search's generation after generation); `Rows`
is a batch's, every run planned at the start."""
from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .batch_file import Batch
from .engine import Task
from .journal import JOURNAL, Journal, journal_line, read_journal
from .plan import RunPlan
from .run_rows import error_row, result_row

TABLE_EVERY_S = 10.0


def _is_terminal(f: Any) -> bool:
    try:
        return bool(f.isatty())
    except (AttributeError, ValueError):
        return False


class RowBook:
    """{run: row} of the journal `name` in `out` (resumed: the rows already there)."""

    def __init__(self, out: Path, name: str, stem: str, total: int, varied: list[str],
                 scenario_name: str, resume: bool, label: str = "",
                 columns: Callable[[Any], Any] | None = None, runs: int | None = None):
        self.out, self.stem, self.total, self.varied = Path(out), stem, total, varied
        self.scenario_name = scenario_name
        self.columns = columns            # adds the table's own columns (a DataFrame -> DataFrame)
        # the rows already journalled, of runs 0 .. runs - 1 (default total; a shard's `total`
        # is its own runs, whose indexes go up to the whole batch's)
        limit = total if runs is None else runs
        self.rows: dict[int, dict] = read_journal(out, limit, name) if resume else {}
        self.journal = Journal(out, resume, name)
        self.plans: dict[int, RunPlan] = {}
        self.ran = 0
        self.errors = sum(1 for r in self.rows.values() if r.get("outcome") == "error")
        self.label = label
        self.bar: Any = None
        self._last_table = time.monotonic()

    def show_progress(self, progress: bool | None) -> None:
        """The progress bar on stderr (None: tqdm's bar on a terminal, else a line every 10 s
        or 5 % of the runs, progress.py; False: nothing)."""
        if progress is None and not _is_terminal(sys.stderr):
            from .progress import LineProgress
            self.bar = LineProgress(self.total, len(self.rows), self.label)
            return
        from tqdm import tqdm
        self.bar = tqdm(total=self.total, initial=len(self.rows), unit="run", desc=self.label,
                        file=sys.stderr, disable=(None if progress is None else not progress),
                        dynamic_ncols=True, smoothing=0.1)

    def add(self, plans: list[RunPlan]) -> list[Task]:
        """Take these runs; the tasks of those not yet done (an invalid scenario is an error
        row at once)."""
        todo = []
        for p in plans:
            self.plans[p.run] = p
            if p.run in self.rows:
                continue
            if p.error:
                self.record(error_row(p.run, p.seed, p.values, p.error, self.scenario_name))
            else:
                todo.append((p.run, p.data, p.source))
        return todo

    def record(self, row: dict) -> None:
        line = journal_line(row)
        self.rows[row["run"]] = json.loads(line)    # as a resumed search reads it back
        self.journal.append(line)
        self.ran += 1
        self.errors += row.get("outcome") == "error"
        if self.bar is not None:
            self.bar.update(1)
            if self.errors:
                self.bar.set_postfix(errors=self.errors, refresh=False)

    def on_result(self, index: int, status: str, payload: Any) -> None:
        """An engine's report of one run (cosim/batch/engine.py OnResult)."""
        p = self.plans[index]
        if status == "ok":
            self.record(result_row(index, p.seed, p.values, payload))
        else:
            self.record(error_row(index, p.seed, p.values, str(payload), self.scenario_name))

    def table(self) -> Any:
        """The table of every row so far, with the book's own columns before `error`."""
        from .tables import runs_table  # pandas: here, not at the batch's start

        df = runs_table(self.rows.values(), self.varied)
        if self.columns is not None:
            extra = self.columns(df)
            for c in extra.columns:
                df.insert(len(df.columns) - 1, c, extra[c].to_numpy())
        return df

    def write_table(self, every: bool = False) -> None:
        """Rewrite STEM.parquet and STEM.csv (with `every`: only TABLE_EVERY_S after the last)."""
        if every and time.monotonic() - self._last_table < TABLE_EVERY_S:
            return
        from .tables import write_runs

        write_runs(self.table(), self.out, self.stem)
        self._last_table = time.monotonic()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        self.journal.close()


class Rows(RowBook):
    """A batch's rows: every run is planned at the start (those a resumed batch finds in its
    journal are kept); the runs table is rewritten as rows arrive."""

    def __init__(self, out: Path, batch: Batch, plans: list[RunPlan], resume: bool,
                 total: int | None = None, label: str | None = None):
        """`total`: the runs of this directory (a shard's, default the batch's)."""
        name = str(batch.base.get("name", "")) if isinstance(batch.base, dict) else ""
        super().__init__(out, JOURNAL, "runs", batch.runs if total is None else total, list(batch.vary),
                         name, resume, label=batch.name if label is None else label, runs=batch.runs)
        self._planned = plans

    def todo(self, stop_after: int | None) -> list[Task]:
        """The tasks of the runs not yet in the table (an invalid scenario is an error row at
        once). `stop_after` keeps only that many (tests)."""
        todo = self.add(self._planned)
        return todo if stop_after is None else todo[:max(0, stop_after)]

    def record(self, row: dict) -> None:
        super().record(row)
        self.write_table(every=True)
