"""Running a batch: the engine, the locked output directory, the planned runs, the rows as they
finish, and at the end the tables and batch.json (docs/formats.md "Batch results").

Nothing is lost: each finished run is journalled as it arrives (rows.py), the runs table is
rewritten every few seconds and at the end, Ctrl-C keeps every finished run, and `resume=True`
runs only the runs missing from the journal. The final table is sorted by run index, so
resumed and uninterrupted batches, any number of workers and either engine give the same table.
"""
from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import outdir
from .batch_dir import end_meta, note_code_change, prepare_dir, read_meta, start_meta, write_meta
from .batch_file import Batch, load_batch
from .engine import DEFAULT_RUN_TIMEOUT, Engine, RunFn, make_engine, preload
from .plan import plan_runs
from .rows import Rows
from .shards import Shard, keep_of

# what the tables at the end need (pandas, pyarrow, scipy.special: over a second to import),
# imported by a thread of the batch's own process while its workers run (start_imports)
TABLE_MODULES = ("cosim.batch.tables", "cosim.batch.paired", "cosim.batch.table_format", "pyarrow",
                 "scipy.special")


@dataclass
class BatchResult:
    out_dir: Path
    table: Any                       # pandas DataFrame, the runs table
    summary: Any                     # pandas DataFrame, per group
    total: int
    done: int
    interrupted: bool = False
    ran: int = 0                     # runs executed in this call
    meta: dict = field(default_factory=dict)


def run_batch(batch: Batch | str | Path, out_dir: str | Path | None = None, *,
              workers: int | None = None, scheduler: Any = None, resume: bool = False,
              force: bool = False, run_timeout: float | None = DEFAULT_RUN_TIMEOUT,
              run_fn: RunFn | None = None, parse: Callable[[dict, str], Any] | None = None,
              progress: bool | None = None, start_method: str | None = None,
              stop_after: int | None = None, shard: Shard | None = None) -> BatchResult:
    """Run a batch (a Batch or a batch file path) into `out_dir` and write its tables.

    `run_fn(data, source) -> summary` defaults to the real closed-loop run; `parse` to
    cosim.scenario.parse_scenario. `scheduler` (an address or a dask Client) runs on Dask,
    else `workers` local processes. `stop_after` (tests) stops after that many finished runs,
    as an interruption would. Ctrl-C stops the batch keeping every finished run
    (interrupted=True). `shard` runs only that shard's runs (shards.py); `total` is then the
    shard's number of runs.
    """
    if not isinstance(batch, Batch):
        batch = load_batch(batch, parse=parse) if parse else load_batch(batch)
    out = Path(out_dir) if out_dir is not None else Path("runs") / batch.path.stem
    engine = make_engine(scheduler, workers, run_fn, run_timeout, start_method)
    engine.open()                    # an unreachable scheduler is reported before DIR is touched
    try:
        with outdir.locked(out):     # a second batch into `out` is refused while this one runs
            prepare_dir(out, batch, resume, force, shard)
            return _run(batch, out, engine, resume, run_timeout, parse, progress, stop_after, shard)
    finally:
        engine.close()


def _run(batch: Batch, out: Path, engine: Engine, resume: bool, run_timeout: float | None,
         parse: Any, progress: bool | None, stop_after: int | None, shard: Shard | None) -> BatchResult:
    previous = read_meta(out) if resume else {}
    note_code_change(out, previous)
    meta = start_meta(batch, engine.describe(), run_timeout, previous, shard)
    write_meta(out, meta)
    label = batch.name if shard is None else f"{batch.name} shard {shard}"
    rows = Rows(out, batch, plan_runs(batch, out, parse=parse, keep=keep_of(shard, batch.pair_size)), resume,
                total=meta["shard_runs"], label=label)
    todo = rows.todo(stop_after)
    rows.show_progress(progress)
    start_imports(TABLE_MODULES)
    interrupted = failed = False
    try:
        engine.run(todo, rows.on_result)
    except KeyboardInterrupt:
        interrupted = True
    except BaseException:
        failed = True
        raise
    finally:
        result = _finish(out, batch, meta, rows, interrupted, failed)
    return result


def start_imports(modules: tuple[str, ...]) -> threading.Thread:
    """Import `modules` in a daemon thread: the batch's process mostly waits for its workers, so
    the imports its tables need at the end are done meanwhile instead of after the last run. An
    import that fails here fails again, and is reported, where the module is used."""
    t = threading.Thread(target=preload, args=(modules,), name="cosim-table-imports", daemon=True)
    t.start()
    return t


def _finish(out: Path, batch: Batch, meta: dict, rows: Rows, interrupted: bool,
            failed: bool) -> BatchResult:
    """The tables and the final batch.json. After a failure (`failed`) a storage error here is
    not raised: the original error is the one to report, and the journal keeps every row that
    was recorded before it."""
    from .paired import paired_of_batch
    from .tables import COMPARE_COLUMN, in_variant_order, summarise, write_paired, write_runs, write_summary

    rows.close()
    table = rows.table()
    summary = summarise(in_variant_order(table, batch.variants), batch.group_by)
    try:
        write_runs(table, out)
        write_summary(summary, out, batch.pair_by[0] if len(batch.pair_by) == 1 else COMPARE_COLUMN)
        write_paired(paired_of_batch(table, batch), out)
    except OSError:
        if not failed:      # a storage error of its own: let it surface
            raise
    done = len(table)
    interrupted = interrupted or done < rows.total
    status = "failed" if failed else "interrupted" if interrupted else "complete"
    end_meta(meta, status, done, int((table["outcome"] == "error").sum()) if done else 0)
    try:
        write_meta(out, meta)
    except OSError:
        if not failed:
            raise
    return BatchResult(out, table, summary, rows.total, done, interrupted, rows.ran, meta)
