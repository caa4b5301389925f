"""Batch tables: the runs table, Wilson intervals, per-group summaries, and their file formats."""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..collision_kind import KINDS as COLLISION_KINDS
from ..keys import SUMMARY_KEYS
from ..outputs import atomic_write, atomic_write_text
from .run_rows import error_row, result_row  # noqa: F401 - re-exported: the rows of the table

OUTCOMES = ("overtake", "no_overtake", "aborted", "collision", "off_road", "error")
# columns that measure the machine, not the simulation: they differ between identical runs
TIMING_COLUMNS = ("wall_time_s", "plan_ms_median", "plan_ms_max", "plan_ms_p99", "plan_ms_p99_max")
SUMMARY_COLUMNS = ("runs", "success_rate", "success_ci_low", "success_ci_high", "collision_rate",
                   "collision_rate_ci_high", "mean_time_in_left_lane_s", "min_ttc_s_p05",
                   "plan_ms_median")
Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default); (nan, nan) if n = 0."""
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, n] (got {successes} of {n})")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    lo, hi = centre - half, centre + half
    # exact at the ends (no rounding noise below 0 or above 1)
    if successes == 0:
        lo = 0.0
    if successes == n:
        hi = 1.0
    return (max(0.0, lo), min(1.0, hi))


def upper_bound(events: int, n: int, confidence: float = 0.95) -> float:
    """Exact one-sided upper confidence bound of a binomial proportion (Clopper-Pearson): what
    `events` in `n` runs can claim about the rate, e.g. 0 of 90 -> 0.0327 (docs/formats.md
    "summary.csv, summary.md"); nan if n = 0.

    The bound p solves P(X <= events | n, p) = 1 - confidence; as the binomial CDF is a
    regularised incomplete beta function, p = I^-1(events + 1, n - events; confidence), the
    `confidence` quantile of Beta(events + 1, n - events) (Clopper & Pearson 1934). scipy.special
    rather than scipy.stats.binomtest (which root-finds the same bound to ~1e-10): importing
    scipy.stats costs every batch about a second."""
    if n <= 0:
        return math.nan
    if not 0 <= events <= n:
        raise ValueError(f"events must be in [0, n] (got {events} of {n})")
    if events == n:
        return 1.0
    from scipy.special import betaincinv
    return float(betaincinv(events + 1, n - events, confidence))


# ---------------------------------------------------------------------------------- runs table

def runs_table(rows: Iterable[dict], varied: Sequence[str]) -> pd.DataFrame:
    """The runs table: one row per run sorted by `run`, columns run, seed, the varied paths,
    every summary key (then any extra ones), error."""
    rows = list(rows)
    cols = ["run", "seed", *varied, *(k for k in SUMMARY_KEYS if k != "seed")]
    extra: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols and k not in extra and k != "error":
                extra.append(k)
    cols = cols + extra + ["error"]
    df = pd.DataFrame(rows, columns=cols)
    if len(df):
        df = df.sort_values("run", kind="stable").drop_duplicates("run", keep="last")
    df = df.reset_index(drop=True)
    df["run"] = df["run"].astype("int64")
    df["seed"] = df["seed"].astype("int64")
    df["error"] = df["error"].fillna("").astype(str)
    for c in ("scenario", "outcome"):
        df[c] = df[c].astype(object).where(df[c].notna(), None)
    for c in df.columns:
        if df[c].dtype == object and c not in ("scenario", "outcome", "error"):
            df[c] = _tidy_object_column(df[c])
    return df


def _tidy_object_column(s: pd.Series) -> pd.Series:
    """Numbers-with-None -> float; mixed types -> str (parquet needs one type per column)."""
    vals = [v for v in s if v is not None and not (isinstance(v, float) and math.isnan(v))]
    if all(isinstance(v, bool) for v in vals) and vals:
        return s
    if all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in vals):
        return pd.to_numeric(s, errors="coerce")
    if all(isinstance(v, str) for v in vals):
        return s
    return s.map(lambda v: None if v is None else str(v))


def write_runs(df: pd.DataFrame, out_dir: Path, stem: str = "runs") -> None:
    """runs.parquet and runs.csv (or `stem`.parquet and .csv), each written atomically."""
    out_dir = Path(out_dir)
    atomic_write(out_dir / f"{stem}.parquet", lambda p: df.to_parquet(p, index=False))
    atomic_write(out_dir / f"{stem}.csv", lambda p: df.to_csv(p, index=False))


def read_runs(out_dir: Path) -> pd.DataFrame:
    """The runs table of a batch directory (runs.parquet, else runs.csv)."""
    out_dir = Path(out_dir)
    if (out_dir / "runs.parquet").is_file():
        df = pd.read_parquet(out_dir / "runs.parquet")
    elif (out_dir / "runs.csv").is_file():
        df = pd.read_csv(out_dir / "runs.csv", keep_default_na=True)
    else:
        raise FileNotFoundError(out_dir / "runs.parquet")
    if "error" in df:
        df["error"] = df["error"].fillna("").astype(str)
    return df


# ---------------------------------------------------------------------------------- summary

def _summary_of(g: pd.DataFrame) -> dict:
    n = len(g)
    outcome = g["outcome"].astype(str)
    k = int((outcome == "overtake").sum())
    lo, hi = wilson_interval(k, n)
    collisions = pd.to_numeric(g.get("collisions"), errors="coerce").fillna(0) if "collisions" in g else 0
    collided = (outcome == "collision") | (collisions > 0)
    ttc = pd.to_numeric(g["min_ttc_s"], errors="coerce").dropna() if "min_ttc_s" in g else pd.Series(dtype=float)
    def num(c: str) -> pd.Series:
        return pd.to_numeric(g[c], errors="coerce") if c in g else pd.Series(dtype=float)
    row = {
        "runs": n,
        "success_rate": k / n if n else math.nan,
        "success_ci_low": lo,
        "success_ci_high": hi,
        "collision_rate": float(collided.sum()) / n if n else math.nan,
        "collision_rate_ci_high": upper_bound(int(collided.sum()), n),
        "mean_time_in_left_lane_s": num("time_in_left_lane_s").mean(),
        "min_ttc_s_p05": float(ttc.quantile(0.05)) if len(ttc) else math.nan,
        "plan_ms_median": num("plan_ms_median").median(),
        "errors": int((outcome == "error").sum()),
    }
    for o in OUTCOMES:
        row[f"n_{o}"] = int((outcome == o).sum())
    if "collision_kind" in g:       # not in the runs tables of older batch directories
        kind = g["collision_kind"].astype(str)
        for name in COLLISION_KINDS:
            row[f"n_collision_{name}"] = int((kind == name).sum())
    row["mean_min_gap_m"] = num("min_gap_m").mean()
    # comparison columns (planner against SUMO's driver): TTC spread, how long the pass takes,
    # comfort peaks (95th percentile over runs of each run's peak)
    row["min_ttc_s_p50"] = float(ttc.quantile(0.5)) if len(ttc) else math.nan
    row["mean_overtake_duration_s"] = num("overtake_duration_s").mean()
    for c in ("max_abs_accel_mps2", "max_abs_lat_accel_mps2", "max_abs_steer_rad"):
        v = num(c).dropna()
        row[f"{c}_p95"] = float(v.quantile(0.95)) if len(v) else math.nan
    row["plan_ms_max"] = num("plan_ms_max").max()
    row["mean_wall_time_s"] = num("wall_time_s").mean()
    # safety metrics (docs/formats.md "Summary keys"): the worst run, and the 5th percentile
    # of each run's smallest margin
    for c, how in (("min_headway_m", "min"), ("min_time_headway_s", "p05"),
                   ("min_cut_in_time_gap_s", "p05"), ("min_return_margin_s", "p05"),
                   ("min_lateral_clearance_m", "min"), ("max_time_in_left_lane_s", "max"),
                   ("max_speed_mps", "max"), ("plan_ms_p99", "max")):
        v = num(c).dropna()
        if how == "p05":
            row[f"{c}_p05"] = float(v.quantile(0.05)) if len(v) else math.nan
        else:
            row[f"{c}_{how}"] = float(getattr(v, how)()) if len(v) else math.nan
    reasons = g["no_overtake_reason"].dropna().astype(str) if "no_overtake_reason" in g else []
    reasons = [r for r in reasons if r]
    # the most frequent; ties: the one of the earliest run (not a set's order, which changes
    # with each process's string hashing)
    row["no_overtake_reason"] = max(dict.fromkeys(reasons), key=reasons.count) if reasons else None
    return row


MAX_GROUP_LEVELS = 12   # a numeric group column with more distinct values is binned
GROUP_BINS = 8


def bin_label(lo: float, hi: float) -> str:
    return f"[{lo:.4g}, {hi:.4g}]"


def binned(s: pd.Series, max_levels: int = MAX_GROUP_LEVELS, bins: int = GROUP_BINS) -> pd.Series:
    """A numeric column with more than `max_levels` distinct values (e.g. a uniform draw) as an
    ordered categorical of `bins` equal-width intervals labelled "[lo, hi]"; else unchanged."""
    if not pd.api.types.is_numeric_dtype(s) or pd.api.types.is_bool_dtype(s) or s.nunique() <= max_levels:
        return s
    cut = pd.cut(s, bins=bins)
    labels = [bin_label(max(iv.left, s.min()), iv.right) for iv in cut.cat.categories]
    return cut.cat.rename_categories(labels)


def in_variant_order(df: pd.DataFrame, variants: Iterable[str] | None) -> pd.DataFrame:
    """The runs table with its `variant` column ordered as the batch file lists the variants
    (docs/formats.md "Variants"), so that summaries and comparisons follow the file, not the
    alphabet; unchanged without variants."""
    from .batch_file import VARIANT

    if not variants or VARIANT not in df.columns:
        return df
    names = list(variants)
    return df.assign(**{VARIANT: pd.Categorical(df[VARIANT].astype(str), categories=names, ordered=True)})


def summarise(df: pd.DataFrame, by: Sequence[str] = (), bin_continuous: bool = True) -> pd.DataFrame:
    """Per-group summary: the group columns, then SUMMARY_COLUMNS, then extras (errors, outcome
    counts n_<outcome>, mean_min_gap_m, plan_ms_max, mean_wall_time_s). No `by`: one row.

    With `bin_continuous`, a numeric group column with many distinct values is grouped by
    equal-width intervals (see `binned`) instead of one group per value."""
    by = list(by)
    missing = [b for b in by if b not in df.columns]
    if missing:
        raise KeyError(missing)
    if by and bin_continuous:
        df = df.assign(**{b: binned(df[b]) for b in by})
    if not by:
        return pd.DataFrame([_summary_of(df)])
    rows = []
    for key, g in df.groupby(by, dropna=False, sort=True, observed=True):
        key = key if isinstance(key, tuple) else (key,)
        rows.append({**dict(zip(by, key, strict=True)), **_summary_of(g)})
    out = pd.DataFrame(rows)
    for b in by:
        if isinstance(df[b].dtype, pd.CategoricalDtype):
            out[b] = out[b].astype(str)
    return out


# ---------------------------------------------------------------------------------- formats

def _fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return ""
    if isinstance(v, (float, np.floating)):
        if math.isnan(v):
            return ""
        return f"{v:.{digits}g}"
    return str(v)


def to_markdown(df: pd.DataFrame) -> str:
    cols = [str(c) for c in df.columns]
    cells = [[_fmt(v) for v in row] for row in df.itertuples(index=False)]
    num = [pd.api.types.is_numeric_dtype(df[c]) for c in df.columns]
    widths = [max([len(c)] + [len(r[i]) for r in cells]) for i, c in enumerate(cols)]
    def line(vals):
        padded = (v.rjust(w) if n else v.ljust(w) for v, w, n in zip(vals, widths, num, strict=True))
        return "| " + " | ".join(padded) + " |"
    rules = (("-" * (w + 1) + ":") if n else ("-" * (w + 2)) for w, n in zip(widths, num, strict=True))
    sep = "|" + "|".join(rules) + "|"
    return "\n".join([line(cols), sep] + [line(r) for r in cells]) + "\n"


_TEX = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
        "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\^{}"}


def _tex(s: str) -> str:
    return "".join(_TEX.get(ch, ch) for ch in s)


def to_latex(df: pd.DataFrame) -> str:
    num = [pd.api.types.is_numeric_dtype(df[c]) for c in df.columns]
    spec = "".join("r" if n else "l" for n in num)
    lines = [rf"\begin{{tabular}}{{{spec}}}", r"\toprule",
             " & ".join(_tex(str(c)) for c in df.columns) + r" \\", r"\midrule"]
    for row in df.itertuples(index=False):
        lines.append(" & ".join(_tex(_fmt(v)) for v in row) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def to_csv(df: pd.DataFrame) -> str:
    """CSV at full precision (tables of runs: a search's worst.csv, ...)."""
    return df.to_csv(index=False)


def to_summary_csv(df: pd.DataFrame) -> str:
    """CSV of a summary table (summary.csv, comparison.csv, paired.csv): the column keys, floats
    to 6 significant digits (the runs table, runs.csv, keeps full precision)."""
    return df.to_csv(index=False, float_format="%.6g")


FORMATS = {"markdown": to_markdown, "csv": to_csv, "latex": to_latex}


# ------------------------------------------------------------------------- driver comparison

COMPARE_COLUMN = "ego.driver"     # planner against SUMO's own driver (the baseline)
COMPARE_METRICS = ("runs", "success_rate", "success_ci_low", "success_ci_high", "collision_rate",
                   "collision_rate_ci_high",
                   "mean_time_in_left_lane_s", "min_ttc_s_p05", "min_ttc_s_p50",
                   "min_return_margin_s_p05", "min_cut_in_time_gap_s_p05",
                   "mean_overtake_duration_s", "max_abs_accel_mps2_p95",
                   "max_abs_lat_accel_mps2_p95")


def side_by_side(summary: pd.DataFrame, column: str = COMPARE_COLUMN) -> pd.DataFrame | None:
    """The summary pivoted so that each value of `column` (e.g. planner, sumo) has its own
    columns `metric[value]` next to the other values', one row per group of the remaining group
    columns. None when the summary is not grouped by `column` or it has a single value."""
    if column not in summary.columns or summary[column].nunique() < 2:
        return None
    groups = list(summary.columns[:list(summary.columns).index("runs")])
    others = [g for g in groups if g != column]
    values = list(dict.fromkeys(summary[column].astype(str)))
    metrics = [m for m in COMPARE_METRICS if m in summary.columns]
    keyed = summary.assign(**{column: summary[column].astype(str)})
    rows = []
    for key, g in (keyed.groupby(others, sort=False, observed=True, dropna=False) if others
                   else [((), keyed)]):
        key = key if isinstance(key, tuple) else (key,)
        row = dict(zip(others, key, strict=True))
        by_value = {v: r for v, r in zip(g[column], g.to_dict("records"), strict=True)}
        for m in metrics:
            for v in values:
                row[f"{m}[{v}]"] = by_value.get(v, {}).get(m, math.nan)
        rows.append(row)
    return pd.DataFrame(rows)


def write_summary(summary: pd.DataFrame, out_dir: Path, compare: str = COMPARE_COLUMN) -> None:
    out_dir = Path(out_dir)
    atomic_write_text(out_dir / "summary.csv", to_summary_csv(summary))
    atomic_write_text(out_dir / "summary.md", to_markdown(summary))
    comparison = side_by_side(summary, compare)
    if comparison is not None:
        atomic_write_text(out_dir / "comparison.csv", to_summary_csv(comparison))
        atomic_write_text(out_dir / "comparison.md", to_markdown(comparison))


def write_paired(paired: pd.DataFrame | None, out_dir: Path) -> None:
    """DIR/paired.csv and paired.md of a paired design (cosim/batch/paired.py); nothing if None."""
    if paired is None:
        return
    out_dir = Path(out_dir)
    atomic_write_text(out_dir / "paired.csv", to_summary_csv(paired))
    atomic_write_text(out_dir / "paired.md", to_markdown(paired))
