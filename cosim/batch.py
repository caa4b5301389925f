"""Batch execution: plan the runs of a batch file, run them one per process (local worker
processes or a Dask cluster), journal every finished run, write the tables.

- Local: `workers` processes of our own (default os.cpu_count()); each runs one scenario at a
  time. A run that raises, hangs past `run_timeout` or kills its process becomes a row with
  outcome `error` and the batch goes on (a dead or hung worker is killed and replaced).
- Dask: `scheduler=ADDRESS` submits one task per run to a dask.distributed cluster. A
  process-wide lock makes sure two libsumo runs never overlap in one worker process (start the
  workers with --nthreads 1 all the same). A task that kills its worker ends as KilledWorker (an
  error row); a task past `run_timeout` is cancelled and its worker restarted.
- Nothing is lost: each finished run is appended (and flushed) to DIR/runs.jsonl as it arrives,
  runs.parquet / runs.csv are rewritten atomically every few seconds and at the end, Ctrl-C keeps
  every finished run, and `resume=True` runs only the runs missing from the journal. The final
  table is sorted by run index, so resumed and uninterrupted batches give the same table.
"""
from __future__ import annotations

import collections
import datetime as _dt
import json
import math
import multiprocessing as mp
import multiprocessing.connection as mpc
import os
import platform
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import yaml

from . import outdir
from .batch_file import Batch, load_batch, with_values
from .errors import InputError
from .sampling import run_seed, sample
from .sumo_slot import SIMULATION_SLOT
from .tables import (error_row, result_row, runs_table, summarise, to_markdown, write_runs,
                     write_summary, write_text_atomic)

DEFAULT_RUN_TIMEOUT = 600.0
JOURNAL = "runs.jsonl"
SCENARIO_DIR = "scenarios"
# files a batch writes besides its scenario files
BATCH_FILES = ("runs.jsonl", "runs.parquet", "runs.csv", "summary.csv", "summary.md", "batch.json",
               "comparison.csv", "comparison.md")
TABLE_EVERY_S = 10.0
# libyaml's safe dumper and loader when installed: the same documents, several times faster
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

# a run: (run index, resolved scenario dict, source name for messages)
Task = tuple[int, dict, str]
# a run function: (scenario dict, source) -> summary dict
RunFn = Callable[[dict, str], dict]


# ---------------------------------------------------------------------------------- run functions

def run_scenario_data(data: dict, source: str) -> dict:
    """The default run function: validate the scenario dict and run it closed-loop (libsumo)."""
    from .runner import run_scenario
    from .scenario import parse_scenario
    return run_scenario(parse_scenario(data, source), out_dir=None, plot=False)


def _error_message(e: BaseException) -> str:
    if isinstance(e, InputError):
        return "; ".join(e.problems)
    msg = str(e).strip().splitlines()
    return f"{type(e).__name__}: {msg[0] if msg else ''}".rstrip(": ") + (" ..." if len(msg) > 1 else "")


def _guarded(index: int, data: dict, source: str, run_fn: RunFn) -> tuple[int, str, Any]:
    try:
        summary = run_fn(data, source)
        if not isinstance(summary, dict):
            raise TypeError(f"the run function returned {type(summary).__name__}, not a dict")
        return index, "ok", summary
    except Exception as e:     # noqa: BLE001 - any failure of a run is a row, not a lost batch
        return index, "error", _error_message(e)


def execute_task(index: int, data: dict, source: str, run_fn: RunFn) -> tuple[int, str, Any]:
    """Run one task in this process: (index, "ok", summary) or (index, "error", message).

    Holds the process-wide lock, so concurrent calls (threads) run one after the other.
    """
    with SIMULATION_SLOT:
        return _guarded(index, data, source, run_fn)


# ---------------------------------------------------------------------------------- planning

@dataclass
class RunPlan:
    run: int
    seed: int
    values: dict
    data: dict | None       # the resolved scenario (None if it could not be built)
    error: str = ""         # why the scenario is invalid ("" if valid)
    source: str = ""        # its file, DIR/scenarios/run_XXXXX.yaml


def scenario_file(out_dir: Path, run: int) -> Path:
    return Path(out_dir) / SCENARIO_DIR / f"run_{run:05d}.yaml"


