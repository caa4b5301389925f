"""Batch execution with fake run functions: engines, failures, journal, resume, output dirs."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pandas as pd
import pytest

import tests.batch_helpers as H
from cosim.batch.batch_file import load_batch
from cosim.batch.command import batch_command
from cosim.batch.journal import read_journal
from cosim.batch.plan import plan_runs
from cosim.batch.runner import run_batch
from cosim.batch.tables import read_runs
from cosim.errors import InputError
from cosim.scenario import load_scenario_dict
from tests.conftest import ROOT

FAMILY = {
    "scenario": "base.yaml",
    "runs": 12,
    "seed": 7,
    "sampling": "lhs",
    "vary": {
        "traffic.lead.speed": {"uniform": [12, 18]},
        "traffic.oncoming_car.x": {"uniform": [800, 2500]},
        "ego.set_speed": {"choice": [20, 22, 25]},
    },
    "group_by": ["ego.set_speed"],
}


@pytest.fixture
def family(tmp_path):
    H.write_base(tmp_path)
    return H.write_batch(tmp_path, FAMILY)


def test_local_workers_give_identical_tables(family, tmp_path):
    a = run_batch(family, tmp_path / "w1", workers=1, run_fn=H.fake_run)
    b = run_batch(family, tmp_path / "w2", workers=2, run_fn=H.fake_run)
    assert not a.interrupted and a.done == 12
    pd.testing.assert_frame_equal(a.table, b.table)
    pd.testing.assert_frame_equal(read_runs(tmp_path / "w1"), read_runs(tmp_path / "w2"))
    assert (tmp_path / "w1" / "summary.csv").read_text() == (tmp_path / "w2" / "summary.csv").read_text()
    t = a.table
    assert list(t.columns[:5]) == ["run", "seed", "traffic.lead.speed", "traffic.oncoming_car.x", "ego.set_speed"]
    assert (t["seed"] == t["run"].map(lambda i: load_scenario_dict(
        tmp_path / "w1" / "scenarios" / f"run_{i:05d}.yaml")["simulation"]["seed"])).all()
    meta = json.loads((tmp_path / "w1" / "batch.json").read_text())
    assert meta["status"] == "complete" and meta["batch"] == FAMILY and meta["sumo_version"]
    assert meta["workers"] == 1 and meta["start_time"] and meta["end_time"]
    assert "success_rate" in (tmp_path / "w1" / "summary.md").read_text()


def test_run_files_reproduce_the_run(family, tmp_path):
    res = run_batch(family, tmp_path / "o", workers=1, run_fn=H.fake_run)
    for i in (0, 7):
        data = load_scenario_dict(tmp_path / "o" / "scenarios" / f"run_{i:05d}.yaml")
        s = H.fake_summary(data)
        row = res.table.iloc[i]
        assert s["outcome"] == row["outcome"] and s["seed"] == row["seed"]
        assert data["traffic"][0]["speed"] == row["traffic.lead.speed"]


def test_two_workers_run_in_separate_processes(family, tmp_path):
    res = run_batch(family, tmp_path / "o", workers=2, run_fn=H.pid_run)
    assert res.table["worker_pid"].nunique() == 2


FAILING = {
    "scenario": "base.yaml",
    "seed": 3,
    "sampling": "grid",
    "runs": 5,
    # lead speed 13 raises, 14 kills its process, 15 hangs, 16 runs, -1 is invalid
    "vary": {"traffic.lead.speed": {"choice": [13.0, 14.0, 15.0, 16.0, -1.0]}},
}


@pytest.mark.parametrize("workers", [1, 2])
def test_failing_runs_are_error_rows(tmp_path, workers):
    H.write_base(tmp_path)
    bf = H.write_batch(tmp_path, FAILING)
    t0 = time.monotonic()
    res = run_batch(bf, tmp_path / "o", workers=workers, run_fn=H.misbehaving_run, run_timeout=3)
    assert time.monotonic() - t0 < 30
    t = res.table.set_index("run")
    assert list(t["outcome"]) == ["error", "error", "error", "overtake", "error"]
    assert t.loc[0, "error"] == "RuntimeError: the planner exploded"
    assert t.loc[1, "error"] == "the worker process exited with code 3"
    assert t.loc[2, "error"].startswith("timed out after 3 s")
    assert t.loc[3, "error"] == ""
    assert t.loc[4, "error"].startswith("invalid scenario: ") and "traffic[0].speed" in t.loc[4, "error"]
    assert (t["seed"] > 0).all() and t.loc[0, "scenario"] == "batch-test"
    s = res.summary.iloc[0]
    assert s["runs"] == 5 and s["errors"] == 4 and s["n_error"] == 4 and s["n_overtake"] == 1


def test_workers_that_cannot_start_stop_the_batch(family, tmp_path):
    from cosim.batch.local_engine import WorkerStartError
    with pytest.raises(WorkerStartError, match="exited with code 5"):
        run_batch(family, tmp_path / "o", workers=2, run_fn=H.DiesOnUnpickle())
    assert read_journal(tmp_path / "o") == {}


def test_segfault_is_an_error_row(tmp_path):
    H.write_base(tmp_path, {**H.BASE, "description": "SEGV"})
    bf = H.write_batch(tmp_path, {"scenario": "base.yaml", "runs": 2, "seed": 1})
    res = run_batch(bf, tmp_path / "o", workers=1, run_fn=H.misbehaving_run)
    assert list(res.table["error"]) == ["the worker process was killed by signal SIGSEGV"] * 2


def test_resume_after_interruption_gives_the_same_table(family, tmp_path):
    full = run_batch(family, tmp_path / "full", workers=2, run_fn=H.fake_run)
    part = run_batch(family, tmp_path / "part", workers=2, run_fn=H.fake_run, stop_after=5)
    assert part.interrupted and part.done == 5
    assert len(read_runs(tmp_path / "part")) == 5
    assert json.loads((tmp_path / "part" / "batch.json").read_text())["status"] == "interrupted"
    # a crash in the middle of writing a journal line
    with open(tmp_path / "part" / "runs.jsonl", "a") as f:
        f.write('{"run": 11, "seed": 1, "outc')
    assert len(read_journal(tmp_path / "part")) == 5
    with pytest.raises(InputError, match="not empty"):
        run_batch(family, tmp_path / "part", workers=2, run_fn=H.fake_run)
    res = run_batch(family, tmp_path / "part", workers=2, run_fn=H.fake_run, resume=True)
    assert res.ran == 7 and not res.interrupted
    pd.testing.assert_frame_equal(res.table, full.table)
    pd.testing.assert_frame_equal(read_runs(tmp_path / "part"), read_runs(tmp_path / "full"))
    meta = json.loads((tmp_path / "part" / "batch.json").read_text())
    assert len(meta["sessions"]) == 2 and meta["status"] == "complete"
    # resuming a finished batch runs nothing
    again = run_batch(family, tmp_path / "part", workers=2, run_fn=H.fake_run, resume=True)
    assert again.ran == 0
    pd.testing.assert_frame_equal(again.table, full.table)


def test_resume_refuses_a_different_batch(family, tmp_path):
    run_batch(family, tmp_path / "o", workers=1, run_fn=H.fake_run, stop_after=2)
    other = H.write_batch(tmp_path, {**FAMILY, "seed": 8}, "other.yaml")
    with pytest.raises(InputError, match="different batch"):
        run_batch(other, tmp_path / "o", workers=1, run_fn=H.fake_run, resume=True)
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("x")
    with pytest.raises(InputError, match="not a batch directory"):
        run_batch(family, tmp_path / "foreign", workers=1, run_fn=H.fake_run, resume=True)


def test_force_overwrites(family, tmp_path):
    run_batch(family, tmp_path / "o", workers=1, run_fn=H.fake_run)
    other = H.write_batch(tmp_path, {**FAMILY, "runs": 3}, "other.yaml")
    res = run_batch(other, tmp_path / "o", workers=1, run_fn=H.fake_run, force=True)
    assert res.done == 3 and len(read_journal(tmp_path / "o")) == 3
    assert len(list((tmp_path / "o" / "scenarios").iterdir())) == 3


def test_dask_local_cluster_gives_the_same_table(family, tmp_path):
    distributed = pytest.importorskip("distributed")
    ref = run_batch(family, tmp_path / "local", workers=1, run_fn=H.fake_run)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=":0") as cluster:
        res = run_batch(family, tmp_path / "dask", scheduler=cluster.scheduler_address, run_fn=H.fake_run)
    pd.testing.assert_frame_equal(res.table, ref.table)
    meta = json.loads((tmp_path / "dask" / "batch.json").read_text())
    assert meta["engine"] == "dask" and meta["scheduler"].startswith("tcp://127.0.0.1")


def test_dask_failures_are_error_rows(tmp_path):
    distributed = pytest.importorskip("distributed")
    import dask
    H.write_base(tmp_path)
    bf = H.write_batch(tmp_path, FAILING)
    # the killer is retried on another worker `allowed-failures` times before it is given up;
    # a run queued behind it on a dying worker is retried too (and succeeds)
    with dask.config.set({"distributed.scheduler.allowed-failures": 3}):
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                      dashboard_address=":0") as cluster:
            res = run_batch(bf, tmp_path / "o", scheduler=cluster.scheduler_address,
                            run_fn=H.misbehaving_run, run_timeout=4)
    t = res.table.set_index("run")
    assert list(t["outcome"]) == ["error", "error", "error", "overtake", "error"]
    assert t.loc[0, "error"] == "RuntimeError: the planner exploded"
    assert t.loc[1, "error"].startswith("the worker process died")
    assert t.loc[2, "error"].startswith("timed out after 4 s")


def test_dask_lock_serialises_runs_in_one_process(family, tmp_path):
    distributed = pytest.importorskip("distributed")
    # a worker with 4 threads: the lock must still run one scenario at a time per process
    with distributed.LocalCluster(n_workers=1, threads_per_worker=4, processes=True, host="127.0.0.1",
                                  dashboard_address=":0") as cluster:
        res = run_batch(family, tmp_path / "o", scheduler=cluster.scheduler_address, run_fn=H.overlap_run)
    assert (res.table["overlap"] == 0).all()


def test_ctrl_c_keeps_finished_runs_and_resume_completes(family, tmp_path):
    out = tmp_path / "o"
    code = textwrap.dedent(f"""
        import sys; sys.path.insert(0, {str(ROOT)!r})
        import tests.batch_helpers as H
        from cosim.batch.runner import run_batch
        res = run_batch({str(family)!r}, {str(out)!r}, workers=2, run_fn=H.slow_run)
        print("DONE", res.done, res.interrupted, flush=True)
        sys.exit(130 if res.interrupted else 0)
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                         start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(read_journal(out)) < 3:
        time.sleep(0.1)
    os.killpg(p.pid, signal.SIGINT)      # like Ctrl-C in a terminal: the whole process group
    stdout, _ = p.communicate(timeout=60)
    assert p.returncode == 130, stdout
    done = int(stdout.split()[1])
    assert 3 <= done < 12
    assert len(read_runs(out)) == done == len(read_journal(out))
    res = run_batch(family, out, workers=2, run_fn=H.fake_run, resume=True)
    assert res.done == 12 and res.ran == 12 - done
    ref = run_batch(family, tmp_path / "ref", workers=2, run_fn=H.fake_run)
    pd.testing.assert_frame_equal(res.table, ref.table)


