"""The local engine: `workers` processes of our own, one run at a time each (libsumo holds one
simulation per process, docs/cosim.md "Determinism"). A run that raises becomes an error row;
a worker that hangs past the run timeout, or dies, is killed and replaced and its run becomes
an error row; workers that cannot even start stop the batch (WorkerStartError)."""
from __future__ import annotations

import collections
import math
import multiprocessing as mp
import multiprocessing.connection as mpc
import os
import signal
import sys
import time
from collections.abc import Sequence
from typing import Any

from ..stop_signals import ignore_in_worker
from .cpus import available_cpus
from .engine import DEFAULT_RUN_TIMEOUT, RUN_MODULES, OnResult, RunFn, Task, preload
from .run_guard import error_message, execute_task, run_scenario_data

STARTUP_TIMEOUT_S = 120.0
MAX_STARTUP_FAILURES = 3       # consecutive workers that die before they are ready


class WorkerStartError(RuntimeError):
    """Local worker processes cannot be started (not a failure of any one run)."""


def _worker_main(conn: Any, run_fn: RunFn, modules: tuple[str, ...]) -> None:
    ignore_in_worker()            # the parent handles Ctrl-C and SIGTERM (cosim/stop_signals.py)
    preload(modules)          # already done by the fork server (forkserver start), else here
    conn.send(("ready", os.getpid()))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        index, data, source = msg
        result = execute_task(index, data, source, run_fn)
        try:
            conn.send(result)
        except OSError:           # the batch's process is gone (killed): nobody to tell
            return
        except Exception as e:   # noqa: BLE001 - e.g. a summary that does not pickle
            conn.send((index, "error", f"cannot send the result back: {error_message(e)}"))


def _script_hint() -> str:
    """Why workers die at start when the batch runs from a script of one's own: each worker
    process imports the script (multiprocessing's forkserver and spawn do), and a batch started
    at its top level starts again there. Nothing for the cosim command or a notebook."""
    main = sys.modules.get("__main__")
    script = str(getattr(main, "__file__", None) or "")
    if not script.endswith(".py") or getattr(main, "__spec__", None) is not None:
        return ""              # the cosim command, python -m ..., a notebook
    return (f"; if {script} starts the batch at its top level, put that code under `if __name__ == "
            f"\"__main__\":` (every worker process imports {script}; docs/python.md \"In a script\")")


def _describe_exit(code: int | None) -> str:
    if code is None:
        return "the worker process died"
    if code < 0:
        try:
            return f"the worker process was killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"the worker process was killed by signal {-code}"
    return f"the worker process exited with code {code}"


class _Worker:
    """One worker process and the pipe to it."""

    def __init__(self, ctx: Any, run_fn: RunFn, modules: tuple[str, ...]):
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main, args=(child, run_fn, modules), daemon=True)
        self.proc.start()
        child.close()
        self.task: int | None = None         # the run it is busy with
        self.deadline = math.inf
        self.ready = False
        self.started = time.monotonic()

    def kill(self) -> None:
        try:
            self.proc.kill()
        except Exception:   # noqa: BLE001
            pass
        self.proc.join(5)
        self.conn.close()


