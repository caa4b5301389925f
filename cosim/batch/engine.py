"""What an engine is: something that runs a batch's tasks, one libsumo run per process, and
reports each result as it arrives (docs/formats.md "Batch results"; docs/cosim.md
"Determinism"). The two engines are `local_engine.LocalEngine` (worker processes of our own)
and `dask_engine.DaskEngine` (the workers of a Dask cluster)."""
from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol

DEFAULT_RUN_TIMEOUT = 600.0     # s, `--run-timeout`

# what every run needs, imported by each worker process before its first task rather than by
# that task (about a second: the run's modules, the planner and its solvers, libsumo)
RUN_MODULES = ("cosim.runner", "cosim.scenario", "ego.planner.planner")


def preload(modules: Sequence[str]) -> None:
    """Import `modules` in this process (a worker's, or a batch's thread); one that fails is left
    to the code that uses it to report."""
    import importlib
    for name in modules:
        try:
            importlib.import_module(name)
        except Exception:   # noqa: BLE001 - reported where the module is used
            pass

# a run: (run index, resolved scenario dict, source name for messages)
Task = tuple[int, dict, str]
# a run function: (scenario dict, source) -> summary dict
RunFn = Callable[[dict, str], dict]
# what an engine reports per task: (run index, "ok", summary) or (run index, "error", message)
OnResult = Callable[[int, str, Any], None]


class Engine(Protocol):
    def describe(self) -> dict:
        """The engine's fields of batch.json (`engine` and its details)."""
        ...

    def open(self) -> None:
        """Get ready to run (connect to a cluster); InputError if it cannot. Called before the
        output directory is touched."""
        ...

    def close(self) -> None:
        """Release what `open` took."""
        ...

    def run(self, tasks: Sequence[Task], on_result: OnResult) -> None:
        """Run every task and call `on_result` once per task as it finishes, in the calling
        thread. A run that raises, hangs past the engine's time limit or kills its process is
        reported as an error, never raised. KeyboardInterrupt propagates."""
        ...


def make_engine(scheduler: Any, workers: int | None, run_fn: RunFn | None,
                run_timeout: float | None, start_method: str | None = None) -> Engine:
    """The engine of `--scheduler` (an address or a dask Client: the cluster's workers) or,
    without one, `workers` local processes (batches, searches and estimates alike)."""
    if scheduler is not None:
        from .dask_engine import DaskEngine
        return DaskEngine(scheduler, run_fn, run_timeout)
    from .local_engine import LocalEngine
    return LocalEngine(workers, run_fn, run_timeout, start_method)