def test_batch_command_refuses_non_empty_dir(family, tmp_path):
    import argparse
    out = tmp_path / "o"
    out.mkdir()
    (out / "x").write_text("x")
    args = argparse.Namespace(batch=str(family), out=str(out), workers=1, scheduler=None,
                              resume=False, force=False, run_timeout=60.0)
    with pytest.raises(InputError, match="not empty"):
        batch_command(args)
    with pytest.raises(InputError, match="--workers"):
        batch_command(argparse.Namespace(**{**vars(args), "workers": 0}))


def test_plan_is_deterministic(family, tmp_path):
    b = load_batch(family)
    p1 = plan_runs(b, tmp_path / "a")
    p2 = plan_runs(b, None)
    assert [(p.seed, p.values, p.data) for p in p1] == [(p.seed, p.values, p.data) for p in p2]
    assert len({p.seed for p in p1}) == 12


def test_report_from_the_journal_alone(family, tmp_path, capsys):
    import argparse

    from cosim.batch.report import report_command
    run_batch(family, tmp_path / "o", workers=1, run_fn=H.fake_run)
    for name in ("runs.parquet", "runs.csv"):
        (tmp_path / "o" / name).unlink()
    assert report_command(argparse.Namespace(dir=str(tmp_path / "o"), by=["ego.set_speed"],
                                             format="csv", plot=False)) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("ego.set_speed,runs,success_rate") and len(out) == 4
    with pytest.raises(InputError, match="not a batch directory"):
        report_command(argparse.Namespace(dir=str(tmp_path), by=None, format="csv", plot=False))


