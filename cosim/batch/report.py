"""`cosim report DIR [--by PATH ...] [--bins N] [--columns KEY,...] [--format
markdown|csv|latex|json|parquet] [--output FILE] [--plot]`: the summary tables of an existing
batch directory, regrouped as asked, without rerunning anything (docs/formats.md "cosim
report")."""
from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from ..errors import InputError, OutputError, storage_problem
from ..keys import SUMMARY_KEYS
from ..outputs import atomic_write
from .journal import read_journal
from .paired import paired_of_batch
from .tables import COMPARE_COLUMN, binned, in_variant_order, read_runs, runs_table, side_by_side, summarise

REPORT_FORMATS = ("markdown", "csv", "latex", "json", "parquet")
DEFAULT_BINS = 8        # a continuous --by without --bins: this many equal-width intervals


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


def report(d: Path, by: list[str] | None = None, bins: int | None = None,
           note=None) -> pd.DataFrame:
    """The summary of batch directory `d` grouped by `by` (default: the batch file's group_by).

    A numeric group column with more than 12 distinct values (a continuous draw) is grouped by
    `bins` equal-width intervals (default 8; 0: one group per value); `note(text)` is told so."""
    df, meta = load_batch_dir(d)
    return _report(df, meta, d, by, bins, note)


def _report(df: pd.DataFrame, meta: dict, d: Path, by: list[str] | None, bins: int | None,
            note=None) -> pd.DataFrame:
    by = list(meta.get("group_by", [])) if by is None else list(by)
    bad = [b for b in by if b not in df.columns]
    if bad:
        varied = varied_columns(df, meta)
        raise InputError([f"--by {b}: not a column of the runs table of {d}"
                          + (f" (varied paths: {', '.join(varied)})" if varied else "") for b in bad])
    if bins is not None and bins < 0:
        raise InputError(f"--bins: must be >= 0 (got {bins}; 0 = one group per value)")
    n = DEFAULT_BINS if bins is None else bins
    for b in by:
        col = binned(df[b], bins=n) if n > 0 else df[b]
        if isinstance(col.dtype, pd.CategoricalDtype) and not isinstance(df[b].dtype, pd.CategoricalDtype):
            if note is not None:
                note(f"{b}: {df[b].nunique()} distinct values, grouped into {n} equal-width "
                     f"intervals (--bins N for another number, --bins 0 for one group per value)")
            df = df.assign(**{b: col})
    return summarise(in_variant_order(df, meta.get("variants")), by, bin_continuous=False)


def _write(table: pd.DataFrame, fmt: str, columns: list[str] | None, by: list[str],
           output: Path | None, name: str) -> None:
    """One table in `fmt`: to stdout, or to `output` (parquet: required)."""
    from . import table_format as tf

    human = fmt in ("markdown", "latex")
    t = tf.select_columns(table, columns, keep=by) if (human or columns) else table
    if fmt == "parquet":
        if output is None:
            raise InputError("--format parquet: needs --output FILE (parquet is binary)")
        _save(_named(output, name), lambda p: t.to_parquet(p, index=False))
        return
    text = {"markdown": tf.markdown, "latex": tf.latex, "csv": tf.rounded_csv,
            "json": tf.records_json}[fmt](t)
    if output is None:
        sys.stdout.write(text)
    else:
        _save(_named(output, name), lambda p: p.write_text(text, encoding="utf-8"))


def _save(path: Path, write: Callable[[Path], object]) -> None:
    """`path` written atomically (a full disk leaves no half table); a failure is an OutputError."""
    try:
        atomic_write(path, write)
    except OSError as e:
        raise OutputError(f"{path}: cannot write the table: {storage_problem(e)}") from e


def _named(output: Path, name: str) -> Path:
    """`output` for the summary, `output` with `-name` before its suffix for the others."""
    output = Path(output)
    return output if name == "summary" else output.with_name(f"{output.stem}-{name}{output.suffix}")


def report_command(args) -> int:
    d = Path(args.dir)
    fmt = getattr(args, "format", None) or "markdown"
    if fmt not in REPORT_FORMATS:
        raise InputError(f"--format: must be one of {', '.join(REPORT_FORMATS)} (got {fmt!r})")
    columns = _columns(getattr(args, "columns", None))
    output = getattr(args, "output", None)
    if output is not None:
        output = Path(output)
        if output.is_dir():
            raise InputError(f"--output {output}: is a directory (give the name of a file)")
        if not output.parent.is_dir():
            raise InputError(f"--output {output}: the directory {output.parent} does not exist")
    df, meta = load_batch_dir(d)
    by = getattr(args, "by", None)
    summary = _report(df, meta, d, by, getattr(args, "bins", None),
                      note=lambda text: print(f"note: {text}", file=sys.stderr))
    groups = list(summary.columns[:list(summary.columns).index("runs")])
    _write(summary, fmt, columns, groups, output, "summary")
    pair_by = list(meta.get("pair_by") or [])
    compare = pair_by[0] if len(pair_by) == 1 else COMPARE_COLUMN
    comparison = _compared(side_by_side(summary, compare), columns, groups)
    if comparison is not None:      # grouped by ego.driver (or the paired path): side by side
        if output is None and fmt in ("markdown", "latex", "csv"):
            sys.stdout.write("\n")
        _write(comparison, fmt, None, [g for g in groups if g != compare], output, "comparison")
    paired = paired_of_batch(df, meta)
    if paired is not None:          # a paired design: point by point
        if output is None and fmt in ("markdown", "latex", "csv"):
            sys.stdout.write("\n")
        _write(paired, fmt, None, [], output, "paired")
    if getattr(args, "sensitivity", False):
        from .sensitivity import sensitivity
        table = sensitivity(df, varied_columns(df, meta), split=compare)
        if table is None:
            print(f"note: {d}: no sensitivity: it needs a numeric varied path with two values or "
                  f"more, and runs", file=sys.stderr)
        else:
            if output is None and fmt in ("markdown", "latex", "csv"):
                sys.stdout.write("\n")
            _write(table, fmt, ["all"], [], output, "sensitivity")
    if getattr(args, "plot", False):
        from .. import outdir
        from .plots import make_plots
        with outdir.locked(d):         # not while a batch writes there
            try:
                files = make_plots(df, varied_columns(df, meta), d / "plots", by=by, compare=compare,
                                   fmt=getattr(args, "figure_format", "png"))
                outdir.Manifest(d).record(f.relative_to(d).as_posix() for f in files)
            except OSError as e:
                raise OutputError(f"{d / 'plots'}: cannot write the figures: {storage_problem(e)}; "
                                  f"the tables are complete") from e
        for f in files:
            print(f"wrote {f}", file=sys.stderr)
    return 0


def _compared(comparison: pd.DataFrame | None, columns: list[str] | None,
              groups: list[str]) -> pd.DataFrame | None:
    """The comparison table (`metric[value]` columns) with the metrics --columns names, as the
    summary shows them; None if it names none of them (or there is no comparison)."""
    if comparison is None or columns is None or columns == ["all"]:
        return comparison
    chosen = [c for c in comparison.columns if c.split("[", 1)[0] in columns]
    return comparison[[g for g in groups if g in comparison.columns] + chosen] if chosen else None


def _columns(values: list[str] | None) -> list[str] | None:
    """--columns a,b --columns c -> [a, b, c]; None if not given."""
    if not values:
        return None
    return [c.strip() for v in values for c in v.split(",") if c.strip()]
