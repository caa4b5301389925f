"""What a search leaves besides its journal (docs/formats.md "Search results"): the trials
table, the ranking of its worst runs (worst.csv, worst.md) and their scenario files
worst/rank_NN.yaml, and the summary tables of a batch."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..batch.plan import scenario_file
from ..batch.tables import summarise, to_csv, to_markdown, write_summary
from ..outputs import atomic_write_text
from . import objective
from .search_dir import worst_file
from .search_file import Search


def ranks(df: pd.DataFrame, key: str, sign: float = 1.0) -> pd.Series:
    """Each run's rank, 1 the worst (error runs: none)."""
    order = objective.ranked(df.to_dict("records"), key, sign)
    rank = {int(r["run"]): k for k, r in enumerate(order, start=1)}
    return pd.Series([rank.get(int(r), pd.NA) for r in df["run"]], dtype="Int64")


def worst_table(df: pd.DataFrame, search: Search) -> pd.DataFrame:
    """The `search.worst` worst runs, worst first: rank, run, outcome, the objective, the
    varied values and the scenario file."""
    rows = objective.ranked(df.to_dict("records"), search.objective, search.sign)[:search.worst]
    out = [{"rank": k, "run": int(r["run"]), "outcome": r["outcome"],
            search.objective: objective.value_of(r, search.objective),
            **{p: r.get(p) for p in search.batch.vary}, "file": worst_file(k)}
           for k, r in enumerate(rows, start=1)]
    cols = ["rank", "run", "outcome", search.objective, *search.batch.vary, "file"]
    return pd.DataFrame(out, columns=cols)


def write_worst(out: Path, search: Search, worst: pd.DataFrame) -> None:
    """worst.csv, worst.md and worst/rank_NN.yaml: each the scenario file of that run (the same
    YAML, so `cosim run` of it reproduces the run), under a comment saying what it is."""
    out = Path(out)
    atomic_write_text(out / "worst.csv", to_csv(worst))
    atomic_write_text(out / "worst.md", to_markdown(worst))
    (out / "worst").mkdir(exist_ok=True)
    for row in worst.to_dict("records"):
        text = scenario_file(out, row["run"]).read_text(encoding="utf-8")
        body = text.split("\n", 1)[1] if text.startswith("#") else text   # its own header goes
        head = (f"# rank {row['rank']} of search {search.path}: run {row['run']}, "
                f"{objective.describe(row, search.objective)}\n"
                f"# reproduce: cosim run {worst_file(row['rank'])}\n")
        atomic_write_text(out / row["file"], head + body)
    for k in range(len(worst) + 1, search.worst + 1):      # fewer ranked runs than before
        (out / worst_file(k)).unlink(missing_ok=True)


def write_tables(out: Path, search: Search, df: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """summary.*, comparison.* (as a batch's) and the worst runs; (summary, worst)."""
    summary = summarise(df, search.batch.group_by)
    write_summary(summary, out)
    worst = worst_table(df, search)
    write_worst(out, search, worst)
    return summary, worst