def test_numpy_summaries_resume_to_the_same_table(family, tmp_path):
    full = run_batch(family, tmp_path / "full", workers=1, run_fn=H.numpy_run)
    run_batch(family, tmp_path / "part", workers=1, run_fn=H.numpy_run, stop_after=4)
    res = run_batch(family, tmp_path / "part", workers=1, run_fn=H.numpy_run, resume=True)
    pd.testing.assert_frame_equal(res.table, full.table)
    assert full.table["plans"].dtype == "int64" and full.table["extra_flag"].all()


def test_report_counts_the_journal_not_a_stale_table_after_a_hard_kill(family, tmp_path):
    import io

    from tests.proc_helpers import run_cosim
    full = tmp_path / "full"
    run_batch(family, full, workers=1, run_fn=H.fake_run)
    # a batch killed hard: its tables were last rewritten after 7 runs, its journal holds 11
    out = tmp_path / "killed"
    run_batch(family, out, workers=1, run_fn=H.fake_run, stop_after=7)
    lines = (full / "runs.jsonl").read_text().splitlines(keepends=True)
    (out / "runs.jsonl").write_text("".join(lines[:11]))
    assert len(read_runs(out)) == 7
    d = run_cosim(["report", out, "--format", "csv"], timeout=60)
    assert d.returncode == 0, d.stderr
    assert pd.read_csv(io.StringIO(d.stdout))["runs"].sum() == 11
