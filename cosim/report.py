"""`cosim report DIR [--by PATH ...] [--format markdown|csv|latex] [--plot]`: the summary tables
of an existing batch directory, regrouped as asked, without rerunning anything."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

from .errors import InputError
from .keys import SUMMARY_KEYS
from .tables import FORMATS, read_runs, runs_table, side_by_side, summarise


def load_batch_dir(d: Path) -> tuple[pd.DataFrame, dict]:
    """(runs table, batch.json) of a batch directory. The journal runs.jsonl is the truth: the
    tables are rewritten from it only every few seconds, so after a hard kill they hold fewer
    runs; they are read only when there is no journal."""
    d = Path(d)
    if not d.is_dir():
        raise InputError(f"{d}: not a directory")
    meta: dict = {}
    if (d / "batch.json").is_file():
        try:
            meta = json.loads((d / "batch.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            raise InputError(f"{d / 'batch.json'}: unreadable: {e}") from None
    from .batch import read_journal

    try:
        rows = read_journal(d, meta.get("runs"))
    except OSError as e:
        raise InputError(f"{d / 'runs.jsonl'}: cannot read the journal ({e.strerror or e})") from None
    if rows:
        return runs_table(rows.values(), meta.get("varied", [])), meta
    try:
        df = read_runs(d)
    except FileNotFoundError:
        raise InputError(f"{d}: not a batch directory (no runs.jsonl, runs.parquet or runs.csv)") from None
    except Exception as e:   # noqa: BLE001 - a damaged table is bad input
        raise InputError(f"{d}: cannot read the runs table: {e}") from None
    return df, meta


def varied_columns(df: pd.DataFrame, meta: dict) -> list[str]:
    if meta.get("varied"):
        return [c for c in meta["varied"] if c in df.columns]
    cols = list(df.columns)
    end = cols.index("scenario") if "scenario" in cols else len(cols)
    return [c for c in cols[2:end] if c not in SUMMARY_KEYS]


def report(d: Path, by: list[str] | None = None) -> pd.DataFrame:
    """The summary of batch directory `d` grouped by `by` (default: the batch file's group_by)."""
    df, meta = load_batch_dir(d)
    by = list(meta.get("group_by", [])) if by is None else list(by)
    bad = [b for b in by if b not in df.columns]
    if bad:
        varied = varied_columns(df, meta)
        raise InputError([f"--by {b}: not a column of the runs table of {d}"
                          + (f" (varied paths: {', '.join(varied)})" if varied else "") for b in bad])
    return summarise(df, by)


def report_command(args) -> int:
    d = Path(args.dir)
    fmt = getattr(args, "format", None) or "markdown"
    if fmt not in FORMATS:
        raise InputError(f"--format: must be one of {', '.join(FORMATS)} (got {fmt!r})")
    by = getattr(args, "by", None)
    summary = report(d, by)
    sys.stdout.write(FORMATS[fmt](summary))
    comparison = side_by_side(summary)
    if comparison is not None:      # grouped by ego.driver: the drivers side by side
        sys.stdout.write("\n" + FORMATS[fmt](comparison))
    if getattr(args, "plot", False):
        from . import outdir
        from .batch_plots import make_plots
        df, meta = load_batch_dir(d)
        with outdir.locked(d):         # not while a batch writes there
            files = make_plots(df, varied_columns(df, meta), d / "plots")
            outdir.Manifest(d).record(f.relative_to(d).as_posix() for f in files)
        for f in files:
            print(f"wrote {f}", file=sys.stderr)
    return 0