def plan_runs(batch: Batch, out_dir: Path | None = None,
              parse: Callable[[dict, str], Any] | None = None, write: bool = True) -> list[RunPlan]:
    """Every run of the batch: its seed, sampled values and resolved scenario, validated with
    `parse` (default cosim.scenario.parse_scenario). With `out_dir` and `write`, each resolved
    scenario is written to DIR/scenarios/run_XXXXX.yaml (also the invalid ones, to inspect)."""
    if parse is None:
        from .scenario import parse_scenario as parse
    values = sample(batch.vary, batch.sampling, batch.runs, batch.seed)
    if out_dir is not None and write:
        (Path(out_dir) / SCENARIO_DIR).mkdir(parents=True, exist_ok=True)
    plans = []
    for i, vals in enumerate(values):
        seed = run_seed(batch.seed, i)
        data = with_values(batch.base, vals)
        data.setdefault("simulation", {})
        if isinstance(data["simulation"], dict):
            data["simulation"]["seed"] = seed
        source = str(scenario_file(out_dir, i)) if out_dir is not None else f"{batch.path}#run{i}"
        header = (f"# run {i} of batch {batch.path} (seed {batch.seed}, {batch.sampling}); "
                  f"sampled: {json.dumps(vals, default=str)}\n")
        text = yaml.dump(data, Dumper=_DUMPER, sort_keys=False, allow_unicode=True)
        data = yaml.load(text, Loader=_LOADER)     # exactly what `cosim run` of that file reads
        if out_dir is not None and write:
            write_text_atomic(Path(source), header + text)
        err = ""
        try:
            parse(data, source)
        except InputError as e:
            err = "invalid scenario: " + "; ".join(e.problems)
        plans.append(RunPlan(i, seed, vals, data, err, source))
    return plans


# ---------------------------------------------------------------------------------- local engine

def _worker_main(conn, run_fn: RunFn, preload: tuple[str, ...]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # the parent handles Ctrl-C
    for mod in preload:
        try:
            __import__(mod)
        except Exception:   # noqa: BLE001 - the run itself will report it
            pass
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
        except Exception as e:   # noqa: BLE001 - e.g. a summary that does not pickle
            conn.send((index, "error", f"cannot send the result back: {_error_message(e)}"))


def _describe_exit(code: int | None) -> str:
    if code is None:
        return "the worker process died"
    if code < 0:
        try:
            return f"the worker process was killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"the worker process was killed by signal {-code}"
    return f"the worker process exited with code {code}"


STARTUP_TIMEOUT_S = 120.0
MAX_STARTUP_FAILURES = 3


class WorkerStartError(RuntimeError):
    """Local worker processes cannot be started (not a failure of any one run)."""


class _Slot:
    def __init__(self, ctx, run_fn: RunFn, preload: tuple[str, ...]):
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main, args=(child, run_fn, preload), daemon=True)
        self.proc.start()
        child.close()
        self.task: int | None = None
        self.pending: Task | None = None     # the task it runs (to requeue it if start-up fails)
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


