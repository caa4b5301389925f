"""`cosim batch BATCH [--out DIR] [--workers N] [--scheduler ADDRESS] [--resume] [--force]
[--run-timeout S]` (docs/formats.md "The cosim command"): its checks, the batch, what it prints
and its exit status."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .. import stop_signals
from ..errors import InputError
from .batch_file import Batch, load_batch
from .engine import DEFAULT_RUN_TIMEOUT
from .journal import JOURNAL
from .runner import run_batch
from .shards import Shard, keep_of, merge_shards, parse_shard


def batch_command(args: argparse.Namespace) -> int:
    """Run the batch of `args`; 0 done, 1 the results could not be written, 128 + the signal's
    number if interrupted (130 Ctrl-C, 143 SIGTERM). InputError propagates (the CLI exits 2)."""
    batch_path = Path(args.batch)
    batch = load_batch(batch_path)
    out = getattr(args, "out", None)
    out = Path(out) if out else Path("runs") / batch_path.stem
    workers = getattr(args, "workers", None)
    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be >= 1 (got {workers})")
    timeout = getattr(args, "run_timeout", None)
    if timeout is None:
        timeout = DEFAULT_RUN_TIMEOUT
    if timeout <= 0:
        raise InputError(f"--run-timeout: must be > 0 (got {timeout})")
    if workers is not None and getattr(args, "scheduler", None):
        raise InputError("--workers and --scheduler: choose one (with --scheduler the Dask "
                         "cluster's workers run the batch; size the cluster instead)")
    if getattr(args, "resume", False) and getattr(args, "force", False):
        raise InputError("--resume and --force: choose one")
    shard = parse_shard(getattr(args, "shard", None))
    if getattr(args, "dry_run", False):
        return dry_run(batch, out, shard)
    again = f"cosim batch {batch_path} --out {out}" + (f" --shard {shard}" if shard else "") + " --resume"
    t0 = time.monotonic()
    try:
        res = run_batch(batch, out, workers=workers, scheduler=getattr(args, "scheduler", None),
                        resume=bool(getattr(args, "resume", False)),
                        force=bool(getattr(args, "force", False)), run_timeout=timeout, shard=shard)
    except OSError as e:
        # disk full, output directory removed or made read-only mid-batch: the rows journalled
        # so far are intact; --resume runs the rest
        print(f"{out}: cannot write the batch results ({e.strerror or e}); the finished runs are "
              f"kept in {out / JOURNAL}: continue with `{again}`", file=sys.stderr)
        return 1
    from .table_format import markdown, select_columns

    dt = time.monotonic() - t0
    errors = res.meta.get("errors", 0)
    of = f"shard {shard} of {batch.runs} runs: " if shard else ""
    print(f"{of}{res.done} of {res.total} runs ({res.ran} run now, {errors} errors) in {dt:.1f} s -> {out}")
    print(markdown(select_columns(res.summary, None, keep=batch.group_by)), end="")
    if res.interrupted:
        print(f"{stop_signals.reason()}: {res.done} of {res.total} runs kept; continue with "
              f"`{again}`", file=sys.stderr)
        return stop_signals.exit_status()
    return 0


SHOWN_RUNS = 10          # runs listed by --dry-run, and invalid ones named


def dry_run(batch: Batch, out: Path, shard: Shard | None) -> int:
    """`cosim batch --dry-run`: the runs the batch (or its shard) would make, planned and checked
    as the batch plans them, with nothing run and nothing written; 0 if every run's scenario is
    valid, 2 if some are not (each would be an error row)."""
    import pandas as pd

    from .plan import plan_runs
    from .table_format import markdown

    plans = plan_runs(batch, None, write=False, keep=keep_of(shard, batch.pair_size))
    which = f"shard {shard}: {len(plans)} of {batch.runs} runs" if shard else f"{batch.runs} runs"
    print(f"{batch.path}: {which} ({batch.sampling}, seed {batch.seed}), into {out}; nothing run")
    table = pd.DataFrame([{"run": p.run, "seed": p.seed, **p.values} for p in plans[:SHOWN_RUNS]])
    if len(table):
        print(markdown(table), end="")
    if len(plans) > SHOWN_RUNS:
        print(f"... and {len(plans) - SHOWN_RUNS} more")
    bad = [p for p in plans if p.error]
    for p in bad[:SHOWN_RUNS]:
        print(f"{batch.path}: run {p.run} (values {p.values}): {p.error}", file=sys.stderr)
    if bad:
        print(f"{batch.path}: {len(bad)} of {len(plans)} runs have an invalid scenario (each would be "
              f"an error row)", file=sys.stderr)
        return 2
    return 0


def merge_command(args: argparse.Namespace) -> int:
    """Merge batch directories (shards of one batch) into OUT; 0 done. InputError propagates."""
    from .table_format import markdown, select_columns

    out = Path(args.out)
    meta, summary = merge_shards(out, [Path(d) for d in args.dirs], force=bool(getattr(args, "force", False)))
    print(f"{meta['runs_done']} of {meta['runs']} runs ({meta['errors']} errors) from "
          f"{len(meta['merged_from'])} directories -> {out}")
    print(markdown(select_columns(summary, None, keep=meta.get("group_by") or [])), end="")
    commits = sorted({s["git_commit"] for s in meta["sessions"] if s.get("git_commit")})
    if len(commits) > 1:
        print(f"note: the merged runs were made by {len(commits)} git commits ({', '.join(c[:12] for c in commits)}): "
              f"if the changes touched the runs, their results may differ", file=sys.stderr)
    if meta["status"] != "complete":
        print(f"{meta['runs'] - meta['runs_done']} runs missing: run them with `cosim batch "
              f"{meta['batch_file']} --out {out} --resume`", file=sys.stderr)
    return 0
