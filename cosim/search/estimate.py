"""`cosim estimate DIR --runs N`: the failure probability of a search's family by importance
sampling around the failures the search in DIR found (docs/formats.md "Rare failures";
cosim/search/rare_event.py). The runs drawn from the proposal run on a batch engine as a
batch's runs do, journalled into OUT/runs.jsonl as they finish (`--resume` runs the rest: the
draws depend only on the search's seed and the proposal written at the start)."""
from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .. import outdir
from ..batch.engine import DEFAULT_RUN_TIMEOUT, Engine, RunFn, make_engine
from ..batch.journal import JOURNAL, json_default, read_journal
from ..batch.plan import SCENARIO_DIR, plan_run, scenario_files
from ..batch.rows import RowBook
from ..batch.tables import to_markdown
from ..errors import InputError
from ..outputs import atomic_write_text
from . import objective, search_dir
from .rare_event import MAX_CENTRES, Proposal, estimate, fit_proposal
from .search_file import Search, load_search
from .unit_space import units_of, values_of

META = "estimate.json"
FILES = (META, "estimate.md", JOURNAL, "runs.parquet", "runs.csv")
_KEY_DRAWS = 4              # spawn key of the proposal's draws (study.py uses 3)


def is_failed(row: dict, key: str, below: float | None, sign: float = 1.0) -> bool:
    """A collision, or (with `below`) an objective value worse than it: below it when
    minimising (sign +1), above it when maximising (sign -1)."""
    if objective.is_failure(row):
        return True
    v = objective.value_of(row, key)
    return below is not None and v is not None and sign * v < sign * below


def threshold(search: Search, below: float | None, above: float | None) -> float | None:
    """The value a failure is worse than: `--below` of a minimising search, `--above` of a
    maximising one; InputError for the other."""
    wrong, right = ("above", "below") if search.sense == "minimise" else ("below", "above")
    given = {"below": below, "above": above}
    if given[wrong] is not None:
        raise InputError(f"--{wrong}: the search {search.sense}s {search.objective}, so a failure is "
                         f"a value {right} a threshold: give --{right}")
    return given[right]


def search_of(d: Path) -> tuple[Search, list[dict]]:
    """The search of directory `d` (its file must still be the one it ran) and its rows."""
    meta = search_dir.read_meta(d)
    if not meta:
        raise InputError(f"{d}: not a search directory (no {search_dir.META})")
    search = load_search(Path(meta["search_file"]))
    if search.fingerprint() != meta.get("fingerprint"):
        raise InputError(f"{d}: {meta['search_file']} changed since the search ran; cannot place the estimate")
    rows = list(read_journal(d, None, search_dir.TRIALS).values())
    if not objective.ranked(rows, search.objective):
        raise InputError(f"{d}: the search has no finished run to place the estimate around")
    return search, rows


def centres(search: Search, rows: list[dict], below: float | None) -> tuple[np.ndarray, str]:
    """Unit points of the search's failures, worst first; of its worst runs if none failed."""
    ranked = objective.ranked(rows, search.objective, search.sign)
    failed = [r for r in ranked if is_failed(r, search.objective, below, search.sign)]
    chosen, what = (failed, "failures") if failed else (ranked[:search.worst], "worst runs")
    pts = np.array([units_of(search.batch.vary, r) for r in chosen[:MAX_CENTRES]])
    return pts, f"{min(len(chosen), MAX_CENTRES)} {what} of the search"


