"""The output directory of a search: the files it holds, the check that a directory to resume
holds this search, and search.json, the search as run (docs/formats.md "Search results")."""
from __future__ import annotations

import json
from pathlib import Path

from .. import outdir
from ..batch.batch_dir import end_meta, start_meta
from ..batch.journal import json_default
from ..batch.plan import scenario_files
from ..errors import InputError
from ..outdir import FIGURE_FORMATS
from ..outputs import atomic_write_text
from .search_file import Search
from .study import JOURNAL as OPTUNA_JOURNAL

META = "search.json"
TRIALS = "trials.jsonl"
PLOT_NAMES = ("search_objective", "failure_region")


def plot_files(fmt: str = "png") -> tuple[str, ...]:
    """The search's figures in format `fmt` (png, pdf, svg), relative to its directory."""
    return tuple(f"plots/{name}.{fmt}" for name in PLOT_NAMES)


SEARCH_FILES = (META, TRIALS, OPTUNA_JOURNAL, "trials.parquet", "trials.csv", "summary.csv",
                "summary.md", "comparison.csv", "comparison.md", "worst.csv", "worst.md",
                *(f for fmt in FIGURE_FORMATS for f in plot_files(fmt)))


def worst_file(rank: int) -> str:
    return f"worst/rank_{rank:02d}.yaml"


def read_meta(out: Path) -> dict:
    """DIR/search.json ({} if it is missing or unreadable)."""
    try:
        return json.loads((Path(out) / META).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def prepare_dir(out: Path, search: Search, resume: bool, force: bool) -> None:
    """Make the (locked) output directory ready (cosim/outdir.py prepare), after checking that a
    directory to resume holds this search."""
    if resume and outdir.files_in(out):
        meta = read_meta(out)
        if not meta or not (out / OPTUNA_JOURNAL).is_file():
            raise InputError(f"{out}: not a search directory (no {META} or {OPTUNA_JOURNAL}); cannot resume")
        if meta.get("fingerprint") != search.fingerprint():
            raise InputError(f"{out}: was made by a different search (search file or base scenario "
                             f"changed); cannot resume it with {search.path} (use --force to start again)")
    writes = [*SEARCH_FILES, *scenario_files(search.runs),
              *(worst_file(k) for k in range(1, search.worst + 1))]
    outdir.prepare(out, writes, force, resume=resume, hint=", or --resume to continue its search")


def start(search: Search, engine: dict, run_timeout: float | None, generation: int,
          previous: dict) -> dict:
    """search.json at the start of a session (`previous`: that of the sessions before)."""
    meta = start_meta(search.batch, engine, run_timeout, previous)
    for k in ("batch_file", "batch", "sampling"):
        meta.pop(k, None)
    return {"search_file": str(search.path), "search": search.raw, **meta,
            "fingerprint": search.fingerprint(), "objective": search.objective, "sense": search.sense,
            "missing": search.missing, "sampler": search.sampler,
            "startup_trials": search.startup_trials, "generation_size": generation,
            "optuna_version": _optuna_version()}


def finish(meta: dict, status: str, done: int, errors: int, extra: dict) -> None:
    end_meta(meta, status, done, errors)
    meta.update(extra)


def write(out: Path, meta: dict) -> None:
    atomic_write_text(Path(out) / META, json.dumps(meta, indent=2, default=json_default) + "\n")


def _optuna_version() -> str | None:
    try:
        from importlib.metadata import version
        return version("optuna")
    except Exception:   # noqa: BLE001
        return None