class _Pool:
    """The workers of one `LocalEngine.run`: hands them tasks, waits for them, replaces the
    ones that die or hang."""

    def __init__(self, engine: LocalEngine, size: int, on_result: OnResult):
        self.engine = engine
        self.on_result = on_result
        self.workers = [engine.new_worker() for _ in range(size)]
        self.start_failures = 0

    def busy(self) -> bool:
        return any(w.task is not None for w in self.workers)

    def replace(self, i: int) -> None:
        self.workers[i].kill()
        self.workers[i] = self.engine.new_worker()

    def start_failed(self, i: int, why: str) -> None:
        self.start_failures += 1
        if self.start_failures >= MAX_STARTUP_FAILURES:
            raise WorkerStartError(f"cannot start a local worker process: {why}{_script_hint()}")
        self.replace(i)

    def assign(self, pending: collections.deque[Task]) -> None:
        """A task for every ready worker without one."""
        timeout = self.engine.run_timeout
        for w in self.workers:
            if w.ready and w.task is None and pending:
                task = pending.popleft()
                try:
                    w.conn.send(task)
                except (OSError, EOFError):
                    pending.appendleft(task)      # its death is handled in `handle`
                    continue
                w.task = task[0]
                w.deadline = time.monotonic() + timeout if timeout else math.inf

    def wait(self) -> list[Any] | None:
        """What is ready among the workers that are busy or starting, within the first time
        limit; None if no worker is."""
        watched = [w for w in self.workers if w.task is not None or not w.ready]
        if not watched:
            return None
        limits = [w.deadline for w in watched if w.task is not None]
        limits += [w.started + STARTUP_TIMEOUT_S for w in watched if not w.ready]
        wait_for = min(limits) - time.monotonic()
        objs = [w.conn for w in watched] + [w.proc.sentinel for w in watched]
        return mpc.wait(objs, timeout=None if math.isinf(wait_for) else max(0.0, wait_for))

    def handle(self, ready: list[Any]) -> None:
        """Every message, death and time limit among the workers."""
        now = time.monotonic()
        for i, w in enumerate(self.workers):
            if w.conn in ready and self._receive(w):
                continue
            if w.conn in ready or w.proc.sentinel in ready:      # the process died
                w.proc.join(1)
                why = _describe_exit(w.proc.exitcode)
                if not w.ready:
                    self.start_failed(i, why)
                    continue
                index = w.task
                self.replace(i)
                if index is not None:
                    self.on_result(index, "error", why)
            elif w.task is not None and now >= w.deadline:
                index = w.task
                self.replace(i)
                self.on_result(index, "error",
                               f"timed out after {self.engine.run_timeout:g} s (the run was killed)")
            elif not w.ready and now >= w.started + STARTUP_TIMEOUT_S:
                self.start_failed(i, f"not ready after {STARTUP_TIMEOUT_S:g} s")

    def _receive(self, w: _Worker) -> bool:
        """Take a message of `w`: its start or a result; False if its pipe broke (it died)."""
        try:
            msg = w.conn.recv()
        except (EOFError, OSError):
            return False
        if msg[0] == "ready":
            w.ready, self.start_failures = True, 0
            return True
        index, status, payload = msg
        w.task, w.deadline = None, math.inf
        self.on_result(index, status, payload)
        return True

    def shutdown(self) -> None:
        """Idle workers are asked to stop (2 s in all), then every worker is killed."""
        for w in self.workers:
            if w.task is None and w.proc.is_alive():
                try:
                    w.conn.send(None)
                except (OSError, EOFError):
                    pass
        deadline = time.monotonic() + 2.0
        for w in self.workers:
            if w.task is None:
                w.proc.join(max(0.0, deadline - time.monotonic()))
            w.kill()


def default_start_method() -> str:
    return os.environ.get("COSIM_MP_START") or (
        "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")


def start_fork_server(modules: Sequence[str] = RUN_MODULES, start_method: str | None = None) -> None:
    """Start the fork server now, with `modules` to import, if that is the start method: it
    imports them (about a second: libsumo, the solvers) while this process goes on importing
    its own modules and planning the batch, instead of the first workers waiting for it. Called
    by the CLI before it imports a local batch's command and by `LocalEngine.open`; a no-op once
    the server runs. A server that cannot start is left to the first worker to report."""
    if (start_method or default_start_method()) != "forkserver" or not modules:
        return
    from multiprocessing import forkserver
    try:
        mp.get_context("forkserver").set_forkserver_preload(list(modules))
        forkserver.ensure_running()
    except Exception:   # noqa: BLE001 - the first worker will start it (or say why not)
        pass


class LocalEngine:
    """`workers` processes of our own, one run at a time each, killed and replaced when a run
    hangs past `run_timeout` or kills its process."""

    def __init__(self, workers: int | None = None, run_fn: RunFn | None = None,
                 run_timeout: float | None = DEFAULT_RUN_TIMEOUT, start_method: str | None = None):
        # default: the CPUs this process may use (a job's allocation, a container's quota)
        self.workers = max(1, int(workers or available_cpus()))
        self.run_fn = run_fn or run_scenario_data
        self.run_timeout = run_timeout if run_timeout and run_timeout > 0 else None
        self.ctx = mp.get_context(start_method or default_start_method())
        self.preload = RUN_MODULES if self.run_fn is run_scenario_data else ()
        if self.ctx.get_start_method() == "forkserver" and self.preload:
            self.ctx.set_forkserver_preload(list(self.preload))

    def describe(self) -> dict:
        return {"engine": "local", "workers": self.workers, "start_method": self.ctx.get_start_method()}

    def open(self) -> None:
        """Nothing to connect to: the workers start with each `run`. The fork server (if that
        is the start method) is started now, if it was not already (start_fork_server)."""
        start_fork_server(self.preload, self.ctx.get_start_method())

    def close(self) -> None:
        """Nothing left open: `run` stops its workers before it returns."""

    def new_worker(self) -> _Worker:
        return _Worker(self.ctx, self.run_fn, self.preload)

    def run(self, tasks: Sequence[Task], on_result: OnResult) -> None:
        pending = collections.deque(tasks)
        if not pending:
            return
        pool = _Pool(self, min(self.workers, len(pending)), on_result)
        try:
            while pending or pool.busy():
                pool.assign(pending)
                ready = pool.wait()
                if ready is None:
                    break       # idle ready workers and nothing to do: cannot happen, pending is empty
                pool.handle(ready)
        finally:
            pool.shutdown()
