"""The output directory of a batch: the files it holds, the check that a directory to resume
holds this batch, and batch.json, the batch as run with its versions, times, engine and
sessions (docs/formats.md "Batch results", "batch.json")."""
from __future__ import annotations

import datetime as _dt
import json
import platform
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from .. import outdir
from ..errors import InputError
from ..outputs import atomic_write_text
from ..provenance import source_revision
from .batch_file import Batch
from .journal import JOURNAL, json_default
from .plan import scenario_files

if TYPE_CHECKING:
    from .shards import Shard

META = "batch.json"
# files a batch writes besides its scenario files
BATCH_FILES = ("runs.jsonl", "runs.parquet", "runs.csv", "summary.csv", "summary.md", "batch.json",
               "comparison.csv", "comparison.md", "paired.csv", "paired.md")


def prepare_dir(out: Path, batch: Batch, resume: bool, force: bool, shard: Shard | None = None) -> None:
    """Make the (locked) output directory ready: cosim.outdir.prepare, after checking that a
    directory to resume holds this batch, and the same shard of it."""
    if resume and outdir.files_in(out):
        meta_path = out / META
        if not meta_path.is_file() and not (out / JOURNAL).is_file():
            raise InputError(f"{out}: not a batch directory (no batch.json or {JOURNAL}); cannot resume")
        if meta_path.is_file():
            previous = read_meta(out)
            fp = previous.get("fingerprint")
            if fp and fp != batch.fingerprint():
                if batch.sampling == "lhs" and previous.get("runs") not in (None, batch.runs):
                    raise InputError(
                        f"{out}: was made with runs: {previous.get('runs')} and sampling: lhs; "
                        f"a Latin hypercube of {batch.runs} runs does not contain the one of "
                        f"{previous.get('runs')}, so it cannot be extended with --resume (use "
                        f"sampling: random to extend batches, or --force to start again)")
                raise InputError(f"{out}: was made by a different batch (batch file or base scenario "
                                 f"changed); cannot resume it with {batch.path} (use --force to start again)")
            had = previous.get("shard")
            if had != (None if shard is None else str(shard)):
                held = f"shard {had} of this batch" if had else "the whole batch"
                resume_with = f"--shard {had}" if had else "no --shard"
                raise InputError(f"{out}: holds {held}; resume it with {resume_with} (or `cosim merge` "
                                 f"the shards into a new directory and resume that)")
    writes = [*BATCH_FILES, *scenario_files(batch.runs)]
    outdir.prepare(out, writes, force, resume=resume, hint=", or --resume to continue its batch")


def now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def project_version() -> str | None:
    try:
        from importlib.metadata import version
        return version("overtake-cosim")
    except Exception:   # noqa: BLE001
        return None


def sumo_version() -> str | None:
    """The libsumo version, from the installed package's metadata (what libsumo.__version__
    says) so that the batch's own process need not import libsumo; else from libsumo."""
    try:
        from importlib.metadata import version
        return version("libsumo")
    except Exception:   # noqa: BLE001 - e.g. a libsumo built from source: ask it
        pass
    try:
        from ..sumo_sim import sumo_version as sumo_sim_version
        return sumo_sim_version()
    except Exception:   # noqa: BLE001 - e.g. libsumo missing: batch.json says null
        return None


def read_meta(out: Path) -> dict:
    """DIR/batch.json ({} if it is missing or unreadable)."""
    try:
        return json.loads((Path(out) / META).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def start_meta(batch: Batch, engine: dict, run_timeout: float | None, previous: dict,
               shard: Shard | None = None) -> dict:
    """batch.json at the start of a session; `previous` is the batch.json of the sessions
    before (a resumed batch), else {}; `shard`: the shard this directory holds (None: the
    whole batch)."""
    start = now()
    session = {"start_time": start, "end_time": None, **engine, "run_timeout_s": run_timeout,
               "project_version": project_version(), **source_revision()}
    return {
        "batch_file": str(batch.path),
        "batch": batch.raw,
        "scenario_file": str(batch.scenario_path),
        "base_scenario": batch.base,
        "fingerprint": batch.fingerprint(),
        "runs": batch.runs,
        "shard": None if shard is None else str(shard),
        "shard_runs": batch.runs if shard is None else shard.size(batch.runs, batch.pair_size),
        "seed": batch.seed,
        "sampling": batch.sampling,
        "varied": list(batch.vary),
        "group_by": batch.group_by,
        "pair_by": batch.pair_by,
        "pair_size": batch.pair_size,
        "variants": batch.variants,
        "project_version": project_version(),
        **source_revision(),                  # git_commit, git_dirty (cosim/provenance.py)
        "sumo_version": sumo_version(),
        "python_version": platform.python_version(),
        "host": platform.node(),
        "start_time": previous.get("start_time", start),
        "end_time": None,
        "status": "running",
        **engine,
        "run_timeout_s": run_timeout,
        "sessions": list(previous.get("sessions", [])) + [session],
    }


def note_code_change(out: Path, previous: dict) -> None:
    """On stderr, a note if the sessions before in `out` ran other code than this one (another
    git commit or version): a resumed directory then holds runs of both, which may differ.
    Nothing if the same or unknown (uncommitted changes are not compared)."""
    changed = _code_change(previous)
    if changed:
        print(f"note: {out}: {changed}", file=sys.stderr)


def _code_change(previous: dict) -> str | None:
    now_rev = {"project_version": project_version(), **source_revision()}
    for key in ("git_commit", "project_version"):
        was, now_ = previous.get(key), now_rev.get(key)
        if was and now_ and was != now_:
            return (f"the runs already there were made by {key} {was}, this session runs {now_}: "
                    f"if the change touched the runs, the two sets may differ")
    return None


def end_meta(meta: dict, status: str, runs_done: int, errors: int) -> None:
    """Close the session of `meta` (its last) in place."""
    end = now()
    meta["sessions"][-1]["end_time"] = end
    meta.update(end_time=end, status=status, runs_done=runs_done, errors=errors)


def write_meta(out: Path, meta: dict) -> None:
    atomic_write_text(Path(out) / META, json.dumps(meta, indent=2, default=json_default) + "\n")
