"""`cosim search SEARCH [--out DIR] [--workers N] [--scheduler ADDRESS] [--resume] [--force]
[--run-timeout S]` and `cosim estimate DIR --runs N [...]` (docs/formats.md "The cosim
command"): their checks, what they print and their exit status."""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from .. import stop_signals
from ..batch.engine import DEFAULT_RUN_TIMEOUT
from ..errors import InputError


def engine_options(args: argparse.Namespace) -> dict:
    """The engine options shared with `cosim batch`, checked: workers, scheduler, run_timeout,
    resume, force."""
    workers = getattr(args, "workers", None)
    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be >= 1 (got {workers})")
    timeout = getattr(args, "run_timeout", None)
    timeout = DEFAULT_RUN_TIMEOUT if timeout is None else timeout
    if timeout <= 0:
        raise InputError(f"--run-timeout: must be > 0 (got {timeout})")
    resume, force = bool(getattr(args, "resume", False)), bool(getattr(args, "force", False))
    if resume and force:
        raise InputError("--resume and --force: choose one")
    return {"workers": workers, "scheduler": getattr(args, "scheduler", None),
            "run_timeout": timeout, "resume": resume, "force": force}


def _start_local_workers(opts: dict) -> None:
    """Once the command's input is checked: with local workers, start their fork server, whose
    imports then overlap the command's own (cosim/batch/local_engine.py start_fork_server)."""
    if not opts["scheduler"]:
        from ..batch.local_engine import start_fork_server
        start_fork_server()


def search_command(args: argparse.Namespace) -> int:
    """Run the search of `args`; 0 done, 1 the results could not be written, 128 + the signal's
    number if interrupted (130 Ctrl-C, 143 SIGTERM). InputError propagates (the CLI exits 2)."""
    from .search_file import load_search

    path = Path(args.search)
    search = load_search(path)        # a bad file is reported before the run modules load
    out = Path(args.out) if getattr(args, "out", None) else Path("runs") / path.stem
    opts = engine_options(args)
    _start_local_workers(opts)
    from ..batch.tables import to_markdown
    from .runner import run_search
    from .search_dir import TRIALS

    t0 = time.monotonic()
    try:
        res = run_search(search, out, **opts, figure_format=getattr(args, "figure_format", "png"))
    except OSError as e:
        print(f"{out}: cannot write the search results ({e.strerror or e}); the finished runs are "
              f"kept in {out / TRIALS}: continue with `cosim search {path} --out {out} --resume`",
              file=sys.stderr)
        return 1
    dt = time.monotonic() - t0
    errors = res.meta.get("errors", 0)
    print(f"{res.done} of {res.total} runs ({res.ran} run now, {errors} errors) in {dt:.1f} s -> {out}")
    if res.worst is not None and len(res.worst):
        print(f"worst runs ({search.sampler}, {search.sense[:-1]}ing {search.objective}; files in {out}/worst):")
        print(to_markdown(res.worst), end="")
    if res.interrupted:
        print(f"{stop_signals.reason()}: {res.done} of {res.total} runs kept; continue with "
              f"`cosim search {path} --out {out} --resume`", file=sys.stderr)
        return stop_signals.exit_status()
    return 0


def estimate_command(args: argparse.Namespace) -> int:
    """Estimate the failure probability of the family of a search directory; 0 done, 1 the
    results could not be written, 130 interrupted (143 by SIGTERM). InputError propagates (the
    CLI exits 2)."""
    opts = engine_options(args)
    d = Path(args.dir)
    out = Path(args.out) if getattr(args, "out", None) else d / "estimate"
    below, above = getattr(args, "below", None), getattr(args, "above", None)
    for flag, x in (("--below", below), ("--above", above)):
        if x is not None and not math.isfinite(x):
            raise InputError(f"{flag}: must be a finite number (got {x})")
    if int(args.runs) < 2:
        raise InputError(f"--runs: must be >= 2 (got {args.runs})")
    if not d.is_dir():       # a mistyped DIR is reported before the run modules load
        raise InputError(f"{d}: not a search directory (it does not exist)")
    _start_local_workers(opts)
    from ..batch.journal import JOURNAL
    from .estimate import run_estimate
    try:
        meta = run_estimate(d, int(args.runs), out, below=below, above=above, **opts)
    except OSError as err:
        print(f"{out}: cannot write the estimate's files ({err.strerror or err}); the finished runs are "
              f"kept in {out / JOURNAL}: continue with `cosim estimate {d} --runs {args.runs} "
              f"--out {out} --resume`", file=sys.stderr)
        return 1
    e = meta.get("estimate")
    print(f"{meta['runs_done']} of {meta['runs']} runs ({meta['errors']} errors) around the "
          f"{meta['centred_on']} -> {out}")
    if e:
        saved = "" if e["runs_saved"] is None else (
            f"; plain sampling would need {e['plain_runs']:.0f} runs for the same precision "
            f"({e['runs_saved']:.0f} saved, the search's {e['search_runs']} runs counted)")
        print(f"P({meta['failure']}) = {e['p']:.4g}, 95 % interval [{e['ci_low']:.4g}, "
              f"{e['ci_high']:.4g}] ({e['interval']}), {e['failures']} failures in {e['runs']} runs{saved}")
    if meta.get("status") == "interrupted":
        print(f"{stop_signals.reason()}: continue with `cosim estimate {d} --runs {args.runs} --out {out} --resume`",
              file=sys.stderr)
        return stop_signals.exit_status()
    return 0
