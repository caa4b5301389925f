"""A batch split into shards, one per job of a cluster's job array, and the shards merged back
into one batch directory (docs/formats.md "Shards").

Shard K of N (`cosim batch FILE --shard K/N`) runs the points whose index j has j mod N = K - 1,
a point being one run, or the `pair_size` consecutive runs of a paired design (which stay
together, so that a shard's paired table is whole): interleaved, so that every shard spreads
over the whole design (a Latin hypercube, a grid's rows) and the shards take about as long as
each other. Every run keeps the seed, values and scenario it has in the whole batch (the design
is drawn for the whole batch, then shared out), so the merged table is the table of the batch
run in one piece.

`cosim merge OUT DIR...` checks that the directories hold shards of one batch (the same
fingerprint), takes the union of their journals and writes OUT as the batch directory of the
whole batch, tables and batch.json included; runs that no shard finished are missing, and
`cosim batch FILE --out OUT --resume` runs them.
"""
from __future__ import annotations

import contextlib
import functools
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import outdir
from ..errors import InputError
from ..outputs import atomic_write_text, copy_file
from .batch_dir import BATCH_FILES, META, now, write_meta
from .journal import JOURNAL, journal_line, read_journal
from .plan import SCENARIO_DIR, scenario_file, scenario_files


@dataclass(frozen=True)
class Shard:
    k: int          # 1..n
    n: int

    def __str__(self) -> str:
        return f"{self.k}/{self.n}"

    def owns(self, run: int, block: int = 1) -> bool:
        """Whether run `run` is this shard's; `block`: the runs of one point (pair_size)."""
        return (run // block) % self.n == self.k - 1

    def size(self, runs: int, block: int = 1) -> int:
        """How many of a batch's `runs` runs are this shard's."""
        return sum(1 for i in range(runs) if self.owns(i, block))


def keep_of(shard: Shard | None, block: int) -> Callable[[int], bool] | None:
    """plan_runs' `keep` for a shard's runs (None: every run); `block`: the batch's pair_size."""
    return None if shard is None else functools.partial(shard.owns, block=block)


def parse_shard(text: str | None) -> Shard | None:
    """--shard K/N (1 <= K <= N) as a Shard; None without the option."""
    if text is None:
        return None
    k, sep, n = str(text).partition("/")
    try:
        shard = Shard(int(k), int(n))
    except ValueError:
        shard = None
    if not sep or shard is None or not 1 <= shard.k <= shard.n:
        raise InputError(f"--shard: must be K/N with 1 <= K <= N, e.g. --shard 3/10 (got {text!r}); "
                         f"with a job array numbered from 0, give $((SLURM_ARRAY_TASK_ID + 1))/N")
    return shard


def _meta_of(d: Path) -> dict:
    if not d.is_dir():
        raise InputError(f"{d}: not a directory")
    try:
        return json.loads((d / META).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{d}: not a batch directory (no {META})") from None
    except (OSError, ValueError) as e:
        raise InputError(f"{d / META}: unreadable: {e}") from None


def _comparable(row: dict) -> dict:
    from .tables import TIMING_COLUMNS
    return {k: v for k, v in row.items() if k not in TIMING_COLUMNS}


def merge_shards(out: Path, dirs: list[Path], force: bool = False) -> tuple[dict, Any]:
    """Merge the batch directories `dirs` (shards of one batch, or any parts of it) into `out`;
    returns its batch.json and its summary table (a DataFrame). Refused, naming the directory,
    if one holds another batch or a run that two directories finished with different results,
    or if a batch is still writing into one (each is locked while it is read). A directory
    given twice is read once."""
    out = Path(out)
    dirs = list({Path(d).resolve(): Path(d) for d in dirs}.values())
    if not dirs:
        raise InputError("cosim merge: give the batch directories to merge")
    metas = [_meta_of(d) for d in dirs]
    first, fp = dirs[0], metas[0].get("fingerprint")
    for d, meta in zip(dirs[1:], metas[1:], strict=True):
        if meta.get("fingerprint") != fp:
            raise InputError(f"{d}: holds a different batch from {first} (batch file or base "
                             f"scenario differ): only shards of one batch can be merged")
    if any(d.resolve() == out.resolve() for d in dirs):
        raise InputError(f"{out}: is one of the directories to merge; choose another output directory")
    runs = metas[0].get("runs")
    if not isinstance(runs, int) or runs < 0:
        raise InputError(f"{first / META}: runs: must be the number of runs of the batch (got {runs!r})")
    rows: dict[int, dict] = {}
    source: dict[int, Path] = {}
    found: list[int] = []                # the runs each directory's journal holds
    with contextlib.ExitStack() as held:
        for d in dirs:                   # a shard still running is refused, naming its process
            _hold(d, held)
        for d in dirs:
            journal = read_journal(d, runs)
            found.append(len(journal))
            for i, row in journal.items():
                if i in rows and _comparable(rows[i]) != _comparable(row):
                    raise InputError(f"{d}: run {i} differs from the same run in {source[i]} (same "
                                     f"batch, other results: was one of them made by another version?)")
                if i not in rows:
                    rows[i], source[i] = row, d
    meta = _merged_meta(metas, dirs, found, rows, runs)
    with outdir.locked(out):
        outdir.prepare(out, [*BATCH_FILES, *scenario_files(runs)], force,
                       hint="; cosim merge writes a new batch directory")
        (out / SCENARIO_DIR).mkdir(exist_ok=True)
        for i, d in sorted(source.items()):
            src = scenario_file(d, i)
            if src.is_file():
                copy_file(src, scenario_file(out, i))
        atomic_write_text(out / JOURNAL, "".join(journal_line(rows[i]) + "\n" for i in sorted(rows)))
        summary = write_tables(out, rows, meta)
        write_meta(out, meta)
    return meta, summary


def _hold(d: Path, held: contextlib.ExitStack) -> None:
    """Hold directory d's lock while it is read; a directory that cannot be written (archived,
    read-only) has no batch writing into it and is read without."""
    try:
        held.enter_context(outdir.locked(d))
    except InputError:
        if os.access(d, os.W_OK):
            raise


def _merged_meta(metas: list[dict], dirs: list[Path], found: list[int], rows: dict[int, dict],
                 runs: int) -> dict:
    """batch.json of the merged batch: the first directory's, without its shard, with every
    directory's sessions (each naming its shard and directory), the directories merged, and the
    status of the union: complete if it holds every run, else interrupted (--resume runs the
    rest)."""
    meta = {**metas[0], "shard": None, "shard_runs": runs}
    sessions = [{**s, "shard": m.get("shard"), "directory": str(d)}
                for d, m in zip(dirs, metas, strict=True) for s in m.get("sessions", [])]
    starts = [m["start_time"] for m in metas if m.get("start_time")]
    ends = [m["end_time"] for m in metas if m.get("end_time")]
    meta.update(
        sessions=sorted(sessions, key=lambda s: str(s.get("start_time"))),
        start_time=min(starts, default=None),
        end_time=max(ends, default=None),
        status="complete" if len(rows) == runs else "interrupted",
        runs_done=len(rows),
        errors=sum(1 for r in rows.values() if r.get("outcome") == "error"),
        merged_from=[{"directory": str(d), "shard": m.get("shard"), "runs_done": n}
                     for d, m, n in zip(dirs, metas, found, strict=True)],
        merged_at=now())
    return meta


def write_tables(out: Path, rows: dict[int, dict], meta: dict) -> Any:
    """runs, summary, comparison and paired tables of a merged batch, as the batch writes them;
    returns the summary."""
    from .paired import paired_of_batch
    from .tables import COMPARE_COLUMN, in_variant_order, runs_table, summarise, write_paired, write_runs, write_summary

    table = runs_table(rows.values(), meta.get("varied", []))
    pair_by = list(meta.get("pair_by") or [])
    summary = summarise(in_variant_order(table, meta.get("variants")), meta.get("group_by") or [])
    write_runs(table, out)
    write_summary(summary, out, pair_by[0] if len(pair_by) == 1 else COMPARE_COLUMN)
    write_paired(paired_of_batch(table, meta), out)
    return summary