def draws(search: Search, proposal: Proposal, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(unit points, weights 1/q) of the n runs: the same for the same search and proposal."""
    rng = np.random.default_rng(np.random.SeedSequence(search.seed, spawn_key=(_KEY_DRAWS,)))
    u = proposal.sample(n, rng)
    return u, 1.0 / proposal.density(u)


def _fingerprint(search: Search, runs: int, below: float | None) -> str:
    blob = json.dumps({"search": search.fingerprint(), "runs": runs, "below": below})
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _start(out: Path, search: Search, rows: list[dict], runs: int, below: float | None,
           resume: bool) -> dict:
    """estimate.json of this estimate: the one there (resumed), or a new one with its proposal."""
    fp = _fingerprint(search, runs, below)
    if resume and (out / META).is_file():
        meta = json.loads((out / META).read_text(encoding="utf-8"))
        if meta.get("fingerprint") != fp:
            raise InputError(f"{out}: holds a different estimate (search, --runs or --below changed); "
                             f"use --force to start again")
        return meta
    pts, what = centres(search, rows, below)
    return {"search_file": str(search.path), "fingerprint": fp, "runs": runs,
            "failure": "collision" + (f" or {search.objective} {'<' if search.sign > 0 else '>'} {below:g}"
                                      if below is not None else ""),
            "below": below, "objective": search.objective, "centred_on": what,
            "proposal": fit_proposal(pts).to_dict(), "search_runs": len(rows)}


def run_estimate(d: str | Path, runs: int, out: str | Path | None = None, *, below: float | None = None,
                 above: float | None = None,
                 workers: int | None = None, scheduler: Any = None, resume: bool = False,
                 force: bool = False, run_timeout: float | None = DEFAULT_RUN_TIMEOUT,
                 run_fn: RunFn | None = None, parse: Callable[[dict, str], Any] | None = None,
                 progress: bool | None = None) -> dict:
    """Estimate the failure probability of the family of search directory `d` with `runs`
    runs; writes OUT (default d/estimate) and returns estimate.json. A failure is a collision,
    or a value of the search's objective below `below` (minimising) or above `above`
    (maximising); estimate.json keeps that threshold as `below` whichever it is."""
    d = Path(d)
    if runs < 2:
        raise InputError(f"--runs: must be >= 2 (got {runs})")
    search, rows = search_of(d)
    below = threshold(search, below, above)
    out = Path(out) if out is not None else d / "estimate"
    engine = make_engine(scheduler, workers, run_fn, run_timeout)
    engine.open()
    try:
        with outdir.locked(out):
            outdir.prepare(out, [*FILES, *scenario_files(runs)], force, resume=resume,
                           hint=", or --resume to continue its estimate")
            meta = _start(out, search, rows, runs, below, resume)
            atomic_write_text(out / META, json.dumps(meta, indent=2, default=json_default) + "\n")
            return _run(out, search, meta, engine, parse, progress, resume)
    finally:
        engine.close()


def _run(out: Path, search: Search, meta: dict, engine: Engine, parse: Any,
         progress: bool | None, resume: bool) -> dict:
    if parse is None:
        from ..scenario import parse_scenario
        parse = parse_scenario
    runs, proposal = int(meta["runs"]), Proposal.from_dict(meta["proposal"])
    u, w = draws(search, proposal, runs)
    batch = dataclasses.replace(search.batch, seed=search.seed + 1, runs=runs)
    (out / SCENARIO_DIR).mkdir(exist_ok=True)
    plans = [plan_run(batch, i, values_of(search.batch.vary, u[i]), out, parse, True,
                      f"run {i} of the failure estimate of search {search.path} (weight {w[i]!r})")
             for i in range(runs)]
    failed = lambda df: pd.DataFrame({   # noqa: E731
        "weight": w[df["run"].to_numpy()],
        "failed": [is_failed(r, search.objective, meta["below"], search.sign) for r in df.to_dict("records")]})
    book = RowBook(out, JOURNAL, "runs", runs, list(search.batch.vary),
                   str(search.batch.base.get("name", "")), resume, label="estimate", columns=failed)
    book.show_progress(progress)
    interrupted = False
    try:
        engine.run(book.add(plans), book.on_result)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        book.close()
    table = book.table()
    book.write_table()
    done = table[table["outcome"] != "error"]
    meta.update(runs_done=len(table), errors=int((table["outcome"] == "error").sum()),
                status="interrupted" if interrupted or len(table) < runs else "complete")
    if len(done) >= 2:
        meta["estimate"] = estimate(done["failed"].to_numpy(), done["weight"].to_numpy(),
                                    proposal.defensive, meta["search_runs"]).to_dict()
    atomic_write_text(out / META, json.dumps(meta, indent=2, default=json_default) + "\n")
    atomic_write_text(out / "estimate.md", report(meta))
    return meta


def report(meta: dict) -> str:
    """estimate.md: the estimate as a one-row table, with what it counts as a failure."""
    e = meta.get("estimate") or {}
    row = {"failure": meta["failure"], "p": e.get("p"), "ci_low": e.get("ci_low"),
           "ci_high": e.get("ci_high"), "interval": e.get("interval"), "runs": e.get("runs"),
           "failures": e.get("failures"), "search_runs": e.get("search_runs"),
           "plain_runs": e.get("plain_runs"), "runs_saved": e.get("runs_saved")}
    return to_markdown(pd.DataFrame([row]))
