"""One run of a batch, guarded: whatever happens inside it (an invalid scenario, an exception,
a result that is not a summary) becomes an error message, never an exception that could stop
the batch; and one run at a time per process (libsumo holds one simulation per process,
docs/cosim.md "Determinism")."""
from __future__ import annotations

import threading
from typing import Any

from ..errors import InputError
from .engine import RunFn

RUN_LOCK = threading.Lock()   # one libsumo simulation at a time in this process


def run_scenario_data(data: dict, source: str) -> dict:
    """The default run function: validate the scenario dict and run it closed-loop (libsumo),
    in the worker's one SUMO, kept open between runs (sumo_sim.keep_sumo_between_runs)."""
    from ..runner import run_scenario
    from ..scenario import parse_scenario
    from ..sumo_sim import keep_sumo_between_runs
    keep_sumo_between_runs()
    return run_scenario(parse_scenario(data, source), out_dir=None, plot=False)


def error_message(e: BaseException) -> str:
    """One line for a failure: every problem of an InputError, else its type and first line."""
    if isinstance(e, InputError):
        return "; ".join(e.problems)
    msg = str(e).strip().splitlines()
    return f"{type(e).__name__}: {msg[0] if msg else ''}".rstrip(": ") + (" ..." if len(msg) > 1 else "")


def guarded(index: int, data: dict, source: str, run_fn: RunFn) -> tuple[int, str, Any]:
    """(index, "ok", summary) or (index, "error", message); the caller holds RUN_LOCK."""
    try:
        summary = run_fn(data, source)
        if not isinstance(summary, dict):
            raise TypeError(f"the run function returned {type(summary).__name__}, not a dict")
        return index, "ok", summary
    except Exception as e:     # noqa: BLE001 - any failure of a run is a row, not a lost batch
        return index, "error", error_message(e)


def execute_task(index: int, data: dict, source: str, run_fn: RunFn) -> tuple[int, str, Any]:
    """Run one task in this process: (index, "ok", summary) or (index, "error", message).

    Holds the process-wide lock, so concurrent calls (threads) run one after the other.
    """
    with RUN_LOCK:
        return guarded(index, data, source, run_fn)
