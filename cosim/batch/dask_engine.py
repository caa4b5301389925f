"""The Dask engine: one task per run on the workers of a dask.distributed cluster. A
process-wide lock keeps two libsumo runs from overlapping in one worker process (start the
workers with --nthreads 1 all the same; docs/cosim.md "Determinism"). A task that kills its
worker ends as KilledWorker, an error row; a task past the run timeout is cancelled, becomes an
error row, and its worker is restarted."""
from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Sequence
from typing import Any

from ..errors import InputError
from .engine import DEFAULT_RUN_TIMEOUT, RUN_MODULES, OnResult, RunFn, Task, preload
from .run_guard import RUN_LOCK, error_message, guarded, run_scenario_data

EVENT_TOPIC = "cosim-batch-run-start"


def dask_task(index: int, data: dict, source: str, run_fn: RunFn, token: str) -> tuple[int, str, Any]:
    """One run inside a Dask worker (serialised with the process-wide lock). Tells the client
    when it starts (a worker event), so the client can time it out."""
    with RUN_LOCK:
        try:
            from distributed import get_worker
            w = get_worker()
            w.log_event(EVENT_TOPIC, {"token": token, "run": index, "worker": w.address})
        except Exception:   # noqa: BLE001 - not in a worker (e.g. a test calls it directly)
            pass
        return guarded(index, data, source, run_fn)


class _StartTimes:
    """When and where each run of one `DaskEngine.run` started, from the workers' events."""

    def __init__(self, token: str):
        self.token = token
        self.lock = threading.Lock()      # the events arrive in the client's thread
        self.started: dict[int, tuple[float, str]] = {}

    def on_event(self, event: Any) -> None:
        _, msg = event
        if isinstance(msg, dict) and msg.get("token") == self.token:
            with self.lock:
                self.started[msg["run"]] = (time.monotonic(), msg.get("worker", ""))

    def late(self, runs: dict[Any, int], limit: float) -> list[tuple[Any, str]]:
        """(future, worker) of the runs of `runs` {future: run} started more than `limit` s ago."""
        now = time.monotonic()
        with self.lock:
            return [(f, self.started[i][1]) for f, i in runs.items()
                    if i in self.started and now - self.started[i][0] > limit]


class DaskEngine:
    """One task per run on a dask.distributed cluster (`scheduler` address, or a Client)."""

    def __init__(self, scheduler: Any, run_fn: RunFn | None = None,
                 run_timeout: float | None = DEFAULT_RUN_TIMEOUT):
        self.scheduler = scheduler
        self.run_fn = run_fn or run_scenario_data
        self.run_timeout = run_timeout if run_timeout and run_timeout > 0 else None
        self.client: Any = None
        self._own = isinstance(scheduler, str)     # an address: our own Client, closed by us

    def describe(self) -> dict:
        addr = self.scheduler if self._own else getattr(self.scheduler, "scheduler", None)
        addr = getattr(addr, "address", addr)
        return {"engine": "dask", "scheduler": str(addr)}

    def open(self) -> None:
        """Connect to the scheduler (InputError if it cannot be reached)."""
        if self.client is not None:
            return
        if not self._own:
            self.client = self.scheduler
            return
        from distributed import Client

        from .scheduler_probe import check_scheduler
        check_scheduler(self.scheduler)      # a server that is not Dask would make Client hang
        try:
            self.client = Client(self.scheduler, timeout="15s")
        except Exception as e:   # noqa: BLE001
            raise InputError(f"--scheduler {self.scheduler}: cannot connect to the Dask scheduler: "
                             f"{error_message(e)}") from None
        if self.run_fn is run_scenario_data:
            # every worker imports what a run needs now, while the batch plans its runs, rather
            # than in its first task (as the local engine's fork server does)
            try:
                self.client.run(preload, RUN_MODULES, wait=False)
            except Exception:   # noqa: BLE001 - the first task imports them itself
                pass

    def close(self) -> None:
        if self.client is not None and self._own:
            self.client.close()
        self.client = None

    def run(self, tasks: Sequence[Task], on_result: OnResult) -> None:
        if not tasks:
            return
        self.open()
        client = self.client
        token = uuid.uuid4().hex[:8]
        starts = _StartTimes(token)
        subscribed = False
        if self.run_timeout:
            try:
                client.subscribe_topic(EVENT_TOPIC, starts.on_event)
                subscribed = True
            except Exception:   # noqa: BLE001
                pass
        futures: dict[Any, int] = {}
        try:
            for index, data, source in tasks:
                fut = client.submit(dask_task, index, data, source, self.run_fn, token,
                                    key=f"cosim-run-{token}-{index:05d}", pure=False)
                futures[fut] = index
            self._collect(futures, on_result, starts if subscribed else None)
        finally:
            for fut in futures:
                if not fut.done():
                    fut.cancel()
            if subscribed:
                try:
                    client.unsubscribe_topic(EVENT_TOPIC)
                except Exception:   # noqa: BLE001
                    pass

    def _collect(self, futures: dict[Any, int], on_result: OnResult,
                 starts: _StartTimes | None) -> None:
        """Report every future's result as it comes; time out the late ones (with `starts`)."""
        from distributed import wait

        remaining = set(futures)
        while remaining:
            try:
                done, _ = wait(list(remaining), timeout=1.0, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            for fut in done:
                remaining.discard(fut)
                self._report(fut, futures[fut], on_result)
            if self.run_timeout and starts is not None:
                late = starts.late({f: futures[f] for f in remaining}, self.run_timeout)
                for fut, worker in late:
                    remaining.discard(fut)
                    fut.cancel()
                    on_result(futures[fut], "error", f"timed out after {self.run_timeout:g} s "
                                                     f"(its worker {worker} was restarted)")
                    try:
                        self.client.restart_workers([worker], raise_for_error=False)
                    except Exception:   # noqa: BLE001
                        pass

    @staticmethod
    def _report(fut: Any, index: int, on_result: OnResult) -> None:
        from distributed import KilledWorker

        try:
            r_index, status, payload = fut.result()
        except KilledWorker as e:
            first = str(e).split(". ")[0].rstrip(".")
            on_result(index, "error", f"the worker process died (Dask KilledWorker: {first})")
        except Exception as e:   # noqa: BLE001
            on_result(index, "error", error_message(e))
        else:
            on_result(r_index, status, payload)