class LocalEngine:
    """`workers` processes of our own, one run at a time each, killed and replaced when a run
    hangs past `run_timeout` or kills its process."""

    def __init__(self, workers: int | None = None, run_fn: RunFn | None = None,
                 run_timeout: float | None = DEFAULT_RUN_TIMEOUT, start_method: str | None = None):
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self.run_fn = run_fn or run_scenario_data
        self.run_timeout = run_timeout if run_timeout and run_timeout > 0 else None
        if start_method is None:
            start_method = os.environ.get("COSIM_MP_START") or (
                "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
        self.ctx = mp.get_context(start_method)
        self.preload = ("cosim.runner", "cosim.scenario") if self.run_fn is run_scenario_data else ()
        if start_method == "forkserver" and self.preload:
            self.ctx.set_forkserver_preload(list(self.preload))

    def describe(self) -> dict:
        return {"engine": "local", "workers": self.workers, "start_method": self.ctx.get_start_method()}

    def _new_slot(self) -> _Slot:
        return _Slot(self.ctx, self.run_fn, self.preload)

    def run(self, tasks: Iterable[Task], on_result: Callable[[int, str, Any], None]) -> None:
        pending = collections.deque(tasks)
        if not pending:
            return
        slots: list[_Slot] = [self._new_slot() for _ in range(min(self.workers, len(pending)))]
        start_failures = 0          # consecutive workers that died before they were ready

        def replace(i: int) -> None:
            slots[i].kill()
            slots[i] = self._new_slot()

        def start_failed(i: int, why: str) -> None:
            nonlocal start_failures
            start_failures += 1
            if start_failures >= MAX_STARTUP_FAILURES:
                raise WorkerStartError(f"cannot start a local worker process: {why}")
            replace(i)

        try:
            while pending or any(s.task is not None for s in slots):
                for s in slots:
                    if s.ready and s.task is None and pending:
                        task = pending.popleft()
                        try:
                            s.conn.send(task)
                        except (OSError, EOFError):
                            pending.appendleft(task)      # its death is handled below
                            continue
                        s.task, s.pending = task[0], task
                        s.deadline = time.monotonic() + self.run_timeout if self.run_timeout else math.inf
                watched = [s for s in slots if s.task is not None or not s.ready]
                if not watched:
                    # idle ready workers and nothing to do cannot happen: pending is empty
                    break
                limits = [s.deadline for s in watched if s.task is not None]
                limits += [s.started + STARTUP_TIMEOUT_S for s in watched if not s.ready]
                wait_for = min(limits) - time.monotonic()
                objs = [s.conn for s in watched] + [s.proc.sentinel for s in watched]
                ready = mpc.wait(objs, timeout=None if math.isinf(wait_for) else max(0.0, wait_for))
                now = time.monotonic()
                for i, s in enumerate(slots):
                    if s.conn in ready:
                        try:
                            msg = s.conn.recv()
                        except (EOFError, OSError):
                            msg = None
                        if msg is not None and msg[0] == "ready":
                            s.ready, start_failures = True, 0
                            continue
                        if msg is not None:
                            r_index, status, payload = msg
                            s.task, s.pending, s.deadline = None, None, math.inf
                            on_result(r_index, status, payload)
                            continue
                    if s.conn in ready or s.proc.sentinel in ready:      # the process died
                        s.proc.join(1)
                        why = _describe_exit(s.proc.exitcode)
                        if not s.ready:
                            start_failed(i, why)
                            continue
                        index = s.task
                        replace(i)
                        if index is not None:
                            on_result(index, "error", why)
                    elif s.task is not None and now >= s.deadline:
                        index = s.task
                        replace(i)
                        on_result(index, "error", f"timed out after {self.run_timeout:g} s (the run was killed)")
                    elif not s.ready and now >= s.started + STARTUP_TIMEOUT_S:
                        start_failed(i, f"not ready after {STARTUP_TIMEOUT_S:g} s")
        finally:
            for s in slots:
                if s.task is None and s.proc.is_alive():
                    try:
                        s.conn.send(None)
                    except (OSError, EOFError):
                        pass
            deadline = time.monotonic() + 2.0
            for s in slots:
                if s.task is None:
                    s.proc.join(max(0.0, deadline - time.monotonic()))
                s.kill()


# ---------------------------------------------------------------------------------- dask engine

_EVENT_TOPIC = "cosim-batch-run-start"


def dask_task(index: int, data: dict, source: str, run_fn: RunFn, token: str) -> tuple[int, str, Any]:
    """One run inside a Dask worker (serialised with the process-wide lock). Tells the client
    when it starts (a worker event), so the client can time it out."""
    with SIMULATION_SLOT:
        try:
            from distributed import get_worker
            w = get_worker()
            w.log_event(_EVENT_TOPIC, {"token": token, "run": index, "worker": w.address})
        except Exception:   # noqa: BLE001 - not in a worker (e.g. a test calls it directly)
            pass
        return _guarded(index, data, source, run_fn)


class DaskEngine:
    """One task per run on a dask.distributed cluster (`scheduler` address, or a Client)."""

    def __init__(self, scheduler: Any, run_fn: RunFn | None = None,
                 run_timeout: float | None = DEFAULT_RUN_TIMEOUT):
        self.scheduler = scheduler
        self.run_fn = run_fn or run_scenario_data
        self.run_timeout = run_timeout if run_timeout and run_timeout > 0 else None
        self.client: Any = None
        self._own = isinstance(scheduler, str)

    def describe(self) -> dict:
        addr = self.scheduler if isinstance(self.scheduler, str) else getattr(self.scheduler, "scheduler", None)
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
                             f"{_error_message(e)}") from None

    def close(self) -> None:
        if self.client is not None and self._own:
            self.client.close()
        self.client = None

    def run(self, tasks: Iterable[Task], on_result: Callable[[int, str, Any], None]) -> None:
        from distributed import KilledWorker, wait
        import uuid

        tasks = list(tasks)
        if not tasks:
            return
        self.open()
        client = self.client
        token = uuid.uuid4().hex[:8]
        started: dict[int, tuple[float, str]] = {}
        lock = threading.Lock()

        def on_event(event):
            _, msg = event
            if isinstance(msg, dict) and msg.get("token") == token:
                with lock:
                    started[msg["run"]] = (time.monotonic(), msg.get("worker", ""))

        subscribed = False
        if self.run_timeout:
            try:
                client.subscribe_topic(_EVENT_TOPIC, on_event)
                subscribed = True
            except Exception:   # noqa: BLE001
                pass
        futures = {}
        try:
            for index, data, source in tasks:
                fut = client.submit(dask_task, index, data, source, self.run_fn, token,
                                    key=f"cosim-run-{token}-{index:05d}", pure=False)
                futures[fut] = index
            remaining = set(futures)
            while remaining:
                try:
                    done, _ = wait(list(remaining), timeout=1.0, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                for fut in done:
                    remaining.discard(fut)
                    index = futures[fut]
                    try:
                        r_index, status, payload = fut.result()
                    except KilledWorker as e:
                        first = str(e).split(". ")[0].rstrip(".")
                        on_result(index, "error", f"the worker process died (Dask KilledWorker: {first})")
                    except Exception as e:   # noqa: BLE001
                        on_result(index, "error", _error_message(e))
                    else:
                        on_result(r_index, status, payload)
                if self.run_timeout and subscribed:
                    now = time.monotonic()
                    with lock:
                        late = [(f, started[futures[f]][1]) for f in remaining
                                if futures[f] in started and now - started[futures[f]][0] > self.run_timeout]
                    for fut, worker in late:
                        remaining.discard(fut)
                        fut.cancel()
                        on_result(futures[fut], "error", f"timed out after {self.run_timeout:g} s "
                                                         f"(its worker {worker} was restarted)")
                        try:
                            client.restart_workers([worker], raise_for_error=False)
                        except Exception:   # noqa: BLE001
                            pass
        finally:
            for fut in futures:
                if not fut.done():
                    fut.cancel()
            if subscribed:
                try:
                    client.unsubscribe_topic(_EVENT_TOPIC)
                except Exception:   # noqa: BLE001
                    pass


# ---------------------------------------------------------------------------------- the batch

def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def project_version() -> str | None:
    try:
        from importlib.metadata import version
        return version("overtake-cosim")
    except Exception:   # noqa: BLE001
        return None


def read_journal(out_dir: Path, runs: int | None = None) -> dict[int, dict]:
    """{run: row} of every complete line of DIR/runs.jsonl (the last one wins for a run)."""
    path = Path(out_dir) / JOURNAL
    rows: dict[int, dict] = {}
    if not path.is_file():
        return rows
    with open(path, encoding="utf-8") as f:
        for line in f:
            if not line.endswith("\n"):
                break                         # a line cut by a crash
            try:
                row = json.loads(line)
                i = int(row["run"])
            except (ValueError, KeyError, TypeError):
                continue
            if runs is None or 0 <= i < runs:
                rows[i] = row
    return rows


def _json_default(v: Any) -> Any:
    """numpy scalars and arrays as plain values; anything else as its str."""
    if hasattr(v, "item") and callable(v.item):
        try:
            return v.item()
        except (TypeError, ValueError):
            pass
    if hasattr(v, "tolist"):
        return v.tolist()
    return str(v)


def _trim_journal(path: Path) -> None:
    """Cut a last line left unfinished by a crash, so appended rows start on a line of their own."""
    if not path.is_file():
        return
    with open(path, "rb+") as f:
        data = f.read()
        if data and not data.endswith(b"\n"):
            f.truncate(data.rfind(b"\n") + 1)


def _prepare_dir(out: Path, batch: Batch, resume: bool, force: bool) -> None:
    """Make the (locked) output directory ready: cosim.outdir.prepare, after checking that a
    directory to resume holds this batch."""
    if resume and outdir.files_in(out):
        meta_path = out / "batch.json"
        if not meta_path.is_file() and not (out / JOURNAL).is_file():
            raise InputError(f"{out}: not a batch directory (no batch.json or {JOURNAL}); cannot resume")
        if meta_path.is_file():
            try:
                meta = json.loads(meta_path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                meta = {}
            fp = meta.get("fingerprint")
            if fp and fp != batch.fingerprint():
                raise InputError(f"{out}: was made by a different batch (batch file or base scenario "
                                 f"changed); cannot resume it with {batch.path} (use --force to start again)")
    writes = [*BATCH_FILES, *(f"{SCENARIO_DIR}/run_{i:05d}.yaml" for i in range(batch.runs))]
    outdir.prepare(out, writes, force, resume=resume, hint=", or --resume to continue its batch")


@dataclass
class BatchResult:
    out_dir: Path
    table: Any                       # pandas DataFrame, the runs table
    summary: Any                     # pandas DataFrame, per group
    total: int
    done: int
    interrupted: bool = False
    ran: int = 0                     # runs executed in this call
    meta: dict = field(default_factory=dict)


def run_batch(batch: Batch | str | Path, out_dir: str | Path | None = None, *,
              workers: int | None = None, scheduler: Any = None, resume: bool = False,
              force: bool = False, run_timeout: float | None = DEFAULT_RUN_TIMEOUT,
              run_fn: RunFn | None = None, parse: Callable[[dict, str], Any] | None = None,
              progress: bool | None = None, start_method: str | None = None,
              stop_after: int | None = None) -> BatchResult:
    """Run a batch (a Batch or a batch file path) into `out_dir` and write its tables.

    `run_fn(data, source) -> summary` defaults to the real closed-loop run; `parse` to
    cosim.scenario.parse_scenario. `stop_after` (tests) stops after that many finished runs, as
    an interruption would. Ctrl-C stops the batch keeping every finished run (interrupted=True).
    """
    if not isinstance(batch, Batch):
        batch = load_batch(batch, parse=parse) if parse else load_batch(batch)
    out = Path(out_dir) if out_dir is not None else Path("runs") / batch.path.stem
    if scheduler is not None:
        engine: Any = DaskEngine(scheduler, run_fn, run_timeout)
        engine.open()            # an unreachable scheduler is reported before DIR is touched
    else:
        engine = LocalEngine(workers, run_fn, run_timeout, start_method)
    try:
        with outdir.locked(out):     # a second batch into `out` is refused while this one runs
            return _run_batch(batch, out, engine, resume, force, run_timeout, run_fn, parse,
                              progress, stop_after)
    finally:
        if isinstance(engine, DaskEngine):
            engine.close()


def _run_batch(batch: Batch, out: Path, engine: Any, resume: bool, force: bool,
               run_timeout: float | None, run_fn: RunFn | None, parse: Any,
               progress: bool | None, stop_after: int | None) -> BatchResult:
    _prepare_dir(out, batch, resume, force)
    varied = list(batch.vary)
    scenario_name = str(batch.base.get("name", "")) if isinstance(batch.base, dict) else ""

    meta_path = out / "batch.json"
    old_meta: dict = {}
    if resume and meta_path.is_file():
        try:
            old_meta = json.loads(meta_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old_meta = {}
    from .sumo_sim import sumo_version   # libsumo only once a batch runs

    start = _now()
    session = {"start_time": start, "end_time": None, **engine.describe(),
               "run_timeout_s": run_timeout}
    meta = {
        "batch_file": str(batch.path),
        "batch": batch.raw,
        "scenario_file": str(batch.scenario_path),
        "base_scenario": batch.base,
        "fingerprint": batch.fingerprint(),
        "runs": batch.runs,
        "seed": batch.seed,
        "sampling": batch.sampling,
        "varied": varied,
        "group_by": batch.group_by,
        "project_version": project_version(),
        "sumo_version": sumo_version(),
        "python_version": platform.python_version(),
        "host": platform.node(),
        "start_time": old_meta.get("start_time", start),
        "end_time": None,
        "status": "running",
        **engine.describe(),
        "run_timeout_s": run_timeout,
        "sessions": list(old_meta.get("sessions", [])) + [session],
    }
    write_text_atomic(meta_path, json.dumps(meta, indent=2, default=_json_default) + "\n")

    plans = plan_runs(batch, out, parse=parse)
    rows = read_journal(out, batch.runs) if resume else {}
    if not resume:
        (out / JOURNAL).unlink(missing_ok=True)
    _trim_journal(out / JOURNAL)
    journal = open(out / JOURNAL, "a", encoding="utf-8")
    last_table = [time.monotonic()]
    ran = [0]

    def record(row: dict) -> None:
        line = json.dumps(row, default=_json_default)
        rows[row["run"]] = json.loads(line)    # as a resumed batch reads it back: same table
        journal.write(line + "\n")
        journal.flush()
        os.fsync(journal.fileno())
        ran[0] += 1
        if time.monotonic() - last_table[0] > TABLE_EVERY_S:
            write_runs(runs_table(rows.values(), varied), out)
            last_table[0] = time.monotonic()

    todo: list[Task] = []
    for p in plans:
        if p.run in rows:
            continue
        if p.error:
            record(error_row(p.run, p.seed, p.values, p.error, scenario_name))
        else:
            todo.append((p.run, p.data, p.source))
    if stop_after is not None:
        todo = todo[:max(0, stop_after)]
    by_run = {p.run: p for p in plans}

    from tqdm import tqdm
    bar = tqdm(total=batch.runs, initial=len(rows), unit="run", desc=batch.name, file=sys.stderr,
               disable=(None if progress is None else not progress), dynamic_ncols=True, smoothing=0.1)
    errors = [sum(1 for r in rows.values() if r.get("outcome") == "error")]

    def on_result(index: int, status: str, payload: Any) -> None:
        p = by_run[index]
        if status == "ok":
            row = result_row(index, p.seed, p.values, payload)
        else:
            row = error_row(index, p.seed, p.values, str(payload), scenario_name)
        if row.get("outcome") == "error":
            errors[0] += 1
        record(row)
        bar.update(1)
        if errors[0]:
            bar.set_postfix(errors=errors[0], refresh=False)

    interrupted = False
    failed = False
    try:
        engine.run(todo, on_result)
    except KeyboardInterrupt:
        interrupted = True
    except BaseException:
        failed = True
        raise
    finally:
        bar.close()
        try:
            journal.close()
        except OSError:
            pass
        table = runs_table(rows.values(), varied)
        summary = summarise(table, batch.group_by)
        try:
            write_runs(table, out)
            write_summary(summary, out)
        except OSError:
            if not failed:      # a storage error of its own: let it surface
                raise
            # else the original error (e.g. disk full while journalling) is the one to report;
            # the journal keeps every row that was recorded before it
        done = len(table)
        if done < batch.runs:
            interrupted = True
        end = _now()
        session["end_time"] = end
        meta.update(end_time=end, status="failed" if failed else "interrupted" if interrupted else "complete",
                    runs_done=done, errors=int((table["outcome"] == "error").sum()) if done else 0)
        try:
            write_text_atomic(meta_path, json.dumps(meta, indent=2, default=_json_default) + "\n")
        except OSError:
            if not failed:
                raise
    return BatchResult(out, table, summary, batch.runs, done, interrupted, ran[0], meta)


# ---------------------------------------------------------------------------------- command

def batch_command(args) -> int:
    """`cosim batch BATCH [--out DIR] [--workers N] [--scheduler ADDRESS] [--resume] [--force]
    [--run-timeout S]`. InputError propagates (the CLI exits 2)."""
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
    if getattr(args, "resume", False) and getattr(args, "force", False):
        raise InputError("--resume and --force: choose one")
    t0 = time.monotonic()
    try:
        res = run_batch(batch, out, workers=workers, scheduler=getattr(args, "scheduler", None),
                        resume=bool(getattr(args, "resume", False)),
                        force=bool(getattr(args, "force", False)), run_timeout=timeout)
    except OSError as e:
        # disk full, output directory removed or made read-only mid-batch: the rows journalled
        # so far are intact; --resume runs the rest
        print(f"{out}: cannot write the batch results ({e.strerror or e}); the finished runs are "
              f"kept in {out / JOURNAL}: continue with `cosim batch {batch_path} --out {out} "
              f"--resume`", file=sys.stderr)
        return 1
    dt = time.monotonic() - t0
    errors = res.meta.get("errors", 0)
    print(f"{res.done} of {res.total} runs ({res.ran} run now, {errors} errors) in {dt:.1f} s -> {out}")
    print(to_markdown(res.summary), end="")
    if res.interrupted:
        print(f"interrupted: {res.done} of {res.total} runs kept; continue with "
              f"`cosim batch {batch_path} --out {out} --resume`", file=sys.stderr)
        return 130
    return 0
