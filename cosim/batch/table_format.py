"""The summary tables for people (`cosim report`, what `cosim batch` prints): headers with units
(`min TTC p05 (s)`), values rounded per column, a chosen set of columns, in Markdown (pandas'
to_markdown), LaTeX (pandas' Styler.to_latex, booktabs) or CSV / JSON / parquet
(docs/formats.md "cosim report").

Files for programs keep the column keys of the contract (summary.csv, comparison.csv, the
parquet and JSON of `--format`); only the Markdown and LaTeX tables get the headers with units.
"""
from __future__ import annotations

import difflib
import math
import re
from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..errors import InputError

# unit suffix of a key -> (unit shown, decimals)
UNITS = (("_mps2", "m/s²", 2), ("_mps", "m/s", 2), ("_rad", "rad", 4), ("_ms", "ms", 2),
         ("_s", "s", 2), ("_m", "m", 2))
STATS = ("p05", "p50", "p95", "p99", "min", "max", "median")
RATES = {"success_rate", "success_ci_low", "success_ci_high", "collision_rate",
         "collision_rate_ci_high"}
WORDS = {"ttc": "TTC", "ci": "CI", "abs": "abs.", "lat": "lateral", "accel": "accel.",
         "plan": "plan time"}
# the columns of a human table unless --columns says otherwise: the contract's summary columns
DEFAULT_COLUMNS = ("runs", "success_rate", "success_ci_low", "success_ci_high", "collision_rate",
                   "collision_rate_ci_high", "mean_time_in_left_lane_s", "min_ttc_s_p05",
                   "plan_ms_median", "errors", "no_overtake_reason")


def split_key(key: str) -> tuple[str, str | None, int | None, str | None]:
    """(words, unit, decimals, statistic) of a summary key: `min_ttc_s_p05` -> ("min ttc", "s",
    2, "p05"); `plan_ms_p99_max` -> ("plan", "ms", 1, "p99 max")."""
    stats: list[str] = []
    base = key
    while True:
        m = re.match(r"^(.*)_(" + "|".join(STATS) + r")$", base)
        if not m or not any(m.group(1).endswith(u) for u, _, _ in UNITS) and m.group(1) + "_" + m.group(2) != key:
            break
        base = m.group(1)
        stats.insert(0, m.group(2))
    for suffix, unit, dec in UNITS:
        if base.endswith(suffix) and len(base) > len(suffix):
            return base[:-len(suffix)], unit, dec, " ".join(stats) or None
    if stats:        # a statistic without a unit suffix: put it back
        base = base + "_" + "_".join(stats)
    return base, None, None, None


def header(key: str) -> str:
    """The human header of a column key: `min_ttc_s_p05` -> `min TTC p05 (s)`; comparison columns
    `success_rate[planner]` -> `success rate [planner]`; a varied path stays as it is."""
    m = re.match(r"^(.*)\[(.*)\]$", key)
    if m:
        return f"{header(m.group(1))} [{m.group(2)}]"
    if "." in key:
        return key
    words, unit, _, stat = split_key(key)
    # no "|" in a header: it would split a Markdown cell (max_abs_lat_accel -> max abs. lateral accel.)
    text = " ".join(WORDS.get(w, w) for w in words.split("_"))
    if stat:
        text += f" {stat}"
    return text + (f" ({unit})" if unit else "")


def decimals(key: str) -> int | None:
    """Decimals to show for a column (None: as it comes, e.g. counts and labels)."""
    base = re.sub(r"\[.*\]$", "", key)
    if base in RATES or base.startswith(("success_rate_", "mcnemar")):
        return 3
    _, _, dec, _ = split_key(base)
    return dec


def _cell(v, dec: int | None) -> str:
    if v is None or (isinstance(v, (float, np.floating)) and math.isnan(v)):
        return ""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if dec is None:
            return f"{v:.4g}"
        return f"{v:.{dec}f}"
    return str(v)


def select_columns(df: pd.DataFrame, columns: Sequence[str] | None, keep: Sequence[str] = ()) -> pd.DataFrame:
    """The group columns `keep`, then `columns` (default DEFAULT_COLUMNS, those present; "all":
    every column). InputError naming an unknown column and listing the known ones."""
    if columns is None:
        chosen = [c for c in DEFAULT_COLUMNS if c in df.columns]
        if not chosen:          # a comparison table (metric[value]) or a paired one: all of it
            return df
    elif list(columns) == ["all"]:
        return df
    else:
        bad = [c for c in columns if c not in df.columns]
        if bad:
            known = [str(c) for c in df.columns]
            raise InputError([f"--columns {c}: not a column of this table{_near(c, known)}"
                              for c in bad]
                             + [f"--columns: the columns of this table are {', '.join(known)}"])
        chosen = list(columns)
    return df[[c for c in keep if c in df.columns] + [c for c in chosen if c not in keep]]


def _near(name: str, known: list[str]) -> str:
    """' (did you mean ...?)': the statistics of a per-run key (`min_ttc_s` -> `min_ttc_s_p05`,
    `min_ttc_s_p50`), else the closest names, else ''."""
    near = [k for k in known if k.startswith(name + "_") or k == f"mean_{name}"
            or k == f"n_{name}"]
    near = near or difflib.get_close_matches(name, known, n=3)
    return f" (did you mean {', '.join(near)}?)" if near else ""


def humanised(df: pd.DataFrame) -> pd.DataFrame:
    """The table as strings, rounded per column, with human headers."""
    out = pd.DataFrame({header(str(c)): [_cell(v, decimals(str(c))) for v in df[c]]
                        for c in df.columns})
    return out


def markdown(df: pd.DataFrame) -> str:
    num = ["right" if pd.api.types.is_numeric_dtype(df[c]) else "left" for c in df.columns]
    return humanised(df).to_markdown(index=False, colalign=num, disable_numparse=True) + "\n"


def latex(df: pd.DataFrame) -> str:
    """A booktabs tabular (pandas' Styler.to_latex), numbers right-aligned, text escaped."""
    h = humanised(df)
    spec = "".join("r" if pd.api.types.is_numeric_dtype(df[c]) else "l" for c in df.columns)
    styler = h.style.hide(axis="index").format(escape="latex").format_index(escape="latex", axis=1)
    return styler.to_latex(column_format=spec, hrules=True)


def rounded_csv(df: pd.DataFrame) -> str:
    """CSV with the contract's keys; floats to 6 significant digits (not 17)."""
    return df.to_csv(index=False, float_format="%.6g")


def records_json(df: pd.DataFrame) -> str:
    return df.to_json(orient="records", indent=2, double_precision=6) + "\n"
