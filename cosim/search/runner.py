"""Running a search (docs/formats.md "Search results"): the engine, the locked output
directory, generation after generation of trials asked from the study, run on the engine and
told back, and at the end the tables, the worst runs, the figures and search.json.

A generation is `generation_size` trials (the number of workers): asked together, run
together, told in trial order once all have finished, so that the history each trial is
asked from, and with it every trial, depends only on the seed and the generation size, not on
which run finishes first (docs/cosim.md "Determinism"). Nothing is lost: each finished run is
journalled (trials.jsonl) as it arrives, every ask and tell is in the study's journal, and
`resume=True` runs the trials asked but not finished, tells those finished but not told, and
goes on: the same trials as a search that was never interrupted.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from .. import outdir, stop_signals
from ..batch.batch_dir import note_code_change
from ..batch.dask_engine import DaskEngine
from ..batch.engine import DEFAULT_RUN_TIMEOUT, Engine, RunFn, make_engine
from ..batch.plan import SCENARIO_DIR, RunPlan, plan_run
from ..batch.rows import RowBook
from . import objective, search_dir
from . import study as st
from .results import ranks, write_tables
from .search_file import Search, load_search
from .unit_space import values_of


@dataclass
class SearchResult:
    out_dir: Path
    table: Any                        # pandas DataFrame: one row per trial
    summary: Any                      # pandas DataFrame: per group, as a batch's
    worst: Any                        # pandas DataFrame: the worst runs, worst first
    total: int
    done: int
    interrupted: bool = False
    ran: int = 0
    meta: dict = field(default_factory=dict)


def run_search(search: Search | str | Path, out_dir: str | Path | None = None, *,
               workers: int | None = None, scheduler: Any = None, resume: bool = False,
               force: bool = False, run_timeout: float | None = DEFAULT_RUN_TIMEOUT,
               run_fn: RunFn | None = None, parse: Callable[[dict, str], Any] | None = None,
               progress: bool | None = None, start_method: str | None = None,
               stop_after: int | None = None, plots: bool = True,
               figure_format: str = "png") -> SearchResult:
    """Run a search (a Search or a search file path) into `out_dir`.

    As cosim/batch/runner.py `run_batch`: `run_fn` defaults to the real closed-loop run,
    `scheduler` runs on Dask, else `workers` local processes; `stop_after` (tests) stops after
    that many runs finished in this call, as an interruption would; Ctrl-C keeps every
    finished run (interrupted=True). `plots`: write the figures, in `figure_format` (png, pdf,
    svg)."""
    if not isinstance(search, Search):
        search = load_search(search)
    out = Path(out_dir) if out_dir is not None else Path("runs") / search.path.stem
    engine = make_engine(scheduler, workers, run_fn, run_timeout, start_method)
    engine.open()
    try:
        with outdir.locked(out):
            search_dir.prepare_dir(out, search, resume, force)
            return _Session(search, out, engine, resume, run_timeout, parse,
                            figure_format if plots else None).run(progress, stop_after)
    finally:
        engine.close()


def generation_size(engine: Engine, previous: dict) -> int:
    """Trials asked together: that of the search being resumed, else the engine's workers."""
    if previous.get("generation_size"):
        return int(previous["generation_size"])
    if isinstance(engine, DaskEngine):
        try:
            return max(1, sum(engine.client.nthreads().values()))
        except Exception:   # noqa: BLE001
            return 1
    return max(1, int(getattr(engine, "workers", 1)))


class _Session:
    """One `cosim search` invocation on its directory."""

    def __init__(self, search: Search, out: Path, engine: Engine, resume: bool,
                 run_timeout: float | None, parse: Any, plots: str | None):
        self.search, self.out, self.engine = search, out, engine
        self.figure_format = plots          # the figures' format, None for no figures
        if parse is None:
            from ..scenario import parse_scenario
            parse = parse_scenario
        self.parse = parse
        previous = search_dir.read_meta(out) if resume else {}
        note_code_change(out, previous)
        self.size = generation_size(engine, previous)
        self.meta = search_dir.start(search, engine.describe(), run_timeout, self.size, previous)
        search_dir.write(out, self.meta)
        (out / SCENARIO_DIR).mkdir(exist_ok=True)
        self.study = st.open_study(out, resume)
        self.book = RowBook(out, search_dir.TRIALS, "trials", search.runs, list(search.batch.vary),
                            str(search.batch.base.get("name", "")), resume,
                            label=search.batch.name, columns=self._columns)

    def _columns(self, df: pd.DataFrame) -> pd.DataFrame:
        return pd.DataFrame({"generation": df["run"] // self.size,
                             "rank": ranks(df, self.search.objective, self.search.sign)})

    def plan(self, number: int) -> RunPlan:
        u = st.trial_units(self.search, self.study, number)
        vals = values_of(self.search.batch.vary, u)
        what = (f"run {number} of search {self.search.path} (seed {self.search.seed}, "
                f"{self.search.sampler}, generation {number // self.size})")
        return plan_run(self.search.batch, number, vals, self.out, self.parse, True, what)

    def generation(self, g: int, left: int | None) -> int:
        """Ask, run and tell generation `g`; the runs it finished. `left`: runs this session may
        still finish (tests), None for all."""
        numbers = range(g * self.size, min((g + 1) * self.size, self.search.runs))
        with stop_signals.held():
            plans = [self.plan(n) for n in numbers]
        todo = self.book.add(plans)
        if left is not None:
            todo = todo[:max(0, left)]
        self.engine.run(todo, self.book.on_result)
        self.book.write_table(every=True)
        if any(n not in self.book.rows for n in numbers):
            return len(todo)            # stopped short: told once the rest has run
        with stop_signals.held():
            for n in numbers:
                value = objective.told_value(self.book.rows[n], self.search.objective, self.search.missing,
                                             self.search.sign)
                st.tell(self.study, n, value)
        return len(todo)

    def run(self, progress: bool | None, stop_after: int | None) -> SearchResult:
        self.book.show_progress(progress)
        interrupted = failed = False
        left = stop_after
        try:
            for g in range(-(-self.search.runs // self.size)):
                done = self.generation(g, left)
                if left is not None:
                    left -= done
                    if left <= 0 and len(self.book.rows) < self.search.runs:
                        break
        except KeyboardInterrupt:
            interrupted = True
        except BaseException:
            failed = True
            raise
        finally:
            result = self._finish(interrupted, failed)
        return result

    def _finish(self, interrupted: bool, failed: bool) -> SearchResult:
        """The tables, the worst runs, the figures and the final search.json; after a failure
        a storage error here is not raised (the first error is the one to report)."""
        self.book.close()
        table = self.book.table()
        summary = worst = None
        imp: dict[str, float] = {}
        try:
            self.book.write_table()
            summary, worst = write_tables(self.out, self.search, table)
            imp = st.importances(self.study, list(self.search.batch.vary))
            if self.figure_format is not None and len(table):
                from .plots import make_plots
                make_plots(self.out, self.search, table, imp, self.figure_format)
        except OSError:
            if not failed:
                raise
        done = len(table)
        interrupted = interrupted or done < self.search.runs
        status = "failed" if failed else "interrupted" if interrupted else "complete"
        errors = int((table["outcome"] == "error").sum()) if done else 0
        best = worst.iloc[0].to_dict() if worst is not None and len(worst) else None
        search_dir.finish(self.meta, status, done, errors, {"importance": imp, "worst": best})
        try:
            search_dir.write(self.out, self.meta)
        except OSError:
            if not failed:
                raise
        return SearchResult(self.out, table, summary, worst, self.search.runs, done,
                            interrupted, self.book.ran, self.meta)
